#pragma once

// The locate pipeline's last stage: the motion of the forks that brings them to a found pallet's
// pockets, in the truck's frame.
#include <Eigen/Core>

#include "pallet/core/pose.h"

namespace pallet {

// The truck frame of a truck_from_camera extrinsic: x forward (the forks' travel), y to the left
// (side shift), z up (lift), its origin the forks' reference point (where the extrinsic puts it).
// The fork adjustment is the motion, in that frame, that brings the reference point to the
// entry of the pockets: the point midway between the two pocket centres, on the face; and the
// yaw that aligns the forks with the pockets (positive turns the forks to the left, about z).
struct ForkAdjustment {
  double side_shift_mm = 0.0;
  double lift_mm = 0.0;
  double travel_mm = 0.0;
  double yaw_deg = 0.0;
};

// `pocket_entry_m`: the point midway between the pockets' centres on the face, camera frame.
ForkAdjustment ComputeForkAdjustment(const Pose& truck_from_camera, const Pose& camera_from_pallet,
                                     const Eigen::Vector3d& pocket_entry_m);

}  // namespace pallet
