// The truck_from_camera file: YAML and JSON as OpenCV's FileStorage writes them, and the errors
// for what cannot be used.
#include "pallet/locate/report.h"

#include <string>

#include <gtest/gtest.h>

#include "pallet/core/error.h"

namespace pallet {
namespace {

// The camera 1.2 m behind the forks' reference point, 0.3 m up, looking along the truck's x.
constexpr char kYaml[] =
    "%YAML:1.0\n"
    "truck_from_camera: !!opencv-matrix\n"
    "  rows: 4\n"
    "  cols: 4\n"
    "  dt: d\n"
    "  data: [ 0., 0., 1., -1.2, -1., 0., 0., 0., 0., -1., 0., 0.3, 0., 0., 0., 1. ]\n";

// The message of the InputError that parsing `text` throws (empty when none).
std::string ErrorOf(const std::string& text) {
  try {
    ParseTruckFromCamera(text, "truck.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(TruckFromCamera, YamlAndJsonRead) {
  const Pose yaml = ParseTruckFromCamera(kYaml, "truck.yaml");
  EXPECT_NEAR((yaml.translation() - Eigen::Vector3d(-1.2, 0.0, 0.3)).norm(), 0.0, 1e-12);
  // The camera's z (optical axis) is the truck's x (forward).
  EXPECT_NEAR((yaml.linear() * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitX()).norm(), 0.0,
              1e-12);
  const Pose json = ParseTruckFromCamera(
      R"({"truck_from_camera": {"type_id": "opencv-matrix", "rows": 4, "cols": 4, "dt": "d",
          "data": [0, 0, 1, -1.2, -1, 0, 0, 0, 0, -1, 0, 0.3, 0, 0, 0, 1]}})",
      "truck.json");
  EXPECT_TRUE(json.isApprox(yaml));
}

TEST(TruckFromCamera, UnusableFilesAreNamed) {
  struct Case {
    std::string text;
    std::string what;
  };
  const std::string matrix = "truck_from_camera: !!opencv-matrix\n  rows: 4\n  cols: 4\n  dt: d\n";
  const Case cases[] = {
      {"", "empty"},
      {"%YAML:1.0\nother: 1\n", "no key 'truck_from_camera'"},
      {"%YAML:1.0\n" + matrix + "  data: [ 1., 0., 0. ]\n", "malformed"},
      {"%YAML:1.0\n" + matrix +
           "  data: [ 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., "
           "0., 0., .Nan ]\n",
       "non-finite"},
      {"%YAML:1.0\n" + matrix +
           "  data: [ 2., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., "
           "0., 0., 1. ]\n",
       "not orthonormal"},
      {"%YAML:1.0\ntruck_from_camera: [ 1, 2, 3 ]\n", "!!opencv-matrix"},
      // A claim of rows and cols is checked before anything is allocated for it.
      {"%YAML:1.0\ntruck_from_camera: !!opencv-matrix\n  rows: 100000000\n  cols: 100000000\n"
       "  dt: d\n  data: [ 1. ]\n",
       "at most 4"},
      {"<?xml version=\"1.0\"?>\n<opencv_storage/>\n", "XML"},
      {"%YAML:1.0\ntruck_from_camera: [ 1, 2\n", "not a valid"},
  };
  for (const Case& c : cases) {
    const std::string error = ErrorOf(c.text);
    EXPECT_NE(error.find("truck.yaml"), std::string::npos) << c.text << " -> " << error;
    EXPECT_NE(error.find(c.what), std::string::npos) << c.text << " -> " << error;
  }
}

}  // namespace
}  // namespace pallet
