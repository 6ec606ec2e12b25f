// Gait cycles: synthetic ground truth for every gait (treadmill, overground, noise and gaps),
// the 12 VHDC trials against an independent count of hoof landings, storage as annotations,
// and the CLI.
#include "quadmotion/cycles.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <random>

#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace qm = quadmotion;
namespace rt = quadmotion::retrieval;
using quadmotion::testing::run_cli;
using quadmotion::testing::temp_dir;

namespace {

qm::RoleIndices roles_of(const qm::Motion& m) {
  auto set = qm::detect_markerset(m.markers);
  EXPECT_TRUE(set.has_value());
  return qm::resolve_roles(*set, m);
}

// Largest distance (frames) from each element of `a` to the nearest element of `b`, over
// the elements of `a` inside [lo, hi]; -1 when `b` is empty; counts those further than tol.
struct Match {
  int64_t worst = 0;
  int far = 0;
};
Match nearest(const std::vector<int64_t>& a, const std::vector<int64_t>& b, int64_t lo, int64_t hi,
              int64_t tol) {
  Match m;
  for (int64_t x : a) {
    if (x < lo || x > hi) continue;
    int64_t best = 1 << 30;
    for (int64_t y : b) best = std::min<int64_t>(best, std::abs(y - x));
    m.worst = std::max(m.worst, best);
    if (best > tol) ++m.far;
  }
  return m;
}

std::vector<int64_t> truth_strikes(const qm::synth::SynthTrial& t, const std::string& hoof) {
  std::vector<int64_t> s;
  for (const auto& a : t.annotations)
    if (a.kind == "strike" && a.label == hoof) s.push_back(a.first);
  return s;
}

// Every ground-truth strike away from the trial ends is found within 2 frames, and every
// detected strike is within 2 frames of a true one.
void expect_matches_truth(const qm::synth::SynthTrial& t, const rt::TrialCycles& c, const std::string& what) {
  const int64_t margin = std::llround(0.1 * t.motion.fps), n = t.motion.num_frames;
  for (int h = 0; h < 4; ++h) {
    const auto truth = truth_strikes(t, rt::kHoofNames[h]);
    const auto& found = c.hooves[h].strikes;
    ASSERT_GE(truth.size(), 5u) << what;
    const Match missed = nearest(truth, found, margin, n - 1 - margin, 2);
    const Match extra = nearest(found, truth, margin, n - 1 - margin, 2);
    EXPECT_EQ(missed.far, 0) << what << " hoof " << rt::kHoofNames[h] << ": true strikes not found (worst "
                             << missed.worst << " frames)";
    EXPECT_EQ(extra.far, 0) << what << " hoof " << rt::kHoofNames[h] << ": strikes that are not true (worst "
                            << extra.worst << " frames)";
    EXPECT_LE(missed.worst, 2) << what << " hoof " << rt::kHoofNames[h];
  }
}

qm::synth::SynthOptions one_trial_options(qm::synth::Gait g) {
  qm::synth::SynthOptions o;
  o.horses = 1;
  o.gaits = {g};
  o.trials = 1;
  o.seconds = 10;
  o.fps = 120;
  o.seed = 1;
  return o;
}

}  // namespace

TEST(Cycles, ParseHoofAndOptions) {
  EXPECT_EQ(rt::parse_hoof("lf"), 0);
  EXPECT_EQ(rt::parse_hoof("RH"), 3);
  EXPECT_EQ(rt::parse_hoof("hoof_lh"), 2);
  EXPECT_THROW(rt::parse_hoof("xx"), qm::InvalidArgument);
  rt::CycleOptions o;
  std::string err;
  EXPECT_TRUE(o.IsValid(&err));
  o.reference_hoof = 4;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("reference_hoof"), std::string::npos);
  o = {};
  o.speed_fraction = 0;
  o.speed_tolerance_mm_s = 0;
  EXPECT_FALSE(o.IsValid(&err));
  o = {};
  o.noise_ratio = -0.1;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("noise_ratio"), std::string::npos) << err;
  o = {};
  o.max_stride_period = 0.9;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("max_stride_period"), std::string::npos) << err;
}

