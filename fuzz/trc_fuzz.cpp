// libFuzzer target for the TRC reader: any input must read or throw quadmotion::Error.
//   make fuzz && ./build-fuzz/fuzz/fuzz_trc fuzz/corpus/trc -max_total_time=60
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const quadmotion::Motion m = quadmotion::io::read_trc_text(text, "fuzz.trc");
    m.validate();
  } catch (const quadmotion::Error&) {
  }
  return 0;
}
