#include "pallet/synth/scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "../core/require.h"

namespace pallet {
namespace {

struct MaterialName {
  MaterialKind kind;
  const char* name;
};

constexpr MaterialName kMaterialNames[] = {
    {MaterialKind::kWoodNew, "wood_new"},
    {MaterialKind::kWoodDirty, "wood_dirty"},
    {MaterialKind::kPainted, "painted"},
    {MaterialKind::kTextureless, "textureless"},
    {MaterialKind::kSlats, "slats"},
    {MaterialKind::kConcrete, "concrete"},
    {MaterialKind::kRackPaint, "rack_paint"},
    {MaterialKind::kCardboard, "cardboard"},
    {MaterialKind::kSteel, "steel"},
    {MaterialKind::kWood, "wood"},
    {MaterialKind::kChipboard, "chipboard"},
    {MaterialKind::kPlastic, "plastic"},
    {MaterialKind::kStretchWrap, "stretch_wrap"},
};

bool Finite(const Pose& pose) { return pose.matrix().allFinite(); }

}  // namespace

const char* ToString(MaterialKind kind) {
  for (const MaterialName& entry : kMaterialNames) {
    if (entry.kind == kind) return entry.name;
  }
  return "unknown";
}

bool ParseMaterialKind(const std::string& text, MaterialKind* kind) {
  for (const MaterialName& entry : kMaterialNames) {
    if (text == entry.name) {
      *kind = entry.kind;
      return true;
    }
  }
  return false;
}

Material MaterialPreset(MaterialKind kind) {
  Material m;
  m.kind = kind;
  switch (kind) {
    case MaterialKind::kWoodNew:
      m.albedo = 0.55;
      m.texture_contrast = 0.25;
      m.feature_size_mm = 2.5;
      break;
    case MaterialKind::kWoodDirty:
      m.albedo = 0.38;
      m.texture_contrast = 0.3;
      m.feature_size_mm = 2.5;
      break;
    case MaterialKind::kPainted:
      m.albedo = 0.45;
      m.texture_contrast = 0.06;
      m.feature_size_mm = 2.0;
      break;
    case MaterialKind::kTextureless:
      m.albedo = 0.5;
      m.texture_contrast = 0.0;
      break;
    case MaterialKind::kSlats:
      m.albedo = 0.5;
      m.texture_contrast = 0.02;
      m.slat_period_mm = 20.0;
      break;
    case MaterialKind::kConcrete:
      m.albedo = 0.35;
      m.texture_contrast = 0.25;
      m.feature_size_mm = 4.0;
      break;
    case MaterialKind::kRackPaint:
      m.albedo = 0.3;
      m.texture_contrast = 0.06;
      m.feature_size_mm = 3.0;
      break;
    case MaterialKind::kCardboard:
      m.albedo = 0.45;
      m.texture_contrast = 0.12;
      m.feature_size_mm = 3.0;
      break;
    case MaterialKind::kSteel:
      m.albedo = 0.2;
      m.texture_contrast = 0.15;
      m.feature_size_mm = 2.0;
      break;
    case MaterialKind::kWood:  // the grain fields keep their defaults
      m.albedo = 0.55;
      m.texture_contrast = 0.0;
      m.feature_size_mm = 2.0;
      break;
    case MaterialKind::kChipboard:
      m.albedo = 0.5;
      m.texture_contrast = 0.15;
      m.feature_size_mm = 6.0;
      break;
    case MaterialKind::kPlastic:
      m.albedo = 0.08;
      m.texture_contrast = 0.04;
      m.feature_size_mm = 2.0;
      break;
    case MaterialKind::kStretchWrap:
      m.albedo = 0.7;
      m.texture_contrast = 0.2;
      m.feature_size_mm = 40.0;
      break;
  }
  return m;
}

Material UprightPreset() {
  Material m = MaterialPreset(MaterialKind::kRackPaint);
  m.hole_pitch_mm = 50.0;
  return m;
}

namespace {

// A small generator of its own (SplitMix64), so that a draw depends on the seed alone. The seed is
// mixed first with the stream's constant: consecutive seeds must not give shifted copies of one
// sequence, and the rack's stream must not repeat the pallet's.
class Draw {
 public:
  Draw(uint64_t seed, uint64_t stream) : state_(seed ^ stream) {
    state_ = (state_ ^ (state_ >> 33)) * 0xff51afd7ed558ccdULL;
    state_ = (state_ ^ (state_ >> 33)) * 0xc4ceb9fe1a85ec53ULL;
    state_ ^= state_ >> 33;
  }
  double Unit() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * (1.0 / 9007199254740992.0);
  }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Unit(); }
  double LogUniform(double lo, double hi) { return lo * std::pow(hi / lo, Unit()); }

