// The renderer's appearance model (issue 15): sawn wood's grain runs along each board, the
// blocks show the face they are given, and the per-frame draw is a function of the seed that
// covers the ranges it names.
#include <cmath>
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "pallet/core/error.h"
#include "pallet/synth/renderer.h"
#include "pallet/synth/scene.h"

namespace pallet {
namespace {

const std::string kScenes = std::string(PALLET_SOURCE_DIR) + "/scenes";

Scene SceneFromText(const std::string& text) { return ParseScene(text, "test.yaml", kScenes); }

// The long side at its nominal distance, on a small rig, without noise or blur, so the texture
// alone is in the image.
Scene LongWood(const std::string& material) {
  return SceneFromText(
      "base: long_nominal.yaml\n"
      "rig: {width: 960, height: 540, focal_px: 1400, baseline_mm: 120}\n"
      "camera: {lens_blur_sigma_px: 0}\n"
      "sensor: {noise: false, bit_depth: 16}\n"
      "pallet: {material: " +
      material + "}\n");
}

// The mean |d/dx| and |d/dy| of the left image over the rectangle of the face between heights
// y0 and y1 (pallet frame, metres) and |x| < half_width (pallet frame, metres).
cv::Vec2d GradientEnergy(const RenderedFrame& frame, double x0, double x1, double y0, double y1) {
  const double f = frame.rectification.FocalPx(), cx = frame.rectification.CxPx();
  const double cy = frame.rectification.CyPx();
  const double z = frame.camera_from_pallet.translation().z();
  const Eigen::Vector3d t = frame.camera_from_pallet.translation();
  const cv::Rect rect(cv::Point(static_cast<int>(std::ceil(cx + f * (t.x() + x0) / z)),
                                static_cast<int>(std::ceil(cy + f * (t.y() + y0) / z))),
                      cv::Point(static_cast<int>(cx + f * (t.x() + x1) / z),
                                static_cast<int>(cy + f * (t.y() + y1) / z)));
  cv::Mat grey, gx, gy;
  frame.left.convertTo(grey, CV_32F);
  cv::Sobel(grey, gx, CV_32F, 1, 0);
  cv::Sobel(grey, gy, CV_32F, 0, 1);
  return {cv::mean(cv::abs(gx(rect)))[0], cv::mean(cv::abs(gy(rect)))[0]};
}

TEST(Appearance, SawnWoodGrainRunsAlongTheBoard) {
  // The long side's top deck board runs along the face: its streaks are horizontal, so its
  // texture changes far more down the image than along it.
  const RenderedFrame frame = RenderStereoFrame(
      LongWood("{type: wood, grain_contrast: 0.15, grain_stretch: 40, pore_contrast: 0, "
               "knots_per_m2: 0, block_face: end_grain}"),
      1);
  // The deck board is the face's top 22 mm: from -72 to -50 mm; 4 mm kept off its edges.
  const cv::Vec2d board = GradientEnergy(frame, -0.3, 0.3, -0.068, -0.054);
  EXPECT_GT(board[1], 3.0 * board[0]) << "dx " << board[0] << " dy " << board[1];
  EXPECT_GT(board[1], 0.0);
  // A block in end grain (rings round an axis out of the face) has texture both ways.
  const cv::Vec2d block = GradientEnergy(frame, -0.06, 0.06, -0.04, 0.02);
  EXPECT_LT(block[1], 3.0 * block[0]) << "dx " << block[0] << " dy " << block[1];
  EXPECT_LT(block[0], 3.0 * block[1]) << "dx " << block[0] << " dy " << block[1];
}

// How well the two views agree on the face of the long side in `material`, without noise or
// lens blur: the ZNCC of the left image and the right one warped by the truth's disparity, over
// the face's interior, each less its local mean (15 x 15 px), so the texture alone counts.
double ViewAgreement(const std::string& material) {
  const RenderedFrame frame = RenderStereoFrame(SceneFromText("base: long_nominal.yaml\n"
                                                              "sensor: {noise: false}\n"
                                                              "camera: {lens_blur_sigma_px: 0}\n"
                                                              "pallet: {material: " +
                                                              material + "}\n"),
                                                1);
  cv::Mat face = frame.truth_labels == static_cast<uint8_t>(SurfaceLabel::kPalletFace);
  cv::erode(face, face, cv::Mat::ones(7, 7, CV_8U));
  EXPECT_GT(cv::countNonZero(face), 50000);
  cv::Mat map_x(frame.left.size(), CV_32F), map_y(frame.left.size(), CV_32F);
  for (int v = 0; v < frame.left.rows; ++v) {
    for (int u = 0; u < frame.left.cols; ++u) {
      const float d = frame.truth_disparity_px.at<float>(v, u);
      map_x.at<float>(v, u) = std::isfinite(d) ? u - d : -1.0f;
      map_y.at<float>(v, u) = static_cast<float>(v);
    }
  }
  cv::Mat left, right;
  frame.left.convertTo(left, CV_32F);
  frame.right.convertTo(right, CV_32F);
  cv::remap(right, right, map_x, map_y, cv::INTER_CUBIC);
  auto detail = [](const cv::Mat& image) {
    cv::Mat mean;
    cv::blur(image, mean, cv::Size(15, 15));
    return cv::Mat(image - mean);
  };
  const cv::Mat l = detail(left), r = detail(right);
  const double lr = cv::mean(l.mul(r), face)[0], ll = cv::mean(l.mul(l), face)[0];
  const double rr = cv::mean(r.mul(r), face)[0];
  EXPECT_GT(ll, 1.0);  // textured (grey levels squared)
  return lr / std::sqrt(ll * rr);
}

// Texture finer than the renderer's samples (pores of 1.1 mm and narrower cracks, at the long
// side's 1.3 mm per pixel and 2 x 2 samples) is filtered out, not point-sampled: point-sampled,
// each view sees its own alias of it and the two disagree at the true disparity (appearance seed
// 17, short_appearance #42, had a ZNCC of 0.44 there with the sensor's noise). What the views
// still disagree on is the pixels' own aliasing of texture near two pixels' period (a camera's
// too) and the warp's interpolation: here 0.031 of the ZNCC against 0.015 on a coarse grain, and
// 0.062 when the renderer point-sampled the fine texture.
TEST(Appearance, FineTextureLooksTheSameFromBothCameras) {
  const double coarse = ViewAgreement(
      "{type: wood, grain_contrast: 0.15, pore_contrast: 0, knots_per_m2: 0, weathering: 0, "
      "block_face: end_grain}");
  const double fine = ViewAgreement(
      "{type: wood, grain_contrast: 0.03, pore_contrast: 0.4, knots_per_m2: 0, weathering: 1, "
      "block_face: end_grain}");
  EXPECT_GT(coarse, 0.95);
  EXPECT_LT(1.0 - fine, 2.5 * (1.0 - coarse)) << "coarse " << coarse << ", fine " << fine;
}

TEST(Appearance, GrainContrastScalesTheTexture) {
  auto energy = [](double contrast) {
    const RenderedFrame frame =
        RenderStereoFrame(LongWood("{type: wood, grain_contrast: " + std::to_string(contrast) +
                                   ", grain_stretch: 20, pore_contrast: 0, knots_per_m2: 0}"),
                          1);
    const cv::Vec2d g = GradientEnergy(frame, -0.3, 0.3, -0.068, -0.054);
    return g[0] + g[1];
  };
  const double low = energy(0.02), high = energy(0.2);
  EXPECT_GT(high, 5.0 * low);
  EXPECT_LT(high, 20.0 * low);
}

TEST(Appearance, DrawIsAFunctionOfTheSeedAndCoversItsRanges) {
  Scene scene = SceneFromText("base: short_nominal.yaml\nappearance: random\n");
  ASSERT_TRUE(scene.appearance.random);
  const double base_exposure = scene.sensor.exposure_ms;
  int painted = 0, plastic = 0, wrapped = 0, wood = 0;
  std::set<std::string> summaries;
  double min_factor = 1e9, max_factor = 0, min_contrast = 1e9, max_contrast = 0;
  constexpr int kDraws = 400;
  for (int seed = 0; seed < kDraws; ++seed) {
    scene.texture_seed = static_cast<uint64_t>(seed);
    std::string summary, again;
    const Scene drawn = DrawAppearance(scene, &summary);
    DrawAppearance(scene, &again);
    EXPECT_EQ(summary, again);
    EXPECT_FALSE(drawn.appearance.random);
    summaries.insert(summary);
    const Material& m = drawn.pallet.material;
    painted += m.kind == MaterialKind::kPainted;
    plastic += m.kind == MaterialKind::kPlastic;
    wrapped += drawn.load.present;
    if (m.kind == MaterialKind::kWood) {
      ++wood;
      min_contrast = std::min(min_contrast, m.grain_contrast);
      max_contrast = std::max(max_contrast, m.grain_contrast);
    }
    const double factor = drawn.sensor.exposure_ms / base_exposure;
    min_factor = std::min(min_factor, factor);
    max_factor = std::max(max_factor, factor);
  }
  EXPECT_EQ(static_cast<int>(summaries.size()), kDraws);  // no two seeds draw the same
  EXPECT_NEAR(painted, kDraws * scene.appearance.painted_share, 0.05 * kDraws);
  EXPECT_NEAR(plastic, kDraws * scene.appearance.plastic_share, 0.04 * kDraws);
  EXPECT_NEAR(wrapped, kDraws * scene.appearance.wrapped_load_share, 0.07 * kDraws);
  EXPECT_EQ(wood + painted + plastic, kDraws);
  EXPECT_GE(min_factor, scene.appearance.min_exposure_factor);
  EXPECT_LE(max_factor, scene.appearance.max_exposure_factor);
  EXPECT_LT(min_factor, 1.3 * scene.appearance.min_exposure_factor);
  EXPECT_GT(max_factor, 0.8 * scene.appearance.max_exposure_factor);
  EXPECT_LT(min_contrast, 0.02);
  EXPECT_GT(max_contrast, 0.2);
}

// Issue 18's rack draw: a function of the seed, within its ranges, from a stream of its own (the
// pallet's draw of the same seed is the same with it and without it).
TEST(Appearance, RackDrawIsAFunctionOfTheSeedAndLeavesThePalletsDrawAlone) {
  Scene scene = SceneFromText(
      "base: short_slot_cube.yaml\nappearance: {random: true, rack_random: true, "
      "any_wall_share: 0.5}\n");
  Scene pallet_only = scene;
  pallet_only.appearance.rack_random = false;
  const double lamp = scene.lights[0].intensity;
  int any_wall = 0;
  double min_light = 1e9, max_light = 0, min_depth = 1, max_depth = 0;
  std::set<std::string> summaries;
  constexpr int kDraws = 300;
  for (int seed = 0; seed < kDraws; ++seed) {
    scene.texture_seed = pallet_only.texture_seed = static_cast<uint64_t>(seed);
    std::string summary, again, pallet_summary;
    const Scene drawn = DrawAppearance(scene, &summary);
    DrawAppearance(scene, &again);
    EXPECT_EQ(summary, again);
    EXPECT_FALSE(drawn.appearance.rack_random);
    summaries.insert(summary);
    const Scene pallet_drawn = DrawAppearance(pallet_only, &pallet_summary);
    EXPECT_EQ(summary.rfind(pallet_summary, 0), 0u) << summary;
    EXPECT_DOUBLE_EQ(drawn.sensor.exposure_ms, pallet_drawn.sensor.exposure_ms);
    const Material& beam = drawn.rack.beam_material;
    EXPECT_EQ(beam.kind, MaterialKind::kRackPaint);
    EXPECT_GE(beam.albedo, 0.12);
    EXPECT_LE(beam.albedo, 0.6);
    min_depth = std::min(min_depth, drawn.rack.beam_depth_m);
    max_depth = std::max(max_depth, drawn.rack.beam_depth_m);
    any_wall += drawn.rack.wall_material.kind != MaterialKind::kConcrete ||
                drawn.rack.wall_material.texture_contrast < 0.15;
    ASSERT_EQ(drawn.boxes.size(), 1u);
    EXPECT_NE(summary.find("cube"), std::string::npos);
    const double factor = drawn.lights[0].intensity / lamp;
    min_light = std::min(min_light, factor);
    max_light = std::max(max_light, factor);
  }
  EXPECT_EQ(static_cast<int>(summaries.size()), kDraws);
  EXPECT_GE(min_depth, 0.04);
  EXPECT_LE(max_depth, 0.06);
  EXPECT_GT(max_depth - min_depth, 0.018);
  // A concrete wall may be drawn among "any material" too: at least the share's half-and-half.
  EXPECT_GT(any_wall, 0.3 * kDraws);
  EXPECT_LT(any_wall, 0.6 * kDraws);
  EXPECT_GE(min_light, scene.appearance.min_light_factor);
  EXPECT_LT(min_light, 0.15);
  EXPECT_LE(max_light, scene.appearance.max_light_factor);
  EXPECT_GT(max_light, 1.7);
}

TEST(Appearance, SceneKeysAreReadAndCheckedByName) {
  const Scene scene = SceneFromText(
      "base: short_nominal.yaml\n"
      "appearance: {random: true, min_exposure_factor: 0.2, max_exposure_factor: 0.5}\n"
      "pallet: {material: {type: wood, grain_stretch: 30, weathering: 0.5, stamps: true, "
      "block_face: chipboard}}\n");
  EXPECT_TRUE(scene.appearance.random);
  EXPECT_DOUBLE_EQ(scene.appearance.max_exposure_factor, 0.5);
  EXPECT_EQ(scene.pallet.material.kind, MaterialKind::kWood);
  EXPECT_DOUBLE_EQ(scene.pallet.material.grain_stretch, 30);
  EXPECT_TRUE(scene.pallet.material.stamps);
  EXPECT_EQ(scene.pallet.material.block_face, Material::BlockFace::kChipboard);
  for (const auto& [text, key] : std::vector<std::pair<std::string, std::string>>{
           {"appearance: sometimes\n", "appearance"},
           {"appearance: {painted_share: 2}\n", "appearance.painted_share"},
           {"pallet: {material: {type: wood, block_face: stone}}\n", "block_face"},
           {"pallet: {material: {type: wood, wet: 1.5}}\n", "wet"},
           {"pallet: {material: {type: wood, grain_stretch: 0.5}}\n", "grain_stretch"}}) {
    try {
      SceneFromText("base: short_nominal.yaml\n" + text);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
}

TEST(Appearance, RenderedFrameRecordsTheDraw) {
  Scene scene = SceneFromText(
      "base: short_nominal.yaml\nappearance: random\n"
      "rig: {width: 320, height: 180, focal_px: 175, baseline_mm: 120}\n"
      "camera: {supersampling: 1}\n");
  scene.texture_seed = 7;
  std::string summary;
  DrawAppearance(scene, &summary);
  const RenderedFrame frame = RenderStereoFrame(scene, 1);
  EXPECT_EQ(frame.appearance, summary);
  EXPECT_NE(TruthJson(frame).find("\"appearance\""), std::string::npos);
}

}  // namespace
}  // namespace pallet
