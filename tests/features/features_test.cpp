// Pose normalisation and the pos / vel / acc feature sets on constructed motions with known
// answers, the FeatureDatabase bookkeeping, and the real VHDC trials.
#include "quadmotion/features.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>
#include <span>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/markerset.hpp"
#include "test_support.hpp"

namespace qf = quadmotion::features;
using quadmotion::Motion;

namespace {

// Markers in the VHDC order: Head, Withers, Sacrum, HFL, HFR, HHL, HHR.
const std::vector<std::string> kMarkers = {"Head", "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"};

quadmotion::RoleIndices vhdc_roles() {
  quadmotion::RoleIndices r;
  r.root = 1;
  r.heading = 2;
  r.head = {0};
  r.hooves = {3, 4, 5, 6};
  r.all = {0, 1, 2, 3, 4, 5, 6};
  return r;
}

// A horse facing +X at x0 (withers), the body points at fixed offsets from the withers
// plus a per-frame displacement of hoof LF: lf_dx(f) along +X.
Motion horse(int64_t frames, double fps, double (*lf_dx)(double t)) {
  Motion m(frames, kMarkers, fps);
  for (int64_t f = 0; f < frames; ++f) {
    const double t = static_cast<double>(f) / fps;
    const double wx = 100.0 + 50.0 * t, wy = -20.0, wz = 1500.0;  // the body moves, which must not matter
    const double offsets[7][3] = {{600, 0, 100},          {0, 0, 0},         {-1000, 0, -50},
                                  {lf_dx(t), 150, -1480}, {50, -150, -1480}, {-950, 150, -1450},
                                  {-900, -150, -1450}};
    for (int k = 0; k < 7; ++k) {
      float* p = m.at(f, k);
      p[0] = static_cast<float>(wx + offsets[k][0]);
      p[1] = static_cast<float>(wy + offsets[k][1]);
      p[2] = static_cast<float>(wz + offsets[k][2]);
    }
  }
  return m;
}

// Rotates every marker about the vertical axis through (cx, cy) by `deg` and shifts it.
Motion turned(const Motion& in, double deg, double shift_x, double shift_y) {
  Motion m = in;
  const double a = deg * std::numbers::pi / 180.0, c = std::cos(a), s = std::sin(a);
  for (int64_t f = 0; f < m.num_frames; ++f)
    for (int k = 0; k < m.num_markers(); ++k) {
      float* p = m.at(f, k);
      const double x = p[0], y = p[1];
      p[0] = static_cast<float>(c * x - s * y + shift_x);
      p[1] = static_cast<float>(s * x + c * y + shift_y);
    }
  return m;
}

double still(double) { return 40.0; }
double linear(double t) { return 40.0 + 300.0 * t; }         // 300 mm/s
double quadratic(double t) { return 40.0 + 250.0 * t * t; }  // acceleration 500 mm/s^2

}  // namespace

TEST(FeatureSets, NamesParseAndLayout) {
  EXPECT_EQ(qf::parse_feature_set("pos"), qf::FeatureSet::kPos);
  EXPECT_EQ(qf::parse_feature_set("M15vel"), qf::FeatureSet::kVel);
  EXPECT_EQ(qf::feature_set_name(qf::FeatureSet::kAcc), "acc");
  EXPECT_THROW(qf::parse_feature_set("speed"), quadmotion::InvalidArgument);
  const auto sets = qf::parse_feature_sets("pos,vel,acc");
  ASSERT_EQ(sets.size(), 3u);
  EXPECT_EQ(sets[2], qf::FeatureSet::kAcc);
  EXPECT_THROW(qf::parse_feature_sets("pos,"), quadmotion::InvalidArgument);
  const auto layout = qf::feature_layout(qf::FeatureSet::kVel);
  ASSERT_EQ(layout.names.size(), 15u);
  EXPECT_EQ(layout.names[0], "head_x");
  EXPECT_EQ(layout.names[14], "rh_z");
  EXPECT_EQ(layout.unit, "mm/s");
  EXPECT_EQ(layout.scale[7], 1.0f);
}

