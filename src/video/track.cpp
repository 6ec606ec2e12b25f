// Marker tracking, key-frame labelling, previews and scoring (include/quadmotion/video.hpp).
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "internal.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/progress.hpp"
#include "quadmotion/video.hpp"

namespace quadmotion::video {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

bool known_role(const std::string& r) {
  return std::find_if(kRoleNames.begin(), kRoleNames.end(), [&](const char* k) { return r == k; }) !=
         kRoleNames.end();
}
std::string role_list() {
  std::string s;
  for (const char* r : kRoleNames) s += (s.empty() ? "" : ", ") + std::string(r);
  return s;
}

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
  Tracker(const TrackOptions& o, int width, TrackSummary* s) : o_(o), s_(s) {
    gate_ = o.gate_px > 0 ? o.gate_px : o.gate_fraction * width;
    win_ = cv::Size(o.lk_window, o.lk_window);
  }

  void push(const cv::Mat& gray) {
    auto t0 = Clock::now();
    const std::vector<Detection> dets = detail::detect(gray, o_.detect);
    s_->detect_seconds += since(t0);
    detections_ += static_cast<int64_t>(dets.size());

    t0 = Clock::now();
    std::vector<cv::Mat> pyr;
    cv::buildOpticalFlowPyramid(gray, pyr, win_, o_.lk_levels, true);
    std::vector<int> live;
    for (size_t i = 0; i < tracks_.size(); ++i)
      if (tracks_[i].alive) live.push_back(static_cast<int>(i));
    std::vector<cv::Point2f> pred(live.size()), flow(live.size());
    std::vector<char> reliable(live.size(), 0);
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
          if (std::hypot(next_pts[i].x - p.x, next_pts[i].y - p.y) <= agree * gate_) {
            flow[lk_of[i]] = next_pts[i];
            reliable[lk_of[i]] = 1;
          }
        }
    }
    prev_pyr_ = std::move(pyr);
    s_->flow_seconds += since(t0);

    t0 = Clock::now();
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
    for (int c = 0; c < C; ++c) {
      if (used[c]) continue;
      TrackState t;
      t.id = static_cast<int>(tracks_.size());
      t.first = frame_;
      t.x = t.dx = dets[c].x, t.y = t.dy = dets[c].y;
      record(t, 1);
      tracks_.push_back(std::move(t));
    }
    s_->assign_seconds += since(t0);
    ++frame_;
  }

  void finish() {
    for (auto& t : tracks_)
      if (t.alive) kill(t);
  }

  int64_t frames() const { return frame_; }
  int64_t detections() const { return detections_; }
  const std::vector<TrackState>& tracks() const { return tracks_; }
  double gate() const { return gate_; }

 private:
  void record(TrackState& t, uint8_t st) {
    t.xy.push_back(t.x), t.xy.push_back(t.y);
    t.state.push_back(st);
  }
  // A lost track: drop the trailing coasted (predicted, never confirmed) samples.
  void kill(TrackState& t) {
    t.alive = false;
    while (!t.state.empty() && t.state.back() == 2) {
      t.state.pop_back();
      t.xy.resize(t.xy.size() - 2);
    }
  }

  TrackOptions o_;
  TrackSummary* s_;
  double gate_;
  cv::Size win_;
  std::vector<cv::Mat> prev_pyr_;
  std::vector<TrackState> tracks_;
  int64_t frame_ = 0, detections_ = 0;
};

// Key frames -> the track each role follows per frame, two repairs of what a frame-by-frame
// tracker gets wrong at the hooves, and the role output.
//
// Labelling: each key frame gives its role the track nearest the point at that frame; the role
// follows that track until its next key frame (the first key frame also backwards to the
// track's start). Between two key frames the role's "interval" is labelled.
// Stitching: a role whose track ends inside its interval continues on the first track that
// starts within max_coast_frames where the ended track's velocity puts it (within the gate,
// grown as for coasting), and that no other role follows.
// Ordering repair: at every instant a fore hoof is ahead (in the facing direction) of the hind
// hoof of its side: the fore hoof lifts off before the hind hoof lands in or beyond its print
// (the synthetic gaits and the VHDC trials keep it by a few millimetres or more). When the fore
// role's detected position falls behind the hind role's by more than order_margin_px, the two
// tracks exchanged markers where they met (the stance hoof and the landing hoof meet in one
// blob and part again, and constant velocity carries each track on to the other marker), so the
// two roles exchange tracks from the frame of their closest approach (within max_coast_frames
// before) to the end of their intervals. The facing direction comes from head and withers (or
// the hoof key frames).
constexpr double kKeyframeTie = 3.0, kKeyframeKeep = 8.0;  // pixels