TEST(Cycles, StrideStatsOfKnownDurations) {
  // 120, 126, 114 frames at 120 Hz: 1.0, 1.05, 0.95 s -> mean 1, sd 0.05.
  std::vector<rt::FrameSpan> c = {{0, 119}, {120, 245}, {246, 359}};
  const auto s = rt::stride_stats(c, 120);
  EXPECT_EQ(s.strides, 3);
  EXPECT_NEAR(s.mean_s, 1.0, 1e-12);
  EXPECT_NEAR(s.sd_s, 0.05, 1e-12);
  EXPECT_NEAR(s.cv, 0.05, 1e-12);
  EXPECT_NEAR(s.frequency_hz, 1.0, 1e-12);
  EXPECT_EQ(rt::stride_stats({}, 120).strides, 0);
}

// Synthetic ground truth, every gait, treadmill at 120 Hz.
TEST(Cycles, SyntheticEveryGaitWithinTwoFrames) {
  for (auto g : qm::synth::all_gaits()) {
    const auto t = qm::synth::generate_trial(one_trial_options(g), 0, g, 1);
    const auto c = rt::detect_cycles(t.motion, roles_of(t.motion));
    expect_matches_truth(t, c, qm::synth::gait_name(g));
    // Stride frequency agrees with the generator's nominal one within 3%.
    EXPECT_NEAR(c.stride.frequency_hz, t.stride_frequency_hz, 0.03 * t.stride_frequency_hz)
        << qm::synth::gait_name(g);
    // The belt moves the stance hooves towards -X at the generator's speed.
    EXPECT_NEAR(c.belt_velocity_mm_s[0], -t.speed_mm_s, 0.03 * t.speed_mm_s) << qm::synth::gait_name(g);
    EXPECT_NEAR(c.belt_velocity_mm_s[1], 0, 30) << qm::synth::gait_name(g);
  }
}

TEST(Cycles, SyntheticOvergroundAndNoisyWithGaps) {
  for (auto g : {qm::synth::Gait::kWalk, qm::synth::Gait::kTrot, qm::synth::Gait::kGallop}) {
    auto o = one_trial_options(g);
    o.overground = true;
    const auto t = qm::synth::generate_trial(o, 1, g, 1);
    const auto c = rt::detect_cycles(t.motion, roles_of(t.motion));
    expect_matches_truth(t, c, "overground " + qm::synth::gait_name(g));
    EXPECT_NEAR(std::hypot(c.belt_velocity_mm_s[0], c.belt_velocity_mm_s[1]), 0, 30);

    o = one_trial_options(g);
    o.noise_mm = 1.5;
    const auto tn = qm::synth::generate_trial(o, 2, g, 1);
    auto noisy = tn.motion;
    // Short gaps (0.05 s, bridged) in every hoof, one per 0.8 s, staggered over the hooves.
    const auto roles = roles_of(noisy);
    const int64_t len = std::llround(0.05 * noisy.fps), every = std::llround(0.8 * noisy.fps);
    for (int64_t f = 20, k = 0; f + len < noisy.num_frames; f += every, ++k)
      for (int64_t i = 0; i < len; ++i)
        for (int a = 0; a < 3; ++a) noisy.at(f + i, roles.hooves[k % 4])[a] = qm::kMissing;
    expect_matches_truth(tn, rt::detect_cycles(noisy, roles), "noisy with gaps " + qm::synth::gait_name(g));
  }
}

TEST(Cycles, LongGapBreaksCyclesAndMissingHoofThrows) {
  const auto t =
      qm::synth::generate_trial(one_trial_options(qm::synth::Gait::kTrot), 0, qm::synth::Gait::kTrot, 1);
  auto m = t.motion;
  const auto roles = roles_of(m);
  // Half a second missing from the LF hoof: no LF cycle may contain it, the others are intact.
  const int64_t a = 500, b = 560;
  for (int64_t f = a; f < b; ++f)
    for (int k = 0; k < 3; ++k) m.at(f, roles.hooves[0])[k] = qm::kMissing;
  const auto c = rt::detect_cycles(m, roles);
  const auto full = rt::detect_cycles(t.motion, roles);
  for (const auto& cy : c.hooves[0].cycles)
    EXPECT_TRUE(cy.last < a || cy.first >= b) << cy.first << "-" << cy.last;
  for (int64_t s : c.hooves[0].strikes) EXPECT_FALSE(s >= a && s <= b) << s;
  EXPECT_GE(c.hooves[0].stats.strides, full.hooves[0].stats.strides - 2);
  EXPECT_LT(c.hooves[0].stats.strides, full.hooves[0].stats.strides);
  EXPECT_EQ(c.hooves[1].strikes, full.hooves[1].strikes);

  qm::RoleIndices bad = roles;
  bad.hooves[2] = -1;
  EXPECT_THROW(rt::detect_cycles(m, bad), qm::InvalidArgument);
  qm::Motion nofps = m;
  nofps.fps = 0;
  EXPECT_THROW(rt::detect_cycles(nofps, roles), qm::InvalidArgument);
}

