// Hoof events of detected cycles as C3D events, for writing them into a C3D file that other
// C3D tools (Vicon Nexus, Mokka, ezc3d, BTK) read.
#pragma once

#include <cstdint>
#include <vector>

#include "quadmotion/cycles.hpp"
#include "quadmotion/motion.hpp"

namespace quadmotion::retrieval {

// The Vicon/BTK gait convention: "Foot Strike" at every strike and "Foot Off" at the first
// frame after every contact that ends before the last frame, context "Left" (lf, lh) or
// "Right" (rf, rh), description "hoof lf" etc. Times follow MotionEvent: (first_frame - 1 + f)
// / fps for analysed frame f. Sorted by time.
std::vector<MotionEvent> hoof_events(const TrialCycles& cycles, int64_t first_frame = 1);

}  // namespace quadmotion::retrieval