 private:
  uint64_t state_;
};

// Painted steel of a beam or an upright.
Material DrawRackPaint(Draw& draw) {
  Material m = MaterialPreset(MaterialKind::kRackPaint);
  m.albedo = draw.Uniform(0.12, 0.6);
  m.texture_contrast = draw.Uniform(0.03, 0.15);
  m.feature_size_mm = draw.Uniform(1.5, 6.0);
  return m;
}

// Any of the materials a slot's contents or its back may be made of.
Material DrawAnyMaterial(Draw& draw, std::string* name) {
  static constexpr MaterialKind kKinds[] = {MaterialKind::kCardboard, MaterialKind::kWood,
                                            MaterialKind::kPainted,   MaterialKind::kTextureless,
                                            MaterialKind::kPlastic,   MaterialKind::kStretchWrap,
                                            MaterialKind::kConcrete};
  constexpr int kCount = sizeof(kKinds) / sizeof(kKinds[0]);
  const int i = std::min(kCount - 1, static_cast<int>(draw.Unit() * kCount));
  Material m = MaterialPreset(kKinds[i]);
  m.albedo = draw.Uniform(0.1, 0.8);
  *name = ToString(kKinds[i]);
  return m;
}

// The rack's, the wall's, the boxes' and the lights' draw (AppearanceSpec::rack_random).
std::string DrawRackAppearance(const Scene& scene, Scene* out) {
  const AppearanceSpec& a = scene.appearance;
  Draw draw(scene.texture_seed, 0x5be0cd19137e2179ULL);
  char text[256];
  out->rack.beam_material = DrawRackPaint(draw);
  out->rack.upright_material = DrawRackPaint(draw);
  {
    // The uprights' slots, from a stream of their own (the draws after this one stay as they
    // were before the slots were drawn): 50 mm or 3 inches apart, 8-14 x 20-40 mm, 8-20 mm in
    // from the face's edges.
    Draw holes(scene.texture_seed, 0x1f83d9abfb41bd6bULL);
    Material& m = out->rack.upright_material;
    m.hole_pitch_mm = holes.Unit() < 0.5 ? 50.0 : 76.2;
    m.hole_width_mm = holes.Uniform(8.0, 14.0);
    m.hole_height_mm = holes.Uniform(20.0, 40.0);
    m.hole_inset_mm = holes.Uniform(8.0, 20.0);
  }
  out->rack.beam_depth_m = draw.Uniform(0.04, 0.06);
  std::snprintf(text, sizeof(text), "beam paint %.2f contrast %.3f depth %.0f mm",
                out->rack.beam_material.albedo, out->rack.beam_material.texture_contrast,
                out->rack.beam_depth_m * 1000.0);
  std::string what = text;
  if (draw.Unit() < a.any_wall_share) {
    std::string name;
    out->rack.wall_material = DrawAnyMaterial(draw, &name);
    what += ", wall " + name;
  } else {
    Material& m = out->rack.wall_material;
    m = MaterialPreset(MaterialKind::kConcrete);
    m.albedo = draw.Uniform(0.2, 0.6);
    m.texture_contrast = draw.Uniform(0.15, 0.4);
    m.feature_size_mm = draw.LogUniform(4.0, 40.0);
    std::snprintf(text, sizeof(text), ", wall concrete %.2f features %.0f mm", m.albedo,
                  m.feature_size_mm);
    what += text;
  }
  for (SceneBox& box : out->boxes) {
    std::string name;
    box.material = DrawAnyMaterial(draw, &name);
    what += ", " + box.name + " " + name;
  }
  for (LightSpec& light : out->lights) {
    const double factor = draw.LogUniform(a.min_light_factor, a.max_light_factor);
    light.intensity *= factor;
    std::snprintf(text, sizeof(text), ", %s x%.2f", light.name.c_str(), factor);
    what += text;
  }
  return what;
}