namespace {

// Independent count of hoof landings on the raw height: a Schmitt trigger that counts the
// descents from above floor + 50% of the swing height to below floor + 20%, with floor and
// swing height from the 5th and 95th percentiles. Returns the frames of the low crossings.
std::vector<int64_t> schmitt_landings(const qm::Motion& m, int marker) {
  std::vector<double> z;
  for (int64_t f = 0; f < m.num_frames; ++f) z.push_back(m.at(f, marker)[2]);
  auto sorted = z;
  std::sort(sorted.begin(), sorted.end());
  const double lo = sorted[sorted.size() / 20], hi = sorted[sorted.size() * 19 / 20], amp = hi - lo;
  std::vector<int64_t> out;
  int state = 0;  // 0 unknown, 1 high, 2 low
  for (int64_t f = 0; f < m.num_frames; ++f) {
    if (z[f] > lo + 0.5 * amp)
      state = 1;
    else if (z[f] < lo + 0.2 * amp) {
      if (state == 1) out.push_back(f);
      state = 2;
    }
  }
  return out;
}

}  // namespace

// The 12 VHDC trials: every landing the independent count sees away from the trial ends is a
// detected strike (within 0.1 s: the count fires on the way down, the strike on touch-down)
// and vice versa; strides have a small coefficient of variation and the expected durations.
TEST(Cycles, VhdcEveryStrideFoundAndConsistent) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  // lf strides per trial, as measured (docs/evaluation.md has the table).
  const std::map<std::string, int> expected_strides = {{"M1_trot1", 14}, {"M1_trot2", 14}, {"M1_trot3", 14},
                                                       {"M1_walk1", 8},  {"M1_walk2", 8},  {"M1_walk3", 8},
                                                       {"M2_trot1", 14}, {"M2_trot2", 14}, {"M2_trot3", 13},
                                                       {"M2_walk1", 8},  {"M2_walk2", 9},  {"M2_walk3", 9}};
  int trials = 0;
  for (const auto& [key, strides] : expected_strides) {
    const auto path = dir / ("Horse1_" + key + "_kinematics.csv");
    const qm::Motion m = qm::io::read_marker_csv(path);
    const auto roles = roles_of(m);
    const auto c = rt::detect_cycles(m, roles);
    const bool walk = key.find("walk") != std::string::npos;
    const int64_t margin = std::llround(0.15 * m.fps), tol = std::llround(0.1 * m.fps);
    for (int h = 0; h < 4; ++h) {
      const auto landings = schmitt_landings(m, roles.hooves[h]);
      const auto& strikes = c.hooves[h].strikes;
      const Match missed = nearest(landings, strikes, margin, m.num_frames - 1 - margin, tol);
      const Match extra = nearest(strikes, landings, margin, m.num_frames - 1 - margin, tol);
      EXPECT_EQ(missed.far, 0) << key << " " << rt::kHoofNames[h] << ": landings without a strike";
      EXPECT_EQ(extra.far, 0) << key << " " << rt::kHoofNames[h] << ": strikes without a landing";
      // No NaN in these files: every pair of consecutive strikes is a cycle.
      EXPECT_EQ(c.hooves[h].cycles.size() + 1, strikes.size()) << key;
      EXPECT_LT(c.hooves[h].stats.cv, 0.11) << key << " " << rt::kHoofNames[h];
    }
    EXPECT_EQ(c.stride.strides, strides) << key;
    if (walk)
      EXPECT_NEAR(c.stride.mean_s, 1.05, 0.06) << key;
    else
      EXPECT_NEAR(c.stride.mean_s, 0.68, 0.02) << key;
    // One stride of every hoof per stride of the reference hoof.
    for (int h = 1; h < 4; ++h) EXPECT_NEAR(c.hooves[h].stats.mean_s, c.stride.mean_s, 0.01) << key;
    // Belt speed: about 1.5-1.7 m/s in walk, 2.9 m/s in trot.
    const double belt = std::hypot(c.belt_velocity_mm_s[0], c.belt_velocity_mm_s[1]);
    EXPECT_NEAR(belt, walk ? 1600 : 2890, walk ? 120 : 60) << key;
    ++trials;
  }
  EXPECT_EQ(trials, 12);
}

