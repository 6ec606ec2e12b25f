// The synthetic generator, checked from its marker trajectories alone: footfall patterns
// (duty factors, phase offsets relative to the left hind, suspension), contacts against
// hoof heights, gaps, determinism and the bodies of the five horses.
#include "quadmotion/synth.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <set>

#include "quadmotion/error.hpp"
#include "test_support.hpp"

namespace qs = quadmotion::synth;
using quadmotion::Motion;

namespace {

enum { LF, RF, LH, RH };

// Circular distance between two phases (fractions of a stride).
double phase_gap(double a, double b) {
  double d = std::fabs(a - b);
  d -= std::floor(d);
  return std::min(d, 1.0 - d);
}

struct Measured {
  qs::SynthTrial trial;
  qs::GaitMeasurement g;
};

Measured measure(qs::Gait gait, int horse = 0, int take = 1, double noise = 0.0) {
  qs::SynthOptions o;
  o.noise_mm = noise;
  Measured m{qs::generate_trial(o, horse, gait, take), {}};
  m.g = qs::measure_gait(m.trial.motion);
  std::printf(
      "%-7s H%d take %d: duty %.3f %.3f %.3f %.3f  phase %.3f %.3f %.3f %.3f  susp %.3f  f %.2f Hz  "
      "v %.0f mm/s  lift %.0f %.0f %.0f %.0f  head %.0f withers %.0f\n",
      qs::gait_name(gait).c_str(), horse + 1, take, m.g.duty[0], m.g.duty[1], m.g.duty[2], m.g.duty[3],
      m.g.phase[0], m.g.phase[1], m.g.phase[2], m.g.phase[3], m.g.suspension, m.g.stride_frequency_hz,
      m.g.speed_mm_s, m.g.lift_mm[0], m.g.lift_mm[1], m.g.lift_mm[2], m.g.lift_mm[3], m.g.head_amplitude_mm,
      m.g.withers_amplitude_mm);
  return m;
}

}  // namespace

TEST(SynthGait, WalkIsFourBeatLateralSequence) {
  for (int horse : {0, 3}) {
    auto m = measure(qs::Gait::kWalk, horse, 1, 1.0);
    for (double d : m.g.duty) EXPECT_TRUE(d >= 0.55 && d <= 0.70) << d;
    // LH (0), LF, RH, RF at quarter strides.
    EXPECT_LT(phase_gap(m.g.phase[LF], 0.25), 0.05) << m.g.phase[LF];
    EXPECT_LT(phase_gap(m.g.phase[RH], 0.50), 0.05) << m.g.phase[RH];
    EXPECT_LT(phase_gap(m.g.phase[RF], 0.75), 0.05) << m.g.phase[RF];
    EXPECT_EQ(m.g.suspension, 0.0);
    EXPECT_GE(m.g.strides, 7);
  }
}

TEST(SynthGait, TrotMovesDiagonalPairsWithSuspension) {
  for (int horse : {1, 4}) {
    auto m = measure(qs::Gait::kTrot, horse, 2, 1.0);
    for (double d : m.g.duty) EXPECT_TRUE(d >= 0.35 && d <= 0.50) << d;
    EXPECT_LT(phase_gap(m.g.phase[RF], 0.0), 0.04) << m.g.phase[RF];  // RF with LH
    EXPECT_LT(phase_gap(m.g.phase[LF], 0.5), 0.04) << m.g.phase[LF];  // LF with RH
    EXPECT_LT(phase_gap(m.g.phase[RH], 0.5), 0.04) << m.g.phase[RH];
    EXPECT_GT(m.g.suspension, 0.02);
    // Two vertical oscillations of the trunk per stride: the withers range within a
    // stride is about the bounce of one stance, and it rises between the diagonals.
    EXPECT_GT(m.g.withers_amplitude_mm, 30.0);
  }
}

