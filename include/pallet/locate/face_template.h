#pragma once

// The locate pipeline's face-template stage: the window's pixels cast onto the face plane and
// matched with the EPAL model's face, for the coarse pose and the checks of a face (its pockets,
// blocks and boards where the model has them).
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "pallet/core/envelope.h"
#include "pallet/core/pose.h"
#include "pallet/core/rectified_camera.h"
#include "pallet/locate/face_plane.h"
#include "pallet/locate/photo_evidence.h"
#include "pallet/model/eur_pallet.h"
#include "pallet/stereo/point_cloud.h"

namespace pallet {

// The face template: the window's pixels are cast onto the face plane, and the plane's occupancy
// (on the plane, behind it, unknown) is correlated with the face of the EPAL model, so both
// pockets, the blocks between and beside them and the boards above and below must be where the
// model has them.
struct FaceTemplateOptions {
  double cell_mm = 5.0;
  // A point this far behind the face plane counts as seen through a void.
  double void_depth_mm = 30.0;
  // The template may be found this far beyond the envelope (so a pallet beyond it is reported,
  // not missed), within the window.
  double search_beyond_envelope_mm = 40.0;
  // Normalised correlation with the face's template (1 = every cell as the model has it).
  double min_match_score = 0.45;
  // Each solid part of the face must have at least this share of its cells on the plane...
  double min_part_fill = 0.5;
  // ... and where it does not, the part is missing (no_pallet) only when at least this share of
  // its shortfall was seen behind the plane; a part that was mostly not measured (hidden by
  // something in front of it, or too faint) cannot show that the pallet is not there, and the
  // frame is low_confidence ("cannot tell").
  double min_missing_seen_share = 0.5;
  // A plane the template turned down is matched with the other side's template too: where that
  // is a face (and scores higher), the pallet stands turned, and the frame is no_pallet for
  // this side, whatever the window check could measure around it.
  bool recognise_other_side = true;
  // ... and a pocket at most this share, or the face has no pocket there (a fake face).
  double max_pocket_fill = 0.35;
  // The pocket's core, inset from its edges, is what the fills and the probe look at.
  double pocket_inset_mm = 12.0;
  // Look for a second face of the same side elsewhere in the window (a window wider than the
  // envelope's, or pallets closer than a rack's bays): it is reported as pallets[1] with its
  // coarse pose, never fitted. Its template score and fills must pass the same limits.
  bool report_second_pallet = true;
  // How far from the expected face's centre, each way on the plane, the grid reaches to hold a
  // second face (the window's own edges permitting).
  double second_pallet_reach_mm = 2000.0;
  // Where the depth stage's cloud (and the block evidence) shows no face, the template is matched
  // once more with the photo-consistency of the two images through the face plane for the pixels
  // the depth stage left invalid: a textured pixel whose photo_window_px window agrees with the
  // right image at the plane's disparity (a ZNCC of at least photo_min_zncc, or within the
  // noise: the residual variance at most photo_max_residual_ratio times the pair's noise
  // variance, each window's variance at least photo_min_signal_ratio times its noise variance)
  // counts as on the plane; one that disagrees, or a flat one, as before (not on the plane). A
  // faint texture that the depth stage could not match uniquely still says which pixels lie on the
  // plane. The retry's face plane needs this share of the face's pixels (FacePlaneOptions'
  // min_face_share for the depth stage's own detection). The refinement measures on the depth
  // stage's pixels alone (edges whose solid side agreed through the plane only were tried: on
  // faint grain along the board they locked onto the grain, up to 9 mm off in y).
  bool photo_consistency_retry = true;
  double photo_min_face_share = 0.08;
  int photo_window_px = 9;
  double photo_min_zncc = 0.85;
  double photo_max_residual_ratio = 1.5;
  double photo_min_signal_ratio = 1.6;
  void Check() const;
};

namespace locate {

// What the template match found: the coarse pose and the checks behind it.
struct FaceMatch {
  bool matched = false;
  std::string why;  // when not matched
  Pose camera_from_pallet = Pose::Identity();
  double score = 0.0;  // normalised correlation with the template
  double solid_fill = 0.0;
  double block_fill = 0.0;  // the weakest block (pillar) part
  // Seen behind the plane: on that block, and over the solid parts (the rest of what is not on
  // the plane was not measured).
  double block_behind = 0.0, solid_behind = 0.0;
  std::array<double, 2> pocket_fill{0.0, 0.0};
  // The best placement lies at the edge of the search range (the face may be beyond it).
  bool at_search_edge = false;
  // A second face elsewhere in the window (FaceTemplateOptions::report_second_pallet) that
  // passes the same checks; its pose is the template's.
  bool second_found = false;
  Pose second_camera_from_pallet = Pose::Identity();
  double second_score = 0.0;
};

// Casts the window's pixels onto the plane and matches the face's template. The template's
// centre is searched over the envelope plus options.search_beyond_envelope_mm around the
// expected centre; a second face, anywhere else in the window that does not overlap the first.
// With `photo`, the pixels the cloud has no point for are judged by the images through the plane
// (FaceTemplateOptions::photo_*).
FaceMatch MatchFaceTemplate(const FaceTemplateOptions& options, const FacePlaneOptions& plane_o,
                            const EnvelopeOptions& envelope, const PalletFace& face,
                            const Camera& camera, const OrganizedCloud& cloud, const Plane& plane,
                            const Eigen::Vector3d& expected_center_m,
                            const PhotoEvidence* photo = nullptr);

}  // namespace locate
}  // namespace pallet
