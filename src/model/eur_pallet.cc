#include "pallet/model/eur_pallet.h"

#include <algorithm>
#include <array>
#include <functional>
#include <stdexcept>

namespace pallet {
namespace {

constexpr double kMetresPerMm = 1e-3;
// Grid lines closer than this are the same line (metres).
constexpr double kSameLineM = 1e-9;

Eigen::AlignedBox3d BoxMm(const IntervalMm& x, const IntervalMm& y, const IntervalMm& z) {
  return Eigen::AlignedBox3d(Eigen::Vector3d(x.begin, y.begin, z.begin) * kMetresPerMm,
                             Eigen::Vector3d(x.end, y.end, z.end) * kMetresPerMm);
}

Eigen::AlignedBox3d TransformBox(const Eigen::Isometry3d& target_from_source,
                                 const Eigen::AlignedBox3d& box) {
  Eigen::AlignedBox3d result;
  for (int corner = 0; corner < 8; ++corner) {
    result.extend(target_from_source *
                  box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(corner)));
  }
  return result;
}

std::vector<double> SortedUnique(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  std::vector<double> unique;
  for (double v : values) {
    if (unique.empty() || v - unique.back() > kSameLineM) unique.push_back(v);
  }
  return unique;
}

}  // namespace

const char* ToString(PalletSide side) { return side == PalletSide::kShort ? "short" : "long"; }

bool ParsePalletSide(const std::string& text, PalletSide* side) {
  if (text == "short") {
    *side = PalletSide::kShort;
    return true;
  }
  if (text == "long") {
    *side = PalletSide::kLong;
    return true;
  }
  return false;
}

const char* ToString(PartKind kind) {
  switch (kind) {
    case PartKind::kDeckBoard:
      return "deck_board";
    case PartKind::kStringerBoard:
      return "stringer_board";
    case PartKind::kBlock:
      return "block";
    case PartKind::kBottomBoard:
      return "bottom_board";
  }
  return "unknown";
}

bool PalletFace::IsSolidAt(double x_m, double y_m) const {
  return std::any_of(solid_rects.begin(), solid_rects.end(),
                     [&](const FaceRect& r) { return r.Contains(x_m, y_m); });
}

EurPalletModel::EurPalletModel(const EpalDimensions& d) : dimensions_(d) {
  const double t = d.board_thickness_mm;
  const IntervalMm full_length{0.0, d.length_mm};
  const IntervalMm full_width{0.0, d.width_mm};
  const IntervalMm bottom_z{0.0, t};
  const IntervalMm block_z{t, t + d.block_height_mm};
  const IntervalMm stringer_z{block_z.end, block_z.end + t};
  const IntervalMm deck_z{stringer_z.end, stringer_z.end + t};
  if (std::abs(deck_z.end - d.height_mm) > 1e-9) {
    throw std::invalid_argument(
        "EPAL dimensions: board and block heights do not add up to the height");
  }
  auto add = [this](PartKind kind, int index, const Eigen::AlignedBox3d& box) {
    body_parts_.push_back({kind, index, box});
  };
  for (size_t i = 0; i < d.deck_boards_y_mm.size(); ++i) {
    add(PartKind::kDeckBoard, static_cast<int>(i),
        BoxMm(full_length, d.deck_boards_y_mm[i], deck_z));
  }
  for (size_t i = 0; i < d.stringer_boards_x_mm.size(); ++i) {
    add(PartKind::kStringerBoard, static_cast<int>(i),
        BoxMm(d.stringer_boards_x_mm[i], full_width, stringer_z));
  }
  int block = 0;
  for (const IntervalMm& x : d.block_columns_x_mm) {
    for (const IntervalMm& y : d.block_rows_y_mm)
      add(PartKind::kBlock, block++, BoxMm(x, y, block_z));
  }
  for (size_t i = 0; i < d.bottom_boards_y_mm.size(); ++i) {
    add(PartKind::kBottomBoard, static_cast<int>(i),
        BoxMm(full_length, d.bottom_boards_y_mm[i], bottom_z));
  }
  short_face_ = BuildFace(PalletSide::kShort);
  long_face_ = BuildFace(PalletSide::kLong);
}

