// libFuzzer target of the C3D reader: any input must read or throw quadmotion::Error.
//   make fuzz && ./build-fuzz/fuzz/fuzz_c3d -max_len=300000 ../shared/data/c3d/... -max_total_time=120
#include <cstddef>
#include <cstdint>
#include <span>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    quadmotion::io::Warnings warnings;
    const auto motion = quadmotion::io::read_c3d_bytes(
        std::span<const std::byte>(reinterpret_cast<const std::byte*>(data), size), "fuzz.c3d", &warnings);
    (void)motion;
  } catch (const quadmotion::Error&) {
    // rejected with a message: fine
  }
  return 0;
}