TEST(SynthGait, PaceMovesLateralPairs) {
  auto m = measure(qs::Gait::kPace, 2);
  EXPECT_LT(phase_gap(m.g.phase[LF], 0.0), 0.04) << m.g.phase[LF];  // LF with LH
  EXPECT_LT(phase_gap(m.g.phase[RH], 0.5), 0.04) << m.g.phase[RH];
  EXPECT_LT(phase_gap(m.g.phase[RF], 0.5), 0.04) << m.g.phase[RF];
  for (double d : m.g.duty) EXPECT_TRUE(d >= 0.3 && d <= 0.5) << d;
  EXPECT_GT(m.g.suspension, 0.02);
}

TEST(SynthGait, CanterIsThreeBeatWithALead) {
  std::set<char> leads;
  for (int take = 1; take <= 4; ++take) {
    auto m = measure(qs::Gait::kCanter, 1, take);
    const auto& p = m.g.phase;
    // One diagonal pair lands together (the middle beat); the other two hooves land alone.
    const bool left_lead = phase_gap(p[LH], p[RF]) < 0.05;
    const bool right_lead = phase_gap(p[RH], p[LF]) < 0.05;
    ASSERT_TRUE(left_lead != right_lead) << "exactly one diagonal pair must be synchronous";
    leads.insert(left_lead ? 'L' : 'R');
    // Beats: trailing hind, diagonal pair, leading fore, all apart.
    const int trail_hind = left_lead ? RH : LH, diag_hind = left_lead ? LH : RH,
              lead_fore = left_lead ? LF : RF;
    EXPECT_GT(phase_gap(p[trail_hind], p[diag_hind]), 0.15);
    EXPECT_GT(phase_gap(p[lead_fore], p[diag_hind]), 0.12);
    EXPECT_GT(phase_gap(p[lead_fore], p[trail_hind]), 0.15);
    // Sequence in time after the trailing hind: diagonal, then the leading fore.
    auto after = [&](int a, int b) { return std::fmod(p[b] - p[a] + 2.0, 1.0); };
    EXPECT_LT(after(trail_hind, diag_hind), after(trail_hind, lead_fore));
    EXPECT_GT(m.g.suspension, 0.0);
    EXPECT_EQ(m.trial.motion.meta.label, "canter");
  }
  EXPECT_EQ(leads.size(), 2u) << "four trials should show both leads";
}

TEST(SynthGait, GallopIsFourBeatWithSuspension) {
  auto m = measure(qs::Gait::kGallop, 3);
  const auto& p = m.g.phase;
  for (int a = 0; a < 4; ++a)
    for (int b = a + 1; b < 4; ++b) EXPECT_GT(phase_gap(p[a], p[b]), 0.06) << a << " " << b;
  for (double d : m.g.duty) EXPECT_TRUE(d >= 0.22 && d <= 0.40) << d;
  EXPECT_GT(m.g.suspension, 0.05);
  EXPECT_GT(m.g.stride_frequency_hz, 1.7);
}

TEST(SynthGait, ToltIsFourBeatWithoutSuspension) {
  auto m = measure(qs::Gait::kTolt, 2, 1, 1.0);
  const auto& p = m.g.phase;
  EXPECT_LT(phase_gap(p[LF], 0.25), 0.05);
  EXPECT_LT(phase_gap(p[RH], 0.50), 0.05);
  EXPECT_LT(phase_gap(p[RF], 0.75), 0.05);
  EXPECT_EQ(m.g.suspension, 0.0);
  for (double d : m.g.duty) EXPECT_LT(d, 0.52) << "tölt has single-support phases, unlike the walk";
  auto walk = measure(qs::Gait::kWalk, 2, 1);
  EXPECT_GT(m.g.stride_frequency_hz, 1.5 * walk.g.stride_frequency_hz);
  EXPECT_LT(m.g.withers_amplitude_mm, 0.5 * walk.g.withers_amplitude_mm) << "tölt is smooth";
}