void label_roles(TrackResult& res, const Tracker& tracker, const TrackOptions& o,
                 std::span<const KeyFrame> keyframes, const std::vector<std::string>& parts, double radius,
                 TrackSummary* summary) {
  const int64_t F = tracker.frames();
  const auto& tracks = tracker.tracks();
  const int64_t T = res.num_tracks;
  const int P = static_cast<int>(parts.size());
  auto state = [&](int t, int64_t f) -> uint8_t {
    return t >= 0 && f >= 0 && f < F ? res.tracks_state[f * T + t] : uint8_t{0};
  };
  auto xy = [&](int t, int64_t f) { return &res.tracks_xy[(f * T + t) * 2]; };
  std::vector<std::vector<int>> follow(P, std::vector<int>(F, -1));
  // Per role and frame: [begin, end) of the labelled interval holding the frame (-1: none).
  std::vector<std::vector<int64_t>> begin(P, std::vector<int64_t>(F, -1)),
      end(P, std::vector<int64_t>(F, -1));
  std::vector<std::vector<KeyFrame>> keys(P);
  for (int p = 0; p < P; ++p) {
    for (const auto& k : keyframes)
      if (k.role == parts[p]) keys[p].push_back(k);
    auto& ks = keys[p];
    std::stable_sort(ks.begin(), ks.end(),
                     [](const KeyFrame& a, const KeyFrame& b) { return a.frame < b.frame; });
    for (size_t i = 0; i < ks.size(); ++i) {
      const int64_t f0 = ks[i].frame, f1 = i + 1 < ks.size() ? ks[i + 1].frame : F;
      // The nearest track, a coasting one counted kKeyframeTie farther; the role's own track
      // counted kKeyframeKeep nearer: where a marker hides behind another, the other's track
      // may take its detection for a frame and the hidden one's track coasts a few pixels off.
      int best = -1;
      double best_d = radius;
      const int own = f0 > 0 ? follow[p][f0 - 1] : -1;
      for (int64_t t = 0; t < T; ++t) {
        const uint8_t st = res.tracks_state[f0 * T + t];
        if (st == 0) continue;
        const double d =
            std::hypot(xy(static_cast<int>(t), f0)[0] - ks[i].x, xy(static_cast<int>(t), f0)[1] - ks[i].y) +
            (st == 2 ? kKeyframeTie : 0.0) - (t == own ? kKeyframeKeep : 0.0);
        if (d <= best_d) best_d = d, best = static_cast<int>(t);
      }
      if (best < 0) {
        summary->warnings.push_back(
            fmt::format("key frame {} {}: no track within {:.1f} px of ({:.1f}, {:.1f})", f0, ks[i].role,
                        radius, ks[i].x, ks[i].y));
        continue;
      }
      const int64_t from = i == 0 ? tracks[best].first : f0;
      for (int64_t f = from; f < f1; ++f) {
        begin[p][f] = from, end[p][f] = f1;
        if (state(best, f)) follow[p][f] = best;
      }
    }
  }

  if (o.stitch) {
    const double gate = tracker.gate();
    for (int64_t f = 1; f < F; ++f)
      for (int p = 0; p < P; ++p) {
        if (follow[p][f] >= 0 || end[p][f] < 0) continue;
        const int t = follow[p][f - 1];
        if (t < 0 || state(t, f) != 0) continue;  // only where the role's track just ended
        const float* a = xy(t, f - 1);
        float vx = 0, vy = 0;
        const bool moving = state(t, f - 2) != 0;
        if (moving) vx = a[0] - xy(t, f - 2)[0], vy = a[1] - xy(t, f - 2)[1];
        int best = -1;
        double best_cost = 1.0;
        for (int u = 0; u < T; ++u) {
          const int64_t g = tracks[u].first;
          if (g < f || g > f + o.max_coast_frames || g >= end[p][f]) continue;
          const double gap = static_cast<double>(g - (f - 1));
          // Where its velocity carries the lost marker, or where it stopped (a hoof landing). A
          // track seen once has no velocity: its marker may have moved up to about a gate per
          // frame (a hoof in mid-swing).
          const double d =
              std::min<double>(std::hypot(xy(u, g)[0] - (a[0] + vx * gap), xy(u, g)[1] - (a[1] + vy * gap)),
                               std::hypot(xy(u, g)[0] - a[0], xy(u, g)[1] - a[1])) /
              (gate * (moving ? 1 + o.coast_gate_growth * gap : 1 + gap));
          if (d >= best_cost) continue;
          bool taken = false;
          for (int q = 0; q < P && !taken; ++q) taken = follow[q][g] == u;
          if (!taken) best = u, best_cost = d;
        }
        if (best < 0) continue;
        for (int64_t g = tracks[best].first; g < end[p][f] && state(best, g); ++g) follow[p][g] = best;
        ++summary->stitched;
      }
  }

  auto part = [&](const char* name) {
    for (int p = 0; p < P; ++p)
      if (parts[p] == name) return p;
    return -1;
  };
  if (o.repair_order) {
    // Facing direction along image u: +1 when the head lies at larger u than the withers.
    double facing = 0;
    const int ph = part("head"), pr = part("root");
    if (ph >= 0 && pr >= 0)
      for (int64_t f = 0; f < F; ++f)
        if (follow[ph][f] >= 0 && follow[pr][f] >= 0)
          facing += xy(follow[ph][f], f)[0] - xy(follow[pr][f], f)[0];
    if (facing == 0)
      for (const auto& [fore, hind] : {std::pair{"hoof_lf", "hoof_lh"}, std::pair{"hoof_rf", "hoof_rh"}}) {
        const int a = part(fore), b = part(hind);
        if (a < 0 || b < 0) continue;
        for (const auto& ka : keys[a])
          for (const auto& kb : keys[b])
            if (ka.frame == kb.frame) facing += ka.x - kb.x;
      }
    const double sign = facing > 0 ? 1.0 : facing < 0 ? -1.0 : 0.0;
    for (const auto& [fore, hind] : {std::pair{"hoof_lf", "hoof_lh"}, std::pair{"hoof_rf", "hoof_rh"}}) {
      const int a = part(fore), b = part(hind);
      if (a < 0 || b < 0 || sign == 0) continue;
      int run = 0;  // consecutive detected samples out of order
      int64_t first = -1;
      for (int64_t f = 0; f < F; ++f) {
        const int ta = follow[a][f], tb = follow[b][f];
        // Detected samples only: a coasting prediction may cross its neighbour without a swap.
        if (state(ta, f) != 1 || state(tb, f) != 1) continue;
        if (sign * (xy(ta, f)[0] - xy(tb, f)[0]) >= -o.order_margin_px) {
          run = 0;
          continue;
        }
        // A real walk may put the hind hoof a few pixels ahead for a frame or two (the fore
        // hoof just lifting, the hind one landing beyond its print); a swap lasts.
        if (run++ == 0) first = f;
        if (run < o.order_persistence) continue;
        run = 0;
        // The meeting: the closest approach of the two roles before the first frame out of
        // order, inside both roles' current intervals (a key frame is never overruled).
        const int64_t lo = std::max({first - o.max_coast_frames, begin[a][f], begin[b][f], int64_t{0}});
        int64_t g = -1;
        double gd = tracker.gate();
        for (int64_t h = first - 1; h >= lo; --h) {
          if (follow[a][h] < 0 || follow[b][h] < 0) continue;
          const double d = std::hypot(xy(follow[a][h], h)[0] - xy(follow[b][h], h)[0],
                                      xy(follow[a][h], h)[1] - xy(follow[b][h], h)[1]);
          if (d < gd) gd = d, g = h;
        }
        if (g < 0) continue;
        const std::vector<int> old_a = follow[a], old_b = follow[b];
        // Each role takes the other's track to the end of its own interval; where the other's
        // interval ended first, it keeps following that track.
        auto take = [&](std::vector<int>& dst, const std::vector<int>& src, int64_t dst_end,
                        int64_t src_end) {
          const int carry = src_end > g + 1 ? src[src_end - 1] : -1;
          for (int64_t h = g + 1; h < dst_end; ++h)
            dst[h] = h < src_end ? src[h] : (state(carry, h) ? carry : -1);
        };
        const int64_t ea = end[a][f], eb = end[b][f];
        take(follow[a], old_b, ea, eb);
        take(follow[b], old_a, eb, ea);
        ++summary->order_repairs;
      }
    }
  }

  // Output, and per role the tracks followed and the key frames that moved it off a live track.
  auto put = [&](int p, int64_t f, int track) {
    const uint8_t st = state(track, f);
    if (st == 0) return;
    res.roles.at(f, p)[0] = xy(track, f)[0];
    res.roles.at(f, p)[1] = xy(track, f)[1];
    res.roles.likelihood[f * P + p] = st == 1 ? 1.f : 0.5f;
  };
  for (int p = 0; p < P; ++p) {
    RoleSummary rs;
    rs.role = parts[p];
    for (int64_t f = 0; f < F; ++f) {
      const int t = follow[p][f];
      if (t < 0) continue;
      put(p, f, t);
      if (rs.tracks.empty() || rs.tracks.back() != t) rs.tracks.push_back(t);
    }
    for (size_t i = 1; i < keys[p].size(); ++i) {
      const int64_t f0 = keys[p][i].frame;
      if (f0 <= 0 || f0 >= F) continue;
      const int before = follow[p][f0 - 1], now = follow[p][f0];
      if (before >= 0 && now >= 0 && before != now && state(before, f0) != 0) ++rs.reassignments;
    }
    for (int64_t f = 0; f < F; ++f) {
      const float l = res.roles.likelihood[f * P + p];
      rs.present += l > 0, rs.detected += l == 1.f, rs.coasted += l == 0.5f;
    }
    summary->roles.push_back(rs);
  }
}

