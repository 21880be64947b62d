#include "pallet/synth/renderer.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include "../core/json_writer.h"
#include "../core/yaml_reader.h"
#include "pallet/core/error.h"
#include "pallet/core/image_io.h"
#include "scene_geometry.h"

namespace pallet {
namespace {

using synth::Hit;
using synth::Primitive;
using synth::RayCaster;
using synth::ViewCamera;

cv::Matx33d CameraMatrixOf(const cv::Matx34d& p) {
  return cv::Matx33d(p(0, 0), p(0, 1), p(0, 2), p(1, 0), p(1, 1), p(1, 2), 0, 0, 1);
}

Eigen::Matrix3d ToEigen(const cv::Matx33d& m) {
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) e(r, c) = m(r, c);
  }
  return e;
}

cv::Point2d Project(const Rectification& rect, const Eigen::Vector3d& p) {
  return {rect.FocalPx() * p.x() / p.z() + rect.CxPx(),
          rect.P1(1, 1) * p.y() / p.z() + rect.CyPx()};
}

// One ray per pixel centre of the rectified left view: depth, disparity and labels.
void RenderTruth(const RayCaster& caster, const Rectification& rect, cv::Size size,
                 RenderedFrame* frame) {
  const std::vector<Primitive>& prims = caster.primitives();
  const float f = static_cast<float>(rect.FocalPx());
  const float fy = static_cast<float>(rect.P1(1, 1));
  const float cx = static_cast<float>(rect.CxPx()), cy = static_cast<float>(rect.CyPx());
  const float baseline = static_cast<float>(rect.BaselineM());
  const synth::DirectionGrid grid(prims, Eigen::Vector3f::Zero(), Eigen::Matrix3f::Identity(), f,
                                  fy, cx + 2, cy + 2, size.width + 4, size.height + 4, 8);
  frame->truth_depth_m.create(size, CV_32F);
  frame->truth_disparity_px.create(size, CV_32F);
  frame->truth_labels.create(size, CV_8U);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      float* depth = frame->truth_depth_m.ptr<float>(v);
      float* disparity = frame->truth_disparity_px.ptr<float>(v);
      uint8_t* label = frame->truth_labels.ptr<uint8_t>(v);
      for (int u = 0; u < size.width; ++u) {
        const Eigen::Vector3f direction((u - cx) / f, (v - cy) / fy, 1.0f);
        Hit hit;
        if (!caster.Nearest(Eigen::Vector3f::Zero(), direction, 1e-6f, 1e30f,
                            grid.Lookup(direction), &hit)) {
          depth[u] = disparity[u] = nan;
          label[u] = static_cast<uint8_t>(SurfaceLabel::kNothing);
          continue;
        }
        const Primitive& prim = prims[hit.primitive];
        depth[u] = hit.t;  // direction.z() == 1
        disparity[u] = f * baseline / hit.t;
        SurfaceLabel l = prim.label;
        if (prim.pallet_front && hit.axis == 2 && hit.sign < 0) l = SurfaceLabel::kPalletFace;
        label[u] = static_cast<uint8_t>(l);
      }
    }
  });
}