Eigen::Isometry3d EurPalletModel::BodyFromPallet(PalletSide side) const {
  // Columns are the pallet frame's axes in body coordinates; y is down (-Z) on both faces.
  Eigen::Matrix3d rotation;
  Eigen::Vector3d origin;
  const double origin_z = dimensions_.origin_height_mm * kMetresPerMm;
  if (side == PalletSide::kShort) {
    // The camera faces the X = 0 end and looks along +X; the face's right is -Y.
    rotation << 0, 0, 1,  //
        -1, 0, 0,         //
        0, -1, 0;
    origin = {0.0, dimensions_.width_mm * kMetresPerMm / 2, origin_z};
  } else {
    // The camera faces the Y = 0 side and looks along +Y; the face's right is +X.
    rotation << 1, 0, 0,  //
        0, 0, 1,          //
        0, -1, 0;
    origin = {dimensions_.length_mm * kMetresPerMm / 2, 0.0, origin_z};
  }
  Eigen::Isometry3d body_from_pallet = Eigen::Isometry3d::Identity();
  body_from_pallet.linear() = rotation;
  body_from_pallet.translation() = origin;
  return body_from_pallet;
}

double EurPalletModel::DepthM(PalletSide side) const {
  return (side == PalletSide::kShort ? dimensions_.length_mm : dimensions_.width_mm) * kMetresPerMm;
}

namespace {

// The face's pockets, left then right: the connected voids of the grid (cell edges xs, ys; cells
// `solid` row by row) that reach into the block layer (between block_y_min and block_y_max).
// Throws std::logic_error unless there are exactly two, each a rectangle.
std::array<FaceRect, 2> FindPockets(const std::vector<double>& xs, const std::vector<double>& ys,
                                    const std::vector<char>& solid, double block_y_min,
                                    double block_y_max) {
  const int nx = static_cast<int>(xs.size()) - 1;
  const int ny = static_cast<int>(ys.size()) - 1;
  std::vector<int> component(nx * ny, -1);
  std::vector<FaceRect> pockets;
  for (int start = 0; start < nx * ny; ++start) {
    if (solid[start] || component[start] >= 0) continue;
    const int id = static_cast<int>(pockets.size());
    FaceRect extent{1e9, 1e9, -1e9, -1e9};
    bool in_block_layer = false;
    double area = 0.0;
    std::vector<int> stack{start};
    component[start] = id;
    while (!stack.empty()) {
      const int cell = stack.back();
      stack.pop_back();
      const int i = cell % nx, j = cell / nx;
      extent = {std::min(extent.x_min, xs[i]), std::min(extent.y_min, ys[j]),
                std::max(extent.x_max, xs[i + 1]), std::max(extent.y_max, ys[j + 1])};
      area += (xs[i + 1] - xs[i]) * (ys[j + 1] - ys[j]);
      const double cy = (ys[j] + ys[j + 1]) / 2;
      in_block_layer |= cy > block_y_min && cy < block_y_max;
      const int neighbours[4][2] = {{i - 1, j}, {i + 1, j}, {i, j - 1}, {i, j + 1}};
      for (const auto& n : neighbours) {
        if (n[0] < 0 || n[1] < 0 || n[0] >= nx || n[1] >= ny) continue;
        const int next = n[1] * nx + n[0];
        if (!solid[next] && component[next] < 0) {
          component[next] = id;
          stack.push_back(next);
        }
      }
    }
    pockets.push_back(extent);
    if (!in_block_layer) {
      pockets.back().x_min = pockets.back().x_max;  // not a pocket: mark empty
    } else if (std::abs(area - extent.Width() * extent.Height()) > 1e-12) {
      throw std::logic_error("EPAL model: a pocket of the face is not a rectangle");
    }
  }
  pockets.erase(std::remove_if(pockets.begin(), pockets.end(),
                               [](const FaceRect& r) { return r.Width() <= 0.0; }),
                pockets.end());
  if (pockets.size() != 2) {
    throw std::logic_error("EPAL model: a face must have exactly two pockets");
  }
  std::sort(pockets.begin(), pockets.end(),
            [](const FaceRect& a, const FaceRect& b) { return a.x_min < b.x_min; });
  return {pockets[0], pockets[1]};
}

}  // namespace

