// PLACEHOLDER (owner: video): the demo step; replace completely.
#include "demo.hpp"

namespace quadmotion::cli {

void demo_step_video(DemoContext& /*ctx*/) {}

}  // namespace quadmotion::cli
