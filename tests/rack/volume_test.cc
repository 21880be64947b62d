// The free-volume check against the renderer's ground truth (issue 18): what stands in the slot
// (a box, a pallet, a 50 mm cube on the beam) makes it occupied, found where it truly is; a
// volume whose lines of sight reach a textured wall is free; a slot whose back cannot be measured
// is cannot_tell, never free; bad input is bad_input.
#include <algorithm>
#include <string>

#include <gtest/gtest.h>

#include "pallet/rack/volume.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

namespace pallet {
namespace {

const std::string kScenes = std::string(PALLET_SOURCE_DIR) + "/scenes";

RenderedFrame Render(const std::string& text) {
  return RenderStereoFrame(ParseScene(text, "volume_test.yaml", kScenes), 31);
}

// The short side's slot: the beam's edge 1 m ahead, a pallet's volume on it.
const Eigen::Vector3d kExpectedEdge(0.0, 0.072, 1.0);
const Eigen::Vector3d kPalletVolume(0.88, 0.4, 1.2);

// A box of air in front of the empty slot's wall (2.6 m away), 500 x 250 x 600 mm, its centre
// 1.5 m ahead and 150 mm above the camera's axis.
VolumeBox BoxOfAir() {
  VolumeBox box;
  box.camera_from_volume = Pose(Eigen::Translation3d(0.0, -0.15, 1.5));
  box.size_m = Eigen::Vector3d(0.5, 0.25, 0.6);
  return box;
}

// A frame of scenes/suites/rack.yaml's long-side volume groups: the scene with the suite's
// rack look (`appearance`: the occupied groups'; the empty ones' draw no other wall), its
// texture seed, the rack moved as the suite jittered it, the exposure times `exposure_factor` (a
// frame taken at a camera hint), rendered with its noise seed.
RenderedFrame LongSuiteFrame(const std::string& boxes, uint32_t texture_seed,
                             const Eigen::Vector3d& offset_mm, double yaw_deg, double roll_deg,
                             uint32_t noise_seed, double exposure_factor = 1.0,
                             const std::string& appearance = "{rack_random: true}") {
  Scene scene = ParseScene(
      "base: long_empty_slot.yaml\nappearance: " + appearance + "\nboxes: [" + boxes + "]\n",
      "volume_test.yaml", kScenes);
  scene.texture_seed = texture_seed;
  MoveRack(offset_mm, yaw_deg, roll_deg, &scene);
  scene.sensor.exposure_ms *= exposure_factor;
  return RenderStereoFrame(scene, noise_seed);
}

// The true beam edge's point at camera x = 0.
Eigen::Vector3d TrueEdge(const RenderedFrame& f) {
  const Eigen::Vector3d axis = f.camera_from_beam.linear().col(0);
  const Eigen::Vector3d origin = f.camera_from_beam.translation();
  return origin + axis * (-origin.x() / axis.x());
}

// The suite's long-side volume and where it expects the beam's edge.
const Eigen::Vector3d kLongVolume(1.24, 0.4, 0.8);
const Eigen::Vector3d kLongExpectedEdge(0.0, 0.072, 1.4);

TEST(Volume, BoxInTheSlotIsOccupiedWhereItStands) {
  // A 300 mm cardboard box on the beams, 200 mm left of the slot's centre, 400 mm in.
  const RenderedFrame f = Render(
      "base: short_empty_slot.yaml\n"
      "boxes: [{name: box, frame: rack, position_mm: [-200, -78, 400], size_mm: [300, 300, 300],\n"
      "         material: cardboard}]\n");
  const VolumeChecker checker(f.rig);
  const VolumeResult r = checker.CheckOnBeam(f.left, f.right, kPalletVolume, kExpectedEdge);
  ASSERT_EQ(r.status, VolumeStatus::kOccupied) << r.message;
  ASSERT_FALSE(r.objects.empty());
  const VolumeObject& box = r.objects.front();
  // Its measured front face: 300 mm wide, centred 200 mm left, 250 mm behind the face plane.
  const Eigen::Vector3d front = f.camera_from_beam * Eigen::Vector3d(-0.2, -0.15, 0.2);
  EXPECT_NEAR(box.center_m.x(), front.x(), 0.03);
  EXPECT_NEAR(box.center_m.z(), front.z(), 0.1);  // the side face seen too
  // Its width as measured: not less, and more where the depth stage gives the box's disparity
  // to the strip of wall beside it that only the left camera sees (379 mm on this frame).
  EXPECT_GT(box.size_mm.x(), 280.0);
  EXPECT_LT(box.size_mm.x(), 400.0);
  EXPECT_EQ(box.kind, "an object");
}

TEST(Volume, PalletInTheSlotIsOccupiedNeverFree) {
  const RenderedFrame f = Render("base: short_nominal.yaml\n");
  const VolumeChecker checker(f.rig);
  const VolumeResult r = checker.CheckOnBeam(f.left, f.right, kPalletVolume, kExpectedEdge);
  ASSERT_EQ(r.status, VolumeStatus::kOccupied) << r.message;
  // As wide as the pallet's face (800 mm, what the volume's 880 holds of it).
  EXPECT_GT(r.objects.front().size_mm.x(), 700.0);
}

TEST(Volume, SmallCubeOnTheBeamIsOccupied) {
  // A 50 mm cube on the front beam's top, the smallest object the check must not miss.
  const RenderedFrame f = Render(
      "base: short_empty_slot.yaml\n"
      "boxes: [{name: cube, frame: rack, position_mm: [150, 47, 75], size_mm: [50, 50, 50],\n"
      "         material: cardboard}]\n");
  const VolumeChecker checker(f.rig);
  const VolumeResult r = checker.CheckOnBeam(f.left, f.right, kPalletVolume, kExpectedEdge);
  ASSERT_EQ(r.status, VolumeStatus::kOccupied) << r.message;
  // Where it stands, about as wide as it is (its points scatter in depth, not across).
  EXPECT_NEAR(r.objects.front().center_m.x(), 0.15, 0.02);
  EXPECT_LT(r.objects.front().size_mm.x(), 100.0);
}

TEST(Volume, VolumeBeforeATexturedWallIsFree) {
  // A box of air in front of the empty slot's concrete wall: every line of sight reaches it.
  const RenderedFrame f = Render("base: short_empty_slot.yaml\n");
  const VolumeChecker checker(f.rig);
  const VolumeBox box = BoxOfAir();
  const VolumeResult r = checker.Check(f.left, f.right, box);
  EXPECT_EQ(r.status, VolumeStatus::kFree) << r.message;
  EXPECT_GT(r.seen_share, 0.95);
  EXPECT_TRUE(r.objects.empty());
  EXPECT_DOUBLE_EQ(r.in_view_share, 1.0);
}

TEST(Volume, TheSecondLookSeesADimWallBehindTheBoxButNotAFaintBoxInIt) {
  // The empty slot under a lamp and a ceiling light dimmed to 0.35 and 0.24 times (as frame 5 of
  // scenes/suites/rack.yaml's short_volume_empty drew them): the depth stage leaves much of the
  // concrete wall 2.6 m away unmeasured; the second look (behind_test) finds it behind the box.
  const std::string dim =
      "base: short_empty_slot.yaml\n"
      "rack: {wall_material: {type: concrete, albedo: 0.46, texture_contrast: 0.3, "
      "feature_size_mm: 28}}\n"
      "lights: [{name: truck_lamp, position_mm: [250, -150, 0], intensity: 875},\n"
      "         {name: ceiling, position_mm: [0, -3000, 500], intensity: 4800}]\n";
  const VolumeBox box = BoxOfAir();
  VolumeOptions with, without;
  with.behind_test = true;
  without.behind_test = false;
  const RenderedFrame f = Render(dim);
  const VolumeResult first = VolumeChecker(f.rig, without).Check(f.left, f.right, box);
  const VolumeResult second = VolumeChecker(f.rig, with).Check(f.left, f.right, box);
  EXPECT_TRUE(second.objects.empty()) << second.message;
  EXPECT_GT(second.seen_share, first.seen_share + 0.05)
      << first.seen_share << " -> " << second.seen_share;
  // A box of faint texture (contrast 0.01) in the box of air, before the same wall: the second
  // look must not see through it.
  const RenderedFrame faint = Render(
      dim +
      "boxes: [{name: faint, frame: camera, position_mm: [0, -150, 1500], size_mm: [160, 160, "
      "160], material: {type: cardboard, albedo: 0.5, texture_contrast: 0.01}}]\n");
  const VolumeResult r = VolumeChecker(faint.rig, with).Check(faint.left, faint.right, box);
  EXPECT_NE(r.status, VolumeStatus::kFree) << r.message;
}

TEST(Volume, TheStripOnlyTheLeftCameraSeesIsSeenThroughButNotAnObjectInIt) {
  // A textured post just right of a box of air, before a textured wall 2.6 m away (the lamp on
  // the left: the post's shadow falls right of it): the strip of wall left of the post that the
  // left camera sees and the right one cannot (the post hides it, 34 px wide) runs through the
  // box's image and has no match. Without the occlusion test (and without the rim check, which
  // alone clears enough of the strip's edges here, and the right view check, which sees the wall
  // where a cube in the strip would stand in the right image) a cube could hide there; with it
  // the box is free.
  const std::string post =
      "base: short_empty_slot.yaml\n"
      "rack: {wall_material: {type: concrete, albedo: 0.5, texture_contrast: 0.4, "
      "feature_size_mm: 12}}\n"
      "lights: [{name: truck_lamp, position_mm: [-250, -150, 0], intensity: 2500},\n"
      "         {name: ceiling, position_mm: [0, -3000, 500], intensity: 20000}]\n"
      "boxes: [{name: post, frame: camera, position_mm: [320, -150, 1300], size_mm: [100, 400, "
      "100], material: {type: cardboard, albedo: 0.5, texture_contrast: 0.3}}";
  const VolumeBox box = BoxOfAir();
  VolumeOptions with, without;
  with.occlusion_test = true;
  without.occlusion_test = false;
  without.rim_check = false;
  without.right_view_check = false;
  const RenderedFrame f = Render(post + "]\n");
  const VolumeResult first = VolumeChecker(f.rig, without).Check(f.left, f.right, box);
  const VolumeResult second = VolumeChecker(f.rig, with).Check(f.left, f.right, box);
  EXPECT_EQ(first.status, VolumeStatus::kCannotTell) << first.message;
  EXPECT_TRUE(first.hiding_place_found) << first.message;
  EXPECT_EQ(second.status, VolumeStatus::kFree) << second.message;
  // A 50 mm cube in the box, in that strip, textured or not: never free.
  for (const char* material :
       {"{type: cardboard, albedo: 0.3, texture_contrast: 0.3}", "{type: textureless, albedo: 0.4}",
        "{type: textureless, albedo: 0.25}"}) {
    const RenderedFrame cube =
        Render(post +
               ",\n         {name: cube, frame: camera, position_mm: [215, -150, 1280], size_mm: "
               "[50, 50, 50], material: " +
               material + "}]\n");
    const VolumeResult r = VolumeChecker(cube.rig, with).Check(cube.left, cube.right, box);
    EXPECT_NE(r.status, VolumeStatus::kFree) << material << ": " << r.message;
  }
}

TEST(Volume, FlatBoardWithoutTextureIsNotFree) {
  // A board of flat paint lying in a box of air before the textured wall: its face is a strip
  // the depth stage cannot measure. With the cube's square test made too coarse to see it
  // (100 mm), the flat board's strip test must; without that test the box would pass as free.
  const RenderedFrame f = Render(
      "base: short_empty_slot.yaml\n"
      "boxes: [{name: board, frame: camera, position_mm: [0, -150, 1500],\n"
      "         size_mm: [300, 22, 100], material: {type: textureless, albedo: 0.35}}]\n");
  const VolumeBox box = BoxOfAir();
  VolumeOptions options;
  options.smallest_object_mm = 100.0;
  const VolumeResult r = VolumeChecker(f.rig, options).Check(f.left, f.right, box);
  EXPECT_NE(r.status, VolumeStatus::kFree) << r.message;
  if (r.status == VolumeStatus::kCannotTell) {
    EXPECT_TRUE(r.unseen_flat_strip) << r.message;
  }
  options.flat_object_height_mm = 200.0;  // the strip test off in effect
  const VolumeResult without = VolumeChecker(f.rig, options).Check(f.left, f.right, box);
  EXPECT_EQ(without.status, VolumeStatus::kFree) << without.message;
}

TEST(Volume, CubeWithoutTextureAtTheFarEndIsNeverFree) {
  // A 50 mm cube of flat paint near the far end of a box of air before the textured wall: the
  // depth stage cannot measure its face, only its outline. It must not be free: either found (on
  // these renders its outline's matches lie in the box), or a place in the box where the cube
  // could stand unseen.
  for (const char* position : {"[100, -120, 1740]", "[-150, -60, 1700]"}) {
    const RenderedFrame f =
        Render(std::string("base: short_empty_slot.yaml\n"
                           "boxes: [{name: cube, frame: camera, position_mm: ") +
               position +
               ", size_mm: [50, 50, 50],\n"
               "         material: {type: textureless, albedo: 0.45}}]\n");
    const VolumeBox box = BoxOfAir();
    const VolumeResult r = VolumeChecker(f.rig).Check(f.left, f.right, box);
    ASSERT_NE(r.status, VolumeStatus::kFree) << position << ": " << r.message;
    if (r.status == VolumeStatus::kCannotTell) {
      EXPECT_TRUE(r.hiding_place_found) << position << ": " << r.message;
    }
  }
}

TEST(Volume, TheSuitesFarCubeThatPassedForFreeIsNot) {
  // Frame 22 of scenes/suites/rack.yaml's long_volume_occupied when that group and the short
  // side's are run alone (noise seed 1505546417, texture seed 1897132368): a 50 mm cube of a
  // faint material on the rear beam, 700 mm into the slot. The depth stage measured nothing of
  // it and gave the beam's disparity to the lowest rows of its image, so the largest unseen
  // square (31 px) fell just short of the cube's image at the volume's far end (32 px), and the
  // check said "free".
  // (The suite's jitter of that frame: the rack moved and turned about its origin.)
  const RenderedFrame f = LongSuiteFrame(
      "{name: cube, frame: rack, position_mm: [450, 47, 700], size_mm: [50, 50, 50]}", 1897132368,
      Eigen::Vector3d(-22.624727480341434, 17.102532678711107, 9.2391160405960342),
      0.87123502583760537, -0.40057217459058786, 1505546417);
  const VolumeChecker checker(f.rig);
  const VolumeResult r = checker.CheckOnBeam(f.left, f.right, kLongVolume, kLongExpectedEdge);
  ASSERT_EQ(r.beam.status, Status::kFound) << r.beam.message;
  EXPECT_NE(r.status, VolumeStatus::kFree) << r.message;
  if (r.status == VolumeStatus::kCannotTell) {
    EXPECT_TRUE(r.hiding_place_found) << r.message;
  }
}

TEST(Volume, ABoardLyingAcrossTheSlotBetweenTheBeamsIsNeverFree) {
  // Frame 56 of scenes/suites/rack.yaml's long_volume_occupied (noise seed 789747163, texture
  // seed 556903229), taken again at its camera hint's exposure (2.90 times) as `pallet eval
  // --follow-hint` takes it: a board 1000 x 22 x 100 mm lying across the slot 250 mm behind its
  // front, between the beams, in good light. With the floor's margin (20 mm) over the whole
  // floor, all but 2 mm of the board passed for the floor, and the check said "free".
  const RenderedFrame f = LongSuiteFrame(
      "{name: board, frame: rack, position_mm: [0, 61, 300], size_mm: [1000, 22, 100]}", 556903229,
      Eigen::Vector3d(-16.27598815, -17.73226749, -7.388325347), -0.3871915362, 0.4194866289,
      789747163, 2.896128787);
  const VolumeChecker checker(f.rig);
  const VolumeResult r = checker.CheckOnBeam(f.left, f.right, kLongVolume, kLongExpectedEdge);
  ASSERT_EQ(r.beam.status, Status::kFound) << r.beam.message;
  ASSERT_EQ(r.status, VolumeStatus::kOccupied) << r.message;
  // Found where it lies, in pieces (its wood's grain runs along it): across most of the slot's
  // width, its front face 150 mm behind the box's front (400 mm before its centre), at most the
  // board's 22 mm less the margin above the box's floor (200 mm below its centre).
  double left = 1e9, right = -1e9;
  for (const VolumeObject& o : r.objects) {
    left = std::min(left, o.min_mm.x());
    right = std::max(right, o.max_mm.x());
    EXPECT_NEAR(o.min_mm.z(), -150.0, 20.0) << o.min_mm.transpose();
    EXPECT_GT(o.min_mm.y(), 200.0 - 22.0 - 5.0) << o.min_mm.transpose();
  }
  EXPECT_GT(right - left, 700.0);
}

TEST(Volume, ABoardLyingAlongTheSlotOnTheBeamIsNotTakenForTheBeam) {
  // Frame 301 of tests/bench/volume_table (--seed 2), taken again at its camera hint's exposure
  // (4.68 times): a plastic board 100 x 22 x 711 mm lying along the slot on the front beam, its
  // front face 17 mm before the beam's. The beam locator took the board's face and the beam's
  // for one face pitched 15.5 deg (the truth 0), the box put on that "beam" rose over the board
  // towards its far end, and the check said "free". A face pitched so far is not a beam's; and
  // since the rows above and below the edge are judged by the median over runs of columns
  // (BeamOptions::strip_segment_px), the board, 7% of the edge, no longer hides the beam's edge
  // from the locator: the beam is found where it is.
  Scene scene = ParseScene(
      "base: long_nominal.yaml\n"
      "rack: {position_mm: [-4.976, -3.663, 1351.713], yaw_deg: 0.7683, roll_deg: 0.0587, back: "
      "pallet, back_distance_mm: 2061.7, wall_material: {type: concrete, albedo: 0.467, "
      "texture_contrast: 0.212, feature_size_mm: 38.14}, beam_material: {type: rack_paint, "
      "albedo: 0.181, texture_contrast: 0.047}}\n"
      "lights: [{name: truck_lamp, position_mm: [250, -150, 0], intensity: 505.3}, {name: "
      "ceiling, position_mm: [0, -3000, 900], intensity: 7037.4}]\n"
      "pallet: {present: false}\n"
      "boxes: [{name: board, frame: rack, position_mm: [182.2, 61.0, 388.3], size_mm: [100.0, "
      "22, 711.3], material: {type: plastic, albedo: 0.454}}]\n",
      "volume_test.yaml", kScenes);
  scene.texture_seed = 7301;
  scene.sensor.exposure_ms *= 4.684443;
  const RenderedFrame f = RenderStereoFrame(scene, 2 * 1000 + 301);
  const VolumeChecker checker(f.rig);
  const VolumeResult r =
      checker.CheckOnBeam(f.left, f.right, Eigen::Vector3d(1.222734, 0.397669, 0.8),
                          NominalBeamEdgeM(PalletSide::kLong));
  ASSERT_EQ(r.beam.status, Status::kFound) << r.beam.message;
  const Eigen::Vector3d truth = TrueEdge(f);
  EXPECT_NEAR(r.beam.edge_m.y(), truth.y(), 1.5e-3);
  EXPECT_NEAR(r.beam.edge_m.z(), truth.z(), 1.5e-3);
  EXPECT_NE(r.status, VolumeStatus::kFree) << r.message;
}

TEST(Volume, SlotWithAFlatBackIsCannotTellWithTheReason) {
  // The back wall without texture: the lines of sight through the slot measure nothing.
  const RenderedFrame f = Render(
      "base: short_empty_slot.yaml\n"
      "rack: {wall_material: {type: textureless, albedo: 0.5}}\n");
  const VolumeChecker checker(f.rig);
  const VolumeResult r = checker.CheckOnBeam(f.left, f.right, kPalletVolume, kExpectedEdge);
  EXPECT_EQ(r.status, VolumeStatus::kCannotTell) << r.message;
  EXPECT_NE(r.message.find("measured only"), std::string::npos) << r.message;
  EXPECT_GT(r.unmeasured_share, 0.3);
}

TEST(Volume, ADimSlotSaysHowToExposeItAndTheHintHelps) {
  // The empty slot under its lamps dimmed to a tenth: too little of the box of air is measured.
  // The result says so and what the camera should do; a frame taken with that exposure measures
  // more of it.
  Scene scene = ParseScene(
      "base: short_empty_slot.yaml\n"
      "lights: [{name: truck_lamp, position_mm: [250, -150, 0], intensity: 250},\n"
      "         {name: ceiling, position_mm: [0, -3000, 500], intensity: 1400}]\n",
      "volume_test.yaml", kScenes);
  const VolumeBox box = BoxOfAir();
  const RenderedFrame dim = RenderStereoFrame(scene, 31);
  const VolumeResult r = VolumeChecker(dim.rig).Check(dim.left, dim.right, box);
  ASSERT_EQ(r.status, VolumeStatus::kCannotTell) << r.message;
  ASSERT_TRUE(r.camera_hint.present) << r.message;
  EXPECT_GT(r.camera_hint.exposure_factor, 2.0);
  EXPECT_EQ(r.camera_hint.exposure_region_px, r.window_px);
  EXPECT_NE(r.message.find("set the exposure"), std::string::npos) << r.message;
  scene.sensor.exposure_ms *= r.camera_hint.exposure_factor;
  const RenderedFrame exposed = RenderStereoFrame(scene, 31);
  const VolumeResult again = VolumeChecker(exposed.rig).Check(exposed.left, exposed.right, box);
  EXPECT_GT(again.seen_share, r.seen_share + 0.1) << r.seen_share << " -> " << again.seen_share;
  EXPECT_NEAR(again.camera_hint.mean_grey, 110.0, 40.0);
  EXPECT_FALSE(again.camera_hint.present) << again.message;
}

// A frame as a 12-bit sensor delivers it in 16-bit words (levels times 16).
cv::Mat SixteenBit(const cv::Mat& image) {
  cv::Mat out;
  image.convertTo(out, CV_16U, 16.0);
  return out;
}

TEST(Volume, A16BitFrameIsExposedOnItsSensorsScale) {
  // The exposure figures are on the 8-bit scale of the sensor's full scale: the same frame in
  // 16-bit words has the same mean grey and nothing saturated (read on the 8-bit scale's 255,
  // every level above it looked saturated); a dim frame's hint asks for more light, never less.
  const RenderedFrame f = Render("base: short_empty_slot.yaml\n");
  const VolumeChecker checker(f.rig);
  const VolumeResult eight = checker.Check(f.left, f.right, BoxOfAir());
  const VolumeResult deep = checker.Check(SixteenBit(f.left), SixteenBit(f.right), BoxOfAir());
  ASSERT_GT(eight.camera_hint.mean_grey, 20.0);
  EXPECT_NEAR(deep.camera_hint.mean_grey, eight.camera_hint.mean_grey, 1.0);
  EXPECT_EQ(eight.camera_hint.saturated_share, 0.0);
  EXPECT_EQ(deep.camera_hint.saturated_share, 0.0);
  const RenderedFrame dim = Render(
      "base: short_empty_slot.yaml\n"
      "lights: [{name: truck_lamp, position_mm: [250, -150, 0], intensity: 250},\n"
      "         {name: ceiling, position_mm: [0, -3000, 500], intensity: 1400}]\n");
  const VolumeResult dim_deep =
      checker.Check(SixteenBit(dim.left), SixteenBit(dim.right), BoxOfAir());
  ASSERT_EQ(dim_deep.status, VolumeStatus::kCannotTell) << dim_deep.message;
  ASSERT_TRUE(dim_deep.camera_hint.present) << dim_deep.message;
  EXPECT_GT(dim_deep.camera_hint.exposure_factor, 1.0) << dim_deep.message;
  EXPECT_EQ(dim_deep.camera_hint.saturated_share, 0.0);
}

TEST(Volume, TheHintKeepsTheBeamTheVolumeStandsOnUnsaturated) {
  // Frame 4 of tests/bench/volume_table (--seed 2; its scene printed by --only 4 --verbose): a
  // dim empty slot whose beam is painted bright. Metered on the volume's image alone, the hint
  // (2.72 times) turned the beam's face white in the frame taken at it, and the beam was lost;
  // the hint stops where the beam's window would saturate, and at it the beam is found.
  Scene scene = ParseScene(
      "base: short_nominal.yaml\n"
      "texture_seed: 7004\n"
      "rack: {position_mm: [13.041, -13.517, 942.253], yaw_deg: 1.7527, roll_deg: -0.2377, back: "
      "wall, back_distance_mm: 2652.9, wall_material: {type: concrete, albedo: 0.338, "
      "texture_contrast: 0.326, feature_size_mm: 22.45}, beam_material: {type: rack_paint, "
      "albedo: 0.579, texture_contrast: 0.061}}\n"
      "lights: [{name: truck_lamp, position_mm: [250, -150, 0], intensity: 1489.7}, {name: "
      "ceiling, position_mm: [0, -3000, 500], intensity: 17230.5}]\n"
      "pallet: {present: false}\n",
      "volume_test.yaml", kScenes);
  const Eigen::Vector3d volume(0.8405, 0.3511, 1.2);
  const RenderedFrame dim = RenderStereoFrame(scene, 2004);
  const VolumeChecker checker(dim.rig);
  const VolumeResult r = checker.CheckOnBeam(dim.left, dim.right, volume, kExpectedEdge);
  ASSERT_EQ(r.beam.status, Status::kFound) << r.message;
  ASSERT_EQ(r.status, VolumeStatus::kCannotTell) << r.message;
  ASSERT_TRUE(r.camera_hint.present) << r.message;
  const double uncapped = checker.options().target_mean_grey / r.camera_hint.mean_grey;
  EXPECT_GT(r.camera_hint.exposure_factor, 1.2) << r.message;
  EXPECT_LT(r.camera_hint.exposure_factor, uncapped - 0.3) << r.message;
  EXPECT_NE(r.camera_hint.advice.find("saturate the beam"), std::string::npos)
      << r.camera_hint.advice;
  auto taken_at = [&](double factor) {
    Scene again = scene;
    again.sensor.exposure_ms *= factor;
    const RenderedFrame f = RenderStereoFrame(again, 2004);
    return checker.CheckOnBeam(f.left, f.right, volume, kExpectedEdge);
  };
  const VolumeResult capped = taken_at(r.camera_hint.exposure_factor);
  EXPECT_EQ(capped.beam.status, Status::kFound) << capped.message;
  EXPECT_GT(capped.camera_hint.mean_grey, r.camera_hint.mean_grey * 1.2);
  // (At the uncapped factor the beam is lost: what the cap is for.)
  EXPECT_NE(taken_at(uncapped).beam.status, Status::kFound);
}

TEST(Volume, TheRimCheckLetsAnEmptySlotWhoseWallHasSmallHolesBeFree) {
  // Frame 12 of scenes/suites/rack.yaml's long_volume_empty when its two empty groups are run
  // alone (noise seed 456841225, texture seed 2113054933; the wall 1.6 m behind the face): the
  // wall's small unmeasured patches were each large enough for a 50 mm cube's image less 7 px
  // at each side. A block of 3 px on the reduced images sees the wall through their rims, so
  // no cube's image less 3 px fits: free with the rim check, cannot_tell without it.
  const RenderedFrame f = LongSuiteFrame(
      "", 2113054933, Eigen::Vector3d(11.24309617, -9.961135146, -15.20584312), -1.42618556,
      0.4025804637, 456841225, 1.0, "{rack_random: true, any_wall_share: 0}");
  VolumeOptions without;
  without.rim_check = false;
  without.right_view_check = false;  // (which alone rules out those places here too)
  const VolumeResult r =
      VolumeChecker(f.rig).CheckOnBeam(f.left, f.right, kLongVolume, kLongExpectedEdge);
  const VolumeResult old =
      VolumeChecker(f.rig, without).CheckOnBeam(f.left, f.right, kLongVolume, kLongExpectedEdge);
  ASSERT_EQ(r.beam.status, Status::kFound) << r.beam.message;
  EXPECT_EQ(r.status, VolumeStatus::kFree) << r.message;
  EXPECT_EQ(old.status, VolumeStatus::kCannotTell) << old.message;
  EXPECT_TRUE(old.hiding_place_found) << old.message;
}

TEST(Volume, ACubeOnTheBeamsEdgeDoesNotMoveTheBeamAndIsNeverFree) {
  // Frame 2 of scenes/suites/rack.yaml's long_cube_near: a 50 mm wooden cube on the front beam,
  // its face flush with the beam's. Its face, on the beam's plane, made the rows above the
  // beam's true edge agree with the face as a whole (ZNCC over the strip), the rear beam's top
  // edge seen over the front beam passed for the outline, 22 mm high, and the box put on it left
  // the cube below its floor's margin: "free" (once the right view check had ruled out the
  // other places). Judged by runs of columns, the cube is 4% of the strip.
  const RenderedFrame f =
      LongSuiteFrame("{name: cube, frame: rack, position_mm: [200, 47, 75], size_mm: [50, 50, 50]}",
                     1095366862, Eigen::Vector3d(-24.13127188, 1.635819453, 21.43787892),
                     -1.526689611, -0.1425366147, 437730839);
  const VolumeResult r =
      VolumeChecker(f.rig).CheckOnBeam(f.left, f.right, kLongVolume, kLongExpectedEdge);
  ASSERT_EQ(r.beam.status, Status::kFound) << r.beam.message;
  const Eigen::Vector3d truth = TrueEdge(f);
  EXPECT_NEAR(r.beam.edge_m.y(), truth.y(), 1.5e-3);
  EXPECT_NEAR(r.beam.edge_m.z(), truth.z(), 1.5e-3);
  EXPECT_NE(r.status, VolumeStatus::kFree) << r.message;
  // The strips judged whole (one run across the window), as before: the rear beam's edge.
  VolumeOptions whole;
  whole.beam.strip_segment_px = 1 << 20;
  const VolumeResult old =
      VolumeChecker(f.rig, whole).CheckOnBeam(f.left, f.right, kLongVolume, kLongExpectedEdge);
  ASSERT_EQ(old.beam.status, Status::kFound) << old.beam.message;
  EXPECT_LT(old.beam.edge_m.y(), truth.y() - 0.015);
}

TEST(Volume, BadInputIsBadInput) {
  const RenderedFrame f = Render("base: short_empty_slot.yaml\n");
  const VolumeChecker checker(f.rig);
  VolumeBox behind;
  behind.camera_from_volume = Pose(Eigen::Translation3d(0.0, 0.0, -1.0));
  behind.size_m = Eigen::Vector3d(0.5, 0.5, 0.5);
  EXPECT_EQ(checker.Check(f.left, f.right, behind).status, VolumeStatus::kBadInput);
  VolumeBox flat = behind;
  flat.camera_from_volume = Pose(Eigen::Translation3d(0.0, 0.0, 1.5));
  flat.size_m = Eigen::Vector3d(0.5, 0.0, 0.5);
  EXPECT_EQ(checker.Check(f.left, f.right, flat).status, VolumeStatus::kBadInput);
  const cv::Mat small(100, 100, CV_8U, cv::Scalar(128));
  const VolumeResult wrong_size = checker.CheckOnBeam(small, small, kPalletVolume, kExpectedEdge);
  EXPECT_EQ(wrong_size.status, VolumeStatus::kBadInput);
  EXPECT_NE(wrong_size.message.find("calibrated for"), std::string::npos) << wrong_size.message;
  const Eigen::Vector3d nan(std::nan(""), 0.4, 1.2);
  EXPECT_EQ(checker.CheckOnBeam(f.left, f.right, nan, kExpectedEdge).status,
            VolumeStatus::kBadInput);
  VolumeOptions bad;
  bad.matching_scale = 3;
  EXPECT_THROW(VolumeChecker(f.rig, bad), std::invalid_argument);
}

}  // namespace
}  // namespace pallet
