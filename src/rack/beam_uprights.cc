// The uprights beside the slot: once the beam is found, on each side the column of slots punched
// in the upright's front face nearest the slot (matched in both images at an upright's depth, and
// repeating up the face), the front face's inner corner beside it (a step in grey level along
// the whole band, in both images on the face's plane), and the free width between the two.
#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "beam_internal.h"

namespace pallet::beam_internal {
namespace {

// The rectified images' horizontal steps over two columns, (L(u+1) + L(u+2) - L(u-1) - L(u-2))
// / 2 on the 8-bit scale, on the rows rectified.
struct StepImages {
  cv::Mat left, right;
  const cv::Mat& left_grey;  // the rectified images themselves
  const cv::Mat& right_grey;
};

cv::Mat Steps(const cv::Mat& image, cv::Range rows, double scale) {
  const cv::Mat kernel = (cv::Mat_<float>(1, 5) << -0.5f, -0.5f, 0.0f, 0.5f, 0.5f);
  cv::Mat out(image.size(), CV_32F);  // only the rows read are set (and read)
  cv::filter2D(image.rowRange(rows), out.rowRange(rows), CV_32F, kernel * scale, cv::Point(-1, -1),
               0, cv::BORDER_REPLICATE);
  return out;
}

// A float image's value at a sub-pixel column of a row (linear interpolation), NaN off the image.
double RowAt(const cv::Mat& image, int v, double u) {
  const int i = static_cast<int>(std::floor(u));
  if (i < 2 || i + 3 >= image.cols) return std::nan("");
  const double w = u - i;
  const float* row = image.ptr<float>(v);
  return row[i] * (1.0 - w) + row[i + 1] * w;
}

// A vertical line of the beam frame (x, z fixed, y over a band) in an image: u = a + b (v - v0),
// over the rows v0 .. v1 (inclusive, in the rows rectified and the image).
struct ImageLine {
  double a = 0, b = 0;
  int v0 = 0, v1 = -1;
  int Rows() const { return v1 - v0 + 1; }
  double At(double v) const { return a + b * (v - v0); }
};

// One band of rows (above or below the beam's top edge) and its geometry.
struct Band {
  double y_from_m = 0, y_to_m = 0;  // beam frame y (down) of its ends
};

struct Geometry {
  const Camera& cam;
  const Pose& camera_from_beam;
  cv::Range rows;  // rectified rows (and in the image)
};

std::optional<ImageLine> LineOf(const Geometry& g, const Band& band, double x_m, double z_m) {
  const Eigen::Vector3d p0 = g.camera_from_beam * Eigen::Vector3d(x_m, band.y_from_m, z_m);
  const Eigen::Vector3d p1 = g.camera_from_beam * Eigen::Vector3d(x_m, band.y_to_m, z_m);
  if (!(p0.z() > 0.1 && p1.z() > 0.1)) return std::nullopt;
  const Eigen::Vector2d q0 = g.cam.Project(p0), q1 = g.cam.Project(p1);
  if (std::abs(q1.y() - q0.y()) < 1.0) return std::nullopt;
  ImageLine line;
  line.v0 = std::max(static_cast<int>(std::ceil(std::min(q0.y(), q1.y()))), g.rows.start);
  line.v1 = std::min(static_cast<int>(std::floor(std::max(q0.y(), q1.y()))), g.rows.end - 1);
  line.b = (q1.x() - q0.x()) / (q1.y() - q0.y());
  line.a = q0.x() + line.b * (line.v0 - q0.y());
  return line;
}

// The mean step along the line shifted by `offset` px, over rows [v0, v1]; NaN where the line
// leaves the image.
double MeanStep(const cv::Mat& steps, const ImageLine& line, double offset, int v0, int v1) {
  double sum = 0;
  for (int v = v0; v <= v1; ++v) {
    const double s = RowAt(steps, v, line.At(v) + offset);
    if (std::isnan(s)) return s;
    sum += s;
  }
  return sum / std::max(1, v1 - v0 + 1);
}

// Per run of rows, where the step of the line's sign peaks within 2 px of the line (sub-pixel,
// a parabola through the peak and its neighbours); the runs that show it (at least half the
// minimal step) in `*offsets`.
void RunOffsets(const BeamOptions& o, const cv::Mat& steps, const ImageLine& line, double sign,
                std::vector<double>* offsets) {
  offsets->clear();
  const int run = o.upright_run_rows;
  for (int v0 = line.v0; v0 + run - 1 <= line.v1; v0 += run) {
    double s[7];
    bool ok = true;
    for (int k = 0; k < 7 && ok; ++k) {
      s[k] = sign * MeanStep(steps, line, k - 3, v0, v0 + run - 1);
      ok = !std::isnan(s[k]);
    }
    if (!ok) continue;
    int best = 1;
    for (int k = 2; k <= 5; ++k) {
      if (s[k] > s[best]) best = k;
    }
    if (s[best] < 0.5 * o.upright_min_step_grey) continue;
    const double den = s[best - 1] - 2 * s[best] + s[best + 1];
    const double t = den < 0 ? 0.5 * (s[best - 1] - s[best + 1]) / den : 0.0;
    offsets->push_back(best - 3 + std::clamp(t, -0.5, 0.5));
  }
}

// Whether a step runs along the whole line: per run of upright_run_rows rows, the step of the
// line's sign at it (the largest within a pixel either side); their median at least
// upright_min_step_grey, and at least upright_min_run_share of the runs at half of it or more.
// (A slot's edge steps only beside its slots: between them the paint's own texture is all there
// is, at a fraction of the slot's step.)
bool Continuous(const BeamOptions& o, const cv::Mat& steps, const ImageLine& line, double sign) {
  const int run = o.upright_run_rows;
  std::vector<double> runs;
  for (int v0 = line.v0; v0 + run - 1 <= line.v1; v0 += run) {
    double best = -1e9;
    for (double k : {-1.0, -0.5, 0.0, 0.5, 1.0}) {
      const double s = sign * MeanStep(steps, line, k, v0, v0 + run - 1);
      if (std::isnan(s)) return false;
      best = std::max(best, s);
    }
    runs.push_back(best);
  }
  if (runs.size() < 4) return false;
  std::vector<double> sorted = runs;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted[sorted.size() / 2];
  if (!(median >= o.upright_min_step_grey)) return false;
  size_t strong = 0;
  for (double r : runs) strong += r >= 0.5 * median ? 1 : 0;
  return static_cast<double>(strong) >= o.upright_min_run_share * static_cast<double>(runs.size());
}

// The offsets' mean and its standard error (0 for fewer than two).
void MeanAndError(const std::vector<double>& x, double* mean, double* error) {
  double m = 0;
  for (double v : x) m += v;
  m /= std::max<size_t>(1, x.size());
  double ss = 0;
  for (double v : x) ss += (v - m) * (v - m);
  *mean = m;
  *error = x.size() > 1 ? std::sqrt(ss / (x.size() - 1) / x.size()) : 0.0;
}

// The point of the beam frame that the left column u_left and the right column u_right of row v
// see.
Eigen::Vector3d BeamPoint(const Geometry& g, double v, double u_left, double u_right) {
  const double d = u_left - u_right;
  const double z = g.cam.fb / d;
  const Eigen::Vector3d camera(z * (u_left - g.cam.cx) / g.cam.f, z * (v - g.cam.cy) / g.cam.fy, z);
  return g.camera_from_beam.inverse() * camera;
}

// The disparity at which the left pixel (u, v) sees the plane z = z_m of the beam frame (parallel
// to the beam's face); NaN where its ray meets the plane behind or too near the camera.
double PlaneDisparity(const Geometry& g, double u, double v, double z_m) {
  const Eigen::Vector3d ray = g.cam.Ray(u, v);
  const Eigen::Vector3d normal = g.camera_from_beam.linear().col(2);
  const double t = (normal.dot(g.camera_from_beam.translation()) + z_m) / normal.dot(ray);
  return t > 0.1 ? g.cam.fb / t : std::nan("");
}

// The left image's strip of columns -h .. h beside a line of rows, against the right image's
// at disparity d: their zero-mean normalised cross-correlation (NaN off the image or where
// either strip is flat).
class Strip {
 public:
  Strip(const cv::Mat& left, const cv::Mat& right, const ImageLine& line, int h)
      : right_(right), line_(line), h_(h) {
    for (int v = line.v0; v <= line.v1; ++v) {
      for (int k = -h; k <= h; ++k) {
        const double a = RowAt(left, v, line.At(v) + k);
        if (std::isnan(a)) {
          values_.clear();
          return;
        }
        values_.push_back(a);
      }
    }
    double sum = 0, sum2 = 0;
    for (double a : values_) {
      sum += a;
      sum2 += a * a;
    }
    const double n = static_cast<double>(values_.size());
    if (n < 2) return;
    mean_ = sum / n;
    variance_ = std::max(0.0, sum2 / n - mean_ * mean_);
  }
  bool Empty() const { return values_.empty(); }
  double StdDev() const { return std::sqrt(variance_); }

