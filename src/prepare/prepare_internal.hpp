// Helpers shared by the prepare sources (gap runs, sample presence); not part of the API.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "quadmotion/markerset.hpp"
#include "quadmotion/motion.hpp"

namespace quadmotion::prepare::detail {

// A sample counts as present only when all three coordinates are numbers.
inline bool sample_present(const Motion& motion, int64_t f, int m) {
  const float* p = motion.at(f, m);
  return !std::isnan(p[0]) && !std::isnan(p[1]) && !std::isnan(p[2]);
}

struct GapRun {
  int64_t start = 0;   // first missing frame
  int64_t length = 0;  // number of missing frames
};

// Maximal runs of missing samples of marker m, in frame order.
std::vector<GapRun> find_gaps(const Motion& motion, int m);

// Index of marker `name` in `motion`: the exact name, else a marker named "<prefix>:<name>"
// (Vicon prefixes labels with the subject name); -1 when absent.
int find_marker(const Motion& motion, const std::string& name);

// The built-in marker sets (markersets_builtin.cpp), in the order they are listed and tried.
const std::vector<MarkerSet>& builtin_markersets();

// Windowed-sinc (Blackman) low-pass FIR with unit DC gain; frequencies in cycles per sample.
std::vector<double> lowpass_kernel(double cutoff_cycles_per_sample, double transition_cycles_per_sample);

}  // namespace quadmotion::prepare::detail
