#include "pallet/core/status.h"

namespace pallet {

const char* ToString(Status status) {
  switch (status) {
    case Status::kFound:
      return "found";
    case Status::kNoPallet:
      return "no_pallet";
    case Status::kPocketBlocked:
      return "pocket_blocked";
    case Status::kOutsideEnvelope:
      return "outside_envelope";
    case Status::kLowConfidence:
      return "low_confidence";
    case Status::kBadInput:
      return "bad_input";
    case Status::kNoRack:
      return "no_rack";
  }
  return "unknown";
}

}  // namespace pallet
