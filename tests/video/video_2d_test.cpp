// Video module, end to end: recognition and reconstruction from tracked rendered videos
// against the same from the exact 2D projection of the same frames (the "shown by":
// the video's gait in at least 95% of frames; reconstruction error within 1.5x of the error on
// the exact projection). The database holds other horses (synthetic seed 2); the videos are
// horse 0 of seed 1, 6 s, 640x360, mp4v, tracked from one key frame per role.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "quadmotion/markerset.hpp"
#include "quadmotion/recognition.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/synth.hpp"
#include "quadmotion/video.hpp"
#include "test_support.hpp"

namespace qv = quadmotion::video;
namespace qr = quadmotion::reconstruction;
namespace qs = quadmotion::synth;
namespace rec = quadmotion::recognition;
using quadmotion::testing::temp_dir;

namespace {

// The multi-view index of a database of other horses: seed 2, five horses, walk and trot, two
// 10 s trials each (docs/video.md's documented run: synth --seed 2 --trials 2 --seconds 10).
const qr::MultiViewIndex& index_of_other_horses() {
  static const qr::MultiViewIndex mv = [] {
    qs::SynthOptions so;
    so.seed = 2;
    so.markerset = "horse-vhdc";
    so.trials = 2;
    so.seconds = 10;
    std::vector<quadmotion::Motion> motions;
    for (int h = 0; h < so.horses; ++h)
      for (qs::Gait g : so.gaits)
        for (int take = 1; take <= so.trials; ++take)
          motions.push_back(qs::generate_trial(so, h, g, take).motion);
    return qr::MultiViewIndex::build(motions, quadmotion::builtin_markerset("horse-vhdc"), {});
  }();
  return mv;
}

// A rendered video of seed 1 horse 0, its ground truth and the tracker's output from one key
// frame per role (the first frame where the role's marker is visible).
struct TrackedVideo {
  qv::GroundTruth truth;
  qv::TrackResult tracked;
  qv::TrackingScore score;
};

const TrackedVideo& tracked(qs::Gait gait) {
  static std::map<qs::Gait, TrackedVideo> cache;
  if (auto it = cache.find(gait); it != cache.end()) return it->second;
  static const auto dir = temp_dir("video-2d");
  qv::RenderOptions ro;
  qs::SynthOptions so;
  so.seed = 1;
  so.markerset = "horse-vhdc";
  const auto motion = quadmotion::synth::video_motion(so, 0, gait, 1, 6.0, ro);
  const auto path = dir / (qs::gait_name(gait) + ".mp4");
  TrackedVideo v;
  v.truth = qv::render_video(motion, ro, path);
  const auto keys = v.truth.first_keyframes();
  v.tracked = qv::track_video(path, {}, keys);
  v.score = qv::score_tracks(v.tracked.roles, v.truth);
  return cache.emplace(gait, std::move(v)).first->second;
}

// 2D input from a role track through the renderer's pinhole intrinsics, with the truth (the
// exposure-mean 3D markers, normalised) attached for the reconstruction error.
qr::Input2D input_of(const quadmotion::Track2D& track, const qv::GroundTruth& truth) {
  qr::CameraModel cam;
  cam.kind = qr::CameraModel::Kind::kPinhole;
  cam.intrinsics = truth.camera.intrinsics;
  qr::Input2D in = qr::input_from_track(track, qr::resolve_keypoint_map("roles"), cam);
  const auto& set = quadmotion::builtin_markerset("horse-vhdc");
  in.truth_markers.clear();
  for (const auto& [name, role] : set.markers) in.truth_markers.push_back(name);
  in.truth = qr::normalised_pose(truth.to_motion(), set);
  return in;
}

struct Outcome {
  double scale = 0;
  int64_t frames = 0, valid = 0;
  double right = 0, wrong = 0, unknown = 0;  // fractions of frames (LNG voting)
  std::vector<int> labels;                   // per frame: class index, -1 unknown
  double error_cm = 0, nn_cm = 0;            // head+hooves, full method and nearest neighbour
  qr::ScaleEstimate estimate;                // estimate_scale's candidates (empty when fixed)
};

// fixed_scale > 0: the scale given (as --scale); else estimated, and the reconstruction starts
// from start_scale when that is > 0 (a candidate of the estimate), else from the estimate.
Outcome run(const qr::Input2D& in, qs::Gait gait, double fixed_scale = 0, double start_scale = 0) {
  const auto& mv = index_of_other_horses();
  Outcome o;
  o.frames = in.frames;
  if (fixed_scale <= 0) o.estimate = qr::estimate_scale_candidates(mv, in);
  o.scale = fixed_scale > 0 ? fixed_scale : o.estimate.scale;
  const auto query = qr::features_2d(in, o.scale);
  o.valid = query.num_valid();
  const rec::ClassMap classes = rec::class_map(mv.entries());
  // LNG voting as `quadmotion recognize --input2d` runs it: k = 256, window 10, no distance gate.
  rec::RecognizerOptions ro = qr::recognizer_2d_defaults();  // as recognize --input2d
  ro.k = 256, ro.graph.window = 10, ro.radius = 0;
  const auto result = rec::recognize(mv.entries(), mv.index(), classes, query, ro);
  const int want = classes.index_of(qs::gait_name(gait));
  for (const auto& f : result.frames) {
    const int l = f.votes(rec::Method::kLng).label;
    o.labels.push_back(l);
    (l == want ? o.right : l < 0 ? o.unknown : o.wrong) += 1.0 / static_cast<double>(result.frames.size());
  }
  qr::ReconstructionOptions ropt;
  ropt.scale = fixed_scale;
  // reconstruct() would compute the same estimate_scale() itself; passing it saves the time.
  if (fixed_scale <= 0) ropt.scale_start = start_scale > 0 ? start_scale : o.scale;
  const auto r = qr::reconstruct(mv, in, ropt);
  o.error_cm = r.errors.at("full").at("head+hooves");
  o.nn_cm = r.errors.at("nn").at("head+hooves");
  return o;
}

std::string runs_of_unknown(const std::vector<int>& labels) {
  std::string s;
  for (size_t i = 0; i < labels.size();) {
    if (labels[i] >= 0) {
      ++i;
      continue;
    }
    size_t j = i;
    while (j < labels.size() && labels[j] < 0) ++j;
    s += (s.empty() ? "" : ", ") + std::to_string(i) + "-" + std::to_string(j - 1);
    i = j;
  }
  return s.empty() ? "none" : s;
}

void compare(qs::Gait gait) {
  const auto& v = tracked(gait);
  ASSERT_GE(v.score.within_fraction, 0.98);
  const Outcome t = run(input_of(v.tracked.roles, v.truth), gait);
  // The exact projection of every role marker in every frame (hidden ones too), and of the
  // visible samples only (what a perfect detector would see).
  const Outcome exact = run(input_of(v.truth.to_role_track(false), v.truth), gait);
  const Outcome visible = run(input_of(v.truth.to_role_track(true), v.truth), gait);
  // The same exact input at the scale the camera really has (a calibrated distance).
  const Outcome known =
      run(input_of(v.truth.to_role_track(false), v.truth), gait, v.truth.mean_depth("root"));
  // The exact input with the near fore and hind hooves exchanged from the middle on: what a
  // tracker's lasting hoof swap gives recognition.
  auto swapped_track = v.truth.to_role_track(false);
  const int lf = swapped_track.point_index("hoof_lf"), lh = swapped_track.point_index("hoof_lh");
  for (int64_t f = swapped_track.num_frames / 2; f < swapped_track.num_frames; ++f)
    std::swap_ranges(swapped_track.at(f, lf), swapped_track.at(f, lf) + 2, swapped_track.at(f, lh));
  const Outcome swapped = run(input_of(swapped_track, v.truth), gait);
  const std::string gait_name = qs::gait_name(gait);
  const char* g = gait_name.c_str();
  std::printf("%s video: %lld frames, tracking %.2f%% within 2 px, %d ID switches\n", g,
              static_cast<long long>(v.truth.frames), 100 * v.score.within_fraction, v.score.id_switches);
  for (const auto& [name, o] :
       {std::pair{"tracked", &t}, std::pair{"exact 2D", &exact},
        std::pair{"exact 2D, visible only", &visible}, std::pair{"exact 2D, true scale", &known},
        std::pair{"exact 2D, LF/LH swapped", &swapped}})
    std::printf(
        "  %-24s scale %.1f mm/unit, %lld/%lld frames with 5 points; LNG: %.1f%% right %.1f%% wrong %.1f%% "
        "unknown (runs %s); reconstruction head+hooves %.2f cm (nearest neighbour %.2f cm)\n",
        name, o->scale, static_cast<long long>(o->valid), static_cast<long long>(o->frames), 100 * o->right,
        100 * o->wrong, 100 * o->unknown, runs_of_unknown(o->labels).c_str(), o->error_cm, o->nn_cm);
  const double ratio = t.error_cm / exact.error_cm;
  std::printf("  reconstruction error ratio tracked / exact: %.3f\n", ratio);

  // The goals: the video's gait in at least 95% of the frames, no frame given the
  // other gait; reconstruction error within 1.5x of the exact projection's.
  EXPECT_GE(t.right, 0.95);
  EXPECT_LE(t.wrong, 0.02);
  EXPECT_EQ(t.valid, t.frames);  // coasting fills the hidden hooves: every frame has 5 points
  EXPECT_GE(exact.right, 0.95);
  EXPECT_LE(ratio, 1.5);
  // The same-size scale estimate: within 2% of the exact input's (tracking errors are < 2 px).
  EXPECT_NEAR(t.scale / exact.scale, 1.0, 0.02);
  // ... and within 5% of the camera's true scale (measured +1.9% walk, +1.7% trot; the size
  // ratio alone was 19% low), so the absolute error from the tracked video is close to the
  // one at the true scale (measured 8.40 vs 7.13 cm walk, 7.31 vs 6.95 cm trot).
  // One uncalibrated view fixes the scale only up to the sizes of the database's animals: the
  // query can fit a small and a large database horse about equally (seed 2's horses 4 and 0
  // here: 0.86x and 1.02x the truth, residuals within 3%; which one wins changes with the
  // last bits of the arithmetic, GCC -O3 against clang -O1). So either the chosen scale is
  // within 5% of the truth, or the estimate says it is ambiguous and one of its candidates is.
  for (const Outcome* o : {&t, &visible}) {
    std::string c;
    double nearest = 0;
    for (const auto& cand : o->estimate.candidates) {
      c += " " + std::to_string(cand.scale / known.scale);
      if (std::abs(cand.scale / known.scale - 1) < std::abs(nearest / known.scale - 1)) nearest = cand.scale;
    }
    std::printf("  scale candidates / truth:%s\n", c.c_str());
    const bool chosen_right = std::abs(o->scale / known.scale - 1.0) <= 0.05;
    EXPECT_TRUE(chosen_right || o->estimate.ambiguous())
        << "chose " << o->scale / known.scale << "x the truth";
    EXPECT_NEAR(nearest / known.scale, 1.0, 0.05);
  }
  // The absolute error at the candidate nearest the truth (the chosen one when it is).
  double nearest = t.scale;
  for (const auto& cand : t.estimate.candidates)
    if (std::abs(cand.scale / known.scale - 1) < std::abs(nearest / known.scale - 1)) nearest = cand.scale;
  const double error_at_nearest =
      nearest == t.scale ? t.error_cm : run(input_of(v.tracked.roles, v.truth), gait, 0, nearest).error_cm;
  std::printf("  tracked, at the candidate nearest the truth (%.1f mm/unit): %.2f cm\n", nearest,
              error_at_nearest);
  EXPECT_LT(error_at_nearest, 1.3 * known.error_cm);
  // Visible samples only: a frame with a hidden hoof has no F_2D10 (it needs all five points),
  // comes out unknown and restarts the LNG paths. This, not tracking, is what cost the exact
  // projection 7-9% of its frames in last session's run.
  EXPECT_LT(visible.valid, visible.frames);
  EXPECT_GT(visible.unknown, 0.0);
  // A lasting swap of two hooves makes every later frame unknown (no LNG path in the database
  // has a fore hoof behind the hind one), never the wrong gait: the unknown runs of last
  // session's tracked walk (frames 109-129, 144-159) followed such swaps.
  EXPECT_GE(swapped.unknown, 0.45);
  EXPECT_LE(swapped.wrong, 0.02);
}

TEST(Video2D, WalkRecognisedAndReconstructedFromTrackedVideo) { compare(qs::Gait::kWalk); }
TEST(Video2D, TrotRecognisedAndReconstructedFromTrackedVideo) { compare(qs::Gait::kTrot); }

}  // namespace
