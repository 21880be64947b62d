// The rack's front beam against the renderer's ground truth (issue 18): a painted beam with
// some texture is found within millimetres, a beam the depth stage cannot measure or whose edge
// a pallet hides "cannot tell", bad input is bad_input.
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "pallet/rack/beam.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

namespace pallet {
namespace {

const std::string kScenes = std::string(PALLET_SOURCE_DIR) + "/scenes";

RenderedFrame Render(const std::string& text) {
  return RenderStereoFrame(ParseScene(text, "beam_test.yaml", kScenes), 21);
}

// An empty slot before a beam painted with some texture, turned and set off from the nominal.
const RenderedFrame& EmptySlot() {
  static const RenderedFrame frame = Render(
      "base: short_nominal.yaml\n"
      "pallet: {present: false}\n"
      "rack: {position_mm: [12, 9, 965], yaw_deg: 1.2, roll_deg: 0.3, beam_depth_mm: 45,\n"
      "       beam_material: {type: rack_paint, albedo: 0.4, texture_contrast: 0.1,\n"
      "                       feature_size_mm: 3}}\n");
  return frame;
}

// The true edge's point at camera x = 0.
// The empty slot under a lamp dimmed to 60 and little ambient light: too dark to tell.
const RenderedFrame& DarkSlot() {
  static const RenderedFrame frame = Render(
      "base: short_empty_slot.yaml\n"
      "lights: [{name: truck_lamp, position_mm: [250, -150, 0], intensity: 60}]\nambient: 2\n");
  return frame;
}

// An 8-bit image as a 12-bit sensor delivers it in 16-bit words (levels times 16), plus `offset`.
cv::Mat InTwelveBitWords(const cv::Mat& image, double offset = 0.0) {
  cv::Mat out;
  image.convertTo(out, CV_16U, 16.0, offset);
  return out;
}

Eigen::Vector3d TrueEdge(const RenderedFrame& f) {
  const Eigen::Vector3d axis = f.camera_from_beam.linear().col(0);
  const Eigen::Vector3d origin = f.camera_from_beam.translation();
  return origin + axis * (-origin.x() / axis.x());
}

BeamOptions OptionsFor(const RenderedFrame&) {
  BeamOptions options;
  options.expected_edge_m = Eigen::Vector3d(0.0, 0.072, 1.0);
  return options;
}

TEST(Beam, PaintedBeamOfAnEmptySlotIsFoundWithinMillimetres) {
  const RenderedFrame& f = EmptySlot();
  ASSERT_TRUE(f.rack_present);
  const BeamLocator locator(f.rig, OptionsFor(f));
  const BeamResult r = locator.Locate(f.left, f.right);
  ASSERT_EQ(r.status, Status::kFound) << r.message;
  const Eigen::Vector3d truth = TrueEdge(f);
  EXPECT_NEAR(r.edge_m.y(), truth.y(), 1.5e-3);
  EXPECT_NEAR(r.edge_m.z(), truth.z(), 2.0e-3);
  const double truth_yaw = YawPitchRollFromRotation(f.camera_from_beam.linear()).yaw_deg;
  EXPECT_NEAR(r.angles.yaw_deg, truth_yaw, 0.3);
  // The 1-sigma is there and small; the edge was seen across most of the window.
  EXPECT_GT(r.height_sigma_mm, 0.0);
  EXPECT_LT(r.height_sigma_mm, 2.0);
  EXPECT_GT(r.depth_sigma_mm, 0.0);
  EXPECT_GT(r.edge_columns, r.window_columns / 2);
  // The frame's axes: x along the beam, z into the rack, y down.
  EXPECT_GT(r.camera_from_beam.linear()(0, 0), 0.99);
  EXPECT_GT(r.camera_from_beam.linear()(2, 2), 0.99);
  EXPECT_GT(r.camera_from_beam.linear()(1, 1), 0.99);
}

TEST(Beam, TheBeamsDepthIsWhatMovesTheHeightWhereTheCameraLooksDown) {
  // Assuming the top 20 mm deeper than it is moves the edge down by about y * 20 mm / z (the
  // outline seen is the top's rear edge, at the same height as the front one).
  const RenderedFrame& f = EmptySlot();
  BeamOptions options = OptionsFor(f);
  const BeamResult nominal = BeamLocator(f.rig, options).Locate(f.left, f.right);
  options.beam_depth_mm += 20.0;
  const BeamResult deeper = BeamLocator(f.rig, options).Locate(f.left, f.right);
  ASSERT_EQ(nominal.status, Status::kFound) << nominal.message;
  ASSERT_EQ(deeper.status, Status::kFound) << deeper.message;
  const double expected_shift = nominal.edge_m.y() * 0.020 / nominal.edge_m.z();
  EXPECT_NEAR(deeper.edge_m.y() - nominal.edge_m.y(), expected_shift, 0.3 * expected_shift);
  EXPECT_NEAR(nominal.edge_m.z(), deeper.edge_m.z(), 1e-4);
}

// A top lit as dark as what lies behind the beam (the ceiling light dim, the truck's lamp on
// the face): the top's front edge is the only line. The face's texture starts at it, not the
// top's height in the image below it, so it is the front edge; taken for the rear edge, the
// edge would be put the beam's depth nearer, about 4.9 mm low here (92 mm below the camera, 1 m
// away, a 51 mm deep beam).
TEST(Beam, AnOutlineWithTheFaceRightBelowItIsTheFrontEdge) {
  const RenderedFrame f = Render(
      "base: short_nominal.yaml\n"
      "pallet: {present: false}\n"
      "rack: {position_mm: [0.4, 20, 956.5], yaw_deg: 1.72, roll_deg: 0.37, beam_depth_mm: 51,\n"
      "       beam_material: {type: rack_paint, albedo: 0.198, texture_contrast: 0.125,\n"
      "                       feature_size_mm: 3.72}}\n"
      "lights: [{name: truck_lamp, position_mm: [250, -150, 0], intensity: 2219},\n"
      "         {name: ceiling, position_mm: [0, -3000, 500], intensity: 6162}]\n");
  const Eigen::Vector3d truth = TrueEdge(f);
  const BeamResult r = BeamLocator(f.rig, OptionsFor(f)).Locate(f.left, f.right);
  ASSERT_EQ(r.status, Status::kFound) << r.message;
  EXPECT_TRUE(r.front_edge_seen);
  EXPECT_LE(r.face_start_px, 0.0);
  EXPECT_NEAR(r.edge_m.y(), truth.y(), 1.5e-3);
  EXPECT_LT(std::abs(r.edge_m.y() - truth.y()) * 1e3, 2.0 * r.height_sigma_mm);
  // Without the face's start the line is taken for the rear edge.
  BeamOptions without = OptionsFor(f);
  without.front_edge_max_face_start_px = -10.0;
  const BeamResult rear = BeamLocator(f.rig, without).Locate(f.left, f.right);
  ASSERT_EQ(rear.status, Status::kFound) << rear.message;
  EXPECT_FALSE(rear.front_edge_seen);
  EXPECT_GT(rear.edge_m.y() - truth.y(), 3.5e-3);
}

TEST(Beam, BeamWithoutTextureCannotTellRatherThanNoRack) {
  const RenderedFrame f = Render(
      "base: short_nominal.yaml\n"
      "pallet: {present: false}\n"
      "rack: {beam_material: {type: rack_paint, albedo: 0.4, texture_contrast: 0.0}}\n");
  const BeamResult r = BeamLocator(f.rig, OptionsFor(f)).Locate(f.left, f.right);
  EXPECT_EQ(r.status, Status::kLowConfidence) << r.message;
  EXPECT_NE(r.message.find("cannot tell"), std::string::npos) << r.message;
}

TEST(Beam, EdgeHiddenByAPalletOnTheBeamCannotTell) {
  const RenderedFrame f = Render("base: short_nominal.yaml\n");
  ASSERT_TRUE(f.pallet_present);
  const BeamResult r = BeamLocator(f.rig, OptionsFor(f)).Locate(f.left, f.right);
  EXPECT_EQ(r.status, Status::kLowConfidence) << r.message;
  EXPECT_NE(r.message.find("cannot tell"), std::string::npos) << r.message;
}

TEST(Beam, APalletStandingOnTheLongSidesBeamIsNotTakenForIt) {
  // Frame 209 of tests/bench/volume_table (--seed 2): a pallet, long side first, standing on the
  // beam. The locator took the pallet's face and the beam's below it for one face, pitched 42.7
  // deg, and reported "found" with the edge at 1345 mm depth and 58 mm below the camera (the
  // truth 1405 and 82). A face pitched so far from the vertical is not the beam's.
  const RenderedFrame f = RenderStereoFrame(
      ParseScene(
          "base: long_nominal.yaml\ntexture_seed: 7209\n"
          "rack: {position_mm: [2.289, 9.796, 1355.442], yaw_deg: 1.1830, roll_deg: 0.1472, back: "
          "wall, back_distance_mm: 1565.7, wall_material: {type: concrete, albedo: 0.369, "
          "texture_contrast: 0.159, feature_size_mm: 18.08}, beam_material: {type: rack_paint, "
          "albedo: 0.544, texture_contrast: 0.066}}\n"
          "lights: [{name: truck_lamp, position_mm: [250, -150, 0], intensity: 2960.3}, {name: "
          "ceiling, position_mm: [0, -3000, 900], intensity: 38522.7}]\n"
          "pallet: {present: true, side: long, position_mm: [2.289, 9.796, 1355.442], yaw_deg: "
          "1.1830, roll_deg: 0.1472, material: wood_dirty}\n",
          "beam_test.yaml", kScenes),
      2 * 1000 + 209);
  ASSERT_TRUE(f.pallet_present);
  BeamOptions options;
  options.expected_edge_m = NominalBeamEdgeM(PalletSide::kLong);
  const BeamResult r = BeamLocator(f.rig, options).Locate(f.left, f.right);
  EXPECT_EQ(r.status, Status::kLowConfidence) << r.message;
  EXPECT_NE(r.message.find("cannot tell"), std::string::npos) << r.message;
}

TEST(Beam, ABoardGrainedAlongItsLengthOnTheBeamHidesItsEdge) {
  // Frame 1 of a beam group of long_nominal pallets standing in the slot (appearance drawn at
  // random): the bottom board, 50 mm nearer than the beam's face and grained along its length,
  // gives the depth stage no pixel above the edge, and its lower edge was taken for the beam's:
  // found, 7.8 mm low, with a 1-sigma of 0.5 mm. Both images show the board nearer.
  Scene scene = ParseScene(
      "base: long_nominal.yaml\n"
      "appearance: {random: true, rack_random: true}\n"
      "texture_seed: 718932562\n",
      "beam_test.yaml", kScenes);
  MoveRack({-6.621, -8.404, 7.082}, -0.4347, -0.2659, &scene);
  const RenderedFrame f = RenderStereoFrame(scene, 1466025866);
  ASSERT_TRUE(f.pallet_present);
  BeamOptions options;
  options.expected_edge_m = NominalBeamEdgeM(PalletSide::kLong);
  const BeamResult r = BeamLocator(f.rig, options).Locate(f.left, f.right);
  EXPECT_EQ(r.status, Status::kLowConfidence) << r.message;
  EXPECT_NE(r.message.find("something nearer"), std::string::npos) << r.message;
  // Without the images' test the board's edge passes for the beam's, millimetres low.
  options.hidden_min_zncc = 0.99;
  const BeamResult without = BeamLocator(f.rig, options).Locate(f.left, f.right);
  ASSERT_EQ(without.status, Status::kFound) << without.message;
  EXPECT_GT(without.edge_m.y() - TrueEdge(f).y(), 5e-3);
}

TEST(Beam, AFitThatRunsOffBeyondTheTurnsLookedForCannotTell) {
  // Frame 1 of scenes/suites/rack.yaml's short_beam group (its texture seed and placement): a
  // beam of faint paint (contrast 0.036) under a dimmed lamp, whose face fit ran off to a yaw of
  // 5.0 deg (the truth 0.34), 38 mm deep of the edge, with a 1-sigma of 0.07 deg.
  const RenderedFrame f = RenderStereoFrame(
      ParseScene("base: short_empty_slot.yaml\ntexture_seed: 262874187\n"
                 "appearance: {rack_random: true}\n"
                 "rack: {position_mm: [-24.8316, 17.3195, 959.5281], yaw_deg: 0.33998,\n"
                 "       roll_deg: 0.10279}\n",
                 "beam_test.yaml", kScenes),
      1677259099);
  const BeamResult r = BeamLocator(f.rig, OptionsFor(f)).Locate(f.left, f.right);
  if (r.status == Status::kFound) {
    // Found only where it is right.
    EXPECT_LT((r.edge_m - TrueEdge(f)).norm() * 1000.0, 5.0) << r.message;
    EXPECT_LT(std::abs(r.angles.yaw_deg - 0.34), 0.5) << r.message;
  } else {
    EXPECT_EQ(r.status, Status::kLowConfidence) << r.message;
    EXPECT_NE(r.message.find("cannot tell"), std::string::npos) << r.message;
  }
}

TEST(Beam, ADarkSlotCannotTellRatherThanBadInput) {
  // A faint lamp alone: the depth stage's window has no texture it can work on.
  const RenderedFrame& f = DarkSlot();
  const BeamResult r = BeamLocator(f.rig, OptionsFor(f)).Locate(f.left, f.right);
  EXPECT_EQ(r.status, Status::kLowConfidence) << r.message;
  EXPECT_NE(r.message.find("cannot tell whether a beam is there"), std::string::npos) << r.message;
}

TEST(Beam, ADarkSlotIn16BitWordsAsksForMoreLight) {
  // The dark slot as a 12-bit sensor delivers it in 16-bit words (levels times 16): the hint's
  // figures are on the sensor's full scale, so it says dim and asks for more exposure (read on
  // the window's own brightest level, the window's mean grey came out at 30 or more).
  const RenderedFrame& f = DarkSlot();
  const BeamResult r =
      BeamLocator(f.rig, OptionsFor(f)).Locate(InTwelveBitWords(f.left), InTwelveBitWords(f.right));
  ASSERT_EQ(r.status, Status::kLowConfidence) << r.message;
  ASSERT_TRUE(r.camera_hint.present) << r.message;
  EXPECT_GT(r.camera_hint.exposure_factor, 2.0) << r.message;
  EXPECT_EQ(r.camera_hint.saturated_share, 0.0);
  EXPECT_LT(r.camera_hint.mean_grey, 30.0);
  EXPECT_NE(r.message.find("dim"), std::string::npos) << r.message;
}

// A bay as wide as the short side's face and 273 mm (frame 2 of rack_accuracy_table --seed 3
// --bay-clearance-mm 100,300 --lights): the uprights in view, neighbours in the next bays.
std::string NarrowBay(double hole_pitch_mm) {
  char text[1024];
  std::snprintf(
      text, sizeof(text),
      "base: short_nominal.yaml\npallet: {present: false}\n"
      "rack: {position_mm: [28.251, 5.527, 959.072], yaw_deg: 0.5807, roll_deg: -0.1057,\n"
      "       beam_depth_mm: 55.7, beam_material: {type: rack_paint, albedo: 0.4,\n"
      "       texture_contrast: 0.142, feature_size_mm: 4.25}, bay_width_mm: 1072.7,\n"
      "       upright_width_mm: 83.9, upright_material: {type: rack_paint, albedo: 0.557,\n"
      "       texture_contrast: 0.085, feature_size_mm: 1.95, hole_pitch_mm: %.1f,\n"
      "       hole_width_mm: 11.0, hole_height_mm: 29.2, hole_inset_mm: 13.2}}\n"
      "neighbours: {offsets_mm: [-1156.6, 1156.6]}\n"
      "lights: [{name: truck_lamp, position_mm: [250, -150, 0], intensity: 4835.4},\n"
      "         {name: ceiling, position_mm: [0, -3000, 500], intensity: 11277.7}]\n",
      hole_pitch_mm);
  return text;
}

TEST(Beam, TheUprightsBesideTheSlotAndTheFreeWidthBetweenThem) {
  // Each upright's inner edge (its front face's corner beside its column of slots) along the
  // beam against the truth (the bay's sides at -+ bay / 2 in the rack's frame), within 3 mm and
  // 3 sigma; the free width within 4 mm.
  const RenderedFrame f = Render(NarrowBay(50.0));
  const BeamOptions o = OptionsFor(f);
  const BeamResult r = BeamLocator(f.rig, o).Locate(f.left, f.right);
  ASSERT_EQ(r.status, Status::kFound) << r.message;
  // The found frame's x is measured from the expected edge's x along the beam.
  const Pose& beam = f.camera_from_beam;
  const double t = (o.expected_edge_m.x() - beam.translation().x()) / beam.linear()(0, 0);
  for (int s = 0; s < 2; ++s) {
    const UprightEdge& u = r.uprights[s];
    ASSERT_TRUE(u.found) << s << ": " << u.message;
    const double truth = (s == 0 ? -0.5 : 0.5) * f.bay_width_m - t;
    EXPECT_NEAR(u.x_m, truth, 0.003) << s;
    EXPECT_GT(u.x_sigma_mm, 0.0);
    EXPECT_LT(std::abs(u.x_m - truth) * 1000.0, 3.0 * u.x_sigma_mm) << s;
    EXPECT_EQ(u.line_px.size(), 2u);
  }
  EXPECT_NEAR(r.free_width_m, f.bay_width_m, 0.004);
  EXPECT_GT(r.free_width_sigma_mm, 0.0);
}

TEST(Beam, UprightsWithoutSlotsOrOutOfViewAreNotFoundNeverGuessed) {
  // The same bay with plain uprights: their faces carry nothing to match, so neither is found
  // and no free width is given (the beam still is).
  const RenderedFrame plain = Render(NarrowBay(0.0));
  const BeamResult r = BeamLocator(plain.rig, OptionsFor(plain)).Locate(plain.left, plain.right);
  ASSERT_EQ(r.status, Status::kFound) << r.message;
  for (const UprightEdge& u : r.uprights) {
    EXPECT_FALSE(u.found) << u.x_m;
    EXPECT_FALSE(u.message.empty());
  }
  EXPECT_TRUE(std::isnan(r.free_width_m));
  // A wide bay: its uprights out of view, the neighbours' pallets standing on the same beam
  // (their faces at an upright's depth) and the rear uprights' slots in view: none is an
  // upright's.
  const RenderedFrame& wide = EmptySlot();
  const BeamResult w = BeamLocator(wide.rig, OptionsFor(wide)).Locate(wide.left, wide.right);
  ASSERT_EQ(w.status, Status::kFound) << w.message;
  for (const UprightEdge& u : w.uprights) EXPECT_FALSE(u.found) << u.x_m;
  // Off: not looked for.
  BeamOptions off = OptionsFor(plain);
  off.find_uprights = false;
  const BeamResult n = BeamLocator(plain.rig, off).Locate(plain.left, plain.right);
  for (const UprightEdge& u : n.uprights) EXPECT_FALSE(u.found);
}

TEST(Beam, TheDeclaredFullScaleOfA12BitSensorGivesThe8BitFramesHint) {
  // The same dark slot: its brightest level times 16 is below 2047, so the inferred full scale
  // is an 11-bit sensor's or less and the hint asks for too little light; with the sensor's 4095
  // declared (stereo.input_full_scale_grey), the hint is the 8-bit frame's.
  const RenderedFrame& f = DarkSlot();
  const cv::Mat left = InTwelveBitWords(f.left), right = InTwelveBitWords(f.right);
  BeamOptions o = OptionsFor(f);
  const BeamResult eight = BeamLocator(f.rig, o).Locate(f.left, f.right);
  const BeamResult inferred = BeamLocator(f.rig, o).Locate(left, right);
  o.stereo.input_full_scale_grey = 4095;
  const BeamResult declared = BeamLocator(f.rig, o).Locate(left, right);
  ASSERT_TRUE(eight.camera_hint.present) << eight.message;
  ASSERT_TRUE(declared.camera_hint.present) << declared.message;
  EXPECT_NEAR(declared.camera_hint.mean_grey, eight.camera_hint.mean_grey,
              0.02 * eight.camera_hint.mean_grey);
  EXPECT_NEAR(declared.camera_hint.exposure_factor, eight.camera_hint.exposure_factor,
              0.02 * eight.camera_hint.exposure_factor);
  ASSERT_TRUE(inferred.camera_hint.present) << inferred.message;
  EXPECT_GT(inferred.camera_hint.mean_grey, 1.5 * eight.camera_hint.mean_grey);
  EXPECT_LT(inferred.camera_hint.exposure_factor, eight.camera_hint.exposure_factor);
  // A level above the declared full scale is bad input, naming the option (the dark frame's
  // levels plus an offset past 4095: a sensor that fills the 16-bit word).
  const BeamResult above = BeamLocator(f.rig, o).Locate(InTwelveBitWords(f.left, 5000.0),
                                                        InTwelveBitWords(f.right, 5000.0));
  EXPECT_EQ(above.status, Status::kBadInput) << above.message;
  EXPECT_NE(above.message.find("input_full_scale_grey"), std::string::npos) << above.message;
}

TEST(Beam, ADimSlotSaysHowToExposeItAndTheFrameTakenSoFindsTheBeam) {
  // The empty slot under its lamps dimmed to a twentieth: the beam cannot be told; the result
  // says what the camera should do, and the frame taken with that exposure finds the beam.
  Scene scene = ParseScene(
      "base: short_empty_slot.yaml\n"
      "lights: [{name: truck_lamp, position_mm: [250, -150, 0], intensity: 125},\n"
      "         {name: ceiling, position_mm: [0, -3000, 500], intensity: 700}]\n",
      "beam_test.yaml", kScenes);
  const RenderedFrame dim = RenderStereoFrame(scene, 21);
  const BeamResult r = BeamLocator(dim.rig, OptionsFor(dim)).Locate(dim.left, dim.right);
  ASSERT_EQ(r.status, Status::kLowConfidence) << r.message;
  ASSERT_TRUE(r.camera_hint.present) << r.message;
  EXPECT_GT(r.camera_hint.exposure_factor, 2.0);
  EXPECT_EQ(r.camera_hint.exposure_region_px, r.window.roi_px);
  EXPECT_NE(r.message.find("set the exposure"), std::string::npos) << r.message;
  scene.sensor.exposure_ms *= r.camera_hint.exposure_factor;
  const RenderedFrame exposed = RenderStereoFrame(scene, 21);
  const BeamResult again =
      BeamLocator(exposed.rig, OptionsFor(exposed)).Locate(exposed.left, exposed.right);
  ASSERT_EQ(again.status, Status::kFound) << again.message;
  EXPECT_FALSE(again.camera_hint.present);
  const Eigen::Vector3d truth = exposed.camera_from_beam.translation();
  EXPECT_NEAR(again.edge_m.y(), truth.y(), 0.005);
}

TEST(Beam, BadInputIsBadInput) {
  const RenderedFrame& f = EmptySlot();
  const BeamLocator locator(f.rig, OptionsFor(f));
  cv::Mat small;
  cv::resize(f.left, small, cv::Size(f.left.cols / 2, f.left.rows / 2));
  EXPECT_EQ(locator.Locate(small, f.right).status, Status::kBadInput);
  EXPECT_EQ(locator.Locate(cv::Mat(), cv::Mat()).status, Status::kBadInput);
  // An edge expected behind the camera, or so far aside that the window leaves the image.
  EXPECT_EQ(locator.Locate(f.left, f.right, Eigen::Vector3d(0, 0.07, -1.0)).status,
            Status::kBadInput);
  EXPECT_EQ(locator.Locate(f.left, f.right, Eigen::Vector3d(5.0, 0.07, 1.0)).status,
            Status::kBadInput);
  const double nan = std::nan("");
  EXPECT_EQ(locator.Locate(f.left, f.right, Eigen::Vector3d(nan, 0.07, 1.0)).status,
            Status::kBadInput);
}

TEST(Beam, OptionsCheckRejectsWhatCannotWork) {
  auto rejects = [](auto change) {
    BeamOptions o;
    change(&o);
    EXPECT_THROW(o.Check(), std::invalid_argument);
  };
  rejects([](BeamOptions* o) { o->expected_edge_m.z() = 0.05; });
  rejects([](BeamOptions* o) { o->search_depth_mm = 0; });
  rejects([](BeamOptions* o) { o->face_band_mm = -1; });
  rejects([](BeamOptions* o) { o->plane_inlier_px = 0; });
  rejects([](BeamOptions* o) { o->min_band_zncc = 1.5; });
  rejects([](BeamOptions* o) { o->edge_search_px = 0; });
  rejects([](BeamOptions* o) { o->beam_depth_mm = -5; });
  rejects([](BeamOptions* o) { o->max_face_tilt_deg = 90; });
  rejects([](BeamOptions* o) { o->tile_px = 0; });
  rejects([](BeamOptions* o) { o->plane_sigma_scale = 0.5; });
  rejects([](BeamOptions* o) { o->plane_sigma_scale = std::nan(""); });
  rejects([](BeamOptions* o) { o->hidden_max_nearer_mm = o->hidden_min_nearer_mm; });
  rejects([](BeamOptions* o) { o->hidden_min_zncc = 0; });
  BeamOptions fine;
  EXPECT_NO_THROW(fine.Check());
}

}  // namespace
}  // namespace pallet
