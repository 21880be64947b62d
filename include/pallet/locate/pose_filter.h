#pragma once

#include <deque>
#include <string>

#include <Eigen/Core>

#include "pallet/core/pose.h"
#include "pallet/locate/localizer.h"

namespace pallet {

// The temporal filter of a truck that stands still in front of the slot: the poses of the last
// frames fused by their covariances, each frame's outliers left out, and a restart when the pose
// jumps (the truck moved) or a frame shows no pallet.
//
// The fused covariance keeps what does not average out. A frame's error is a part that every
// frame of a still scene repeats (the face's texture, the light and the view do not change while
// the truck stands) plus the frame's own noise. From 10 frames on, the frames' scatter about the
// fused pose measures that noise axis by axis, and of a frame's variance the fused pose keeps
// all but the noise that averaged out; never less than the estimates' declared split gives
// (PalletEstimate::frame_correlated_covariance whole, the rest fused). With fewer than 10 frames
// the filtered covariance is a single frame's.
struct PoseFilterOptions {
  // The newest estimates fused (a window, so a slow drift is followed).
  int max_frames = 30;
  // An estimate whose squared Mahalanobis distance (6 degrees of freedom) from the fused pose,
  // with both their frame-own covariances, exceeds this is an outlier: it is left out. The
  // default is the chi-square's 99.9% quantile.
  double outlier_gate_chi_square = 22.46;
  // This many outliers in a row that agree with each other (within the same gate) restart the
  // filter on them: the pallet (or the truck) moved.
  int frames_to_restart = 2;

  // Throws std::invalid_argument naming the option.
  void Check() const;
};

// The filtered pose after a frame, with the same covariance convention as PalletEstimate.
struct FilteredPose {
  bool valid = false;  // a pose is there (at least one estimate since the last restart)
  Pose camera_from_pallet = Pose::Identity();
  YawPitchRoll angles;
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Vector3d sigma_position_m = Eigen::Vector3d::Zero();
  double sigma_yaw_deg = 0.0;
  int frames_used = 0;      // estimates fused into it
  bool frame_used = false;  // this frame's estimate is one of them
  bool outlier = false;     // this frame's estimate was left out as an outlier
  bool restarted = false;   // the filter started again at this frame
  std::string event;        // what this frame did to the filter, for the log (empty: nothing)
};

class PoseFilter {
 public:
  explicit PoseFilter(const PoseFilterOptions& options = PoseFilterOptions());

  // A frame's result. Estimates of found, pocket_blocked and outside_envelope frames (pallets[0],
  // measured) are fused; no_pallet empties the filter; bad_input and low_confidence frames
  // (nothing measured, or "cannot tell") leave it as it is.
  FilteredPose Add(const LocalizeResult& result);
  // A measured estimate.
  FilteredPose Add(const PalletEstimate& estimate);
  // Empties the filter.
  void Reset();

  const FilteredPose& current() const { return current_; }

 private:
  struct Entry {
    Pose pose;
    Eigen::Matrix<double, 6, 6> own;         // the frame's own covariance
    Eigen::Matrix<double, 6, 6> correlated;  // shared with the other frames
  };
  // The fused pose of `entries` (not empty) and its frame-own covariance.
  static void Fuse(const std::deque<Entry>& entries, Pose* pose, Eigen::Matrix<double, 6, 6>* own);
  // The squared Mahalanobis distance of b from a with covariance a_own + b_own.
  static double Distance(const Pose& a, const Eigen::Matrix<double, 6, 6>& a_own, const Pose& b,
                         const Eigen::Matrix<double, 6, 6>& b_own);
  void Publish(bool frame_used, const std::string& event);

  PoseFilterOptions options_;
  std::deque<Entry> entries_;  // fused, oldest first
  std::deque<Entry> pending_;  // outliers in a row
  Pose fused_ = Pose::Identity();
  Eigen::Matrix<double, 6, 6> fused_own_ = Eigen::Matrix<double, 6, 6>::Zero();
  FilteredPose current_;
};

}  // namespace pallet