// The table: every set parses by its names, lays out kFeatureDim floats per block with the
// block's scale, and its names are unique.
TEST(FeatureSets, TableIsConsistent) {
  ASSERT_EQ(qf::feature_sets().size(), 4u);
  for (const auto& info : qf::feature_sets()) {
    SCOPED_TRACE(info.name);
    EXPECT_EQ(qf::parse_feature_set(info.name), info.set);
    if (info.alias[0] != '\0') {
      EXPECT_EQ(qf::parse_feature_set(info.alias), info.set);
    }
    EXPECT_EQ(&qf::feature_set_info(info.set), &info);
    EXPECT_EQ(qf::feature_set_name(info.set), info.name);
    const auto layout = qf::feature_layout(info.set);
    ASSERT_EQ(layout.dim, static_cast<int>(info.blocks.size()) * qf::kFeatureDim);
    EXPECT_EQ(qf::feature_dim(info.set), layout.dim);
    ASSERT_EQ(static_cast<int>(layout.names.size()), layout.dim);
    ASSERT_EQ(static_cast<int>(layout.scale.size()), layout.dim);
    EXPECT_EQ(layout.unit, info.unit);
    std::set<std::string> unique(layout.names.begin(), layout.names.end());
    EXPECT_EQ(unique.size(), layout.names.size());
    for (size_t b = 0; b < info.blocks.size(); ++b)
      for (int d = 0; d < qf::kFeatureDim; ++d)
        EXPECT_EQ(layout.scale[b * qf::kFeatureDim + static_cast<size_t>(d)],
                  static_cast<float>(info.blocks[b].scale));
  }
  EXPECT_EQ(qf::feature_layout(qf::FeatureSet::kPosVel).names[15], "head_vx");
  EXPECT_EQ(qf::join_feature_sets(qf::parse_feature_sets("pos,posvel,M15acc")), "pos,posvel,acc");
  try {
    qf::parse_feature_set("speed");
    FAIL() << "an unknown set must throw";
  } catch (const quadmotion::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("expected pos, vel, acc or posvel, found 'speed'"),
              std::string::npos)
        << e.what();
  }
}

// compute_features of every set is its blocks side by side: each block equals the
// single-derivative set (pos, vel or acc) times the block's scale, bit for bit, and a frame is
// valid where every block is.
TEST(FeatureSets, EveryBlockIsItsDerivativeTimesScale) {
  Motion m = horse(14, 60, quadratic);
  for (int a = 0; a < 3; ++a) m.at(5, 4)[a] = quadmotion::kMissing;
  const auto roles = vhdc_roles();
  const qf::FeatureSet by_derivative[3] = {qf::FeatureSet::kPos, qf::FeatureSet::kVel, qf::FeatureSet::kAcc};
  std::vector<qf::FeatureMatrix> single;
  for (auto s : by_derivative) single.push_back(qf::compute_features(m, roles, s));
  for (const auto& info : qf::feature_sets()) {
    SCOPED_TRACE(info.name);
    const auto fm = qf::compute_features(m, roles, info.set);
    ASSERT_EQ(fm.dim(), info.dim());
    int valid = 0;
    for (int64_t f = 0; f < m.num_frames; ++f) {
      bool want = true;
      for (const auto& b : info.blocks)
        want = want && single[static_cast<size_t>(b.derivative)].valid[static_cast<size_t>(f)];
      ASSERT_EQ(fm.valid[static_cast<size_t>(f)] != 0, want) << f;
      valid += want;
      if (!want) {
        EXPECT_TRUE(std::isnan(fm.row(f)[0])) << f;
        continue;
      }
      for (size_t b = 0; b < info.blocks.size(); ++b) {
        const float* src = single[static_cast<size_t>(info.blocks[b].derivative)].row(f);
        for (int d = 0; d < qf::kFeatureDim; ++d)
          ASSERT_EQ(fm.row(f)[b * qf::kFeatureDim + static_cast<size_t>(d)],
                    static_cast<float>(src[d] * info.blocks[b].scale))
              << f << " " << b << " " << d;
      }
    }
    EXPECT_GE(valid, 9);
  }
}

// Streaming features: backward differences of the history, NaN until enough frames arrived.
TEST(FeatureSets, BackwardFeaturesFromTheHistory) {
  const std::vector<std::vector<float>> history = {std::vector<float>(qf::kFeatureDim, 1.0f),
                                                   std::vector<float>(qf::kFeatureDim, 3.0f),
                                                   std::vector<float>(qf::kFeatureDim, 8.0f)};
  const double fps = 10;
  for (const auto& info : qf::feature_sets()) {
    SCOPED_TRACE(info.name);
    std::vector<float> out(static_cast<size_t>(info.dim()));
    const size_t need = static_cast<size_t>(info.max_derivative()) + 1;
    qf::backward_features(std::span(history).first(need - 1), fps, info.set, out.data());
    for (float v : out) EXPECT_TRUE(std::isnan(v));
    qf::backward_features(history, fps, info.set, out.data());
    for (size_t b = 0; b < info.blocks.size(); ++b) {
      const double want = info.blocks[b].derivative == 0   ? 8.0
                          : info.blocks[b].derivative == 1 ? (8.0 - 3.0) * fps
                                                           : (8.0 - 6.0 + 1.0) * fps * fps;
      EXPECT_EQ(out[b * qf::kFeatureDim + 4], static_cast<float>(want * info.blocks[b].scale)) << b;
    }
  }
}

