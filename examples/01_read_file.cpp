// Example 1: read a motion file and look at it.
//
//   ./build/examples/01_read_file [FILE]
//
// Any 3D format quadmotion reads (C3D, BVH, TRC, marker CSV, dog joint text) comes back as one
// Motion: frames x markers x 3 floats in millimetres, Z up, NaN for a missing marker, with its
// frame rate. Without FILE it reads a VHDC trial from ../shared/data, or, when that folder is
// absent, writes a synthetic walk to a marker CSV in the temp folder and reads that back.
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>

#include "quadmotion/io.hpp"
#include "quadmotion/synth.hpp"

namespace fs = std::filesystem;
namespace qm = quadmotion;

static fs::path default_file() {
  const fs::path vhdc = fs::path(QUADMOTION_SHARED_DATA) / "horse-vhdc" / "Horse1_M1_walk1_kinematics.csv";
  if (fs::exists(vhdc)) return vhdc;
  qm::synth::SynthOptions o;
  o.markerset = "horse-vhdc";
  o.seconds = 5.0;
  const fs::path out = fs::temp_directory_path() / "quadmotion_example_walk.csv";
  qm::io::write_marker_csv(qm::synth::generate_trial(o, 0, qm::synth::Gait::kWalk, 1).motion, out);
  return out;
}

int main(int argc, char** argv) try {
  const fs::path file = argc > 1 ? fs::path(argv[1]) : default_file();
  qm::io::Warnings warnings;  // a reader reports what it repaired or ignored here
  const qm::Motion motion = qm::io::read_motion(file, {}, &warnings);

  std::printf("%s: %s, %lld frames at %.1f Hz (%.2f s), %d markers, %.1f%% samples missing\n",
              file.filename().c_str(), qm::io::format_name(qm::io::detect_format(file)).c_str(),
              static_cast<long long>(motion.num_frames), motion.fps, motion.duration(), motion.num_markers(),
              100.0 * motion.missing_fraction());
  for (const auto& w : warnings) std::printf("  warning: %s\n", w.c_str());

  // Per marker: the range of its height (Z) over the trial; a hoof lifts, the withers bounce.
  for (int m = 0; m < motion.num_markers(); ++m) {
    float lo = INFINITY, hi = -INFINITY;
    for (int64_t f = 0; f < motion.num_frames; ++f)
      if (motion.present(f, m)) {
        lo = std::fmin(lo, motion.at(f, m)[2]);
        hi = std::fmax(hi, motion.at(f, m)[2]);
      }
    std::printf("  %-10s height %7.1f .. %7.1f mm\n", motion.markers[m].c_str(), lo, hi);
  }
  return 0;
} catch (const std::exception& e) {  // quadmotion's errors are one line naming the file and place
  std::fprintf(stderr, "%s\n", e.what());
  return 1;
}
