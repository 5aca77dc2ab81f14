#include "replay/refusals.h"

#include <string>

namespace es {

const char* name(Refusal reason) {
  switch (reason) {
    case Refusal::kFraming: return "framing";
    case Refusal::kOversized: return "oversized";
    case Refusal::kUnparsable: return "unparsable";
    case Refusal::kWrongBody: return "wrong_body";
    case Refusal::kNoHello: return "no_hello";
    case Refusal::kIncompatible: return "incompatible";
    case Refusal::kBadBatch: return "bad_batch";
    case Refusal::kOutOfOrder: return "out_of_order";
    case Refusal::kWindowFull: return "window_full";
    case Refusal::kBadRequest: return "bad_request";
    case Refusal::kQueueFull: return "queue_full";
  }
  return "unknown";
}

void RefusalCounts::save(BinaryWriter& w) const {
  w.pod<uint32_t>(kRefusalKinds);
  w.pod<uint64_t>(total);
  for (uint64_t c : by_reason) w.pod<uint64_t>(c);
}

void RefusalCounts::load(BinaryReader& r) {
  const auto kinds = r.pod<uint32_t>("refusal kinds");
  if (kinds != kRefusalKinds)
    r.fail("snapshot counts " + std::to_string(kinds) + " refusal reasons, this build " +
           std::to_string(kRefusalKinds));
  total = r.pod<uint64_t>("refusals");
  for (uint64_t& c : by_reason) c = r.pod<uint64_t>("refusal count");
}

}  // namespace es
