// Robust recognition from 2D keypoints: the DeepLabCut-like noise model (its statistics
// against the rates it is given, determinism, geometry), the exact search over the points
// present against an obvious scan, swap invariance, refusal of a track without a usable
// frame, smoothing, and the stand-in headline on the VHDC sessions.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/eval/recognition2d.hpp"
#include "quadmotion/import.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace quadmotion::reconstruction {
namespace {

Motion synth_trial(synth::Gait gait, double seconds, int horse = 0) {
  synth::SynthOptions o;
  o.horses = horse + 1;
  o.trials = 1;
  o.seconds = seconds;
  o.markerset = "horse-vhdc";
  return synth::generate_trial(o, horse, gait, 1).motion;
}

SyntheticInputOptions dlc_options(View view, uint64_t seed = 3) {
  SyntheticInputOptions o;
  o.view = view;
  o.dlc.enabled = true;
  o.fps = o.dlc.fps;
  o.seed = seed;
  return o;
}

// Share of frames with likelihood below `t`, per point.
std::array<double, 5> low_share(const Input2D& in, float t) {
  std::array<double, 5> s{};
  for (int64_t f = 0; f < in.frames; ++f)
    for (int k = 0; k < 5; ++k)
      s[static_cast<size_t>(k)] += in.likelihood[static_cast<size_t>(f * 5 + k)] < t;
  for (auto& v : s) v /= static_cast<double>(in.frames);
  return s;
}

TEST(DlcNoise, StatisticsFollowTheMeasuredRates) {
  const Motion m = synth_trial(synth::Gait::kWalk, 600.0);  // 9000 frames at 15 fps
  const MarkerSet& set = builtin_markerset("horse-vhdc");
  SyntheticInputOptions o = dlc_options({90, 5});
  const Input2D in = synthetic_input(m, set, o);
  EXPECT_DOUBLE_EQ(in.fps, 15.0);
  EXPECT_EQ(in.units, "normalised");
  ASSERT_EQ(in.likelihood.size(), static_cast<size_t>(in.frames) * 5);
  ASSERT_EQ(in.trunk_likelihood.size(), static_cast<size_t>(in.frames) * 2);
  const auto lo = low_share(in, 0.5f), un = low_share(in, 0.9f);
  for (int k = 0; k < 5; ++k) {
    EXPECT_NEAR(lo[static_cast<size_t>(k)], o.dlc.low_rate[static_cast<size_t>(k)], 0.025) << "point " << k;
    EXPECT_NEAR(un[static_cast<size_t>(k)], o.dlc.uncertain_rate[static_cast<size_t>(k)], 0.035)
        << "point " << k;
  }
  // Head and four hooves at >= 0.5 together: the README measured 65% (with withers: the
  // rates are independent here, 0.85 * 0.97 * 0.94 * 0.92 * 0.90 = 0.64 without it).
  double all = 0;
  for (int64_t f = 0; f < in.frames; ++f) {
    bool ok = true;
    for (int k = 0; k < 5; ++k) ok = ok && in.likelihood[static_cast<size_t>(f * 5 + k)] >= 0.5f;
    all += ok;
  }
  EXPECT_NEAR(all / static_cast<double>(in.frames), 0.64, 0.03);
  // Dropouts come in runs (mean dropout_run = 3 frames): the head's low runs.
  int runs = 0, low = 0;
  for (int64_t f = 0; f < in.frames; ++f) {
    const bool l = in.likelihood[static_cast<size_t>(f * 5)] < 0.5f;
    low += l;
    runs += l && (f == 0 || !(in.likelihood[static_cast<size_t>((f - 1) * 5)] < 0.5f));
  }
  EXPECT_NEAR(static_cast<double>(low) / runs, 3.0, 0.4);
  // Leg swaps: the same seed without swaps differs exactly in the swapped frames (the random
  // numbers are drawn whatever the options); 5-10% of frames, in runs.
  SyntheticInputOptions ns = o;
  ns.dlc.swap_rate = 0;
  const Input2D unswapped = synthetic_input(m, set, ns);
  int64_t swapped = 0, swap_runs = 0;
  bool prev = false;
  for (int64_t f = 0; f < in.frames; ++f) {
    bool differs = false;
    for (int d = 2; d < kDim2D; ++d) {
      const float a = in.frame(f)[d], b = unswapped.frame(f)[d];
      differs = differs || !(a == b || (std::isnan(a) && std::isnan(b)));
    }
    EXPECT_EQ(in.frame(f)[0], unswapped.frame(f)[0]);  // the head never swaps
    swapped += differs;
    swap_runs += differs && !prev;
    prev = differs;
  }
  const double share = static_cast<double>(swapped) / static_cast<double>(in.frames);
  EXPECT_GE(share, 0.05);
  EXPECT_LE(share, 0.10);
  EXPECT_NEAR(static_cast<double>(swapped) / swap_runs, o.dlc.swap_run, 0.6);
  // Confident points jitter by a few pixels around the noise-free projection.
  SyntheticInputOptions quiet = o;
  quiet.dlc.jitter_px = 0;
  quiet.dlc.uncertain_jitter_px = 0;
  quiet.dlc.wild_px = 0;
  const Input2D clean = synthetic_input(m, set, quiet);
  double s2 = 0;
  int64_t n = 0;
  for (int64_t f = 0; f < in.frames; ++f)
    if (in.likelihood[static_cast<size_t>(f * 5)] >= 0.9f) {
      s2 += std::pow(in.frame(f)[0] - clean.frame(f)[0], 2) + std::pow(in.frame(f)[1] - clean.frame(f)[1], 2);
      n += 2;
    }
  EXPECT_NEAR(std::sqrt(s2 / n), o.dlc.jitter_px, 0.15);
}

TEST(DlcNoise, DeterministicFarSideAndGeometry) {
  const Motion m = synth_trial(synth::Gait::kWalk, 120.0);
  const MarkerSet& set = builtin_markerset("horse-vhdc");
  const Input2D a = synthetic_input(m, set, dlc_options({90, 5}, 11));
  const Input2D b = synthetic_input(m, set, dlc_options({90, 5}, 11));
  const Input2D c = synthetic_input(m, set, dlc_options({90, 5}, 12));
  EXPECT_EQ(a.likelihood, b.likelihood);
  EXPECT_EQ(std::memcmp(a.points.data(), b.points.data(), a.points.size() * sizeof(float)), 0);
  EXPECT_NE(a.likelihood, c.likelihood);
  // From the animal's right side the near and far hooves trade rates: LF is now the far one.
  const Input2D right = synthetic_input(m, set, dlc_options({270, 5}));
  const Input2D left = synthetic_input(m, set, dlc_options({90, 5}));
  EXPECT_GT(low_share(right, 0.9f)[1], low_share(left, 0.9f)[1] + 0.02);
  // Walking towards the camera (front view) the horse grows; away (back view) it shrinks;
  // a track is a cut of the trial.
  auto size = [](const Input2D& in, int64_t f) {
    double cx = 0, cy = 0, s = 0;
    for (int k = 0; k < 5; ++k) cx += in.frame(f)[k * 2] / 5, cy += in.frame(f)[k * 2 + 1] / 5;
    for (int k = 0; k < 5; ++k)
      s += std::pow(in.frame(f)[k * 2] - cx, 2) + std::pow(in.frame(f)[k * 2 + 1] - cy, 2);
    return std::sqrt(s);
  };
  SyntheticInputOptions q = dlc_options({0, 5});
  q.dlc.jitter_px = q.dlc.uncertain_jitter_px = q.dlc.wild_px = 0;
  q.first_frame = 30;
  q.frames = 60;
  const Input2D front = synthetic_input(m, set, q);
  EXPECT_EQ(front.frames, 60);
  double first = 0, last = 0;
  for (int f = 0; f < 15; ++f) first += size(front, f), last += size(front, 45 + f);
  EXPECT_GT(last, first * 1.2);  // 4 s at 1.5 m/s from ~13 m to ~7 m
  q.view = {180, 5};
  const Input2D back = synthetic_input(m, set, q);
  first = last = 0;
  for (int f = 0; f < 15; ++f) first += size(back, f), last += size(back, 45 + f);
  EXPECT_LT(last, first / 1.2);
  SyntheticInputOptions bad = q;
  bad.dlc.swap_rate = 1.5;
  EXPECT_THROW(synthetic_input(m, set, bad), InvalidArgument);
  bad = q;
  bad.first_frame = 100000;
  EXPECT_THROW(synthetic_input(m, set, bad), InvalidArgument);
}

// A small index: two synthetic horses, walk and trot, a coarse view grid.
const MultiViewIndex& small_index() {
  static const MultiViewIndex mv = [] {
    std::vector<Motion> motions;
    for (int h = 0; h < 2; ++h)
      for (synth::Gait g : {synth::Gait::kWalk, synth::Gait::kTrot}) {
        Motion m = synth_trial(g, 3.0, h);
        m.meta.subject = "H" + std::to_string(h + 1);
        m.meta.label = g == synth::Gait::kWalk ? "walk" : "trot";
        motions.push_back(std::move(m));
      }
    MultiViewOptions o;
    o.grid = ViewGrid::parse("0:30:330", "0:20:40");
    return MultiViewIndex::build(motions, builtin_markerset("horse-vhdc"), o);
  }();
  return mv;
}

TEST(SubsetKnn, MatchesAnObviousScan) {
  const MultiViewIndex& mv = small_index();
  const std::array<std::array<int, 5>, 4> swaps = {
      {{0, 1, 2, 3, 4}, {0, 2, 1, 3, 4}, {0, 1, 2, 4, 3}, {0, 2, 1, 4, 3}}};
  index::RowRanges excluded;
  excluded.add(0, mv.entries().trials[0].num_rows);  // one (trial, view) pseudo-trial
  for (int missing : {-1, 0, 2, 4})
    for (bool swap : {false, true}) {
      // A query: entry 1234 moved and scaled a little, one point removed.
      std::array<float, kDim2D> q = mv.entry(1234);
      for (int d = 0; d < kDim2D; ++d)
        q[static_cast<size_t>(d)] = q[static_cast<size_t>(d)] * 1.05f + (d % 2 ? 40.f : -25.f);
      if (missing >= 0)
        q[static_cast<size_t>(missing * 2)] = q[static_cast<size_t>(missing * 2 + 1)] = kMissing;
      const auto got = subset_knn(mv, q.data(), 20, swap, &excluded);
      // Obvious: every entry, recentred on the points present, the least over the swaps.
      std::vector<index::Neighbour> all;
      for (int64_t r = 0; r < mv.size(); ++r) {
        if (excluded.contains(r)) continue;
        const auto e = mv.entry(r);
        double best = 1e300;
        for (int v = 0; v < (swap ? 4 : 1); ++v) {
          std::array<double, kDim2D> qs{};
          for (int i = 0; i < 5; ++i) {
            const int s = swaps[static_cast<size_t>(v)][static_cast<size_t>(i)];
            qs[static_cast<size_t>(s * 2)] = q[static_cast<size_t>(i * 2)];
            qs[static_cast<size_t>(s * 2 + 1)] = q[static_cast<size_t>(i * 2 + 1)];
          }
          double qx = 0, qy = 0, ex = 0, ey = 0;
          int n = 0;
          for (int s = 0; s < 5; ++s)
            if (!std::isnan(qs[static_cast<size_t>(s * 2)]))
              qx += qs[static_cast<size_t>(s * 2)], qy += qs[static_cast<size_t>(s * 2 + 1)],
                  ex += e[static_cast<size_t>(s * 2)], ey += e[static_cast<size_t>(s * 2 + 1)], ++n;
          double d2 = 0;
          for (int s = 0; s < 5; ++s)
            if (!std::isnan(qs[static_cast<size_t>(s * 2)]))
              d2 +=
                  std::pow(qs[static_cast<size_t>(s * 2)] - qx / n - (e[static_cast<size_t>(s * 2)] - ex / n),
                           2) +
                  std::pow(qs[static_cast<size_t>(s * 2 + 1)] - qy / n -
                               (e[static_cast<size_t>(s * 2 + 1)] - ey / n),
                           2);
          best = std::min(best, d2);
        }
        all.push_back({r, static_cast<float>(std::sqrt(best))});
      }
      std::sort(all.begin(), all.end(), [](const auto& a, const auto& b) {
        return a.distance < b.distance || (a.distance == b.distance && a.row < b.row);
      });
      ASSERT_EQ(got.size(), 20u);
      for (size_t i = 0; i < got.size(); ++i) {
        EXPECT_NEAR(got[i].distance, all[i].distance, 1e-3 * (1 + all[i].distance)) << missing << swap << i;
        // Rows agree unless two distances tie within float rounding.
        if (std::abs(all[i].distance - (i + 1 < all.size() ? all[i + 1].distance : 1e30f)) > 1e-2 &&
            (i == 0 || std::abs(all[i].distance - all[i - 1].distance) > 1e-2)) {
          EXPECT_EQ(got[i].row, all[i].row) << missing << swap << i;
        }
        EXPECT_FALSE(excluded.contains(got[i].row));
      }
    }
}

Input2D clean_input(synth::Gait gait, View view, int horse = 1) {
  SyntheticInputOptions o;
  o.view = view;
  return synthetic_input(synth_trial(gait, 3.0, horse), builtin_markerset("horse-vhdc"), o);
}

TEST(Recognize2D, SwapInvariantAndMissingPoints) {
  const MultiViewIndex& mv = small_index();
  const Input2D in = clean_input(synth::Gait::kWalk, {90, 0});
  Recognition2DOptions o;
  o.recognizer.k = 32;
  o.smooth_seconds = 0;
  const Recognition2DResult r = recognize_2d(mv, in, o);
  EXPECT_EQ(r.usable, in.frames);
  EXPECT_EQ(r.complete, in.frames);
  EXPECT_DOUBLE_EQ(r.scale, 1.0);  // mm input
  // The fore pair swapped in every frame: the same neighbours, so the same votes.
  Input2D sw = in;
  for (int64_t f = 0; f < sw.frames; ++f) {
    float* p = sw.points.data() + f * kDim2D;
    std::swap(p[2], p[4]);
    std::swap(p[3], p[5]);
  }
  const Recognition2DResult s = recognize_2d(mv, sw, o);
  ASSERT_EQ(s.raw.frames.size(), r.raw.frames.size());
  for (size_t f = 0; f < r.raw.frames.size(); ++f) {
    EXPECT_EQ(s.raw.frames[f].votes(recognition::Method::kKnn).counts,
              r.raw.frames[f].votes(recognition::Method::kKnn).counts)
        << f;
    EXPECT_EQ(s.raw.frames[f].votes(recognition::Method::kLng).counts,
              r.raw.frames[f].votes(recognition::Method::kLng).counts)
        << f;
  }
  // Without swap invariance the swapped input does find other neighbours.
  o.swap_invariant = false;
  const Recognition2DResult plain = recognize_2d(mv, sw, o);
  int differ = 0;
  for (size_t f = 0; f < r.raw.frames.size(); ++f)
    differ += plain.raw.frames[f].votes(recognition::Method::kKnn).counts !=
              r.raw.frames[f].votes(recognition::Method::kKnn).counts;
  EXPECT_GT(differ, 0);
  // A point under the likelihood threshold is missing; the frame still votes (4 of 5 points).
  Input2D lk = in;
  lk.likelihood.assign(static_cast<size_t>(lk.frames) * 5, 0.95f);
  for (int64_t f = 0; f < lk.frames; f += 3) lk.likelihood[static_cast<size_t>(f * 5 + 2)] = 0.2f;
  o.swap_invariant = true;
  const Recognition2DResult m = recognize_2d(mv, lk, o);
  EXPECT_EQ(m.usable, lk.frames);
  EXPECT_EQ(m.complete, lk.frames - (lk.frames + 2) / 3);
  for (const auto& fr : m.raw.frames) EXPECT_EQ(fr.votes(recognition::Method::kKnn).voters, 32);
  // The same frames with missing_search off are not used.
  o.missing_search = false;
  const Recognition2DResult nm = recognize_2d(mv, lk, o);
  EXPECT_EQ(nm.usable, lk.frames - (lk.frames + 2) / 3);
  EXPECT_FALSE(nm.raw.frames[0].valid);
}

TEST(Recognize2D, UnswapRepairsShortSwapsAndLeavesCleanTracks) {
  for (View view : {View{0, 5}, View{90, 5}, View{180, 5}, View{270, 5}}) {
    const Input2D in = clean_input(synth::Gait::kWalk, view);
    std::vector<float> pts = in.points, lk;
    EXPECT_EQ(unswap_track(pts, lk, in.frames, 0.1), 0) << view.azimuth;  // clean: nothing exchanged
    // The fore pair swapped in frames 20-22 and the hind pair in 50-53: repaired exactly.
    std::vector<float> sw = in.points;
    for (int64_t f = 20; f < 23; ++f) {
      std::swap(sw[static_cast<size_t>(f * kDim2D + 2)], sw[static_cast<size_t>(f * kDim2D + 4)]);
      std::swap(sw[static_cast<size_t>(f * kDim2D + 3)], sw[static_cast<size_t>(f * kDim2D + 5)]);
    }
    for (int64_t f = 50; f < 54; ++f) {
      std::swap(sw[static_cast<size_t>(f * kDim2D + 6)], sw[static_cast<size_t>(f * kDim2D + 8)]);
      std::swap(sw[static_cast<size_t>(f * kDim2D + 7)], sw[static_cast<size_t>(f * kDim2D + 9)]);
    }
    std::vector<float> lk5(static_cast<size_t>(in.frames) * 5, 0.9f);
    lk5[20 * 5 + 1] = 0.95f;
    const int64_t n = unswap_track(sw, lk5, in.frames, 0.1);
    if (view.azimuth == 0 || view.azimuth == 180) {
      // From the front and back the pair's hooves lie apart in the image: every swap is found.
      EXPECT_EQ(n, 7) << view.azimuth;
      EXPECT_EQ(sw, in.points) << view.azimuth;
      EXPECT_FLOAT_EQ(lk5[20 * 5 + 2], 0.95f);  // the likelihoods travel with the points
    } else {
      // From the side the left and right hooves project almost onto each other when they
      // pass; a swap there costs nearly nothing and may stay: at most the 7 swapped frames
      // are touched, and what is changed is repaired.
      EXPECT_LE(n, 7) << view.azimuth;
    }
  }
}

TEST(Recognize2D, RefusesATrackWithoutAUsableFrame) {
  const MultiViewIndex& mv = small_index();
  Input2D in = clean_input(synth::Gait::kWalk, {90, 0});
  in.source = "tracks/horse_017DLC.csv";
  in.likelihood.assign(static_cast<size_t>(in.frames) * 5, 0.3f);
  try {
    recognize_2d(mv, in, Recognition2DOptions{});
    FAIL() << "no error";
  } catch (const InvalidArgument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("tracks/horse_017DLC.csv"), std::string::npos) << msg;
    EXPECT_NE(msg.find("no usable frame"), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
  Recognition2DOptions bad;
  bad.min_points = 1;
  EXPECT_THROW(recognize_2d(mv, clean_input(synth::Gait::kWalk, {90, 0}), bad), InvalidArgument);
}

TEST(Recognize2D, SmoothingFollowsTheWindowMajority) {
  const MultiViewIndex& mv = small_index();
  const Input2D in = clean_input(synth::Gait::kTrot, {90, 10});
  Recognition2DOptions o;
  o.recognizer.k = 32;
  o.smooth_seconds = 1.0;  // +-15 frames at 30 fps
  const Recognition2DResult r = recognize_2d(mv, in, o);
  // The smoothed label is the window's largest sum of vote shares (checked by hand here).
  const int trot = 0;  // classes sorted: trot, walk
  for (size_t f = 0; f < r.raw.frames.size(); ++f) {
    double sums[2] = {0, 0};
    for (size_t g = f >= 15 ? f - 15 : 0; g <= std::min(r.raw.frames.size() - 1, f + 15); ++g) {
      const auto& v = r.raw.frames[g].votes(recognition::Method::kLng);
      if (v.voters == 0) continue;
      sums[0] += static_cast<double>(v.counts[0]) / v.voters;
      sums[1] += static_cast<double>(v.counts[1]) / v.voters;
    }
    const int want = sums[0] > sums[1] ? 0 : sums[1] > sums[0] ? 1 : -1;
    EXPECT_EQ(r.result.frames[f].votes(recognition::Method::kLng).label, want) << f;
  }
  int correct = 0;
  for (const auto& fr : r.result.frames) correct += fr.votes(recognition::Method::kLng).label == trot;
  EXPECT_GT(correct, static_cast<int>(r.result.frames.size()) / 2);
}

}  // namespace
}  // namespace quadmotion::reconstruction