TEST(SynthGait, SpeedsAndFrequenciesInLiteratureRanges) {
  // Walk 1.5-1.8 m/s and trot 3-4.5 m/s for a typical horse; stride frequency walk
  // 0.8-1.05 Hz, trot 1.25-1.65 Hz (docs/synth.md).
  for (int horse = 0; horse < 5; ++horse) {
    auto w = measure(qs::Gait::kWalk, horse);
    auto t = measure(qs::Gait::kTrot, horse);
    EXPECT_GT(w.g.speed_mm_s, 1350);
    EXPECT_LT(w.g.speed_mm_s, 1950);
    EXPECT_GT(t.g.speed_mm_s, 2800);
    EXPECT_LT(t.g.speed_mm_s, 4500);
    EXPECT_GT(w.g.stride_frequency_hz, 0.78);
    EXPECT_LT(w.g.stride_frequency_hz, 1.08);
    EXPECT_GT(t.g.stride_frequency_hz, 1.2);
    EXPECT_LT(t.g.stride_frequency_hz, 1.7);
    // Bigger horses take longer strides at the same gait.
    EXPECT_NEAR(w.g.speed_mm_s, w.trial.speed_mm_s, 0.03 * w.trial.speed_mm_s);
  }
}

TEST(SynthTruth, ContactAnnotationsAgreeWithHoofHeights) {
  for (qs::Gait gait : qs::all_gaits()) {
    auto trial = qs::generate_trial({}, 1, gait, 1);
    const Motion& mo = trial.motion;
    const char* names[4] = {"HFL", "HFR", "HHL", "HHR"};
    for (int h = 0; h < 4; ++h) {
      const int mk = mo.marker_index(names[h]);
      double floor = 1e9;
      for (int64_t f = 0; f < mo.num_frames; ++f)
        floor = std::min(floor, static_cast<double>(mo.at(f, mk)[2]));
      std::vector<char> in_contact(mo.num_frames, 0);
      int contacts = 0;
      for (const auto& a : trial.annotations)
        if (a.kind == "contact" && a.label == qs::kHoofLabels[h]) {
          ++contacts;
          for (int64_t f = a.first; f <= a.last; ++f) in_contact[f] = 1;
        }
      EXPECT_GT(contacts, 5);
      int64_t low_outside = 0;
      for (int64_t f = 0; f < mo.num_frames; ++f) {
        const double z = mo.at(f, mk)[2];
        if (in_contact[f]) {
          EXPECT_NEAR(z, floor, 0.01) << qs::gait_name(gait) << " " << names[h] << " frame " << f;
        }
        // Outside contacts the hoof is off the floor, except in the frame just before
        // touch-down or just after lift-off (the event falls between two frames).
        const bool next_to_contact =
            (f > 0 && in_contact[f - 1]) || (f + 1 < mo.num_frames && in_contact[f + 1]);
        if (!in_contact[f] && !next_to_contact && z < floor + 1.0) ++low_outside;
      }
      EXPECT_EQ(low_outside, 0) << qs::gait_name(gait) << " " << names[h];
      // Strikes are the first frames of contacts; cycles run strike to strike.
    }
    int strikes = 0, cycles = 0, classes = 0;
    for (const auto& a : trial.annotations) {
      strikes += a.kind == "strike";
      cycles += a.kind == "cycle";
      if (a.kind == "class") {
        ++classes;
        EXPECT_EQ(a.label, qs::gait_name(gait));
        EXPECT_EQ(a.first, 0);
        EXPECT_EQ(a.last, mo.num_frames - 1);
      }
      if (a.kind == "strike") {
        EXPECT_EQ(a.first, a.last);
      }
      EXPECT_EQ(a.source, "synth");
    }
    EXPECT_EQ(classes, 1);
    EXPECT_GT(strikes, 4 * 7);
    EXPECT_GT(cycles, 6);
  }
}