  // Over every row_step-th row (the strip is tall: a part of its rows holds its shape).
  double Zncc(double d, int row_step = 2) const {
    if (values_.empty() || !(variance_ > 1e-12)) return std::nan("");
    double sa = 0, saa = 0, sb = 0, sbb = 0, sab = 0;
    const size_t w = static_cast<size_t>(2 * h_ + 1);
    size_t n = 0;
    for (int v = line_.v0; v <= line_.v1; v += row_step) {
      const size_t row = static_cast<size_t>(v - line_.v0) * w;
      const double u = line_.At(v) - d;
      for (int k = -h_; k <= h_; ++k) {
        const double a = values_[row + static_cast<size_t>(k + h_)];
        const double b = RowAt(right_, v, u + k);
        if (std::isnan(b)) return b;
        sa += a;
        saa += a * a;
        sb += b;
        sbb += b * b;
        sab += a * b;
        ++n;
      }
    }
    const double count = static_cast<double>(n);
    const double ma = sa / count, mb = sb / count;
    const double va = saa / count - ma * ma, vb = sbb / count - mb * mb;
    if (!(va > 1e-12 && vb > 1e-12)) return std::nan("");
    return (sab / count - ma * mb) / std::sqrt(va * vb);
  }

  // The strip's vertical profile: its mean over each pair of rows (the slots' pitch is tens of
  // rows).
  std::vector<double> Profile() const {
    std::vector<double> p;
    const size_t w = static_cast<size_t>(2 * h_ + 1);
    for (size_t i = 0; i + 2 * w <= values_.size(); i += 2 * w) {
      double s = 0;
      for (size_t k = 0; k < 2 * w; ++k) s += values_[i + k];
      p.push_back(s / static_cast<double>(2 * w));
    }
    return p;
  }

