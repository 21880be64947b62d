// The pockets and the coarse pose: the window's pixels cast onto the face plane, their occupancy
// correlated with the face of the EPAL model; and the probe that tells a blocked pocket from an
// open one.
#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <sstream>
#include <tuple>

#include <opencv2/imgproc.hpp>

#include "locate_internal.h"

namespace pallet::locate {
namespace {

// The plane's own 2D frame: origin where the ray through the expected centre meets the plane,
// ex along the camera's x projected onto the plane, ey = normal x ex (down).
struct PlaneFrame {
  Eigen::Vector3d origin, ex, ey, normal;
};

PlaneFrame MakePlaneFrame(const Plane& plane, const Eigen::Vector3d& expected) {
  PlaneFrame frame;
  frame.normal = plane.normal;
  const Eigen::Vector3d ray = expected / expected.z();
  frame.origin = ray * (plane.distance_m / plane.normal.dot(ray));
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX();
  frame.ex = (x - x.dot(plane.normal) * plane.normal).normalized();
  frame.ey = plane.normal.cross(frame.ex);
  return frame;
}

// Per cell of the plane's grid: pixels on the plane, and all pixels (on, seen through, unknown).
struct Occupancy {
  double cell_m = 0.0;
  double half_width_m = 0.0, half_height_m = 0.0;  // the grid spans +-half around the origin
  cv::Mat on, total;                               // CV_32F
  cv::Mat behind;  // CV_32F: of `total`, the samples measured behind the plane (seen through it)
  cv::Point2d CellCenter(int i, int j) const {
    return {-half_width_m + (i + 0.5) * cell_m, -half_height_m + (j + 0.5) * cell_m};
  }
};

Occupancy CastOntoPlane(const FaceTemplateOptions& o, double on_plane_m, const Camera& camera,
                        const OrganizedCloud& cloud, const Plane& plane, const PlaneFrame& frame,
                        double half_width_m, double half_height_m, const PhotoEvidence* photo) {
  Occupancy occ;
  occ.cell_m = o.cell_mm / 1000.0;
  const int nx = static_cast<int>(std::ceil(2 * half_width_m / occ.cell_m));
  const int ny = static_cast<int>(std::ceil(2 * half_height_m / occ.cell_m));
  occ.half_width_m = nx * occ.cell_m / 2;
  occ.half_height_m = ny * occ.cell_m / 2;
  occ.on = cv::Mat::zeros(ny, nx, CV_32F);
  occ.total = cv::Mat::zeros(ny, nx, CV_32F);
  occ.behind = cv::Mat::zeros(ny, nx, CV_32F);
  // About two samples per cell along each axis (every other pixel at least).
  const double cell_px = occ.cell_m * camera.f / frame.origin.z();
  const int step = std::max(2, static_cast<int>(cell_px / 2));
  const double void_m = o.void_depth_mm / 1000.0;
  const cv::Rect roi = cloud.roi_px;
  for (int y = 0; y < roi.height; y += step) {
    const cv::Vec3f* p = cloud.points_m.ptr<cv::Vec3f>(y);
    const uint8_t* valid = cloud.valid.ptr<uint8_t>(y);
    for (int x = 0; x < roi.width; x += step) {
      const Eigen::Vector3d ray = camera.Ray(roi.x + x, roi.y + y);
      const double along = plane.normal.dot(ray);
      if (along <= 1e-6) continue;
      const Eigen::Vector3d rel = ray * (plane.distance_m / along) - frame.origin;
      const int i =
          static_cast<int>(std::floor((rel.dot(frame.ex) + occ.half_width_m) / occ.cell_m));
      const int j =
          static_cast<int>(std::floor((rel.dot(frame.ey) + occ.half_height_m) / occ.cell_m));
      if (i < 0 || j < 0 || i >= nx || j >= ny) continue;
      if (valid[x]) {
        const double h = plane.SignedDistance({p[x][0], p[x][1], p[x][2]});
        if (std::abs(h) <= on_plane_m) {
          occ.on.at<float>(j, i) += 1.0f;
        } else if (h < void_m) {
          continue;  // just behind or in front of the plane: neither face nor void
        } else {
          occ.behind.at<float>(j, i) += 1.0f;
        }
      } else if (photo != nullptr && PhotoConsistent(*photo, roi.x + x, roi.y + y,
                                                     camera.fb * along / plane.distance_m)) {
        // (The plane's disparity at the pixel: f b / depth, the depth distance / (n . ray).)
        occ.on.at<float>(j, i) += 1.0f;
      }
      occ.total.at<float>(j, i) += 1.0f;  // on the plane, seen through it, or unknown
    }
  }
  return occ;
}

// The face's template on cells of `cell_m` centred on the face's origin: +1 solid, -1 void inside
// the face's bounds, 0 outside, by the share of each cell (4 x 4 samples).
cv::Mat FaceTemplate(const PalletFace& face, double cell_m, int* kx, int* ky) {
  *kx = static_cast<int>(std::ceil(face.width_m / 2 / cell_m));
  *ky = static_cast<int>(std::ceil(face.height_m / 2 / cell_m));
  cv::Mat t(2 * *ky + 1, 2 * *kx + 1, CV_32F);
  const int n = 4;
  for (int j = 0; j < t.rows; ++j) {
    for (int i = 0; i < t.cols; ++i) {
      double sum = 0.0;
      for (int sj = 0; sj < n; ++sj) {
        for (int si = 0; si < n; ++si) {
          const double x = (i - *kx + (si + 0.5) / n - 0.5) * cell_m;
          const double y = (j - *ky + (sj + 0.5) / n - 0.5) * cell_m;
          if (!face.bounds.Contains(x, y)) continue;
          sum += face.IsSolidAt(x, y) ? 1.0 : -1.0;
        }
      }
      t.at<float>(j, i) = static_cast<float>(sum / (n * n));
    }
  }
  return t;
}

// FaceTemplate, built once per face and cell size (the model's faces live as long as the
// program); safe to call from several threads.
const cv::Mat& CachedFaceTemplate(const PalletFace& face, double cell_m, int* kx, int* ky) {
  struct Entry {
    cv::Mat templ;
    int kx = 0, ky = 0;
  };
  // Keyed by what the template is made of, not by the face's address: a model given in the
  // options may be freed and another one built at the same address.
  std::vector<double> key = {cell_m, static_cast<double>(face.side), face.width_m, face.height_m};
  for (const FaceRect& r : face.solid_rects)
    key.insert(key.end(), {r.x_min, r.y_min, r.x_max, r.y_max});
  for (const FaceRect& r : face.pockets)
    key.insert(key.end(), {r.x_min, r.y_min, r.x_max, r.y_max});
  static std::mutex mutex;
  static std::map<std::vector<double>, Entry> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(key);
  if (it == cache.end()) {
    Entry entry;
    entry.templ = FaceTemplate(face, cell_m, &entry.kx, &entry.ky);
    it = cache.emplace(std::move(key), entry).first;
  }
  *kx = it->second.kx;
  *ky = it->second.ky;
  return it->second.templ;
}

// The shares of on-plane samples and of samples seen behind the plane over the cells whose
// centres lie in `rect` (face coordinates relative to the face centre at grid position
// `center`); the rest is unknown (not measured).
struct PartShares {
  double on = 0.0, behind = 0.0;
};

PartShares Shares(const Occupancy& occ, const cv::Point2d& center, const FaceRect& rect) {
  double on = 0.0, behind = 0.0, total = 0.0;
  // The cells whose centres may lie in the rectangle (a cell of margin; Contains decides).
  auto first = [&](double lo, double half) {
    return static_cast<int>(std::floor((lo + half) / occ.cell_m - 0.5)) - 1;
  };
  auto last = [&](double hi, double half) {
    return static_cast<int>(std::ceil((hi + half) / occ.cell_m - 0.5)) + 1;
  };
  const int i0 = std::max(0, first(center.x + rect.x_min, occ.half_width_m));
  const int i1 = std::min(occ.on.cols - 1, last(center.x + rect.x_max, occ.half_width_m));
  const int j0 = std::max(0, first(center.y + rect.y_min, occ.half_height_m));
  const int j1 = std::min(occ.on.rows - 1, last(center.y + rect.y_max, occ.half_height_m));
  for (int j = j0; j <= j1; ++j) {
    for (int i = i0; i <= i1; ++i) {
      const cv::Point2d c = occ.CellCenter(i, j) - center;
      if (!rect.Contains(c.x, c.y)) continue;
      on += occ.on.at<float>(j, i);
      behind += occ.behind.at<float>(j, i);
      total += occ.total.at<float>(j, i);
    }
  }
  if (total <= 0) return {};
  return {on / total, behind / total};
}

double Fill(const Occupancy& occ, const cv::Point2d& center, const FaceRect& rect) {
  return Shares(occ, center, rect).on;
}

// How far, in cells, the fine search reaches around the coarse peak: a coarse cell (two cells)
// holds the true peak within one cell of its centre, its neighbours' template shifts blur that by
// about another, and one more cell keeps a peak at the coarse search's rounding from the edge.
constexpr int kFineSearchCells = 3;

// The template's best position on the fine cells within [i_lo, i_hi] x [j_lo, j_hi] (top-left
// indices) and kFineSearchCells of `coarse_center` (grid metres), with its score, pose and fills.
struct FacePlacement {
  cv::Point2d center;  // grid metres
  double score = 0.0;
  double solid_fill = 0.0, block_fill = 0.0;
  // Seen behind the plane: on the weakest block, and over the solid parts.
  double block_behind = 0.0, solid_behind = 0.0;
  std::array<double, 2> pocket_fill{0.0, 0.0};
};

FacePlacement PlaceFace(const FaceTemplateOptions& o, const PalletFace& face, const Occupancy& occ,
                        const cv::Mat& signed_occ, const cv::Mat& templ, int kx, int ky,
                        const cv::Point2d& coarse_center, int i_lo, int i_hi, int j_lo, int j_hi) {
  const double cell = occ.cell_m;
  const int i_c =
      static_cast<int>(std::lround((coarse_center.x + occ.half_width_m) / cell - 0.5)) - kx;
  const int j_c =
      static_cast<int>(std::lround((coarse_center.y + occ.half_height_m) / cell - 0.5)) - ky;
  const int fi_lo = std::clamp(i_c - kFineSearchCells, i_lo, i_hi);
  const int fi_hi = std::clamp(i_c + kFineSearchCells, i_lo, i_hi);
  const int fj_lo = std::clamp(j_c - kFineSearchCells, j_lo, j_hi);
  const int fj_hi = std::clamp(j_c + kFineSearchCells, j_lo, j_hi);
  cv::Mat correlation;
  cv::matchTemplate(
      signed_occ(cv::Rect(fi_lo, fj_lo, templ.cols + fi_hi - fi_lo, templ.rows + fj_hi - fj_lo)),
      templ, correlation, cv::TM_CCORR);
  double best = 0.0;
  cv::Point peak;
  cv::minMaxLoc(correlation, nullptr, &best, nullptr, &peak);
  auto at = [&correlation](int j, int i) {
    i = std::clamp(i, 0, correlation.cols - 1);
    j = std::clamp(j, 0, correlation.rows - 1);
    return static_cast<double>(correlation.at<float>(j, i));
  };
  const double di = ParabolaPeakOffset(at(peak.y, peak.x - 1), best, at(peak.y, peak.x + 1));
  const double dj = ParabolaPeakOffset(at(peak.y - 1, peak.x), best, at(peak.y + 1, peak.x));
  peak += cv::Point(fi_lo, fj_lo);
  FacePlacement placement;
  placement.center = {(peak.x + kx + 0.5 + di) * cell - occ.half_width_m,
                      (peak.y + ky + 0.5 + dj) * cell - occ.half_height_m};
  placement.score = best / std::max(1e-9, cv::norm(templ, cv::NORM_L1));
  // The checks: every block and the face as a whole on the plane, the pockets not.
  const double inset = cell / 2;
  double on = 0.0, behind = 0.0, total = 0.0;
  placement.block_fill = 1.0;
  for (size_t k = 0; k < face.solid_rects.size(); ++k) {
    const FaceRect rect = face.solid_rects[k].Inset(inset);
    if (rect.Width() <= 0 || rect.Height() <= 0) continue;
    const PartShares part = Shares(occ, placement.center, rect);
    on += part.on * rect.Width() * rect.Height();
    behind += part.behind * rect.Width() * rect.Height();
    total += rect.Width() * rect.Height();
    if (face.parts[face.solid_part_indices[k]].kind == PartKind::kBlock &&
        part.on < placement.block_fill) {
      placement.block_fill = part.on;
      placement.block_behind = part.behind;
    }
  }
  placement.solid_fill = total > 0 ? on / total : 0.0;
  placement.solid_behind = total > 0 ? behind / total : 0.0;
  for (int p = 0; p < 2; ++p) {
    placement.pocket_fill[p] =
        Fill(occ, placement.center, face.pockets[p].Inset(o.pocket_inset_mm / 1000.0));
  }
  return placement;
}

// The correlation on cells twice as large (coarse to fine): its scores over the grid, and each
// coarse position's centre (grid metres).
struct CoarseMatch {
  cv::Mat scores;  // CV_32F; empty where the template does not fit the grid
  int kx2 = 0, ky2 = 0;
  double cell = 0.0, half_width_m = 0.0, half_height_m = 0.0;
  cv::Point2d Position(int i2, int j2) const {
    return cv::Point2d((i2 + kx2 + 0.5) * 2 * cell - half_width_m,
                       (j2 + ky2 + 0.5) * 2 * cell - half_height_m);
  }
};

CoarseMatch MatchCoarse(const PalletFace& face, const Occupancy& occ, const cv::Mat& signed_occ) {
  CoarseMatch c;
  c.cell = occ.cell_m;
  c.half_width_m = occ.half_width_m;
  c.half_height_m = occ.half_height_m;
  const cv::Mat& templ2 = CachedFaceTemplate(face, 2 * c.cell, &c.kx2, &c.ky2);
  cv::Mat occ2;
  const cv::Rect even(0, 0, signed_occ.cols & ~1, signed_occ.rows & ~1);
  cv::resize(signed_occ(even), occ2, cv::Size(even.width / 2, even.height / 2), 0, 0,
             cv::INTER_AREA);
  if (templ2.cols <= occ2.cols && templ2.rows <= occ2.rows) {
    cv::matchTemplate(occ2, templ2, c.scores, cv::TM_CCORR);
  }
  return c;
}

// The coarse peak within the search range (+-range_x, +-range_y about the grid's centre), grid
// metres; (0, 0) where there is none.
cv::Point2d CoarsePeak(const CoarseMatch& c, double range_x, double range_y) {
  if (c.scores.empty()) return cv::Point2d(0.0, 0.0);
  // The same range at the coarse cells.
  auto coarse_index = [&](double centre_m, double half_m, int k) {
    return (centre_m + half_m) / (2 * c.cell) - 0.5 - k;
  };
  const int ci_lo =
      std::max(0, static_cast<int>(std::ceil(coarse_index(-range_x, c.half_width_m, c.kx2))));
  const int ci_hi =
      std::min(c.scores.cols - 1,
               static_cast<int>(std::floor(coarse_index(range_x, c.half_width_m, c.kx2))));
  const int cj_lo =
      std::max(0, static_cast<int>(std::ceil(coarse_index(-range_y, c.half_height_m, c.ky2))));
  const int cj_hi =
      std::min(c.scores.rows - 1,
               static_cast<int>(std::floor(coarse_index(range_y, c.half_height_m, c.ky2))));
  if (ci_hi < ci_lo || cj_hi < cj_lo) return cv::Point2d(0.0, 0.0);
  cv::Point peak2;
  cv::minMaxLoc(c.scores(cv::Rect(ci_lo, cj_lo, ci_hi - ci_lo + 1, cj_hi - cj_lo + 1)), nullptr,
                nullptr, nullptr, &peak2);
  return c.Position(peak2.x + ci_lo, peak2.y + cj_lo);
}

// A second face of the same side: the best coarse position whose face does not overlap the
// first's, placed on the fine cells, that passes the same limits as a face.
bool SecondFace(const FaceTemplateOptions& o, const PalletFace& face, const Occupancy& occ,
                const cv::Mat& signed_occ, const cv::Mat& templ, int kx, int ky,
                const CoarseMatch& coarse, const FacePlacement& first, FacePlacement* second) {
  const double cell = occ.cell_m;
  double best = 0.0;
  cv::Point best_at(-1, -1);
  for (int j2 = 0; j2 < coarse.scores.rows; ++j2) {
    for (int i2 = 0; i2 < coarse.scores.cols; ++i2) {
      const cv::Point2d c = coarse.Position(i2, j2);
      if (std::abs(c.x - first.center.x) < face.width_m - 2 * cell &&
          std::abs(c.y - first.center.y) < face.height_m - 2 * cell) {
        continue;
      }
      const double value = coarse.scores.at<float>(j2, i2);
      if (value > best) {
        best = value;
        best_at = {i2, j2};
      }
    }
  }
  if (best_at.x < 0) return false;
  const int n_i = signed_occ.cols - templ.cols + 1, n_j = signed_occ.rows - templ.rows + 1;
  *second = PlaceFace(o, face, occ, signed_occ, templ, kx, ky,
                      coarse.Position(best_at.x, best_at.y), 0, n_i - 1, 0, n_j - 1);
  const bool overlaps = std::abs(second->center.x - first.center.x) < face.width_m - cell &&
                        std::abs(second->center.y - first.center.y) < face.height_m - cell;
  return !overlaps && second->score >= o.min_match_score && second->block_fill >= o.min_part_fill &&
         second->solid_fill >= o.min_part_fill && second->pocket_fill[0] <= o.max_pocket_fill &&
         second->pocket_fill[1] <= o.max_pocket_fill;
}

}  // namespace

FaceMatch MatchFaceTemplate(const FaceTemplateOptions& o, const FacePlaneOptions& plane_o,
                            const EnvelopeOptions& envelope, const PalletFace& face,
                            const Camera& camera, const OrganizedCloud& cloud, const Plane& plane,
                            const Eigen::Vector3d& expected, const PhotoEvidence* photo) {
  FaceMatch match;
  const PlaneFrame frame = MakePlaneFrame(plane, expected);
  const double beyond = o.search_beyond_envelope_mm / 1000.0;
  const double range_x = envelope.MaxLateralMm() / 1000.0 + beyond;
  const double range_y = envelope.MaxVerticalMm() / 1000.0 + beyond;
  const double cell = o.cell_mm / 1000.0;
  double half_width = face.width_m / 2 + range_x + 2 * cell;
  double half_height = face.height_m / 2 + range_y + 2 * cell;
  if (o.report_second_pallet) {
    // The grid covers the whole window, where a second face may be (at most
    // second_pallet_reach_mm each way).
    const double reach_m = o.second_pallet_reach_mm / 1000.0;
    const cv::Rect roi = cloud.roi_px;
    for (const cv::Point corner :
         {roi.tl(), roi.br(), cv::Point(roi.x, roi.br().y), cv::Point(roi.br().x, roi.y)}) {
      const Eigen::Vector3d ray = camera.Ray(corner.x, corner.y);
      const double along = plane.normal.dot(ray);
      if (along <= 1e-6) continue;
      const Eigen::Vector3d rel = ray * (plane.distance_m / along) - frame.origin;
      half_width = std::max(half_width, std::min(reach_m, std::abs(rel.dot(frame.ex)) + cell));
      half_height = std::max(half_height, std::min(reach_m, std::abs(rel.dot(frame.ey)) + cell));
    }
  }
  const Occupancy occ = CastOntoPlane(o, plane_o.on_plane_mm / 1000.0, camera, cloud, plane, frame,
                                      half_width, half_height, photo);

  // Occupancy in [-1, 1]: +1 all on the plane, -1 all seen through or unknown, 0 no pixel.
  cv::Mat signed_occ(occ.on.size(), CV_32F);
  for (int j = 0; j < occ.on.rows; ++j) {
    for (int i = 0; i < occ.on.cols; ++i) {
      const float total = occ.total.at<float>(j, i);
      signed_occ.at<float>(j, i) = total > 0 ? 2.0f * occ.on.at<float>(j, i) / total - 1.0f : 0.0f;
    }
  }
  int kx = 0, ky = 0;
  const cv::Mat& templ = CachedFaceTemplate(face, cell, &kx, &ky);
  if (templ.cols > signed_occ.cols || templ.rows > signed_occ.rows) {
    match.why = "the face's template does not fit the search window";
    return match;
  }
  // Top-left template positions whose centres lie within the search range.
  const int n_i = signed_occ.cols - templ.cols + 1, n_j = signed_occ.rows - templ.rows + 1;
  const int i_lo =
      std::max(0, static_cast<int>(std::ceil((occ.half_width_m - range_x) / cell - 0.5)) - kx);
  const int i_hi = std::min(
      n_i - 1, static_cast<int>(std::floor((occ.half_width_m + range_x) / cell - 0.5)) - kx);
  const int j_lo =
      std::max(0, static_cast<int>(std::ceil((occ.half_height_m - range_y) / cell - 0.5)) - ky);
  const int j_hi = std::min(
      n_j - 1, static_cast<int>(std::floor((occ.half_height_m + range_y) / cell - 0.5)) - ky);
  if (i_hi < i_lo || j_hi < j_lo) {
    match.why = "the face's template does not fit the search window";
    return match;
  }
  // Coarse to fine: the correlation on cells twice as large over the whole range, then on the
  // cells themselves within kFineSearchCells of the coarse peak.
  const CoarseMatch coarse = MatchCoarse(face, occ, signed_occ);
  const cv::Point2d coarse_center = CoarsePeak(coarse, range_x, range_y);
  const FacePlacement first =
      PlaceFace(o, face, occ, signed_occ, templ, kx, ky, coarse_center, i_lo, i_hi, j_lo, j_hi);
  match.score = first.score;
  match.solid_fill = first.solid_fill;
  match.block_fill = first.block_fill;
  match.block_behind = first.block_behind;
  match.solid_behind = first.solid_behind;
  match.pocket_fill = first.pocket_fill;
  Eigen::Matrix3d rotation;
  rotation.col(0) = frame.ex;
  rotation.col(1) = frame.ey;
  rotation.col(2) = frame.normal;
  auto pose_at = [&](const cv::Point2d& center) {
    Pose pose = Pose::Identity();
    pose.linear() = rotation;
    pose.translation() = frame.origin + center.x * frame.ex + center.y * frame.ey;
    return pose;
  };
  match.camera_from_pallet = pose_at(first.center);
  match.matched = true;
  // A face beyond the search range is found at its edge, not where it is.
  match.at_search_edge =
      std::abs(first.center.x) >= range_x - cell || std::abs(first.center.y) >= range_y - cell;

  // A second face: the best coarse position whose face does not overlap the first's.
  if (o.report_second_pallet && !coarse.scores.empty()) {
    FacePlacement second;
    if (SecondFace(o, face, occ, signed_occ, templ, kx, ky, coarse, first, &second)) {
      match.second_found = true;
      match.second_score = second.score;
      match.second_camera_from_pallet = pose_at(second.center);
    }
  }
  return match;
}

}  // namespace pallet::locate
