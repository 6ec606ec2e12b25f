// Recognition from 2D (docs/recognition2d.md): every labelled query trial, projected at every
// input view (or cut into tracks of the DeepLabCut-like stand-in), through
// recognition::recognize over the multi-view index's entries, or through
// reconstruction::recognize_2d per track; accuracy per method and view.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "quadmotion/eval/recognition.hpp"
#include "quadmotion/recognition.hpp"
#include "quadmotion/reconstruction/input2d.hpp"
#include "quadmotion/reconstruction/multiview_index.hpp"
#include "quadmotion/reconstruction/recognize2d.hpp"
#include "quadmotion/reconstruction/views.hpp"

namespace quadmotion {
class Database;
class Progress;
namespace report {
struct Table;
}  // namespace report
}  // namespace quadmotion

namespace quadmotion::eval {

struct Recognition2DEvalOptions {
  eval::RecognitionOptions recognition;  // methods, k, window, exclude
  reconstruction::ViewGrid views =
      reconstruction::ViewGrid::parse("60:10:120", "0:10:40");  // input views (the side half)
  reconstruction::MultiViewOptions index;
  double noise_mm = 0;
  // Per query trial and view, at most this many consecutive frames from the trial's middle
  // (0 = all); keeps a large grid affordable.
  int frames_per_query = 0;
  int threads = 0;  // 0 = hardware concurrency; results do not depend on it
  // The stand-in for real DeepLabCut tracks: with dlc.enabled every (query, view) is cut into
  // consecutive tracks of log-normal length (median track_median_frames, sigma 0.5, within
  // [track_min_frames, track_max_frames]) at dlc.fps, each with its own noise, camera
  // distance and pixel scale (x 0.7-1.4 of dlc's); noise_mm and frames_per_query are unused.
  reconstruction::DlcNoiseOptions dlc;
  double track_median_frames = 56;
  int track_min_frames = 11, track_max_frames = 128;
  // robust: recognize_2d with `robust2d` per track (likelihoods, missing points, swaps,
  // smoothing; every frame is scored, an unusable or refused one as its label or unknown);
  // else the plain path: features_2d (scale estimated for pixel input) and
  // recognition::recognize, scoring the frames with all five points.
  bool robust = false;
  reconstruction::Recognition2DOptions robust2d;
  uint64_t seed = 1;  // of the noise (per job and track derived from it)
  bool IsValid(std::string* error) const;
};
struct Recognition2DEvalResult {
  std::string split;  // "trial", "session", "subject" or "test"
  reconstruction::ViewGrid views;
  std::vector<std::string> classes;  // database classes
  int64_t entries = 0, query_trials = 0, query_frames = 0, invalid_frames = 0;
  double index_seconds = 0, seconds = 0;
  // accuracy[method][view index] over all query frames of that view; per class in per_class.
  std::map<std::string, std::vector<double>> accuracy;
  std::map<std::string, std::map<std::string, eval::Score>> per_class;  // method -> class
  std::map<std::string, eval::Score> overall;                           // method
  // per_view_class[method][view index][query class]: correct / unknown / wrong frames.
  std::map<std::string, std::vector<std::map<std::string, eval::Score>>> per_view_class;
  int64_t tracks = 0, refused_tracks = 0;  // DeepLabCut stand-in: tracks, and those without a usable frame
  std::string to_json() const;
  std::vector<report::Table> tables() const;
};
// Every labelled query trial at every view through recognition::recognize over mv.entries().
Recognition2DEvalResult evaluate_recognition_2d(const Database& db, const Database* test,
                                                const Recognition2DEvalOptions& options,
                                                Progress* progress = nullptr);

}  // namespace quadmotion::eval
