#include "pallet/core/stereo_rig.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "pallet/core/error.h"
#include "pallet/stereo/stereo_matcher.h"

namespace pallet {
namespace {

// A path in the test's temporary folder, unique per test so CTest may run tests in parallel.
std::string TempPath(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return ::testing::TempDir() + "stereo_rig_test_" + info->test_suite_name() + "_" + info->name() +
         "_" + name;
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream file(path, std::ios::binary);
  file << text;
  ASSERT_TRUE(file.good()) << path;
}

// A ZED-like raw rig: both cameras distorted, a rotation of ~0.2 degrees, a small TY and TZ.
StereoRig RawRig() {
  StereoRig rig;
  rig.image_size = cv::Size(1280, 720);
  rig.left.K = cv::Matx33d(699.87, 0.0, 641.48, 0.0, 700.12, 362.91, 0.0, 0.0, 1.0);
  rig.left.distortion = {-0.1718, 0.02714, 0.00021, -0.00034, 0.0011};
  rig.right.K = cv::Matx33d(700.42, 0.0, 637.22, 0.0, 700.31, 358.73, 0.0, 0.0, 1.0);
  rig.right.distortion = {-0.1693, 0.02652, -0.00012, 0.00027, 0.0009, 0.0, 0.0, 0.0};
  cv::Rodrigues(cv::Vec3d(0.00187, 0.00241, -0.00069), rig.R);
  rig.T = cv::Vec3d(-0.119913, 0.0000781, -0.0002764);
  return rig;
}

cv::Matx33d KOf(const cv::Matx34d& projection) { return projection.get_minor<3, 3>(0, 0); }

template <int M, int N>
double MaxAbsDiff(const cv::Matx<double, M, N>& a, const cv::Matx<double, M, N>& b) {
  return cv::norm(a - b, cv::NORM_INF);
}

void ExpectRigsEqual(const StereoRig& a, const StereoRig& b, double tolerance) {
  EXPECT_EQ(a.image_size, b.image_size);
  EXPECT_LE(MaxAbsDiff(a.left.K, b.left.K), tolerance);
  EXPECT_LE(MaxAbsDiff(a.right.K, b.right.K), tolerance);
  EXPECT_LE(MaxAbsDiff(a.R, b.R), tolerance);
  EXPECT_LE(cv::norm(a.T - b.T, cv::NORM_INF), tolerance);
  ASSERT_EQ(a.left.distortion.size(), b.left.distortion.size());
  ASSERT_EQ(a.right.distortion.size(), b.right.distortion.size());
  for (size_t i = 0; i < a.left.distortion.size(); ++i) {
    EXPECT_NEAR(a.left.distortion[i], b.left.distortion[i], tolerance) << "D1[" << i << "]";
  }
  for (size_t i = 0; i < a.right.distortion.size(); ++i) {
    EXPECT_NEAR(a.right.distortion[i], b.right.distortion[i], tolerance) << "D2[" << i << "]";
  }
}

// Expects `call` to throw InputError whose message contains every one of `parts`.
template <typename Call>
void ExpectInputError(Call call, const std::vector<std::string>& parts) {
  try {
    call();
    ADD_FAILURE() << "no InputError thrown; expected one mentioning '" << parts.front() << "'";
  } catch (const InputError& e) {
    const std::string message = e.what();
    for (const std::string& part : parts) {
      EXPECT_NE(message.find(part), std::string::npos)
          << "message '" << message << "' lacks '" << part << "'";
    }
  }
}

// --- YAML round trip and the shipped files ---------------------------------------------------

TEST(StereoRigIo, WriteReadRoundTripIsExact) {
  const StereoRig rig = RawRig();
  const std::string path = TempPath("rig.yaml");
  WriteStereoRig(path, rig);
  const StereoRig read = ReadStereoRig(path);
  ExpectRigsEqual(rig, read, 1e-12);

  // The file also carries the rectification, as computed from the rig.
  const Rectification rect = rig.ComputeRectification();
  cv::FileStorage storage(path, cv::FileStorage::READ);
  ASSERT_TRUE(storage.isOpened());
  cv::Mat R1, R2, P1, P2, Q;
  storage["R1"] >> R1;
  storage["R2"] >> R2;
  storage["P1"] >> P1;
  storage["P2"] >> P2;
  storage["Q"] >> Q;
  EXPECT_LE(MaxAbsDiff(cv::Matx33d(R1), rect.R1), 1e-12);
  EXPECT_LE(MaxAbsDiff(cv::Matx33d(R2), rect.R2), 1e-12);
  EXPECT_LE(MaxAbsDiff(cv::Matx34d(P1), rect.P1), 1e-12);
  EXPECT_LE(MaxAbsDiff(cv::Matx34d(P2), rect.P2), 1e-12);
  EXPECT_LE(MaxAbsDiff(cv::Matx44d(Q), rect.Q), 1e-12);
}

TEST(StereoRigIo, RoundTripKeepsEmptyAndColumnDistortion) {
  StereoRig rig = RawRig();
  rig.left.distortion.clear();
  const std::string path = TempPath("rig.yaml");
  WriteStereoRig(path, rig);
  ExpectRigsEqual(rig, ReadStereoRig(path), 1e-12);

  // D given as a column (Nx1), as some tools write it.
  StereoRig column_rig = RawRig();
  const std::string column_path = TempPath("column.yaml");
  {
    cv::FileStorage storage(column_path, cv::FileStorage::WRITE);
    storage << "image_width" << 1280 << "image_height" << 720;
    storage << "M1" << cv::Mat(column_rig.left.K) << "M2" << cv::Mat(column_rig.right.K);
    storage << "D1" << cv::Mat(column_rig.left.distortion, true);
    storage << "D2" << cv::Mat(column_rig.right.distortion, true);
    storage << "R" << cv::Mat(column_rig.R) << "T" << cv::Mat(column_rig.T).t();
  }
  ExpectRigsEqual(column_rig, ReadStereoRig(column_path), 1e-12);
}

TEST(StereoRigIo, ShippedCalibrationFilesLoadAndPassCheck) {
  struct Expected {
    const char* file;
    cv::Size size;
    double focal_px;
  };
  for (const Expected& expected : {Expected{"zed_hd720.yaml", cv::Size(1280, 720), 700.0},
                                   Expected{"zed_hd1080.yaml", cv::Size(1920, 1080), 1400.0}}) {
    SCOPED_TRACE(expected.file);
    const StereoRig rig = ReadStereoRig(std::string(PALLET_SOURCE_DIR) + "/calib/" + expected.file);
    EXPECT_NO_THROW(rig.Check());
    EXPECT_EQ(rig.image_size, expected.size);
    EXPECT_NEAR(rig.left.K(0, 0), expected.focal_px, 0.02 * expected.focal_px);
    EXPECT_NEAR(rig.BaselineM(), 0.12, 0.002);
    EXPECT_LT(rig.T(0), 0.0);  // the right camera is at +x
    EXPECT_FALSE(rig.IsRectified());
    const Rectification rect = rig.ComputeRectification();
    EXPECT_NEAR(rect.BaselineM(), rig.BaselineM(), 1e-9);
    EXPECT_GT(rect.FocalPx(), 0.9 * expected.focal_px);
  }
}

// --- Check() ---------------------------------------------------------------------------------

template <typename Mutate>
void ExpectCheckFails(Mutate mutate, const std::string& part) {
  StereoRig rig = RawRig();
  mutate(rig);
  try {
    rig.Check();
    ADD_FAILURE() << "Check() accepted a rig that should fail with '" << part << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(StereoRigCheck, AcceptsGoodRigs) {
  EXPECT_NO_THROW(RawRig().Check());
  EXPECT_NO_THROW(MakeRectifiedRig(cv::Size(1920, 1080), 1400.0, 0.12).Check());
}

TEST(StereoRigCheck, RejectsBadRigs) {
  ExpectCheckFails([](StereoRig& rig) { rig.T = cv::Vec3d(0.0, 0.0, 0.0); }, "baseline");
  ExpectCheckFails([](StereoRig& rig) { rig.left.K(0, 0) = std::nan(""); }, "non-finite");
  ExpectCheckFails([](StereoRig& rig) { rig.right.K(1, 2) = -5.0; }, "principal point");
  ExpectCheckFails([](StereoRig& rig) { rig.left.K(0, 2) = 1500.0; }, "outside");
  ExpectCheckFails([](StereoRig& rig) { rig.R(0, 0) = 1.1; }, "orthonormal");
  ExpectCheckFails([](StereoRig& rig) { rig.R = cv::Matx33d::diag(cv::Vec3d(1, 1, -1)); },
                   "determinant");
  ExpectCheckFails([](StereoRig& rig) { rig.image_size = cv::Size(0, 720); }, "image size");
  ExpectCheckFails([](StereoRig& rig) { rig.right.K(1, 1) = -700.0; }, "focal length");
  ExpectCheckFails([](StereoRig& rig) { rig.left.distortion = {0.1, 0.2, 0.3}; }, "distortion");
  ExpectCheckFails([](StereoRig& rig) { rig.T(1) = std::numeric_limits<double>::infinity(); },
                   "non-finite");
}

// --- ReadStereoRig errors --------------------------------------------------------------------

// A rig file with the given keys (YAML text of each value); a value of "" leaves the key out.
std::string RigYaml(std::map<std::string, std::string> overrides) {
  std::map<std::string, std::string> entries = {
      {"image_width", "1280"},
      {"image_height", "720"},
      {"M1",
       "!!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 700., 0., 640., "
       "0., 700., 360., 0., 0., 1. ]"},
      {"D1",
       "!!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ -0.17, 0.027, 0., "
       "0., 0. ]"},
      {"M2",
       "!!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 700., 0., 640., "
       "0., 700., 360., 0., 0., 1. ]"},
      {"D2",
       "!!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ -0.17, 0.027, 0., "
       "0., 0. ]"},
      {"R",
       "!!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 0., 0., 1., "
       "0., 0., 0., 1. ]"},
      {"T", "!!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [ -0.12, 0., 0. ]"},
  };
  for (const auto& [key, value] : overrides) entries[key] = value;
  std::string text = "%YAML:1.0\n---\n";
  for (const auto& [key, value] : entries) {
    if (!value.empty()) text += key + ": " + value + "\n";
  }
  return text;
}

// Units: a baseline in millimetres where metres belong cannot be right (an error); one outside
// the usual range, or a focal length implausible for the image width, is a warning naming the
// likely mistake.
TEST(StereoRigUnits, NameTheLikelyMistake) {
  EXPECT_TRUE(CheckRigUnits(MakeRectifiedRig(cv::Size(1280, 720), 700.0, 0.12)).warnings.empty());
  EXPECT_TRUE(CheckRigUnits(MakeRectifiedRig(cv::Size(1280, 720), 700.0, 0.12)).error.empty());
  const RigUnitCheck millimetres = CheckRigUnits(MakeRectifiedRig(cv::Size(1280, 720), 700.0, 120));
  EXPECT_NE(millimetres.error.find("millimetres"), std::string::npos) << millimetres.error;
  const RigUnitCheck tiny = CheckRigUnits(MakeRectifiedRig(cv::Size(1280, 720), 700.0, 1.2e-4));
  EXPECT_FALSE(tiny.error.empty());
  const RigUnitCheck wide = CheckRigUnits(MakeRectifiedRig(cv::Size(1280, 720), 700.0, 1.5));
  EXPECT_TRUE(wide.error.empty());
  ASSERT_EQ(wide.warnings.size(), 1u);
  EXPECT_NE(wide.warnings[0].find("in metres"), std::string::npos) << wide.warnings[0];
  const RigUnitCheck focal = CheckRigUnits(MakeRectifiedRig(cv::Size(1280, 720), 7.0, 0.12));
  EXPECT_EQ(focal.warnings.size(), 2u);  // both cameras
  // A frame through a rig that cannot be right is bad_input, with the reason.
  const StereoMatcher matcher(MakeRectifiedRig(cv::Size(1280, 720), 700.0, 120), StereoOptions());
  const cv::Mat image(720, 1280, CV_8U, cv::Scalar(100));
  const StereoResult r = matcher.Run(image, image, PalletSide::kShort, Eigen::Vector3d(0, 0, 0.95));
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("baseline"), std::string::npos) << r.message;
}

TEST(StereoRigIo, TheTemplateFileReads) {
  const std::string path = TempPath("good.yaml");
  WriteText(path, RigYaml({}));
  const StereoRig rig = ReadStereoRig(path);
  EXPECT_EQ(rig.image_size, cv::Size(1280, 720));
  EXPECT_EQ(rig.T, cv::Vec3d(-0.12, 0.0, 0.0));
}

TEST(StereoRigIo, MissingFileIsNamed) {
  const std::string path = TempPath("does_not_exist.yaml");
  ExpectInputError([&] { ReadStereoRig(path); }, {path, "no such file"});
}

TEST(StereoRigIo, MissingKeyIsNamed) {
  const std::string path = TempPath("no_t.yaml");
  WriteText(path, RigYaml({{"T", ""}}));
  ExpectInputError([&] { ReadStereoRig(path); }, {path, "key 'T' is missing"});

  WriteText(path, RigYaml({{"image_height", ""}}));
  ExpectInputError([&] { ReadStereoRig(path); }, {path, "key 'image_height' is missing"});
}

TEST(StereoRigIo, WrongMatrixSizeIsNamed) {
  const std::string path = TempPath("m1_3x1.yaml");
  WriteText(path, RigYaml({{"M1",
                            "!!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: "
                            "[ 700., 0., 640. ]"}}));
  ExpectInputError([&] { ReadStereoRig(path); },
                   {path, "key 'M1': expected a 3x3 matrix, got 3x1"});

  WriteText(path, RigYaml({{"D2",
                            "!!opencv-matrix\n   rows: 1\n   cols: 3\n   dt: d\n   data: "
                            "[ 0.1, 0.2, 0.3 ]"}}));
  ExpectInputError([&] { ReadStereoRig(path); }, {path, "key 'D2'", "got 1x3"});

  WriteText(path, RigYaml({{"T", "[ -0.12, 0., 0. ]"}}));
  ExpectInputError([&] { ReadStereoRig(path); }, {path, "key 'T'", "!!opencv-matrix"});

  WriteText(path, RigYaml({{"image_width", "1280.5"}}));
  ExpectInputError([&] { ReadStereoRig(path); }, {path, "key 'image_width'", "integer"});
}

TEST(StereoRigIo, NonFiniteValueIsNamed) {
  const std::string path = TempPath("nan_t.yaml");
  WriteText(path, RigYaml({{"T",
                            "!!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [ "
                            "-0.12, .Nan, 0. ]"}}));
  ExpectInputError([&] { ReadStereoRig(path); }, {path, "key 'T' holds a non-finite number"});

  WriteText(path, RigYaml({{"M2",
                            "!!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: "
                            "[ .Inf, 0., 640., 0., 700., 360., 0., 0., 1. ]"}}));
  ExpectInputError([&] { ReadStereoRig(path); }, {path, "key 'M2' holds a non-finite number"});
}

TEST(StereoRigIo, MalformedYamlIsNamed) {
  const std::string path = TempPath("malformed.yaml");
  WriteText(path, "%YAML:1.0\n---\nM1: [ 1, 2, 3\nM2: : :\n");
  ExpectInputError([&] { ReadStereoRig(path); }, {path, "not a valid OpenCV FileStorage file"});

  // A matrix whose data does not fill rows x cols.
  WriteText(path, RigYaml({{"R",
                            "!!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ "
                            "1., 0. ]"}}));
  ExpectInputError([&] { ReadStereoRig(path); }, {path, "key 'R'", "malformed"});
}

TEST(StereoRigIo, UnusableRigIsAnInputError) {
  const std::string path = TempPath("outside.yaml");
  WriteText(path, RigYaml({{"M2",
                            "!!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: "
                            "[ 700., 0., 2640., 0., 700., 360., 0., 0., 1. ]"}}));
  ExpectInputError([&] { ReadStereoRig(path); }, {path, "principal point"});
}

TEST(StereoRigIo, UnwritablePathIsAnInputError) {
  const std::string path = TempPath("no_such_dir") + "/rig.yaml";
  ExpectInputError([&] { WriteStereoRig(path, RawRig()); }, {path});
}

TEST(StereoRigIo, TextParsesLikeTheFile) {
  const StereoRig rig = ParseStereoRig(RigYaml({}), "text.yaml");
  EXPECT_EQ(rig.image_size, cv::Size(1280, 720));
  EXPECT_EQ(rig.T, cv::Vec3d(-0.12, 0.0, 0.0));
  ExpectInputError(
      [] {
        ParseStereoRig(RigYaml({{"T", ""}}), "text.yaml");
      },
      {"text.yaml", "key 'T' is missing"});
  // JSON as FileStorage writes it reads too; XML is refused by name.
  const StereoRig json = ParseStereoRig(
      R"({"image_width": 1280, "image_height": 720,
          "M1": {"type_id": "opencv-matrix", "rows": 3, "cols": 3, "dt": "d",
                 "data": [700.0, 0.0, 640.0, 0.0, 700.0, 360.0, 0.0, 0.0, 1.0]},
          "D1": {"type_id": "opencv-matrix", "rows": 0, "cols": 0, "dt": "u", "data": []},
          "M2": {"type_id": "opencv-matrix", "rows": 3, "cols": 3, "dt": "d",
                 "data": [700.0, 0.0, 640.0, 0.0, 700.0, 360.0, 0.0, 0.0, 1.0]},
          "D2": {"type_id": "opencv-matrix", "rows": 0, "cols": 0, "dt": "u", "data": []},
          "R": {"type_id": "opencv-matrix", "rows": 3, "cols": 3, "dt": "d",
                "data": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]},
          "T": {"type_id": "opencv-matrix", "rows": 3, "cols": 1, "dt": "d",
                "data": [-0.12, 0.0, 0.0]}})",
      "rig.json");
  EXPECT_TRUE(json.IsRectified());
  ExpectInputError([] { ParseStereoRig("<?xml version=\"1.0\"?>\n<opencv_storage/>\n", "r.xml"); },
                   {"r.xml", "XML"});
}

