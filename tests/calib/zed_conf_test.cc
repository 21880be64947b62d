#include "pallet/calib/zed_conf.h"

#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "pallet/core/error.h"
#include "pallet/core/stereo_rig.h"

namespace pallet {
namespace {

const cv::Size kHd(1280, 720);
const cv::Size kFhd(1920, 1080);

// A factory file as the ZED SDK downloads it, with HD and FHD only. TY_HD / TZ_HD override the
// generic TY / TZ for HD; FHD uses the generic ones.
constexpr char kConf[] = R"([LEFT_CAM_FHD]
fx=1399.74
fy=1399.52
cx=962.96
cy=545.82
k1=-0.171834
k2=0.0271446
p1=0.000213087
p2=-0.000341552
k3=0.00108731

[RIGHT_CAM_FHD]
fx=1400.84
fy=1400.61
cx=954.44
cy=537.46
k1=-0.169281
k2=0.0265193
p1=-0.000118264
p2=0.00027193
k3=0.000903617

[LEFT_CAM_HD]
fx=699.87
fy=699.76
cx=641.48
cy=362.91
k1=-0.171834
k2=0.0271446
p1=0.000213087
p2=-0.000341552
k3=0.00108731

[RIGHT_CAM_HD]
fx=700.42
fy=700.31
cx=637.22
cy=358.73
k1=-0.169281
k2=0.0265193
p1=-0.000118264
p2=0.00027193
k3=0.000903617

[STEREO]
Baseline=120.0
TY=0.0781
TZ=-0.2764
TY_HD=0.0912
TZ_HD=-0.3105
CV_FHD=0.00241
CV_HD=0.00236
RX_FHD=0.00187
RX_HD=0.00191
RZ_FHD=-0.00069
RZ_HD=-0.00072

[MISC]
Sensor_ID=0
)";

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "'" << from << "' is not in the text";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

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

cv::Matx33d Rotation(double rx, double ry, double rz) {
  cv::Matx33d R;
  cv::Rodrigues(cv::Vec3d(rx, ry, rz), R);
  return R;
}

void ExpectVectorNear(const std::vector<double>& actual, const std::vector<double>& expected) {
  ASSERT_EQ(actual.size(), expected.size());
  for (size_t i = 0; i < actual.size(); ++i) EXPECT_DOUBLE_EQ(actual[i], expected[i]) << i;
}

TEST(ZedConf, ParsesHd) {
  const StereoRig rig = ParseZedConf(kConf, kHd, "SN1.conf");
  EXPECT_EQ(rig.image_size, kHd);
  EXPECT_EQ(rig.left.K, cv::Matx33d(699.87, 0, 641.48, 0, 699.76, 362.91, 0, 0, 1));
  EXPECT_EQ(rig.right.K, cv::Matx33d(700.42, 0, 637.22, 0, 700.31, 358.73, 0, 0, 1));
  ExpectVectorNear(rig.left.distortion,
                   {-0.171834, 0.0271446, 0.000213087, -0.000341552, 0.00108731});
  ExpectVectorNear(rig.right.distortion,
                   {-0.169281, 0.0265193, -0.000118264, 0.00027193, 0.000903617});
  // R is the Rodrigues vector (RX, CV, RZ) of HD; T = (-Baseline, TY_HD, TZ_HD) in metres.
  EXPECT_LE(cv::norm(rig.R - Rotation(0.00191, 0.00236, -0.00072), cv::NORM_INF), 1e-15);
  EXPECT_NEAR(rig.T(0), -0.120, 1e-15);
  EXPECT_NEAR(rig.T(1), 0.0912e-3, 1e-15);
  EXPECT_NEAR(rig.T(2), -0.3105e-3, 1e-15);
  EXPECT_NO_THROW(rig.Check());
}

// A rig written as a .conf (a recording's SN.conf) reads back as the same rig.
TEST(ZedConf, WrittenConfReadsBackAsTheRig) {
  const StereoRig rig = ParseZedConf(kConf, kHd, "SN1.conf");
  const std::string text = ZedConfText(rig, 1234);
  EXPECT_NE(text.find("[LEFT_CAM_HD]"), std::string::npos) << text;
  const StereoRig again = ParseZedConf(text, kHd, "written.conf");
  EXPECT_LE(cv::norm(again.left.K - rig.left.K, cv::NORM_INF), 1e-9);
  EXPECT_LE(cv::norm(again.right.K - rig.right.K, cv::NORM_INF), 1e-9);
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(again.left.distortion[i], rig.left.distortion[i], 1e-12) << i;
    EXPECT_NEAR(again.right.distortion[i], rig.right.distortion[i], 1e-12) << i;
  }
  EXPECT_LE(cv::norm(again.R - rig.R, cv::NORM_INF), 1e-11);
  EXPECT_LE(cv::norm(again.T - rig.T, cv::NORM_INF), 1e-12);
  // Not a ZED resolution.
  StereoRig odd = rig;
  odd.image_size = cv::Size(1000, 700);
  EXPECT_THROW(ZedConfText(odd, 1), InputError);
}