TEST(Normalisation, RootAtOriginFacingPlusX) {
  const Motion m = horse(3, 30, still);
  const auto p = qf::normalised_points(m, vhdc_roles());
  // Head 600 mm in front of and 100 mm above the withers; LF 40 mm ahead, 150 mm to the left.
  EXPECT_NEAR(p[0], 600, 1e-3);
  EXPECT_NEAR(p[1], 0, 1e-3);
  EXPECT_NEAR(p[2], 100, 1e-3);
  EXPECT_NEAR(p[3], 40, 1e-3);
  EXPECT_NEAR(p[4], 150, 1e-3);
  EXPECT_NEAR(p[5], -1480, 1e-3);
  EXPECT_NEAR(p[14], -1450, 1e-3);
}

TEST(Normalisation, InvariantToHeadingAndPlacement) {
  const Motion m = horse(20, 60, linear);
  const auto ref = qf::normalised_points(m, vhdc_roles());
  for (double deg : {90.0, 180.0, -135.0, 17.0}) {
    const auto p = qf::normalised_points(turned(m, deg, 5000, -3000), vhdc_roles());
    ASSERT_EQ(p.size(), ref.size());
    for (size_t i = 0; i < p.size(); ++i) ASSERT_NEAR(p[i], ref[i], 2e-3) << deg << " deg, value " << i;
  }
}

TEST(Features, VelocityAndAccelerationByCentralDifferences) {
  const auto roles = vhdc_roles();
  const auto vel = qf::compute_features(horse(10, 120, linear), roles, qf::FeatureSet::kVel);
  ASSERT_EQ(vel.frames, 10);
  EXPECT_EQ(vel.num_valid(), 10);
  EXPECT_EQ(vel.layout.unit, "mm/s");
  for (int64_t f = 0; f < 10; ++f) {
    EXPECT_NEAR(vel.row(f)[3], 300.0, 0.05) << f;  // LF x velocity, mm/s, including the ends
    EXPECT_NEAR(vel.row(f)[0], 0.0, 0.05) << f;    // the head is still relative to the withers
  }
  const auto acc = qf::compute_features(horse(10, 120, quadratic), roles, qf::FeatureSet::kAcc);
  EXPECT_EQ(acc.num_valid(), 10);
  for (int64_t f = 0; f < 10; ++f) EXPECT_NEAR(acc.row(f)[3], 500.0, 5.0) << f;  // mm/s^2
  const auto vq = qf::compute_features(horse(10, 120, quadratic), roles, qf::FeatureSet::kVel);
  // Central difference of 250 t^2 at t = 5/120 s is exactly 500 t.
  EXPECT_NEAR(vq.row(5)[3], 500.0 * 5.0 / 120.0, 0.05);
}

TEST(Features, MissingMarkersMakeFramesInvalid) {
  Motion m = horse(10, 60, linear);
  for (int a = 0; a < 3; ++a) m.at(4, 5)[a] = quadmotion::kMissing;  // hoof LH missing in frame 4
  for (int a = 0; a < 3; ++a) m.at(8, 1)[a] = quadmotion::kMissing;  // the root missing in frame 8
  const auto roles = vhdc_roles();
  const auto pos = qf::compute_features(m, roles, qf::FeatureSet::kPos);
  EXPECT_EQ(pos.num_valid(), 8);
  EXPECT_FALSE(pos.valid[4]);
  EXPECT_FALSE(pos.valid[8]);
  EXPECT_TRUE(std::isnan(pos.row(4)[0]));
  const auto vel = qf::compute_features(m, roles, qf::FeatureSet::kVel);
  // Frame 9 lies between the gap at 8 and the end: no neighbour, no velocity.
  EXPECT_EQ(vel.num_valid(), 7);
  EXPECT_FALSE(vel.valid[9]);
  // Frame 3 has no successor: backward difference, still 300 mm/s for a linear motion.
  EXPECT_NEAR(vel.row(3)[3], 300.0, 0.1);
  EXPECT_NEAR(vel.row(5)[3], 300.0, 0.1);  // forward difference
  const auto acc = qf::compute_features(m, roles, qf::FeatureSet::kAcc);
  EXPECT_EQ(acc.num_valid(), 7);
  EXPECT_TRUE(acc.valid[3]);             // uses frames 1, 2, 3
  EXPECT_NEAR(acc.row(3)[3], 0.0, 1.0);  // linear motion: no acceleration
  EXPECT_FALSE(acc.valid[9]);            // frame 9 alone between a gap and the end: no stencil
  EXPECT_FALSE(acc.valid[4]);
  const Motion lone = [] {
    Motion x = horse(3, 60, still);
    for (int a = 0; a < 3; ++a) x.at(1, 3)[a] = quadmotion::kMissing;
    return x;
  }();
  const auto acc_lone = qf::compute_features(lone, roles, qf::FeatureSet::kAcc);
  EXPECT_EQ(acc_lone.num_valid(), 0);  // frames 0 and 2 have no three-frame stencil
}

