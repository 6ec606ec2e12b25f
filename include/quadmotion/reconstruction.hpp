// Reconstruction of 3D quadruped motion from 2D input, and recognition from 2D (the paper's
// sections 4.3, 6 and 7.2-7.3; DESIGN.md "Reconstruction from 2D"). This header is an umbrella
// that includes the module's headers; each of them can be included on its own:
//   reconstruction/views.hpp            View, ViewGrid, view_basis, F_2D10 projection
//   reconstruction/multiview_index.hpp  MultiViewIndex (every frame at every view), PoseDatabase
//   reconstruction/input2d.hpp          Input2D; synthetic input, keypoint maps, camera models,
//                                       features_2d, estimate_scale
//   reconstruction/recognize2d.hpp      recognize_2d: recognition from 2D keypoint tracks
//   reconstruction/reconstructor.hpp    Reconstructor (online, per frame), reconstruct()
// The experiments over them (the paper's figure 6, recognition from 2D) are in
// eval/reconstruction.hpp and eval/recognition2d.hpp.
#pragma once

#include "quadmotion/reconstruction/input2d.hpp"
#include "quadmotion/reconstruction/multiview_index.hpp"
#include "quadmotion/reconstruction/recognize2d.hpp"
#include "quadmotion/reconstruction/reconstructor.hpp"
#include "quadmotion/reconstruction/views.hpp"