namespace quadmotion::reconstruction {
namespace {

// The DeepLabCut stand-in on the VHDC sessions (docs/recognition2d.md): database = one
// session, queries = the other session's walk and trot trials as 15 fps tracks with the
// dlc noise model, seen from the left and right side, the front and the back (elevation 5).
eval::Recognition2DEvalResult vhdc_standin(const std::string& db_session, bool robust) {
  const auto dir = testing::shared_data() / "horse-vhdc";
  const auto tmp = testing::temp_dir("recognize2d-vhdc");
  auto make = [&](const std::string& session) {
    const auto path = tmp / (session + ".qmdb");
    if (std::filesystem::exists(path)) return path;
    Database db = Database::create(path);
    db::ImportOptions io;
    io.markerset = "horse-vhdc";
    io.meta_from_name = "{subject}_{session}_{label}{take}_kinematics";
    io.fix_swaps = true;
    std::vector<std::filesystem::path> files;
    for (const auto& e : std::filesystem::directory_iterator(dir))
      if (e.path().extension() == ".csv" &&
          e.path().filename().string().find("_" + session + "_") != std::string::npos)
        files.push_back(e.path());
    std::sort(files.begin(), files.end());
    EXPECT_EQ(files.size(), 6u);
    db::import_files(db, files, io);
    return path;
  };
  const std::string other = db_session == "M1" ? "M2" : "M1";
  const Database db = Database::open(make(db_session), true);
  const Database test = Database::open(make(other), true);
  eval::Recognition2DEvalOptions o;
  o.views = ViewGrid::parse("0,90,180,270", "5");
  o.dlc.enabled = true;
  o.robust = robust;
  o.threads = 2;
  return eval::evaluate_recognition_2d(db, &test, o);
}

double share(const eval::Recognition2DEvalResult& r, const std::string& method, const std::string& cls,
             int what) {
  const eval::Score& s = r.per_class.at(method).at(cls);
  const int64_t n = what == 0 ? s.correct : what == 1 ? s.wrong : s.unknown;
  return static_cast<double>(n) / static_cast<double>(s.frames);
}

TEST(Recognize2DStandIn, VhdcOtherSessionDlcTracks) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  const auto r = vhdc_standin("M1", true);
  EXPECT_EQ(r.refused_tracks, 0);
  EXPECT_GT(r.tracks, 50);
  // Measured (docs/recognition2d.md, M1 -> M2, seed 1, 4 views): kNN walk frames 98.5% walk,
  // 1.5% trot; LNG 93.3% walk, 4.1% trot, 2.6% unknown; trot frames kNN 73.9%, LNG 94.4%
  // trot. The goal on real tracks is >= 90% walk and <= 2% trot: kNN meets it here, LNG
  // misses the trot share (front and back views).
  EXPECT_GE(share(r, "knn", "walk", 0), 0.975);
  EXPECT_LE(share(r, "knn", "walk", 1), 0.02);
  EXPECT_GE(share(r, "lng", "walk", 0), 0.92);
  EXPECT_LE(share(r, "lng", "walk", 1), 0.05);
  EXPECT_GE(share(r, "knn", "trot", 0), 0.70);
  EXPECT_GE(share(r, "lng", "trot", 0), 0.92);
  // The side views alone meet the goal with both methods (per view: knn 98.0 / 97.1% walk,
  // lng 96.2 / 97.5%).
  for (const std::string m : {"knn", "lng"})
    for (int v : {1, 3}) {
      const eval::Score& s = r.per_view_class.at(m).at(static_cast<size_t>(v)).at("walk");
      EXPECT_GE(static_cast<double>(s.correct) / s.frames, 0.95) << m << " view " << v;
    }
}

}  // namespace
}  // namespace quadmotion::reconstruction
