// Stub (recon-solver): replaced by the reconstructor.
#include <stdexcept>

#include "quadmotion/reconstruction.hpp"

namespace quadmotion::reconstruction {

bool ReconstructionOptions::IsValid(std::string* /*error*/) const {
  throw std::runtime_error("ReconstructionOptions::IsValid: not implemented yet");
}

struct Reconstructor::State {};

Reconstructor::Reconstructor(const MultiViewIndex& mv, const ReconstructionOptions& options,
                             index::RowRanges excluded)
    : mv_(&mv), options_(options), excluded_(std::move(excluded)) {
  throw std::runtime_error("Reconstructor: not implemented yet");
}

const FrameReconstruction& Reconstructor::push(const float* /*points2d*/) {
  throw std::runtime_error("Reconstructor::push: not implemented yet");
}

void Reconstructor::reset() { throw std::runtime_error("Reconstructor::reset: not implemented yet"); }

}  // namespace quadmotion::reconstruction
