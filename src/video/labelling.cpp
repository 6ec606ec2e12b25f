// Key-frame labelling and the repairs of what a frame-by-frame tracker gets wrong at the
// hooves (tracker.hpp: assemble).
#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "tracker.hpp"

namespace quadmotion::video::detail {
namespace {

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

// The role assignment under construction: per role and frame the track it follows and the
// labelled interval holding the frame, over the dense track arrays of `res`.
struct Labelling {
  Labelling(TrackResult& r, const Tracker& t, const std::vector<std::string>& role_parts)
      : res(r),
        tracker(t),
        parts(role_parts),
        F(t.frames()),
        T(r.num_tracks),
        P(static_cast<int>(role_parts.size())),
        follow(P, std::vector<int>(F, -1)),
        begin(P, std::vector<int64_t>(F, -1)),
        end(P, std::vector<int64_t>(F, -1)),
        keys(P) {
    assert(static_cast<int64_t>(res.tracks_state.size()) == F * T);
  }

  uint8_t state(int t, int64_t f) const {
    return t >= 0 && f >= 0 && f < F ? res.tracks_state[f * T + t] : uint8_t{0};
  }
  float* xy(int t, int64_t f) const { return &res.tracks_xy[(f * T + t) * 2]; }
  int part(const char* name) const {
    for (int p = 0; p < P; ++p)
      if (parts[p] == name) return p;
    return -1;
  }

  TrackResult& res;
  const Tracker& tracker;
  const std::vector<std::string>& parts;
  const int64_t F, T;
  const int P;
  std::vector<std::vector<int>> follow;
  // Per role and frame: [begin, end) of the labelled interval holding the frame (-1: none).
  std::vector<std::vector<int64_t>> begin, end;
  std::vector<std::vector<KeyFrame>> keys;
};

// Each key frame gives its role the track nearest the point at that frame, followed until the
// role's next key frame (the first key frame also backwards to the track's start).
void label_from_keyframes(Labelling& L, std::span<const KeyFrame> keyframes, double radius,
                          TrackSummary* summary) {
  const auto& tracks = L.tracker.tracks();
  const int64_t F = L.F, T = L.T;
  auto& follow = L.follow;
  for (int p = 0; p < L.P; ++p) {
    for (const auto& k : keyframes)
      if (k.role == L.parts[p]) L.keys[p].push_back(k);
    auto& ks = L.keys[p];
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
        const uint8_t st = L.res.tracks_state[f0 * T + t];
        if (st == 0) continue;
        const double d = std::hypot(L.xy(static_cast<int>(t), f0)[0] - ks[i].x,
                                    L.xy(static_cast<int>(t), f0)[1] - ks[i].y) +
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
        L.begin[p][f] = from, L.end[p][f] = f1;
        if (L.state(best, f)) follow[p][f] = best;
      }
    }
  }
}

// A role whose track ends inside its interval continues on the first track that starts within
// max_coast_frames where the ended track's velocity puts it, and that no other role follows.
void stitch(Labelling& L, const TrackOptions& o, TrackSummary* summary) {
  const auto& tracks = L.tracker.tracks();
  const int64_t F = L.F;
  const int T = static_cast<int>(L.T), P = L.P;
  auto& follow = L.follow;
  auto& end = L.end;
  const double gate = L.tracker.gate();
  for (int64_t f = 1; f < F; ++f)
    for (int p = 0; p < P; ++p) {
      if (follow[p][f] >= 0 || end[p][f] < 0) continue;
      const int t = follow[p][f - 1];
      if (t < 0 || L.state(t, f) != 0) continue;  // only where the role's track just ended
      const float* a = L.xy(t, f - 1);
      float vx = 0, vy = 0;
      const bool moving = L.state(t, f - 2) != 0;
      if (moving) vx = a[0] - L.xy(t, f - 2)[0], vy = a[1] - L.xy(t, f - 2)[1];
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
            std::min<double>(std::hypot(L.xy(u, g)[0] - (a[0] + vx * gap), L.xy(u, g)[1] - (a[1] + vy * gap)),
                             std::hypot(L.xy(u, g)[0] - a[0], L.xy(u, g)[1] - a[1])) /
            (gate * (moving ? 1 + o.coast_gate_growth * gap : 1 + gap));
        if (d >= best_cost) continue;
        bool taken = false;
        for (int q = 0; q < P && !taken; ++q) taken = follow[q][g] == u;
        if (!taken) best = u, best_cost = d;
      }
      if (best < 0) continue;
      for (int64_t g = tracks[best].first; g < end[p][f] && L.state(best, g); ++g) follow[p][g] = best;
      ++summary->stitched;
    }
}

constexpr std::pair<const char*, const char*> kSides[2] = {{"hoof_lf", "hoof_lh"}, {"hoof_rf", "hoof_rh"}};

// Facing direction along image u: +1 when the head lies at larger u than the withers (else
// from the hoof key frames: fore ahead of hind), 0 when neither tells.
double facing_sign(const Labelling& L) {
  const auto& follow = L.follow;
  double facing = 0;
  const int ph = L.part("head"), pr = L.part("root");
  if (ph >= 0 && pr >= 0)
    for (int64_t f = 0; f < L.F; ++f)
      if (follow[ph][f] >= 0 && follow[pr][f] >= 0)
        facing += L.xy(follow[ph][f], f)[0] - L.xy(follow[pr][f], f)[0];
  if (facing == 0)
    for (const auto& [fore, hind] : kSides) {
      const int a = L.part(fore), b = L.part(hind);
      if (a < 0 || b < 0) continue;
      for (const auto& ka : L.keys[a])
        for (const auto& kb : L.keys[b])
          if (ka.frame == kb.frame) facing += ka.x - kb.x;
    }
  return facing > 0 ? 1.0 : facing < 0 ? -1.0 : 0.0;
}

