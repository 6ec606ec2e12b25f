// Internal helpers shared by the multi-view index, the 2D input and 2D recognition.
#pragma once

#include <string>

#include "quadmotion/features.hpp"
#include "quadmotion/reconstruction/views.hpp"

namespace quadmotion::reconstruction::detail {

// Layout of F_2D10: head_x, head_y, lf_x, ..., rh_y; mm; scale 1.
inline features::FeatureLayout layout_2d() {
  features::FeatureLayout l;
  l.set = features::FeatureSet::kPos;
  l.dim = kDim2D;
  for (const char* p : {"head", "lf", "rf", "lh", "rh"}) {
    l.names.push_back(std::string(p) + "_x");
    l.names.push_back(std::string(p) + "_y");
  }
  l.unit = "mm";
  l.scale.assign(kDim2D, 1.0f);
  l.spread.assign(kDim2D, 0.0f);
  return l;
}

}  // namespace quadmotion::reconstruction::detail
