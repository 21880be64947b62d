#include "pallet/locate/fork_adjustment.h"

#include <cmath>

#include "pallet/locate/localizer.h"

namespace pallet {

ForkAdjustment ComputeForkAdjustment(const Pose& truck_from_camera, const Pose& camera_from_pallet,
                                     const Eigen::Vector3d& pocket_entry_m) {
  ForkAdjustment adjustment;
  const Eigen::Vector3d entry = truck_from_camera * pocket_entry_m;
  adjustment.travel_mm = entry.x() * 1e3;
  adjustment.side_shift_mm = entry.y() * 1e3;
  adjustment.lift_mm = entry.z() * 1e3;
  // The pallet's z (into the pockets) in the truck frame, its heading about the truck's z.
  const Eigen::Vector3d into =
      truck_from_camera.linear() * camera_from_pallet.linear() * Eigen::Vector3d::UnitZ();
  adjustment.yaw_deg = std::atan2(into.y(), into.x()) * 180.0 / M_PI;
  return adjustment;
}

ForkAdjustment ComputeForkAdjustment(const Pose& truck_from_camera, const PalletEstimate& pallet) {
  const Eigen::Vector3d entry = (pallet.pockets[0].center_m + pallet.pockets[1].center_m) / 2;
  return ComputeForkAdjustment(truck_from_camera, pallet.camera_from_pallet, entry);
}

}  // namespace pallet
