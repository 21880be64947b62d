// Uses the installed localizer as a truck integrator would, linking only PalletLocalizer::pallet:
// reads a rendered frame's images and rig from the directory given, localises the short side and
// checks the pose against the true position in truth.txt; also a rig round trip through its file.
#include <cmath>
#include <cstdio>
#include <string>

#include <pallet/core/image_io.h>
#include <pallet/core/stereo_rig.h>
#include <pallet/locate/localizer.h>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: truck DIRECTORY\n");
    return 2;
  }
  const std::string directory = argv[1];
  const pallet::StereoRig rig = pallet::ReadStereoRig(directory + "/rig.yaml");
  const cv::Mat left = pallet::ReadImage(directory + "/left.png");
  const cv::Mat right = pallet::ReadImage(directory + "/right.png");
  Eigen::Vector3d truth;
  const std::string truth_path = directory + "/truth.txt";
  std::FILE* file = std::fopen(truth_path.c_str(), "r");
  if (file == nullptr ||
      std::fscanf(file, "%lf %lf %lf", &truth.x(), &truth.y(), &truth.z()) != 3) {
    std::printf("cannot read %s\n", truth_path.c_str());
    return 1;
  }
  std::fclose(file);

  const pallet::Localizer localizer(rig);
  const pallet::LocalizeResult result = localizer.Localize(left, right, pallet::PalletSide::kShort);
  if (result.status != pallet::Status::kFound) {
    std::printf("not found: %s\n", result.message.c_str());
    return 1;
  }
  const Eigen::Vector3d error =
      (result.pallets[0].camera_from_pallet.translation() - truth) * 1000.0;
  std::printf("found at %.1f mm, error %.2f %.2f %.2f mm\n",
              result.pallets[0].camera_from_pallet.translation().z() * 1000.0, error.x(), error.y(),
              error.z());
  if (error.cwiseAbs().maxCoeff() > 1.0) return 1;

  const std::string rig_path = directory + "/rig_copy.yaml";
  pallet::WriteStereoRig(rig_path, rig);
  const pallet::StereoRig back = pallet::ReadStereoRig(rig_path);
  if (std::abs(back.BaselineM() - rig.BaselineM()) > 1e-12) return 1;
  return 0;
}
