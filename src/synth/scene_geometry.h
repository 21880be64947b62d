#pragma once

// Turns a Scene into the renderer's boxes and shaders, and the shared image-formation code of
// the stereo and chessboard renderers. Internal to src/synth.

#include <vector>

#include <opencv2/core.hpp>

#include "raycaster.h"

namespace pallet::synth {

struct SceneGeometry {
  std::vector<Primitive> primitives;
  std::vector<Shader> shaders;
};

SceneGeometry BuildSceneGeometry(const Scene& scene);

// Adds a box and its shader; returns the primitive's index.
int AddBox(SceneGeometry* geometry, const Pose& camera_from_box, const Eigen::Vector3d& size_m,
           const Shader& shader, uint32_t seed, SurfaceLabel label);

// How the pixels of one camera map to rays in the scene (the rectified left camera's frame):
// the camera's centre, its orientation, its K and its lens distortion (empty: a pinhole).
struct ViewCamera {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Matrix3d scene_from_camera = Eigen::Matrix3d::Identity();
  cv::Matx33d K = cv::Matx33d::eye();
  std::vector<double> distortion;
  cv::Size size;
};

// What lights the scene.
struct Lighting {
  std::vector<LightSpec> lights;
  double ambient = 0.0;
  double background = 0.0;
};

// Where a pixel's n x n rays go. kRegular: an n x n grid, so an edge parallel to the pixel rows
// or columns moves in steps of 1/n pixel. kRotated: the grid rotated (RGSS, n-rooks) so that each
// ray has its own column and row offset, which cuts those steps to 1/n^2 pixel at the same cost
// and keeps the diagonals apart too (the lens blur still treats the rays as the regular grid). The
// chessboard renders use it: on the regular grid a board held square to the image has its corners
// up to 1/(2n) pixel off.
enum class SampleGrid { kRegular, kRotated };

// The mean photon count of every pixel: `supersampling`^2 rays per pixel, Lambertian shading
// with shadows, then the lens blur. CV_32F.
cv::Mat RenderPhotons(const RayCaster& caster, const std::vector<Shader>& shaders,
                      const Lighting& lighting, const ViewCamera& view, int supersampling,
                      double exposure_ms, double lens_blur_sigma_px,
                      SampleGrid sample_grid = SampleGrid::kRegular);

}  // namespace pallet::synth
