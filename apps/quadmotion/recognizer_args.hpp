// The recognizer's options on the command line, bound directly to RecognizerOptions and the
// LngGraphOptions it embeds (one definition of each default: the structs'), shared by
// `recognize` and `eval recognition`.
#pragma once

#include <CLI/CLI.hpp>

#include "quadmotion/recognition.hpp"

namespace quadmotion::cli {

inline void add_recognizer_options(CLI::App* cmd, recognition::RecognizerOptions& o) {
  cmd->add_option("--k", o.k, "neighbours per frame")->capture_default_str();
  cmd->add_option("--window", o.graph.window, "LNG window w in feature frames (>= 1)")->capture_default_str();
  cmd->add_option("--s-max", o.graph.s_max, "LNG: largest database step per query frame")
      ->capture_default_str();
  cmd->add_option(
         "--zero-step", o.graph.allow_zero_step,
         "LNG: a path may stay on a database frame (true: the database may play slower than the query)")
      ->capture_default_str();
  cmd->add_option(
         "--path-fraction", o.path_fraction,
         "LNG: when no path spans the window, the longest paths vote if they span this fraction of it "
         "(1 = full-length paths only)")
      ->capture_default_str();
  cmd->add_option("--max-gap", o.graph.max_gap,
                  "LNG: query frames a path may skip where a kNN set lacks its continuation (0 = none)")
      ->capture_default_str();
  cmd->add_option("--distinct-paths", o.distinct_paths,
                  "LNG: paths over overlapping database frames of one trial cast one vote")
      ->capture_default_str();
  cmd->add_option("--max-warp", o.max_warp,
                  "LNG: a voting path's net rate of database frames per query frame lies within [1/R, R] "
                  "(0 = unbounded)")
      ->capture_default_str();
  cmd->add_option("--min-votes", o.min_votes, "fewer votes than this: unknown")->capture_default_str();
  cmd->add_option("--margin", o.margin,
                  "unknown when the best class leads by less than this fraction of the votes")
      ->capture_default_str();
  cmd->add_option(
         "--gate-quantile", o.gate_quantile,
         "distance gate: quantile of the database's own leave-one-subject/session-out nearest-neighbour "
         "distances and cheapest LNG path costs (0 = no gate; docs/recognition.md)")
      ->capture_default_str();
  cmd->add_option(
         "--gate-novel-quantile", o.gate_novel_quantile,
         "distance gate: quantile of the leave-one-class-out distances that bounds it from above (0 = "
         "one-sided gate)")
      ->capture_default_str();
  cmd->add_option(
         "--gate-mix", o.gate_mix,
         "distance gate: where between the known (0) and the novel-class radius (1) it lies, geometric")
      ->capture_default_str();
  cmd->add_option(
         "--radius", o.radius,
         "fixed gate radius for kNN neighbours (and LNG paths unless --path-radius) in feature units "
         "instead (0 = calibrate)")
      ->capture_default_str();
  cmd->add_option("--path-radius", o.path_radius, "fixed gate radius for LNG path costs (0 = --radius)")
      ->capture_default_str();
}

}  // namespace quadmotion::cli
