#pragma once

// The renderer's geometry: oriented boxes, exact ray casting, and direction grids that give each
// ray the few boxes it can hit. Internal to src/synth.

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pallet/core/pose.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

namespace pallet::synth {

// How a surface looks: the scene's Material plus what the renderer adds (chessboards).
struct Shader {
  Material material;
  bool chessboard = false;
  int board_squares_x = 0;  // squares along the board's x (inner corners + 1)
  int board_squares_y = 0;
  float square_m = 0.0f;
  float margin_m = 0.0f;
};

// An oriented box. A point p in the camera frame is (R (p - center)) in the box's frame, where
// the box spans [-half, half].
struct Primitive {
  Eigen::Matrix3f box_from_camera;
  Eigen::Vector3f center_in_camera;
  Eigen::Vector3f half;
  Eigen::Vector3f texture_offset;  // added to the box-frame point for the texture
  int shader = 0;
  uint32_t seed = 0;
  SurfaceLabel label = SurfaceLabel::kOther;
  bool pallet_front = false;  // a front part of the pallet: its z-min face is the face plane
  bool axis_aligned = false;  // box_from_camera is the identity: the ray needs no rotation
  int grain_axis = 0;         // the box's longest axis
  bool block = false;         // one of the pallet's blocks (its face: MaterialKind::kWood)
};

Primitive MakePrimitive(const Pose& camera_from_box, const Eigen::Vector3d& size_m, int shader,
                        uint32_t seed, SurfaceLabel label);

struct Hit {
  float t = 0.0f;
  int primitive = -1;
  int axis = 0;       // the box axis of the face that was hit
  float sign = 1.0f;  // which side of it
};

// The boxes a ray may hit, nearest first by the depth at which each box begins along the view's
// axis, so that a search can stop once the boxes begin beyond its best hit. `all` means no list:
// test every box.
struct Candidates {
  bool all = true;
  const int* index = nullptr;
  const float* depth_min = nullptr;
  int count = 0;
  float inv_direction_depth = 0.0f;  // 1 / (the ray direction's component along the view axis)
};

// The boxes that a ray from `origin` can hit, bucketed by the direction of the ray projected on
// a virtual pinhole view (rotation view_from_camera, focal lengths, principal point): tiles of
// that view's image hold the indices of the boxes whose projection overlaps them. A box that
// reaches behind the view's plane goes into every tile; rays outside the view test all boxes.
class DirectionGrid {
 public:
  DirectionGrid() = default;
  DirectionGrid(const std::vector<Primitive>& primitives, const Eigen::Vector3f& origin,
                const Eigen::Matrix3f& view_from_camera, float fx_px, float fy_px, float cx_px,
                float cy_px, int width_px, int height_px, int tile_px);

  // The candidates for a ray from origin() with this direction (camera frame).
  Candidates Lookup(const Eigen::Vector3f& direction) const;
  // The same for a ray already projected on the view: its pixel (u, v) there and the reciprocal
  // of its direction's component along the view axis.
  Candidates LookupPixel(float u, float v, float inv_direction_depth) const;
  const Eigen::Vector3f& origin() const { return origin_; }

 private:
  Eigen::Vector3f origin_;
  Eigen::Matrix3f view_from_camera_;
  float fx_ = 1.0f, fy_ = 1.0f, cx_ = 0.0f, cy_ = 0.0f;
  int width_ = 0, height_ = 0, tile_ = 1, tiles_x_ = 0, tiles_y_ = 0;
  struct Tile {
    std::vector<int> index;
    std::vector<float> depth_min;
  };
  std::vector<Tile> tiles_;
};

class RayCaster {
 public:
  explicit RayCaster(std::vector<Primitive> primitives);

  const std::vector<Primitive>& primitives() const { return primitives_; }

  // The nearest hit with t in (t_min, t_max) among `candidates`.
  bool Nearest(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction, float t_min,
               float t_max, const Candidates& candidates, Hit* hit) const;
  // Whether anything is hit with t in (t_min, t_max): for shadow rays.
  bool Occluded(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction, float t_min,
                float t_max, const Candidates& candidates) const;

 private:
  std::vector<Primitive> primitives_;
};

// Six direction grids around a point light, one per cube face, for its shadow rays.
class LightGrids {
 public:
  LightGrids() = default;
  LightGrids(const std::vector<Primitive>& primitives, const Eigen::Vector3f& light_position);
  Candidates Lookup(const Eigen::Vector3f& direction) const;

 private:
  std::vector<DirectionGrid> faces_;
};

}  // namespace pallet::synth
