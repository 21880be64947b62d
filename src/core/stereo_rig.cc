#include "pallet/core/stereo_rig.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <opencv2/calib3d.hpp>

#include "file_storage.h"
#include "pallet/core/error.h"

namespace pallet {
namespace {

// The distortion vector lengths OpenCV's pinhole model accepts.
bool IsValidDistortionCount(size_t count) {
  return count == 0 || count == 4 || count == 5 || count == 8 || count == 12 || count == 14;
}

template <int M, int N>
bool AllFinite(const cv::Matx<double, M, N>& matrix) {
  for (int i = 0; i < M * N; ++i) {
    if (!std::isfinite(matrix.val[i])) return false;
  }
  return true;
}

bool AllFinite(const std::vector<double>& values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
}

std::string Describe(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

void CheckCamera(const CameraIntrinsics& camera, const std::string& name, cv::Size image_size) {
  const cv::Matx33d& K = camera.K;
  if (!AllFinite(K)) {
    throw std::invalid_argument("The " + name + " camera matrix holds a non-finite number.");
  }
  if (!AllFinite(camera.distortion)) {
    throw std::invalid_argument("The " + name + " distortion holds a non-finite number.");
  }
  if (!IsValidDistortionCount(camera.distortion.size())) {
    throw std::invalid_argument("The " + name + " camera has " +
                                std::to_string(camera.distortion.size()) +
                                " distortion coefficients; OpenCV takes 0, 4, 5, 8, 12 or 14.");
  }
  if (K(1, 0) != 0.0 || K(2, 0) != 0.0 || K(2, 1) != 0.0 || K(2, 2) != 1.0) {
    throw std::invalid_argument("The " + name +
                                " camera matrix is not of the form [fx s cx; 0 fy cy; 0 0 1].");
  }
  if (!(K(0, 0) > 0.0) || !(K(1, 1) > 0.0)) {
    throw std::invalid_argument("The " + name + " camera has a focal length that is not " +
                                "positive (fx " + Describe(K(0, 0)) + ", fy " + Describe(K(1, 1)) +
                                " px).");
  }
  const double cx = K(0, 2);
  const double cy = K(1, 2);
  if (cx < 0.0 || cx > image_size.width || cy < 0.0 || cy > image_size.height) {
    throw std::invalid_argument("The " + name + " principal point (" + Describe(cx) + ", " +
                                Describe(cy) + ") px lies outside the " +
                                std::to_string(image_size.width) + "x" +
                                std::to_string(image_size.height) + " image.");
  }
}

// Tolerance on |R^T R - I| and |det R - 1| for a rotation read from a file with 16 digits or
// computed by cv::Rodrigues.
constexpr double kRotationTolerance = 1e-6;

// stereoRectify's Q for a rectified pair whose left camera is K and whose right camera sits
// `baseline_m` along +x: Q * (u, v, d, 1) = (X, Y, Z, W) with X/W, Y/W, Z/W the point in the
// left camera. Unlike OpenCV's Q it also handles fx != fy (Q(1,1) = fx / fy).
cv::Matx44d DisparityToDepth(const cv::Matx33d& K, double baseline_m) {
  const double fx = K(0, 0);
  const double fy = K(1, 1);
  const double ratio = fx / fy;
  return cv::Matx44d(1.0, -K(0, 1) / fy, 0.0, -K(0, 2) + K(0, 1) * K(1, 2) / fy,  //
                     0.0, ratio, 0.0, -K(1, 2) * ratio,                           //
                     0.0, 0.0, 0.0, fx,                                           //
                     0.0, 0.0, 1.0 / baseline_m, 0.0);
}

cv::Matx34d ProjectionOf(const cv::Matx33d& K, double tx_px) {
  return cv::Matx34d(K(0, 0), K(0, 1), K(0, 2), tx_px,  //
                     K(1, 0), K(1, 1), K(1, 2), 0.0,    //
                     K(2, 0), K(2, 1), K(2, 2), 0.0);
}

// --- Reading -------------------------------------------------------------------------------

// No matrix of a rig file has more rows or columns (distortion vectors have up to 14).
constexpr int kMaxMatrixSide = 16;
// A rig file is a few kilobytes.
constexpr size_t kMaxRigFileBytes = 1 << 20;

class RigFileReader {
 public:
  RigFileReader(const YAML::Node& root, const std::string& path) : root_(root), path_(path) {}

  // `what` continues the sentence "<file>: key '<key>'", e.g. " is missing" or ": expected ...".
  [[noreturn]] void Fail(const std::string& key, const std::string& what) const {
    throw InputError(path_ + ": key '" + key + "'" + what);
  }

  YAML::Node Node(const std::string& key) const {
    const YAML::Node node = root_[key];
    if (!node || node.IsNull()) Fail(key, " is missing");
    return node;
  }

  // A matrix of doubles, written as an !!opencv-matrix map (rows, cols, dt, data).
  cv::Mat Matrix(const std::string& key) const {
    cv::Mat mat;
    std::string why;
    if (!internal::ReadStorageMatrix(Node(key), kMaxMatrixSide, &mat, &why)) Fail(key, why);
    return mat;
  }

  std::string SizeOf(const cv::Mat& mat) const {
    return std::to_string(mat.rows) + "x" + std::to_string(mat.cols);
  }

  cv::Matx33d Matrix33(const std::string& key) const {
    const cv::Mat mat = Matrix(key);
    if (mat.rows != 3 || mat.cols != 3) Fail(key, ": expected a 3x3 matrix, got " + SizeOf(mat));
    return cv::Matx33d(mat);
  }

  cv::Vec3d Vector3(const std::string& key) const {
    const cv::Mat mat = Matrix(key);
    if (mat.total() != 3 || (mat.rows != 1 && mat.cols != 1)) {
      Fail(key, ": expected a 3x1 or 1x3 vector, got " + SizeOf(mat));
    }
    return cv::Vec3d(mat.at<double>(0), mat.at<double>(1), mat.at<double>(2));
  }

  std::vector<double> Distortion(const std::string& key) const {
    const cv::Mat mat = Matrix(key);
    if (mat.empty()) return {};
    if ((mat.rows != 1 && mat.cols != 1) || !IsValidDistortionCount(mat.total())) {
      Fail(key,
           ": expected a 1xN or Nx1 vector with N in {0, 4, 5, 8, 12, 14}, got " + SizeOf(mat));
    }
    std::vector<double> values(mat.total());
    for (size_t i = 0; i < values.size(); ++i) values[i] = mat.at<double>(static_cast<int>(i));
    return values;
  }

  int PositiveInt(const std::string& key) const {
    double value = 0.0;
    if (!internal::ReadStorageNumber(Node(key), &value)) Fail(key, ": expected a positive integer");
    if (!std::isfinite(value)) Fail(key, " holds a non-finite number");
    if (value != std::floor(value) || value < 1.0 || value > 1e6) {
      Fail(key, ": expected a positive integer, got " + Describe(value));
    }
    return static_cast<int>(value);
  }

 private:
  const YAML::Node& root_;
  const std::string& path_;
};

cv::Mat RowOf(const std::vector<double>& values) {
  if (values.empty()) return cv::Mat();
  return cv::Mat(values, true).reshape(1, 1);
}

}  // namespace

void StereoRig::Check() const {
  if (image_size.width <= 0 || image_size.height <= 0) {
    throw std::invalid_argument("The image size " + std::to_string(image_size.width) + "x" +
                                std::to_string(image_size.height) + " is not positive.");
  }
  CheckCamera(left, "left", image_size);
  CheckCamera(right, "right", image_size);
  if (!AllFinite(R)) throw std::invalid_argument("The rotation R holds a non-finite number.");
  if (!AllFinite(T)) throw std::invalid_argument("The translation T holds a non-finite number.");
  const double orthonormality_error = cv::norm(R.t() * R - cv::Matx33d::eye(), cv::NORM_INF);
  const double det = cv::determinant(R);
  if (orthonormality_error > kRotationTolerance || std::abs(det - 1.0) > kRotationTolerance) {
    throw std::invalid_argument(
        "The rotation R is not orthonormal with determinant 1 (|R^T R - I| = " +
        Describe(orthonormality_error) + ", det " + Describe(det) + ").");
  }
  if (!(BaselineM() > 1e-9)) {
    throw std::invalid_argument("The baseline |T| is zero: the two cameras are at one place.");
  }
  // The whole product expects positive disparities: the right camera to the right (T.x < 0).
  if (!(T(0) < -0.5 * BaselineM())) {
    throw std::invalid_argument(
        "The right camera does not sit to the right of the left one (T = (" + Describe(T(0)) +
        ", " + Describe(T(1)) + ", " + Describe(T(2)) +
        ") m; expected about (-B, 0, 0)): are left and right swapped?");
  }
}

RigUnitCheck CheckRigUnits(const StereoRig& rig) {
  RigUnitCheck check;
  const double baseline_mm = cv::norm(rig.T) * 1000.0;
  std::ostringstream text;
  text.setf(std::ios::fixed);
  text.precision(3);
  if (baseline_mm < 1.0 || baseline_mm > 10000.0) {
    text << "the rig's baseline is " << baseline_mm << " mm, which no stereo camera has: T must be "
         << "in metres ("
         << (baseline_mm < 1.0 ? "was it given in kilometres, or scaled?"
                               : "was it given in millimetres?")
         << ")";
    check.error = text.str();
    return check;
  }
  if (baseline_mm < 20.0 || baseline_mm > 1000.0) {
    text << "the rig's baseline is " << baseline_mm << " mm, outside the 20-1000 mm of stereo "
         << "cameras for this work (a ZED's is 120 mm): is T in metres?";
    check.warnings.push_back(text.str());
  }
  const double width = rig.image_size.width;
  for (const CameraIntrinsics* camera : {&rig.left, &rig.right}) {
    const double f = camera->K(0, 0);
    if (width > 0 && (f < 0.2 * width || f > 5.0 * width)) {
      std::ostringstream w;
      w.setf(std::ios::fixed);
      w.precision(1);
      w << "the " << (camera == &rig.left ? "left" : "right") << " camera's focal length is " << f
        << " px for an image " << rig.image_size.width << " px wide (plausible: " << 0.2 * width
        << "-" << 5.0 * width << " px): is it in pixels, and for this image size?";
      check.warnings.push_back(w.str());
    }
  }
  return check;
}

bool StereoRig::IsRectified(double tolerance) const {
  const double scale = std::max(1.0, cv::norm(left.K, cv::NORM_INF));
  if (cv::norm(left.K - right.K, cv::NORM_INF) > tolerance * scale) return false;
  auto undistorted = [tolerance](const std::vector<double>& d) {
    return std::all_of(d.begin(), d.end(),
                       [tolerance](double v) { return std::abs(v) <= tolerance; });
  };
  if (!undistorted(left.distortion) || !undistorted(right.distortion)) return false;
  if (cv::norm(R - cv::Matx33d::eye(), cv::NORM_INF) > tolerance) return false;
  const double baseline = BaselineM();
  return T(0) < 0.0 && std::abs(T(1)) <= tolerance * baseline &&
         std::abs(T(2)) <= tolerance * baseline;
}

// cv::stereoRectify computes the new principal point from single-precision undistorted
// points, so even for a rig that needs no rectification its P1 differs from K (cx 650.3 comes
// back as 650.29998779...) and it makes fx = fy. A rig that IsRectified() therefore gets the
// exact identity rectification: R1 = R2 = I, P1 = [K | 0], P2 = [K | (-f*B, 0, 0)], and the Q of
// that pair (stereoRectify's Q for fx == fy, also correct for fx != fy).
Rectification StereoRig::ComputeRectification() const {
  Check();
  Rectification rect;
  if (IsRectified()) {
    const double baseline = BaselineM();
    rect.R1 = cv::Matx33d::eye();
    rect.R2 = cv::Matx33d::eye();
    rect.P1 = ProjectionOf(left.K, 0.0);
    rect.P2 = ProjectionOf(left.K, -left.K(0, 0) * baseline);
    rect.Q = DisparityToDepth(left.K, baseline);
    return rect;
  }
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(left.K, RowOf(left.distortion), right.K, RowOf(right.distortion), image_size, R,
                    T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, 0.0, image_size);
  R1.convertTo(R1, CV_64F);
  R2.convertTo(R2, CV_64F);
  P1.convertTo(P1, CV_64F);
  P2.convertTo(P2, CV_64F);
  Q.convertTo(Q, CV_64F);
  rect.R1 = cv::Matx33d(R1);
  rect.R2 = cv::Matx33d(R2);
  rect.P1 = cv::Matx34d(P1);
  rect.P2 = cv::Matx34d(P2);
  rect.Q = cv::Matx44d(Q);
  return rect;
}

// The principal point is the centre of the image in OpenCV's pixel convention (pixel centres
// at integer coordinates): ((width - 1) / 2, (height - 1) / 2).
StereoRig MakeRectifiedRig(cv::Size image_size, double focal_px, double baseline_m) {
  StereoRig rig;
  rig.image_size = image_size;
  rig.left.K = cv::Matx33d(focal_px, 0.0, 0.5 * (image_size.width - 1),   //
                           0.0, focal_px, 0.5 * (image_size.height - 1),  //
                           0.0, 0.0, 1.0);
  rig.right.K = rig.left.K;
  rig.R = cv::Matx33d::eye();
  rig.T = cv::Vec3d(-baseline_m, 0.0, 0.0);
  return rig;
}

StereoRig RectifiedRigOf(const StereoRig& rig) {
  const Rectification rect = rig.ComputeRectification();
  StereoRig rectified;
  rectified.image_size = rig.image_size;
  rectified.left.K = rect.P1.get_minor<3, 3>(0, 0);
  rectified.right.K = rect.P2.get_minor<3, 3>(0, 0);
  rectified.R = cv::Matx33d::eye();
  rectified.T = cv::Vec3d(-rect.BaselineM(), 0.0, 0.0);
  return rectified;
}

StereoRig ReadStereoRig(const std::string& path) {
  return ParseStereoRig(internal::ReadSmallFile(path, kMaxRigFileBytes), path);
}

StereoRig ParseStereoRig(const std::string& text, const std::string& source_name) {
  const YAML::Node root = internal::ParseStorageText(text, source_name);
  if (!root.IsMap()) {
    throw InputError(source_name +
                     ": expected a map of keys (image_width, M1, D1, ...) at the top");
  }
  const RigFileReader reader(root, source_name);
  StereoRig rig;
  rig.image_size.width = reader.PositiveInt("image_width");
  rig.image_size.height = reader.PositiveInt("image_height");
  rig.left.K = reader.Matrix33("M1");
  rig.left.distortion = reader.Distortion("D1");
  rig.right.K = reader.Matrix33("M2");
  rig.right.distortion = reader.Distortion("D2");
  rig.R = reader.Matrix33("R");
  rig.T = reader.Vector3("T");
  try {
    rig.Check();
  } catch (const std::invalid_argument& e) {
    throw InputError(source_name + ": the rig cannot be used: " + e.what());
  }
  return rig;
}

// Checks the rig first (std::invalid_argument for a rig that cannot be rectified), so a file
// that WriteStereoRig writes always reads back.
void WriteStereoRig(const std::string& path, const StereoRig& rig) {
  const Rectification rect = rig.ComputeRectification();
  // Opened once with the standard library first: cv::FileStorage would log an unwritable path
  // to stderr, and the library never prints.
  if (!std::ofstream(path, std::ios::trunc)) {
    throw InputError(path + ": cannot be written (no such folder, or no permission)");
  }
  try {
    cv::FileStorage storage(path, cv::FileStorage::WRITE);
    if (!storage.isOpened()) throw InputError(path + ": cannot be written");
    storage << "image_width" << rig.image_size.width;
    storage << "image_height" << rig.image_size.height;
    storage << "M1" << cv::Mat(rig.left.K);
    storage << "D1" << RowOf(rig.left.distortion);
    storage << "M2" << cv::Mat(rig.right.K);
    storage << "D2" << RowOf(rig.right.distortion);
    storage << "R" << cv::Mat(rig.R);
    storage << "T" << cv::Mat(rig.T);
    storage << "R1" << cv::Mat(rect.R1);
    storage << "R2" << cv::Mat(rect.R2);
    storage << "P1" << cv::Mat(rect.P1);
    storage << "P2" << cv::Mat(rect.P2);
    storage << "Q" << cv::Mat(rect.Q);
    storage.release();
  } catch (const cv::Exception& e) {
    throw InputError(path + ": cannot be written: " + e.err);
  }
}

}  // namespace pallet
