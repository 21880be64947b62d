// The pose-refinement stage alone (locate::RefinePose) against the renderer's truth: from a
// coarse pose a few millimetres and a fraction of a degree off, the refined pose is within its
// 1-sigma of the truth; with nothing to measure it says why.
#include "pallet/locate/pose_refiner.h"

#include <cmath>
#include <limits>
#include <stdexcept>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>

#include "stage_frame.h"

namespace pallet {
namespace {

// The truth moved by `shift_mm` (camera frame) and turned by `yaw_deg` about the pallet's
// vertical (its y).
Pose Perturbed(const Pose& truth, const Eigen::Vector3d& shift_mm, double yaw_deg) {
  Pose pose = truth;
  pose.translation() += shift_mm / 1000.0;
  pose.linear() =
      pose.linear() * Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()).matrix();
  return pose;
}

locate::Refinement Refine(const testing::StageFrame& s, const Pose& coarse,
                          const PoseRefinementOptions& options = PoseRefinementOptions()) {
  const LocalizerOptions o;
  return locate::RefinePose(options, s.Face(), s.Camera(), s.stereo.left_rectified, s.stereo.cloud,
                            o.plane.on_plane_mm, o.stereo.disparity.tile_size_px, coarse);
}

TEST(PoseRefiner, FromACoarsePoseToTheTruth) {
  for (const char* scene : {"short_nominal.yaml", "long_nominal.yaml", "short_yaw_m3.yaml"}) {
    const testing::StageFrame s = testing::MakeStageFrame(scene);
    ASSERT_TRUE(s.stereo.ok) << scene << ": " << s.stereo.message;
    const Pose& truth = s.frame.camera_from_pallet;
    for (const Eigen::Vector3d& shift :
         {Eigen::Vector3d(3.0, -2.0, 4.0), Eigen::Vector3d(-2.5, 2.0, -3.0)}) {
      const locate::Refinement r = Refine(s, Perturbed(truth, shift, 0.3));
      ASSERT_TRUE(r.ok) << scene << ": " << r.why;
      const Eigen::Vector3d error_mm =
          (r.camera_from_pallet.translation() - truth.translation()) * 1000.0;
      const Eigen::Matrix3d turn = truth.linear().transpose() * r.camera_from_pallet.linear();
      const double angle_deg = Eigen::AngleAxisd(turn).angle() * 180.0 / M_PI;
      const double yaw_error_deg = YawPitchRollFromRotation(r.camera_from_pallet.linear()).yaw_deg -
                                   YawPitchRollFromRotation(truth.linear()).yaw_deg;
      EXPECT_LT(error_mm.cwiseAbs().maxCoeff(), 0.6) << scene << " " << error_mm.transpose();
      // The yaw to the product's 0.1 deg; the whole turn (the short face's pitch is known less
      // well: it is 144 mm high) to 0.3 deg.
      EXPECT_LT(std::abs(yaw_error_deg), 0.1) << scene;
      EXPECT_LT(angle_deg, 0.3) << scene;
      // The covariance is a covariance, and the errors lie within 4 of the sigma the localizer
      // reports from it (with the correlation's inflation and the sigma floors).
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eigen(r.covariance);
      EXPECT_GT(eigen.eigenvalues().minCoeff(), 0.0) << scene;
      const PoseRefinementOptions o;
      const double floors_mm[3] = {o.sigma_floor_lateral_mm, o.sigma_floor_vertical_mm,
                                   o.sigma_floor_depth_mm};
      for (int i = 0; i < 3; ++i) {
        const double sigma_mm = std::hypot(
            std::sqrt(r.covariance(i, i) * r.correlation_inflation) * 1000.0, floors_mm[i]);
        EXPECT_LT(std::abs(error_mm(i)), 4 * sigma_mm) << scene << " axis " << i;
      }
      EXPECT_GT(r.plane_observations, PoseRefinementOptions().min_plane_cells);
      EXPECT_GT(r.edge_observations, 4 * PoseRefinementOptions().min_edge_points);
      EXPECT_LE(r.edge_observations, r.edge_candidates);
      EXPECT_FALSE(r.edge_points_px.empty());
    }
  }
}

TEST(PoseRefiner, NothingToMeasureSaysWhy) {
  testing::StageFrame s = testing::MakeStageFrame("short_nominal.yaml");
  // The depth stage's cloud emptied (no disparity anywhere) and the image flat: no face cell,
  // no edge.
  s.stereo.cloud.valid.setTo(0);
  s.stereo.cloud.disparity_px.setTo(std::numeric_limits<float>::quiet_NaN());
  s.stereo.cloud.points_m.setTo(cv::Scalar::all(std::numeric_limits<float>::quiet_NaN()));
  s.stereo.left_rectified.setTo(100.0f);
  const locate::Refinement r = Refine(s, s.frame.camera_from_pallet);
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.why.empty());
}

TEST(PoseRefiner, OptionsAreChecked) {
  EXPECT_NO_THROW(PoseRefinementOptions().Check());
  PoseRefinementOptions o;
  o.later_round_edge_search_px = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = PoseRefinementOptions();
  o.round_sigma_floor_share = 1.5;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = PoseRefinementOptions();
  o.cell_inset_mm = -1;
  EXPECT_THROW(o.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace pallet
