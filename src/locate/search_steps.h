#pragma once

// The steps of one search of the localizer (Localizer::Search runs them in turn): the exposure
// check, the detection of a face and the verdict on it, the pose refinement, the pockets' voids,
// the estimate with its covariance, the pocket probe and the status of the pose against the
// envelope. Internal to the library.

#include <array>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "locate_internal.h"
#include "pallet/core/status.h"
#include "pallet/locate/localizer.h"
#include "pallet/stereo/stereo_matcher.h"

namespace pallet::locate {

inline const char* PocketName(int index) { return index == 0 ? "left" : "right"; }

// "1234.5 mm"
inline std::string Mm(double metres) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  s << metres * 1000.0 << " mm";
  return s.str();
}

// How the window is exposed: `problem` says why it is too dark or too bright to tell whether a
// pallet is there ("" when it is exposed well enough), `hint` what the camera should change.
struct ExposureCheck {
  std::string problem;
  CameraHint hint;
  double full_scale = 255.0;  // the input's largest grey level
};

// `window` is in the input's grey units, `depth` the input's depth; `roi` the window's place
// (exposure.cc).
ExposureCheck CheckExposure(const LocalizerOptions& o, const cv::Mat& window, int depth,
                            const cv::Rect& roi);

// What one search works on: the options, the face searched for, the depth stage's result and the
// timings of the result being built; the images through a plane (PhotoEvidence) are built when
// a step first asks for them.
class SearchFrame {
 public:
  SearchFrame(const LocalizerOptions& options, const Rectification& rectification, PalletSide side,
              const StereoResult& stereo, double full_scale, const EnvelopeOptions& envelope,
              const Eigen::Vector3d& expected, bool check_window, StageTimings* timings);

  const LocalizerOptions& options;
  const Rectification& rectification;
  PalletSide side;
  const EurPalletModel& model;  // the options' (SearchWindowOptions::Model)
  const PalletFace& face;
  const Camera camera;
  const StereoResult& stereo;
  const double scale;  // the factor that takes the input's grey levels to the 8-bit scale
  const EnvelopeOptions& envelope;  // the search window's
  const Eigen::Vector3d& expected;  // the expected face centre, camera frame
  // The first search (a frame without a face gets the retries and the window check); the wider
  // ones only look for a face that the depth stage measured.
  const bool check_window;
  double face_pixels = 0.0;  // the face's solid parts at the expected depth, in pixels
  StageTimings* timings;

  const PhotoEvidence& Photo();

 private:
  std::optional<PhotoEvidence> photo_;
};

// A face plane and the template's match on it.
struct Detection {
  bool has_plane = false;
  Plane plane;
  FaceMatch match;
  std::string why;  // when there is no plane
  // The template's occupancy counted windows that agree through the plane: on a texture along
  // the rows (grain, a board's edge seen inside a pocket) they agree at any disparity, so its
  // pockets' fills are no measure of what closes them.
  bool photo_occupancy = false;
  const OrganizedCloud* cloud = nullptr;  // the cloud the template was matched on
};

// Whether the match is a face: matched, scored, with pockets and its blocks on the plane.
bool IsFace(const FaceTemplateOptions& o, const Detection& d);

// The face plane and the template on the depth stage's cloud; where that finds no face (in the
// first search), again with the blocks the depth stage left invalid but that match confidently
// (their cloud in `*block_cloud`), then with the photo-consistency of the images through the
// plane, then from the face's edges (detection.cc).
Detection DetectFace(SearchFrame& f, OrganizedCloud* block_cloud);

// A search that ends before a pose: its status and message, and what the frame showed.
struct Verdict {
  bool decided = false;
  Status status = Status::kNoPallet;  // (read only when decided)
  std::string message;
  // The frame shows what stands where the face would be (the pallet's other side, a face whose
  // pockets are measured closed): its no_pallet does not rest on what was not measured.
  bool shown_not_there = false;
  bool other_side = false;  // the plane showed the pallet's other side
};

// The detection's verdict: no face, the other side, a face without pockets or blocks, or one
// whose parts were not measured; not decided when the face is there (detection.cc).
Verdict JudgeDetection(SearchFrame& f, const Detection& d);

// The template's pose refined with Ceres; where that fails or scores low, again from the pose
// the face's edges align to (estimate.cc).
Refinement RefineDetected(SearchFrame& f, const FaceMatch& match);

// The score of a refined face: the square root of its face term (the template's score, or
// `face_score` where that is higher) times 1.5 times the share of the refinement's edge
// candidates observed (at most 1; LocalizerOptions::score_edge_share_weight).
double FoundScore(const LocalizerOptions& o, const FaceMatch& match, const Refinement& r,
                  double face_score = -1.0);

// FoundScore, and where that is low, with the share of the face's edges present in the images at
// the refined pose (estimate.cc).
double ScoreEstimate(SearchFrame& f, const FaceMatch& match, const Refinement& refined);

// What each pocket's core showed (pocket_probe.cc): its void, closed at the face, or a verdict
// (both closed: no_pallet; one shown neither way: cannot tell).
struct PocketVoids {
  std::array<PocketVoid, 2> voids;
  std::array<bool, 2> closed_at_face{false, false};
  Verdict verdict;
};
PocketVoids ExamineVoids(SearchFrame& f, const Pose& pose);

// The pockets of `estimate` (centre, size, face fill, blocked share) from the voids and the
// probe behind the face; a sentence for each blocked one (pocket_probe.cc).
std::vector<std::string> ProbePockets(SearchFrame& f, const Detection& d, const PocketVoids& v,
                                      PalletEstimate* estimate);

// The coarse pose's covariance: position to a template cell, depth to half the on-plane band,
// angles to a cell over half the face (estimate.cc).
Eigen::Matrix<double, 6, 6> CoarseCovariance(const LocalizerOptions& o, const PalletFace& face);

// The 1-sigma, angles and offset from `expected` that follow from an estimate's pose and
// covariance.
void DeriveFromPose(const Eigen::Vector3d& expected, PalletEstimate* e);

// The estimate of the refined pose (or the template's) with the refinement's sigma floors, judged
// against `judged`.
PalletEstimate MakeEstimate(const LocalizerOptions& o, const PalletFace& face,
                            const FaceMatch& match, const Refinement& refined,
                            const Eigen::Vector3d& judged);

// The second face the template reported: its pose with the coarse covariance, and the sentence
// that names it.
PalletEstimate SecondPallet(const LocalizerOptions& o, PalletSide side, const FaceMatch& match,
                            const Eigen::Vector3d& judged, std::string* sentence);

// Why the estimate lies outside the envelope (by more than the tolerances); "" when it does not.
std::string OutsideEnvelope(const LocalizerOptions& o, const PalletEstimate& estimate);

// The status of a measured estimate (`outside`: OutsideEnvelope's sentence; `blocked`: the
// blocked pockets'): outside the envelope, a blocked pocket, the coarse pose only, too uncertain
// (score or 1-sigma), or found.
Verdict JudgeEstimate(const LocalizerOptions& o, PalletSide side, const PalletEstimate& estimate,
                      const Refinement& refined, const std::string& outside,
                      const std::vector<std::string>& blocked);

// Adds `covariance` to the estimate's and to its frame-correlated part, and derives again.
void AddSharedCovariance(const Eigen::Matrix<double, 6, 6>& covariance,
                         const Eigen::Vector3d& judged, PalletEstimate* estimate);

}  // namespace pallet::locate