void FillPoseTruth(const Scene& scene, RenderedFrame* frame) {
  const PalletFace& face = StandardEurPallet().Face(scene.pallet.side);
  frame->pallet_present = scene.pallet.present;
  frame->side = scene.pallet.side;
  frame->camera_from_pallet = scene.pallet.camera_from_pallet;
  auto corners = [](const FaceRect& r) {
    return std::array<Eigen::Vector3d, 4>{
        Eigen::Vector3d(r.x_min, r.y_min, 0), Eigen::Vector3d(r.x_max, r.y_min, 0),
        Eigen::Vector3d(r.x_max, r.y_max, 0), Eigen::Vector3d(r.x_min, r.y_max, 0)};
  };
  const Pose& camera_from_pallet = frame->camera_from_pallet;
  const auto face_corners = corners(face.bounds);
  for (int i = 0; i < 4; ++i) {
    frame->face_corners_in_camera[i] = camera_from_pallet * face_corners[i];
    frame->face_corners_px[i] = Project(frame->rectification, frame->face_corners_in_camera[i]);
  }
  for (int p = 0; p < 2; ++p) {
    PocketTruth& pocket = frame->pockets[p];
    const FaceRect& r = face.pockets[p];
    const auto pocket_corners = corners(r);
    double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
    for (int i = 0; i < 4; ++i) {
      pocket.corners_in_camera[i] = camera_from_pallet * pocket_corners[i];
      pocket.corners_px[i] = Project(frame->rectification, pocket.corners_in_camera[i]);
      u0 = std::min(u0, pocket.corners_px[i].x);
      v0 = std::min(v0, pocket.corners_px[i].y);
      u1 = std::max(u1, pocket.corners_px[i].x);
      v1 = std::max(v1, pocket.corners_px[i].y);
    }
    pocket.center_in_camera =
        camera_from_pallet * Eigen::Vector3d(r.Center().x(), r.Center().y(), 0);
    pocket.bounding_box_px = cv::Rect2d(u0, v0, u1 - u0, v1 - v0);
    pocket.width_m = r.Width();
    pocket.height_m = r.Height();
    const auto& blocked = scene.pallet.blocked_pockets;
    pocket.blocked = std::find(blocked.begin(), blocked.end(), p) != blocked.end();
  }
  // The beam's top front edge: the pallet's underside in the rack frame, the beam's setback.
  frame->rack_present = scene.rack.present;
  frame->camera_from_beam = scene.rack.camera_from_rack *
                            Eigen::Translation3d(0.0, face.bounds.y_max, scene.rack.beam_setback_m);
  frame->bay_width_m = scene.rack.bay_width_m;
}

}  // namespace

std::vector<RenderedFrame> RenderStillFrames(const Scene& scene_in,
                                             const std::vector<uint64_t>& seeds,
                                             int first_frame_index) {
  scene_in.Check();
  if (seeds.empty()) return {};
  RenderedFrame frame;
  const Scene scene = DrawAppearance(scene_in, &frame.appearance);
  frame.scene_name = scene.name;
  const Rectification rect = scene.rig.ComputeRectification();

  synth::SceneGeometry geometry = synth::BuildSceneGeometry(scene);
  const RayCaster caster(std::move(geometry.primitives));
  const synth::Lighting lighting{scene.lights, scene.ambient, scene.background};

  // The rectified left camera is the scene's frame.
  ViewCamera left, right;
  left.size = right.size = scene.rig.image_size;
  if (scene.camera.raw_distorted) {
    frame.rig = scene.rig;
    const Eigen::Matrix3d r1 = ToEigen(rect.R1);
    const Eigen::Matrix3d r = ToEigen(scene.rig.R);
    const Eigen::Vector3d t(scene.rig.T[0], scene.rig.T[1], scene.rig.T[2]);
    left.scene_from_camera = r1;
    left.K = scene.rig.left.K;
    left.distortion = scene.rig.left.distortion;
    right.origin = r1 * (-r.transpose() * t);
    right.scene_from_camera = r1 * r.transpose();
    right.K = scene.rig.right.K;
    right.distortion = scene.rig.right.distortion;
  } else {
    frame.rig = RectifiedRigOf(scene.rig);
    left.K = CameraMatrixOf(rect.P1);
    right.K = CameraMatrixOf(rect.P2);
    right.origin = Eigen::Vector3d(rect.BaselineM(), 0, 0);
  }
  frame.rectification = frame.rig.ComputeRectification();

  const ViewCamera* views[2] = {&left, &right};
  cv::Mat photons[2];
  for (int i = 0; i < 2; ++i) {
    photons[i] = synth::RenderPhotons(caster, geometry.shaders, lighting, *views[i],
                                      scene.camera.supersampling, scene.sensor.exposure_ms,
                                      scene.camera.lens_blur_sigma_px);
  }
  // The truth is on the rectified left grid: the same P1 whichever images were written.
  RenderTruth(caster, frame.rectification, scene.rig.image_size, &frame);
  FillPoseTruth(scene, &frame);
  std::vector<RenderedFrame> frames(seeds.size(), frame);
  for (size_t k = 0; k < seeds.size(); ++k) {
    RenderedFrame& f = frames[k];
    f.seed = seeds[k];
    f.frame_index = first_frame_index + static_cast<int>(k);
    const uint64_t stream = static_cast<uint64_t>(f.frame_index) * 2;
    f.left = ApplySensor(scene.sensor, photons[0], f.seed, stream);
    f.right = ApplySensor(scene.sensor, photons[1], f.seed, stream + 1);
  }
  return frames;
}