// Found by tests/fuzz/stereo_rig_fuzz.cc: OpenCV's FileStorage (4.6) allocated what a matrix's
// rows and cols claim before it read the data (48 GB for this one), ...
TEST(StereoRigIo, FuzzMatrixClaimingHugeSizeIsAnInputError) {
  ExpectInputError(
      [] {
        ParseStereoRig(RigYaml({{"M1",
                                 "!!opencv-matrix\n   rows: s\n   cols: 3\n   dt: d\n   data: "
                                 "[ 700., 0., 640., 0., 700., 360., 0., 0., 1. ]"}}),
                       "fuzz.yaml");
      },
      {"fuzz.yaml", "key 'M1'", "integer rows and cols"});
  ExpectInputError(
      [] {
        ParseStereoRig(RigYaml({{"R",
                                 "!!opencv-matrix\n   rows: 100000000\n   cols: 100000000\n   "
                                 "dt: d\n   data: [ 1. ]"}}),
                       "fuzz.yaml");
      },
      {"fuzz.yaml", "key 'R'", "at most 16"});
}

// ... hung on this text (its YAML parser never returned) ...
TEST(StereoRigIo, FuzzTextThatHungOpenCvIsAnInputError) {
  ExpectInputError([] { ParseStereoRig("%YAML:1.\n c:3\nmag-\n.", "fuzz.yaml"); }, {"fuzz.yaml"});
  const std::string path = TempPath("hang.yaml");
  WriteText(path, "%YAML:1.0\n c:3\nmag-\n.");
  ExpectInputError([&] { ReadStereoRig(path); }, {path});
}

