// libFuzzer target for the 2D keypoint CSV readers, built twice (fuzz/CMakeLists.txt):
//   fuzz_dlc_csv  (QUADMOTION_FUZZ_FORMAT=kDlc): DeepLabCut CSV, labelled and prediction layouts,
//                 multi-animal headers; seeds fuzz/corpus/dlc_csv ../shared/data/horse-dlc
//   fuzz_csv2d    (QUADMOTION_FUZZ_FORMAT=kCsv2d): generic 2D CSV (<name>_x, <name>_y columns);
//                 seeds fuzz/corpus/csv2d
// Any input must read or throw quadmotion::Error.
//   make fuzz && ./build-fuzz/fuzz/fuzz_dlc_csv fuzz/corpus/dlc_csv -max_total_time=60
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    quadmotion::io::Read2DOptions options;
    options.format = quadmotion::io::Format::QUADMOTION_FUZZ_FORMAT;
    const quadmotion::Track2D t = quadmotion::io::read_track2d_text(text, "fuzz.csv", options);
    t.validate();
  } catch (const quadmotion::Error&) {
  }
  return 0;
}
