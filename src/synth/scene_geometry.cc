#include "scene_geometry.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "texture.h"

namespace pallet::synth {
namespace {

Pose Translation(const Eigen::Vector3d& t) {
  Pose pose = Pose::Identity();
  pose.translation() = t;
  return pose;
}

// A box from its extent along each axis of a frame.
void AddExtent(SceneGeometry* g, const Pose& camera_from_frame, const Eigen::Vector3d& min,
               const Eigen::Vector3d& max, const Material& material, uint32_t seed,
               SurfaceLabel label) {
  Shader shader;
  shader.material = material;
  const int index =
      AddBox(g, camera_from_frame * Translation((min + max) / 2), max - min, shader, seed, label);
  g->primitives[index].texture_offset = ((min + max) / 2).cast<float>();
}

void AddPallet(SceneGeometry* g, const Pose& camera_from_pallet, PalletSide side,
               const Material& material, uint32_t seed, SurfaceLabel label, bool with_front) {
  const PalletFace& face = StandardEurPallet().Face(side);
  for (size_t i = 0; i < face.parts.size(); ++i) {
    const Eigen::AlignedBox3d& box = face.parts[i].box;
    const size_t before = g->primitives.size();
    AddExtent(g, camera_from_pallet, box.min(), box.max(), material,
              seed * 131u + static_cast<uint32_t>(i), label);
    g->primitives[before].pallet_front = with_front && box.min().z() < 1e-9;
    g->primitives[before].block = face.parts[i].kind == PartKind::kBlock;
  }
}

}  // namespace

int AddBox(SceneGeometry* g, const Pose& camera_from_box, const Eigen::Vector3d& size_m,
           const Shader& shader, uint32_t seed, SurfaceLabel label) {
  g->shaders.push_back(shader);
  g->primitives.push_back(
      MakePrimitive(camera_from_box, size_m, static_cast<int>(g->shaders.size()) - 1, seed, label));
  return static_cast<int>(g->primitives.size()) - 1;
}

namespace {

// The shaders' seeds, drawn in the order the scene's surfaces are added.
struct SeedStream {
  uint32_t seed;
  uint32_t Next() { return seed = Hash32(seed + 0x9e3779b9U); }
};

// The pallet and what is in or on it: a fake face's closed pockets, the blockers in its pockets,
// a load, a collar.
void AddPalletWithLoad(const Scene& scene, SeedStream* seeds, SceneGeometry* g_out) {
  SceneGeometry& g = *g_out;
  const PalletSpec& pallet = scene.pallet;
  const PalletFace& face = StandardEurPallet().Face(pallet.side);
  const double depth = StandardEurPallet().DepthM(pallet.side);
  const double top_y = face.bounds.y_min;
  const Pose& camera_from_pallet = pallet.camera_from_pallet;
  AddPallet(&g, camera_from_pallet, pallet.side, pallet.material, seeds->Next(),
            SurfaceLabel::kPalletOther, true);
  const double board = StandardEurPallet().dimensions().board_thickness_mm * 1e-3;
  if (pallet.fake_face) {
    for (const FaceRect& r : face.pockets) {
      AddExtent(&g, camera_from_pallet, {r.x_min, r.y_min, 0.0}, {r.x_max, r.y_max, board},
                pallet.material, seeds->Next(), SurfaceLabel::kLoad);
    }
  }
  for (int pocket : pallet.blocked_pockets) {
    const FaceRect& r = face.pockets[pocket];
    constexpr double kClearance = 0.001;
    AddExtent(&g, camera_from_pallet,
              {r.x_min + kClearance, r.y_min + kClearance, pallet.blocked_depth_m},
              {r.x_max - kClearance, r.y_max - kClearance, pallet.blocked_depth_m + 0.2},
              pallet.blocker_material, seeds->Next(), SurfaceLabel::kLoad);
  }
  const LoadSpec& load = scene.load;
  if (load.present) {
    AddExtent(&g, camera_from_pallet,
              {-load.size_m.x() / 2, top_y - load.size_m.y(), load.setback_m},
              {load.size_m.x() / 2, top_y, load.setback_m + load.size_m.z()}, load.material,
              seeds->Next(), SurfaceLabel::kLoad);
  }
  const CollarSpec& collar = scene.collar;
  if (collar.present) {
    const double w = face.width_m / 2, t = collar.wall_thickness_m;
    const double z0 = collar.flush ? 0.0 : collar.setback_m;
    const double z1 = depth - z0;
    const double y0 = top_y - collar.height_m, y1 = top_y;
    AddExtent(&g, camera_from_pallet, {-w, y0, z0}, {w, y1, z0 + t}, collar.material, seeds->Next(),
              SurfaceLabel::kLoad);
    AddExtent(&g, camera_from_pallet, {-w, y0, z1 - t}, {w, y1, z1}, collar.material, seeds->Next(),
              SurfaceLabel::kLoad);
    AddExtent(&g, camera_from_pallet, {-w, y0, z0 + t}, {-w + t, y1, z1 - t}, collar.material,
              seeds->Next(), SurfaceLabel::kLoad);
    AddExtent(&g, camera_from_pallet, {w - t, y0, z0 + t}, {w, y1, z1 - t}, collar.material,
              seeds->Next(), SurfaceLabel::kLoad);
  }
}

// The rack: the bay's beams (front and rear, two levels), its uprights, the floor, and behind the
// slot a wall or a pallet in the slot behind with its beams and a wall.
void AddRack(const Scene& scene, SeedStream* seeds, SceneGeometry* g_out) {
  SceneGeometry& g = *g_out;
  const PalletSpec& pallet = scene.pallet;
  const double depth = StandardEurPallet().DepthM(pallet.side);
  const double under_y = StandardEurPallet().Face(pallet.side).bounds.y_max;
  const RackSpec& rack = scene.rack;
  const Pose& camera_from_rack = rack.camera_from_rack;
  const double half_bay = rack.bay_width_m / 2;
  const double beam_top = under_y;
  const double front_z = rack.beam_setback_m;
  const double rear_z = depth - rack.beam_setback_m - rack.beam_depth_m;
  for (double level_top : {beam_top, beam_top - rack.level_height_m - rack.beam_height_m}) {
    for (double z : {front_z, rear_z}) {
      AddExtent(&g, camera_from_rack, {-half_bay, level_top, z},
                {half_bay, level_top + rack.beam_height_m, z + rack.beam_depth_m},
                rack.beam_material, seeds->Next(), SurfaceLabel::kRack);
    }
  }
  const double floor_y = rack.floor_below_beam_m > 0 ? beam_top + rack.floor_below_beam_m : 10.0;
  const double post_top = beam_top - 2 * rack.level_height_m;
  for (double side : {-1.0, 1.0}) {
    const double x0 = side * half_bay, x1 = side * (half_bay + rack.upright_width_m);
    for (double z : {front_z, rear_z}) {
      AddExtent(&g, camera_from_rack, {std::min(x0, x1), post_top, z - 0.02},
                {std::max(x0, x1), floor_y, z + rack.beam_depth_m + 0.02}, rack.upright_material,
                seeds->Next(), SurfaceLabel::kRack);
    }
  }
  if (rack.floor_below_beam_m > 0) {
    AddExtent(&g, camera_from_rack, {-30.0, floor_y, -10.0}, {30.0, floor_y + 0.2, 30.0},
              rack.floor_material, seeds->Next(), SurfaceLabel::kFloor);
  }
  if (rack.back == RackSpec::Back::kWall) {
    AddExtent(&g, camera_from_rack, {-30.0, -20.0, rack.back_distance_m},
              {30.0, floor_y, rack.back_distance_m + 0.2}, rack.wall_material, seeds->Next(),
              SurfaceLabel::kBack);
  } else if (rack.back == RackSpec::Back::kPallet) {
    // The pallet in the slot behind, on its own beams, and the wall behind both.
    const double behind = rack.back_distance_m;
    AddPallet(&g, camera_from_rack * Translation({0.0, 0.0, behind}), pallet.side,
              MaterialPreset(MaterialKind::kWoodDirty), seeds->Next(), SurfaceLabel::kBack, false);
    for (double z : {behind + front_z, behind + rear_z}) {
      AddExtent(&g, camera_from_rack, {-half_bay, beam_top, z},
                {half_bay, beam_top + rack.beam_height_m, z + rack.beam_depth_m},
                rack.beam_material, seeds->Next(), SurfaceLabel::kRack);
    }
    const double wall_z = behind + depth + 0.3;
    AddExtent(&g, camera_from_rack, {-30.0, -20.0, wall_z}, {30.0, floor_y, wall_z + 0.2},
              rack.wall_material, seeds->Next(), SurfaceLabel::kBack);
  }
}

}  // namespace

SceneGeometry BuildSceneGeometry(const Scene& scene) {
  SceneGeometry g;
  SeedStream seeds{static_cast<uint32_t>(scene.texture_seed * 7919u)};

  const PalletSpec& pallet = scene.pallet;
  if (pallet.present) AddPalletWithLoad(scene, &seeds, &g);

  const Pose& camera_from_rack = scene.rack.camera_from_rack;
  if (scene.rack.present) AddRack(scene, &seeds, &g);
  for (double offset : scene.neighbours.offsets_m) {
    AddPallet(&g, camera_from_rack * Translation({offset, 0.0, 0.0}), pallet.side,
              scene.neighbours.material, seeds.Next(), SurfaceLabel::kNeighbour, false);
  }

  const ForksSpec& forks = scene.forks;
  if (forks.present) {
    for (double side : {-1.0, 1.0}) {
      const double x = side * forks.spacing_m / 2;
      AddExtent(&g, Pose::Identity(),
                {x - forks.width_m / 2, forks.top_below_camera_m, forks.start_m},
                {x + forks.width_m / 2, forks.top_below_camera_m + forks.thickness_m,
                 forks.start_m + forks.length_m},
                forks.material, seeds.Next(), SurfaceLabel::kForks);
    }
  }

  for (const SceneBox& box : scene.boxes) {
    Pose camera_from_frame = Pose::Identity();
    if (box.frame == SceneFrame::kRack) camera_from_frame = camera_from_rack;
    if (box.frame == SceneFrame::kPallet) camera_from_frame = pallet.camera_from_pallet;
    Shader shader;
    shader.material = box.material;
    AddBox(&g, camera_from_frame * box.frame_from_box, box.size_m, shader, seeds.Next(),
           SurfaceLabel::kOther);
  }
  return g;
}

namespace {

// Undoes the lens distortion of a normalised image point (OpenCV's model up to k6), by fixed-
// point iteration to a residual far below a thousandth of a pixel.
Eigen::Vector2d Undistort(const std::vector<double>& d, const Eigen::Vector2d& distorted) {
  const double k1 = d.size() > 0 ? d[0] : 0, k2 = d.size() > 1 ? d[1] : 0;
  const double p1 = d.size() > 2 ? d[2] : 0, p2 = d.size() > 3 ? d[3] : 0;
  const double k3 = d.size() > 4 ? d[4] : 0, k4 = d.size() > 5 ? d[5] : 0;
  const double k5 = d.size() > 6 ? d[6] : 0, k6 = d.size() > 7 ? d[7] : 0;
  Eigen::Vector2d p = distorted;
  for (int iteration = 0; iteration < 40; ++iteration) {
    const double x = p.x(), y = p.y(), r2 = x * x + y * y;
    const double radial =
        (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)));
    const double dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
    const double dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
    const Eigen::Vector2d next((distorted.x() - dx) / radial, (distorted.y() - dy) / radial);
    const double change = (next - p).squaredNorm();
    p = next;
    if (change < 1e-22) break;
  }
  return p;
}

}  // namespace