// ... and let std::length_error out for this one.
TEST(StereoRigIo, FuzzTextThatThrewLengthErrorIsAnInputError) {
  ExpectInputError([] { ParseStereoRig("%YAML:1.\n s:3\n :", "fuzz.yaml"); }, {"fuzz.yaml"});
}

// --- Rectification ---------------------------------------------------------------------------

TEST(StereoRigRectification, RectifiedRigGetsTheIdentity) {
  const StereoRig rig = MakeRectifiedRig(cv::Size(1280, 720), 700.0, 0.12);
  EXPECT_TRUE(rig.IsRectified());
  EXPECT_EQ(rig.left.K, cv::Matx33d(700.0, 0.0, 639.5, 0.0, 700.0, 359.5, 0.0, 0.0, 1.0));
  const Rectification rect = rig.ComputeRectification();
  EXPECT_EQ(rect.R1, cv::Matx33d::eye());
  EXPECT_EQ(rect.R2, cv::Matx33d::eye());
  EXPECT_EQ(KOf(rect.P1), rig.left.K);
  EXPECT_EQ(rect.P1.col(3), cv::Vec3d(0.0, 0.0, 0.0));
  EXPECT_EQ(KOf(rect.P2), rig.right.K);
  EXPECT_DOUBLE_EQ(rect.FocalPx(), 700.0);
  EXPECT_DOUBLE_EQ(rect.CxPx(), 639.5);
  EXPECT_DOUBLE_EQ(rect.CyPx(), 359.5);
  EXPECT_DOUBLE_EQ(rect.BaselineM(), 0.12);

  // Q takes (u, v, disparity) back to the point.
  const cv::Vec3d point(0.31, -0.12, 1.7);
  const double u = 700.0 * point(0) / point(2) + 639.5;
  const double v = 700.0 * point(1) / point(2) + 359.5;
  const double disparity = 700.0 * 0.12 / point(2);
  const cv::Vec4d h = rect.Q * cv::Vec4d(u, v, disparity, 1.0);
  EXPECT_LE(cv::norm(cv::Vec3d(h(0), h(1), h(2)) / h(3) - point), 1e-12);

  // Its rectified rig is itself.
  ExpectRigsEqual(RectifiedRigOf(rig), rig, 0.0);
}