 private:
  const cv::Mat& right_;
  ImageLine line_;
  int h_;
  std::vector<double> values_;
  double mean_ = 0, variance_ = 0;
};

// How a profile repeats at lags lag_min .. lag_max (rows), as a column of slots does at its
// pitch: with a quadratic trend taken out (the light's fall-off up the face), the normalised
// autocorrelation r at the best lag L against the one at L / 2, (r(L) - r(L/2)) / 2: about 1
// for slots (their profile is in antiphase half a pitch on), about 0 for noise and for a
// smooth ramp.
double Periodicity(const std::vector<double>& p, int lag_min, int lag_max) {
  const int n = static_cast<int>(p.size());
  if (n < 8) return 0.0;
  // The quadratic trend, least squares over t in [-1, 1].
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  for (int i = 0; i < n; ++i) {
    const double t = 2.0 * i / (n - 1) - 1.0;
    const Eigen::Vector3d a(1.0, t, t * t);
    ata += a * a.transpose();
    atb += a * p[i];
  }
  const Eigen::Vector3d c = ata.ldlt().solve(atb);
  std::vector<double> r(p.size());
  double var = 0;
  for (int i = 0; i < n; ++i) {
    const double t = 2.0 * i / (n - 1) - 1.0;
    r[i] = p[i] - (c(0) + c(1) * t + c(2) * t * t);
    var += r[i] * r[i];
  }
  if (!(var > 1e-12)) return 0.0;
  auto autocorrelation = [&](int lag) {
    double sum = 0;
    for (int i = 0; i + lag < n; ++i) sum += r[i] * r[i + lag];
    return sum / var * n / (n - lag);  // over the overlap's length
  };
  double best = -2.0;
  int best_lag = 0;
  for (int lag = std::max(2, lag_min); lag <= lag_max && lag < n / 2; ++lag) {
    const double a = autocorrelation(lag);
    if (a > best) {
      best = a;
      best_lag = lag;
    }
  }
  if (best_lag == 0) return 0.0;
  return 0.5 * (best - autocorrelation(best_lag / 2));
}

// The slots' column nearest the slot on one side: where along the beam (|x| of the scan's line on
// the face plane), the face's plane (beam frame z) and its disparity's standard error.
struct SlotColumn {
  double x_m = 0;
  double z_m = 0;
  double z_sigma_m = 0;
  double pitch_px_min = 0, pitch_px_max = 0;  // the slots' pitches in rows, at the face's depth
};

// The scan from the slot outwards along the face plane, every other pixel, for the first match in
// [from_m, to_m] (|x| along the beam) that half the strips of two strips' widths from it share.
std::optional<SlotColumn> FindSlotColumn(const BeamOptions& o, const Geometry& g,
                                         const cv::Mat& left, const cv::Mat& right, double scale,
                                         const Band& band, double side, double from_m, double to_m,
                                         std::string* why) {
  // Every other pixel: a strip is several pixels wide.
  const double dx = 2.0 * std::max(g.camera_from_beam.translation().z(), 0.1) / g.cam.f;
  const double z_near = o.upright_face_min_mm / 1000.0, z_far = o.upright_face_max_mm / 1000.0;
  const int h = o.upright_strip_px / 2;
  const int window = std::max(2, o.upright_strip_px);  // two strips' widths, in steps
  *why = "no column of slots at an upright's depth";
  bool in_view = false;
  std::vector<double> ds;  // the best disparities of consecutive matched strips
  double first_x = 0, first_v = 0, first_u = 0;
  // (The first match must lie within [from_m, to_m]; the strips after it may lie beyond.)
  for (double x = from_m; x <= to_m || (!ds.empty() && x <= to_m + window * dx); x += dx) {
    const std::optional<ImageLine> line = LineOf(g, band, side * x, 0.0);
    const bool usable = line && line->Rows() >= o.upright_min_rows &&
                        line->At(line->v0) - h - 2 >= 0 && line->At(line->v0) + h + 3 < left.cols;
    bool matched = false;
    double best_d = 0;
    if (usable) {
      in_view = true;
      const Strip strip(left, right, *line, h);
      if (!strip.Empty() && strip.StdDev() * scale >= o.upright_min_contrast_grey) {
        const double v_mid = 0.5 * (line->v0 + line->v1), u_mid = line->At(v_mid);
        const double d_hi = PlaneDisparity(g, u_mid, v_mid, z_near);
        const double d_lo = PlaneDisparity(g, u_mid, v_mid, z_far);
        // First the left image alone: the strip's profile must repeat at the slots' pitch.
        const double z_mid = 2.0 * g.cam.fb / std::max(1e-6, d_hi + d_lo);
        // (In pairs of rows, as the profile.)
        const int pitch_min =
            static_cast<int>(std::floor(o.upright_pitch_min_mm / 1000.0 * g.cam.fy / z_mid / 2.0));
        const int pitch_max =
            static_cast<int>(std::ceil(o.upright_pitch_max_mm / 1000.0 * g.cam.fy / z_mid / 2.0));
        if (d_hi > d_lo && d_lo > 0 &&
            Periodicity(strip.Profile(), pitch_min, pitch_max) >= o.upright_min_periodicity) {
          // A pixel at a time, then a quarter pixel around the best.
          double best = -2.0;
          for (double d = d_hi; d >= d_lo; d -= 1.0) {
            const double c = strip.Zncc(d);
            if (c > best) {
              best = c;
              best_d = d;
            }
          }
          const double coarse_d = best_d;
          for (double d = coarse_d - 0.75; d <= coarse_d + 0.75; d += 0.25) {
            if (d > d_hi || d < d_lo || d == coarse_d) continue;
            const double c = strip.Zncc(d);
            if (c > best) {
              best = c;
              best_d = d;
            }
          }
          // A parabola through the best and its neighbours, a quarter pixel either side.
          const double below = strip.Zncc(best_d - 0.25), above = strip.Zncc(best_d + 0.25);
          const double curvature = below - 2 * best + above;
          if (curvature < 0 && std::isfinite(below) && std::isfinite(above)) {
            best_d += std::clamp(0.125 * (below - above) / curvature, -0.25, 0.25);
          }
          // Elsewhere (0.3 m nearer to 3 m further, 2 px or more outside): a texture that
          // matches as well at other depths does not tell where it is.
          if (best >= o.upright_min_zncc) {
            const double wide_hi = PlaneDisparity(g, u_mid, v_mid, z_near - 0.3);
            const double wide_lo = std::max(0.5, PlaneDisparity(g, u_mid, v_mid, z_far + 3.0));
            double outside = -2.0;
            for (double d = std::isnan(wide_hi) ? d_hi + 20 : wide_hi; d >= wide_lo; d -= 1.0) {
              if (d <= d_hi + 2 && d >= d_lo - 2) continue;
              outside = std::max(outside, strip.Zncc(d, 4));
              if (outside >= best) break;
            }
            matched = best > outside;
          }
          if (matched && ds.empty()) {
            first_x = x;
            first_v = v_mid;
            first_u = u_mid;
          }
        }
      }
    }
    // From the first match on, the strips within two strips' widths: at least half of them must
    // match (the first may straddle the face's corner); else the scan goes on past it.
    if (matched) ds.push_back(best_d);
    if (!ds.empty() && x >= first_x + (window - 1) * dx) {
      if (static_cast<int>(ds.size()) >= window / 2) break;
      x = first_x;  // the scan goes on from the first match's next strip
      ds.clear();
    }
  }
  if (!in_view) {
    *why = "not in view";
    return {};
  }
  if (static_cast<int>(ds.size()) < window / 2) return {};
  // The face's disparity: the median of the strips' best; its standard error from their spread
  // (neighbouring strips share most of their pixels: counted as one).
  std::vector<double> sorted = ds;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2),
                   sorted.end());
  const double d = sorted[sorted.size() / 2];
  double ss = 0;
  for (double v : ds) ss += (v - d) * (v - d);
  // (At least upright_min_disparity_sigma_px: the strips share their slots, and a slot's edges
  // are blurred alike in both images.)
  const double d_sigma =
      std::max(o.upright_min_disparity_sigma_px, std::sqrt(ss / static_cast<double>(ds.size())));
  SlotColumn c;
  c.x_m = first_x;
  const double z_camera = g.cam.fb / d;
  c.pitch_px_min = o.upright_pitch_min_mm / 1000.0 * g.cam.fy / z_camera;
  c.pitch_px_max = o.upright_pitch_max_mm / 1000.0 * g.cam.fy / z_camera;
  const Eigen::Vector3d p = BeamPoint(g, first_v, first_u, first_u - d);
  c.z_m = p.z();
  c.z_sigma_m = g.cam.fb / (d * d) * d_sigma;
  return c;
}

