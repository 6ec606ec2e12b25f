// A synthetic trial at the rate a synthetic video is rendered from (synth.hpp).
#include <string>

#include "quadmotion/error.hpp"
#include "quadmotion/synth.hpp"
#include "quadmotion/video.hpp"

namespace quadmotion::synth {

Motion video_motion(const SynthOptions& synth_options, int horse, Gait gait, int take, double seconds,
                    const video::RenderOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument(error);
  SynthOptions so = synth_options;
  so.fps = options.motion_fps();
  so.seconds = seconds;
  return generate_trial(so, horse, gait, take).motion;
}

}  // namespace quadmotion::synth