TEST(StereoRigRectification, QMatchesOpenCvForARectifiedRig) {
  const StereoRig rig = MakeRectifiedRig(cv::Size(1280, 720), 700.0, 0.12);
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(rig.left.K, cv::noArray(), rig.right.K, cv::noArray(), rig.image_size, rig.R,
                    rig.T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, 0.0, rig.image_size);
  const Rectification rect = rig.ComputeRectification();
  EXPECT_LE(MaxAbsDiff(rect.Q, cv::Matx44d(Q)), 1e-4);
  EXPECT_LE(MaxAbsDiff(rect.P2, cv::Matx34d(P2)), 1e-4);
}

TEST(StereoRigRectification, RotatedRigRectifiesToEqualRows) {
  const StereoRig rig = RawRig();
  ASSERT_FALSE(rig.IsRectified());
  const Rectification rect = rig.ComputeRectification();
  EXPECT_NEAR(rect.BaselineM(), rig.BaselineM(), 1e-12);
  EXPECT_EQ(KOf(rect.P1), KOf(rect.P2));

  // 3D points in the raw left camera's frame, over the image and from 0.8 m to 3 m.
  std::vector<cv::Point3d> points;
  for (double z : {0.8, 1.35, 3.0}) {
    for (double x : {-0.35, 0.0, 0.35}) {
      for (double y : {-0.2, 0.05, 0.2}) points.emplace_back(x * z, y * z, z);
    }
  }
  std::vector<cv::Point2d> raw_left, raw_right;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), rig.left.K, rig.left.distortion,
                    raw_left);
  cv::Vec3d rvec;
  cv::Rodrigues(rig.R, rvec);
  cv::projectPoints(points, rvec, rig.T, rig.right.K, rig.right.distortion, raw_right);

  const cv::TermCriteria precise(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-12);
  std::vector<cv::Point2d> rect_left, rect_right;
  cv::undistortPoints(raw_left, rect_left, rig.left.K, rig.left.distortion, rect.R1, rect.P1,
                      precise);
  cv::undistortPoints(raw_right, rect_right, rig.right.K, rig.right.distortion, rect.R2, rect.P2,
                      precise);

  for (size_t i = 0; i < points.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_NEAR(rect_left[i].y, rect_right[i].y, 1e-6);
    const cv::Vec3d in_rectified = rect.R1 * cv::Vec3d(points[i].x, points[i].y, points[i].z);
    const double expected_disparity = rect.FocalPx() * rect.BaselineM() / in_rectified(2);
    EXPECT_NEAR(rect_left[i].x - rect_right[i].x, expected_disparity, 1e-6);
    EXPECT_GT(rect_left[i].x - rect_right[i].x, 0.0);
  }

  // The rectified rig goes with the rectified images.
  const StereoRig rectified = RectifiedRigOf(rig);
  EXPECT_TRUE(rectified.IsRectified());
  EXPECT_NEAR(rectified.BaselineM(), rig.BaselineM(), 1e-12);
  EXPECT_EQ(rectified.left.K, KOf(rect.P1));
  EXPECT_TRUE(rectified.left.distortion.empty());
}