TEST(FeatureDatabase, RowsSkippedFramesAndFrameMapping) {
  Motion a = horse(10, 60, linear), b = horse(6, 60, still);
  a.meta.name = "a";
  a.meta.label = "walk";
  a.meta.session = "S1";
  b.meta.name = "b";
  b.meta.label = "trot";
  for (int ax = 0; ax < 3; ++ax) a.at(2, 0)[ax] = quadmotion::kMissing;
  qf::FeatureDatabase fdb;
  const auto roles = vhdc_roles();
  fdb.add(qf::compute_features(a, roles, qf::FeatureSet::kPos), {.id = 7, .name = "a", .label = "walk"}, 10,
          60);
  fdb.add(qf::compute_features(b, roles, qf::FeatureSet::kPos), {.id = 9, .name = "b", .label = "trot"}, 6,
          60);
  fdb.update_spread();
  EXPECT_EQ(fdb.rows(), 15);
  EXPECT_EQ(fdb.dim(), 15);
  ASSERT_EQ(fdb.trials.size(), 2u);
  EXPECT_EQ(fdb.trials[0].skipped, 1);
  EXPECT_EQ(fdb.trials[0].num_rows, 9);
  EXPECT_EQ(fdb.trials[1].first_row, 9);
  EXPECT_EQ(fdb.total_skipped(), 1);
  EXPECT_EQ(fdb.row_frame[2], 3);  // frame 2 was skipped
  EXPECT_EQ(fdb.row_trial[9], 1);
  EXPECT_EQ(fdb.row_of(0, 2), -1);
  EXPECT_EQ(fdb.row_of(0, 3), 2);
  EXPECT_EQ(fdb.row_of(1, 5), 14);
  EXPECT_EQ(fdb.row_of(1, 6), -1);
  EXPECT_EQ(fdb.trial_index(9), 1);
  EXPECT_EQ(fdb.find_trial("b"), 1);
  EXPECT_EQ(fdb.find_trial("7"), 0);
  EXPECT_EQ(fdb.find_trial("nope"), -1);
  // LF x moves 300 mm/s for 10 frames at 60 Hz in trial a, stays in b: a spread > 0 in lf_x.
  EXPECT_GT(fdb.layout().spread[3], 1.0f);
  EXPECT_NEAR(fdb.layout().spread[0], 0.0f, 1e-3);  // the head never moves relative to the root
  // Frame mapping between a 30 Hz feature rate and a 120 Hz trial.
  qf::FeatureTrial t;
  t.fps = 30;
  t.source_fps = 120;
  t.frames = 300;
  t.source_frames = 1200;
  EXPECT_EQ(t.source_frame(10), 40);
  EXPECT_EQ(t.source_frame(299), 1196);
  EXPECT_EQ(t.feature_frame(41), 10);
  EXPECT_EQ(t.feature_frame(1199), 299);
  EXPECT_EQ(t.feature_frame(-5), 0);
}