// The face's inner corner: from the slots' column towards the slot, the first line of the face's
// plane whose step shows along the band in the left image and again in the right image on that
// plane.
bool FindCorner(const BeamOptions& o, const Geometry& g, const StepImages& steps, double scale,
                const Band& band, double side, const SlotColumn& column, UprightEdge* upright) {
  const double dx = 0.5 * std::max(g.camera_from_beam.translation().z(), 0.1) / g.cam.f;
  // (In pairs of rows, as Strip::Profile.)
  const int pitch_px_min = static_cast<int>(std::floor(column.pitch_px_min / 2.0));
  const int pitch_px_max = static_cast<int>(std::ceil(column.pitch_px_max / 2.0));
  // The scan's lines, from half a strip outside the first strip that matched towards the slot,
  // and the left image's step along each.
  const double x_min = column.x_m - o.upright_max_inset_mm / 1000.0;
  std::vector<std::optional<ImageLine>> lines;
  std::vector<double> profile;
  for (double x = column.x_m + (o.upright_strip_px / 2) * 2 * dx; x >= x_min; x -= dx) {
    std::optional<ImageLine> line = LineOf(g, band, side * x, column.z_m);
    if (line && line->Rows() < o.upright_min_rows) line.reset();
    profile.push_back(line ? MeanStep(steps.left, *line, 0.0, line->v0, line->v1) : std::nan(""));
    lines.push_back(line);
  }
  std::vector<double> offsets;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (!lines[i]) continue;
    const ImageLine* line = &*lines[i];
    const double s = profile[i];
    if (!(std::abs(s) >= o.upright_min_step_grey)) continue;
    // A peak of the step along the scan (a pixel either side; the first of equals).
    bool peak = true;
    for (size_t k = i >= 2 ? i - 2 : 0; k <= std::min(lines.size() - 1, i + 2); ++k) {
      if (k == i || std::isnan(profile[k])) continue;
      peak = peak &&
             (k < i ? std::abs(profile[k]) < std::abs(s) : std::abs(profile[k]) <= std::abs(s));
    }
    if (!peak) continue;
    const double sign = s > 0 ? 1.0 : -1.0;
    if (!Continuous(o, steps.left, *line, sign)) continue;
    // Neither side of the corner repeats as the slots do (a slot's edge has its slots on one
    // side: where they fill most of the pitch, its step runs almost all along).
    bool beside_slots = false;
    for (double offset : {-3.0, 3.0}) {
      ImageLine beside = *line;
      beside.a += offset;
      const Strip strip(steps.left_grey, steps.right_grey, beside, 1);
      beside_slots =
          beside_slots ||
          (!strip.Empty() && strip.StdDev() * scale >= o.upright_min_contrast_grey &&
           Periodicity(strip.Profile(), pitch_px_min, pitch_px_max) >= o.upright_min_periodicity);
    }
    if (beside_slots) continue;
    RunOffsets(o, steps.left, *line, sign, &offsets);
    if (offsets.size() < 4) continue;
    double left_offset = 0, left_error = 0;
    MeanAndError(offsets, &left_offset, &left_error);
    // The right image, on the face's plane.
    const double v_mid = 0.5 * (line->v0 + line->v1);
    const double ul = line->At(v_mid) + left_offset;
    const double d = PlaneDisparity(g, ul, v_mid, column.z_m);
    if (std::isnan(d)) return false;
    ImageLine right = *line;
    right.a += left_offset - d;
    upright->message = "the face's inner corner does not show on its plane in the right image";
    if (!Continuous(o, steps.right, right, sign)) return false;
    RunOffsets(o, steps.right, right, sign, &offsets);
    if (offsets.size() < 4) return false;
    double right_offset = 0, right_error = 0;
    MeanAndError(offsets, &right_offset, &right_error);
    if (!(std::abs(right_offset) <= o.upright_max_corner_offset_px)) return false;
    const double ur = right.At(v_mid) + right_offset;
    // Each image's corner on the face's plane, averaged; the 1-sigma from each fit, the edge's
    // common sigma and the plane's depth.
    const Eigen::Vector3d pl = BeamPoint(g, v_mid, ul, ul - d);
    const double dr = PlaneDisparity(g, ur + d, v_mid, column.z_m);
    const Eigen::Vector3d pr = BeamPoint(g, v_mid, ur + dr, ur);
    constexpr double kStep = 0.05;
    const double dx_du = (BeamPoint(g, v_mid, ul + kStep, ul + kStep - d).x() - pl.x()) / kStep;
    const double x_m = 0.5 * (pl.x() + pr.x());
    const double random = 0.5 * std::abs(dx_du) * std::hypot(left_error, right_error);
    const double common = std::abs(dx_du) * o.upright_edge_sigma_px;
    const double depth =
        std::abs(pl.x() / std::max(0.1, (g.camera_from_beam * pl).z())) * column.z_sigma_m;
    upright->found = true;
    upright->message.clear();
    upright->x_m = x_m;
    upright->x_sigma_mm = 1000.0 * std::sqrt(random * random + common * common + depth * depth);
    upright->depth_behind_face_mm = 1000.0 * column.z_m;
    upright->line_px = {cv::Point2f(static_cast<float>(line->At(line->v0) + left_offset),
                                    static_cast<float>(line->v0)),
                        cv::Point2f(static_cast<float>(line->At(line->v1) + left_offset),
                                    static_cast<float>(line->v1))};
    return true;
  }
  upright->message = "no corner beside the upright's column of slots";
  return false;
}