TEST(ZedConf, ParsesFhdWithTheGenericTranslation) {
  const StereoRig rig = ParseZedConf(kConf, kFhd, "SN1.conf");
  EXPECT_EQ(rig.image_size, kFhd);
  EXPECT_EQ(rig.left.K, cv::Matx33d(1399.74, 0, 962.96, 0, 1399.52, 545.82, 0, 0, 1));
  EXPECT_EQ(rig.right.K, cv::Matx33d(1400.84, 0, 954.44, 0, 1400.61, 537.46, 0, 0, 1));
  EXPECT_LE(cv::norm(rig.R - Rotation(0.00187, 0.00241, -0.00069), cv::NORM_INF), 1e-15);
  EXPECT_NEAR(rig.T(0), -0.120, 1e-15);
  EXPECT_NEAR(rig.T(1), 0.0781e-3, 1e-15);
  EXPECT_NEAR(rig.T(2), -0.2764e-3, 1e-15);
}

TEST(ZedConf, RightCameraIsAtPlusXAfterRectification) {
  const Rectification rect = ParseZedConf(kConf, kHd, "SN1.conf").ComputeRectification();
  EXPECT_LT(rect.P2(0, 3), 0.0);
  EXPECT_NEAR(rect.BaselineM(), 0.120, 1e-6);
}

TEST(ZedConf, PrefersResolutionSpecificTranslation) {
  // Without TY_HD / TZ_HD, HD falls back to the generic TY / TZ.
  const std::string generic = Replace(Replace(kConf, "TY_HD=0.0912\n", ""), "TZ_HD=-0.3105\n", "");
  const StereoRig rig = ParseZedConf(generic, kHd, "SN1.conf");
  EXPECT_NEAR(rig.T(1), 0.0781e-3, 1e-15);
  EXPECT_NEAR(rig.T(2), -0.2764e-3, 1e-15);
  // With them, they win wherever they stand in the section.
  const std::string reordered =
      Replace(Replace(generic, "TY=0.0781\n", "TY_HD=0.0912\nTY=0.0781\n"), "[MISC]",
              "[stereo]\nTZ_HD=-0.3105\n\n[MISC]");
  const StereoRig specific = ParseZedConf(reordered, kHd, "SN1.conf");
  EXPECT_NEAR(specific.T(1), 0.0912e-3, 1e-15);
  EXPECT_NEAR(specific.T(2), -0.3105e-3, 1e-15);
}

TEST(ZedConf, KeysAndSectionsAreCaseInsensitive) {
  std::string text = Replace(kConf, "Baseline=120.0", "BaseLine=120.0");
  text = Replace(text, "[LEFT_CAM_HD]", "[left_cam_hd]");
  text = Replace(text, "fx=699.87", "FX=699.87");
  text = Replace(text, "[STEREO]", "[Stereo]");
  text = Replace(text, "CV_HD=", "cv_hd=");
  const StereoRig rig = ParseZedConf(text, kHd, "SN1.conf");
  EXPECT_EQ(rig.left.K(0, 0), 699.87);
  EXPECT_NEAR(rig.T(0), -0.120, 1e-15);
  EXPECT_LE(cv::norm(rig.R - Rotation(0.00191, 0.00236, -0.00072), cv::NORM_INF), 1e-15);
}