RenderedFrame RenderStereoFrame(const Scene& scene, uint64_t seed, int frame_index) {
  return std::move(RenderStillFrames(scene, {seed}, frame_index).front());
}

namespace {

// A 4 x 4 matrix written as 4 rows of 4 numbers.
Eigen::Matrix4d ReadMatrix4(const internal::YamlReader& r, const YAML::Node& m,
                            const std::string& key) {
  if (!m || !m.IsSequence() || m.size() != 4) r.Fail(m, key, "expected 4 rows of 4 numbers");
  Eigen::Matrix4d matrix;
  for (int row = 0; row < 4; ++row) {
    const std::vector<double> values = r.Numbers(m[row], key + "[" + std::to_string(row) + "]");
    if (values.size() != 4) r.Fail(m[row], key, "expected 4 rows of 4 numbers");
    for (int col = 0; col < 4; ++col) matrix(row, col) = values[col];
  }
  return matrix;
}

}  // namespace

RenderedFrame ReadRenderedFrame(const std::string& directory) {
  RenderedFrame frame;
  frame.left = ReadImage(directory + "/left.png");
  frame.right = ReadImage(directory + "/right.png");
  frame.rig = ReadStereoRig(directory + "/rig.yaml");
  frame.rectification = frame.rig.ComputeRectification();
  const std::string path = directory + "/truth.json";
  const YAML::Node truth =
      internal::ParseYamlText(internal::ReadTextFile(path, "truth file"), path);
  const internal::YamlReader r(path, directory);
  r.CheckKeys(truth, "",
              {"scene", "seed", "frame", "appearance", "pallet_present", "side",
               "camera_from_pallet", "position_mm", "yaw_deg", "pitch_deg", "roll_deg", "rectified",
               "face_corners_px", "face_corners_camera_m", "pockets", "rack"});
  if (const YAML::Node n = truth["scene"]) frame.scene_name = r.String(n, "scene");
  if (const YAML::Node n = truth["seed"]) frame.seed = static_cast<uint64_t>(r.Number(n, "seed"));
  if (const YAML::Node n = truth["frame"]) frame.frame_index = r.Integer(n, "frame");
  if (const YAML::Node n = truth["appearance"]) frame.appearance = r.String(n, "appearance");
  if (!truth["pallet_present"]) r.Missing(truth, "pallet_present");
  frame.pallet_present = r.Bool(truth["pallet_present"], "pallet_present");
  if (!truth["side"]) r.Missing(truth, "side");
  if (!ParsePalletSide(r.String(truth["side"], "side"), &frame.side)) {
    r.Fail(truth["side"], "side", "expected short or long");
  }
  if (frame.pallet_present) {
    frame.camera_from_pallet.matrix() =
        ReadMatrix4(r, truth["camera_from_pallet"], "camera_from_pallet");
  }
  if (const YAML::Node rack = truth["rack"]) {
    r.CheckKeys(rack, "rack", {"camera_from_beam", "edge_mm", "yaw_deg", "bay_width_mm"});
    frame.rack_present = true;
    frame.camera_from_beam.matrix() =
        ReadMatrix4(r, rack["camera_from_beam"], "rack.camera_from_beam");
    if (const YAML::Node n = rack["bay_width_mm"])
      frame.bay_width_m = r.Number(n, "rack.bay_width_mm") / 1000.0;
  }
  return frame;
}