// The band above the beam's top edge (beam frame y is down): the slot, where the uprights show;
// the band below the beam's face, where an upright runs on and a load standing on the beam does
// not.
Band Above(const BeamOptions& o) {
  return {-o.upright_above_to_mm / 1000.0, -o.upright_above_from_mm / 1000.0};
}
Band Below(const BeamOptions& o) {
  return {o.upright_below_from_mm / 1000.0, o.upright_below_to_mm / 1000.0};
}

}  // namespace

void FindUprights(const BeamOptions& o, const StereoMatcher& stereo, const cv::Mat& left,
                  const cv::Mat& right, double scale, BeamResult* result) {
  const Camera cam(stereo.rectification());
  const Pose& camera_from_beam = result->camera_from_beam;
  // The rows the band needs on both sides, in the image.
  const int height = left.rows;
  double v_lo = 1e18, v_hi = -1e18;
  const Band band = Above(o), below = Below(o);
  for (double x :
       {-o.upright_outer_mm, -o.upright_inner_mm, o.upright_inner_mm, o.upright_outer_mm}) {
    for (double y : {band.y_from_m, band.y_to_m, below.y_from_m, below.y_to_m}) {
      for (double z : {o.upright_face_min_mm, o.upright_face_max_mm}) {
        const Eigen::Vector3d c = camera_from_beam * (Eigen::Vector3d(x, y * 1000.0, z) / 1000.0);
        if (!(c.z() > 0.1)) continue;
        v_lo = std::min(v_lo, cam.Project(c).y());
        v_hi = std::max(v_hi, cam.Project(c).y());
      }
    }
  }
  const int r0 = std::max(0, static_cast<int>(std::floor(v_lo)) - 4);
  const int r1 = std::min(height, static_cast<int>(std::ceil(v_hi)) + 5);
  for (UprightEdge& u : result->uprights) u.message = "not in view";
  if (r1 - r0 < o.upright_min_rows) return;
  cv::Mat left_grey, right_grey;
  std::string error;
  if (!stereo.Rectify(left, right, cv::Range(r0, r1), &left_grey, &right_grey, &error)) {
    for (UprightEdge& u : result->uprights) u.message = error;
    return;
  }
  StepImages steps{Steps(left_grey, cv::Range(r0, r1), scale),
                   Steps(right_grey, cv::Range(r0, r1), scale), left_grey, right_grey};
  const Geometry g{cam, camera_from_beam, cv::Range(r0, r1)};
  for (int s = 0; s < 2; ++s) {
    const double side = s == 0 ? -1.0 : 1.0;
    UprightEdge& upright = result->uprights[s];
    const std::optional<SlotColumn> column =
        FindSlotColumn(o, g, left_grey, right_grey, scale, band, side, o.upright_inner_mm / 1000.0,
                       o.upright_outer_mm / 1000.0, &upright.message);
    if (!column) continue;
    // The same column below the beam, at the same depth.
    const double reach = 2.0 * o.upright_strip_px * camera_from_beam.translation().z() / cam.f;
    std::string why;
    const std::optional<SlotColumn> under =
        FindSlotColumn(o, g, left_grey, right_grey, scale, below, side, column->x_m - reach,
                       column->x_m + reach, &why);
    const double tolerance = 3.0 * std::hypot(column->z_sigma_m, under ? under->z_sigma_m : 0.0) +
                             o.upright_band_tolerance_mm / 1000.0;
    if (!under || !(std::abs(under->z_m - column->z_m) <= tolerance)) {
      upright.message =
          "a column of slots above the beam that does not run on below it (not an upright: a "
          "load standing on the beam?)";
      continue;
    }
    FindCorner(o, g, steps, scale, band, side, *column, &upright);
  }
  if (result->uprights[0].found && result->uprights[1].found) {
    result->free_width_m = result->uprights[1].x_m - result->uprights[0].x_m;
    result->free_width_sigma_mm =
        std::hypot(result->uprights[0].x_sigma_mm, result->uprights[1].x_sigma_mm);
  }
}

}  // namespace pallet::beam_internal
