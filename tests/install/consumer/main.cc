// Uses the installed headers and library as a truck integrator would: renders the nominal short
// side, localises it with Localizer, and checks the pose against the render's truth; also a rig
// round trip through its file.
#include <cmath>
#include <cstdio>

#include <pallet/core/stereo_rig.h>
#include <pallet/locate/localizer.h>
#include <pallet/synth/renderer.h>
#include <pallet/synth/scene.h>

int main(int argc, char** argv) {
  const pallet::Scene scene = pallet::ParseScene(
      "name: consumer\n"
      "rig: {width: 1280, height: 720, focal_px: 700, baseline_mm: 120}\n"
      "camera: {supersampling: 1}\n"
      "pallet: {side: short, position_mm: [12, -8, 960], material: wood_new}\n"
      "lights:\n"
      "  - {name: lamp, position_mm: [250, -150, 0], intensity: 2500}\n"
      "ambient: 150\n",
      "consumer", ".");
  const pallet::RenderedFrame frame = pallet::RenderStereoFrame(scene, 3);
  const pallet::Localizer localizer(frame.rig);
  const pallet::LocalizeResult result =
      localizer.Localize(frame.left, frame.right, pallet::PalletSide::kShort);
  if (result.status != pallet::Status::kFound) {
    std::printf("not found: %s\n", result.message.c_str());
    return 1;
  }
  const Eigen::Vector3d error = (result.pallets[0].camera_from_pallet.translation() -
                                 frame.camera_from_pallet.translation()) *
                                1000.0;
  std::printf("found at %.1f mm, error %.2f %.2f %.2f mm\n",
              result.pallets[0].camera_from_pallet.translation().z() * 1000.0, error.x(), error.y(),
              error.z());
  if (error.cwiseAbs().maxCoeff() > 1.0) return 1;

  if (argc > 1) {
    pallet::WriteStereoRig(argv[1], frame.rig);
    const pallet::StereoRig back = pallet::ReadStereoRig(argv[1]);
    if (std::abs(back.BaselineM() - frame.rig.BaselineM()) > 1e-12) return 1;
  }
  return 0;
}
