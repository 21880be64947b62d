// Suite files: what they hold, and the errors a hand-edited one gets.
#include "pallet/eval/suite.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "pallet/core/error.h"
#include "pallet/eval/evaluation.h"

namespace pallet {
namespace {

const std::string kScenes = std::string(PALLET_SOURCE_DIR) + "/scenes";

Suite Parse(const std::string& text) { return ParseSuite(text, "suite.yaml", kScenes); }

// The InputError's message for `text` (empty when it parses).
std::string ErrorOf(const std::string& text) {
  try {
    Parse(text);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Suite, ReadsGroupsScenesAndRequirements) {
  const Suite suite = Parse(
      "name: s\nseed: 5\nvariants: [full, coarse_only]\ngroups:\n"
      "  - {name: faces, kind: detection, scenes: [short_nominal.yaml, long_nominal.yaml],\n"
      "     frames: 2, jitter_mm: [25, 20, 20], jitter_yaw_deg: 3,\n"
      "     require: {min_detection_rate: 0.9, max_rms_mm: 0.5, max_false_found: 0}}\n"
      "  - {name: grid, kind: placement, scene: short_forks.yaml, lateral_mm: [-25, 0, 25],\n"
      "     vertical_mm: [-20, 20], depth_mm: [-20, 20]}\n"
      "  - name: inline\n"
      "    kind: repeatability\n"
      "    scene: {base: short_nominal.yaml, pallet: {yaw_deg: 4}}\n");
  EXPECT_EQ(suite.name, "s");
  EXPECT_EQ(suite.seed, 5u);
  ASSERT_EQ(suite.variants.size(), 2u);
  EXPECT_EQ(suite.variants[1], Variant::kCoarseOnly);
  ASSERT_EQ(suite.groups.size(), 3u);
  const SuiteGroup& faces = suite.groups[0];
  EXPECT_EQ(faces.kind, GroupKind::kDetection);
  ASSERT_EQ(faces.scenes.size(), 2u);
  EXPECT_EQ(faces.scenes[1].name, "long_nominal");
  EXPECT_EQ(faces.side, PalletSide::kShort);  // the first scene's
  EXPECT_EQ(faces.expected, Status::kFound);
  EXPECT_DOUBLE_EQ(faces.jitter_mm.y(), 20.0);
  EXPECT_DOUBLE_EQ(faces.require.min_detection_rate, 0.9);
  EXPECT_DOUBLE_EQ(faces.require.max_rms_mm[2], 0.5);
  EXPECT_EQ(faces.require.max_false_found, 0);
  EXPECT_TRUE(std::isnan(faces.require.max_std_mm));
  EXPECT_TRUE(faces.vary_texture);
  const SuiteGroup& grid = suite.groups[1];
  EXPECT_TRUE(grid.scenes[0].forks.present);
  EXPECT_FALSE(grid.vary_texture);
  // The reference, the 3 x 2 grid (no 0, 0 in it), the two depths.
  Suite one = suite;
  one.groups = {grid};
  EXPECT_EQ(CountFrames(one), 1 + 6 + 2);
  const SuiteGroup& inline_group = suite.groups[2];
  EXPECT_EQ(inline_group.frames, 10);  // a repeatability group's default
  EXPECT_EQ(inline_group.scenes[0].name, "inline");
  EXPECT_NEAR(
      YawPitchRollFromRotation(inline_group.scenes[0].pallet.camera_from_pallet.linear()).yaw_deg,
      4.0, 1e-9);
}

TEST(Suite, AVolumeGroupSaysWhetherItsSlotsAreEmpty) {
  // By default what the group expects says it; an empty slot too dark to measure says so itself.
  const Suite suite = Parse(
      "groups:\n"
      "  - {name: a, kind: volume, scene: short_empty_slot.yaml, volume_mm: [800, 400, 1200]}\n"
      "  - {name: b, kind: volume, scene: short_empty_slot.yaml, volume_mm: [800, 400, 1200],\n"
      "     expect: occupied}\n"
      "  - {name: c, kind: volume, scene: short_empty_slot.yaml, volume_mm: [800, 400, 1200],\n"
      "     expect: cannot_tell, empty: true}\n");
  ASSERT_EQ(suite.groups.size(), 3u);
  EXPECT_TRUE(suite.groups[0].volume_empty);
  EXPECT_FALSE(suite.groups[1].volume_empty);
  EXPECT_TRUE(suite.groups[2].volume_empty);
  EXPECT_EQ(suite.groups[2].expected_volume, "cannot_tell");
}

TEST(Suite, TheProjectsSuitesParse) {
  for (const char* name : {"smoke", "short", "long", "rack"}) {
    const Suite suite = LoadSuite(kScenes + "/suites/" + name + ".yaml");
    EXPECT_GT(CountFrames(suite), 10) << name;
  }
}

TEST(Suite, ErrorsNameTheFileTheLineAndTheKey) {
  struct Case {
    const char* text;
    const char* expected;
  };
  const Case cases[] = {
      {"", "a suite file must be a map"},
      {"name: x\n", "suite.yaml:1:1: key 'groups' is missing"},
      {"groups: []\n", "key 'groups': expected a list of at least one group"},
      {"groups:\n  - {name: a, kind: detection, scene: short_nominal.yaml, framez: 2}\n",
       "suite.yaml:2:59: key 'groups[0].framez': unknown key"},
      {"groups:\n  - {name: a, kind: sweep, scene: short_nominal.yaml}\n",
       "key 'groups[0].kind': unknown kind 'sweep'"},
      {"groups:\n  - {name: a, kind: detection, scene: nowhere.yaml}\n",
       "key 'groups[0].scene': no such scene file"},
      {"groups:\n  - {name: a, kind: detection, scene: short_nominal.yaml, frames: 0}\n",
       "key 'groups[0].frames': must be in [1, 10000]"},
      {"groups:\n  - {name: a, kind: detection, scene: short_nominal.yaml, expect: lost}\n",
       "key 'groups[0].expect': unknown status 'lost'"},
      {"groups:\n  - {name: a, kind: detection, scene: short_nominal.yaml,\n"
       "     require: {max_rms_mm: .nan}}\n",
       "key 'groups[0].require.max_rms_mm': the number is not finite"},
      {"groups:\n  - {name: a, kind: detection, scene: short_nominal.yaml,\n"
       "     require: {max_rms_mm: [1, 2]}}\n",
       "key 'groups[0].require.max_rms_mm': expected a list of 3 numbers, got 2"},
      {"groups:\n  - {name: a, kind: placement, scene: short_nominal.yaml}\n",
       "key 'groups[0].lateral_mm' is missing"},
      {"groups:\n  - {name: a, kind: detection, scene: short_nominal.yaml, lateral_mm: [1]}\n",
       "only a placement group has a grid"},
      {"groups:\n  - {name: a, kind: repeatability,\n"
       "     scenes: [short_nominal.yaml, short_dirty.yaml]}\n",
       "a repeatability group has one scene"},
      {"groups:\n  - {name: a, kind: timing, scene: short_nominal.yaml}\n"
       "  - {name: a, kind: timing, scene: short_nominal.yaml}\n",
       "the group name 'a' appears twice"},
      {"variants: [full, fast]\ngroups:\n  - {name: a, kind: timing, scene: short_nominal.yaml}\n",
       "key 'variants[1]': unknown variant 'fast'"},
      // A scene written in place is checked like a scene file, with the suite's lines.
      {"groups:\n  - name: a\n    kind: detection\n    scene: {base: short_nominal.yaml,\n"
       "            pallet: {colour: red}}\n",
       "suite.yaml:5:22: key 'pallet.colour': unknown key"},
      {"groups: [\n", "suite.yaml:2:1: not valid YAML"},
      // Beam and volume groups (issue 18).
      {"groups:\n  - {name: a, kind: volume, scene: short_empty_slot.yaml}\n",
       "key 'groups[0].volume_mm' is missing"},
      {"groups:\n  - {name: a, kind: volume, scene: short_empty_slot.yaml,\n"
       "     volume_mm: [800, 0, 1200]}\n",
       "key 'groups[0].volume_mm': each must be in [10, 5000] mm"},
      {"groups:\n  - {name: a, kind: volume, scene: short_empty_slot.yaml,\n"
       "     volume_mm: [800, 400, 1200], expect: found}\n",
       "unknown verdict 'found' (known: free, occupied, cannot_tell)"},
      {"groups:\n  - {name: a, kind: beam, scene: short_empty_slot.yaml, expect: no_pallet}\n",
       "unknown status 'no_pallet' (known: found, no_rack, low_confidence)"},
      {"groups:\n  - {name: a, kind: detection, scene: short_nominal.yaml,\n"
       "     volume_mm: [800, 400, 1200]}\n",
       "key 'groups[0].volume_mm': not a key of a detection group"},
      {"groups:\n  - {name: a, kind: beam, scene: short_empty_slot.yaml,\n"
       "     expected_edge_mm: [0, 72, -5]}\n",
       "key 'groups[0].expected_edge_mm': expected x and y within"},
      {"groups:\n  - {name: a, kind: beam, scene: short_empty_slot.yaml, jitter_roll_deg: 20}\n",
       "key 'groups[0].jitter_roll_deg': must be at most 10 deg"},
      {"groups:\n  - {name: a, kind: beam, scene: short_empty_slot.yaml,\n"
       "     require: {max_false_free: -1}}\n",
       "key 'groups[0].require.max_false_free': must not be negative"},
      {"groups:\n  - {name: a, kind: beam, scene: short_empty_slot.yaml, empty: true}\n",
       "key 'groups[0].empty': not a key of a beam group"},
      {"groups:\n  - {name: a, kind: volume, scene: short_empty_slot.yaml,\n"
       "     volume_mm: [800, 400, 1200], empty: maybe}\n",
       "key 'groups[0].empty'"},
      {"groups:\n  - {name: a, kind: placement, scene: short_nominal.yaml, frames: 1000,\n"
       "     lateral_mm: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10], vertical_mm: [1, 2, 3, 4, 5, 6, 7, 8, 9, "
       "10]}\n",
       "the group asks for 101000 frames, at most 100000"},
  };
  for (const Case& c : cases) {
    const std::string error = ErrorOf(c.text);
    EXPECT_NE(error.find(c.expected), std::string::npos)
        << "suite:\n"
        << c.text << "\nerror: " << error << "\nexpected: " << c.expected;
  }
  EXPECT_THROW(LoadSuite("/nonexistent/suite.yaml"), InputError);
}

}  // namespace
}  // namespace pallet
