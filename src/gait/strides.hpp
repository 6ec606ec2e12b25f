// Shared by the 3D and the 2D gait analyses (src/gait/gait.cpp, src/gait/gait2d.cpp): strides
// from detected contacts. Not a public header.
#pragma once

#include <cstdint>
#include <functional>

#include "quadmotion/cycles.hpp"
#include "quadmotion/gait.hpp"

namespace quadmotion::gait {

// Strides of the reference hoof (a.reference_hoof) with every hoof's measures, appended to
// a.strides, and a.contacts from `tc`; a.fps and a.frames must be set. `length` gives the
// stride length of frames [first, last] (NaN when unknown).
void build_strides(GaitAnalysis& a, const retrieval::TrialCycles& tc,
                   const std::function<double(int64_t, int64_t)>& length);

}  // namespace quadmotion::gait