// The normalised coordinate of each sample along a row (or a column) of `pixels` pixels with
// `supersampling` samples each, on the regular grid: (sample's pixel coordinate - c) / f.
std::vector<float> SampleCoordinates(int pixels, int supersampling, double c, double f) {
  std::vector<float> out(static_cast<size_t>(pixels) * supersampling);
  for (size_t i = 0; i < out.size(); ++i) {
    out[i] = static_cast<float>(
        ((i / supersampling) - 0.5 + ((i % supersampling) + 0.5) / supersampling - c) / f);
  }
  return out;
}

cv::Mat RenderPhotons(const RayCaster& caster, const std::vector<Shader>& shaders,
                      const Lighting& lighting, const ViewCamera& view, int supersampling,
                      double exposure_ms, double lens_blur_sigma_px, SampleGrid sample_grid) {
  const std::vector<Primitive>& prims = caster.primitives();
  const bool distorted = std::any_of(view.distortion.begin(), view.distortion.end(),
                                     [](double c) { return c != 0.0; });
  // The direction grid of this view, with a margin for the rays that distortion bends outward.
  const int margin = distorted ? std::max(view.size.width, view.size.height) / 3 : 2;
  const Eigen::Matrix3f scene_from_camera = view.scene_from_camera.cast<float>();
  const Eigen::Vector3f origin = view.origin.cast<float>();
  const double fx = view.K(0, 0), fy = view.K(1, 1), cx = view.K(0, 2), cy = view.K(1, 2);
  const double skew = view.K(0, 1);
  const DirectionGrid grid(prims, origin, scene_from_camera.transpose(), static_cast<float>(fx),
                           static_cast<float>(fy), static_cast<float>(cx + margin),
                           static_cast<float>(cy + margin), view.size.width + 2 * margin,
                           view.size.height + 2 * margin, 8);
  // The grid looks pixels up as if K had no skew; skewed cameras test all boxes.
  const bool use_grid = std::abs(skew) < 1e-9;
  // Without distortion or skew, a sample's normalised x depends on its column only and y on its
  // row only (on the regular grid).
  const bool rotated = sample_grid == SampleGrid::kRotated;
  const bool pinhole = use_grid && !distorted && !rotated;
  const std::vector<float> column_x = SampleCoordinates(view.size.width, supersampling, cx, fx);
  const std::vector<float> row_y = SampleCoordinates(view.size.height, supersampling, cy, fy);
  std::vector<LightGrids> light_grids;
  for (const LightSpec& light : lighting.lights) {
    light_grids.emplace_back(prims, light.position_m.cast<float>());
  }

  // The samples form an image n times finer than the sensor's; the lens blur acts on it (the
  // optics blur the scene before the pixels integrate it), then each pixel averages its n x n
  // samples.
  const int n = supersampling;
  cv::Mat fine(view.size.height * n, view.size.width * n, CV_32F);
  const float exposure = static_cast<float>(exposure_ms);
  const float ambient = static_cast<float>(lighting.ambient);
  const float background = static_cast<float>(lighting.background * exposure_ms);
  constexpr float kShadowEpsilonM = 2e-4f;

  cv::parallel_for_(cv::Range(0, view.size.height), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      for (int u = 0; u < view.size.width; ++u) {
        for (int sy = 0; sy < n; ++sy) {
          float* out = fine.ptr<float>(v * n + sy) + u * n;
          for (int sx = 0; sx < n; ++sx) {
            // Pixel centres are at integer coordinates; samples fill the pixel's square (their
            // mean offset is the centre on both grids).
            const double pu = u - 0.5 + (rotated ? (sx + (sy + 0.5) / n) / n : (sx + 0.5) / n);
            const double pv =
                v - 0.5 + (rotated ? (sy + (n - 1 - sx + 0.5) / n) / n : (sy + 0.5) / n);
            Candidates candidates;
            Eigen::Vector3f direction;
            if (pinhole) {
              // The view's own grid: the sample's pixel is its position there.
              const float x = column_x[u * n + sx], y = row_y[v * n + sy];
              direction = scene_from_camera * Eigen::Vector3f(x, y, 1.0f);
              candidates = grid.LookupPixel(static_cast<float>(pu) + margin,
                                            static_cast<float>(pv) + margin, 1.0f);
            } else {
              const double y = (pv - cy) / fy;
              Eigen::Vector2d normalised((pu - cx - skew * y) / fx, y);
              if (distorted) normalised = Undistort(view.distortion, normalised);
              direction =
                  scene_from_camera * Eigen::Vector3f(static_cast<float>(normalised.x()),
                                                      static_cast<float>(normalised.y()), 1.0f);
              candidates = use_grid ? grid.Lookup(direction) : Candidates();
            }
            Hit hit;
            if (!caster.Nearest(origin, direction, 1e-6f, 1e30f, candidates, &hit)) {
              out[sx] = background;
              continue;
            }
            const Primitive& prim = prims[hit.primitive];
            const Eigen::Vector3f point = origin + hit.t * direction;
            const Eigen::Vector3f local = prim.box_from_camera * (point - prim.center_in_camera);
            const Eigen::Vector3f normal =
                prim.box_from_camera.row(hit.axis).transpose() * hit.sign;
            float irradiance = ambient;
            for (size_t l = 0; l < lighting.lights.size(); ++l) {
              const LightSpec& light = lighting.lights[l];
              const Eigen::Vector3f to_light = light.position_m.cast<float>() - point;
              const float distance2 = to_light.squaredNorm();
              const float distance = std::sqrt(distance2);
              const float cosine = normal.dot(to_light) / distance;
              if (cosine <= 0.0f) continue;
              if (light.shadows) {
                const Eigen::Vector3f from_light = -to_light / distance;
                if (caster.Occluded(light.position_m.cast<float>(), from_light, 1e-6f,
                                    distance - kShadowEpsilonM,
                                    light_grids[l].Lookup(from_light))) {
                  continue;
                }
              }
              irradiance += static_cast<float>(light.intensity) * cosine / distance2;
            }
            // The samples' spacing on the surface, across the direction of its slant: the range
            // over the focal length, per sample. (A slanted surface, a pocket's inside or the
            // floor, keeps the texture that its samples alias along the slant; the face, seen
            // almost square on, is filtered whole.)
            const float footprint = hit.t * direction.norm() / (static_cast<float>(fx) * n);
            const float albedo = std::clamp(
                Albedo(shaders[prim.shader], prim, local, hit.axis, footprint), 0.0f, 1.0f);
            out[sx] = albedo * irradiance * exposure;
          }
        }
      }
    }
  });
  if (lens_blur_sigma_px > 0.0) {
    const double sigma = lens_blur_sigma_px * n;
    cv::GaussianBlur(fine, fine, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT);
  }
  if (n == 1) return fine;
  cv::Mat photons;
  cv::resize(fine, photons, view.size, 0, 0, cv::INTER_AREA);
  return photons;
}

}  // namespace pallet::synth