TEST(StereoRigRectification, IsRectifiedRejectsRawRigs) {
  StereoRig rig = MakeRectifiedRig(cv::Size(1280, 720), 700.0, 0.12);
  ASSERT_TRUE(rig.IsRectified());
  StereoRig distorted = rig;
  distorted.left.distortion = {-0.17, 0.027, 0.0, 0.0, 0.0};
  EXPECT_FALSE(distorted.IsRectified());
  StereoRig zero_distortion = rig;
  zero_distortion.right.distortion = {0.0, 0.0, 0.0, 0.0, 0.0};
  EXPECT_TRUE(zero_distortion.IsRectified());
  StereoRig rotated = rig;
  cv::Rodrigues(cv::Vec3d(0.0, 0.001, 0.0), rotated.R);
  EXPECT_FALSE(rotated.IsRectified());
  StereoRig shifted = rig;
  shifted.T(1) = 0.0005;
  EXPECT_FALSE(shifted.IsRectified());
  StereoRig swapped = rig;
  swapped.T(0) = 0.12;
  EXPECT_FALSE(swapped.IsRectified());
  StereoRig other_focal = rig;
  other_focal.right.K(0, 0) = 701.0;
  EXPECT_FALSE(other_focal.IsRectified());
}

TEST(StereoRigRectification, RejectsAnUnusableRig) {
  StereoRig rig = RawRig();
  rig.T = cv::Vec3d(0.0, 0.0, 0.0);
  EXPECT_THROW(rig.ComputeRectification(), std::invalid_argument);
}

}  // namespace
}  // namespace pallet
