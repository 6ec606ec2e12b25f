// A progress bar on stderr, drawn only when stderr is a terminal (and never under CI), so
// that long work shows where it is without polluting logs or machine-readable output.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace quadmotion {

class Progress {
 public:
  // `total` units of work; label shown in front of the bar.
  Progress(std::string label, int64_t total);
  ~Progress();
  // Sets the amount done; redraws at most ~10 times per second.
  void update(int64_t done);
  void add(int64_t n = 1) { update(done_ + n); }
  void finish();
  static bool enabled();

 private:
  std::string label_;
  int64_t total_, done_ = 0;
  bool active_, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
  void draw();
};

}  // namespace quadmotion
