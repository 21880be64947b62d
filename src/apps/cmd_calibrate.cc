// pallet calibrate (--left 'L*.png' --right 'R*.png' | --sbs 'F*.png') --board 9x6 --square-mm 25
//                  --out RIG.yaml [--report REPORT.json] [--pictures DIR]
// pallet calibrate --check RIG.yaml (--left ... --right ... | --sbs ...) --board ... --square-mm
// ...
#include <glob.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "../core/json_writer.h"
#include "args.h"
#include "commands.h"
#include "pallet/calib/stereo_calibration.h"
#include "pallet/core/error.h"
#include "pallet/core/image_io.h"
#include "pallet/core/stereo_rig.h"

namespace pallet::apps {
namespace {

const char kUsage[] =
    "usage: pallet calibrate (--left 'DIR/left*.png' --right 'DIR/right*.png' | --sbs "
    "'DIR/*.png')\n"
    "                        --board 9x6 --square-mm 25 --out RIG.yaml [--report REPORT.json]\n"
    "                        [--pictures DIR] [--model plumb-bob|rational]\n"
    "                        [--fix-intrinsics RIG.yaml] [--min-views N]\n"
    "       pallet calibrate --check RIG.yaml (--left ... --right ... | --sbs ...) --board 9x6\n"
    "                        --square-mm 25 [--report REPORT.json] [--max-epipolar-px X]\n"
    "                        [--max-scale-error-percent X]\n"
    "  calibrates a stereo rig from chessboard views, or checks a rig on fresh views\n"
    "  --left/--right  glob patterns (quote them) of the two cameras' images, matched in sorted\n"
    "                  order; or --sbs a pattern of side-by-side frames (left half, right half)\n"
    "  --board         inner corners per row x per column; --square-mm the square's side\n"
    "  --out           the rig file written (OpenCV stereo_calib YAML, T in metres)\n"
    "  --report        a JSON report: errors, baseline, coverage, warnings, every view\n"
    "  --pictures      writes coverage_left.png and coverage_right.png there\n"
    "  --model         the lens distortion model (default plumb-bob: k1 k2 p1 p2 k3)\n"
    "  --fix-intrinsics  keeps both cameras' K and distortion from a rig file\n"
    "  exit codes: 0 done (check passed), 1 bad input or too few views, 2 usage,\n"
    "              3 check failed\n";

// The files a pattern matches, sorted; a pattern without wildcards names one file, which must
// then exist (ReadImage says so otherwise).
std::vector<std::string> ExpandPattern(const std::string& pattern) {
  if (pattern.find_first_of("*?[") == std::string::npos) return {pattern};
  glob_t matches;
  const int status = glob(pattern.c_str(), 0, nullptr, &matches);
  std::vector<std::string> files;
  if (status == 0) {
    for (size_t i = 0; i < matches.gl_pathc; ++i) files.emplace_back(matches.gl_pathv[i]);
  }
  globfree(&matches);
  if (files.empty()) throw InputError("no file matches '" + pattern + "'");
  return files;  // glob sorts them
}

std::string FileName(const std::string& path) {
  return std::filesystem::path(path).filename().string();
}

// The value of --name, a positive finite number (`unit` names it in the message), or `fallback`
// when the option is absent.
double ParsePositive(const ArgParser& parser, const std::string& name, double fallback,
                     const std::string& unit = "") {
  if (!parser.Has(name)) return fallback;
  const std::string text = parser.Get(name);
  size_t used = 0;
  double value = 0.0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !(value > 0.0) || !std::isfinite(value)) {
    throw UsageError("--" + name + " needs a positive number" + unit + ", got '" + text + "'");
  }
  return value;
}

CalibrationBoard ParseBoard(const ArgParser& parser) {
  CalibrationBoard board;
  const std::string text = parser.Get("board");
  const size_t x = text.find_first_of("xX");
  try {
    size_t used_w = 0, used_h = 0;
    if (x == std::string::npos) throw std::invalid_argument("");
    board.inner_corners.width = std::stoi(text.substr(0, x), &used_w);
    board.inner_corners.height = std::stoi(text.substr(x + 1), &used_h);
    if (used_w != x || used_h != text.size() - x - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw UsageError("--board needs the inner corners as WxH, e.g. 9x6, got '" + text + "'");
  }
  board.square_m = ParsePositive(parser, "square-mm", 0.0, " of millimetres") * 1e-3;
  if (board.square_m < 0.005) {
    // Printed boards have squares of 10-100 mm: 0.025 is metres given for millimetres.
    std::cerr << "pallet calibrate: warning: --square-mm " << board.square_m * 1e3
              << " is under 5 mm; the square's side is in millimetres (was it given in metres? 25 "
              << "mm is --square-mm 25)\n";
  }
  try {
    board.Check();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return board;
}

// Reads the views the arguments name. Left and right lists must have the same length.
std::vector<CalibrationView> ReadViews(const ArgParser& parser) {
  const bool pair = parser.Has("left") || parser.Has("right");
  if (pair == parser.Has("sbs")) {
    throw UsageError("give either --left and --right, or --sbs");
  }
  std::vector<CalibrationView> views;
  if (parser.Has("sbs")) {
    for (const std::string& path : ExpandPattern(parser.Get("sbs"))) {
      CalibrationView view;
      view.left_name = view.right_name = FileName(path);
      SplitSideBySide(ReadImage(path), &view.left, &view.right);
      views.push_back(std::move(view));
    }
    return views;
  }
  if (!parser.Has("left") || !parser.Has("right")) {
    throw UsageError("--left and --right go together");
  }
  const std::vector<std::string> left = ExpandPattern(parser.Get("left"));
  const std::vector<std::string> right = ExpandPattern(parser.Get("right"));
  if (left.size() != right.size()) {
    throw InputError("--left matches " + std::to_string(left.size()) + " files but --right " +
                     std::to_string(right.size()) + "; every view needs both images");
  }
  for (size_t i = 0; i < left.size(); ++i) {
    views.push_back(
        {FileName(left[i]), FileName(right[i]), ReadImage(left[i]), ReadImage(right[i])});
  }
  return views;
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::trunc);
  out << text << "\n";
  if (!out) throw InputError(path + ": cannot be written");
}

void WriteViews(JsonWriter* json, const std::vector<CalibrationViewResult>& views) {
  json->Key("views").BeginArray();
  for (const CalibrationViewResult& view : views) {
    json->BeginObject()
        .Key("left")
        .Value(view.left_name)
        .Key("right")
        .Value(view.right_name)
        .Key("found_left")
        .Value(view.found_left)
        .Key("found_right")
        .Value(view.found_right)
        .Key("used")
        .Value(view.used)
        .Key("outlier")
        .Value(view.outlier)
        .Key("rms_px")
        .Value(view.rms_px)
        .Key("epipolar_rms_px")
        .Value(view.epipolar_rms_px)
        .Key("board_tilt_deg")
        .Value(view.board_tilt_deg)
        .Key("board_distance_mm")
        .Value(view.board_distance_m * 1e3)
        .Key("board_area_fraction")
        .Value(view.board_area_fraction)
        .EndObject();
  }
  json->EndArray();
}

// Closes a report: a list of sentences under `key`, the views, and writes it to `path`.
void FinishReport(JsonWriter* json, const char* key, const std::vector<std::string>& sentences,
                  const std::vector<CalibrationViewResult>& views, const std::string& path) {
  json->Key(key).BeginArray();
  for (const std::string& sentence : sentences) json->Value(sentence);
  json->EndArray();
  WriteViews(json, views);
  json->EndObject();
  WriteText(path, json->str());
}

void WriteCamera(JsonWriter* json, const std::string& name, const CameraIntrinsics& camera) {
  json->Key(name)
      .BeginObject()
      .Key("fx")
      .Value(camera.K(0, 0))
      .Key("fy")
      .Value(camera.K(1, 1))
      .Key("cx")
      .Value(camera.K(0, 2))
      .Key("cy")
      .Value(camera.K(1, 2))
      .Key("distortion")
      .Numbers(camera.distortion)
      .EndObject();
}

void PrintViews(const std::vector<CalibrationViewResult>& views) {
  for (const CalibrationViewResult& view : views) {
    std::cout << "  " << view.left_name;
    if (view.right_name != view.left_name) std::cout << " / " << view.right_name;
    if (!view.found_left || !view.found_right) {
      std::cout << ": board not found in the " << (view.found_left ? "right" : "left")
                << (view.found_left || view.found_right ? "" : " and right") << " image\n";
      continue;
    }
    std::cout << ": rms " << std::setprecision(3) << view.rms_px << " px, epipolar "
              << view.epipolar_rms_px << " px" << (view.outlier ? ", dropped as outlier" : "")
              << (view.used ? "" : ", not used") << "\n";
  }
}

// The pictures' folder, made now so that it fails before the work, not after the rig is written.
void PreparePicturesFolder(const std::string& dir) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) throw InputError(dir + ": cannot create the pictures' folder: " + error.message());
  if (access(dir.c_str(), W_OK) != 0) {
    throw InputError(dir + ": cannot write the pictures: " + std::strerror(errno));
  }
}

