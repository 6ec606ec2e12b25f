#include "quadmotion/progress.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>

namespace quadmotion {

bool Progress::enabled() {
  static const bool on = isatty(STDERR_FILENO) && std::getenv("CI") == nullptr &&
                         std::getenv("QUADMOTION_NO_PROGRESS") == nullptr;
  return on;
}

Progress::Progress(std::string label, int64_t total)
    : label_(std::move(label)), total_(total > 0 ? total : 1), active_(enabled()) {
  start_ = last_draw_ = std::chrono::steady_clock::now();
}

Progress::~Progress() { finish(); }

void Progress::update(int64_t done) {
  done_ = done;
  if (!active_) return;
  auto now = std::chrono::steady_clock::now();
  if (now - last_draw_ < std::chrono::milliseconds(100) && done_ < total_) return;
  last_draw_ = now;
  draw();
}

void Progress::draw() {
  const int width = 30;
  double frac = static_cast<double>(done_) / static_cast<double>(total_);
  if (frac > 1) frac = 1;
  int filled = static_cast<int>(frac * width);
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::string bar(filled, '#');
  bar.append(width - filled, '.');
  std::fprintf(stderr, "\r%s [%s] %5.1f%% %6.1fs", label_.c_str(), bar.c_str(), frac * 100.0, secs);
  std::fflush(stderr);
}

void Progress::finish() {
  if (finished_) return;
  finished_ = true;
  if (!active_) return;
  done_ = total_;
  draw();
  std::fputc('\n', stderr);
}

}  // namespace quadmotion