TEST(ZedConf, MissingP1P2K3AreZero) {
  std::string text = kConf;
  for (const char* line : {"p1=0.000213087\n", "p2=-0.000341552\n", "k3=0.00108731\n"}) {
    // The left camera's lines come first for FHD, then for HD: drop both.
    text = Replace(Replace(text, line, ""), line, "");
  }
  const StereoRig rig = ParseZedConf(text, kHd, "SN1.conf");
  ExpectVectorNear(rig.left.distortion, {-0.171834, 0.0271446, 0.0, 0.0, 0.0});
  ExpectVectorNear(rig.right.distortion,
                   {-0.169281, 0.0265193, -0.000118264, 0.00027193, 0.000903617});
}

TEST(ZedConf, HandlesCommentsSpacesAndCrlf) {
  std::string text = "# ZED factory calibration\r\n; downloaded from calib.stereolabs.com\r\n\r\n";
  for (char c : Replace(Replace(kConf, "fx=699.87", "  fx =  699.87   # left HD focal length"),
                        "[STEREO]", "[ STEREO ]  ; extrinsics")) {
    if (c == '\n') text += '\r';
    text += c;
  }
  const StereoRig crlf = ParseZedConf(text, kHd, "SN1.conf");
  const StereoRig plain = ParseZedConf(kConf, kHd, "SN1.conf");
  EXPECT_EQ(crlf.left.K, plain.left.K);
  EXPECT_EQ(crlf.T, plain.T);
  EXPECT_EQ(crlf.R, plain.R);
}

TEST(ZedConf, UnknownResolutionListsTheAvailableOnes) {
  ExpectInputError([] { ParseZedConf(kConf, cv::Size(1000, 700), "SN1.conf"); },
                   {"SN1.conf", "1000", "HD 1280x720", "FHD 1920x1080"});
  // The width of a ZED mode with the wrong height.
  ExpectInputError([] { ParseZedConf(kConf, cv::Size(1280, 1024), "SN1.conf"); },
                   {"SN1.conf", "1280x1024", "HD 1280x720", "FHD 1920x1080"});
  // A ZED mode the file does not hold.
  ExpectInputError([] { ParseZedConf(kConf, cv::Size(2208, 1242), "SN1.conf"); },
                   {"SN1.conf", "[LEFT_CAM_2K]", "missing", "FHD 1920x1080, HD 1280x720"});
}

TEST(ZedConf, MissingBaselineNamesStereoAndBaseline) {
  ExpectInputError([] { ParseZedConf(Replace(kConf, "Baseline=120.0\n", ""), kHd, "SN1.conf"); },
                   {"SN1.conf", "[STEREO] key 'Baseline' is missing"});
  ExpectInputError(
      [] { ParseZedConf(Replace(kConf, "Baseline=120.0", "Baseline=-120.0"), kHd, "SN1.conf"); },
      {"SN1.conf", "[STEREO] key 'Baseline'", "positive"});
  ExpectInputError([] { ParseZedConf(Replace(kConf, "[STEREO]", "[STEREO_X]"), kHd, "SN1.conf"); },
                   {"SN1.conf", "section [STEREO] is missing"});
}

TEST(ZedConf, MissingRequiredIntrinsicIsNamed) {
  ExpectInputError([] { ParseZedConf(Replace(kConf, "k2=0.0265193\n", ""), kFhd, "SN1.conf"); },
                   {"SN1.conf", "[RIGHT_CAM_FHD] key 'k2' is missing"});
  ExpectInputError([] { ParseZedConf(Replace(kConf, "cy=362.91\n", ""), kHd, "SN1.conf"); },
                   {"SN1.conf", "[LEFT_CAM_HD] key 'cy' is missing"});
}