// The report of a run that stopped on bad input (status and message), so that no earlier run's
// report stays at the path.
void WriteBadInputReport(const ArgParser& parser, const std::string& message) {
  if (!parser.Has("report")) return;
  JsonWriter json;
  json.BeginObject().Key("status").Value("bad_input").Key("message").Value(message).EndObject();
  std::ofstream out(parser.Get("report"));
  out << json.str() << "\n";
}

int CalibrateOrThrow(const ArgParser& parser);
int CheckOrThrow(const ArgParser& parser);

// Runs `run`; what it throws, other than a usage error, also goes to the report.
int ReportingBadInput(const ArgParser& parser, int (*run)(const ArgParser&)) {
  try {
    return run(parser);
  } catch (const UsageError&) {
    throw;
  } catch (const std::exception& e) {
    WriteBadInputReport(parser, e.what());
    throw;
  }
}

int Calibrate(const ArgParser& parser) { return ReportingBadInput(parser, CalibrateOrThrow); }

int Check(const ArgParser& parser) { return ReportingBadInput(parser, CheckOrThrow); }

int CalibrateOrThrow(const ArgParser& parser) {
  StereoCalibrationOptions options;
  options.board = ParseBoard(parser);
  const std::string out = parser.Get("out");
  const std::string model = parser.Get("model", "plumb-bob");
  if (model == "rational") {
    options.distortion_model = DistortionModel::kRational;
  } else if (model != "plumb-bob") {
    throw UsageError("--model is plumb-bob or rational, got '" + model + "'");
  }
  options.min_views = parser.GetInt("min-views", options.min_views);
  if (options.min_views < 3) throw UsageError("--min-views must be at least 3");
  if (parser.Has("fix-intrinsics")) {
    options.fix_intrinsics = true;
    options.fixed_intrinsics = ReadStereoRig(parser.Get("fix-intrinsics"));
  }
  CheckWritable(out, "rig");
  if (parser.Has("report")) CheckWritable(parser.Get("report"), "report");
  if (parser.Has("pictures")) PreparePicturesFolder(parser.Get("pictures"));
  const std::vector<CalibrationView> views = ReadViews(parser);
  StereoCalibrationResult result;
  try {
    result = CalibrateStereo(options, views);
  } catch (const std::invalid_argument& e) {
    throw InputError(e.what());  // the views' data, not the command line
  }

  if (parser.Has("report")) {
    JsonWriter json;
    json.BeginObject()
        .Key("status")
        .Value(ToString(result.status))
        .Key("message")
        .Value(result.message)
        .Key("rms_px")
        .Value(result.rms_px)
        .Key("left_rms_px")
        .Value(result.left_rms_px)
        .Key("right_rms_px")
        .Value(result.right_rms_px)
        .Key("epipolar_rms_px")
        .Value(result.epipolar_rms_px)
        .Key("baseline_mm")
        .Value(result.baseline_m * 1e3)
        .Key("used_views")
        .Value(result.used_views)
        .Key("coverage_fraction")
        .Value(result.coverage.fraction)
        .Key("edge_coverage_fraction")
        .Value(result.coverage.edge_fraction);
    if (result.ok()) {
      WriteCamera(&json, "left", result.rig.left);
      WriteCamera(&json, "right", result.rig.right);
      json.Key("T_mm").Numbers(
          {result.rig.T[0] * 1e3, result.rig.T[1] * 1e3, result.rig.T[2] * 1e3});
    }
    FinishReport(&json, "warnings", result.warnings, result.views, parser.Get("report"));
  }
  if (!result.ok()) {
    std::cerr << "pallet calibrate: " << result.message << "\n";
    return 1;
  }
  // The pictures first: the rig is written only once every other output is.
  if (parser.Has("pictures")) {
    const std::filesystem::path dir = parser.Get("pictures");
    for (const auto& [name, picture] :
         {std::pair<std::string, cv::Mat>{"coverage_left.png", result.coverage.left_picture},
          {"coverage_right.png", result.coverage.right_picture}}) {
      if (!cv::imwrite((dir / name).string(), picture)) {
        throw InputError((dir / name).string() + ": cannot be written");
      }
    }
  }
  WriteStereoRig(out, result.rig);
  std::cout << std::fixed << "wrote " << out << ": " << result.message << "\n";
  PrintViews(result.views);
  std::cout << std::setprecision(4) << "rms " << result.rms_px << " px (left " << result.left_rms_px
            << ", right " << result.right_rms_px << "), rectified epipolar error "
            << result.epipolar_rms_px << " px\n"
            << std::setprecision(3) << "baseline " << result.baseline_m * 1e3 << " mm\n"
            << std::setprecision(0) << "coverage " << 100.0 * result.coverage.fraction
            << "% of the image, " << 100.0 * result.coverage.edge_fraction << "% of its edges\n";
  for (const std::string& warning : result.warnings) std::cout << "warning: " << warning << "\n";
  return 0;
}

