// The options of robust recognition from 2D (reconstruction::Recognition2DOptions) shared by
// `recognize --input2d|--from-trial` and `eval recognition-2d` (docs/recognition2d.md).
#pragma once

#include <CLI/CLI.hpp>

#include "quadmotion/reconstruction.hpp"

namespace quadmotion::cli {

struct Robust2DArgs {
  reconstruction::Recognition2DOptions o;
  bool no_swap = false, no_missing = false, no_trend = false, no_unswap = false, withers = false;
};

inline void add_robust2d_options(CLI::App* cmd, Robust2DArgs& a) {
  cmd->add_option("--min-points", a.o.min_points,
                  "2D recognition: a frame needs this many of the five points (head, hooves) above the "
                  "likelihood threshold")
      ->capture_default_str();
  cmd->add_option("--smooth", a.o.smooth_seconds,
                  "2D recognition: sum the vote shares over this many seconds around a frame (0 = per frame)")
      ->capture_default_str();
  cmd->add_flag("--no-swap-invariance", a.no_swap,
                "2D recognition: do not also match the left/right swaps of the fore and hind pairs");
  cmd->add_flag(
      "--no-missing-search", a.no_missing,
      "2D recognition: a frame with a missing point is not used (instead of a search over the points "
      "present)");
  cmd->add_flag(
      "--no-unswap", a.no_unswap,
      "2D recognition: do not repair left/right leg swaps over the track (Viterbi over the pair's motion)");
  cmd->add_option("--unswap-cost", a.o.unswap_cost,
                  "2D recognition: cost of an exchanged leg pair per frame, in track sizes")
      ->capture_default_str();
  cmd->add_flag("--withers-scale", a.withers,
                "2D recognition: the scale from the withers' height over the lowest hoof (default: from the "
                "shape)");
  cmd->add_flag("--no-size-trend", a.no_trend,
                "2D recognition: one scale for the whole input (no trend of the size over time)");
}

inline reconstruction::Recognition2DOptions robust2d_options(const Robust2DArgs& a) {
  reconstruction::Recognition2DOptions o = a.o;
  o.swap_invariant = !a.no_swap;
  o.missing_search = !a.no_missing;
  o.size_trend = !a.no_trend;
  o.unswap = !a.no_unswap;
  o.withers_scale = a.withers;
  return o;
}

}  // namespace quadmotion::cli
