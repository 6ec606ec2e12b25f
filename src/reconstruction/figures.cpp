// Stub (recon-solver): replaced by the heat maps.
#include <stdexcept>

#include "quadmotion/reconstruction.hpp"

namespace quadmotion::reconstruction {

void write_figures(EvalResult& /*result*/, const std::filesystem::path& /*dir*/) {
  throw std::runtime_error("reconstruction::write_figures: not implemented yet");
}

}  // namespace quadmotion::reconstruction
