#include "pallet/locate/pose_filter.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "../core/require.h"

namespace pallet {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// The smallest variance a frame's own covariance keeps (1 um, 1 urad): a direction the
// refinement did not see is not infinitely certain.
constexpr double kMinOwnVariance = 1e-12;

// The fewest fused frames whose scatter is taken as a measure of their own noise; with fewer
// the filtered covariance is a single frame's (nothing is claimed to average out yet).
constexpr int kMinFramesForScatter = 10;

// b relative to a in the covariance's coordinates: the position's difference in the camera
// frame, and the rotation vector of the small rotation from a to b in a's pallet frame.
Vector6d Delta(const Pose& a, const Pose& b) {
  Vector6d d;
  d.head<3>() = b.translation() - a.translation();
  const Eigen::AngleAxisd turn(a.linear().transpose() * b.linear());
  d.tail<3>() = turn.angle() * turn.axis();
  return d;
}

// a moved by d (the inverse of Delta).
Pose Apply(const Pose& a, const Vector6d& d) {
  Pose b = a;
  b.translation() += d.head<3>();
  const double angle = d.tail<3>().norm();
  if (angle > 0) b.linear() = a.linear() * Eigen::AngleAxisd(angle, d.tail<3>() / angle).matrix();
  return b;
}

// Symmetric, with every eigenvalue at least kMinOwnVariance.
Matrix6d Regularised(const Matrix6d& m) {
  const Matrix6d symmetric = (m + m.transpose()) / 2;
  Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(symmetric);
  const Vector6d values = eigen.eigenvalues().cwiseMax(kMinOwnVariance);
  return eigen.eigenvectors() * values.asDiagonal() * eigen.eigenvectors().transpose();
}

}  // namespace

void PoseFilterOptions::Check() const {
  Require(max_frames >= 1, "pose filter: max_frames must be at least 1");
  Require(std::isfinite(outlier_gate_chi_square) && outlier_gate_chi_square > 0,
          "pose filter: outlier_gate_chi_square must be positive");
  Require(frames_to_restart >= 1 && frames_to_restart <= max_frames,
          "pose filter: frames_to_restart must be in [1, max_frames]");
}

PoseFilter::PoseFilter(const PoseFilterOptions& options) : options_(options) { options_.Check(); }

void PoseFilter::Reset() {
  entries_.clear();
  pending_.clear();
  current_ = FilteredPose();
}

FilteredPose PoseFilter::Add(const LocalizeResult& result) {
  const bool measured =
      (result.status == Status::kFound || result.status == Status::kPocketBlocked ||
       result.status == Status::kOutsideEnvelope) &&
      !result.pallets.empty() && result.pallets[0].refined;
  if (measured) return Add(result.pallets[0]);
  if (result.status == Status::kNoPallet) {
    const bool had = !entries_.empty();
    Reset();
    if (had) current_.event = "restarted: a frame without a pallet";
    current_.restarted = had;
    return current_;
  }
  // Nothing measured, or "cannot tell": the filter stands.
  current_.frame_used = current_.outlier = current_.restarted = false;
  current_.event.clear();
  return current_;
}

