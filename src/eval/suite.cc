// Suite files: YAML read key by key like the scene files, so that a hand-edited suite gets an
// error naming the file, the line and the key.
#include "pallet/eval/suite.h"

#include <filesystem>
#include <string>

#include "../core/yaml_reader.h"
#include "../synth/scene_node.h"
#include "pallet/core/error.h"

namespace pallet {
namespace {

namespace fs = std::filesystem;
using internal::YamlReader;

constexpr int kMaxGroupFrames = 100000;

std::string Index(const std::string& key, size_t i) { return key + "[" + std::to_string(i) + "]"; }

// A scene: a file relative to the suite, or a scene written in place.
Scene ReadGroupScene(const YamlReader& r, const YAML::Node& node, const std::string& key,
                     const std::string& fallback_name) {
  if (node.IsScalar()) {
    const std::string path = r.Path(node, key);
    std::error_code error;  // a name too long for the file system is no such file, too
    if (!fs::exists(path, error)) r.Fail(node, key, "no such scene file: " + path);
    return LoadScene(path);
  }
  if (!node.IsMap()) r.Fail(node, key, "expected a scene file or a scene written in place");
  Scene scene = internal::ParseSceneNode(node, r.source(), r.directory());
  if (!node["name"]) scene.name = fallback_name;
  return scene;
}

// What a group expects of its frames: a localizer's status, a beam's or a volume's verdict.
void ReadExpected(const YamlReader& r, const YAML::Node& node, const std::string& key,
                  SuiteGroup* g) {
  const std::string text = r.String(node, key);
  if (g->kind == GroupKind::kVolume) {
    if (text == "free" || text == "occupied" || text == "cannot_tell") {
      g->expected_volume = text;
      return;
    }
    r.Fail(node, key, "unknown verdict '" + text + "' (known: free, occupied, cannot_tell)");
  }
  if (g->kind == GroupKind::kBeam) {
    for (Status s : {Status::kFound, Status::kNoRack, Status::kLowConfidence}) {
      if (text == ToString(s)) {
        g->expected = s;
        return;
      }
    }
    r.Fail(node, key, "unknown status '" + text + "' (known: found, no_rack, low_confidence)");
  }
  for (Status s : {Status::kFound, Status::kNoPallet, Status::kPocketBlocked,
                   Status::kOutsideEnvelope, Status::kLowConfidence}) {
    if (text == ToString(s)) {
      g->expected = s;
      return;
    }
  }
  r.Fail(node, key,
         "unknown status '" + text +
             "' (known: found, no_pallet, pocket_blocked, outside_envelope, low_confidence)");
}

GroupKind ReadKind(const YamlReader& r, const YAML::Node& node, const std::string& key) {
  const std::string text = r.String(node, key);
  for (GroupKind k : {GroupKind::kDetection, GroupKind::kRepeatability, GroupKind::kPlacement,
                      GroupKind::kTiming, GroupKind::kBeam, GroupKind::kVolume}) {
    if (text == ToString(k)) return k;
  }
  r.Fail(node, key,
         "unknown kind '" + text +
             "' (known: detection, repeatability, placement, timing, beam, volume)");
}

Variant ReadVariant(const YamlReader& r, const YAML::Node& node, const std::string& key) {
  const std::string text = r.String(node, key);
  for (Variant v : {Variant::kFull, Variant::kCoarseOnly, Variant::kNoSubpixel}) {
    if (text == ToString(v)) return v;
  }
  r.Fail(node, key, "unknown variant '" + text + "' (known: full, coarse_only, no_subpixel)");
}

void ReadRequirements(const YamlReader& r, const YAML::Node& map, const std::string& key,
                      GroupRequirements* q) {
  r.CheckKeys(
      map, key,
      {"min_detection_rate", "max_false_found", "max_false_free", "max_rms_mm", "max_worst_mm",
       "max_rms_yaw_deg", "min_within_2sigma", "max_std_mm", "max_change_rms_mm"});
  auto share = [&](const char* name, double* value) {
    if (const YAML::Node n = map[name]) {
      *value = r.Number(n, YamlReader::Join(key, name));
      if (*value < 0 || *value > 1) r.Fail(n, YamlReader::Join(key, name), "must be in [0, 1]");
    }
  };
  auto positive = [&](const char* name, double* value) {
    if (const YAML::Node n = map[name]) *value = r.Positive(n, YamlReader::Join(key, name));
  };
  share("min_detection_rate", &q->min_detection_rate);
  share("min_within_2sigma", &q->min_within_2sigma);
  if (const YAML::Node n = map["max_rms_mm"]) {
    const std::string k = key + ".max_rms_mm";
    if (n.IsSequence()) {
      const Eigen::Vector3d v = r.Vector3(n, k);
      if (v.minCoeff() <= 0) r.Fail(n, k, "each must be positive");
      q->max_rms_mm = {v.x(), v.y(), v.z()};
    } else {
      const double v = r.Positive(n, k);
      q->max_rms_mm = {v, v, v};
    }
  }
  positive("max_worst_mm", &q->max_worst_mm);
  positive("max_rms_yaw_deg", &q->max_rms_yaw_deg);
  positive("max_std_mm", &q->max_std_mm);
  positive("max_change_rms_mm", &q->max_change_rms_mm);
  for (auto [name, count] : {std::pair<const char*, int*>{"max_false_found", &q->max_false_found},
                             {"max_false_free", &q->max_false_free}}) {
    if (const YAML::Node n = map[name]) {
      *count = r.Integer(n, YamlReader::Join(key, name));
      if (*count < 0) r.Fail(n, YamlReader::Join(key, name), "must not be negative");
    }
  }
}

std::vector<double> ReadOffsets(const YamlReader& r, const YAML::Node& node,
                                const std::string& key) {
  std::vector<double> values = r.Numbers(node, key);
  if (values.empty()) r.Fail(node, key, "expected at least one offset");
  for (double v : values) {
    if (std::abs(v) > 500.0) r.Fail(node, key, "offsets are limited to +-500 mm");
  }
  return values;
}

SuiteGroup ReadGroup(const YamlReader& r, const YAML::Node& map, const std::string& key) {
  r.CheckKeys(map, key,
              {"name", "kind", "side", "scene", "scenes", "expect", "frames", "jitter_mm",
               "jitter_yaw_deg", "jitter_roll_deg", "vary_texture", "lateral_mm", "vertical_mm",
               "depth_mm", "timing_repeats", "volume_mm", "expected_edge_mm", "empty", "require"});
  SuiteGroup g;
  if (!map["name"]) r.Missing(map, key + ".name");
  g.name = r.String(map["name"], key + ".name");
  if (!map["kind"]) r.Missing(map, key + ".kind");
  g.kind = ReadKind(r, map["kind"], key + ".kind");
  const YAML::Node one = map["scene"], many = map["scenes"];
  if (one && many) r.Fail(many, key + ".scenes", "give either scene or scenes, not both");
  if (!one && !many) r.Missing(map, key + ".scene");
  if (one) g.scenes.push_back(ReadGroupScene(r, one, key + ".scene", g.name));
  if (many) {
    if (!many.IsSequence() || many.size() == 0) {
      r.Fail(many, key + ".scenes", "expected a list of at least one scene");
    }
    for (size_t i = 0; i < many.size(); ++i) {
      g.scenes.push_back(
          ReadGroupScene(r, many[i], Index(key + ".scenes", i), g.name + "_" + std::to_string(i)));
    }
  }
  const bool many_scenes =
      g.kind == GroupKind::kDetection || g.kind == GroupKind::kBeam || g.kind == GroupKind::kVolume;
  if (!many_scenes && g.scenes.size() != 1) {
    r.Fail(many, key + ".scenes", std::string("a ") + ToString(g.kind) + " group has one scene");
  }
  g.side = g.scenes[0].pallet.side;
  if (const YAML::Node n = map["side"]) {
    if (!ParsePalletSide(r.String(n, key + ".side"), &g.side)) {
      r.Fail(n, key + ".side", "expected short or long, got '" + n.Scalar() + "'");
    }
  }
  if (const YAML::Node n = map["expect"]) ReadExpected(r, n, key + ".expect", &g);
  const bool rack_group = IsRackGroup(g.kind);
  for (const char* name : {"volume_mm", "empty", "expected_edge_mm", "jitter_roll_deg"}) {
    const std::string field = name;
    const bool allowed =
        field == "volume_mm" || field == "empty" ? g.kind == GroupKind::kVolume : rack_group;
    if (map[name] && !allowed) {
      r.Fail(map[name], YamlReader::Join(key, name),
             std::string("not a key of a ") + ToString(g.kind) + " group");
    }
  }
  if (g.kind == GroupKind::kVolume) {
    if (!map["volume_mm"]) r.Missing(map, key + ".volume_mm");
    g.volume_mm = r.Vector3(map["volume_mm"], key + ".volume_mm");
    if (g.volume_mm.minCoeff() < 10 || g.volume_mm.maxCoeff() > 5000) {
      r.Fail(map["volume_mm"], key + ".volume_mm", "each must be in [10, 5000] mm");
    }
    g.volume_empty = g.expected_volume == "free";
    if (const YAML::Node n = map["empty"]) g.volume_empty = r.Bool(n, key + ".empty");
  }
  if (const YAML::Node n = map["expected_edge_mm"]) {
    g.expected_edge_mm = r.Vector3(n, key + ".expected_edge_mm");
    if (g.expected_edge_mm.z() < 100 || g.expected_edge_mm.z() > 20000 ||
        g.expected_edge_mm.head<2>().cwiseAbs().maxCoeff() > 5000) {
      r.Fail(n, key + ".expected_edge_mm",
             "expected x and y within +-5000 mm and z (ahead of the camera) in [100, 20000] mm");
    }
  }
  if (const YAML::Node n = map["jitter_roll_deg"]) {
    g.jitter_roll_deg = r.NonNegative(n, key + ".jitter_roll_deg");
    if (g.jitter_roll_deg > 10) r.Fail(n, key + ".jitter_roll_deg", "must be at most 10 deg");
  }
  g.vary_texture = g.kind == GroupKind::kDetection || rack_group;
  if (g.kind == GroupKind::kRepeatability) g.frames = 10;
  if (const YAML::Node n = map["frames"]) {
    g.frames = r.Integer(n, key + ".frames");
    if (g.frames < 1 || g.frames > 10000) r.Fail(n, key + ".frames", "must be in [1, 10000]");
  }
  if (const YAML::Node n = map["jitter_mm"]) {
    g.jitter_mm = r.Vector3(n, key + ".jitter_mm");
    if (g.jitter_mm.minCoeff() < 0 || g.jitter_mm.maxCoeff() > 500) {
      r.Fail(n, key + ".jitter_mm", "each must be in [0, 500] mm");
    }
  }
  if (const YAML::Node n = map["jitter_yaw_deg"]) {
    g.jitter_yaw_deg = r.NonNegative(n, key + ".jitter_yaw_deg");
    if (g.jitter_yaw_deg > 45) r.Fail(n, key + ".jitter_yaw_deg", "must be at most 45 deg");
  }
  if (const YAML::Node n = map["vary_texture"]) g.vary_texture = r.Bool(n, key + ".vary_texture");
  const char* grid_keys[] = {"lateral_mm", "vertical_mm", "depth_mm"};
  std::vector<double>* grids[] = {&g.lateral_mm, &g.vertical_mm, &g.depth_mm};
  for (int i = 0; i < 3; ++i) {
    if (const YAML::Node n = map[grid_keys[i]]) {
      if (g.kind != GroupKind::kPlacement) {
        r.Fail(n, YamlReader::Join(key, grid_keys[i]), "only a placement group has a grid");
      }
      *grids[i] = ReadOffsets(r, n, YamlReader::Join(key, grid_keys[i]));
    }
  }
  if (g.kind == GroupKind::kPlacement && g.lateral_mm.empty() && g.depth_mm.empty()) {
    r.Missing(map, key + ".lateral_mm");
  }
  if (g.kind == GroupKind::kPlacement && g.vertical_mm.empty()) g.vertical_mm = {0.0};
  if (g.kind == GroupKind::kPlacement && g.lateral_mm.empty()) g.lateral_mm = {0.0};
  if (const YAML::Node n = map["timing_repeats"]) {
    g.timing_repeats = r.Integer(n, key + ".timing_repeats");
    if (g.timing_repeats < 1 || g.timing_repeats > 1000) {
      r.Fail(n, key + ".timing_repeats", "must be in [1, 1000]");
    }
  }
  if (const YAML::Node n = map["require"]) ReadRequirements(r, n, key + ".require", &g.require);
  // What a run will render, bounded before anything is made of it.
  const double points = g.kind == GroupKind::kPlacement
                            ? 1.0 +
                                  static_cast<double>(g.lateral_mm.size()) * g.vertical_mm.size() +
                                  g.depth_mm.size()
                            : static_cast<double>(g.scenes.size());
  if (points * g.frames > kMaxGroupFrames) {
    r.Fail(map, key,
           "the group asks for " + std::to_string(static_cast<long long>(points * g.frames)) +
               " frames, at most " + std::to_string(kMaxGroupFrames));
  }
  return g;
}

Suite ReadSuite(const YamlReader& r, const YAML::Node& root) {
  if (!root.IsMap()) {
    throw InputError(r.source() + ": a suite file must be a map of keys (is the file empty?)");
  }
  r.CheckKeys(root, "", {"name", "description", "seed", "variants", "groups"});
  Suite suite;
  suite.source_path = r.source();
  suite.name = fs::path(r.source()).stem().string();
  if (const YAML::Node n = root["name"]) suite.name = r.String(n, "name");
  if (const YAML::Node n = root["description"]) suite.description = r.String(n, "description");
  if (const YAML::Node n = root["seed"]) {
    const int seed = r.Integer(n, "seed");
    if (seed < 0) r.Fail(n, "seed", "must not be negative");
    suite.seed = static_cast<uint64_t>(seed);
  }
  if (const YAML::Node n = root["variants"]) {
    if (!n.IsSequence() || n.size() == 0) r.Fail(n, "variants", "expected a list of variants");
    suite.variants.clear();
    for (size_t i = 0; i < n.size(); ++i) {
      const Variant v = ReadVariant(r, n[i], Index("variants", i));
      for (Variant seen : suite.variants) {
        if (seen == v) r.Fail(n[i], Index("variants", i), "the variant appears twice");
      }
      suite.variants.push_back(v);
    }
  }
  const YAML::Node groups = root["groups"];
  if (!groups) r.Missing(root, "groups");
  if (!groups.IsSequence() || groups.size() == 0) {
    r.Fail(groups, "groups", "expected a list of at least one group");
  }
  for (size_t i = 0; i < groups.size(); ++i) {
    suite.groups.push_back(ReadGroup(r, groups[i], Index("groups", i)));
    for (size_t j = 0; j < i; ++j) {
      if (suite.groups[j].name == suite.groups[i].name) {
        r.Fail(groups[i]["name"], Index("groups", i) + ".name",
               "the group name '" + suite.groups[i].name + "' appears twice");
      }
    }
  }
  return suite;
}

}  // namespace

const char* ToString(GroupKind kind) {
  switch (kind) {
    case GroupKind::kDetection:
      return "detection";
    case GroupKind::kRepeatability:
      return "repeatability";
    case GroupKind::kPlacement:
      return "placement";
    case GroupKind::kTiming:
      return "timing";
    case GroupKind::kBeam:
      return "beam";
    case GroupKind::kVolume:
      return "volume";
  }
  return "unknown";
}

std::string ExpectedText(const SuiteGroup& group) {
  return group.kind == GroupKind::kVolume ? group.expected_volume : ToString(group.expected);
}

const char* ToString(Variant variant) {
  switch (variant) {
    case Variant::kFull:
      return "full";
    case Variant::kCoarseOnly:
      return "coarse_only";
    case Variant::kNoSubpixel:
      return "no_subpixel";
  }
  return "unknown";
}

Suite LoadSuite(const std::string& path) {
  const std::string directory = fs::path(path).parent_path().string();
  const YamlReader reader(path, directory.empty() ? "." : directory);
  return ReadSuite(reader,
                   internal::ParseYamlText(internal::ReadTextFile(path, "suite file"), path));
}

Suite ParseSuite(const std::string& yaml_text, const std::string& source_name,
                 const std::string& directory) {
  const YamlReader reader(source_name, directory);
  return ReadSuite(reader, internal::ParseYamlText(yaml_text, source_name));
}

}  // namespace pallet
