// A reconstruction with a known camera keeps the animal's path through the world: a synthetic
// overground walk of a horse the index does not hold, filmed at 30 fps by a known pinhole
// camera from the side, reconstructed with ReconstructionOptions::camera; the root path
// against the true withers, and the stride frequency from cycles and gait on the
// reconstruction against the truth's (the hooves of the reconstruction are noisy: the
// noise-adapted contact detection of include/quadmotion/cycles.hpp). Without the camera the
// poses are root-relative.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "quadmotion/camera.hpp"
#include "quadmotion/cycles.hpp"
#include "quadmotion/gait.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/synth.hpp"

namespace quadmotion::reconstruction {
namespace {

constexpr const char* kSet = "horse14";

// The prior: treadmill walks and trots of horses 0, 1, 3 and 4 (the query is horse 2, a body
// whose size the database brackets: the depth comes from the body size).
const MultiViewIndex& index() {
  static const MultiViewIndex mv = [] {
    synth::SynthOptions o;
    o.horses = 5;
    o.trials = 1;
    o.seconds = 4.0;
    o.markerset = kSet;
    std::vector<Motion> ms;
    for (int h : {0, 1, 3, 4})
      for (synth::Gait g : o.gaits) ms.push_back(synth::generate_trial(o, h, g, 1).motion);
    MultiViewOptions mo;
    mo.grid = ViewGrid::parse("0:10:350", "0:10:30");
    return MultiViewIndex::build(ms, builtin_markerset(kSet), mo);
  }();
  return mv;
}

struct Filmed {
  synth::SynthTrial trial;  // 120 Hz
  Motion truth;             // the trial at 30 fps
  camera::PinholeCamera camera;
  Input2D input;
};

// A horse walks or trots 6 s along +X past a camera 7 m to its side at 1.4 m height; every 4th
// frame of the 120 Hz trial is a 30 fps image; the roles' points projected, no noise.
Filmed film(int horse, synth::Gait gait, int take) {
  {
    Filmed out;
    synth::SynthOptions o;
    o.horses = 5;
    o.seconds = 6.0;
    o.overground = true;
    o.markerset = kSet;
    out.trial = synth::generate_trial(o, horse, gait, take);
    const Motion& m = out.trial.motion;
    const int64_t n = m.num_frames / 4;
    out.truth = Motion(n, m.markers, m.fps / 4);
    for (int64_t f2 = 0; f2 < n; ++f2)
      std::copy(m.xyz.begin() + f2 * 4 * m.stride(), m.xyz.begin() + (f2 * 4 + 1) * m.stride(),
                out.truth.xyz.begin() + f2 * m.stride());
    const RoleIndices roles = resolve_roles(builtin_markerset(kSet), out.truth);
    // The camera looks at the middle of the path.
    const float* a = out.truth.at(0, roles.root);
    const float* b = out.truth.at(n - 1, roles.root);
    const std::array<double, 3> mid{0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 1000.0};
    out.camera = camera::PinholeCamera::look_at({1000, 1000, 640, 360}, {mid[0], mid[1] - 7000, 1400}, mid);
    Track2D t(n, {"head", "root", "heading", "hoof_lf", "hoof_rf", "hoof_lh", "hoof_rh"}, out.truth.fps);
    for (int64_t fr = 0; fr < n; ++fr) {
      auto put = [&](int p, std::array<double, 3> w) {
        const auto px = out.camera.project(w);
        t.at(fr, p)[0] = static_cast<float>(px[0]);
        t.at(fr, p)[1] = static_cast<float>(px[1]);
      };
      std::array<double, 3> head{0, 0, 0};
      for (int h : roles.head)
        for (int k = 0; k < 3; ++k)
          head[static_cast<size_t>(k)] += out.truth.at(fr, h)[k] / roles.head.size();
      put(0, head);
      const int ids[6] = {roles.root,      roles.heading,   roles.hooves[0],
                          roles.hooves[1], roles.hooves[2], roles.hooves[3]};
      for (int p = 0; p < 6; ++p) {
        const float* q = out.truth.at(fr, ids[p]);
        put(p + 1, {q[0], q[1], q[2]});
      }
    }
    CameraModel cm;
    cm.kind = CameraModel::Kind::kPinhole;
    cm.intrinsics = out.camera.intrinsics;
    out.input = input_from_track(t, resolve_keypoint_map("roles"), cm);
    out.input.units = "normalised";
    return out;
  }
}

// Horse 2 (the database brackets its size) walking: the case docs/reconstruction.md tabulates.
const Filmed& filmed() {
  static const Filmed f = film(2, synth::Gait::kWalk, 1);
  return f;
}

// Stride frequency of a motion from cycles (the left fore's cycles) and from gait (the mean over
// the used strides), overground.
std::pair<double, double> stride_hz(const Motion& m) {
  const RoleIndices roles = resolve_roles(builtin_markerset(kSet), m);
  retrieval::CycleOptions co;
  co.overground = true;
  gait::GaitOptions go;
  go.overground = true;
  return {retrieval::detect_cycles(m, roles, co).stride.frequency_hz,
          gait::analyse_gait(m, roles, go).summary.frequency_hz.mean};
}

TEST(WorldPath, StrideFrequencyAndRootPathWithAKnownCamera) {
  const Filmed& f = filmed();
  const RoleIndices roles = resolve_roles(builtin_markerset(kSet), f.truth);
  // Every point in the image over the whole walk.
  for (int64_t fr = 0; fr < f.input.frames; ++fr)
    for (int k = 0; k < kDim2D; ++k) ASSERT_TRUE(std::isfinite(f.input.frame(fr)[k])) << fr;
  retrieval::CycleOptions co;
  co.overground = true;
  const double truth_hz = retrieval::detect_cycles(f.truth, roles, co).stride.frequency_hz;
  EXPECT_NEAR(truth_hz / f.trial.stride_frequency_hz, 1.0, 0.03);  // cycles on the truth

  ReconstructionOptions o;
  o.camera = f.camera;
  const ReconstructionResult r = reconstruct(index(), f.input, o);
  ASSERT_TRUE(r.world);
  const Motion rec = r.to_motion();
  const RoleIndices rroles = resolve_roles(builtin_markerset(kSet), rec);
  const retrieval::TrialCycles c = retrieval::detect_cycles(rec, rroles, co);
  // The root path: horizontal and vertical error of the withers against the truth.
  double horizontal = 0, vertical = 0, worst = 0;
  int64_t valid = 0;
  for (int64_t fr = 0; fr < rec.num_frames; ++fr) {
    const float* p = rec.at(fr, rroles.root);
    const float* q = f.truth.at(fr, roles.root);
    if (!std::isfinite(p[0])) continue;
    const double h = std::hypot(p[0] - q[0], p[1] - q[1]);
    horizontal += h;
    vertical += std::abs(p[2] - q[2]);
    worst = std::max(worst, h);
    ++valid;
  }
  ASSERT_GT(valid, rec.num_frames * 9 / 10);
  horizontal /= static_cast<double>(valid);
  vertical /= static_cast<double>(valid);
  // Distance walked: first to last valid root, against the truth's.
  const float* r0 = rec.at(0, rroles.root);
  const float* r1 = rec.at(rec.num_frames - 1, rroles.root);
  const float* t0 = f.truth.at(0, roles.root);
  const float* t1 = f.truth.at(f.truth.num_frames - 1, roles.root);
  const double walked = std::hypot(r1[0] - r0[0], r1[1] - r0[1]);
  const double true_walked = std::hypot(t1[0] - t0[0], t1[1] - t0[1]);
  ReconstructionOptions relative;  // the same input without the camera: root-relative poses
  const ReconstructionResult rr = reconstruct(index(), f.input, relative);
  const Motion rel = rr.to_motion();
  const double rel_hz =
      retrieval::detect_cycles(rel, resolve_roles(builtin_markerset(kSet), rel)).stride.frequency_hz;
  std::printf(
      "stride frequency: truth %.3f Hz (generator %.3f), with the camera %.3f Hz (%d strides), without %.3f "
      "Hz; root path: mean horizontal error %.0f mm (worst %.0f), vertical %.0f mm; walked %.0f mm of %.0f; "
      "mean heading %.1f\n",
      truth_hz, f.trial.stride_frequency_hz, c.stride.frequency_hz, c.stride.strides, rel_hz, horizontal,
      worst, vertical, walked, true_walked, r.frames[r.frames.size() / 2].heading);
  // Measured (this input): root height within 3 mm on average, distance walked 1.07 x the
  // truth, mean horizontal error 0.91 m (the depth: the scale is 7-19% above the true depth,
  // the body-size against image-size ambiguity of one view), heading 0-13 degrees.
  // Stride frequency: cycles 1.020 Hz, gait 1.026 Hz against the truth's 1.014 (the plain
  // contact detector, noise_ratio 0, gives 3.38 Hz: the hooves flicker in and out of contact).
  EXPECT_TRUE(c.noise_adapted);
  EXPECT_NEAR(c.stride.frequency_hz / truth_hz, 1.0, 0.03);
  const auto [cycles_hz, gait_hz] = stride_hz(rec);
  EXPECT_NEAR(gait_hz / truth_hz, 1.0, 0.03);
  EXPECT_DOUBLE_EQ(cycles_hz, c.stride.frequency_hz);
  gait::GaitOptions go;
  go.overground = true;
  const gait::GaitAnalysis ga = gait::analyse_gait(rec, rroles, go);
  EXPECT_TRUE(ga.noise_adapted);
  EXPECT_NEAR(ga.period_s, 1.0 / truth_hz, 0.05);
  EXPECT_FALSE(gait::analyse_gait(f.truth, roles, go).noise_adapted);
  retrieval::CycleOptions plain = co;
  plain.noise_ratio = 0;
  EXPECT_GT(retrieval::detect_cycles(rec, rroles, plain).stride.frequency_hz / truth_hz, 1.5);
  EXPECT_LT(vertical, 20.0);
  EXPECT_NEAR(walked / true_walked, 1.0, 0.12);
  EXPECT_LT(horizontal, 1200.0);
  const double h = r.frames[r.frames.size() / 2].heading;
  EXPECT_LT(std::min(h, 360.0 - h), 15.0) << h;
  // Without the camera the root stays at the origin: no path at all.
  const float* q0 = rel.at(0, resolve_roles(builtin_markerset(kSet), rel).root);
  const float* q1 = rel.at(rel.num_frames - 1, resolve_roles(builtin_markerset(kSet), rel).root);
  EXPECT_LT(std::hypot(q1[0] - q0[0], q1[1] - q0[1]), 1.0);
}

// Mean horizontal distance (mm) of the reconstruction's root from the truth's over the frames
// where it is known.
double root_path_error(const Motion& rec, const Motion& truth) {
  const int rr = resolve_roles(builtin_markerset(kSet), rec).root;
  const int tr = resolve_roles(builtin_markerset(kSet), truth).root;
  double sum = 0;
  int64_t n = 0;
  for (int64_t f = 0; f < rec.num_frames; ++f) {
    const float* p = rec.at(f, rr);
    const float* q = truth.at(f, tr);
    if (!std::isfinite(p[0])) continue;
    sum += std::hypot(p[0] - q[0], p[1] - q[1]);
    ++n;
  }
  return n > 0 ? sum / static_cast<double>(n) : std::nan("");
}

// The animal's size given (ReconstructionOptions::withers_height_mm: the truth's median withers
// height above its lowest hoof) fixes the depth: the root path error drops. Measured: 914 mm
// without, 288 mm with it; the mean depth 1.12 and 0.99 x the truth.
TEST(WorldPath, AKnownWithersHeightFixesTheDepth) {
  const Filmed& f = filmed();
  const RoleIndices roles = resolve_roles(builtin_markerset(kSet), f.truth);
  std::vector<double> heights;
  for (int64_t fr = 0; fr < f.truth.num_frames; ++fr) {
    double low = 1e9;
    for (int h : roles.hooves) low = std::min(low, static_cast<double>(f.truth.at(fr, h)[2]));
    heights.push_back(f.truth.at(fr, roles.root)[2] - low);
  }
  std::nth_element(heights.begin(), heights.begin() + static_cast<std::ptrdiff_t>(heights.size() / 2),
                   heights.end());
  const double withers = heights[heights.size() / 2];
  ReconstructionOptions o;
  o.camera = f.camera;
  const ReconstructionResult unknown = reconstruct(index(), f.input, o);
  o.withers_height_mm = withers;
  const ReconstructionResult known = reconstruct(index(), f.input, o);
  const double e_unknown = root_path_error(unknown.to_motion(), f.truth);
  const double e_known = root_path_error(known.to_motion(), f.truth);
  double depth_unknown = 0, depth_known = 0, true_depth = 0;
  int64_t n = 0;
  for (size_t fr = 0; fr < known.frames.size(); ++fr) {
    if (!known.frames[fr].valid || !unknown.frames[fr].valid) continue;
    const float* q = f.truth.at(static_cast<int64_t>(fr), roles.root);
    true_depth += f.camera.depth({q[0], q[1], q[2]});
    depth_unknown += unknown.frames[fr].scale;
    depth_known += known.frames[fr].scale;
    ++n;
  }
  ASSERT_GT(n, 0);
  std::printf(
      "withers height %.0f mm: root path error %.0f mm without it, %.0f mm with it; mean depth %.2f / %.2f x "
      "the "
      "truth\n",
      withers, e_unknown, e_known, depth_unknown / true_depth, depth_known / true_depth);
  EXPECT_LT(e_known, 0.5 * e_unknown);
  EXPECT_NEAR(depth_known / true_depth, 1.0, 0.05);
  // Invalid sizes are refused; a size without a camera too.
  std::string error;
  o.withers_height_mm = -1;
  EXPECT_FALSE(o.IsValid(&error));
  o.withers_height_mm = 1500;
  o.camera.reset();
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("camera"), std::string::npos) << error;
}

// Other takes, the trot and a horse the index holds: the stride frequency from cycles and gait
// on each world-placed reconstruction against cycles on the truth. Measured (cycles / gait, %
// off the truth): walk take 2 -4.0 / -2.1, trot take 1 +0.6 / +1.3, trot take 2 +0.4 / +3.7,
// horse 3 trot -3.1 / +1.4; asserted within 5%.
TEST(WorldPath, StrideFrequencyOfOtherWalksAndTrots) {
  struct Case {
    int horse;
    synth::Gait gait;
    int take;
  };
  for (const Case k : {Case{2, synth::Gait::kWalk, 2}, Case{2, synth::Gait::kTrot, 1},
                       Case{2, synth::Gait::kTrot, 2}, Case{3, synth::Gait::kTrot, 1}}) {
    const Filmed f = film(k.horse, k.gait, k.take);
    const double truth_hz = stride_hz(f.truth).first;
    ReconstructionOptions o;
    o.camera = f.camera;
    const Motion rec = reconstruct(index(), f.input, o).to_motion();
    const auto [cycles_hz, gait_hz] = stride_hz(rec);
    const std::string what = "horse " + std::to_string(k.horse) + " " + synth::gait_name(k.gait) + " take " +
                             std::to_string(k.take);
    std::printf("%s: truth %.3f Hz, cycles %.3f Hz (%+.1f%%), gait %.3f Hz (%+.1f%%)\n", what.c_str(),
                truth_hz, cycles_hz, 100 * (cycles_hz / truth_hz - 1), gait_hz,
                100 * (gait_hz / truth_hz - 1));
    EXPECT_NEAR(truth_hz / f.trial.stride_frequency_hz, 1.0, 0.03) << what;
    EXPECT_NEAR(cycles_hz / truth_hz, 1.0, 0.05) << what;
    EXPECT_NEAR(gait_hz / truth_hz, 1.0, 0.05) << what;
  }
}

}  // namespace
}  // namespace quadmotion::reconstruction
