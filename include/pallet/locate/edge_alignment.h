#pragma once

// The locate pipeline's edge alignment: the pose moved to where the model's edges are strongest
// in both images (before the refinement where the template's pose is too coarse), and the
// detection of a face from its edges alone.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pallet/core/envelope.h"
#include "pallet/core/pose.h"
#include "pallet/core/rectified_camera.h"
#include "pallet/locate/face_template.h"
#include "pallet/locate/photo_evidence.h"
#include "pallet/locate/pocket_probe.h"
#include "pallet/model/eur_pallet.h"

namespace pallet {

// The edge alignment, between the template and the refinement when the refinement from the
// template's pose fails or scores below LocalizerOptions::min_found_score: the template's pose
// (5 mm cells, on a face the depth stage measured only in part) can be off by more than the
// refinement's edge search. The pose is shifted by up to +-search_mm along each camera axis to
// where the model's solid/void boundaries, sampled every spacing_mm, add up to the strongest
// steps in the left and right images (each stretch of polarity_segment_mm with its own sign in
// each image; profiles across each edge in step_px steps, averaged over 2 * half_length_px + 1
// pixels along it; depth in depth_step_mm steps), and the refinement runs again from there
// (from the template's pose itself where the shifted one lacks a pocket edge and the template's
// has them all: a strong shadow line beside one long edge can outweigh the others). Its result
// is kept when it scores better.
//
// The same search is the last detection attempt (detect_from_edges) where the depth stage's
// cloud, the block evidence and the photo-consistency retry found no face: over the template's
// whole search range and the envelope's yaw (first in steps coarse_factor times larger on
// smoothed profiles, the yaw in coarse_yaw_step_deg steps, then in yaw_step_deg steps: a yaw of
// 0.5 deg moves the long side's ends by about 2.4 px in the image, so the yaw's fine step is
// about the lateral one's at the ends). A face needs every pocket edge and min_edge_share of all
// the face's edges present (a mean step of min_edge_sigmas of its noise above what the noise
// alone gives), and its solid
// parts on the plane: at most max_solid_disagree_share of their textured windows (every
// photo_sample_px pixels; textured at photo_min_signal_ratio times the noise's variance, more
// than the template's photo test needs: a faint window agrees within the noise with any plane)
// off it, where at least min_textured_windows are textured (a handful on a faint face, a glint
// or a stamp, says nothing of the face's plane). Its pockets' voids are then examined as for every
// detection (PocketProbeOptions::min_void_share).
struct EdgeAlignmentOptions {
  bool enabled = true;
  double search_mm = 20.0;
  double spacing_mm = 5.0;
  double step_px = 0.5;
  int half_length_px = 3;
  double depth_step_mm = 1.0;
  bool detect_from_edges = true;
  double yaw_step_deg = 0.1;
  double coarse_yaw_step_deg = 0.5;
  double coarse_factor = 4.0;
  double min_edge_sigmas = 4.0;
  // Each stretch of this length along an edge has a polarity of its own (which side is darker)
  // in each image: what a pocket shows behind the face changes along its edge (the pallet's
  // shadow, a lit wall beyond) and between the two images (parallax), and so does what lies
  // beyond the outline.
  double polarity_segment_mm = 25.0;
  double min_edge_share = 0.6;
  // Where the depth stage found the face (the alignment before the refinement, and the edges
  // that stand for a faint face's score), up to this many of the pockets' side edges may lack
  // their step: seen obliquely, a block's own side face beside its front can be lit as brightly
  // (another renderer's long side). A pose shifted by a board's height or a block's width misses
  // top or bottom edges or more side edges. The detection from edges alone needs them all.
  int max_missing_pocket_side_edges = 1;
  double max_solid_disagree_share = 0.5;
  int min_textured_windows = 20;
  int photo_sample_px = 4;
  double photo_min_signal_ratio = 4.0;
  void Check() const;  // throws std::invalid_argument
};

namespace locate {

// The edge alignment (EdgeAlignmentOptions): the pose `start` shifted by shift_m (camera frame)
// and turned by yaw_rad about the pallet's vertical to where the model's edges are strongest in
// both images, searched over `range` (+-, from `start`; a yaw range of 0 keeps the yaw and
// searches in the fine steps alone). ok is false when too few of the edges' samples lie within
// the rows read. An edge is present when its mean step in each image (each stretch of
// polarity_segment_mm with its own polarity in each image) is at least min_edge_sigmas of the
// noise of that mean above what the noise alone gives.
struct AlignmentRange {
  double lateral_m = 0.0, vertical_m = 0.0, depth_m = 0.0, yaw_rad = 0.0;
};
struct EdgeAlignment {
  bool ok = false;
  Pose camera_from_pallet = Pose::Identity();
  Eigen::Vector3d shift_m = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;
  bool at_search_edge = false;
  int samples = 0;
  int edges_seen = 0, edges_present = 0;
  int pocket_edges_seen = 0, pocket_edges_present = 0;
  int pocket_side_edges_missing = 0;  // of the pocket edges not present, those vertical on the face
};

// Whether an alignment shows the pockets: every pocket edge present, but for up to
// max_missing_side_edges of their side edges; and the face: also min_edge_share of all its edges.
bool ShowsPocketEdges(const EdgeAlignment& alignment, int max_missing_side_edges);
bool ShowsFaceEdges(const EdgeAlignmentOptions& options, const EdgeAlignment& alignment,
                    int max_missing_side_edges);

EdgeAlignment AlignFaceEdges(const EdgeAlignmentOptions& options, const PalletFace& face,
                             const Camera& camera, const PhotoEvidence& images, const Pose& start,
                             const AlignmentRange& range);

// The detection from the face's edges, for a face the depth stage did not measure: the alignment
// over the whole search range of the template (the envelope plus search_beyond_envelope_mm, the
// pallet's yaw) from the expected face centre, facing the camera; a face when every pocket edge
// and min_edge_share of all edges are present, each pocket shows a void through the images
// (min_void_share of its textured windows off the face plane, at most max_pocket_agree_share on
// it), and the solid parts do not lie off it (at most max_solid_disagree_share). The FaceMatch's
// score is the share of edges present, its fills the images' agreement with the plane.
FaceMatch MatchFaceEdges(const EdgeAlignmentOptions& options,
                         const FaceTemplateOptions& face_template,
                         const PocketProbeOptions& pocket_probe, const EnvelopeOptions& envelope,
                         const PalletFace& face, const Camera& camera, const PhotoEvidence& images,
                         const Eigen::Vector3d& expected_center_m, EdgeAlignment* alignment);

}  // namespace locate
}  // namespace pallet
