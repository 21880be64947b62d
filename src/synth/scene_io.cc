// Scene files: YAML read with yaml-cpp, checked key by key so that a hand-edited file gets an
// error that names the file, the line, the key and what is wrong.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "../core/yaml_reader.h"
#include "pallet/core/envelope.h"
#include "pallet/core/error.h"
#include "pallet/synth/scene.h"
#include "scene_node.h"

namespace pallet {
namespace {

namespace fs = std::filesystem;
using Reader = internal::YamlReader;

// Which of the required fields a file (or its base) has set.
struct SceneFields {
  bool rig = false;
  bool side = false;
  bool position = false;
  bool rack_position = false;
};

// Applies `node`'s keys onto `*material`; a plain string names a preset.
void ReadMaterial(const Reader& r, const YAML::Node& node, const std::string& key, Material* m) {
  auto kind_of = [&](const YAML::Node& n, const std::string& k) {
    MaterialKind kind;
    if (!ParseMaterialKind(r.String(n, k), &kind)) {
      std::string known;
      for (MaterialKind candidate :
           {MaterialKind::kWoodNew, MaterialKind::kWoodDirty, MaterialKind::kPainted,
            MaterialKind::kTextureless, MaterialKind::kSlats, MaterialKind::kConcrete,
            MaterialKind::kRackPaint, MaterialKind::kCardboard, MaterialKind::kSteel,
            MaterialKind::kWood, MaterialKind::kChipboard, MaterialKind::kPlastic,
            MaterialKind::kStretchWrap}) {
        known += std::string(known.empty() ? "" : ", ") + ToString(candidate);
      }
      r.Fail(n, k, "unknown material '" + n.Scalar() + "' (known: " + known + ")");
    }
    return kind;
  };
  if (node.IsScalar()) {
    *m = MaterialPreset(kind_of(node, key));
    return;
  }
  r.CheckKeys(node, key,
              {"type", "albedo", "texture_contrast", "feature_size_mm", "slat_period_mm",
               "grain_contrast", "grain_stretch", "pore_contrast", "knots_per_m2", "block_face",
               "weathering", "dirt", "wet", "stamps", "hole_pitch_mm", "hole_width_mm",
               "hole_height_mm", "hole_inset_mm", "hole_inside_share"});
  if (const YAML::Node n = node["type"]) *m = MaterialPreset(kind_of(n, key + ".type"));
  if (const YAML::Node n = node["albedo"]) {
    m->albedo = r.Number(n, key + ".albedo");
    if (m->albedo < 0 || m->albedo > 1) r.Fail(n, key + ".albedo", "must be in [0, 1]");
  }
  if (const YAML::Node n = node["texture_contrast"])
    m->texture_contrast = r.NonNegative(n, key + ".texture_contrast");
  if (const YAML::Node n = node["feature_size_mm"])
    m->feature_size_mm = r.Positive(n, key + ".feature_size_mm");
  if (const YAML::Node n = node["slat_period_mm"])
    m->slat_period_mm = r.Positive(n, key + ".slat_period_mm");
  if (const YAML::Node n = node["grain_contrast"])
    m->grain_contrast = r.NonNegative(n, key + ".grain_contrast");
  if (const YAML::Node n = node["grain_stretch"]) {
    m->grain_stretch = r.Number(n, key + ".grain_stretch");
    if (m->grain_stretch < 1) r.Fail(n, key + ".grain_stretch", "must be at least 1");
  }
  if (const YAML::Node n = node["pore_contrast"])
    m->pore_contrast = r.NonNegative(n, key + ".pore_contrast");
  if (const YAML::Node n = node["knots_per_m2"])
    m->knots_per_m2 = r.NonNegative(n, key + ".knots_per_m2");
  if (const YAML::Node n = node["block_face"]) {
    const std::string face = r.String(n, key + ".block_face");
    if (face == "side_grain") {
      m->block_face = Material::BlockFace::kSideGrain;
    } else if (face == "end_grain") {
      m->block_face = Material::BlockFace::kEndGrain;
    } else if (face == "chipboard") {
      m->block_face = Material::BlockFace::kChipboard;
    } else {
      r.Fail(n, key + ".block_face",
             "unknown block face '" + face + "' (known: side_grain, end_grain, chipboard)");
    }
  }
  for (auto [name, field] : {std::pair<const char*, double*>{"weathering", &m->weathering},
                             {"dirt", &m->dirt},
                             {"wet", &m->wet}}) {
    if (const YAML::Node n = node[name]) {
      *field = r.Number(n, key + "." + name);
      if (*field < 0 || *field > 1) r.Fail(n, key + "." + name, "must be in [0, 1]");
    }
  }
  if (const YAML::Node n = node["stamps"]) m->stamps = r.Bool(n, key + ".stamps");
  if (const YAML::Node n = node["hole_pitch_mm"])
    m->hole_pitch_mm = r.NonNegative(n, key + ".hole_pitch_mm");
  if (const YAML::Node n = node["hole_width_mm"])
    m->hole_width_mm = r.Positive(n, key + ".hole_width_mm");
  if (const YAML::Node n = node["hole_height_mm"])
    m->hole_height_mm = r.Positive(n, key + ".hole_height_mm");
  if (const YAML::Node n = node["hole_inset_mm"])
    m->hole_inset_mm = r.NonNegative(n, key + ".hole_inset_mm");
  if (const YAML::Node n = node["hole_inside_share"]) {
    m->hole_inside_share = r.Number(n, key + ".hole_inside_share");
    if (m->hole_inside_share < 0 || m->hole_inside_share > 1)
      r.Fail(n, key + ".hole_inside_share", "must be in [0, 1]");
  }
  if (m->hole_pitch_mm > 0 && m->hole_height_mm >= m->hole_pitch_mm)
    r.Fail(node, key + ".hole_height_mm", "must be less than hole_pitch_mm");
}

// position_mm and yaw/pitch/roll_deg of a map, applied onto `*pose`.
void ReadPose(const Reader& r, const YAML::Node& map, const std::string& path, Pose* pose,
              bool* position_set) {
  Eigen::Vector3d position_mm = pose->translation() * 1000.0;
  YawPitchRoll angles = YawPitchRollFromRotation(pose->linear());
  if (const YAML::Node n = map["position_mm"]) {
    position_mm = r.Vector3(n, path + ".position_mm");
    if (position_set) *position_set = true;
  }
  if (const YAML::Node n = map["yaw_deg"]) angles.yaw_deg = r.Number(n, path + ".yaw_deg");
  if (const YAML::Node n = map["pitch_deg"]) angles.pitch_deg = r.Number(n, path + ".pitch_deg");
  if (const YAML::Node n = map["roll_deg"]) angles.roll_deg = r.Number(n, path + ".roll_deg");
  *pose = PoseFromMillimetresAndDegrees(position_mm, angles);
}

void ReadMm(const Reader& r, const YAML::Node& map, const std::string& path, const char* key,
            double* value_m, bool positive = true) {
  if (const YAML::Node n = map[key]) {
    const std::string k = Reader::Join(path, key);
    *value_m = (positive ? r.Positive(n, k) : r.Number(n, k)) / 1000.0;
  }
}

void ReadBool(const Reader& r, const YAML::Node& map, const std::string& path, const char* key,
              bool* value) {
  if (const YAML::Node n = map[key]) *value = r.Bool(n, Reader::Join(path, key));
}

void ReadRig(const Reader& r, const YAML::Node& node, Scene* scene) {
  if (node.IsScalar()) {
    scene->rig_path = r.Path(node, "rig");
    std::error_code error;  // a name too long for the file system is no such file, too
    if (!fs::exists(scene->rig_path, error)) {
      r.Fail(node, "rig", "no such file: " + scene->rig_path);
    }
    try {
      scene->rig = ReadStereoRig(scene->rig_path);
    } catch (const InputError& e) {
      r.Fail(node, "rig", e.what());
    }
    return;
  }
  r.CheckKeys(node, "rig", {"width", "height", "focal_px", "baseline_mm"});
  for (const char* key : {"width", "height", "focal_px", "baseline_mm"}) {
    if (!node[key]) r.Missing(node, std::string("rig.") + key);
  }
  const int width = r.Integer(node["width"], "rig.width");
  const int height = r.Integer(node["height"], "rig.height");
  if (width <= 0 || height <= 0) r.Fail(node, "rig", "the image size must be positive");
  scene->rig =
      MakeRectifiedRig(cv::Size(width, height), r.Positive(node["focal_px"], "rig.focal_px"),
                       r.Positive(node["baseline_mm"], "rig.baseline_mm") / 1000.0);
  scene->rig_path.clear();
}

void ReadPallet(const Reader& r, const YAML::Node& map, Scene* scene, SceneFields* fields) {
  const std::string path = "pallet";
  r.CheckKeys(map, path,
              {"present", "side", "position_mm", "yaw_deg", "pitch_deg", "roll_deg", "material",
               "fake_face", "blocked_pockets", "blocked_depth_mm", "blocker_material"});
  PalletSpec& p = scene->pallet;
  ReadBool(r, map, path, "present", &p.present);
  if (const YAML::Node n = map["side"]) {
    if (!ParsePalletSide(r.String(n, "pallet.side"), &p.side)) {
      r.Fail(n, "pallet.side", "expected 'short' or 'long', got '" + n.Scalar() + "'");
    }
    fields->side = true;
  }
  ReadPose(r, map, path, &p.camera_from_pallet, &fields->position);
  if (const YAML::Node n = map["material"]) ReadMaterial(r, n, "pallet.material", &p.material);
  ReadBool(r, map, path, "fake_face", &p.fake_face);
  if (const YAML::Node n = map["blocked_pockets"]) {
    if (!n.IsSequence()) r.Fail(n, "pallet.blocked_pockets", "expected a list of 'left'/'right'");
    p.blocked_pockets.clear();
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string key = "pallet.blocked_pockets[" + std::to_string(i) + "]";
      const std::string which = r.String(n[i], key);
      if (which != "left" && which != "right")
        r.Fail(n[i], key, "expected 'left' or 'right', got '" + which + "'");
      p.blocked_pockets.push_back(which == "left" ? 0 : 1);
    }
  }
  ReadMm(r, map, path, "blocked_depth_mm", &p.blocked_depth_m);
  if (const YAML::Node n = map["blocker_material"])
    ReadMaterial(r, n, "pallet.blocker_material", &p.blocker_material);
}

void ReadRack(const Reader& r, const YAML::Node& map, Scene* scene, SceneFields* fields) {
  const std::string path = "rack";
  r.CheckKeys(map, path,
              {"present", "position_mm", "yaw_deg", "pitch_deg", "roll_deg", "bay_width_mm",
               "beam_height_mm", "beam_depth_mm", "beam_setback_mm", "upright_width_mm",
               "level_height_mm", "floor_below_beam_mm", "back", "back_distance_mm",
               "beam_material", "upright_material", "wall_material", "floor_material"});
  RackSpec& k = scene->rack;
  ReadBool(r, map, path, "present", &k.present);
  ReadPose(r, map, path, &k.camera_from_rack, &fields->rack_position);
  ReadMm(r, map, path, "bay_width_mm", &k.bay_width_m);
  ReadMm(r, map, path, "beam_height_mm", &k.beam_height_m);
  ReadMm(r, map, path, "beam_depth_mm", &k.beam_depth_m);
  ReadMm(r, map, path, "beam_setback_mm", &k.beam_setback_m, false);
  ReadMm(r, map, path, "upright_width_mm", &k.upright_width_m);
  ReadMm(r, map, path, "level_height_mm", &k.level_height_m);
  ReadMm(r, map, path, "floor_below_beam_mm", &k.floor_below_beam_m, false);
  if (const YAML::Node n = map["back"]) {
    const std::string back = r.String(n, "rack.back");
    if (back == "wall") {
      k.back = RackSpec::Back::kWall;
    } else if (back == "pallet") {
      k.back = RackSpec::Back::kPallet;
    } else if (back == "none") {
      k.back = RackSpec::Back::kNone;
    } else {
      r.Fail(n, "rack.back", "expected 'wall', 'pallet' or 'none', got '" + back + "'");
    }
  }
  ReadMm(r, map, path, "back_distance_mm", &k.back_distance_m);
  if (const YAML::Node n = map["beam_material"])
    ReadMaterial(r, n, "rack.beam_material", &k.beam_material);
  if (const YAML::Node n = map["upright_material"])
    ReadMaterial(r, n, "rack.upright_material", &k.upright_material);
  if (const YAML::Node n = map["wall_material"])
    ReadMaterial(r, n, "rack.wall_material", &k.wall_material);
  if (const YAML::Node n = map["floor_material"])
    ReadMaterial(r, n, "rack.floor_material", &k.floor_material);
}

void ReadCamera(const Reader& r, const YAML::Node& map, Scene* scene) {
  r.CheckKeys(map, "camera", {"supersampling", "lens_blur_sigma_px", "raw_distorted"});
  if (const YAML::Node n = map["supersampling"]) {
    scene->camera.supersampling = r.Integer(n, "camera.supersampling");
    if (scene->camera.supersampling < 1 || scene->camera.supersampling > 8) {
      r.Fail(n, "camera.supersampling", "must be between 1 and 8 samples per axis");
    }
  }
  if (const YAML::Node n = map["lens_blur_sigma_px"])
    scene->camera.lens_blur_sigma_px = r.NonNegative(n, "camera.lens_blur_sigma_px");
  ReadBool(r, map, "camera", "raw_distorted", &scene->camera.raw_distorted);
}

// `appearance: random`, or a map of AppearanceSpec's fields.
void ReadAppearance(const Reader& r, const YAML::Node& n, AppearanceSpec* spec) {
  AppearanceSpec& a = *spec;
  if (n.IsScalar()) {
    if (r.String(n, "appearance") != "random")
      r.Fail(n, "appearance", "expected 'random' or a map of the draw's settings");
    a.random = true;
  } else {
    r.CheckKeys(n, "appearance",
                {"random", "min_exposure_factor", "max_exposure_factor", "painted_share",
                 "plastic_share", "wrapped_load_share", "rack_random", "any_wall_share",
                 "min_light_factor", "max_light_factor"});
    ReadBool(r, n, "appearance", "random", &a.random);
    ReadBool(r, n, "appearance", "rack_random", &a.rack_random);
    if (const YAML::Node v = n["min_light_factor"])
      a.min_light_factor = r.Positive(v, "appearance.min_light_factor");
    if (const YAML::Node v = n["max_light_factor"])
      a.max_light_factor = r.Positive(v, "appearance.max_light_factor");
    if (const YAML::Node v = n["min_exposure_factor"])
      a.min_exposure_factor = r.Positive(v, "appearance.min_exposure_factor");
    if (const YAML::Node v = n["max_exposure_factor"])
      a.max_exposure_factor = r.Positive(v, "appearance.max_exposure_factor");
    for (auto [name, field] : {std::pair<const char*, double*>{"painted_share", &a.painted_share},
                               {"plastic_share", &a.plastic_share},
                               {"wrapped_load_share", &a.wrapped_load_share},
                               {"any_wall_share", &a.any_wall_share}}) {
      if (const YAML::Node v = n[name]) {
        *field = r.Number(v, std::string("appearance.") + name);
        if (*field < 0 || *field > 1)
          r.Fail(v, std::string("appearance.") + name, "must be in [0, 1]");
      }
    }
  }
}

void ReadSensor(const Reader& r, const YAML::Node& map, SensorOptions* sensor) {
  r.CheckKeys(map, "sensor",
              {"quantum_efficiency", "system_gain_dn_per_e", "dark_noise_e", "dark_signal_e",
               "saturation_capacity_e", "bit_depth", "exposure_ms", "noise"});
  SensorOptions& s = *sensor;
  if (const YAML::Node n = map["quantum_efficiency"]) {
    s.quantum_efficiency = r.Positive(n, "sensor.quantum_efficiency");
    if (s.quantum_efficiency > 1) r.Fail(n, "sensor.quantum_efficiency", "must be at most 1");
  }
  if (const YAML::Node n = map["system_gain_dn_per_e"])
    s.system_gain_dn_per_e = r.Positive(n, "sensor.system_gain_dn_per_e");
  if (const YAML::Node n = map["dark_noise_e"])
    s.dark_noise_e = r.NonNegative(n, "sensor.dark_noise_e");
  if (const YAML::Node n = map["dark_signal_e"])
    s.dark_signal_e = r.NonNegative(n, "sensor.dark_signal_e");
  if (const YAML::Node n = map["saturation_capacity_e"])
    s.saturation_capacity_e = r.Positive(n, "sensor.saturation_capacity_e");
  if (const YAML::Node n = map["bit_depth"]) {
    s.bit_depth = r.Integer(n, "sensor.bit_depth");
    if (s.bit_depth < 8 || s.bit_depth > 16)
      r.Fail(n, "sensor.bit_depth", "must be between 8 and 16");
  }
  if (const YAML::Node n = map["exposure_ms"]) s.exposure_ms = r.Positive(n, "sensor.exposure_ms");
  ReadBool(r, map, "sensor", "noise", &s.noise);
}

void ReadLights(const Reader& r, const YAML::Node& list, Scene* scene) {
  if (!list.IsSequence()) r.Fail(list, "lights", "expected a list of lights");
  scene->lights.clear();
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string key = "lights[" + std::to_string(i) + "]";
    const YAML::Node map = list[i];
    r.CheckKeys(map, key, {"name", "position_mm", "intensity", "shadows"});
    LightSpec light;
    if (const YAML::Node n = map["name"]) light.name = r.String(n, key + ".name");
    if (!map["position_mm"]) r.Missing(map, key + ".position_mm");
    light.position_m = r.Vector3(map["position_mm"], key + ".position_mm") / 1000.0;
    if (!map["intensity"]) r.Missing(map, key + ".intensity");
    light.intensity = r.NonNegative(map["intensity"], key + ".intensity");
    ReadBool(r, map, key, "shadows", &light.shadows);
    scene->lights.push_back(light);
  }
}

