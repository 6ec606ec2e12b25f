// Stub (recon-solver): replaced by reconstruct() and ReconstructionResult.
#include <stdexcept>

#include "quadmotion/reconstruction.hpp"

namespace quadmotion::reconstruction {

Motion ReconstructionResult::to_motion() const {
  throw std::runtime_error("ReconstructionResult::to_motion: not implemented yet");
}
void ReconstructionResult::write(const std::filesystem::path& /*path*/) const {
  throw std::runtime_error("ReconstructionResult::write: not implemented yet");
}
std::string ReconstructionResult::summary_json() const {
  throw std::runtime_error("ReconstructionResult::summary_json: not implemented yet");
}
ReconstructionResult reconstruct(const MultiViewIndex& /*mv*/, const Input2D& /*input*/,
                                 const ReconstructionOptions& /*options*/, const index::RowRanges& /*excluded*/) {
  throw std::runtime_error("reconstruct: not implemented yet");
}

}  // namespace quadmotion::reconstruction
