// PLACEHOLDER (owner: recon-solver): the demo step; replace completely.
#include "demo.hpp"

namespace quadmotion::cli {

void demo_step_reconstruction(DemoContext& /*ctx*/) {}

}  // namespace quadmotion::cli
