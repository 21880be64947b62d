#include "pallet/core/envelope.h"

#include <cmath>
#include <stdexcept>

#include "require.h"

namespace pallet {

void EnvelopeOptions::Check() const {
  auto distance = [](double mm) { return std::isfinite(mm) && mm > 0 && mm <= 100000; };
  auto offset = [](double v) { return std::isfinite(v) && v >= 0; };
  Require(distance(nominal_distance_short_mm) && distance(nominal_distance_long_mm),
          "envelope: the nominal distances must be in (0, 100000] mm");
  Require(offset(misplacement_lateral_mm) && offset(misplacement_vertical_mm) &&
              offset(misplacement_depth_mm) && offset(truck_travel_mm) &&
              offset(truck_side_shift_mm),
          "envelope: the misplacements and the truck's errors must be finite and not negative");
  Require(offset(truck_rotation_deg) && offset(pallet_yaw_deg) &&
              truck_rotation_deg + pallet_yaw_deg < 45,
          "envelope: the yaws must be finite, not negative and below 45 deg together");
  Require(std::isfinite(beam_setback_mm), "envelope: beam_setback_mm must be finite");
}

}  // namespace pallet
