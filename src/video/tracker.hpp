// The frame-by-frame marker tracker and the step after it (key-frame labelling and repairs),
// shared by track.cpp (the public entry points), tracker.cpp and labelling.cpp. Uses OpenCV
// types: never included by a public header.
#pragma once

#include <chrono>
#include <cstdint>
#include <opencv2/core.hpp>
#include <span>
#include <vector>

#include "quadmotion/video.hpp"

namespace quadmotion::video::detail {

using Clock = std::chrono::steady_clock;
inline double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct TrackState {
  int id = 0;
  int64_t first = 0;
  std::vector<float> xy;               // per frame of its life
  std::vector<uint8_t> state;          // 1 detected, 2 coasting
  float x = 0, y = 0, vx = 0, vy = 0;  // current (detected or predicted) position, velocity per frame
  float dx = 0, dy = 0;                // last detected position
  int coast = 0;
  bool alive = true;
};

// The frame-by-frame tracker: detection, flow prediction, gated assignment, coasting.
class Tracker {
 public:
  Tracker(const TrackOptions& o, int width, TrackSummary* s);

  // Tracks one grey frame (the frames in order).
  void push(const cv::Mat& gray);
  // Ends every live track (after the last frame).
  void finish();

  int64_t frames() const { return frame_; }
  int64_t detections() const { return detections_; }
  const std::vector<TrackState>& tracks() const { return tracks_; }
  double gate() const { return gate_; }

 private:
  // Per live track (indices into tracks_): the constant-velocity prediction and the optical
  // flow's, which falls back to the prediction where the flow is lost or disagrees.
  struct Predictions {
    std::vector<int> live;
    std::vector<cv::Point2f> pred, flow;
  };
  Predictions predict(const cv::Mat& gray);
  // Gated assignment of the detections to the live tracks; unmatched tracks coast or end.
  // Returns which detections were taken.
  std::vector<char> update_tracks(const std::vector<Detection>& dets, const Predictions& p);
  // A new track for every detection no track took.
  void start_tracks(const std::vector<Detection>& dets, const std::vector<char>& used);

  void record(TrackState& t, uint8_t st);
  // A lost track: drop the trailing coasted (predicted, never confirmed) samples.
  void kill(TrackState& t);

  TrackOptions o_;
  TrackSummary* s_;
  double gate_;
  cv::Size win_;
  std::vector<cv::Mat> prev_pyr_;
  std::vector<TrackState> tracks_;
  int64_t frame_ = 0, detections_ = 0;
};

// Dense per-frame arrays of the tracks, the role assignment from the key frames (with the
// stitching and ordering repairs of TrackOptions), the output (labelling.cpp).
TrackResult assemble(const Tracker& tracker, const TrackOptions& o, std::span<const KeyFrame> keyframes,
                     TrackSummary summary);

}  // namespace quadmotion::video::detail
