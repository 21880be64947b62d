// Renders the nominal short side with the installed renderer and writes the frame (left.png,
// right.png, rig.yaml, truth.json) into the directory given, with the pallet's true position in
// metres in truth.txt for the truck program.
#include <cstdio>

#include <pallet/synth/renderer.h>
#include <pallet/synth/scene.h>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: render_frame DIRECTORY\n");
    return 2;
  }
  const std::string directory = argv[1];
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
  pallet::WriteRenderedFrame(frame, directory);
  const std::string truth_path = directory + "/truth.txt";
  std::FILE* truth = std::fopen(truth_path.c_str(), "w");
  if (truth == nullptr) return 1;
  const Eigen::Vector3d t = frame.camera_from_pallet.translation();
  std::fprintf(truth, "%.9f %.9f %.9f\n", t.x(), t.y(), t.z());
  return std::fclose(truth) == 0 ? 0 : 1;
}
