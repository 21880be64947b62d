#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pallet/core/pose.h"
#include "pallet/core/stereo_rig.h"
#include "pallet/model/eur_pallet.h"
#include "pallet/synth/sensor.h"

namespace pallet {

// A synthetic stereo scene, as a scene file (YAML, scenes/*.yaml) describes it. Lengths are in
// metres and poses are camera_from_X, where the camera is the rectified left camera. The rack
// frame is the nominal slot: where a pallet placed exactly would have its pallet frame.

// Procedural surface appearance. Albedo is the diffuse reflectance in [0, 1]; texture is a
// solid (3D) function of the point in the object's own frame, so both cameras see the same.
enum class MaterialKind {
  kWoodNew,      // light wood, grain varying per board, fine fibre texture
  kWoodDirty,    // grey-brown wood with dark blotches
  kPainted,      // painted wood: a colour with faint texture
  kTextureless,  // flat paint: no texture at all (a trap for stereo)
  kSlats,        // a repetitive slat pattern (a trap for stereo)
  kConcrete,
  kRackPaint,  // painted steel of beams and uprights
  kCardboard,
  kSteel,  // the forks
  // Issue 15's appearance model: sawn wood whose grain runs along each board (streaks much
  // longer than wide, rings that wander, knots, pores; the blocks' faces as below), the
  // panels of pressed chips that many blocks are made of, dark plastic pallets with little
  // texture, and the stretch film wrapped round a load (bright, smooth folds).
  kWood,
  kChipboard,
  kPlastic,
  kStretchWrap,
};
const char* ToString(MaterialKind kind);
bool ParseMaterialKind(const std::string& text, MaterialKind* kind);

struct Material {
  MaterialKind kind = MaterialKind::kWoodNew;
  double albedo = 0.55;
  // Relative amplitude of the fine texture (0 = none).
  double texture_contrast = 0.25;
  // The size of the fine texture's features.
  double feature_size_mm = 2.5;
  // For kSlats: the period of the pattern along x.
  double slat_period_mm = 20.0;
  // kWood: the grain's streaks along the board (their relative amplitude, and how many times
  // longer than wide they are), the fine pores' relative amplitude (isotropic), and knots per
  // square metre of board.
  double grain_contrast = 0.12;
  double grain_stretch = 20.0;
  double pore_contrast = 0.03;
  double knots_per_m2 = 3.0;
  // What the pallet's blocks show on their faces (kWood): side grain as the boards, the end
  // grain of a solid block (rings and pores), or pressed chips.
  enum class BlockFace { kSideGrain, kEndGrain, kChipboard } block_face = BlockFace::kEndGrain;
  // Ageing, each 0 (none) .. 1: weathering greys the wood toward a flat grey and opens cracks
  // along the grain; dirt darkens blotches; wet darkens large soft patches.
  double weathering = 0.0;
  double dirt = 0.0;
  double wet = 0.0;
  // The EPAL / EUR marks burnt into the faces of the outer and middle blocks.
  bool stamps = false;
  // Slots punched through a box's front face (its z-min face: a rack upright's face, whose
  // slots the beams' connectors hook into, every 50 mm or so): two columns of them, each
  // hole_inset_mm from a vertical edge of the face, hole_width_mm x hole_height_mm, every
  // hole_pitch_mm along the face's height (0: none). A hole shows the profile's dark inside
  // (hole_inside_share of the albedo), drawn on the face's plane.
  double hole_pitch_mm = 0.0;
  double hole_width_mm = 10.0;
  double hole_height_mm = 25.0;
  double hole_inset_mm = 12.0;
  double hole_inside_share = 0.15;
};
// An upright's painted steel, with its slots (every 50 mm).
Material UprightPreset();
// The default material of a kind.
Material MaterialPreset(MaterialKind kind);

// Which frame a box is placed in.
enum class SceneFrame { kCamera, kRack, kPallet };

struct SceneBox {
  std::string name;
  SceneFrame frame = SceneFrame::kRack;
  Pose frame_from_box = Pose::Identity();  // the box's centre and orientation
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
  Material material = MaterialPreset(MaterialKind::kCardboard);
};

// Appearance drawn at random for every frame (issue 15): with `random`, each render draws, from
// the scene's texture seed, the pallet's material (new yellow, weathered grey or dirty wood with
// grain of random direction-stretch, contrast and knots, wet patches, stamps, the blocks' face;
// a painted blue or red face; dark plastic), whether a stretch-wrapped load stands on it, and a
// factor on the exposure (log-uniform between the two bounds: from a dim window to one with a
// few per cent saturated). The draw is a function of the seed alone: DrawAppearance().
struct AppearanceSpec {
  bool random = false;
  double min_exposure_factor = 0.09;  // the nominal scenes' window at a mean grey of about 8
  double max_exposure_factor = 1.3;   // about 10% of their window saturated
  double painted_share = 0.12;        // of the frames: a painted face
  double plastic_share = 0.06;        // a plastic pallet
  double wrapped_load_share = 0.3;    // a stretch-wrapped load on the deck
  // With `rack_random` (issue 18's rack and volume suites), the rack's and the slot's look is
  // drawn too, from a stream of its own (the pallet's draw stays the same): the beams' and the
  // uprights' paint (albedo 0.12-0.6, texture contrast 0.03-0.15, features 1.5-6 mm), the
  // beam's depth (40-60 mm: rack beams differ, the beam locator assumes one), the wall behind
  // the slot (textured concrete, albedo 0.2-0.6, contrast 0.15-0.4, features 4-40 mm, or in
  // any_wall_share of the frames any material), every box's material (any kind, albedo
  // 0.1-0.8) and each light's intensity (times a factor log-uniform in the bounds).
  bool rack_random = false;
  double any_wall_share = 0.25;
  double min_light_factor = 0.1;
  double max_light_factor = 2.0;
};

struct PalletSpec {
  bool present = true;
  PalletSide side = PalletSide::kShort;
  Pose camera_from_pallet = Pose::Identity();
  Material material = MaterialPreset(MaterialKind::kWoodNew);
  // A face without pockets: boards flush with the face close both pocket openings.
  bool fake_face = false;
  // Pockets (0 = left, 1 = right) blocked by an object this far behind the face.
  std::vector<int> blocked_pockets;
  double blocked_depth_m = 0.10;
  Material blocker_material = MaterialPreset(MaterialKind::kCardboard);
};

// A load on the pallet, centred on the deck.
struct LoadSpec {
  bool present = false;
  Eigen::Vector3d size_m{0.76, 0.8, 1.16};  // width along the face, height, depth
  double setback_m = 0.02;                  // from the face
  Material material = MaterialPreset(MaterialKind::kCardboard);
};

// A pallet collar: four walls on the deck's rim, its front wall in the face plane when flush.
struct CollarSpec {
  bool present = false;
  double height_m = 0.195;
  double wall_thickness_m = 0.02;
  bool flush = true;
  double setback_m = 0.01;  // when not flush
  Material material = MaterialPreset(MaterialKind::kWoodNew);
};

struct RackSpec {
  bool present = true;
  Pose camera_from_rack = Pose::Identity();
  double bay_width_m = 2.7;
  double beam_height_m = 0.12;
  double beam_depth_m = 0.05;
  double beam_setback_m = 0.05;  // from the pallet face to the front beam's face
  double upright_width_m = 0.1;
  double level_height_m = 1.5;      // from this beam's top to the next beam's underside
  double floor_below_beam_m = 1.0;  // 0 or less: no floor
  enum class Back { kNone, kWall, kPallet } back = Back::kWall;
  double back_distance_m = 1.6;  // from the face plane to the wall or the pallet behind
  Material beam_material = MaterialPreset(MaterialKind::kRackPaint);
  Material upright_material = UprightPreset();
  Material wall_material = MaterialPreset(MaterialKind::kConcrete);
  Material floor_material = MaterialPreset(MaterialKind::kConcrete);
};

// Pallets in the neighbouring slots, at these offsets along the rack's x.
struct NeighbourSpec {
  std::vector<double> offsets_m;
  Material material = MaterialPreset(MaterialKind::kWoodDirty);
};

// The fork tines, in the camera frame: the camera sits at their base.
struct ForksSpec {
  bool present = false;
  double spacing_m = 0.52;  // centre to centre
  double width_m = 0.12;
  double thickness_m = 0.045;
  double top_below_camera_m = 0.09;
  double start_m = 0.05;  // where the tines enter the view, along z
  double length_m = 0.75;
  Material material = MaterialPreset(MaterialKind::kSteel);
};

// A point light in the camera frame. `intensity` is the photon rate per pixel (per ms of
// exposure) that a white surface facing the light 1 m away sends to the sensor.
struct LightSpec {
  std::string name;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  double intensity = 1000.0;
  bool shadows = true;
};

struct CameraSpec {
  // Samples per pixel along each axis (2 = 4 samples per pixel).
  int supersampling = 2;
  // The standard deviation of the Gaussian lens blur, 0 for none.
  double lens_blur_sigma_px = 0.6;
  // Write raw images with the rig's lens distortion (and rotation) instead of rectified ones.
  bool raw_distorted = false;
};

// The most a scene may ask of the renderer (Scene::Check): the image's side and its rendered
// pixels (width x height x supersampling^2; a ZED's 2K at supersampling 2 is 11 Mpx), and the
// lists' lengths.
constexpr int kMaxImageSidePx = 8192;
constexpr double kMaxRenderedPx = 40e6;
constexpr size_t kMaxNeighbours = 16;
constexpr size_t kMaxLights = 16;
constexpr size_t kMaxBoxes = 64;

struct Scene {
  std::string name;
  std::string source_path;  // the file it was read from
  StereoRig rig;
  std::string rig_path;
  CameraSpec camera;
  SensorOptions sensor;
  PalletSpec pallet;
  LoadSpec load;
  CollarSpec collar;
  RackSpec rack;
  NeighbourSpec neighbours;
  ForksSpec forks;
  std::vector<LightSpec> lights;
  // Light that reaches every surface from everywhere, as a photon rate like LightSpec's.
  double ambient = 150.0;
  // The photon rate of pixels that see nothing.
  double background = 0.0;
  std::vector<SceneBox> boxes;
  // Fixes the procedural textures; the sensor noise has its own seed per render.
  uint64_t texture_seed = 1;
  AppearanceSpec appearance;