// append_trial copies one trial's rows with their values; the map and the values stay in step.
TEST(FeatureDatabase, AppendTrialCopiesRowsAndValues) {
  Motion a = horse(10, 60, linear), b = horse(6, 60, still);
  for (int ax = 0; ax < 3; ++ax) a.at(2, 0)[ax] = quadmotion::kMissing;
  const auto roles = vhdc_roles();
  qf::FeatureDatabase fdb;
  fdb.add(qf::compute_features(a, roles, qf::FeatureSet::kPos), {.id = 7, .name = "a"}, 10, 60);
  fdb.add(qf::compute_features(b, roles, qf::FeatureSet::kPos), {.id = 9, .name = "b"}, 6, 60);
  qf::FeatureDatabase only_a(fdb.layout(), fdb.fps);
  only_a.append_trial(fdb, 0);
  ASSERT_EQ(only_a.rows(), 9);
  ASSERT_EQ(only_a.values().size(), 9u * 15u);
  ASSERT_EQ(only_a.trials.size(), 1u);
  EXPECT_EQ(only_a.trials[0].first_row, 0);
  EXPECT_EQ(only_a.row_frame[2], 3);
  for (int64_t r = 0; r < 9; ++r)
    for (int d = 0; d < 15; ++d) EXPECT_EQ(only_a.row(r)[d], fdb.row(r)[d]);
  qf::FeatureDatabase only_b(fdb.layout(), fdb.fps);
  only_b.append_trial(fdb, 1);
  EXPECT_EQ(only_b.rows(), 6);
  EXPECT_EQ(only_b.trials[0].first_row, 0);
  EXPECT_EQ(only_b.row_trial[5], 0);
  EXPECT_EQ(only_b.row(5)[3], fdb.row(14)[3]);
  // A function that needs only the map takes the FeatureDatabase as its RowMap.
  const qf::RowMap& map = fdb;
  EXPECT_EQ(map.rows(), 15);
  EXPECT_EQ(map.row_of(1, 5), 14);
}

TEST(FeatureDatabase, FromMotionsWithBuiltinMarkerSet) {
  Motion a = horse(12, 60, linear);
  a.meta.name = "walk1";
  a.meta.label = "walk";
  std::vector<Motion> motions = {a, turned(a, 70, 10, 10)};
  motions[1].meta.name = "walk1-turned";
  qf::FeatureOptions fo;
  fo.set = qf::FeatureSet::kVel;
  const auto fdb = qf::build_feature_database(motions, quadmotion::builtin_markerset("horse-vhdc"), fo);
  ASSERT_EQ(fdb.rows(), 24);
  EXPECT_EQ(fdb.trials[1].name, "walk1-turned");
  EXPECT_EQ(fdb.trials[1].id, 2);
  for (int64_t r = 0; r < 12; ++r)
    for (int d = 0; d < 15; ++d) ASSERT_NEAR(fdb.row(r)[d], fdb.row(r + 12)[d], 0.5) << r << " " << d;
  fo.fps = -1;
  EXPECT_THROW(qf::build_feature_database(motions, quadmotion::builtin_markerset("horse-vhdc"), fo),
               quadmotion::InvalidArgument);
}

TEST(Features, RealVhdcTrials) {
  QM_SHARED_OR_SKIP(file, "horse-vhdc/Horse1_M1_walk1_kinematics.csv");
  const Motion m = quadmotion::io::read_marker_csv(file);
  const auto& set = quadmotion::builtin_markerset("horse-vhdc");
  const auto pos = qf::compute_features(m, set, qf::FeatureSet::kPos);
  ASSERT_EQ(pos.frames, 600);
  EXPECT_EQ(pos.num_valid(), 600);  // VHDC has no gaps
  // Mean normalised positions: head in front of the withers, hind hooves about a body
  // length behind, all hooves on the floor well below the withers.
  double mean[15] = {};
  for (int64_t f = 0; f < pos.frames; ++f)
    for (int d = 0; d < 15; ++d) mean[d] += pos.row(f)[d] / pos.frames;
  EXPECT_GT(mean[0], 200.0);    // head_x
  EXPECT_LT(mean[9], -500.0);   // lh_x
  EXPECT_LT(mean[12], -500.0);  // rh_x
  EXPECT_GT(mean[4], mean[7]);  // lf is left (+Y when facing +X) of rf
  for (int h = 1; h < 5; ++h) EXPECT_LT(mean[h * 3 + 2], -1000.0) << h;  // hooves far below the root
  // Resampled to 30 Hz: 300 frames, velocity features in mm/s of the same size as at 60 Hz.
  qf::FeatureOptions fo;
  fo.set = qf::FeatureSet::kVel;
  fo.fps = 30;
  const auto v30 = qf::query_features(m, set, fo);
  EXPECT_NEAR(static_cast<double>(v30.frames), 300.0, 1.0);
  EXPECT_DOUBLE_EQ(v30.fps, 30.0);
  const auto v60 = qf::compute_features(m, set, qf::FeatureSet::kVel);
  double peak30 = 0, peak60 = 0;
  for (int64_t f = 5; f + 5 < v30.frames; ++f) peak30 = std::max<double>(peak30, std::abs(v30.row(f)[3]));
  for (int64_t f = 10; f + 10 < v60.frames; ++f) peak60 = std::max<double>(peak60, std::abs(v60.row(f)[3]));
  EXPECT_GT(peak60, 1000.0);  // a swinging fore hoof moves over 1 m/s relative to the withers
  EXPECT_NEAR(peak30 / peak60, 1.0, 0.25);
}
