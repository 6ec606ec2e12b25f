// libFuzzer target for the pickle reader behind the DeepLabCut .h5 column labels:
//   make fuzz && ./build-fuzz/fuzz/fuzz_pickle -max_total_time=60
// Any input must parse or throw quadmotion::FormatError; nothing else (no crash, no hang).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "io/pickle.hpp"
#include "quadmotion/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    quadmotion::io::detail::unpickle(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz");
  } catch (const quadmotion::FormatError&) {
  }
  return 0;
}
