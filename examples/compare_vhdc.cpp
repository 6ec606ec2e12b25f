// Compares the synthetic horse with the real Vienna Horse Data Collection recordings: the
// same trajectory measurements (stride frequency, hoof lift, head and withers vertical range
// per stride, duty factors, belt speed) on every real walk and trot trial and on synthetic
// walk and trot of five horses with the horse-vhdc markers.
//
//   ./build/examples/compare_vhdc [VHDC_DIR]     (default ../shared/data/horse-vhdc)
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>

#include "quadmotion/io.hpp"
#include "quadmotion/synth.hpp"

namespace fs = std::filesystem;
namespace qs = quadmotion::synth;

static void print_row(const std::string& name, const qs::GaitMeasurement& g) {
  std::printf("%-34s %6.2f %6.0f %6.0f %6.0f %6.0f %6.2f %6.2f %6.2f %6.2f\n", name.c_str(),
              g.stride_frequency_hz, 0.5 * (g.lift_mm[0] + g.lift_mm[1]), 0.5 * (g.lift_mm[2] + g.lift_mm[3]),
              g.head_amplitude_mm, g.withers_amplitude_mm, 0.5 * (g.duty[0] + g.duty[1]),
              0.5 * (g.duty[2] + g.duty[3]), g.speed_mm_s / 1000.0, g.stride_length_mm / 1000.0);
}

int main(int argc, char** argv) {
  fs::path dir = argc > 1 ? fs::path(argv[1]) : fs::path(QUADMOTION_SHARED_DATA) / "horse-vhdc";
  if (!fs::exists(dir)) {
    std::fprintf(stderr, "compare_vhdc: %s not found\n", dir.c_str());
    return 1;
  }
  qs::GaitMeasureOptions opt;
  opt.height_tolerance_mm = 20.0;  // real hooves roll over the toe during stance
  std::printf("%-34s %6s %6s %6s %6s %6s %6s %6s %6s %6s\n", "trial", "Hz", "liftF", "liftH", "head",
              "wither", "dutyF", "dutyH", "m/s", "strd m");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".csv") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const auto& f : files)
    print_row(f.stem().string(), qs::measure_gait(quadmotion::io::read_marker_csv(f), opt));
  qs::SynthOptions o;
  o.markerset = "horse-vhdc";
  for (qs::Gait gait : {qs::Gait::kWalk, qs::Gait::kTrot})
    for (int horse = 0; horse < o.horses; ++horse) {
      auto t = qs::generate_trial(o, horse, gait, 1);
      print_row(
          t.motion.meta.name + " (h " + std::to_string(static_cast<int>(t.subject.withers_height)) + ")",
          qs::measure_gait(t.motion, opt));
    }
  return 0;
}
