#include "pallet/synth/chessboard.h"

#include <stdexcept>

#include "scene_geometry.h"

namespace pallet {

std::vector<cv::Point3f> ChessboardCorners(const ChessboardSpec& board) {
  std::vector<cv::Point3f> corners;
  for (int j = 0; j < board.inner_corners_y; ++j) {
    for (int i = 0; i < board.inner_corners_x; ++i) {
      corners.emplace_back(static_cast<float>(i * board.square_m),
                           static_cast<float>(j * board.square_m), 0.0f);
    }
  }
  return corners;
}

StereoImages RenderChessboardView(const StereoRig& rig, const ChessboardSpec& board,
                                  const Pose& left_from_board,
                                  const ChessboardRenderOptions& options, uint64_t seed,
                                  int view_index) {
  rig.Check();
  options.sensor.Check();
  if (board.inner_corners_x < 2 || board.inner_corners_y < 2 || !(board.square_m > 0) ||
      !(board.margin_m >= 0) || !(board.thickness_m > 0)) {
    throw std::invalid_argument("chessboard: needs at least 2x2 inner corners and positive sizes");
  }
  // The scene's frame here is the raw left camera's.
  synth::SceneGeometry geometry;
  synth::Shader shader;
  shader.material = MaterialPreset(MaterialKind::kTextureless);
  shader.material.albedo = board.white_albedo;
  shader.chessboard = true;
  shader.board_squares_x = board.inner_corners_x + 1;
  shader.board_squares_y = board.inner_corners_y + 1;
  shader.square_m = static_cast<float>(board.square_m);
  shader.margin_m = static_cast<float>(board.margin_m);
  const double sq = board.square_m;
  const Eigen::Vector3d size((board.inner_corners_x + 1) * sq + 2 * board.margin_m,
                             (board.inner_corners_y + 1) * sq + 2 * board.margin_m,
                             board.thickness_m);
  Pose board_from_box = Pose::Identity();
  board_from_box.translation() =
      Eigen::Vector3d((board.inner_corners_x - 1) * sq / 2, (board.inner_corners_y - 1) * sq / 2,
                      board.thickness_m / 2);
  synth::AddBox(&geometry, left_from_board * board_from_box, size, shader, 1, SurfaceLabel::kOther);
  const synth::RayCaster caster(std::move(geometry.primitives));
  const synth::Lighting lighting{options.lights, options.ambient, 0.0};

  auto to_eigen = [](const cv::Matx33d& m) {
    Eigen::Matrix3d e;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) e(r, c) = m(r, c);
    }
    return e;
  };
  synth::ViewCamera left, right;
  left.size = right.size = rig.image_size;
  left.K = rig.left.K;
  left.distortion = rig.left.distortion;
  const Eigen::Matrix3d r = to_eigen(rig.R);
  right.origin = -r.transpose() * Eigen::Vector3d(rig.T[0], rig.T[1], rig.T[2]);
  right.scene_from_camera = r.transpose();
  right.K = rig.right.K;
  right.distortion = rig.right.distortion;

  const synth::SampleGrid sample_grid =
      options.rotated_sample_grid ? synth::SampleGrid::kRotated : synth::SampleGrid::kRegular;
  StereoImages images;
  const uint64_t stream = 0x100000000ULL + static_cast<uint64_t>(view_index) * 2;
  images.left = ApplySensor(
      options.sensor,
      synth::RenderPhotons(caster, geometry.shaders, lighting, left, options.supersampling,
                           options.sensor.exposure_ms, options.lens_blur_sigma_px, sample_grid),
      seed, stream);
  images.right = ApplySensor(
      options.sensor,
      synth::RenderPhotons(caster, geometry.shaders, lighting, right, options.supersampling,
                           options.sensor.exposure_ms, options.lens_blur_sigma_px, sample_grid),
      seed, stream + 1);
  return images;
}

}  // namespace pallet
