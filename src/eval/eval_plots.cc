// The evaluation's plots, drawn with OpenCV: the placement heat maps, error histograms, the
// detection matrix, the share of errors within k sigma and the stage timings.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../core/text.h"
#include "eval_internal.h"
#include "pallet/core/error.h"

namespace pallet::internal {
namespace {

namespace fs = std::filesystem;

const cv::Scalar kBlack(0, 0, 0), kGrey(160, 160, 160), kLight(235, 235, 235);
const cv::Scalar kBlue(180, 90, 20), kRed(40, 40, 200), kGreen(60, 150, 40);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

void Text(cv::Mat& image, const std::string& text, cv::Point at, double scale = 0.45,
          const cv::Scalar& colour = kBlack, bool centred = false) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, 1, &baseline);
  if (centred) at.x -= size.width / 2;
  cv::putText(image, text, at, kFont, scale, colour, 1, cv::LINE_AA);
}

void Save(const cv::Mat& image, const std::string& directory, const std::string& name,
          std::vector<std::string>* written) {
  const std::string path = (fs::path(directory) / name).string();
  if (!cv::imwrite(path, image)) throw InputError(path + ": cannot write the plot");
  written->push_back(name);
}

// A plot area inside an image, mapping data coordinates to pixels.
struct Axes {
  cv::Rect area;
  double x0, x1, y0, y1;
  cv::Point At(double x, double y) const {
    return {
        area.x + static_cast<int>(std::lround((x - x0) / (x1 - x0) * area.width)),
        area.y + area.height - static_cast<int>(std::lround((y - y0) / (y1 - y0) * area.height))};
  }
  void Frame(cv::Mat& image, const std::string& x_label, const std::string& y_label, int x_ticks,
             int y_ticks, int decimals_x, int decimals_y) const {
    cv::rectangle(image, area, kBlack, 1);
    for (int i = 0; i <= x_ticks; ++i) {
      const double x = x0 + (x1 - x0) * i / x_ticks;
      const cv::Point p = At(x, y0);
      cv::line(image, p, p + cv::Point(0, 4), kBlack);
      Text(image, Fixed(x, decimals_x), p + cv::Point(0, 18), 0.4, kBlack, true);
    }
    for (int i = 0; i <= y_ticks; ++i) {
      const double y = y0 + (y1 - y0) * i / y_ticks;
      const cv::Point p = At(x0, y);
      cv::line(image, p, p - cv::Point(4, 0), kBlack);
      cv::line(image, p, At(x1, y), kLight);
      Text(image, Fixed(y, decimals_y), p + cv::Point(-48, 4), 0.4);
    }
    Text(image, x_label, {area.x + area.width / 2, area.y + area.height + 38}, 0.45, kBlack, true);
    Text(image, y_label, {area.x - 50, area.y - 10}, 0.45);
  }
};