std::string TruthJson(const RenderedFrame& frame) {
  auto matrix = [](JsonWriter* json, const Pose& pose) {
    json->BeginArray();
    const Eigen::Matrix4d m = pose.matrix();
    for (int r = 0; r < 4; ++r) json->Numbers({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
    json->EndArray();
  };
  JsonWriter json;
  auto point = [&json](const Eigen::Vector3d& p) { json.Numbers({p.x(), p.y(), p.z()}); };
  json.BeginObject();
  json.Key("scene").Value(frame.scene_name);
  json.Key("seed").Value(static_cast<unsigned long long>(frame.seed));
  json.Key("frame").Value(frame.frame_index);
  if (!frame.appearance.empty()) json.Key("appearance").Value(frame.appearance);
  json.Key("pallet_present").Value(frame.pallet_present);
  json.Key("side").Value(ToString(frame.side));
  if (frame.rack_present) {
    json.Key("rack").BeginObject();
    json.Key("camera_from_beam");
    matrix(&json, frame.camera_from_beam);
    json.Key("edge_mm");
    point(frame.camera_from_beam.translation() * 1000.0);
    json.Key("yaw_deg").Value(YawPitchRollFromRotation(frame.camera_from_beam.linear()).yaw_deg);
    json.Key("bay_width_mm").Value(frame.bay_width_m * 1000.0);
    json.EndObject();
  }
  if (!frame.pallet_present) {
    // No pallet: no pose, no face, no pockets.
    json.Key("camera_from_pallet").Null();
    json.Key("pockets").BeginArray().EndArray();
    json.EndObject();
    return json.str() + "\n";
  }
  json.Key("camera_from_pallet");
  matrix(&json, frame.camera_from_pallet);
  const YawPitchRoll angles = YawPitchRollFromRotation(frame.camera_from_pallet.linear());
  json.Key("position_mm");
  point(frame.camera_from_pallet.translation() * 1000.0);
  json.Key("yaw_deg").Value(angles.yaw_deg);
  json.Key("pitch_deg").Value(angles.pitch_deg);
  json.Key("roll_deg").Value(angles.roll_deg);
  json.Key("rectified").BeginObject();
  json.Key("focal_px").Value(frame.rectification.FocalPx());
  json.Key("cx_px").Value(frame.rectification.CxPx());
  json.Key("cy_px").Value(frame.rectification.CyPx());
  json.Key("baseline_m").Value(frame.rectification.BaselineM());
  json.EndObject();
  json.Key("face_corners_px").BeginArray();
  for (const cv::Point2d& c : frame.face_corners_px) json.Numbers({c.x, c.y});
  json.EndArray();
  json.Key("face_corners_camera_m").BeginArray();
  for (const Eigen::Vector3d& c : frame.face_corners_in_camera) point(c);
  json.EndArray();
  json.Key("pockets").BeginArray();
  for (const PocketTruth& pocket : frame.pockets) {
    json.BeginObject();
    json.Key("center_camera_m");
    point(pocket.center_in_camera);
    json.Key("corners_camera_m").BeginArray();
    for (const Eigen::Vector3d& c : pocket.corners_in_camera) point(c);
    json.EndArray();
    json.Key("corners_px").BeginArray();
    for (const cv::Point2d& c : pocket.corners_px) json.Numbers({c.x, c.y});
    json.EndArray();
    const cv::Rect2d& b = pocket.bounding_box_px;
    json.Key("rect_px").Numbers({b.x, b.y, b.width, b.height});
    json.Key("width_mm").Value(pocket.width_m * 1000.0);
    json.Key("height_mm").Value(pocket.height_m * 1000.0);
    json.Key("blocked").Value(pocket.blocked);
    json.EndObject();
  }
  json.EndArray();
  json.EndObject();
  return json.str() + "\n";
}

void WriteRenderedFrame(const RenderedFrame& frame, const std::string& directory) {
  std::error_code error;
  std::filesystem::create_directories(directory, error);
  if (error) throw InputError(directory + ": cannot create the directory: " + error.message());
  auto write_image = [&directory](const std::string& name, const cv::Mat& image) {
    const std::string path = directory + "/" + name;
    bool ok = false;
    try {
      ok = cv::imwrite(path, image);
    } catch (const cv::Exception& e) {
      ok = false;
    }
    if (!ok) throw InputError(path + ": cannot write the image");
  };
  write_image("left.png", frame.left);
  write_image("right.png", frame.right);
  write_image("truth_depth.tiff", frame.truth_depth_m);
  write_image("truth_disparity.tiff", frame.truth_disparity_px);
  write_image("truth_labels.png", frame.truth_labels);
  WriteStereoRig(directory + "/rig.yaml", frame.rig);
  const std::string truth_path = directory + "/truth.json";
  std::ofstream truth(truth_path);
  truth << TruthJson(frame);
  if (!truth) throw InputError(truth_path + ": cannot write");
}

}  // namespace pallet