void ReadBoxes(const Reader& r, const YAML::Node& list, Scene* scene) {
  if (!list.IsSequence()) r.Fail(list, "boxes", "expected a list of boxes");
  scene->boxes.clear();
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string key = "boxes[" + std::to_string(i) + "]";
    const YAML::Node map = list[i];
    r.CheckKeys(map, key,
                {"name", "frame", "position_mm", "yaw_deg", "pitch_deg", "roll_deg", "size_mm",
                 "material"});
    SceneBox box;
    if (const YAML::Node n = map["name"]) box.name = r.String(n, key + ".name");
    if (const YAML::Node n = map["frame"]) {
      const std::string frame = r.String(n, key + ".frame");
      if (frame == "camera") {
        box.frame = SceneFrame::kCamera;
      } else if (frame == "rack") {
        box.frame = SceneFrame::kRack;
      } else if (frame == "pallet") {
        box.frame = SceneFrame::kPallet;
      } else {
        r.Fail(n, key + ".frame", "expected 'camera', 'rack' or 'pallet', got '" + frame + "'");
      }
    }
    if (!map["position_mm"]) r.Missing(map, key + ".position_mm");
    ReadPose(r, map, key, &box.frame_from_box, nullptr);
    if (!map["size_mm"]) r.Missing(map, key + ".size_mm");
    box.size_m = r.Vector3(map["size_mm"], key + ".size_mm") / 1000.0;
    if (box.size_m.minCoeff() <= 0)
      r.Fail(map["size_mm"], key + ".size_mm", "sizes must be positive");
    if (const YAML::Node n = map["material"]) ReadMaterial(r, n, key + ".material", &box.material);
    scene->boxes.push_back(box);
  }
}

