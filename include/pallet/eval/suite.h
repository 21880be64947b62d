#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pallet/core/status.h"
#include "pallet/model/eur_pallet.h"
#include "pallet/synth/scene.h"

namespace pallet {

// What a group of frames measures (SPEC §6).
enum class GroupKind {
  kDetection,      // many scenes, each frame's status against the expected one, and the errors
  kRepeatability,  // one pose, fresh noise per frame: the spread of the estimates
  kPlacement,      // a grid of pallet placements: the error of the estimated change of pose
  kTiming,         // Localize repeated on a few frames, one at a time: the stage timings
  // Issue 18, the drop-off: the rack and whatever is in the group's scenes move by the jitter.
  kBeam,    // the rack's front beam (BeamLocator): its status and the edge's error
  kVolume,  // the free-volume check on the beam (VolumeChecker::CheckOnBeam): its verdict
};

// "detection", "repeatability", "placement", "timing", "beam", "volume".
const char* ToString(GroupKind kind);

// Beam and volume groups: the rack moves with the jitter, the localizer does not run.
inline bool IsRackGroup(GroupKind kind) {
  return kind == GroupKind::kBeam || kind == GroupKind::kVolume;
}

// The localizer's configurations a suite compares (the ablation).
enum class Variant {
  kFull,        // the product as shipped
  kCoarseOnly,  // no Ceres refinement: the pose from the plane and the template
  kNoSubpixel,  // the stereo stage without its sub-pixel disparity refinement
};

// "full", "coarse_only", "no_subpixel".
const char* ToString(Variant variant);

// Limits a group must meet, checked on the full variant (or on the only variant of a run of
// one, so an ablation alone shows what a broken stage gives); NaN or a negative count: not
// checked.
struct GroupRequirements {
  static constexpr double kUnset = std::numeric_limits<double>::quiet_NaN();
  double min_detection_rate = kUnset;  // share of frames whose status is the expected one
  int max_false_found = -1;            // frames reported found where the truth says otherwise
  int max_false_free = -1;             // volume: frames reported free that are not
  // RMS error of the position axes x, y, z (a suite gives one number for all or a list of 3).
  std::array<double, 3> max_rms_mm{kUnset, kUnset, kUnset};
  double max_worst_mm = kUnset;  // largest error of any position axis
  double max_rms_yaw_deg = kUnset;
  double min_within_2sigma = kUnset;  // share of axis errors within 2 reported sigma
  double max_std_mm = kUnset;         // repeatability: standard deviation of each axis
  double max_change_rms_mm = kUnset;  // placement: RMS error of the estimated change, each axis
};

struct SuiteGroup {
  std::string name;
  GroupKind kind = GroupKind::kDetection;
  PalletSide side = PalletSide::kShort;  // the side the localizer is asked for
  std::vector<Scene> scenes;             // detection: any number; the other kinds: exactly one
  Status expected = Status::kFound;      // detection and beam (found, no_rack, low_confidence)
  // Volume: "free", "occupied" or "cannot_tell" (VolumeStatus), for a box of volume_mm (width
  // along the beam, height, depth into the rack) standing on the beam.
  std::string expected_volume = "free";
  // Volume: whether nothing stands in the box (the scenes' truth; suite key `empty`, by default
  // whether the group expects free). A `free` on such a frame is not a free volume that is not:
  // an empty slot too dark to measure expects cannot_tell, and at the exposure its camera hint
  // asks for may be measured and free.
  bool volume_empty = true;
  Eigen::Vector3d volume_mm = Eigen::Vector3d::Zero();
  // Beam and volume: where the beam's top front edge is expected (camera frame, mm); NaN: the
  // side's nominal slot (a face at the envelope's nominal distance on a beam 50 mm behind it).
  Eigen::Vector3d expected_edge_mm = Eigen::Vector3d::Constant(GroupRequirements::kUnset);
  int frames = 1;  // per scene (placement: per grid point)
  // Each frame moves the pallet by a uniform draw within +-jitter (camera frame) and turns it by
  // +-jitter_yaw_deg; with vary_texture, each frame gets its own texture seed. In beam and volume
  // groups the rack moves (with the pallet and the boxes in it) and rolls by +-jitter_roll_deg.
  Eigen::Vector3d jitter_mm = Eigen::Vector3d::Zero();
  double jitter_yaw_deg = 0.0;
  double jitter_roll_deg = 0.0;
  bool vary_texture = true;
  // Placement: the pallet moves over lateral x vertical at depth 0, and along depth at 0, 0
  // (offsets in the camera frame, mm). The frame at 0, 0, 0 is the reference of the change.
  std::vector<double> lateral_mm;
  std::vector<double> vertical_mm;
  std::vector<double> depth_mm;
  int timing_repeats = 5;  // timing: Localize calls per frame
  GroupRequirements require;
};

// What the group expects as text: its status, or a volume group's verdict.
std::string ExpectedText(const SuiteGroup& group);

struct Suite {
  std::string name;
  std::string source_path;
  std::string description;
  std::vector<Variant> variants{Variant::kFull};
  uint64_t seed = 1;  // the noise and jitter of every frame derive from it
  std::vector<SuiteGroup> groups;
};

// Reads a suite file (YAML):
//   name: short_full
//   description: text
//   seed: 1
//   variants: [full, coarse_only, no_subpixel]
//   groups:
//     - name: faces
//       kind: detection              # detection | repeatability | placement | timing | beam
//                                    # | volume
//       side: short                  # default: the first scene's pallet side
//       scenes: [../short_nominal.yaml, {base: ../long_nominal.yaml, name: x, ...}]
//       scene: ../short_nominal.yaml # the same for one scene
//       expect: found                # found | no_pallet | pocket_blocked | outside_envelope;
//                                    # beam: found | no_rack | low_confidence; volume: free |
//                                    # occupied | cannot_tell
//       volume_mm: [800, 400, 1200]  # volume: the box on the beam
//       expected_edge_mm: [0, 72, 1000]  # beam, volume
//       frames: 3
//       jitter_mm: [25, 20, 20]
//       jitter_yaw_deg: 3
//       jitter_roll_deg: 0.5         # beam, volume
//       vary_texture: true
//       lateral_mm: [-25, 0, 25]     # placement
//       vertical_mm: [-20, 0, 20]
//       depth_mm: [-20, 20]
//       timing_repeats: 5
//       require: {min_detection_rate: 1, max_false_found: 0, max_rms_mm: [0.3, 0.3, 0.15], ...}
//                                    # volume: max_false_free too
// A scene is a scene file relative to the suite, or a scene written in place (its `base:` and
// rig relative to the suite). Throws InputError naming the file, the line and the key.
Suite LoadSuite(const std::string& path);

// The same from text; relative paths resolve against `directory`.
Suite ParseSuite(const std::string& yaml_text, const std::string& source_name,
                 const std::string& directory);

}  // namespace pallet