// The pallet's, the load's and the exposure's draw (AppearanceSpec::random).
std::string DrawPalletAppearance(const Scene& scene, Scene* out) {
  const AppearanceSpec& a = scene.appearance;
  Draw draw(scene.texture_seed, 0x632be59bd9b4e019ULL);
  auto unit = [&draw]() { return draw.Unit(); };
  auto uniform = [&draw](double lo, double hi) { return draw.Uniform(lo, hi); };
  auto log_uniform = [&draw](double lo, double hi) { return draw.LogUniform(lo, hi); };
  char text[256];
  Material m;
  const double kind = unit();
  if (kind < a.painted_share) {
    // CHEP-like blue or a red: their grey response, a faint texture of brush and wood below.
    const bool blue = unit() < 0.6;
    m = MaterialPreset(MaterialKind::kPainted);
    m.albedo = blue ? uniform(0.16, 0.28) : uniform(0.22, 0.34);
    m.texture_contrast = log_uniform(0.01, 0.06);
    m.feature_size_mm = uniform(1.5, 4.0);
    std::snprintf(text, sizeof(text), "painted %s albedo %.2f contrast %.3f", blue ? "blue" : "red",
                  m.albedo, m.texture_contrast);
  } else if (kind < a.painted_share + a.plastic_share) {
    m = MaterialPreset(MaterialKind::kPlastic);
    m.albedo = uniform(0.05, 0.12);
    m.texture_contrast = log_uniform(0.01, 0.06);
    m.feature_size_mm = uniform(1.0, 3.0);
    std::snprintf(text, sizeof(text), "plastic albedo %.2f contrast %.3f", m.albedo,
                  m.texture_contrast);
  } else {
    m = MaterialPreset(MaterialKind::kWood);
    const double style = unit();
    const char* name = "new";
    if (style < 0.4) {  // new, yellow
      m.albedo = uniform(0.5, 0.7);
      m.weathering = uniform(0.0, 0.2);
    } else if (style < 0.75) {  // weathered, grey
      name = "weathered";
      m.albedo = uniform(0.3, 0.48);
      m.weathering = uniform(0.5, 1.0);
    } else {  // used and dirty
      name = "dirty";
      m.albedo = uniform(0.35, 0.55);
      m.weathering = uniform(0.1, 0.6);
      m.dirt = uniform(0.3, 0.8);
    }
    // From about 2 to 30 grey levels of streaks on a face of 120.
    m.grain_contrast = log_uniform(0.015, 0.25);
    m.grain_stretch = log_uniform(4.0, 60.0);
    m.pore_contrast = uniform(0.0, 0.05);
    m.feature_size_mm = uniform(1.2, 3.5);
    m.knots_per_m2 = uniform(0.0, 6.0);
    m.wet = unit() < 0.25 ? uniform(0.2, 0.6) : 0.0;
    m.stamps = unit() < 0.7;
    const double face = unit();
    m.block_face = face < 0.35  ? Material::BlockFace::kSideGrain
                   : face < 0.7 ? Material::BlockFace::kEndGrain
                                : Material::BlockFace::kChipboard;
    static const char* const kFaces[] = {"side_grain", "end_grain", "chipboard"};
    std::snprintf(text, sizeof(text),
                  "wood %s albedo %.2f grain %.3f x%.0f pores %.3f knots %.1f wet %.2f%s "
                  "blocks %s",
                  name, m.albedo, m.grain_contrast, m.grain_stretch, m.pore_contrast,
                  m.knots_per_m2, m.wet, m.stamps ? " stamped" : "",
                  kFaces[static_cast<int>(m.block_face)]);
  }
  out->pallet.material = m;
  std::string what = text;
  if (unit() < a.wrapped_load_share) {
    out->load.present = true;
    out->load.material = MaterialPreset(MaterialKind::kStretchWrap);
    out->load.material.albedo = uniform(0.45, 0.85);
    out->load.size_m.y() = uniform(0.3, 1.2);
    out->load.setback_m = uniform(0.0, 0.03);
    what += ", wrapped load";
  }
  const double exposure = log_uniform(a.min_exposure_factor, a.max_exposure_factor);
  out->sensor.exposure_ms = scene.sensor.exposure_ms * exposure;
  std::snprintf(text, sizeof(text), ", exposure x%.2f", exposure);
  what += text;
  return what;
}

}  // namespace

void MoveRack(const Eigen::Vector3d& offset_mm, double yaw_deg, double roll_deg, Scene* scene) {
  const Eigen::Vector3d origin = scene->rack.camera_from_rack.translation();
  Pose move = Pose::Identity();
  move.linear() = RotationFromYawPitchRoll({yaw_deg, 0.0, roll_deg});
  move.translation() = origin + offset_mm / 1000.0 - move.linear() * origin;
  scene->rack.camera_from_rack = move * scene->rack.camera_from_rack;
  scene->pallet.camera_from_pallet = move * scene->pallet.camera_from_pallet;
}

Scene DrawAppearance(const Scene& scene, std::string* summary) {
  if (!scene.appearance.random && !scene.appearance.rack_random) return scene;
  Scene out = scene;
  std::string what;
  if (scene.appearance.random) what = DrawPalletAppearance(scene, &out);
  if (scene.appearance.rack_random) {
    what += (what.empty() ? "" : ", ") + DrawRackAppearance(scene, &out);
  }
  out.appearance.random = false;
  out.appearance.rack_random = false;
  if (summary) *summary = what;
  return out;
}