TEST(SynthTruth, MeasuredContactsMatchAnnotations) {
  // The measurement (from trajectories) and the generator's ground truth agree within a
  // frame or two at every strike.
  for (qs::Gait gait : qs::all_gaits()) {
    qs::SynthOptions o;
    o.noise_mm = 1.0;
    auto trial = qs::generate_trial(o, 0, gait, 1);
    auto g = qs::measure_gait(trial.motion);
    for (int h = 0; h < 4; ++h) {
      std::vector<int64_t> truth;
      for (const auto& a : trial.annotations)
        if (a.kind == "strike" && a.label == qs::kHoofLabels[h]) truth.push_back(a.first);
      ASSERT_FALSE(truth.empty());
      EXPECT_NEAR(static_cast<double>(g.contacts[h].strikes.size()), static_cast<double>(truth.size()), 1.0);
      double total = 0;
      for (int64_t s : g.contacts[h].strikes) {
        int64_t best = 1 << 30;
        for (int64_t t : truth) best = std::min<int64_t>(best, std::llabs(s - t));
        total += static_cast<double>(best);
        EXPECT_LE(best, 3) << qs::gait_name(gait) << " hoof " << h << " strike " << s << " of "
                           << g.contacts[h].strikes.size() << " (truth " << truth.size() << ")";
      }
      EXPECT_LT(total / static_cast<double>(g.contacts[h].strikes.size()), 1.5)
          << "mean strike error, frames";
    }
  }
}

TEST(SynthData, NoNanUnlessGapsRequested) {
  qs::SynthOptions o;
  auto t = qs::generate_trial(o, 0, qs::Gait::kTrot, 1);
  EXPECT_EQ(t.motion.missing_fraction(), 0.0);
  EXPECT_EQ(t.motion.num_frames, 1200);
  EXPECT_EQ(t.motion.num_markers(), 14);
  o.gaps = 0.05;
  auto g = qs::generate_trial(o, 0, qs::Gait::kTrot, 1);
  EXPECT_NEAR(g.motion.missing_fraction(), 0.05, 0.002);
  // Gaps are runs, and a missing sample is NaN in all three axes.
  int runs = 0;
  for (int mk = 0; mk < g.motion.num_markers(); ++mk)
    for (int64_t f = 0; f < g.motion.num_frames; ++f) {
      const float* p = g.motion.at(f, mk);
      EXPECT_EQ(std::isnan(p[0]), std::isnan(p[2]));
      if (std::isnan(p[0]) && (f == 0 || g.motion.present(f - 1, mk))) ++runs;
    }
  EXPECT_GT(runs, 14);
  EXPECT_LT(runs, 14 * 6);
  // The measurement still finds the trot through the gaps.
  auto m = qs::measure_gait(g.motion);
  EXPECT_LT(phase_gap(m.phase[RF], 0.0), 0.05);
  EXPECT_LT(phase_gap(m.phase[LF], 0.5), 0.05);
}

TEST(SynthData, SameSeedSameBytesOtherSeedOtherBytes) {
  qs::SynthOptions o;
  o.noise_mm = 1.0;
  o.gaps = 0.01;
  auto a = qs::generate_trial(o, 2, qs::Gait::kWalk, 3);
  auto b = qs::generate_trial(o, 2, qs::Gait::kWalk, 3);
  ASSERT_EQ(a.motion.xyz.size(), b.motion.xyz.size());
  EXPECT_EQ(std::memcmp(a.motion.xyz.data(), b.motion.xyz.data(), a.motion.xyz.size() * sizeof(float)), 0);
  ASSERT_EQ(a.annotations.size(), b.annotations.size());
  o.seed = 2;
  auto c = qs::generate_trial(o, 2, qs::Gait::kWalk, 3);
  EXPECT_NE(std::memcmp(a.motion.xyz.data(), c.motion.xyz.data(), a.motion.xyz.size() * sizeof(float)), 0);
  // Other takes of the same horse and gait differ too.
  o.seed = 1;
  auto d = qs::generate_trial(o, 2, qs::Gait::kWalk, 2);
  EXPECT_NE(std::memcmp(a.motion.xyz.data(), d.motion.xyz.data(), a.motion.xyz.size() * sizeof(float)), 0);
  EXPECT_EQ(a.motion.meta.name, "H3_walk_3");
  EXPECT_EQ(a.motion.meta.subject, "H3");
  EXPECT_EQ(a.motion.meta.session, "S1");
  EXPECT_EQ(a.motion.meta.take, "3");
}