void ReadSceneFile(const std::string& path, Scene* scene, SceneFields* fields, int depth);

void ReadSceneNode(const Reader& r, const YAML::Node& root, Scene* scene, SceneFields* fields,
                   int depth) {
  if (!root.IsMap()) {
    throw InputError(r.source() + ": a scene file must be a map of keys (is the file empty?)");
  }
  r.CheckKeys(
      root, "",
      {"base", "name", "rig", "texture_seed", "appearance", "camera", "sensor", "pallet", "load",
       "collar", "rack", "neighbours", "forks", "lights", "ambient", "background", "boxes"});
  if (const YAML::Node n = root["base"]) {
    const std::string base = r.Path(n, "base");
    std::error_code error;  // a name too long for the file system is no such file, too
    if (!fs::exists(base, error)) r.Fail(n, "base", "no such file: " + base);
    if (depth > 8) r.Fail(n, "base", "bases nest more than 8 deep (a cycle?)");
    ReadSceneFile(base, scene, fields, depth + 1);
  }
  if (const YAML::Node n = root["name"]) scene->name = r.String(n, "name");
  if (const YAML::Node n = root["rig"]) {
    ReadRig(r, n, scene);
    fields->rig = true;
  }
  if (const YAML::Node n = root["texture_seed"]) {
    const int seed = r.Integer(n, "texture_seed");
    if (seed < 0) r.Fail(n, "texture_seed", "must not be negative");
    scene->texture_seed = static_cast<uint64_t>(seed);
  }
  if (const YAML::Node map = root["camera"]) ReadCamera(r, map, scene);
  if (const YAML::Node n = root["appearance"]) ReadAppearance(r, n, &scene->appearance);
  if (const YAML::Node map = root["sensor"]) ReadSensor(r, map, &scene->sensor);
  if (const YAML::Node map = root["pallet"]) ReadPallet(r, map, scene, fields);
  if (const YAML::Node map = root["load"]) {
    r.CheckKeys(map, "load", {"present", "size_mm", "setback_mm", "material"});
    ReadBool(r, map, "load", "present", &scene->load.present);
    if (const YAML::Node n = map["size_mm"]) {
      scene->load.size_m = r.Vector3(n, "load.size_mm") / 1000.0;
      if (scene->load.size_m.minCoeff() <= 0) r.Fail(n, "load.size_mm", "sizes must be positive");
    }
    ReadMm(r, map, "load", "setback_mm", &scene->load.setback_m, false);
    if (const YAML::Node n = map["material"])
      ReadMaterial(r, n, "load.material", &scene->load.material);
  }
  if (const YAML::Node map = root["collar"]) {
    r.CheckKeys(map, "collar",
                {"present", "height_mm", "wall_thickness_mm", "flush", "setback_mm", "material"});
    CollarSpec& c = scene->collar;
    ReadBool(r, map, "collar", "present", &c.present);
    ReadMm(r, map, "collar", "height_mm", &c.height_m);
    ReadMm(r, map, "collar", "wall_thickness_mm", &c.wall_thickness_m);
    ReadBool(r, map, "collar", "flush", &c.flush);
    ReadMm(r, map, "collar", "setback_mm", &c.setback_m, false);
    if (const YAML::Node n = map["material"]) ReadMaterial(r, n, "collar.material", &c.material);
  }
  if (const YAML::Node map = root["rack"]) ReadRack(r, map, scene, fields);
  if (const YAML::Node map = root["neighbours"]) {
    r.CheckKeys(map, "neighbours", {"offsets_mm", "material"});
    if (const YAML::Node n = map["offsets_mm"]) {
      scene->neighbours.offsets_m = r.Numbers(n, "neighbours.offsets_mm");
      for (double& offset : scene->neighbours.offsets_m) offset /= 1000.0;
    }
    if (const YAML::Node n = map["material"])
      ReadMaterial(r, n, "neighbours.material", &scene->neighbours.material);
  }
  if (const YAML::Node map = root["forks"]) {
    r.CheckKeys(map, "forks",
                {"present", "spacing_mm", "width_mm", "thickness_mm", "top_below_camera_mm",
                 "start_mm", "length_mm", "material"});
    ForksSpec& f = scene->forks;
    ReadBool(r, map, "forks", "present", &f.present);
    ReadMm(r, map, "forks", "spacing_mm", &f.spacing_m);
    ReadMm(r, map, "forks", "width_mm", &f.width_m);
    ReadMm(r, map, "forks", "thickness_mm", &f.thickness_m);
    ReadMm(r, map, "forks", "top_below_camera_mm", &f.top_below_camera_m, false);
    ReadMm(r, map, "forks", "start_mm", &f.start_m);
    ReadMm(r, map, "forks", "length_mm", &f.length_m);
    if (const YAML::Node n = map["material"]) ReadMaterial(r, n, "forks.material", &f.material);
  }
  if (const YAML::Node list = root["lights"]) ReadLights(r, list, scene);
  if (const YAML::Node n = root["ambient"]) scene->ambient = r.NonNegative(n, "ambient");
  if (const YAML::Node n = root["background"]) scene->background = r.NonNegative(n, "background");
  if (const YAML::Node list = root["boxes"]) ReadBoxes(r, list, scene);
}