FilteredPose PoseFilter::Add(const PalletEstimate& estimate) {
  Entry entry;
  entry.pose = estimate.camera_from_pallet;
  entry.correlated = estimate.frame_correlated_covariance;
  entry.own = Regularised(estimate.covariance - estimate.frame_correlated_covariance);
  current_.restarted = false;
  if (entries_.empty()) {
    entries_.push_back(entry);
    Publish(true, "");
    return current_;
  }
  const double d2 = Distance(fused_, fused_own_, entry.pose, entry.own);
  if (d2 <= options_.outlier_gate_chi_square) {
    pending_.clear();
    entries_.push_back(entry);
    while (static_cast<int>(entries_.size()) > options_.max_frames) entries_.pop_front();
    Publish(true, "");
    return current_;
  }
  // An outlier: left out, unless it and the ones just before it agree on a new pose.
  if (!pending_.empty() && Distance(pending_.back().pose, pending_.back().own, entry.pose,
                                    entry.own) > options_.outlier_gate_chi_square) {
    pending_.clear();
  }
  pending_.push_back(entry);
  std::ostringstream event;
  event.precision(1);
  event.setf(std::ios::fixed);
  const double jump_mm = (entry.pose.translation() - fused_.translation()).norm() * 1000.0;
  if (static_cast<int>(pending_.size()) >= options_.frames_to_restart) {
    entries_ = pending_;
    pending_.clear();
    event << "restarted: the pose moved " << jump_mm << " mm from the filtered one";
    Publish(true, event.str());
    current_.restarted = true;
    return current_;
  }
  event << "outlier left out: " << jump_mm << " mm from the filtered pose (chi-square " << d2
        << ")";
  current_.frame_used = false;
  current_.outlier = true;
  current_.event = event.str();
  return current_;
}

void PoseFilter::Fuse(const std::deque<Entry>& entries, Pose* pose, Matrix6d* own) {
  Pose reference = entries.back().pose;
  Matrix6d information = Matrix6d::Zero();
  for (int iteration = 0; iteration < 3; ++iteration) {
    information.setZero();
    Vector6d weighted = Vector6d::Zero();
    for (const Entry& e : entries) {
      const Matrix6d w = e.own.inverse();
      information += w;
      weighted += w * Delta(reference, e.pose);
    }
    const Vector6d step = information.ldlt().solve(weighted);
    reference = Apply(reference, step);
    if (step.norm() < 1e-12) break;
  }
  *pose = reference;
  *own = Regularised(information.inverse());
}

double PoseFilter::Distance(const Pose& a, const Matrix6d& a_own, const Pose& b,
                            const Matrix6d& b_own) {
  const Vector6d d = Delta(a, b);
  return d.dot((a_own + b_own).ldlt().solve(d));
}

void PoseFilter::Publish(bool frame_used, const std::string& event) {
  Fuse(entries_, &fused_, &fused_own_);
  // How much of a frame's covariance averages out is measured on the frames themselves, axis by
  // axis. A frame's error is a part every frame of the still scene repeats (the face's texture,
  // the light and the view do not change while the truck stands) plus its own noise; the frames'
  // scatter about the fused pose estimates the noise's variance N, so of a frame's variance V
  // the fused pose keeps V - N (1 - 1/n). Never less than the declared split gives (the shared
  // part whole, the rest fused), nor than the scatter divided by the frames (frames noisier than
  // they declare).
  const int n = static_cast<int>(entries_.size());
  Matrix6d single = Matrix6d::Zero();
  Vector6d scatter = Vector6d::Zero();
  for (const Entry& e : entries_) {
    single += e.own + e.correlated;
    scatter += Delta(fused_, e.pose).cwiseAbs2();
  }
  single /= n;
  Matrix6d covariance = single;
  if (n >= kMinFramesForScatter) {
    scatter /= (n - 1);
    const Matrix6d declared = fused_own_ + entries_.back().correlated;
    for (int i = 0; i < 6; ++i) {
      const double kept = single(i, i) - scatter(i) * (1.0 - 1.0 / n);
      const double variance = std::max({kept, declared(i, i), scatter(i) / n});
      // The axis's correlations with the others scaled with its variance.
      const double scale = std::sqrt(variance / single(i, i));
      covariance.row(i) *= scale;
      covariance.col(i) *= scale;
    }
  }
  current_.valid = true;
  current_.camera_from_pallet = fused_;
  current_.angles = YawPitchRollFromRotation(fused_.linear());
  current_.covariance = covariance;
  current_.sigma_position_m = current_.covariance.diagonal().head<3>().cwiseSqrt();
  current_.sigma_yaw_deg = std::sqrt(current_.covariance(4, 4)) * 180.0 / M_PI;
  current_.frames_used = static_cast<int>(entries_.size());
  current_.frame_used = frame_used;
  current_.outlier = false;
  current_.event = event;
}

}  // namespace pallet
