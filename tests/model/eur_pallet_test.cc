// The EPAL model against SPEC §3: part count, the faces' dimensions, their pockets and the
// layout of the solid parts, all derived from the one 3D model.
#include "pallet/model/eur_pallet.h"

#include <gtest/gtest.h>

namespace pallet {
namespace {

constexpr double kMm = 1e-3;
constexpr double kTol = 1e-9;

int CountKind(const std::vector<PalletPart>& parts, PartKind kind) {
  int count = 0;
  for (const PalletPart& p : parts) count += p.kind == kind;
  return count;
}

TEST(EurPalletModel, HasTwentyPartsOfTheStandard) {
  const EurPalletModel& model = StandardEurPallet();
  ASSERT_EQ(model.body_parts().size(), 20u);
  EXPECT_EQ(CountKind(model.body_parts(), PartKind::kDeckBoard), 5);
  EXPECT_EQ(CountKind(model.body_parts(), PartKind::kStringerBoard), 3);
  EXPECT_EQ(CountKind(model.body_parts(), PartKind::kBlock), 9);
  EXPECT_EQ(CountKind(model.body_parts(), PartKind::kBottomBoard), 3);
  Eigen::AlignedBox3d all;
  for (const PalletPart& p : model.body_parts()) all.extend(p.box);
  EXPECT_NEAR(all.sizes().x(), 1200 * kMm, kTol);
  EXPECT_NEAR(all.sizes().y(), 800 * kMm, kTol);
  EXPECT_NEAR(all.sizes().z(), 144 * kMm, kTol);
  for (const PalletPart& p : model.body_parts()) {
    const double height = p.box.sizes().z();
    EXPECT_NEAR(height, (p.kind == PartKind::kBlock ? 78 : 22) * kMm, kTol) << ToString(p.kind);
  }
}

TEST(EurPalletModel, BlocksHaveTheStandardFootprints) {
  int small = 0, square = 0;
  for (const PalletPart& p : StandardEurPallet().body_parts()) {
    if (p.kind != PartKind::kBlock) continue;
    EXPECT_NEAR(p.box.sizes().x(), 145 * kMm, kTol);
    const double y = p.box.sizes().y();
    if (std::abs(y - 100 * kMm) < kTol) ++small;
    if (std::abs(y - 145 * kMm) < kTol) ++square;
  }
  EXPECT_EQ(small, 6);   // corners and long-edge middles
  EXPECT_EQ(square, 3);  // short-edge middles and the centre
}

TEST(EurPalletFace, FrameOriginAtTheCentreOfTheFaceRectangle) {
  for (PalletSide side : {PalletSide::kShort, PalletSide::kLong}) {
    const PalletFace& face = StandardEurPallet().Face(side);
    EXPECT_NEAR(face.bounds.x_min, -face.bounds.x_max, kTol);
    EXPECT_NEAR(face.bounds.y_min, -72 * kMm, kTol);  // top, y is down
    EXPECT_NEAR(face.bounds.y_max, 72 * kMm, kTol);   // underside
    Eigen::AlignedBox3d all;
    for (const PalletPart& p : face.parts) all.extend(p.box);
    EXPECT_NEAR(all.min().z(), 0.0, kTol);  // the face is the plane z = 0, the pallet behind it
    EXPECT_NEAR(all.max().z(), StandardEurPallet().DepthM(side), kTol);
  }
}

TEST(EurPalletFace, ShortSideMatchesTheSpec) {
  const PalletFace& face = StandardEurPallet().Face(PalletSide::kShort);
  EXPECT_NEAR(face.width_m, 800 * kMm, kTol);
  EXPECT_NEAR(face.height_m, 144 * kMm, kTol);
  // 5 deck-board ends + 1 stringer board + 3 blocks + 3 bottom-board ends touch the face.
  EXPECT_EQ(face.solid_rects.size(), 12u);
  for (const FaceRect& pocket : face.pockets) {
    EXPECT_NEAR(pocket.Width(), 227.5 * kMm, kTol);
    EXPECT_NEAR(pocket.Height(), 100 * kMm, kTol);
    EXPECT_NEAR(pocket.y_max, 72 * kMm, kTol);  // open to the floor
  }
  EXPECT_NEAR(face.pockets[0].x_min, -300 * kMm, kTol);
  EXPECT_NEAR(face.pockets[1].x_max, 300 * kMm, kTol);
  // Seen from the top: deck boards with 41.25 mm gaps in rows 0-22, full stringer 22-44.
  const double deck_y = (-72 + 11) * kMm, stringer_y = (-72 + 33) * kMm;
  EXPECT_TRUE(face.IsSolidAt(0.0, stringer_y));
  EXPECT_TRUE(face.IsSolidAt(-399 * kMm, stringer_y));
  EXPECT_FALSE(face.IsSolidAt((-400 + 145 + 20) * kMm, deck_y));  // first deck gap
  EXPECT_TRUE(face.IsSolidAt((-400 + 145 + 45) * kMm, deck_y));   // second deck board
  // Blocks 100/145/100 over bottom-board ends.
  EXPECT_TRUE(face.IsSolidAt(0.0, 0.0));
  EXPECT_TRUE(face.IsSolidAt(72 * kMm, 60 * kMm));
  EXPECT_FALSE(face.IsSolidAt(74 * kMm, 60 * kMm));
}

TEST(EurPalletFace, LongSideMatchesTheSpec) {
  const PalletFace& face = StandardEurPallet().Face(PalletSide::kLong);
  EXPECT_NEAR(face.width_m, 1200 * kMm, kTol);
  EXPECT_NEAR(face.height_m, 144 * kMm, kTol);
  for (const FaceRect& pocket : face.pockets) {
    EXPECT_NEAR(pocket.Width(), 382.5 * kMm, kTol);
    EXPECT_NEAR(pocket.Height(), 100 * kMm, kTol);
    EXPECT_NEAR(pocket.y_min, -50 * kMm, kTol);  // under the full-width deck board (0-22)
    EXPECT_NEAR(pocket.y_max, 50 * kMm, kTol);   // above the full-width bottom board (122-144)
  }
  EXPECT_NEAR(face.pockets[0].x_min, (-600 + 145) * kMm, kTol);
  EXPECT_NEAR(face.pockets[1].x_min, (-600 + 672.5) * kMm, kTol);
  EXPECT_TRUE(face.IsSolidAt(0.0, -60 * kMm));        // deck board
  EXPECT_TRUE(face.IsSolidAt(0.0, 0.0));              // middle block
  EXPECT_TRUE(face.IsSolidAt(-300 * kMm, 61 * kMm));  // bottom board
  EXPECT_FALSE(face.IsSolidAt(-300 * kMm, 0.0));      // left pocket
}

TEST(EurPalletFace, EdgesSeparateSolidFromVoid) {
  for (PalletSide side : {PalletSide::kShort, PalletSide::kLong}) {
    const PalletFace& face = StandardEurPallet().Face(side);
    ASSERT_FALSE(face.edges.empty());
    for (const FaceEdge& edge : face.edges) {
      const Eigen::Vector2d mid = (edge.a + edge.b) / 2;
      const Eigen::Vector2d solid = mid + edge.solid_side * 1e-4;
      const Eigen::Vector2d empty = mid - edge.solid_side * 1e-4;
      EXPECT_TRUE(face.IsSolidAt(solid.x(), solid.y())) << ToString(side);
      EXPECT_FALSE(face.IsSolidAt(empty.x(), empty.y())) << ToString(side);
    }
    // The solid surrounds each pocket on three sides at least (the blocks left and right, the
    // top deck; the bottom deck too on the long side), and an edge lies along each such side.
    for (const FaceRect& pocket : face.pockets) {
      const double mid_x = (pocket.x_min + pocket.x_max) / 2;
      const double mid_y = (pocket.y_min + pocket.y_max) / 2;
      struct Side {
        Eigen::Vector2d outside;
        bool vertical;
        double at;
      };
      const Side sides[4] = {{{pocket.x_min - 1e-3, mid_y}, true, pocket.x_min},
                             {{pocket.x_max + 1e-3, mid_y}, true, pocket.x_max},
                             {{mid_x, pocket.y_min - 1e-3}, false, pocket.y_min},
                             {{mid_x, pocket.y_max + 1e-3}, false, pocket.y_max}};
      int solid_sides = 0;
      for (int k = 0; k < 4; ++k) {
        const Side& side_k = sides[k];
        if (!face.IsSolidAt(side_k.outside.x(), side_k.outside.y())) {
          EXPECT_GE(k, 2) << "a pocket's left and right are blocks";
          continue;
        }
        ++solid_sides;
        bool on_edge = false;
        for (const FaceEdge& edge : face.edges) {
          const bool vertical = std::abs(edge.a.x() - edge.b.x()) < kTol;
          const double at = vertical ? edge.a.x() : edge.a.y();
          const Eigen::Vector2d mid = (edge.a + edge.b) / 2;
          const bool spans = vertical ? std::abs(mid.y() - mid_y) < pocket.Height()
                                      : std::abs(mid.x() - mid_x) < pocket.Width();
          on_edge |= vertical == side_k.vertical && std::abs(at - side_k.at) < kTol && spans;
        }
        EXPECT_TRUE(on_edge) << ToString(side) << " pocket side " << k;
      }
      EXPECT_GE(solid_sides, 3) << ToString(side);
    }
  }
}

}  // namespace
}  // namespace pallet