  // Throws std::invalid_argument for a scene that cannot be rendered: a non-finite number, a
  // pallet behind the camera, a non-positive size, invalid sensor or camera options.
  void Check() const;
};

// The scene with its appearance drawn (AppearanceSpec) from its texture seed: the pallet's and the
// load's materials, the load, and the exposure set (appearance.random); the rack's, the wall's,
// the boxes' and the lights' (appearance.rack_random); the scene itself when both are off.
// `*summary`, when given, gets a short text of what was drawn ("wood grain 0.08 x31 ...").
Scene DrawAppearance(const Scene& scene, std::string* summary = nullptr);

// Moves and turns the rack about its origin (camera frame): by `offset_mm`, then yaw and roll in
// degrees; the pallet and whatever stands in the rack's frame move with it (the jitter of the
// evaluation's beam and volume groups).
void MoveRack(const Eigen::Vector3d& offset_mm, double yaw_deg, double roll_deg, Scene* scene);

// Reads a scene file. A scene may name a `base:` scene file (relative to itself) whose values it
// overrides key by key; lists are replaced whole. Throws InputError naming the file, the key and
// what is wrong: an unknown key, a missing field, a value of the wrong type, a non-finite number,
// a pallet behind the camera.
Scene LoadScene(const std::string& path);

// The same from YAML text; relative paths (rig, base) resolve against `directory`.
Scene ParseScene(const std::string& yaml_text, const std::string& source_name,
                 const std::string& directory);

}  // namespace pallet
