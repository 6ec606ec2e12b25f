// Shared helpers of the prepare tests: the VHDC trials and small synthetic motions.
#pragma once

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "quadmotion/io.hpp"
#include "quadmotion/motion.hpp"
#include "test_support.hpp"

namespace quadmotion::testing {

inline const std::vector<std::string>& vhdc_trials() {
  static const std::vector<std::string> names = {"Horse1_M1_trot1", "Horse1_M1_trot2", "Horse1_M1_trot3",
                                                 "Horse1_M1_walk1", "Horse1_M1_walk2", "Horse1_M1_walk3",
                                                 "Horse1_M2_trot1", "Horse1_M2_trot2", "Horse1_M2_trot3",
                                                 "Horse1_M2_walk1", "Horse1_M2_walk2", "Horse1_M2_walk3"};
  return names;
}

inline std::string vhdc_rel(const std::string& trial) { return "horse-vhdc/" + trial + "_kinematics.csv"; }

// Reads one VHDC trial through the library's marker CSV reader (trial name = file stem).
inline Motion read_vhdc(const std::filesystem::path& path) {
  Motion m = io::read_marker_csv(path);
  m.meta.name = path.stem().string();
  return m;
}

// Prints a measured number so that test logs show what the bounds were checked against.
inline void report_measured(const std::string& what, double value) {
  std::printf("[ measured ] %s = %.4g\n", what.c_str(), value);
}

// A motion with one marker "P" whose coordinates are (f(t), 2 f(t) + 5, -f(t)) at t = frame / fps.
template <class F>
Motion one_marker(int64_t frames, double fps, F f) {
  Motion m(frames, {"P"}, fps);
  for (int64_t i = 0; i < frames; ++i) {
    const double v = f(static_cast<double>(i) / fps);
    float* p = m.at(i, 0);
    p[0] = static_cast<float>(v);
    p[1] = static_cast<float>(2.0 * v + 5.0);
    p[2] = static_cast<float>(-v);
  }
  return m;
}

}  // namespace quadmotion::testing