// Dense per-frame arrays of the tracks, the role assignment from the key frames, the output.
TrackResult assemble(const Tracker& tracker, const TrackOptions& o, std::span<const KeyFrame> keyframes,
                     TrackSummary summary) {
  TrackResult res;
  const int64_t F = tracker.frames();
  const auto& tracks = tracker.tracks();
  const int64_t T = static_cast<int64_t>(tracks.size());
  res.num_tracks = T;
  res.tracks_xy.assign(F * T * 2, kMissing);
  res.tracks_state.assign(F * T, 0);
  for (const auto& t : tracks)
    for (size_t i = 0; i < t.state.size(); ++i) {
      const int64_t f = t.first + static_cast<int64_t>(i);
      res.tracks_state[f * T + t.id] = t.state[i];
      res.tracks_xy[(f * T + t.id) * 2] = t.xy[i * 2];
      res.tracks_xy[(f * T + t.id) * 2 + 1] = t.xy[i * 2 + 1];
    }
  summary.frames = F;
  summary.tracks = T;
  summary.detections_per_frame = F > 0 ? static_cast<double>(tracker.detections()) / F : 0;

  const double radius = o.keyframe_radius_px > 0 ? o.keyframe_radius_px : tracker.gate();
  std::vector<std::string> parts;
  for (const char* r : kRoleNames)
    for (const auto& k : keyframes)
      if (k.role == r) {
        parts.push_back(r);
        break;
      }
  if (keyframes.empty()) {
    // No labels: every track that lived at least 5 frames is a part of its own.
    for (const auto& t : tracks)
      if (std::count(t.state.begin(), t.state.end(), 1) >= 5) parts.push_back(fmt::format("track_{}", t.id));
  }
  res.roles = Track2D(F, parts, summary.fps);
  res.roles.likelihood.assign(F * parts.size(), 0.f);
  res.roles.meta.name = std::filesystem::path(summary.source).stem().string();
  res.roles.meta.source = summary.source;
  auto put = [&](int part, int64_t f, int track) {
    const uint8_t st = res.tracks_state[f * T + track];
    if (st == 0) return;
    res.roles.at(f, part)[0] = res.tracks_xy[(f * T + track) * 2];
    res.roles.at(f, part)[1] = res.tracks_xy[(f * T + track) * 2 + 1];
    res.roles.likelihood[f * parts.size() + part] = st == 1 ? 1.f : 0.5f;
  };

  if (keyframes.empty()) {
    int p = 0;
    for (const auto& t : tracks) {
      if (std::count(t.state.begin(), t.state.end(), 1) < 5) continue;
      for (int64_t f = 0; f < F; ++f) put(p, f, t.id);
      ++p;
    }
  }
  if (!keyframes.empty()) label_roles(res, tracker, o, keyframes, parts, radius, &summary);
  res.summary = std::move(summary);
  return res;
}

