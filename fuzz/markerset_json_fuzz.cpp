// libFuzzer target for marker-set JSON: any input must parse or throw quadmotion::Error, and a
// parsed set must survive its own to_json() round trip.
//   make fuzz && ./build-fuzz/fuzz/fuzz_markerset_json fuzz/corpus/markerset_json -max_total_time=60
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "quadmotion/error.hpp"
#include "quadmotion/markerset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  quadmotion::MarkerSet set;
  try {
    set = quadmotion::MarkerSet::from_json(text, "fuzz.json");
  } catch (const quadmotion::Error&) {
    return 0;
  }
  const quadmotion::MarkerSet again = quadmotion::MarkerSet::from_json(set.to_json(), "round trip");
  if (again.markers != set.markers || again.edges != set.edges || again.up != set.up) std::abort();
  return 0;
}