// Measurement noise (2 mm per coordinate) and short gaps on real data: the same strikes
// within 25 ms, the same number of strides.
TEST(Cycles, VhdcRobustToNoiseAndShortGaps) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  for (const char* name : {"Horse1_M1_walk1_kinematics.csv", "Horse1_M2_trot2_kinematics.csv"}) {
    const qm::Motion m = qm::io::read_marker_csv(dir / name);
    const auto roles = roles_of(m);
    const auto clean = rt::detect_cycles(m, roles);
    qm::Motion noisy = m;
    std::mt19937 rng(7);
    std::normal_distribution<float> noise(0.0f, 2.0f);
    for (auto& v : noisy.xyz) v += noise(rng);
    const int64_t len = std::llround(0.05 * m.fps);
    for (int64_t f = 30, k = 0; f + len < m.num_frames; f += 97, ++k)
      for (int64_t i = 0; i < len; ++i)
        for (int a = 0; a < 3; ++a) noisy.at(f + i, roles.hooves[k % 4])[a] = qm::kMissing;
    const auto c = rt::detect_cycles(noisy, roles);
    // Within 25 ms (2 frames at 60 Hz, 3 at 120 Hz; measured worst: 2 and 3 frames).
    const int64_t tol = std::max<int64_t>(2, std::llround(0.025 * m.fps));
    for (int h = 0; h < 4; ++h) {
      const auto& a = clean.hooves[h].strikes;
      const auto& b = c.hooves[h].strikes;
      EXPECT_EQ(nearest(a, b, 0, m.num_frames, tol).far, 0) << name << " " << rt::kHoofNames[h];
      EXPECT_EQ(nearest(b, a, 0, m.num_frames, tol).far, 0) << name << " " << rt::kHoofNames[h];
    }
    EXPECT_EQ(c.stride.strides, clean.stride.strides) << name;
  }
}

namespace {

// A small database: two synthetic trials (walk, trot) with their ground truth annotations.
std::filesystem::path make_synth_db(const std::string& tag) {
  const auto dir = temp_dir("cycles-" + tag);
  const auto path = dir / "s.qmdb";
  qm::synth::SynthOptions o;
  o.horses = 1;
  o.trials = 1;
  o.seconds = 6;
  o.markerset = "horse-vhdc";
  qm::synth::create_database(o, path, true, false);
  return path;
}

}  // namespace

TEST(Cycles, StoresAnnotationsAndReplacesOnlyItsOwn) {
  const auto path = make_synth_db("store");
  auto db = qm::Database::open(path);
  const auto trials = db.trials();
  ASSERT_EQ(trials.size(), 2u);
  const size_t synth_before = db.annotations(trials[0].id, "cycle").size();
  ASSERT_GT(synth_before, 0u);

  rt::CycleOptions o;
  auto r1 = rt::detect_cycles(db, o, {}, true);
  ASSERT_EQ(r1.size(), 2u);
  auto count = [&](int64_t id, const std::string& kind, const std::string& source) {
    int n = 0;
    for (const auto& a : db.annotations(id, kind)) n += a.source == source;
    return n;
  };
  const int strikes = count(trials[0].id, "strike", "cycles");
  size_t expected_strikes = 0;
  for (const auto& h : r1[0].hooves) expected_strikes += h.strikes.size();
  EXPECT_EQ(static_cast<size_t>(strikes), expected_strikes);
  EXPECT_EQ(count(trials[0].id, "cycle", "cycles"), [&] {
    int n = 0;
    for (const auto& h : r1[0].hooves) n += static_cast<int>(h.cycles.size());
    return n;
  }());
  // Running again replaces, does not duplicate; the synth ground truth stays.
  rt::detect_cycles(db, o, {trials[0].id}, true);
  EXPECT_EQ(count(trials[0].id, "strike", "cycles"), strikes);
  EXPECT_EQ(count(trials[0].id, "cycle", "synth"), static_cast<int>(synth_before));

  // stored_cycles prefers the detected ones, label lf, sorted.
  const auto lf = rt::stored_cycles(db, trials[0].id, "lf");
  ASSERT_EQ(lf.size(), r1[0].hooves[0].cycles.size());
  for (size_t i = 0; i < lf.size(); ++i) {
    EXPECT_EQ(lf[i].source, "cycles");
    EXPECT_EQ(lf[i].first, r1[0].hooves[0].cycles[i].first);
    EXPECT_EQ(lf[i].last, r1[0].hooves[0].cycles[i].last);
  }
  // Detected lf cycles agree with the ground truth cycles within 2 frames at both ends.
  std::vector<int64_t> truth_starts, found_starts;
  for (const auto& a : db.annotations(trials[0].id, "cycle"))
    if (a.source == "synth") truth_starts.push_back(a.first);
  for (const auto& a : lf) found_starts.push_back(a.first);
  EXPECT_EQ(nearest(found_starts, truth_starts, 0, 1 << 30, 2).far, 0);
}