void check_keyframes(std::span<const KeyFrame> keyframes, int64_t frames, int width, int height,
                     const std::string& source) {
  for (size_t i = 0; i < keyframes.size(); ++i) {
    const auto& k = keyframes[i];
    if (!known_role(k.role))
      throw InvalidArgument(
          fmt::format("key frame {}: unknown role '{}' (known: {})", i, k.role, role_list()));
    if (k.frame < 0 || k.frame >= frames)
      throw InvalidArgument(fmt::format("key frame {}: frame {} does not exist in {} ({} frames, 0-{})", i,
                                        k.frame, source, frames, frames - 1));
    if (!(k.x >= -0.5 && k.x <= width - 0.5 && k.y >= -0.5 && k.y <= height - 0.5))
      throw InvalidArgument(fmt::format("key frame {}: point ({:g}, {:g}) lies outside the {}x{} image", i,
                                        k.x, k.y, width, height));
  }
}

const cv::Scalar kRoleColours[7] = {{60, 60, 255}, {60, 220, 60}, {255, 160, 40}, {0, 220, 255},
                                    {255, 0, 255}, {255, 255, 0}, {40, 120, 255}};

// Draws tracks (grey), role tracks (coloured, labelled) and short trails on a BGR frame.
void draw_overlay(cv::Mat& bgr, const TrackResult& res, int64_t f) {
  const int64_t T = res.num_tracks;
  for (int64_t t = 0; t < T; ++t) {
    if (res.tracks_state[f * T + t] == 0) continue;
    const cv::Point2f p(res.tracks_xy[(f * T + t) * 2], res.tracks_xy[(f * T + t) * 2 + 1]);
    cv::circle(bgr, p, 7, cv::Scalar(160, 160, 160), 1, cv::LINE_AA);
  }
  const Track2D& r = res.roles;
  for (int p = 0; p < r.num_points(); ++p) {
    const cv::Scalar colour = kRoleColours[p % 7];
    for (int64_t g = std::max<int64_t>(1, f - 12); g <= f; ++g)
      if (r.present(g, p) && r.present(g - 1, p))
        cv::line(bgr, cv::Point2f(r.at(g - 1, p)[0], r.at(g - 1, p)[1]),
                 cv::Point2f(r.at(g, p)[0], r.at(g, p)[1]), colour, 1, cv::LINE_AA);
    if (!r.present(f, p)) continue;
    const cv::Point2f c(r.at(f, p)[0], r.at(f, p)[1]);
    const bool coasting = r.likelihood[f * r.num_points() + p] < 1.f;
    cv::circle(bgr, c, 9, colour, coasting ? 1 : 2, cv::LINE_AA);
    cv::putText(bgr, r.points[p], c + cv::Point2f(10, -8), cv::FONT_HERSHEY_SIMPLEX, 0.4, colour, 1,
                cv::LINE_AA);
  }
  cv::putText(bgr, fmt::format("frame {}", f), cv::Point(8, 18), cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

cv::Mat to_gray(const cv::Mat& frame) {
  if (frame.channels() == 1) return frame;
  cv::Mat g;
  cv::cvtColor(frame, g, frame.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return g;
}

cv::VideoCapture open_video(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw FormatError(path.string(), "byte 0", "expected a video file, found no such file");
  detail::quiet_ffmpeg();
  cv::VideoCapture cap(path.string(), cv::CAP_FFMPEG);
  if (!cap.isOpened())
    throw FormatError(path.string(), "byte 0",
                      "expected a video FFmpeg can decode, found an unreadable or non-video file");
  return cap;
}

}  // namespace

bool TrackOptions::IsValid(std::string* error) const {
  if (!detect.IsValid(error)) return false;
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (lk_window < 5 || lk_window > 101)
    return fail(fmt::format("track: LK window must be 5-101, found {}", lk_window));
  if (lk_levels < 0 || lk_levels > 8)
    return fail(fmt::format("track: LK levels must be 0-8, found {}", lk_levels));
  if (gate_px < 0 || keyframe_radius_px < 0) return fail("track: gate and key-frame radius must be >= 0");
  if (max_coast_frames < 0) return fail("track: max coast frames must be >= 0");
  if (coast_gate_growth < 0) return fail("track: coast gate growth must be >= 0");
  if (!(ambiguity_ratio > 0 && ambiguity_ratio <= 1)) return fail("track: ambiguity ratio must be in (0, 1]");
  if (!(order_margin_px >= 0) || !std::isfinite(order_margin_px))
    return fail(fmt::format("track: order margin must be >= 0 px, found {:g}", order_margin_px));
  if (order_persistence < 1)
    return fail(fmt::format("track: order persistence must be >= 1 frame, found {}", order_persistence));
  return true;
}

int64_t video_frame_count(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return 0;
  detail::quiet_ffmpeg();
  cv::VideoCapture cap(path.string(), cv::CAP_FFMPEG);
  if (!cap.isOpened()) return 0;
  const double n = cap.get(cv::CAP_PROP_FRAME_COUNT);
  return n > 0 && std::isfinite(n) ? static_cast<int64_t>(n) : 0;
}

// ---- key frames ----

std::vector<KeyFrame> parse_keyframes(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw FormatError(source, fmt::format("byte {}", e.byte),
                      "expected a JSON array of key frames, found invalid JSON");
  }
  if (!j.is_array())
    throw FormatError(source, "top level", "expected a JSON array of {frame, role, x, y} objects");
  std::vector<KeyFrame> out;
  for (size_t i = 0; i < j.size(); ++i) {
    const auto& e = j[i];
    const std::string place = fmt::format("key frame {}", i);
    if (!e.is_object()) throw FormatError(source, place, "expected an object {frame, role, x, y}");
    for (const char* key : {"frame", "role", "x", "y"})
      if (!e.contains(key))
        throw FormatError(source, place, fmt::format("expected key \"{}\", found none", key));
    if (!e["frame"].is_number_integer()) throw FormatError(source, place, "expected an integer frame");
    if (!e["role"].is_string()) throw FormatError(source, place, "expected a role name string");
    if (!e["x"].is_number() || !e["y"].is_number())
      throw FormatError(source, place, "expected numbers x and y");
    KeyFrame k;
    k.frame = e["frame"].get<int64_t>();
    k.role = e["role"].get<std::string>();
    k.x = e["x"].get<double>(), k.y = e["y"].get<double>();
    if (k.frame < 0)
      throw FormatError(source, place, fmt::format("expected a frame >= 0, found {}", k.frame));
    if (!known_role(k.role))
      throw FormatError(source, place, fmt::format("expected a role of {}, found '{}'", role_list(), k.role));
    if (!std::isfinite(k.x) || !std::isfinite(k.y))
      throw FormatError(source, place, "expected finite x and y");
    out.push_back(k);
  }
  return out;
}

std::vector<KeyFrame> read_keyframes(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw FormatError(path.string(), "byte 0", "expected a readable key-frame file, found none");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_keyframes(ss.str(), path.string());
}

std::string keyframes_to_json(std::span<const KeyFrame> keyframes) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& k : keyframes) j.push_back({{"frame", k.frame}, {"role", k.role}, {"x", k.x}, {"y", k.y}});
  return j.dump(1);
}