void Scene::Check() const {
  try {
    rig.Check();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("rig: ") + e.what());
  }
  sensor.Check();
  Require(camera.supersampling >= 1 && camera.supersampling <= 8,
          "camera.supersampling must be between 1 and 8");
  // What one frame may cost (issue 16): the renderer holds about 40 bytes per rendered pixel
  // and per view, so the image is bounded by its rendered pixels, and the lists by their count.
  const double rendered_px =
      static_cast<double>(rig.image_size.area()) * camera.supersampling * camera.supersampling;
  Require(rig.image_size.width <= kMaxImageSidePx && rig.image_size.height <= kMaxImageSidePx &&
              rendered_px <= kMaxRenderedPx,
          "the image (" + std::to_string(rig.image_size.width) + "x" +
              std::to_string(rig.image_size.height) + " px, supersampling " +
              std::to_string(camera.supersampling) + ") is larger than a frame may be: at most " +
              std::to_string(kMaxImageSidePx) + " px a side and " +
              std::to_string(static_cast<int>(kMaxRenderedPx / 1e6)) +
              " Mpx rendered (width x height x supersampling^2)");
  Require(neighbours.offsets_m.size() <= kMaxNeighbours,
          "neighbours.offsets_mm has " + std::to_string(neighbours.offsets_m.size()) +
              " entries, at most " + std::to_string(kMaxNeighbours));
  Require(lights.size() <= kMaxLights, "lights has " + std::to_string(lights.size()) +
                                           " entries, at most " + std::to_string(kMaxLights));
  Require(boxes.size() <= kMaxBoxes, "boxes has " + std::to_string(boxes.size()) +
                                         " entries, at most " + std::to_string(kMaxBoxes));
  Require(std::isfinite(camera.lens_blur_sigma_px) && camera.lens_blur_sigma_px >= 0,
          "camera.lens_blur_sigma_px must be >= 0");
  Require(!camera.raw_distorted || rig.left.distortion.size() <= 8,
          "camera.raw_distorted renders at most 8 distortion coefficients (k1..k6)");
  Require(Finite(pallet.camera_from_pallet), "pallet pose is not finite");
  Require(Finite(rack.camera_from_rack), "rack pose is not finite");
  Require(std::isfinite(ambient) && ambient >= 0, "ambient must be >= 0");
  Require(std::isfinite(background) && background >= 0, "background must be >= 0");
  for (const LightSpec& light : lights) {
    Require(light.position_m.allFinite() && std::isfinite(light.intensity) && light.intensity >= 0,
            "light '" + light.name + "' has a non-finite position or a negative intensity");
  }
  for (const SceneBox& box : boxes) {
    Require(Finite(box.frame_from_box) && box.size_m.allFinite() && box.size_m.minCoeff() > 0,
            "box '" + box.name + "' has a non-finite pose or a size that is not positive");
  }
  Require(std::isfinite(appearance.min_exposure_factor) && appearance.min_exposure_factor > 0 &&
              std::isfinite(appearance.max_exposure_factor) &&
              appearance.max_exposure_factor >= appearance.min_exposure_factor,
          "appearance exposure factors must be positive, min <= max");
  for (double share :
       {appearance.painted_share, appearance.plastic_share, appearance.wrapped_load_share}) {
    Require(std::isfinite(share) && share >= 0 && share <= 1,
            "appearance shares must be in [0, 1]");
  }
  Require(std::isfinite(appearance.any_wall_share) && appearance.any_wall_share >= 0 &&
              appearance.any_wall_share <= 1,
          "appearance.any_wall_share must be in [0, 1]");
  Require(std::isfinite(appearance.min_light_factor) && appearance.min_light_factor > 0 &&
              std::isfinite(appearance.max_light_factor) &&
              appearance.max_light_factor >= appearance.min_light_factor &&
              appearance.max_light_factor <= 100,
          "appearance light factors must be positive, min <= max <= 100");
  Require(appearance.painted_share + appearance.plastic_share <= 1,
          "appearance painted_share + plastic_share must be at most 1");
  for (double v : {pallet.material.weathering, pallet.material.dirt, pallet.material.wet}) {
    Require(std::isfinite(v) && v >= 0 && v <= 1,
            "pallet.material weathering, dirt and wet must be in [0, 1]");
  }
  Require(std::isfinite(pallet.material.grain_stretch) && pallet.material.grain_stretch >= 1,
          "pallet.material.grain_stretch must be >= 1");
  for (int pocket : pallet.blocked_pockets) {
    Require(pocket == 0 || pocket == 1, "pallet.blocked_pockets must name 'left' or 'right'");
  }
}

}  // namespace pallet
