// What the localizer reports: the fork adjustment, the JSON, the overlay picture.
#include "pallet/locate/report.h"

#include <cmath>
#include <cstdio>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "../core/file_storage.h"
#include "../core/grey_scale.h"
#include "../core/json_writer.h"
#include "pallet/core/error.h"
#include "pallet/core/image_io.h"

namespace pallet {
namespace {

std::vector<double> Mm(const Eigen::Vector3d& metres) {
  return {metres.x() * 1e3, metres.y() * 1e3, metres.z() * 1e3};
}

// camera_from_pallet (4x4), position_mm, offset_from_expected_mm (when given) and the angles.
void WritePose(JsonWriter* json, const Pose& pose, const Eigen::Vector3d* offset_m,
               const YawPitchRoll& angles) {
  json->Key("camera_from_pallet").BeginArray();
  const Eigen::Matrix4d m = pose.matrix();
  for (int r = 0; r < 4; ++r) json->Numbers({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  json->EndArray();
  json->Key("position_mm").Numbers(Mm(pose.translation()));
  if (offset_m) json->Key("offset_from_expected_mm").Numbers(Mm(*offset_m));
  json->Key("yaw_deg").Value(angles.yaw_deg);
  json->Key("pitch_deg").Value(angles.pitch_deg);
  json->Key("roll_deg").Value(angles.roll_deg);
}

// The 1-sigma of each axis (from the covariance's diagonal) and the covariance: x y z [m], the
// rotation vector in the pallet frame [rad] (about x: pitch, y: yaw, z: roll).
void WriteUncertainty(JsonWriter* json, const Eigen::Matrix<double, 6, 6>& covariance) {
  const Eigen::Matrix<double, 6, 1> variances = covariance.diagonal();
  json->Key("sigma").BeginObject();
  json->Key("x_mm").Value(std::sqrt(variances(0)) * 1e3);
  json->Key("y_mm").Value(std::sqrt(variances(1)) * 1e3);
  json->Key("z_mm").Value(std::sqrt(variances(2)) * 1e3);
  json->Key("yaw_deg").Value(std::sqrt(variances(4)) * 180.0 / M_PI);
  json->Key("pitch_deg").Value(std::sqrt(variances(3)) * 180.0 / M_PI);
  json->Key("roll_deg").Value(std::sqrt(variances(5)) * 180.0 / M_PI);
  json->EndObject();
  json->Key("covariance").BeginArray();
  for (int r = 0; r < 6; ++r) {
    std::vector<double> row(6);
    for (int c = 0; c < 6; ++c) row[c] = covariance(r, c);
    json->Numbers(row);
  }
  json->EndArray();
}

}  // namespace

Pose ReadTruckFromCamera(const std::string& path) {
  constexpr size_t kMaxFileBytes = 1 << 20;  // the file is a few hundred bytes
  return ParseTruckFromCamera(internal::ReadSmallFile(path, kMaxFileBytes), path);
}

Pose ParseTruckFromCamera(const std::string& text, const std::string& source_name) {
  const YAML::Node root = internal::ParseStorageText(text, source_name);
  if (!root.IsMap() || !root["truck_from_camera"]) {
    throw InputError(source_name + ": no key 'truck_from_camera' (a 4x4 matrix)");
  }
  const YAML::Node node = root["truck_from_camera"];
  cv::Mat m;
  std::string why;
  if (!internal::ReadStorageMatrix(node, 4, &m, &why)) {
    throw InputError(source_name + ": key 'truck_from_camera'" + why);
  }
  if (m.rows != 4 || m.cols != 4) {
    throw InputError(source_name + ": truck_from_camera must be a 4x4 matrix");
  }
  Eigen::Matrix4d e;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) e(r, c) = m.at<double>(r, c);
  const Eigen::Matrix3d rotation = e.topLeftCorner<3, 3>();
  if ((rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
      rotation.determinant() < 0) {
    throw InputError(source_name + ": truck_from_camera's rotation is not orthonormal");
  }
  if (e.row(3).head<3>().norm() > 1e-9 || std::abs(e(3, 3) - 1.0) > 1e-9) {
    throw InputError(source_name + ": truck_from_camera's last row must be 0 0 0 1");
  }
  Pose pose = Pose::Identity();
  pose.linear() = rotation;
  pose.translation() = e.topRightCorner<3, 1>();
  return pose;
}

std::string LocalizeJson(const LocalizeResult& result, const Pose* truck_from_camera) {
  JsonWriter json;
  json.BeginObject();
  json.Key("status").Value(ToString(result.status));
  json.Key("message").Value(result.message);
  json.Key("side").Value(ToString(result.side));
  json.Key("expected_face_center_mm").Numbers(Mm(result.expected_face_center_m));
  WriteCameraHint(json, result.camera_hint);
  if (result.window_check.ran) {
    // What the frame showed of the window when no pallet face was found (sample blocks).
    const WindowCheckResult& c = result.window_check;
    json.Key("window_check").BeginObject();
    json.Key("verdict").Value(c.verdict ? ToString(*c.verdict) : "ok");
    json.Key("samples").Value(c.samples);
    json.Key("measured_share").Value(c.measured_share);
    json.Key("textureless_share").Value(c.textureless_share);
    json.Key("pocket_edges_seen").Value(c.pocket_edges_seen);
    json.Key("ruled_out_by_edges").Value(c.ruled_out_by_edges);
    json.Key("textured").Value(c.textured).Key("dense_valid").Value(c.dense_valid);
    json.Key("matched_nearer").Value(c.matched_nearer);
    json.Key("matched_farther").Value(c.matched_farther);
    json.Key("lost_in_range").Value(c.lost_in_range);
    json.Key("fault_searched").Value(c.fault_searched);
    json.Key("fault_matched").Value(c.fault_matched);
    json.Key("fault_negative").Value(c.fault_negative);
    json.Key("identical").Value(c.identical);
    json.Key("row_offset_px").Value(c.row_offset_px);
    json.Key("right_mean_grey").Value(c.right_mean_grey);
    json.Key("right_stddev_grey").Value(c.right_stddev_grey);
    json.EndObject();
  }
  json.Key("pallets").BeginArray();
  for (const PalletEstimate& p : result.pallets) {
    json.BeginObject();
    WritePose(&json, p.camera_from_pallet, &p.offset_from_expected_m, p.angles);
    WriteUncertainty(&json, p.covariance);
    json.Key("score").Value(p.score);
    json.Key("coarse_only").Value(p.coarse_only);
    json.Key("pockets").BeginArray();
    for (const PocketEstimate& pocket : p.pockets) {
      json.BeginObject();
      json.Key("center_mm").Numbers(Mm(pocket.center_m));
      json.Key("width_mm").Value(pocket.width_m * 1e3);
      json.Key("height_mm").Value(pocket.height_m * 1e3);
      json.Key("blocked").Value(pocket.blocked);
      json.EndObject();
    }
    json.EndArray();
    if (p.fork_adjustment || truck_from_camera) {
      const ForkAdjustment f =
          p.fork_adjustment ? *p.fork_adjustment : ComputeForkAdjustment(*truck_from_camera, p);
      json.Key("fork_adjustment").BeginObject();
      json.Key("side_shift_mm").Value(f.side_shift_mm);
      json.Key("lift_mm").Value(f.lift_mm);
      json.Key("travel_mm").Value(f.travel_mm);
      json.Key("yaw_deg").Value(f.yaw_deg);
      json.EndObject();
    }
    json.EndObject();
  }
  json.EndArray();
  json.Key("timing_ms").BeginObject();
  for (const auto& [stage, ms] : result.timings.stages_ms) json.Key(stage).Value(ms);
  json.Key("total").Value(result.timings.TotalMs());
  json.EndObject();
  json.EndObject();
  return json.str();
}

std::string FilteredPoseJson(const FilteredPose& f) {
  JsonWriter json;
  json.BeginObject();
  json.Key("valid").Value(f.valid);
  if (f.valid) {
    WritePose(&json, f.camera_from_pallet, nullptr, f.angles);
    WriteUncertainty(&json, f.covariance);
  }
  json.Key("frames_used").Value(f.frames_used);
  json.Key("frame_used").Value(f.frame_used);
  json.Key("outlier").Value(f.outlier);
  json.Key("restarted").Value(f.restarted);
  json.Key("event").Value(f.event);
  json.EndObject();
  return json.str();
}

cv::Mat RectifiedLeftImage(const StereoRig& rig, const cv::Mat& left) {
  if (rig.IsRectified()) return left.clone();
  const Rectification r = rig.ComputeRectification();
  cv::Mat map_x, map_y, out;
  cv::initUndistortRectifyMap(rig.left.K, rig.left.distortion, r.R1, r.P1, rig.image_size, CV_32FC1,
                              map_x, map_y);
  cv::remap(left, out, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  return out;
}

cv::Mat DrawOverlay(const cv::Mat& rectified_left, const LocalizeResult& result,
                    const Rectification& rectification, const EurPalletModel& model) {
  cv::Mat grey = ToGreyFloat(rectified_left);
  double lo = 0, hi = 0;
  cv::minMaxLoc(grey, &lo, &hi);
  cv::Mat picture;
  cv::cvtColor(StretchToEightBit(grey, lo, hi), picture, cv::COLOR_GRAY2BGR);
  const double f = rectification.FocalPx(), fy = rectification.P1(1, 1);
  const double cx = rectification.CxPx(), cy = rectification.CyPx();
  auto project = [&](const Eigen::Vector3d& p) {
    return cv::Point2d(cx + f * p.x() / p.z(), cy + fy * p.y() / p.z());
  };
  const int thick = std::max(1, picture.cols / 640);
  const cv::Rect window = result.diagnostics.window.roi_px;
  if (window.area() > 0) cv::rectangle(picture, window, cv::Scalar(255, 255, 255), thick);

  if (!result.pallets.empty()) {
    const PalletEstimate& p = result.pallets[0];
    const PalletFace& face = model.Face(result.side);
    const bool found = result.status == Status::kFound;
    const cv::Scalar face_colour = found ? cv::Scalar(0, 220, 0) : cv::Scalar(0, 160, 255);
    auto draw_rect = [&](const FaceRect& r, const cv::Scalar& colour, int width) {
      std::vector<cv::Point> polygon;
      for (const auto& c :
           {Eigen::Vector3d(r.x_min, r.y_min, 0), Eigen::Vector3d(r.x_max, r.y_min, 0),
            Eigen::Vector3d(r.x_max, r.y_max, 0), Eigen::Vector3d(r.x_min, r.y_max, 0)}) {
        const Eigen::Vector3d q = p.camera_from_pallet * c;
        if (q.z() <= 0) return;
        const cv::Point2d uv = project(q);
        polygon.emplace_back(static_cast<int>(std::lround(uv.x)),
                             static_cast<int>(std::lround(uv.y)));
      }
      cv::polylines(picture, polygon, true, colour, width, cv::LINE_AA);
    };
    for (const FaceRect& r : face.solid_rects) draw_rect(r, face_colour, 1);
    draw_rect(face.bounds, face_colour, thick);
    for (int k = 0; k < 2; ++k) {
      draw_rect(face.pockets[k],
                p.pockets[k].blocked ? cv::Scalar(0, 0, 255) : cv::Scalar(255, 255, 0), thick + 1);
    }
    for (const cv::Point2f& e : result.diagnostics.edge_points_px) {
      cv::circle(picture, e, 1, cv::Scalar(0, 255, 255), cv::FILLED);
    }
    // Axes, 100 mm: x red, y green, z blue.
    const Eigen::Vector3d o = p.camera_from_pallet.translation();
    const cv::Scalar colours[3] = {cv::Scalar(0, 0, 255), cv::Scalar(0, 255, 0),
                                   cv::Scalar(255, 0, 0)};
    for (int a = 0; a < 3; ++a) {
      const Eigen::Vector3d end = p.camera_from_pallet * (0.1 * Eigen::Vector3d::Unit(a));
      if (o.z() > 0 && end.z() > 0) {
        cv::arrowedLine(picture, project(o), project(end), colours[a], thick + 1, cv::LINE_AA, 0,
                        0.15);
      }
    }
  }

  // The window's disparity, colour-mapped, in the top-left corner.
  if (!result.diagnostics.disparity_px.empty() &&
      result.diagnostics.window.max_disparity_px > result.diagnostics.window.min_disparity_px) {
    const double d_lo = result.diagnostics.window.min_disparity_px,
                 d_hi = result.diagnostics.window.max_disparity_px;
    cv::Mat colour;
    cv::applyColorMap(StretchToEightBit(result.diagnostics.disparity_px, d_lo, d_hi), colour,
                      cv::COLORMAP_TURBO);
    colour.setTo(cv::Scalar(0, 0, 0),
                 result.diagnostics.disparity_px != result.diagnostics.disparity_px);
    const double s = std::min(1.0, 0.4 * picture.cols / colour.cols);
    cv::Mat inset;
    cv::resize(colour, inset, cv::Size(), s, s, cv::INTER_AREA);
    const int top = std::max(0, picture.rows / 24 + 10);
    if (inset.cols + 10 <= picture.cols && top + inset.rows <= picture.rows) {
      const cv::Rect where(10, top, inset.cols, inset.rows);
      inset.copyTo(picture(where));
      cv::rectangle(picture, where, cv::Scalar(255, 255, 255), 1);
    }
  }

  char line[256];
  if (!result.pallets.empty()) {
    const PalletEstimate& p = result.pallets[0];
    const Eigen::Vector3d t = p.camera_from_pallet.translation() * 1e3;
    std::snprintf(line, sizeof(line), "%s  x %.1f y %.1f z %.1f mm  yaw %.2f deg  score %.2f",
                  ToString(result.status), t.x(), t.y(), t.z(), p.angles.yaw_deg, p.score);
  } else {
    std::snprintf(line, sizeof(line), "%s", ToString(result.status));
  }
  const double font = picture.rows / 1200.0 + 0.3;
  cv::putText(picture, line, cv::Point(10, picture.rows / 24), cv::FONT_HERSHEY_SIMPLEX, font,
              cv::Scalar(0, 0, 0), thick + 2, cv::LINE_AA);
  cv::putText(picture, line, cv::Point(10, picture.rows / 24), cv::FONT_HERSHEY_SIMPLEX, font,
              cv::Scalar(255, 255, 255), thick, cv::LINE_AA);
  return picture;
}

}  // namespace pallet