// ---- tracking ----

TrackResult track_frames(std::span<const GrayImage> frames, double fps, const TrackOptions& options,
                         std::span<const KeyFrame> keyframes, const std::string& source) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument(error);
  if (frames.empty()) throw FormatError(source, "frame 0", "expected at least one frame, found none");
  TrackSummary s;
  s.source = source, s.fps = fps, s.width = frames[0].width, s.height = frames[0].height;
  check_keyframes(keyframes, static_cast<int64_t>(frames.size()), s.width, s.height, source);
  const auto t0 = Clock::now();
  Tracker tracker(options, s.width, &s);
  for (const auto& f : frames) tracker.push(detail::as_mat(f));
  tracker.finish();
  s.seconds = since(t0);
  s.frames_per_second = s.seconds > 0 ? static_cast<double>(frames.size()) / s.seconds : 0;
  return assemble(tracker, options, keyframes, std::move(s));
}

TrackResult track_video(const std::filesystem::path& path, const TrackOptions& options,
                        std::span<const KeyFrame> keyframes, const TrackIO& io, Progress* progress) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument(error);
  for (const auto& k : keyframes)
    if (!known_role(k.role))
      throw InvalidArgument(fmt::format("key frame: unknown role '{}' (known: {})", k.role, role_list()));
  cv::VideoCapture cap = open_video(path);
  TrackSummary s;
  s.source = path.string();
  s.fps = cap.get(cv::CAP_PROP_FPS);
  if (!(s.fps > 0) || !std::isfinite(s.fps))
    s.fps = 30.0, s.warnings.push_back("the video gives no frame rate; 30 assumed (set it with --input-fps)");
  const auto t0 = Clock::now();
  std::unique_ptr<Tracker> tracker;
  cv::Mat frame;
  for (;;) {
    auto td = Clock::now();
    if (!cap.read(frame) || frame.empty()) break;
    const cv::Mat gray = to_gray(frame);
    s.decode_seconds += since(td);
    if (!tracker) {
      s.width = gray.cols, s.height = gray.rows;
      tracker = std::make_unique<Tracker>(options, s.width, &s);
    }
    tracker->push(gray);
    if (progress) progress->update(tracker->frames());
  }
  if (!tracker || tracker->frames() == 0)
    throw FormatError(path.string(), "frame 0", "expected at least one video frame, found none");
  tracker->finish();
  s.seconds = since(t0);
  s.frames_per_second = static_cast<double>(tracker->frames()) / std::max(1e-9, s.seconds);
  check_keyframes(keyframes, tracker->frames(), s.width, s.height, path.string());
  TrackResult res = assemble(*tracker, options, keyframes, std::move(s));

  if (!io.preview.empty() || !io.preview_png.empty()) {
    cv::VideoCapture again = open_video(path);
    cv::VideoWriter writer;
    const auto tmp = detail::partial_path(io.preview);
    if (!io.preview.empty()) {
      writer.open(tmp.string(), cv::CAP_FFMPEG, detail::fourcc_for(io.preview, "auto"), res.summary.fps,
                  cv::Size(res.summary.width, res.summary.height), true);
      if (!writer.isOpened())
        throw Error(io.preview.string() + ": cannot open a video writer for the preview");
    }
    cv::Mat bgr;
    for (int64_t f = 0; f < res.summary.frames && again.read(frame); ++f) {
      if (frame.channels() == 1)
        cv::cvtColor(frame, bgr, cv::COLOR_GRAY2BGR);
      else
        bgr = frame.clone();
      draw_overlay(bgr, res, f);
      if (writer.isOpened()) writer.write(bgr);
      if (!io.preview_png.empty() &&
          f == std::clamp<int64_t>(io.preview_png_frame, 0, res.summary.frames - 1))
        if (!cv::imwrite(io.preview_png.string(), bgr))
          throw Error(io.preview_png.string() + ": cannot write the PNG");
    }
    if (writer.isOpened()) {
      writer.release();
      std::error_code ec;
      std::filesystem::rename(tmp, io.preview, ec);
      if (ec) throw Error(io.preview.string() + ": cannot move the preview into place: " + ec.message());
    }
  }
  return res;
}