// The two roles of one side exchange tracks from their closest approach before `first`
// (within max_coast_frames, inside both roles' current intervals: a key frame is never
// overruled) to the end of their intervals. False when they never came within a gate.
bool swap_side(Labelling& L, const TrackOptions& o, int a, int b, int64_t first, int64_t f) {
  auto& follow = L.follow;
  const int64_t lo = std::max({first - o.max_coast_frames, L.begin[a][f], L.begin[b][f], int64_t{0}});
  int64_t g = -1;
  double gd = L.tracker.gate();
  for (int64_t h = first - 1; h >= lo; --h) {
    if (follow[a][h] < 0 || follow[b][h] < 0) continue;
    const double d = std::hypot(L.xy(follow[a][h], h)[0] - L.xy(follow[b][h], h)[0],
                                L.xy(follow[a][h], h)[1] - L.xy(follow[b][h], h)[1]);
    if (d < gd) gd = d, g = h;
  }
  if (g < 0) return false;
  const std::vector<int> old_a = follow[a], old_b = follow[b];
  // Each role takes the other's track to the end of its own interval; where the other's
  // interval ended first, it keeps following that track.
  auto take = [&](std::vector<int>& dst, const std::vector<int>& src, int64_t dst_end, int64_t src_end) {
    const int carry = src_end > g + 1 ? src[src_end - 1] : -1;
    for (int64_t h = g + 1; h < dst_end; ++h)
      dst[h] = h < src_end ? src[h] : (L.state(carry, h) ? carry : -1);
  };
  const int64_t ea = L.end[a][f], eb = L.end[b][f];
  take(follow[a], old_b, ea, eb);
  take(follow[b], old_a, eb, ea);
  return true;
}

// At every instant a fore hoof is ahead (in the facing direction) of the hind hoof of its
// side; when the fore role's detected position stays behind the hind role's by more than
// order_margin_px for order_persistence frames, the two tracks exchanged markers where they met.
void repair_order(Labelling& L, const TrackOptions& o, TrackSummary* summary) {
  const double sign = facing_sign(L);
  for (const auto& [fore, hind] : kSides) {
    const int a = L.part(fore), b = L.part(hind);
    if (a < 0 || b < 0 || sign == 0) continue;
    int run = 0;  // consecutive detected samples out of order
    int64_t first = -1;
    for (int64_t f = 0; f < L.F; ++f) {
      const int ta = L.follow[a][f], tb = L.follow[b][f];
      // Detected samples only: a coasting prediction may cross its neighbour without a swap.
      if (L.state(ta, f) != 1 || L.state(tb, f) != 1) continue;
      if (sign * (L.xy(ta, f)[0] - L.xy(tb, f)[0]) >= -o.order_margin_px) {
        run = 0;
        continue;
      }
      // A real walk may put the hind hoof a few pixels ahead for a frame or two (the fore
      // hoof just lifting, the hind one landing beyond its print); a swap lasts.
      if (run++ == 0) first = f;
      if (run < o.order_persistence) continue;
      run = 0;
      if (swap_side(L, o, a, b, first, f)) ++summary->order_repairs;
    }
  }
}

// Output, and per role the tracks followed and the key frames that moved it off a live track.
void write_roles(const Labelling& L, TrackSummary* summary) {
  TrackResult& res = L.res;
  const int P = L.P;
  auto put = [&](int p, int64_t f, int track) {
    const uint8_t st = L.state(track, f);
    if (st == 0) return;
    res.roles.at(f, p)[0] = L.xy(track, f)[0];
    res.roles.at(f, p)[1] = L.xy(track, f)[1];
    res.roles.likelihood[f * P + p] = st == 1 ? 1.f : 0.5f;
  };
  for (int p = 0; p < P; ++p) {
    RoleSummary rs;
    rs.role = L.parts[p];
    for (int64_t f = 0; f < L.F; ++f) {
      const int t = L.follow[p][f];
      if (t < 0) continue;
      put(p, f, t);
      if (rs.tracks.empty() || rs.tracks.back() != t) rs.tracks.push_back(t);
    }
    for (size_t i = 1; i < L.keys[p].size(); ++i) {
      const int64_t f0 = L.keys[p][i].frame;
      if (f0 <= 0 || f0 >= L.F) continue;
      const int before = L.follow[p][f0 - 1], now = L.follow[p][f0];
      if (before >= 0 && now >= 0 && before != now && L.state(before, f0) != 0) ++rs.reassignments;
    }
    for (int64_t f = 0; f < L.F; ++f) {
      const float l = res.roles.likelihood[f * P + p];
      rs.present += l > 0, rs.detected += l == 1.f, rs.coasted += l == 0.5f;
    }
    summary->roles.push_back(rs);
  }
}

void label_roles(TrackResult& res, const Tracker& tracker, const TrackOptions& o,
                 std::span<const KeyFrame> keyframes, const std::vector<std::string>& parts, double radius,
                 TrackSummary* summary) {
  Labelling L(res, tracker, parts);
  label_from_keyframes(L, keyframes, radius, summary);
  if (o.stitch) stitch(L, o, summary);
  if (o.repair_order) repair_order(L, o, summary);
  write_roles(L, summary);
}

}  // namespace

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

}  // namespace quadmotion::video::detail
