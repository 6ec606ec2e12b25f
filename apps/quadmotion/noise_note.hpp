// The note `cycles` and `gait` print on stderr for a trial whose contacts were found the
// noise-adapted way (retrieval::CycleOptions::noise_ratio; docs/gait.md, "Noisy trajectories").
#pragma once

#include <fmt/format.h>

#include <string>

namespace quadmotion::cli {

inline void print_noise_note(const std::string& trial, double period_s) {
  fmt::print(
      stderr,
      "quadmotion: note: {}: hoof heights noisier than the contact band, contacts found the noise-adapted "
      "way (stride period {:.3f} s; docs/gait.md, \"Noisy trajectories\")\n",
      trial, period_s);
}

}  // namespace quadmotion::cli