TEST(ZedConf, BadNumbersAreNamed) {
  ExpectInputError([] { ParseZedConf(Replace(kConf, "fx=699.87", "fx=abc"), kHd, "SN1.conf"); },
                   {"SN1.conf", "[LEFT_CAM_HD] key 'fx'", "expected a number, got 'abc'"});
  // A decimal comma, as a misconfigured locale writes it.
  ExpectInputError([] { ParseZedConf(Replace(kConf, "TY_HD=0.0912", "TY_HD=0,0912"), kHd, "SN"); },
                   {"[STEREO] key 'TY_HD'", "got '0,0912'"});
  ExpectInputError([] { ParseZedConf(Replace(kConf, "k1=-0.169281", "k1=nan"), kFhd, "SN"); },
                   {"[RIGHT_CAM_FHD] key 'k1' holds a non-finite number"});
  ExpectInputError([] { ParseZedConf(Replace(kConf, "RZ_HD=-0.00072", "RZ_HD="), kHd, "SN"); },
                   {"[STEREO] key 'RZ_HD'", "expected a number"});
}

TEST(ZedConf, MalformedLinesAreNamed) {
  ExpectInputError([] { ParseZedConf(Replace(kConf, "fx=699.87", "fx 699.87"), kHd, "SN1.conf"); },
                   {"SN1.conf:", "fx 699.87"});
  ExpectInputError([] { ParseZedConf(Replace(kConf, "[STEREO]", "[STEREO"), kHd, "SN1.conf"); },
                   {"SN1.conf:", "[STEREO"});
}

TEST(ZedConf, UnusableCalibrationIsAnInputError) {
  ExpectInputError([] { ParseZedConf(Replace(kConf, "cx=641.48", "cx=6414.8"), kHd, "SN1.conf"); },
                   {"SN1.conf", "HD 1280x720", "principal point"});
}

TEST(ZedConf, ImportReadsAFile) {
  const std::string path = std::string(PALLET_SOURCE_DIR) + "/calib/SN10001234.conf";
  const StereoRig rig = ImportZedConf(path, kHd);
  EXPECT_NO_THROW(rig.Check());
  EXPECT_NEAR(rig.BaselineM(), 0.119913, 1e-6);
  ExpectInputError([] { ImportZedConf("/no/such/SN1.conf", kHd); },
                   {"/no/such/SN1.conf", "no such file"});
}

// calib/zed_hd720.yaml and calib/zed_hd1080.yaml are `pallet rig import-zed` of
// calib/SN10001234.conf (see calib/README.md): they must stay consistent with it.
TEST(ZedConf, ShippedYamlsMatchTheShippedConf) {
  const std::string calib = std::string(PALLET_SOURCE_DIR) + "/calib/";
  struct Pair {
    const char* yaml;
    cv::Size size;
  };
  for (const Pair& pair : {Pair{"zed_hd720.yaml", kHd}, Pair{"zed_hd1080.yaml", kFhd}}) {
    SCOPED_TRACE(pair.yaml);
    const StereoRig imported = ImportZedConf(calib + "SN10001234.conf", pair.size);
    const StereoRig shipped = ReadStereoRig(calib + pair.yaml);
    EXPECT_EQ(shipped.image_size, imported.image_size);
    EXPECT_LE(cv::norm(shipped.left.K - imported.left.K, cv::NORM_INF), 1e-12);
    EXPECT_LE(cv::norm(shipped.right.K - imported.right.K, cv::NORM_INF), 1e-12);
    EXPECT_LE(cv::norm(shipped.R - imported.R, cv::NORM_INF), 1e-12);
    EXPECT_LE(cv::norm(shipped.T - imported.T, cv::NORM_INF), 1e-12);
    ASSERT_EQ(shipped.left.distortion.size(), imported.left.distortion.size());
    for (size_t i = 0; i < shipped.left.distortion.size(); ++i) {
      EXPECT_NEAR(shipped.left.distortion[i], imported.left.distortion[i], 1e-12);
      EXPECT_NEAR(shipped.right.distortion[i], imported.right.distortion[i], 1e-12);
    }
  }
}

}  // namespace
}  // namespace pallet
