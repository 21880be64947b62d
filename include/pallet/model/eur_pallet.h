#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pallet {

// Which face of the pallet the camera looks at: the short side is 800 mm wide, the long side
// 1200 mm.
enum class PalletSide { kShort, kLong };

const char* ToString(PalletSide side);
// Parses "short" or "long"; returns false for anything else.
bool ParsePalletSide(const std::string& text, PalletSide* side);

// A closed interval [begin, end] in millimetres.
struct IntervalMm {
  double begin = 0.0;
  double end = 0.0;
  double Length() const { return end - begin; }
};

// Every dimension of the EPAL 1 pallet (EN 13698-1), in millimetres, in the pallet's body
// coordinates: X along the 1200 mm length, Y along the 800 mm width, Z up from the underside.
// Nothing else in the product types a pallet dimension; the renderer and the detector both build
// from this one model.
struct EpalDimensions {
  double length_mm = 1200.0;
  double width_mm = 800.0;
  double height_mm = 144.0;
  double board_thickness_mm = 22.0;
  double block_height_mm = 78.0;
  // The 5 top deck boards, 1200 long, across the width (Y).
  std::vector<IntervalMm> deck_boards_y_mm = {
      {0.0, 145.0}, {186.25, 286.25}, {327.5, 472.5}, {513.75, 613.75}, {655.0, 800.0}};
  // The 3 stringer boards under the deck, 800 long, along the length (X).
  std::vector<IntervalMm> stringer_boards_x_mm = {{0.0, 145.0}, {527.5, 672.5}, {1055.0, 1200.0}};
  // The 9 blocks stand at every (X, Y) pair of these: 145 along X, 100 or 145 along Y.
  std::vector<IntervalMm> block_columns_x_mm = {{0.0, 145.0}, {527.5, 672.5}, {1055.0, 1200.0}};
  std::vector<IntervalMm> block_rows_y_mm = {{0.0, 100.0}, {327.5, 472.5}, {700.0, 800.0}};
  // The 3 bottom boards, 1200 long, across the width (Y).
  std::vector<IntervalMm> bottom_boards_y_mm = {{0.0, 100.0}, {327.5, 472.5}, {700.0, 800.0}};
  // The pallet frame's origin is this far above the underside (mid-height of the face).
  double origin_height_mm = 72.0;
};

enum class PartKind { kDeckBoard, kStringerBoard, kBlock, kBottomBoard };
const char* ToString(PartKind kind);

// One of the 20 parts, an axis-aligned box in the frame it is given in (metres).
struct PalletPart {
  PartKind kind = PartKind::kBlock;
  int index = 0;  // 0-based among the parts of its kind
  Eigen::AlignedBox3d box;
};

// An axis-aligned rectangle on the face, in the pallet frame's x (right) and y (down), metres.
struct FaceRect {
  double x_min = 0.0, y_min = 0.0, x_max = 0.0, y_max = 0.0;
  double Width() const { return x_max - x_min; }
  double Height() const { return y_max - y_min; }
  Eigen::Vector2d Center() const { return {(x_min + x_max) / 2, (y_min + y_max) / 2}; }
  // The rectangle shrunk by `d` on every side (grown for a negative d).
  FaceRect Inset(double d) const { return {x_min + d, y_min + d, x_max - d, y_max - d}; }
  bool Contains(double x, double y) const {
    return x >= x_min && x <= x_max && y >= y_min && y <= y_max;
  }
};

// A straight boundary on the face between solid wood and a void (or the outside), from `a` to
// `b` in the face's x/y (metres). `solid_side` is the unit normal in the face plane pointing from
// the boundary into the solid part.
struct FaceEdge {
  Eigen::Vector2d a;
  Eigen::Vector2d b;
  Eigen::Vector2d solid_side;
};

// One face of the pallet as the camera sees it, derived from the 3D model in the pallet frame
// (SPEC §2): origin at the centre of the face's bounding rectangle, x to the right, y down, z
// into the pallet. The face plane is z = 0.
struct PalletFace {
  PalletSide side = PalletSide::kShort;
  double width_m = 0.0;
  double height_m = 0.0;
  // The bounding rectangle: x in [-width/2, width/2], y in [-height/2, height/2].
  FaceRect bounds;
  // All 20 parts in this pallet frame.
  std::vector<PalletPart> parts;
  // The rectangles of the parts that touch the face plane, one per such part, with its index in
  // `parts`.
  std::vector<FaceRect> solid_rects;
  std::vector<int> solid_part_indices;
  // The two fork pockets, left then right: the voids of the face that reach into the block layer.
  std::array<FaceRect, 2> pockets;
  // The solid/void boundaries, merged into maximal straight segments.
  std::vector<FaceEdge> edges;

  // True when (x, y) on the face plane lies on a solid part (boundaries count as solid).
  bool IsSolidAt(double x_m, double y_m) const;
};

// The EPAL pallet as a 3D model: its parts in body coordinates and both faces derived from them.
class EurPalletModel {
 public:
  explicit EurPalletModel(const EpalDimensions& dimensions = EpalDimensions());

  const EpalDimensions& dimensions() const { return dimensions_; }
  // The 20 parts in body coordinates (metres): X along the length, Y across, Z up.
  const std::vector<PalletPart>& body_parts() const { return body_parts_; }
  // body_from_pallet for a face: maps points in that face's pallet frame into body coordinates.
  Eigen::Isometry3d BodyFromPallet(PalletSide side) const;
  const PalletFace& Face(PalletSide side) const {
    return side == PalletSide::kShort ? short_face_ : long_face_;
  }
  // The depth of the pallet behind a face (along the pallet frame's z), metres.
  double DepthM(PalletSide side) const;

 private:
  PalletFace BuildFace(PalletSide side) const;

  EpalDimensions dimensions_;
  std::vector<PalletPart> body_parts_;
  PalletFace short_face_;
  PalletFace long_face_;
};

// The model with the standard's dimensions, built once.
const EurPalletModel& StandardEurPallet();

}  // namespace pallet