PalletFace EurPalletModel::BuildFace(PalletSide side) const {
  PalletFace face;
  face.side = side;
  const Eigen::Isometry3d pallet_from_body = BodyFromPallet(side).inverse();
  Eigen::AlignedBox3d all;
  for (const PalletPart& part : body_parts_) {
    face.parts.push_back({part.kind, part.index, TransformBox(pallet_from_body, part.box)});
    all.extend(face.parts.back().box);
  }
  face.bounds = {all.min().x(), all.min().y(), all.max().x(), all.max().y()};
  face.width_m = face.bounds.Width();
  face.height_m = face.bounds.Height();

  // The front parts are those that touch the face plane z = 0.
  double block_y_min = 1e9, block_y_max = -1e9;
  for (size_t i = 0; i < face.parts.size(); ++i) {
    const Eigen::AlignedBox3d& box = face.parts[i].box;
    if (box.min().z() > kSameLineM) continue;
    face.solid_rects.push_back({box.min().x(), box.min().y(), box.max().x(), box.max().y()});
    face.solid_part_indices.push_back(static_cast<int>(i));
    if (face.parts[i].kind == PartKind::kBlock) {
      block_y_min = std::min(block_y_min, box.min().y());
      block_y_max = std::max(block_y_max, box.max().y());
    }
  }

  // A grid whose lines are every edge of a front part: each cell is wholly solid or void.
  std::vector<double> xs{face.bounds.x_min, face.bounds.x_max};
  std::vector<double> ys{face.bounds.y_min, face.bounds.y_max};
  for (const FaceRect& r : face.solid_rects) {
    xs.insert(xs.end(), {r.x_min, r.x_max});
    ys.insert(ys.end(), {r.y_min, r.y_max});
  }
  xs = SortedUnique(xs);
  ys = SortedUnique(ys);
  const int nx = static_cast<int>(xs.size()) - 1;
  const int ny = static_cast<int>(ys.size()) - 1;
  std::vector<char> solid(nx * ny);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      solid[j * nx + i] = face.IsSolidAt((xs[i] + xs[i + 1]) / 2, (ys[j] + ys[j + 1]) / 2);
    }
  }
  auto solid_at = [&](int i, int j) {
    return i >= 0 && j >= 0 && i < nx && j < ny && solid[j * nx + i];
  };

  // Pockets: the connected voids that reach into the block layer.
  face.pockets = FindPockets(xs, ys, solid, block_y_min, block_y_max);

  // Edges: cell boundaries with solid on exactly one side, merged along their line.
  auto add_edge = [&face](Eigen::Vector2d a, Eigen::Vector2d b, Eigen::Vector2d solid_side) {
    if (!face.edges.empty()) {
      FaceEdge& last = face.edges.back();
      if (last.solid_side == solid_side && (last.b - a).norm() < kSameLineM) {
        last.b = b;
        return;
      }
    }
    face.edges.push_back({a, b, solid_side});
  };
  for (int j = 0; j <= ny; ++j) {  // horizontal boundaries at y = ys[j]
    for (int i = 0; i < nx; ++i) {
      const bool above = solid_at(i, j - 1), below = solid_at(i, j);
      if (above == below) continue;
      add_edge({xs[i], ys[j]}, {xs[i + 1], ys[j]}, {0.0, below ? 1.0 : -1.0});
    }
  }
  for (int i = 0; i <= nx; ++i) {  // vertical boundaries at x = xs[i]
    for (int j = 0; j < ny; ++j) {
      const bool left = solid_at(i - 1, j), right = solid_at(i, j);
      if (left == right) continue;
      add_edge({xs[i], ys[j]}, {xs[i], ys[j + 1]}, {right ? 1.0 : -1.0, 0.0});
    }
  }
  return face;
}

const EurPalletModel& StandardEurPallet() {
  static const EurPalletModel model;
  return model;
}

}  // namespace pallet
