// libFuzzer target for the marker CSV reader: any input must read or throw quadmotion::Error.
//   make fuzz && ./build-fuzz/fuzz/fuzz_marker_csv fuzz/corpus/marker_csv ../shared/data/horse-vhdc
//       -max_total_time=60     (one command)
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    // A rate for files without a Time column, as the CLI's --fps gives one.
    quadmotion::io::ReadOptions options;
    options.fps = 60.0;
    const quadmotion::Motion m = quadmotion::io::read_marker_csv_text(text, "fuzz.csv", options);
    m.validate();
  } catch (const quadmotion::Error&) {
  }
  return 0;
}