// The streaming writer passes stored trials back into generate_trial to reuse their
// buffers: whatever the reused trial held (another gait, longer, other marker set, gaps),
// the result is byte-identical to a fresh one.
TEST(SynthData, ReusedTrialGivesTheSameBytes) {
  qs::SynthOptions o;
  o.noise_mm = 1.0;
  o.gaps = 0.01;
  const auto fresh = qs::generate_trial(o, 1, qs::Gait::kTrot, 2);
  qs::SynthOptions other = o;
  other.seconds = 25;
  other.markerset = "horse-vhdc";
  qs::SynthTrial reused = qs::generate_trial(other, 4, qs::Gait::kWalk, 1);
  qs::generate_trial(o, 1, qs::Gait::kTrot, 2, reused);
  ASSERT_EQ(reused.motion.markers, fresh.motion.markers);
  ASSERT_EQ(reused.motion.num_frames, fresh.motion.num_frames);
  ASSERT_EQ(reused.motion.xyz.size(), fresh.motion.xyz.size());
  EXPECT_EQ(
      std::memcmp(reused.motion.xyz.data(), fresh.motion.xyz.data(), fresh.motion.xyz.size() * sizeof(float)),
      0);
  EXPECT_EQ(reused.motion.meta.name, fresh.motion.meta.name);
  EXPECT_EQ(reused.motion.meta.label, "trot");
  EXPECT_EQ(reused.motion.fps, fresh.motion.fps);
  ASSERT_EQ(reused.annotations.size(), fresh.annotations.size());
  for (size_t i = 0; i < fresh.annotations.size(); ++i) {
    EXPECT_EQ(reused.annotations[i].kind, fresh.annotations[i].kind);
    EXPECT_EQ(reused.annotations[i].label, fresh.annotations[i].label);
    EXPECT_EQ(reused.annotations[i].first, fresh.annotations[i].first);
    EXPECT_EQ(reused.annotations[i].last, fresh.annotations[i].last);
  }
  EXPECT_EQ(reused.speed_mm_s, fresh.speed_mm_s);
  EXPECT_EQ(reused.stride_frequency_hz, fresh.stride_frequency_hz);
  EXPECT_EQ(reused.subject.name, fresh.subject.name);
}

TEST(SynthSubjects, FiveHorsesFiveBodies) {
  // Measured from the trajectories: withers height (median withers marker height) and
  // withers-sacrum distance.
  std::vector<double> heights, lengths;
  for (int horse = 0; horse < 5; ++horse) {
    auto t = qs::generate_trial({}, horse, qs::Gait::kWalk, 1);
    const Motion& mo = t.motion;
    const int w = mo.marker_index("Withers"), s = mo.marker_index("Sacrum");
    std::vector<double> z, len;
    for (int64_t f = 0; f < mo.num_frames; ++f) {
      z.push_back(mo.at(f, w)[2]);
      len.push_back(std::hypot(mo.at(f, w)[0] - mo.at(f, s)[0], mo.at(f, w)[1] - mo.at(f, s)[1]));
    }
    std::sort(z.begin(), z.end());
    std::sort(len.begin(), len.end());
    heights.push_back(z[z.size() / 2]);
    lengths.push_back(len[len.size() / 2]);
    std::printf("H%d withers %.0f mm, withers-sacrum %.0f mm\n", horse + 1, heights.back(), lengths.back());
    EXPECT_GT(heights.back(), 1350.0);
    EXPECT_LT(heights.back(), 1750.0);
  }
  for (int a = 0; a < 5; ++a)
    for (int b = a + 1; b < 5; ++b) {
      EXPECT_GT(std::fabs(heights[a] - heights[b]), 15.0) << a << " " << b;
      EXPECT_GT(std::fabs(heights[a] - heights[b]) + std::fabs(lengths[a] - lengths[b]), 30.0);
    }
}

