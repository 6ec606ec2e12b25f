// The small synthetic database the reconstruction tests share: H1 walk, H1 trot, H2 walk,
// H2 trot (horse14 markers), 2 s each at 120 Hz.
#pragma once

#include <vector>

#include "quadmotion/motion.hpp"
#include "quadmotion/synth.hpp"

namespace quadmotion::reconstruction::test {

inline std::vector<Motion> small_motions() {
  synth::SynthOptions o;
  o.horses = 2;
  o.trials = 1;
  o.seconds = 2.0;
  o.markerset = "horse14";
  std::vector<Motion> out;
  for (int h = 0; h < o.horses; ++h)
    for (synth::Gait g : o.gaits) out.push_back(synth::generate_trial(o, h, g, 1).motion);
  return out;
}

}  // namespace quadmotion::reconstruction::test