int CheckOrThrow(const ArgParser& parser) {
  CalibrationCheckOptions options;
  options.board = ParseBoard(parser);
  options.max_epipolar_rms_px =
      ParsePositive(parser, "max-epipolar-px", options.max_epipolar_rms_px);
  options.max_scale_error_percent =
      ParsePositive(parser, "max-scale-error-percent", options.max_scale_error_percent);
  const StereoRig rig = ReadStereoRig(parser.Get("check"));
  if (parser.Has("report")) CheckWritable(parser.Get("report"), "report");
  const std::vector<CalibrationView> views = ReadViews(parser);
  CalibrationCheckResult result;
  try {
    result = CheckStereoCalibration(options, rig, views);
  } catch (const std::invalid_argument& e) {
    throw InputError(e.what());  // the views' data, not the command line
  }
  if (parser.Has("report")) {
    JsonWriter json;
    json.BeginObject()
        .Key("status")
        .Value(ToString(result.status))
        .Key("message")
        .Value(result.message)
        .Key("passed")
        .Value(result.passed)
        .Key("epipolar_rms_px")
        .Value(result.epipolar_rms_px)
        .Key("max_epipolar_rms_px")
        .Value(options.max_epipolar_rms_px)
        .Key("measured_square_mm")
        .Value(result.measured_square_m * 1e3)
        .Key("square_mm")
        .Value(options.board.square_m * 1e3)
        .Key("scale_error_percent")
        .Value(result.scale_error_percent)
        .Key("max_scale_error_percent")
        .Value(options.max_scale_error_percent);
    FinishReport(&json, "failures", result.failures, result.views, parser.Get("report"));
  }
  if (!result.ok()) {
    std::cerr << "pallet calibrate: " << result.message << "\n";
    return 1;
  }
  std::cout << std::fixed << std::setprecision(4) << "check of " << parser.Get("check") << ": "
            << (result.passed ? "PASS" : "FAIL") << " (" << result.message << ")\n"
            << "  rectified epipolar error " << result.epipolar_rms_px << " px (max "
            << options.max_epipolar_rms_px << ")\n"
            << "  square " << result.measured_square_m * 1e3 << " mm, true "
            << options.board.square_m * 1e3 << " mm: " << std::showpos << result.scale_error_percent
            << std::noshowpos << "% (max " << options.max_scale_error_percent << "%)\n";
  for (const std::string& failure : result.failures) std::cout << "  fail: " << failure << "\n";
  return result.passed ? 0 : 3;
}

}  // namespace