TEST(SynthMarkers, MarkerSetsHaveTheRightNames) {
  qs::SynthOptions o;
  auto t = qs::generate_trial(o, 0, qs::Gait::kWalk, 1);
  EXPECT_EQ(t.motion.markers,
            (std::vector<std::string>{"HeadL", "HeadR", "Neck1", "Neck2", "Neck3", "Neck4", "Neck5", "Neck6",
                                      "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"}));
  // Anatomy: head ahead of the neck, Neck1 nearest the head, left markers at +Y.
  const auto& m = t.motion;
  auto x = [&](const char* n) { return m.at(0, m.marker_index(n))[0]; };
  auto y = [&](const char* n) { return m.at(0, m.marker_index(n))[1]; };
  EXPECT_GT(x("HeadL"), x("Neck1"));
  EXPECT_GT(x("Neck1"), x("Neck6"));
  EXPECT_GT(x("Neck6"), x("Withers"));
  EXPECT_GT(x("Withers"), x("Sacrum"));
  EXPECT_GT(y("HeadL"), y("HeadR"));
  EXPECT_GT(y("HFL"), y("HFR"));
  EXPECT_GT(y("HHL"), y("HHR"));
  o.markerset = "horse-vhdc";
  auto v = qs::generate_trial(o, 0, qs::Gait::kWalk, 1);
  EXPECT_EQ(v.motion.markers,
            (std::vector<std::string>{"Head", "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"}));
}

TEST(SynthOverground, TravelsForwardAndCurves) {
  qs::SynthOptions o;
  o.overground = true;
  auto t = qs::generate_trial(o, 0, qs::Gait::kTrot, 1);
  const auto& m = t.motion;
  const int w = m.marker_index("Withers");
  const double travelled = m.at(m.num_frames - 1, w)[0] - m.at(0, w)[0];
  EXPECT_NEAR(travelled, t.speed_mm_s * o.seconds, 0.05 * t.speed_mm_s * o.seconds);
  auto g = qs::measure_gait(m);
  EXPECT_NEAR(g.speed_mm_s, t.speed_mm_s, 0.05 * t.speed_mm_s);
  EXPECT_LT(phase_gap(g.phase[RF], 0.0), 0.05);
  o.curve_radius_m = 15;
  auto c = qs::generate_trial(o, 0, qs::Gait::kWalk, 1);
  auto gc = qs::measure_gait(c.motion);
  EXPECT_LT(phase_gap(gc.phase[LF], 0.25), 0.05);
  // A left turn: the horse ends up at +Y; heading turned by distance / radius.
  const auto& cm = c.motion;
  const int cw = cm.marker_index("Withers"), cs = cm.marker_index("Sacrum");
  const float* we = cm.at(cm.num_frames - 1, cw);
  const float* se = cm.at(cm.num_frames - 1, cs);
  EXPECT_GT(we[1], 1000.0);
  const double heading = std::atan2(we[1] - se[1], we[0] - se[0]);
  EXPECT_NEAR(heading, c.speed_mm_s * o.seconds / 15000.0, 0.12);
}

TEST(SynthOptions, Validation) {
  std::string err;
  qs::SynthOptions o;
  EXPECT_TRUE(o.IsValid(&err)) << err;
  EXPECT_EQ(o.total_frames(), 36000);
  o.fps = 0;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("fps"), std::string::npos);
  o = {};
  o.seconds = -1;
  EXPECT_FALSE(o.IsValid(&err));
  o = {};
  o.gaps = 1.5;
  EXPECT_FALSE(o.IsValid(&err));
  o = {};
  o.curve_radius_m = 10;
  EXPECT_FALSE(o.IsValid(&err)) << "a curve needs overground";
  EXPECT_THROW(qs::generate_trial(o, 0, qs::Gait::kWalk, 1), quadmotion::InvalidArgument);
  EXPECT_EQ(qs::parse_gait("t\xc3\xb6lt"), qs::Gait::kTolt);
  EXPECT_EQ(qs::parse_gait("tolt"), qs::Gait::kTolt);
  EXPECT_EQ(qs::parse_gait("Gallop"), qs::Gait::kGallop);
  EXPECT_THROW(qs::parse_gait("amble"), quadmotion::InvalidArgument);
}