std::string TrackSummary::to_json() const {
  nlohmann::json j;
  j["source"] = source;
  j["width"] = width, j["height"] = height, j["fps"] = fps, j["frames"] = frames;
  j["tracks"] = tracks;
  j["detections_per_frame"] = detections_per_frame;
  j["ambiguous"] = ambiguous;
  j["reacquired"] = reacquired;
  j["stitched"] = stitched;
  j["order_repairs"] = order_repairs;
  j["seconds"] = {{"total", seconds},
                  {"decode", decode_seconds},
                  {"detect", detect_seconds},
                  {"flow", flow_seconds},
                  {"assign", assign_seconds}};
  j["frames_per_second"] = frames_per_second;
  nlohmann::json roles_j = nlohmann::json::array();
  for (const auto& r : roles)
    roles_j.push_back({{"role", r.role},
                       {"present", r.present},
                       {"detected", r.detected},
                       {"coasted", r.coasted},
                       {"tracks", r.tracks},
                       {"reassignments", r.reassignments}});
  j["roles"] = roles_j;
  j["warnings"] = warnings;
  return j.dump(2);
}

// ---- scoring ----

TrackingScore score_tracks(const Track2D& roles, const GroundTruth& truth, double tolerance_px,
                           double id_radius_px) {
  TrackingScore s;
  s.tolerance_px = tolerance_px;
  const int M = static_cast<int>(truth.markers.size());
  double err_sum = 0;
  int64_t err_n = 0;
  const int64_t F = std::min(roles.num_frames, truth.frames);
  for (int p = 0; p < roles.num_points(); ++p) {
    const int m = truth.role_marker(roles.points[p]);
    if (m < 0) continue;
    RoleScore rs;
    double rerr = 0;
    int64_t rn = 0;
    int last_id = -1;
    for (int64_t f = 0; f < F; ++f) {
      const bool present = roles.present(f, p);
      s.present += present;
      if (present) {
        // Identity: the marker nearest the output, if within id_radius_px.
        int id = -1;
        double best = id_radius_px;
        for (int k = 0; k < M; ++k) {
          const float* q = truth.pixel(f, k);
          if (std::isnan(q[0])) continue;
          const double d = std::hypot(q[0] - roles.at(f, p)[0], q[1] - roles.at(f, p)[1]);
          if (d < best) best = d, id = k;
        }
        if (id >= 0) {
          if (last_id >= 0 && id != last_id) ++rs.id_switches;
          if (id != m) ++s.wrong_frames;
          last_id = id;
        }
      }
      if (!truth.is_visible(f, m)) continue;
      ++rs.visible;
      if (!present) continue;
      const double d =
          std::hypot(truth.pixel(f, m)[0] - roles.at(f, p)[0], truth.pixel(f, m)[1] - roles.at(f, p)[1]);
      rerr += d, ++rn;
      if (d <= tolerance_px) ++rs.within;
    }
    rs.mean_error_px = rn ? rerr / rn : 0;
    err_sum += rerr, err_n += rn;
    s.visible += rs.visible, s.within += rs.within, s.id_switches += rs.id_switches;
    s.roles[roles.points[p]] = rs;
  }
  s.within_fraction = s.visible ? static_cast<double>(s.within) / s.visible : 0;
  s.mean_error_px = err_n ? err_sum / err_n : 0;
  return s;
}

std::string TrackingScore::to_json() const {
  nlohmann::json j;
  j["tolerance_px"] = tolerance_px;
  j["visible"] = visible, j["within"] = within, j["present"] = present;
  j["within_fraction"] = within_fraction;
  j["mean_error_px"] = mean_error_px;
  j["id_switches"] = id_switches;
  j["wrong_frames"] = wrong_frames;
  nlohmann::json r = nlohmann::json::object();
  for (const auto& [name, rs] : roles)
    r[name] = {{"visible", rs.visible},
               {"within", rs.within},
               {"mean_error_px", rs.mean_error_px},
               {"id_switches", rs.id_switches}};
  j["roles"] = r;
  return j.dump(2);
}

}  // namespace quadmotion::video
