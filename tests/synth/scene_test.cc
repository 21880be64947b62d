// Scene files: every shipped scene loads and renders; bad files get an error that names the
// file, the key and what is wrong.
#include "pallet/synth/scene.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "pallet/core/error.h"
#include "pallet/synth/renderer.h"

namespace pallet {
namespace {

namespace fs = std::filesystem;
const std::string kScenes = std::string(PALLET_SOURCE_DIR) + "/scenes";

// The message of the InputError that parsing `text` throws (empty when none).
std::string ErrorOf(const std::string& text) {
  try {
    ParseScene(text, "bad.yaml", kScenes);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

constexpr char kMinimal[] =
    "rig: {width: 640, height: 360, focal_px: 350, baseline_mm: 120}\n"
    "pallet: {side: short, position_mm: [0, 0, 950]}\n";

TEST(SceneFile, MinimalSceneLoadsWithDefaults) {
  const Scene scene = ParseScene(kMinimal, "minimal.yaml", kScenes);
  EXPECT_EQ(scene.name, "minimal");
  EXPECT_EQ(scene.rig.image_size, cv::Size(640, 360));
  EXPECT_NEAR(scene.pallet.camera_from_pallet.translation().z(), 0.95, 1e-12);
  // The rack's slot is at the nominal distance, at the pallet's height.
  EXPECT_NEAR(scene.rack.camera_from_rack.translation().z(), 0.95, 1e-12);
}

TEST(SceneFile, BaseIsOverriddenKeyByKey) {
  const Scene scene = ParseScene(
      "base: short_nominal.yaml\npallet: {position_mm: [5, 10, 960], yaw_deg: 2}\nlights: []\n",
      "child.yaml", kScenes);
  const Scene base = LoadScene(kScenes + "/short_nominal.yaml");
  EXPECT_EQ(scene.pallet.side, base.pallet.side);  // kept from the base
  EXPECT_EQ(scene.pallet.material.kind, base.pallet.material.kind);
  EXPECT_NEAR(scene.pallet.camera_from_pallet.translation().x(), 0.005, 1e-12);
  EXPECT_NEAR(YawPitchRollFromRotation(scene.pallet.camera_from_pallet.linear()).yaw_deg, 2.0,
              1e-9);
  EXPECT_TRUE(scene.lights.empty());  // lists are replaced whole
  EXPECT_FALSE(base.lights.empty());
  // The rack follows the pallet's height, not its lateral offset.
  EXPECT_NEAR(scene.rack.camera_from_rack.translation().y(), 0.010, 1e-12);
  EXPECT_NEAR(scene.rack.camera_from_rack.translation().x(), 0.0, 1e-12);
}

TEST(SceneFile, UnknownKeyIsNamed) {
  const std::string error = ErrorOf(std::string(kMinimal) + "lightz: []\n");
  EXPECT_NE(error.find("bad.yaml:3"), std::string::npos) << error;
  EXPECT_NE(error.find("'lightz'"), std::string::npos) << error;
  EXPECT_NE(error.find("unknown key"), std::string::npos) << error;
  const std::string nested = ErrorOf(
      "rig: {width: 640, height: 360, focal_px: 350, baseline_mm: 120}\n"
      "pallet: {side: short, position_mm: [0, 0, 950], colour: red}\n");
  EXPECT_NE(nested.find("'pallet.colour'"), std::string::npos) << nested;
}

TEST(SceneFile, MissingFieldIsNamed) {
  const std::string no_position = ErrorOf(
      "rig: {width: 640, height: 360, focal_px: 350, baseline_mm: 120}\npallet: {side: short}\n");
  EXPECT_NE(no_position.find("bad.yaml"), std::string::npos) << no_position;
  EXPECT_NE(no_position.find("'pallet.position_mm' is missing"), std::string::npos) << no_position;
  const std::string no_rig = ErrorOf("pallet: {side: short, position_mm: [0, 0, 950]}\n");
  EXPECT_NE(no_rig.find("'rig' is missing"), std::string::npos) << no_rig;
  const std::string no_focal = ErrorOf(
      "rig: {width: 640, height: 360, baseline_mm: 120}\npallet: {side: short, position_mm: [0, 0, "
      "950]}\n");
  EXPECT_NE(no_focal.find("'rig.focal_px' is missing"), std::string::npos) << no_focal;
}

TEST(SceneFile, NonFiniteNumberIsNamed) {
  for (const char* value : {".nan", ".inf", "-.inf"}) {
    const std::string error =
        ErrorOf(std::string("rig: {width: 640, height: 360, focal_px: 350, baseline_mm: 120}\n"
                            "pallet: {side: short, position_mm: [0, ") +
                value + ", 950]}\n");
    EXPECT_NE(error.find("'pallet.position_mm[1]'"), std::string::npos) << error;
    EXPECT_NE(error.find("not finite"), std::string::npos) << error;
  }
  const std::string ambient = ErrorOf(std::string(kMinimal) + "ambient: .nan\n");
  EXPECT_NE(ambient.find("'ambient'"), std::string::npos) << ambient;
}

TEST(SceneFile, PalletBehindTheCameraIsAnError) {
  const std::string error = ErrorOf(
      "rig: {width: 640, height: 360, focal_px: 350, baseline_mm: 120}\n"
      "pallet: {side: short, position_mm: [0, 0, -950]}\n");
  EXPECT_NE(error.find("'pallet.position_mm'"), std::string::npos) << error;
  EXPECT_NE(error.find("behind the camera"), std::string::npos) << error;
  // Turned far enough, part of the face is behind the camera too.
  const std::string turned = ErrorOf(
      "rig: {width: 640, height: 360, focal_px: 350, baseline_mm: 120}\n"
      "pallet: {side: short, position_mm: [0, 0, 300], yaw_deg: 80}\n");
  EXPECT_NE(turned.find("behind the camera"), std::string::npos) << turned;
}

// A minimal scene with extra keys inside `pallet:` and at the top level.
std::string Minimal(const std::string& pallet_extra, const std::string& top_extra) {
  return "rig: {width: 640, height: 360, focal_px: 350, baseline_mm: 120}\n"
         "pallet: {side: short, position_mm: [0, 0, 950]" +
         (pallet_extra.empty() ? "" : ", " + pallet_extra) + "}\n" + top_extra;
}

// A scene cannot ask for more than a frame may cost (issue 16: 1000 neighbours rendered
// 1.6 GB): the image's size and the lists' lengths are bounded, with the limit in the message.
TEST(SceneFile, WhatAFrameMayCostIsBounded) {
  std::string offsets;
  for (int i = 0; i < 1000; ++i) offsets += (i ? ", " : "") + std::to_string(1000 * (i + 1));
  const std::string texts[] = {
      Minimal("", "neighbours: {offsets_mm: [" + offsets + "]}\n"),
      "rig: {width: 20000, height: 360, focal_px: 350, baseline_mm: 120}\n"
      "pallet: {side: short, position_mm: [0, 0, 950]}\n",
      "rig: {width: 6000, height: 4000, focal_px: 3000, baseline_mm: 120}\n"
      "pallet: {side: short, position_mm: [0, 0, 950]}\ncamera: {supersampling: 2}\n",
  };
  for (const std::string& text : texts) {
    try {
      ParseScene(text, "limits.yaml", ".");
      ADD_FAILURE() << "accepted: " << text.substr(0, 80);
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("at most"), std::string::npos) << e.what();
    }
  }
  // A ZED's 2K frames at the default supersampling are within the bounds.
  EXPECT_NO_THROW(
      ParseScene("rig: {width: 2208, height: 1242, focal_px: 1400, baseline_mm: 120}\n"
                 "pallet: {side: short, position_mm: [0, 0, 950]}\n",
                 "zed2k.yaml", "."));
}

TEST(SceneFile, WrongTypesAndValuesAreNamed) {
  struct Case {
    std::string text;
    std::string key;
    std::string what;
  };
  const Case cases[] = {
      {Minimal("", "camera: {supersampling: two}\n"), "'camera.supersampling'",
       "expected a number"},
      {Minimal("", "camera: {supersampling: 20}\n"), "'camera.supersampling'", "between 1 and 8"},
      {Minimal("", "sensor: {bit_depth: 7}\n"), "'sensor.bit_depth'", "between 8 and 16"},
      {Minimal("", "sensor: {exposure_ms: -1}\n"), "'sensor.exposure_ms'", "positive"},
      {Minimal("material: marble", ""), "'pallet.material'", "unknown material"},
      {Minimal("blocked_pockets: [middle]", ""), "'pallet.blocked_pockets[0]'",
       "'left' or 'right'"},
      {Minimal("", "lights: [{position_mm: [0, 0], intensity: 1}]\n"), "'lights[0].position_mm'",
       "3 numbers"},
      {Minimal("", "lights: [{position_mm: [0, 0, 0]}]\n"), "'lights[0].intensity' is missing", ""},
      {Minimal("", "rack: {back: window}\n"), "'rack.back'", "'wall', 'pallet' or 'none'"},
      {Minimal("", "base: no_such_base.yaml\n"), "'base'", "no such file"},
      {"rig: no_such_rig.yaml\npallet: {side: short, position_mm: [0, 0, 950]}\n", "'rig'",
       "no such file"},
      {"rig: {width: 640, height: 360, focal_px: 350, baseline_mm: 120}\n"
       "pallet: {side: wide, position_mm: [0, 0, 950]}\n",
       "'pallet.side'", "'short' or 'long'"},
      {Minimal("", "ambient: 100\nambient: 200\n"), "'ambient'", "appears twice"},
  };
  for (const Case& c : cases) {
    const std::string error = ErrorOf(c.text);
    EXPECT_NE(error.find("bad.yaml"), std::string::npos) << c.text << " -> " << error;
    EXPECT_NE(error.find(c.key), std::string::npos) << c.text << " -> " << error;
    EXPECT_NE(error.find(c.what), std::string::npos) << c.text << " -> " << error;
  }
}

// Found by tests/fuzz/scene_fuzz.cc: a base (or rig) whose name is too long for the file system
// let std::filesystem_error out of the reader.
TEST(SceneFile, FuzzFileNameTooLongIsNoSuchFile) {
  const std::string name(300, 'x');
  const std::string base = ErrorOf(Minimal("", "base: sho" + name + "rt_nominal.yaml\n"));
  EXPECT_NE(base.find("'base'"), std::string::npos) << base;
  EXPECT_NE(base.find("no such file"), std::string::npos) << base;
  const std::string rig =
      ErrorOf("rig: " + name + ".yaml\npallet: {side: short, position_mm: [0, 0, 950]}\n");
  EXPECT_NE(rig.find("'rig'"), std::string::npos) << rig;
  EXPECT_NE(rig.find("no such file"), std::string::npos) << rig;
}

// A base that names a device or a folder is refused before it is read: /dev/zero would never end.
TEST(SceneFile, BaseThatIsNotARegularFileIsAnError) {
  for (const char* base : {"/dev/zero", "/dev/null", "."}) {
    const std::string error = ErrorOf(Minimal("", std::string("base: ") + base + "\n"));
    EXPECT_NE(error.find("not a regular file"), std::string::npos) << base << " -> " << error;
  }
}

TEST(SceneFile, MalformedYamlAndMissingFilesAreErrors) {
  const std::string error = ErrorOf("pallet: {side: short\n");
  EXPECT_NE(error.find("bad.yaml:"), std::string::npos) << error;
  EXPECT_NE(error.find("not valid YAML"), std::string::npos) << error;
  EXPECT_NE(ErrorOf("").find("must be a map"), std::string::npos);
  try {
    LoadScene("/nonexistent/scene.yaml");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/scene.yaml"), std::string::npos);
  }
}

// Every scene in scenes/ loads, and renders at a quarter of its resolution with its pallet in
// view. Suites (files with a top-level `suite` key) are not scenes.
TEST(SceneFile, EveryShippedSceneLoadsAndRenders) {
  int count = 0;
  for (const auto& entry : fs::directory_iterator(kScenes)) {
    if (entry.path().extension() != ".yaml") continue;
    std::ifstream file(entry.path());
    const std::string first((std::istreambuf_iterator<char>(file)),
                            std::istreambuf_iterator<char>());
    if (first.find("\nsuite:") != std::string::npos || first.rfind("suite:", 0) == 0) continue;
    SCOPED_TRACE(entry.path().string());
    Scene scene = LoadScene(entry.path().string());
    ++count;
    const Rectification rect = scene.rig.ComputeRectification();
    const cv::Size small(scene.rig.image_size.width / 4, scene.rig.image_size.height / 4);
    scene.rig = MakeRectifiedRig(small, rect.FocalPx() / 4, rect.BaselineM());
    scene.camera.supersampling = 1;
    scene.camera.raw_distorted = false;
    const RenderedFrame frame = RenderStereoFrame(scene, 1);
    EXPECT_EQ(frame.left.size(), small);
    if (!scene.pallet.present) continue;
    for (const cv::Point2d& corner : frame.face_corners_px) {
      EXPECT_TRUE(cv::Rect2d(0, 0, small.width, small.height).contains(corner));
    }
  }
  EXPECT_GE(count, 1);
}

}  // namespace
}  // namespace pallet