double NiceCeil(double v) {
  if (v <= 0) return 1.0;
  const double p = std::pow(10.0, std::floor(std::log10(v)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    if (m * p >= v) return m * p;
  }
  return 10 * p;
}

std::string Slug(const std::string& text) {
  std::string out;
  for (char c : text) out += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return out;
}

// Error of the estimated change against the truth, over the lateral x vertical grid.
void PlacementHeatMap(const EvaluationResult& result, int g, const std::string& directory,
                      std::vector<std::string>* written) {
  const SuiteGroup& group = result.suite.groups[g];
  const FrameRecord* reference = nullptr;
  for (const FrameRecord& r : result.records) {
    if (r.group == g && r.variant == Variant::kFull && r.offset_mm.isZero()) {
      reference = &r;
      break;
    }
  }
  const std::vector<double>& xs = group.lateral_mm;
  const std::vector<double>& ys = group.vertical_mm;
  // Per cell: the mean norm of the change error over the cell's frames, or -1 when one is lost.
  std::vector<double> sum(xs.size() * ys.size(), 0.0);
  std::vector<int> count(sum.size(), 0), lost(sum.size(), 0);
  const bool usable = reference && reference->CountsForAccuracy();
  for (const FrameRecord& r : result.records) {
    if (r.group != g || r.variant != Variant::kFull || r.offset_mm.z() != 0.0) continue;
    const auto ix = std::find(xs.begin(), xs.end(), r.offset_mm.x());
    const auto iy = std::find(ys.begin(), ys.end(), r.offset_mm.y());
    if (ix == xs.end() || iy == ys.end()) continue;
    const size_t cell = (iy - ys.begin()) * xs.size() + (ix - xs.begin());
    if (!usable || !IsAccuracyRecord(r)) {
      ++lost[cell];
      continue;
    }
    const Eigen::Vector3d e =
        (r.estimate_mm - reference->estimate_mm) - (r.truth_mm - reference->truth_mm);
    sum[cell] += e.norm();
    ++count[cell];
  }
  double vmax = 0.0;
  for (size_t i = 0; i < sum.size(); ++i) {
    if (count[i]) vmax = std::max(vmax, sum[i] / count[i]);
  }
  vmax = NiceCeil(std::max(vmax, 0.05));
  const int cell_px = 64, left = 90, top = 64;
  const int w = static_cast<int>(xs.size()) * cell_px, h = static_cast<int>(ys.size()) * cell_px;
  cv::Mat image(top + h + 70, std::max(620, left + w + 120), CV_8UC3, cv::Scalar(255, 255, 255));
  Text(image, group.name + ": |error of the estimated change| (mm), full variant", {10, 25}, 0.5);
  cv::Mat ramp(256, 1, CV_8U);
  for (int i = 0; i < 256; ++i) ramp.at<uint8_t>(i) = static_cast<uint8_t>(i);
  cv::Mat colours;
  cv::applyColorMap(ramp, colours, cv::COLORMAP_VIRIDIS);
  for (size_t iy = 0; iy < ys.size(); ++iy) {
    for (size_t ix = 0; ix < xs.size(); ++ix) {
      const size_t cell = iy * xs.size() + ix;
      // Vertical offsets are camera y (down): the top row is the highest pallet (most negative).
      const cv::Rect rect(left + static_cast<int>(ix) * cell_px,
                          top + static_cast<int>(iy) * cell_px, cell_px, cell_px);
      if (count[cell] && !lost[cell]) {
        const double v = sum[cell] / count[cell];
        const int level = std::clamp(static_cast<int>(v / vmax * 255), 0, 255);
        const cv::Vec3b c = colours.at<cv::Vec3b>(level);
        cv::rectangle(image, rect, cv::Scalar(c[0], c[1], c[2]), cv::FILLED);
        Text(image, Fixed(v, 2), {rect.x + cell_px / 2, rect.y + cell_px / 2 + 5}, 0.4,
             level > 140 ? kBlack : cv::Scalar(255, 255, 255), true);
      } else {
        cv::rectangle(image, rect, kGrey, cv::FILLED);
        Text(image, lost[cell] ? "not found" : "-",
             {rect.x + cell_px / 2, rect.y + cell_px / 2 + 5}, 0.4, kBlack, true);
      }
      cv::rectangle(image, rect, cv::Scalar(255, 255, 255), 1);
    }
  }
  for (size_t ix = 0; ix < xs.size(); ++ix) {
    Text(image, Fixed(xs[ix], 1),
         {left + static_cast<int>(ix) * cell_px + cell_px / 2, top + h + 18}, 0.4, kBlack, true);
  }
  for (size_t iy = 0; iy < ys.size(); ++iy) {
    Text(image, Fixed(ys[iy], 1),
         {left - 50, top + static_cast<int>(iy) * cell_px + cell_px / 2 + 5}, 0.4);
  }
  Text(image, "lateral offset x (mm)", {left + w / 2, top + h + 45}, 0.45, kBlack, true);
  Text(image, "vertical y (mm)", {10, top - 8}, 0.45);
  // Colour bar.
  const int bar_x = left + w + 30;
  for (int i = 0; i < h; ++i) {
    const cv::Vec3b c = colours.at<cv::Vec3b>(255 - i * 255 / std::max(1, h - 1));
    cv::line(image, {bar_x, top + i}, {bar_x + 20, top + i}, cv::Scalar(c[0], c[1], c[2]));
  }
  Text(image, Fixed(vmax, 2), {bar_x + 24, top + 10}, 0.4);
  Text(image, "0", {bar_x + 24, top + h}, 0.4);
  Save(image, directory, "placement_" + Slug(result.suite.name + "_" + group.name) + ".png",
       written);
}

// Error histograms of x, y, z for one side.
void ErrorHistograms(const std::vector<EvaluationResult>& results, PalletSide side,
                     const std::string& directory, std::vector<std::string>* written) {
  std::array<std::vector<double>, 3> errors;
  for (const EvaluationResult& result : results) {
    for (const FrameRecord& r : result.records) {
      if (r.variant != Variant::kFull || !IsAccuracyRecord(r)) continue;
      if (result.suite.groups[r.group].side != side) continue;
      for (int a = 0; a < 3; ++a) errors[a].push_back(r.ErrorMm()[a]);
    }
  }
  if (errors[0].empty()) return;
  double m = 0;
  for (const auto& v : errors) {
    for (double e : v) m = std::max(m, std::abs(e));
  }
  m = NiceCeil(m);
  const int bins = 20, panel_w = 300, panel_h = 220;
  cv::Mat image(panel_h + 110, 3 * (panel_w + 80) + 20, CV_8UC3, cv::Scalar(255, 255, 255));
  Text(image,
       std::string(ToString(side)) + " side: errors of the found frames (" +
           std::to_string(errors[0].size()) + "), estimate - truth, full variant",
       {10, 22}, 0.5);
  const char* names[] = {"x (mm)", "y (mm)", "z (mm)"};
  for (int a = 0; a < 3; ++a) {
    std::vector<int> counts(bins, 0);
    for (double e : errors[a]) {
      const int b = std::clamp(static_cast<int>(std::floor((e + m) / (2 * m) * bins)), 0, bins - 1);
      ++counts[b];
    }
    const int peak = *std::max_element(counts.begin(), counts.end());
    const int y_ticks = std::clamp(peak, 1, 5);
    const int y_top = (peak + y_ticks - 1) / y_ticks * y_ticks;  // whole frames per tick
    const Axes axes{
        {70 + a * (panel_w + 80), 50, panel_w, panel_h}, -m, m, 0.0, static_cast<double>(y_top)};
    axes.Frame(image, names[a], "frames", 4, y_ticks, m < 1 ? 2 : 1, 0);
    for (int b = 0; b < bins; ++b) {
      const double x0 = -m + 2 * m * b / bins, x1 = -m + 2 * m * (b + 1) / bins;
      if (counts[b])
        cv::rectangle(image, axes.At(x0, 0), axes.At(x1, counts[b]), kBlue, cv::FILLED);
    }
  }
  Save(image, directory, std::string("errors_") + ToString(side) + ".png", written);
}

// Expected status (rows) against the reported one (columns), over the detection groups.
void DetectionMatrix(const std::vector<EvaluationResult>& results, const std::string& directory,
                     std::vector<std::string>* written) {
  std::vector<std::string> rows, cols;
  std::map<std::pair<std::string, std::string>, int> counts;
  std::map<std::string, int> row_total;
  for (const EvaluationResult& result : results) {
    for (const FrameRecord& r : result.records) {
      if (r.variant != Variant::kFull) continue;
      if (result.suite.groups[r.group].kind != GroupKind::kDetection) continue;
      const std::string expected = r.ExpectedText();
      if (std::find(rows.begin(), rows.end(), expected) == rows.end()) rows.push_back(expected);
      if (std::find(cols.begin(), cols.end(), r.status) == cols.end()) cols.push_back(r.status);
      ++counts[{expected, r.status}];
      ++row_total[expected];
    }
  }
  if (rows.empty()) return;
  const int cw = 130, ch = 44, left = 150, top = 90;
  cv::Mat image(top + ch * static_cast<int>(rows.size()) + 30,
                std::max(640, left + cw * static_cast<int>(cols.size()) + 20), CV_8UC3,
                cv::Scalar(255, 255, 255));
  Text(image, "detection: expected status (rows) against the reported one (columns)", {10, 22},
       0.5);
  Text(image, "full variant, detection groups; count (share of the row)", {10, 44}, 0.45, kGrey);
  for (size_t c = 0; c < cols.size(); ++c) {
    Text(image, cols[c], {left + static_cast<int>(c) * cw + cw / 2, top - 10}, 0.42, kBlack, true);
  }
  for (size_t r = 0; r < rows.size(); ++r) {
    Text(image, rows[r], {10, top + static_cast<int>(r) * ch + ch / 2 + 5}, 0.45);
    for (size_t c = 0; c < cols.size(); ++c) {
      const int n = counts[{rows[r], cols[c]}];
      const double share = static_cast<double>(n) / std::max(1, row_total[rows[r]]);
      const bool diagonal = rows[r] == cols[c];
      const cv::Scalar base = diagonal ? kGreen : kRed;
      const cv::Scalar fill = n ? base * share + cv::Scalar(255, 255, 255) * (1 - share) : kLight;
      const cv::Rect rect(left + static_cast<int>(c) * cw, top + static_cast<int>(r) * ch, cw, ch);
      cv::rectangle(image, rect, fill, cv::FILLED);
      cv::rectangle(image, rect, cv::Scalar(255, 255, 255), 2);
      Text(image, std::to_string(n) + " (" + Fixed(100 * share, 0) + "%)",
           {rect.x + cw / 2, rect.y + ch / 2 + 5}, 0.45, kBlack, true);
    }
  }
  Save(image, directory, "detection_matrix.png", written);
}

// The share of errors within k reported sigma against k, with the Gaussian's.
void SigmaCoverage(const std::vector<EvaluationResult>& results, const std::string& directory,
                   std::vector<std::string>* written) {
  std::map<PalletSide, std::vector<double>> ratios;
  for (const EvaluationResult& result : results) {
    for (const FrameRecord& r : result.records) {
      if (r.variant != Variant::kFull || !IsAccuracyRecord(r)) continue;
      std::vector<double>& v = ratios[result.suite.groups[r.group].side];
      const Eigen::Vector3d e = r.ErrorMm();
      for (int a = 0; a < 3; ++a) {
        if (r.sigma_mm[a] > 0) v.push_back(std::abs(e[a]) / r.sigma_mm[a]);
      }
      if (r.sigma_yaw_deg > 0) v.push_back(std::abs(r.YawErrorDeg()) / r.sigma_yaw_deg);
    }
  }
  if (ratios.empty()) return;
  cv::Mat image(380, 560, CV_8UC3, cv::Scalar(255, 255, 255));
  Text(image, "share of errors within k reported sigma (x, y, z, yaw pooled)", {10, 22}, 0.5);
  const Axes axes{{80, 50, 440, 260}, 0.0, 4.0, 0.0, 1.0};
  axes.Frame(image, "k", "share", 8, 5, 1, 1);
  auto curve = [&](auto share_at, const cv::Scalar& colour) {
    cv::Point last = axes.At(0, share_at(0.0));
    for (int i = 1; i <= 200; ++i) {
      const double k = 4.0 * i / 200;
      const cv::Point p = axes.At(k, share_at(k));
      cv::line(image, last, p, colour, 2, cv::LINE_AA);
      last = p;
    }
  };
  curve([](double k) { return std::erf(k / std::sqrt(2.0)); }, kGrey);
  Text(image, "Gaussian", {440, 70}, 0.42, kGrey);
  int legend = 90;
  for (auto& entry : ratios) {
    // Not a structured binding: clang 14 (the fuzzing build) cannot capture one in a lambda.
    std::vector<double>& v = entry.second;
    std::sort(v.begin(), v.end());
    const cv::Scalar colour = entry.first == PalletSide::kShort ? kBlue : kRed;
    curve(
        [&](double k) {
          return static_cast<double>(std::upper_bound(v.begin(), v.end(), k) - v.begin()) /
                 v.size();
        },
        colour);
    Text(image, std::string(ToString(entry.first)) + " side", {440, legend}, 0.42, colour);
    legend += 20;
  }
  Save(image, directory, "sigma_coverage.png", written);
}

// Each stage's median time per side (timing groups, or every group when a run has none).
void StageTimings(const std::vector<EvaluationResult>& results, const std::string& directory,
                  std::vector<std::string>* written) {
  bool have_timing = false;
  for (const EvaluationResult& result : results) {
    for (const SuiteGroup& g : result.suite.groups) have_timing |= g.kind == GroupKind::kTiming;
  }
  std::map<PalletSide, std::map<std::string, std::vector<double>>> times;
  std::vector<std::string> order;
  for (const EvaluationResult& result : results) {
    for (const FrameRecord& r : result.records) {
      const SuiteGroup& g = result.suite.groups[r.group];
      if (r.variant != Variant::kFull || r.status == "error") continue;
      if (have_timing && g.kind != GroupKind::kTiming) continue;
      for (const auto& [stage, ms] : r.stages.stages_ms) {
        if (std::find(order.begin(), order.end(), stage) == order.end()) order.push_back(stage);
        times[g.side][stage].push_back(ms);
      }
    }
  }
  if (order.empty()) return;
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  };
  double peak = 0;
  for (auto& [side, stages] : times) {
    for (auto& [stage, v] : stages) peak = std::max(peak, median(v));
  }
  peak = NiceCeil(peak);
  const int row_h = 16 * static_cast<int>(times.size()) + 8, left = 150;
  cv::Mat image(90 + row_h * static_cast<int>(order.size()) + 40, 620, CV_8UC3,
                cv::Scalar(255, 255, 255));
  Text(image,
       std::string("median time per stage (ms), full variant, ") +
           (have_timing ? "timing groups" : "all frames"),
       {10, 22}, 0.5);
  const Axes axes{{left, 50, 420, row_h * static_cast<int>(order.size())}, 0.0, peak, 0.0, 1.0};
  cv::rectangle(image, axes.area, kBlack, 1);
  for (int i = 0; i <= 5; ++i) {
    const cv::Point p = axes.At(peak * i / 5, 0);
    Text(image, Fixed(peak * i / 5, peak < 5 ? 1 : 0), p + cv::Point(0, 18), 0.4, kBlack, true);
  }
  for (size_t s = 0; s < order.size(); ++s) {
    const int y = 50 + static_cast<int>(s) * row_h + 4;
    Text(image, order[s], {10, y + row_h / 2 + 2}, 0.42);
    int k = 0;
    for (auto& [side, stages] : times) {
      const double ms = stages.count(order[s]) ? median(stages[order[s]]) : 0.0;
      const int w = static_cast<int>(ms / peak * axes.area.width);
      const cv::Scalar colour = side == PalletSide::kShort ? kBlue : kRed;
      cv::rectangle(image, {left, y + 16 * k, std::max(1, w), 14}, colour, cv::FILLED);
      Text(image, Fixed(ms, 2), {left + w + 4, y + 16 * k + 12}, 0.38);
      ++k;
    }
  }
  int legend = 0;
  for (auto& [side, stages] : times) {
    Text(image, std::string(ToString(side)) + " side", {left + 120 * legend, image.rows - 12}, 0.45,
         side == PalletSide::kShort ? kBlue : kRed);
    ++legend;
  }
  Save(image, directory, "stage_timings.png", written);
}

}  // namespace

std::vector<std::string> WriteEvaluationPlots(const std::vector<EvaluationResult>& results,
                                              const std::string& directory) {
  std::vector<std::string> written;
  for (const EvaluationResult& result : results) {
    for (size_t g = 0; g < result.suite.groups.size(); ++g) {
      if (result.suite.groups[g].kind == GroupKind::kPlacement) {
        PlacementHeatMap(result, static_cast<int>(g), directory, &written);
      }
    }
  }
  ErrorHistograms(results, PalletSide::kShort, directory, &written);
  ErrorHistograms(results, PalletSide::kLong, directory, &written);
  DetectionMatrix(results, directory, &written);
  SigmaCoverage(results, directory, &written);
  StageTimings(results, directory, &written);
  return written;
}

}  // namespace pallet::internal
