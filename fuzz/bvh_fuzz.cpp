// libFuzzer target for the BVH reader: any input must read or throw quadmotion::Error.
//   make fuzz && ./build-fuzz/fuzz/fuzz_bvh ../shared/data/dog-mann/bvh ../shared/data/human-cmu-bvh
//       -max_total_time=120 -rss_limit_mb=4096
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const quadmotion::Motion m = quadmotion::io::read_bvh_text(text, "fuzz.bvh");
    m.validate();
  } catch (const quadmotion::Error&) {
  }
  return 0;
}