int RunCalibrate(const Args& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    (args.empty() ? std::cerr : std::cout) << kUsage;
    return args.empty() ? 2 : 0;
  }
  try {
    const ArgParser parser(args, {"left", "right", "sbs", "board", "square-mm", "out", "report",
                                  "pictures", "check", "model", "fix-intrinsics", "min-views",
                                  "max-epipolar-px", "max-scale-error-percent"});
    if (!parser.Positional().empty()) {
      throw UsageError("unexpected argument '" + parser.Positional()[0] +
                       "' (quote glob patterns so the shell leaves them to the program)");
    }
    if (!parser.Has("board") || !parser.Has("square-mm")) {
      throw UsageError("--board and --square-mm are required");
    }
    if (parser.Has("check")) {
      if (parser.Has("out")) throw UsageError("--check writes no rig; drop --out");
      return Check(parser);
    }
    if (!parser.Has("out")) throw UsageError("--out RIG.yaml is required");
    return Calibrate(parser);
  } catch (const InputError& e) {
    std::cerr << "pallet calibrate: " << e.what() << "\n";
    return 1;
  } catch (const UsageError& e) {
    std::cerr << "pallet calibrate: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::invalid_argument& e) {  // ArgParser's errors and bad options
    std::cerr << "pallet calibrate: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {  // a file system or OpenCV error: never uncaught
    std::cerr << "pallet calibrate: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace pallet::apps