void ReadSceneFile(const std::string& path, Scene* scene, SceneFields* fields, int depth) {
  const std::string directory = fs::path(path).parent_path().string();
  const Reader reader(path, directory.empty() ? "." : directory);
  ReadSceneNode(reader, internal::ParseYamlText(internal::ReadTextFile(path, "scene file"), path),
                scene, fields, depth);
}

// Checks the required fields, places the rack by default, and checks what can be rendered.
void FinishScene(const std::string& source, const SceneFields& fields, Scene* scene) {
  if (!fields.rig)
    throw InputError(
        source + ": key 'rig' is missing (a rig file or {width, height, focal_px, baseline_mm})");
  if (scene->pallet.present && !fields.side)
    throw InputError(source + ": key 'pallet.side' is missing");
  if (scene->pallet.present && !fields.position)
    throw InputError(source + ": key 'pallet.position_mm' is missing");
  if (!fields.rack_position) {
    // The nominal slot at the nominal distance, at the pallet's height (it stands on the beam).
    const double height = scene->pallet.camera_from_pallet.translation().y();
    scene->rack.camera_from_rack = Pose::Identity();
    scene->rack.camera_from_rack.translation() = Eigen::Vector3d(
        0.0, height, EnvelopeOptions().NominalDistanceMm(scene->pallet.side) / 1000.0);
  }
  if (scene->name.empty()) scene->name = fs::path(source).stem().string();
  if (scene->pallet.present) {
    const PalletFace& face = StandardEurPallet().Face(scene->pallet.side);
    for (double x : {face.bounds.x_min, face.bounds.x_max}) {
      for (double y : {face.bounds.y_min, face.bounds.y_max}) {
        const Eigen::Vector3d corner = scene->pallet.camera_from_pallet * Eigen::Vector3d(x, y, 0);
        if (corner.z() < 0.1) {
          std::ostringstream message;
          message << source
                  << ": key 'pallet.position_mm': the pallet is behind the camera (a face "
                  << "corner at z = " << corner.z() * 1000.0
                  << " mm; it must be at least 100 mm in front)";
          throw InputError(message.str());
        }
      }
    }
  }
  try {
    scene->Check();
  } catch (const std::invalid_argument& e) {
    throw InputError(source + ": " + e.what());
  }
}

}  // namespace

Scene LoadScene(const std::string& path) {
  Scene scene;
  SceneFields fields;
  ReadSceneFile(path, &scene, &fields, 0);
  scene.source_path = path;
  FinishScene(path, fields, &scene);
  return scene;
}

Scene ParseScene(const std::string& yaml_text, const std::string& source_name,
                 const std::string& directory) {
  Scene scene;
  SceneFields fields;
  const Reader reader(source_name, directory);
  ReadSceneNode(reader, internal::ParseYamlText(yaml_text, source_name), &scene, &fields, 0);
  scene.source_path = source_name;
  FinishScene(source_name, fields, &scene);
  return scene;
}

Scene internal::ParseSceneNode(const YAML::Node& node, const std::string& source,
                               const std::string& directory) {
  Scene scene;
  SceneFields fields;
  const Reader reader(source, directory);
  ReadSceneNode(reader, node, &scene, &fields, 0);
  scene.source_path = source;
  FinishScene(source, fields, &scene);
  return scene;
}

}  // namespace pallet
