// The temporal filter against known truth: estimates drawn from their own covariances (a
// shared part per scene, the frame's own noise per frame), a pose jump, a lone outlier, the
// statuses that reset or leave it, and one rendered still scene through the localizer.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "pallet/locate/localizer.h"
#include "pallet/locate/pose_filter.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

namespace {

using namespace pallet;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

const Pose kTruth = PoseFromMillimetresAndDegrees({10, -5, 950}, {1.0, 0.0, 0.0});

// sigma: x y z in mm, then pitch yaw roll in degrees.
Matrix6d Diagonal(const std::array<double, 6>& sigma) {
  Matrix6d m = Matrix6d::Zero();
  for (int i = 0; i < 6; ++i) {
    const double s = i < 3 ? sigma[i] / 1000.0 : sigma[i] * M_PI / 180.0;
    m(i, i) = s * s;
  }
  return m;
}

Pose Perturbed(const Pose& pose, const Vector6d& d) {
  Pose p = pose;
  p.translation() += d.head<3>();
  const double angle = d.tail<3>().norm();
  if (angle > 0)
    p.linear() = pose.linear() * Eigen::AngleAxisd(angle, d.tail<3>() / angle).matrix();
  return p;
}

Vector6d Draw(const Matrix6d& diagonal_covariance, std::mt19937_64* rng) {
  std::normal_distribution<double> normal;
  Vector6d d;
  for (int i = 0; i < 6; ++i) d(i) = normal(*rng) * std::sqrt(diagonal_covariance(i, i));
  return d;
}

PalletEstimate Estimate(const Pose& pose, const Matrix6d& own, const Matrix6d& correlated) {
  PalletEstimate e;
  e.camera_from_pallet = pose;
  e.covariance = own + correlated;
  e.frame_correlated_covariance = correlated;
  e.refined = true;
  return e;
}

const Matrix6d kOwn = Diagonal({0.4, 0.3, 0.5, 0.05, 0.06, 0.05});
const Matrix6d kCorrelated = Diagonal({0.1, 0.1, 0.15, 0.0, 0.01, 0.0});

// Over many still scenes of 30 frames: the filtered error well below a single frame's, and its
// 1-sigma honest (within 2 sigma for 90-99% of the scenes' axes).
TEST(PoseFilterTest, StillSceneErrorFallsAndItsSigmaIsHonest) {
  std::mt19937_64 rng(7);
  double single_sq = 0.0, filtered_sq = 0.0;
  int singles = 0, within = 0, axes = 0, left_out = 0;
  for (int scene = 0; scene < 300; ++scene) {
    const Pose biased = Perturbed(kTruth, Draw(kCorrelated, &rng));
    PoseFilter filter;
    FilteredPose f;
    for (int frame = 0; frame < 30; ++frame) {
      const Pose measured = Perturbed(biased, Draw(kOwn, &rng));
      single_sq += (measured.translation() - kTruth.translation()).squaredNorm();
      ++singles;
      f = filter.Add(Estimate(measured, kOwn, kCorrelated));
      ASSERT_TRUE(f.valid);
      EXPECT_FALSE(f.outlier && f.restarted);
    }
    // The gate (chi-square, p = 0.001 for 6 degrees of freedom) leaves out about one frame in a
    // thousand of a well-behaved scene; more would be a gate that is too tight.
    EXPECT_GE(f.frames_used, 28);
    left_out += 30 - f.frames_used;
    const Eigen::Vector3d error = f.camera_from_pallet.translation() - kTruth.translation();
    filtered_sq += error.squaredNorm();
    for (int i = 0; i < 3; ++i) {
      within += std::abs(error(i)) <= 2 * f.sigma_position_m(i) ? 1 : 0;
      ++axes;
    }
  }
  EXPECT_LE(left_out, 30) << "of 9000 frames";
  const double single_rms = std::sqrt(single_sq / singles);
  const double filtered_rms = std::sqrt(filtered_sq / 300);
  EXPECT_LT(filtered_rms, single_rms / 2) << single_rms * 1e3 << " mm vs " << filtered_rms * 1e3;
  const double share = static_cast<double>(within) / axes;
  EXPECT_GE(share, 0.90);
  EXPECT_LE(share, 0.99);
}

// A 20 mm jump (the truck moved): the first frame there is left out, the second restarts the
// filter on the new pose.
TEST(PoseFilterTest, JumpRestartsWithinTwoFrames) {
  std::mt19937_64 rng(3);
  PoseFilter filter;
  for (int frame = 0; frame < 10; ++frame) {
    filter.Add(Estimate(Perturbed(kTruth, Draw(kOwn, &rng)), kOwn, kCorrelated));
  }
  ASSERT_EQ(filter.current().frames_used, 10);
  Pose moved = kTruth;
  moved.translation().x() += 0.020;
  const FilteredPose first =
      filter.Add(Estimate(Perturbed(moved, Draw(kOwn, &rng)), kOwn, kCorrelated));
  EXPECT_TRUE(first.outlier);
  EXPECT_FALSE(first.restarted);
  EXPECT_NEAR(first.camera_from_pallet.translation().x(), kTruth.translation().x(), 0.001);
  const FilteredPose second =
      filter.Add(Estimate(Perturbed(moved, Draw(kOwn, &rng)), kOwn, kCorrelated));
  EXPECT_TRUE(second.restarted) << second.event;
  EXPECT_EQ(second.frames_used, 2);
  EXPECT_NEAR(second.camera_from_pallet.translation().x(), moved.translation().x(), 0.002);
  EXPECT_NE(second.event.find("restarted"), std::string::npos);
}

// A lone outlier between good frames is left out and does not restart the filter.
TEST(PoseFilterTest, LoneOutlierIsLeftOut) {
  std::mt19937_64 rng(5);
  PoseFilter filter;
  for (int frame = 0; frame < 5; ++frame) {
    filter.Add(Estimate(Perturbed(kTruth, Draw(kOwn, &rng)), kOwn, kCorrelated));
  }
  Pose off = kTruth;
  off.translation().y() += 0.008;
  const FilteredPose outlier = filter.Add(Estimate(off, kOwn, kCorrelated));
  EXPECT_TRUE(outlier.outlier);
  EXPECT_EQ(outlier.frames_used, 5);
  const FilteredPose next = filter.Add(Estimate(kTruth, kOwn, kCorrelated));
  EXPECT_FALSE(next.restarted);
  EXPECT_TRUE(next.frame_used);
  EXPECT_EQ(next.frames_used, 6);
  EXPECT_LT((next.camera_from_pallet.translation() - kTruth.translation()).norm(), 0.001);
}

// The window keeps the newest max_frames; with fewer than 10 frames the 1-sigma is a single
// frame's; frames that repeat each other exactly (no scatter) average nothing out.
TEST(PoseFilterTest, WindowAndRepeatedFrames) {
  const double single_x = std::sqrt(kCorrelated(0, 0) + kOwn(0, 0));
  PoseFilterOptions options;
  options.max_frames = 4;
  PoseFilter filter(options);
  for (int frame = 0; frame < 10; ++frame) filter.Add(Estimate(kTruth, kOwn, kCorrelated));
  EXPECT_EQ(filter.current().frames_used, 4);
  EXPECT_NEAR(filter.current().sigma_position_m.x(), single_x, 1e-7);

  PoseFilter repeated;
  for (int frame = 0; frame < 30; ++frame) repeated.Add(Estimate(kTruth, kOwn, kCorrelated));
  EXPECT_EQ(repeated.current().frames_used, 30);
  EXPECT_GE(repeated.current().sigma_position_m.x(), single_x * (1 - 1e-9));
}

// no_pallet empties the filter; bad_input and low_confidence frames leave it standing.
TEST(PoseFilterTest, StatusesResetOrLeaveIt) {
  PoseFilter filter;
  LocalizeResult found;
  found.status = Status::kFound;
  found.pallets.push_back(Estimate(kTruth, kOwn, kCorrelated));
  filter.Add(found);
  filter.Add(found);
  LocalizeResult bad;
  bad.status = Status::kBadInput;
  EXPECT_EQ(filter.Add(bad).frames_used, 2);
  LocalizeResult unsure;
  unsure.status = Status::kLowConfidence;
  unsure.pallets.push_back(Estimate(kTruth, kOwn, kCorrelated));
  const FilteredPose after_unsure = filter.Add(unsure);
  EXPECT_EQ(after_unsure.frames_used, 2);
  EXPECT_FALSE(after_unsure.frame_used);
  // A coarse pose (not refined) is not fused either.
  LocalizeResult coarse = found;
  coarse.status = Status::kOutsideEnvelope;
  coarse.pallets[0].refined = false;
  EXPECT_EQ(filter.Add(coarse).frames_used, 2);
  LocalizeResult empty;
  empty.status = Status::kNoPallet;
  const FilteredPose reset = filter.Add(empty);
  EXPECT_FALSE(reset.valid);
  EXPECT_TRUE(reset.restarted);
  EXPECT_EQ(reset.frames_used, 0);
  EXPECT_EQ(filter.Add(found).frames_used, 1);
}

TEST(PoseFilterTest, OptionsAreChecked) {
  PoseFilterOptions o;
  o.max_frames = 0;
  EXPECT_THROW(PoseFilter{o}, std::invalid_argument);
  o = PoseFilterOptions();
  o.outlier_gate_chi_square = -1;
  EXPECT_THROW(PoseFilter{o}, std::invalid_argument);
  o = PoseFilterOptions();
  o.frames_to_restart = 40;
  EXPECT_THROW(PoseFilter{o}, std::invalid_argument);
}

// A rendered still scene (12 frames differing only in their sensor noise) through the
// localizer: every frame fused, the filtered pose within its 3 sigma of the truth and not worse
// than the worst frame, and its 1-sigma not shrunk below half a frame's: these frames share
// most of their error (the same texture seen the same way), which no averaging removes.
TEST(PoseFilterTest, RenderedStillScene) {
  const Scene scene =
      ParseScene("base: short_nominal.yaml\npallet: {position_mm: [8, -6, 958]}\n",
                 "pose_filter_test.yaml", std::string(PALLET_SOURCE_DIR) + "/scenes");
  const std::vector<RenderedFrame> frames =
      RenderStillFrames(scene, std::vector<uint64_t>(12, 100));
  const Localizer localizer(frames[0].rig);
  PoseFilter filter;
  double worst_mm = 0.0, single_sigma_x = 0.0;
  FilteredPose f;
  const Pose truth = frames[0].camera_from_pallet;
  for (const RenderedFrame& rendered : frames) {
    const LocalizeResult r = localizer.Localize(rendered.left, rendered.right, PalletSide::kShort);
    ASSERT_EQ(r.status, Status::kFound) << r.message;
    worst_mm =
        std::max(worst_mm, (r.pallets[0].camera_from_pallet.translation() - truth.translation())
                                   .cwiseAbs()
                                   .maxCoeff() *
                               1e3);
    single_sigma_x = r.pallets[0].sigma_position_m.x();
    f = filter.Add(r);
  }
  EXPECT_EQ(f.frames_used, 12);
  const Eigen::Vector3d error = f.camera_from_pallet.translation() - truth.translation();
  EXPECT_LE(error.cwiseAbs().maxCoeff() * 1e3, std::max(worst_mm, 0.05));
  for (int i = 0; i < 3; ++i) EXPECT_LE(std::abs(error(i)), 3 * f.sigma_position_m(i)) << i;
  EXPECT_GE(f.sigma_position_m.x(), 0.5 * single_sigma_x);
}

}  // namespace
