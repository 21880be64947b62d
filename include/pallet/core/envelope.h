#pragma once

#include "pallet/model/eur_pallet.h"

namespace pallet {

// The operating envelope of SPEC §4 (thesis tables 1.1-1.5): where the pallet's face is expected
// and how far it and the truck may be off: the pipeline's option (LocalizerOptions::envelope),
// from which the stereo stage's search window, the template's search, the window check's
// placements and the localizer's outside_envelope verdict are computed.
struct EnvelopeOptions {
  double nominal_distance_short_mm = 950.0;
  double nominal_distance_long_mm = 1350.0;
  // Pallet misplacement in the rack, +/-.
  double misplacement_lateral_mm = 25.0;
  double misplacement_vertical_mm = 20.0;
  double misplacement_depth_mm = 20.0;
  // Forklift positioning error, +/-.
  double truck_travel_mm = 10.0;
  double truck_side_shift_mm = 5.0;
  double truck_rotation_deg = 0.05;
  // Yaw of a pallet placed by a person, +/-.
  double pallet_yaw_deg = 3.0;
  // The slot (SPEC §1): the rack's front beam's face this far behind the pallet's face (the
  // pallet overhangs the beam), its top where the pallet's underside is.
  double beam_setback_mm = 50.0;

  double NominalDistanceMm(PalletSide side) const {
    return side == PalletSide::kShort ? nominal_distance_short_mm : nominal_distance_long_mm;
  }
  // The largest offsets from the nominal pose inside the envelope.
  double MaxLateralMm() const { return misplacement_lateral_mm + truck_side_shift_mm; }
  double MaxVerticalMm() const { return misplacement_vertical_mm; }
  double MaxDepthMm() const { return misplacement_depth_mm + truck_travel_mm; }
  // The face's largest yaw seen from the camera: the pallet's own and the truck's rotation.
  double MaxYawDeg() const { return pallet_yaw_deg + truck_rotation_deg; }
  // Distances positive, offsets and the yaw not negative, all finite (std::invalid_argument).
  void Check() const;
};

}  // namespace pallet