TEST(Cycles, CliTableJsonAndErrors) {
  const auto path = make_synth_db("cli");
  auto r = run_cli("cycles " + path.string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["trials"].size(), 2u);
  for (const auto& t : j["trials"]) {
    EXPECT_GT(t["strides"].get<int>(), 3);
    EXPECT_EQ(t["hooves"].size(), 4u);
    EXPECT_LT(t["cv"].get<double>(), 0.1);
  }
  r = run_cli("cycles " + path.string() + " --hoof rh --no-store");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("hoof rh"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("freq Hz"), std::string::npos) << r.out;

  r = run_cli("cycles " + path.string() + " --trial nosuch");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no trial 'nosuch'"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  r = run_cli("cycles " + path.string() + " --hoof xx");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("unknown hoof"), std::string::npos) << r.err;
  r = run_cli("cycles /nonexistent/x.qmdb");
  EXPECT_EQ(r.exit_code, 1);
}

// Jitter far above what the plain detector's contact band tolerates (Gaussian, 5 and 10 mm sd per
// coordinate, every frame: keypoint-derived 3D or a reconstruction) on the 12 VHDC trials: the
// noise-adapted detection keeps one strike per stride, so the mean stride of every hoof stays
// within 3% of the clean recording's; the plain detector (noise_ratio 0) on the same input is
// printed beside it. Measured: see docs/evaluation.md.
TEST(Cycles, VhdcHeavyJitterKeepsOneStrikePerStride) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  for (const float sd : {5.0f, 10.0f}) {
    double worst = 0, worst_plain = 0;
    int adapted = 0, trials = 0;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      if (entry.path().extension() != ".csv") continue;
      const qm::Motion m = qm::io::read_marker_csv(entry.path());
      const auto roles = roles_of(m);
      const auto clean = rt::detect_cycles(m, roles);
      qm::Motion noisy = m;
      std::mt19937 rng(11 + trials);
      std::normal_distribution<float> noise(0.0f, sd);
      for (auto& v : noisy.xyz) v += noise(rng);
      const auto c = rt::detect_cycles(noisy, roles);
      rt::CycleOptions plain;
      plain.noise_ratio = 0;
      const auto p = rt::detect_cycles(noisy, roles, plain);
      adapted += c.noise_adapted ? 1 : 0;
      for (int h = 0; h < 4; ++h) {
        const double ref = clean.hooves[h].stats.mean_s;
        ASSERT_GT(ref, 0) << entry.path();
        const double e = std::abs(c.hooves[h].stats.mean_s / ref - 1);
        const double ep = p.hooves[h].stats.strides > 0 ? std::abs(p.hooves[h].stats.mean_s / ref - 1) : 1.0;
        worst = std::max(worst, e);
        worst_plain = std::max(worst_plain, ep);
        EXPECT_LT(e, 0.03) << entry.path().filename() << " sd " << sd << " hoof " << rt::kHoofNames[h];
        EXPECT_GE(c.hooves[h].stats.strides, clean.hooves[h].stats.strides - 2) << entry.path().filename();
      }
      ++trials;
    }
    std::printf(
        "jitter %.0f mm: %d of %d trials noise-adapted, worst mean stride error %.1f%% (plain detector "
        "%.1f%%)\n",
        sd, adapted, trials, 100 * worst, 100 * worst_plain);
    EXPECT_EQ(trials, 12);
  }
}
