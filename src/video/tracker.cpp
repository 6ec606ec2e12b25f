// The frame-by-frame marker tracker (tracker.hpp): per frame, detection, a constant-velocity
// and an optical-flow prediction per live track, gated assignment, coasting of unmatched
// tracks and new tracks for unmatched detections.
#include "tracker.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <opencv2/video/tracking.hpp>

#include "internal.hpp"

namespace quadmotion::video::detail {

Tracker::Tracker(const TrackOptions& o, int width, TrackSummary* s) : o_(o), s_(s) {
  assert(s != nullptr && width > 0);
  gate_ = o.gate_px > 0 ? o.gate_px : o.gate_fraction * width;
  win_ = cv::Size(o.lk_window, o.lk_window);
}

void Tracker::push(const cv::Mat& gray) {
  auto t0 = Clock::now();
  const std::vector<Detection> dets = detect(gray, o_.detect);
  s_->detect_seconds += since(t0);
  detections_ += static_cast<int64_t>(dets.size());

  t0 = Clock::now();
  const Predictions p = predict(gray);
  s_->flow_seconds += since(t0);

  t0 = Clock::now();
  const std::vector<char> used = update_tracks(dets, p);
  start_tracks(dets, used);
  s_->assign_seconds += since(t0);
  ++frame_;
}

Tracker::Predictions Tracker::predict(const cv::Mat& gray) {
  Predictions out;
  std::vector<cv::Mat> pyr;
  cv::buildOpticalFlowPyramid(gray, pyr, win_, o_.lk_levels, true);
  std::vector<int>& live = out.live;
  for (size_t i = 0; i < tracks_.size(); ++i)
    if (tracks_[i].alive) live.push_back(static_cast<int>(i));
  std::vector<cv::Point2f>& pred = out.pred;
  std::vector<cv::Point2f>& flow = out.flow;
  pred.resize(live.size());
  flow.resize(live.size());
  std::vector<cv::Point2f> prev_pts, next_pts;
  std::vector<int> lk_of;
  for (size_t k = 0; k < live.size(); ++k) {
    const TrackState& t = tracks_[live[k]];
    pred[k] = {t.x + t.vx, t.y + t.vy};
    flow[k] = pred[k];
    if (t.coast == 0 && !prev_pyr_.empty()) {
      lk_of.push_back(static_cast<int>(k));
      prev_pts.push_back({t.x, t.y});
    }
  }
  if (!prev_pts.empty()) {
    std::vector<uint8_t> status;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(prev_pyr_, pyr, prev_pts, next_pts, status, err, win_, o_.lk_levels,
                             cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03));
    for (size_t i = 0; i < lk_of.size(); ++i)
      if (status[i] && std::isfinite(next_pts[i].x) && std::isfinite(next_pts[i].y)) {
        // Flow on a small blurred blob can slip to a neighbouring marker or a leg edge;
        // it is used only near the constant-velocity guess, or within the gate for a track
        // seen once (no velocity yet: a hoof in mid-swing at the first frame moves a gate).
        const cv::Point2f& p = pred[lk_of[i]];
        const TrackState& t = tracks_[live[lk_of[i]]];
        const double agree = t.xy.size() <= 2 ? 1.0 : o_.flow_agreement;
        if (std::hypot(next_pts[i].x - p.x, next_pts[i].y - p.y) <= agree * gate_)
          flow[lk_of[i]] = next_pts[i];
      }
  }
  prev_pyr_ = std::move(pyr);
  return out;
}

std::vector<char> Tracker::update_tracks(const std::vector<Detection>& dets, const Predictions& p) {
  const std::vector<int>& live = p.live;
  const std::vector<cv::Point2f>& pred = p.pred;
  const std::vector<cv::Point2f>& flow = p.flow;
  const int R = static_cast<int>(live.size()), C = static_cast<int>(dets.size());
  std::vector<double> cost(static_cast<size_t>(R) * C);
  std::vector<double> gate(R);
  for (int r = 0; r < R; ++r) {
    gate[r] = gate_ * (1.0 + o_.coast_gate_growth * tracks_[live[r]].coast);
    const TrackState& t = tracks_[live[r]];
    for (int c = 0; c < C; ++c) {
      // Distance to the nearer of the two predictions: flow follows accelerations (a hoof
      // taking off or landing), constant velocity holds where the flow slipped.
      double d = std::min(std::hypot(dets[c].x - pred[r].x, dets[c].y - pred[r].y),
                          std::hypot(dets[c].x - flow[r].x, dets[c].y - flow[r].y));
      // A hidden marker may also have stopped where it was lost: a hoof that lands while
      // occluded (its swing velocity would carry the prediction away).
      if (t.coast > 0) d = std::min<double>(d, std::hypot(dets[c].x - t.dx, dets[c].y - t.dy));
      cost[static_cast<size_t>(r) * C + c] = d / gate[r];
    }
  }
  const std::vector<int> match = assign(cost, R, C, 1.0);
  assert(match.size() == static_cast<size_t>(R));
  std::vector<char> used(C, 0);
  for (int r = 0; r < R; ++r) {
    TrackState& t = tracks_[live[r]];
    const int c = match[r];
    if (c >= 0) {
      used[c] = 1;
      // Ambiguity: another detection nearly as close as the chosen one.
      const double d1 = cost[static_cast<size_t>(r) * C + c];
      for (int c2 = 0; c2 < C; ++c2)
        if (c2 != c && cost[static_cast<size_t>(r) * C + c2] < 1.0 &&
            d1 > o_.ambiguity_ratio * cost[static_cast<size_t>(r) * C + c2]) {
          ++s_->ambiguous;
          break;
        }
      const float nvx = (dets[c].x - t.dx) / static_cast<float>(t.coast + 1);
      const float nvy = (dets[c].y - t.dy) / static_cast<float>(t.coast + 1);
      if (t.coast > 0) ++s_->reacquired;
      t.vx = nvx, t.vy = nvy;
      t.x = t.dx = dets[c].x, t.y = t.dy = dets[c].y;
      t.coast = 0;
      record(t, 1);
    } else {
      // No detection: the marker is hidden or missed. Flow would follow the occluder, so
      // coast on the last velocity.
      t.x += t.vx, t.y += t.vy;
      ++t.coast;
      if (t.coast > o_.max_coast_frames) {
        kill(t);
      } else {
        record(t, 2);
      }
    }
  }
  return used;
}

void Tracker::start_tracks(const std::vector<Detection>& dets, const std::vector<char>& used) {
  for (size_t c = 0; c < dets.size(); ++c) {
    if (used[c]) continue;
    TrackState t;
    t.id = static_cast<int>(tracks_.size());
    t.first = frame_;
    t.x = t.dx = dets[c].x, t.y = t.dy = dets[c].y;
    record(t, 1);
    tracks_.push_back(std::move(t));
  }
}

void Tracker::finish() {
  for (auto& t : tracks_)
    if (t.alive) kill(t);
}

void Tracker::record(TrackState& t, uint8_t st) {
  t.xy.push_back(t.x), t.xy.push_back(t.y);
  t.state.push_back(st);
  assert(t.xy.size() == 2 * t.state.size());
}

void Tracker::kill(TrackState& t) {
  t.alive = false;
  while (!t.state.empty() && t.state.back() == 2) {
    t.state.pop_back();
    t.xy.resize(t.xy.size() - 2);
  }
}

}  // namespace quadmotion::video::detail
