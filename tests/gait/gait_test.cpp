// Gait measures: against the synthetic generator's ground truth, against an independent
// height-threshold analysis of the VHDC horse, 2D (projected) against 3D, outlier strides.
#include "quadmotion/gait.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/prepare.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace quadmotion {
namespace {

using testing::run_cli;
using testing::shared_path;

std::string fmt_path(const std::string& session, const std::string& gait, int take) {
  return "Horse1_" + session + "_" + gait + std::to_string(take) + "_kinematics.csv";
}

std::string fmt_view(const std::string& gait, const gait::Gait2DView& v) {
  return gait + " at azimuth " + std::to_string(static_cast<int>(v.azimuth)) + ", elevation " +
         std::to_string(static_cast<int>(v.elevation));
}

double wrap(double x) { return x - std::floor(x); }

// Circular distance between two phases in [0, 1).
double phase_diff(double a, double b) {
  const double d = wrap(a - b);
  return std::min(d, 1.0 - d);
}

synth::SynthTrial synthetic(synth::Gait g, bool overground) {
  synth::SynthOptions o;
  o.horses = 1;
  o.trials = 1;
  o.seconds = 12;
  o.fps = 120;
  o.markerset = "horse-vhdc";
  o.overground = overground;
  return synth::generate_trial(o, 0, g, 1);
}

// The VHDC trial as the database import reads it: left/right label swaps repaired.
Motion vhdc(const std::filesystem::path& file) {
  Motion m = io::read_motion(file);
  const MarkerSet& set = builtin_markerset("horse-vhdc");
  prepare::fix_swaps(m, prepare::check_quality(m, set).swaps);
  return m;
}

// What a fixed camera films: the hooves and the root of the recorded (not root-centred)
// motion, projected orthographically at `view` (x right, y up).
struct Track {
  std::vector<float> points, root;
};
Track project(const Motion& m, const RoleIndices& roles, const gait::Gait2DView& v) {
  const reconstruction::View view{v.azimuth, v.elevation};
  Track t;
  t.points.assign(static_cast<size_t>(m.num_frames) * 10, 0.0f);
  t.root.assign(static_cast<size_t>(m.num_frames) * 2, 0.0f);
  auto put = [&](int64_t f, int marker, float* out) {
    const float* p = m.at(f, marker);
    const auto xy = reconstruction::project_point({double(p[0]), double(p[1]), double(p[2])}, view);
    out[0] = static_cast<float>(xy[0]);
    out[1] = static_cast<float>(xy[1]);
  };
  for (int64_t f = 0; f < m.num_frames; ++f) {
    put(f, roles.head.front(), &t.points[f * 10]);
    for (int h = 0; h < 4; ++h) put(f, roles.hooves[h], &t.points[f * 10 + 2 + 2 * h]);
    put(f, roles.root, &t.root[f * 2]);
  }
  return t;
}

double mean_duty(const gait::GaitAnalysis& g) {
  double s = 0;
  for (int h = 0; h < 4; ++h) s += g.summary.duty[h].mean;
  return s / 4;
}

TEST(Gait, SyntheticTrialsMatchTheGeneratorsPattern) {
  for (bool overground : {false, true})
    for (synth::Gait gait : {synth::Gait::kWalk, synth::Gait::kTrot}) {
      SCOPED_TRACE(synth::gait_name(gait) + (overground ? " overground" : " treadmill"));
      const synth::SynthTrial t = synthetic(gait, overground);
      const MarkerSet& set = builtin_markerset("horse-vhdc");
      gait::GaitOptions o;
      o.overground = overground;
      const auto g = gait::analyse_gait(t.motion, resolve_roles(set, t.motion), o);
      const auto& p = synth::gait_pattern(gait);
      ASSERT_GE(g.summary.used, 8);
      EXPECT_EQ(g.summary.used, g.summary.strides);  // a steady trial has no outlier stride
      EXPECT_NEAR(g.summary.frequency_hz.mean, t.stride_frequency_hz, 0.02 * t.stride_frequency_hz);
      EXPECT_LT(g.summary.duration_s.cv, 0.03);
      // Stride length: belt (or travel) speed / stride frequency.
      const double nominal = t.speed_mm_s / t.stride_frequency_hz;
      EXPECT_NEAR(g.summary.length_mm.mean, nominal, 0.05 * nominal);
      for (int h = 0; h < 4; ++h) {
        SCOPED_TRACE(retrieval::kHoofNames[h]);
        EXPECT_NEAR(g.summary.duty[h].mean, p.duty[h], 0.06);
        EXPECT_LT(phase_diff(g.summary.phase[h].mean, p.phase[h]), 0.04);
      }
      EXPECT_LT(std::abs(g.summary.si_stance_fore), 8.0);
      EXPECT_LT(std::abs(g.summary.si_stance_hind), 8.0);
      EXPECT_NEAR(g.summary.rf_after_lf, wrap(p.phase[1] - p.phase[0]), 0.04);
    }
}

TEST(Gait, APauseIsAnOutlierStrideNotAHugeCoefficientOfVariation) {
  const synth::SynthTrial t = synthetic(synth::Gait::kWalk, false);
  // 1.5 s of one frame repeated in the middle: the animal stops.
  const Motion& src = t.motion;
  const int64_t at = src.num_frames / 2, pause = static_cast<int64_t>(1.5 * src.fps);
  Motion m(src.num_frames + pause, src.markers, src.fps);
  m.meta = src.meta;
  for (int64_t f = 0; f < m.num_frames; ++f) {
    const int64_t from = f < at ? f : (f < at + pause ? at : f - pause);
    std::copy_n(src.at(from, 0), src.stride(), m.at(f, 0));
  }
  const MarkerSet& set = builtin_markerset("horse-vhdc");
  const auto g = gait::analyse_gait(m, resolve_roles(set, m));
  int outliers = 0;
  for (const auto& s : g.strides) outliers += s.outlier;
  EXPECT_GE(outliers, 1);
  EXPECT_LE(outliers, 2);
  EXPECT_EQ(g.summary.used + outliers, g.summary.strides);
  EXPECT_LT(g.summary.duration_s.cv, 0.03);
  // Without the flags the pause dominates the spread.
  std::vector<double> all;
  for (const auto& s : g.strides) all.push_back(s.duration_s);
  EXPECT_GT(gait::stat(all).cv, 0.15);
}

// The VHDC horse against an independent analysis of the same files by hoof heights only:
// walks duty factor 0.57-0.58 with the left fore striking 0.23-0.26 of a stride after the
// left hind; trots duty factor 0.41 with the right hind 0.05 after the left fore.
TEST(Gait, VhdcMatchesAnIndependentHoofHeightAnalysis) {
  const auto dir = shared_path("horse-vhdc");
  if (dir.empty()) GTEST_SKIP() << "../shared/data/horse-vhdc not found: VHDC gait check skipped";
  double walk_phase = 0;
  int walks = 0;
  for (const char* session : {"M1", "M2"})
    for (const char* gait_name : {"walk", "trot"})
      for (int take = 1; take <= 3; ++take) {
        const auto file = dir / fmt_path(session, gait_name, take);
        SCOPED_TRACE(file.filename().string());
        const Motion m = vhdc(file);
        const auto g = gait::analyse_gait(m, resolve_roles(builtin_markerset("horse-vhdc"), m));
        ASSERT_GE(g.summary.used, 6);
        EXPECT_EQ(g.summary.used, g.summary.strides);
        const double duty = mean_duty(g);
        if (std::string(gait_name) == "walk") {
          EXPECT_NEAR(duty, 0.575, 0.01);
          const double lf_after_lh = g.summary.phase[0].mean;  // reference LH
          EXPECT_GT(lf_after_lh, 0.20);
          EXPECT_LT(lf_after_lh, 0.30);
          walk_phase += lf_after_lh;
          ++walks;
        } else {
          EXPECT_NEAR(duty, 0.41, 0.012);
          EXPECT_NEAR(wrap(g.summary.phase[3].mean - g.summary.phase[0].mean), 0.05, 0.015);
        }
        // Treadmill: the stride length is the belt speed times the stride time.
        EXPECT_NEAR(g.summary.length_mm.mean, g.belt_speed_mm_s * g.summary.duration_s.mean,
                    0.03 * g.summary.length_mm.mean);
      }
  EXPECT_GT(walk_phase / walks, 0.23);
  EXPECT_LT(walk_phase / walks, 0.26);
}

// 2D hoof tracks projected from the VHDC trials at 30 fps, at the views a camera beside a
// treadmill or a walkway has: the stance durations agree with the 3D measures within one
// frame at 30 fps.
TEST(Gait, TwoDimensionalTracksGiveTheStanceDurationsOf3D) {
  const auto dir = shared_path("horse-vhdc");
  if (dir.empty()) GTEST_SKIP() << "../shared/data/horse-vhdc not found: 2D gait check skipped";
  const MarkerSet& set = builtin_markerset("horse-vhdc");
  const double frame = 1.0 / 30.0;
  for (const char* gait_name : {"walk", "trot"}) {
    const Motion m = vhdc(dir / fmt_path("M1", gait_name, 1));
    const auto g3 = gait::analyse_gait(m, resolve_roles(set, m));
    prepare::ResampleOptions ro;
    ro.target_fps = 30;
    const Motion m30 = prepare::resample(m, ro);
    for (const auto& view :
         std::vector<gait::Gait2DView>{{90, 0}, {270, 0}, {60, 0}, {120, 0}, {0, 0}, {180, 0}}) {
      SCOPED_TRACE(fmt_view(gait_name, view));
      const Track track = project(m30, resolve_roles(set, m30), view);
      const auto g2 = gait::analyse_gait_2d(track.points, track.root, m30.fps, view);
      ASSERT_GE(g2.summary.used, 5);
      for (int h = 0; h < 4; ++h) {
        SCOPED_TRACE(retrieval::kHoofNames[h]);
        EXPECT_NEAR(g2.summary.stance_s[h].mean, g3.summary.stance_s[h].mean, frame);
        EXPECT_NEAR(g2.summary.duty[h].mean, g3.summary.duty[h].mean, 0.04);
      }
      EXPECT_NEAR(g2.summary.duration_s.mean, g3.summary.duration_s.mean, 0.5 * frame);
    }
  }
}

// One view's agreement of 2D stance durations with 3D over a set of trials: the mean and the
// worst absolute difference of a hoof's mean stance duration (frames at 30 fps) over trials x
// hooves, and the trials the 2D analysis fails on (fewer than 3 used strides, or a hoof
// without a stance).
struct Trial2D {
  std::string name;
  gait::GaitAnalysis g3;
  Motion m30;
  bool overground = false;
};
struct ViewScore {
  double mean = 0, worst = 0;
  int failed = 0;
  std::string failures;
};
// `jitter`: the sd of Gaussian noise added to every image coordinate (image units = mm here).
ViewScore score_view(const std::vector<Trial2D>& trials, const gait::Gait2DView& view, double jitter = 0) {
  const MarkerSet& set = builtin_markerset("horse-vhdc");
  ViewScore s;
  int n = 0;
  for (const auto& t : trials) {
    Track track = project(t.m30, resolve_roles(set, t.m30), view);
    if (jitter > 0) {
      std::mt19937 rng(7);
      std::normal_distribution<float> noise(0.0f, static_cast<float>(jitter));
      for (float& x : track.points) x += noise(rng);
    }
    gait::GaitOptions o;
    o.overground = t.overground;
    const auto g2 = gait::analyse_gait_2d(track.points, track.root, t.m30.fps, view, o, t.name);
    bool failed = g2.summary.used < 3;
    for (int h = 0; h < 4 && !failed; ++h) {
      const double d = std::abs(g2.summary.stance_s[h].mean - t.g3.summary.stance_s[h].mean) * 30.0;
      if (!std::isfinite(d)) {
        failed = true;
        break;
      }
      s.mean += d;
      s.worst = std::max(s.worst, d);
      ++n;
    }
    if (failed) {
      ++s.failed;
      s.failures += " " + t.name;
    }
  }
  if (n > 0) s.mean /= n;
  return s;
}

std::vector<Trial2D> vhdc_trials_30fps(const std::filesystem::path& dir) {
  const MarkerSet& set = builtin_markerset("horse-vhdc");
  std::vector<Trial2D> trials;
  for (const char* session : {"M1", "M2"})
    for (const char* gait_name : {"walk", "trot"})
      for (int take = 1; take <= 3; ++take) {
        Trial2D t;
        t.name = std::string(session) + "_" + gait_name + std::to_string(take);
        const Motion m = vhdc(dir / fmt_path(session, gait_name, take));
        t.g3 = gait::analyse_gait(m, resolve_roles(set, m));
        prepare::ResampleOptions ro;
        ro.target_fps = 30;
        t.m30 = prepare::resample(m, ro);
        trials.push_back(std::move(t));
      }
  return trials;
}

// The measured table of docs/gait.md ("2D keypoint tracks"): mean and worst stance difference
// (frames at 30 fps) per view over the 12 VHDC trials x 4 hooves, and the trials that fail.
struct ViewRow {
  gait::Gait2DView view;
  double mean, worst;
  int failed;
};
const std::vector<ViewRow>& vhdc_table() {
  static const std::vector<ViewRow> rows = {
      {{90, 0}, 0.15, 0.63, 0},   {{270, 0}, 0.15, 0.63, 0},  {{60, 0}, 0.15, 0.63, 0},
      {{120, 0}, 0.15, 0.88, 0},  {{30, 0}, 0.14, 0.75, 0},   {{0, 0}, 0.13, 0.56, 0},
      {{180, 0}, 0.13, 0.56, 0},  {{90, 10}, 0.21, 1.00, 0},  {{270, 10}, 0.20, 2.06, 0},
      {{60, 10}, 0.23, 0.88, 0},  {{120, 10}, 0.21, 1.13, 0}, {{90, 20}, 0.30, 2.00, 0},
      {{270, 20}, 0.27, 1.31, 0}, {{60, 20}, 0.34, 2.13, 0},  {{120, 20}, 0.35, 1.38, 0},
      {{90, 30}, 0.42, 1.50, 0},  {{270, 30}, 0.45, 1.81, 0}, {{60, 30}, 0.50, 1.88, 0},
      {{120, 30}, 0.58, 3.81, 0}, {{30, 20}, 0.55, 2.19, 0},  {{0, 20}, 3.13, 4.14, 0},
      {{180, 20}, 2.82, 4.14, 0}};
  return rows;
}

// Every view of the table, against the 3D measures: the side and elevated views (azimuth 60-120
// and 240-300, elevation up to 30) within one frame at 30 fps on average with no failing trial;
// every row as measured (mean within 0.05 frames, worst within 0.25 frames).
TEST(Gait, TwoDimensionalTracksFromEveryViewAgreeWith3D) {
  const auto dir = shared_path("horse-vhdc");
  if (dir.empty()) GTEST_SKIP() << "../shared/data/horse-vhdc not found: 2D gait table check skipped";
  const auto trials = vhdc_trials_30fps(dir);
  for (const ViewRow& row : vhdc_table()) {
    SCOPED_TRACE(fmt_view("VHDC", row.view));
    const ViewScore s = score_view(trials, row.view);
    std::printf("| %g, %g | %.2f | %.2f | %d%s |\n", row.view.azimuth, row.view.elevation, s.mean, s.worst,
                s.failed, s.failures.c_str());
    EXPECT_LE(s.mean, row.mean + 0.05);
    EXPECT_LE(s.worst, row.worst + 0.25);
    EXPECT_EQ(s.failed, row.failed) << s.failures;
    const double az = std::fmod(row.view.azimuth, 180.0);
    if (az >= 60 && az <= 120 && row.view.elevation <= 30) {
      EXPECT_LT(s.mean, 1.0);
      EXPECT_EQ(s.failed, 0);
    }
  }
}

// Synthetic walks and trots on a treadmill and overground (a fixed camera: the animal crosses
// the image, the stance hooves stand still in it), projected at 30 fps at the views of the
// table: printed as a table, each view within one frame at 30 fps on average, no failing trial.
TEST(Gait, TwoDimensionalSyntheticTracksTreadmillAndOverground) {
  const MarkerSet& set = builtin_markerset("horse-vhdc");
  std::vector<Trial2D> trials;
  for (bool overground : {false, true})
    for (synth::Gait g : {synth::Gait::kWalk, synth::Gait::kTrot}) {
      Trial2D t;
      t.name = synth::gait_name(g) + (overground ? "_overground" : "_treadmill");
      t.overground = overground;
      const synth::SynthTrial st = synthetic(g, overground);
      gait::GaitOptions o;
      o.overground = overground;
      t.g3 = gait::analyse_gait(st.motion, resolve_roles(set, st.motion), o);
      prepare::ResampleOptions ro;
      ro.target_fps = 30;
      t.m30 = prepare::resample(st.motion, ro);
      trials.push_back(std::move(t));
    }
  for (const ViewRow& row : vhdc_table()) {
    SCOPED_TRACE(fmt_view("synthetic", row.view));
    const ViewScore s = score_view(trials, row.view);
    std::printf("| %g, %g | %.2f | %.2f | %d%s |\n", row.view.azimuth, row.view.elevation, s.mean, s.worst,
                s.failed, s.failures.c_str());
    const bool along_axis = std::abs(std::sin(row.view.azimuth * M_PI / 180)) < 0.25;
    if (!along_axis || row.view.elevation == 0) {
      EXPECT_EQ(s.failed, 0) << s.failures;
    }
    if (!along_axis) {
      EXPECT_LT(s.mean, 0.23);   // measured 0.16-0.18
      EXPECT_LT(s.worst, 0.85);  // measured 0.46-0.60
    } else if (row.view.elevation == 0) {
      EXPECT_LT(s.mean, 0.36);   // measured 0.31
      EXPECT_LT(s.worst, 1.53);  // measured 1.28
    } else {
      // Along the animal's axis from above, the forward motion and the height share the image
      // y: not solved (measured 3.67 and 4.62 frames).
      EXPECT_LT(s.mean, 5.0);
      EXPECT_LE(s.failed, 1) << s.failures;
    }
  }
}

// Keypoint jitter: Gaussian noise of 1 and 3 mm sd on every projected coordinate of the VHDC
// tracks (docs/gait.md quotes the printed numbers).
TEST(Gait, TwoDimensionalTracksWithJitter) {
  const auto dir = shared_path("horse-vhdc");
  if (dir.empty()) GTEST_SKIP() << "../shared/data/horse-vhdc not found: 2D jitter check skipped";
  const auto trials = vhdc_trials_30fps(dir);
  struct Row {
    double jitter;
    gait::Gait2DView view;
    double mean;
  };
  for (const Row& row : {Row{1, {90, 0}, 0.22}, Row{1, {90, 20}, 0.34}, Row{1, {60, 30}, 0.52},
                         Row{3, {90, 0}, 0.86}, Row{3, {90, 20}, 0.71}, Row{3, {60, 30}, 0.85}}) {
    SCOPED_TRACE(fmt_view("jitter " + std::to_string(row.jitter), row.view));
    const ViewScore s = score_view(trials, row.view, row.jitter);
    std::printf("| %g mm | %g, %g | %.2f | %.2f | %d |\n", row.jitter, row.view.azimuth, row.view.elevation,
                s.mean, s.worst, s.failed);
    EXPECT_LE(s.mean, row.mean + 0.05);
    EXPECT_EQ(s.failed, 0) << s.failures;
  }
}

// The same through the CLI: a 2D CSV (image y down, a Time column) from the side and from a
// camera 20 degrees above the hooves.
TEST(GaitCli, TwoDimensionalFileGivesTheStanceDurationsOf3D) {
  const auto dir = shared_path("horse-vhdc");
  if (dir.empty()) GTEST_SKIP() << "../shared/data/horse-vhdc not found: 2D gait CLI check skipped";
  const auto out = testing::temp_dir("gait-cli-2d");
  const MarkerSet& set = builtin_markerset("horse-vhdc");
  const Motion m = vhdc(dir / fmt_path("M2", "trot", 1));
  const auto g3 = gait::analyse_gait(m, resolve_roles(set, m));
  prepare::ResampleOptions ro;
  ro.target_fps = 30;
  const Motion m30 = prepare::resample(m, ro);
  for (const gait::Gait2DView view : {gait::Gait2DView{90, 0}, gait::Gait2DView{90, 20}}) {
    SCOPED_TRACE(fmt_view("trot", view));
    const Track t = project(m30, resolve_roles(set, m30), view);
    Track2D track(m30.num_frames, {"head", "hoof_lf", "hoof_rf", "hoof_lh", "hoof_rh", "root"}, 30.0);
    for (int64_t f = 0; f < track.num_frames; ++f) {
      for (int p = 0; p < 5; ++p) {
        track.at(f, p)[0] = t.points[f * 10 + 2 * p];
        track.at(f, p)[1] = 2000.0f - t.points[f * 10 + 2 * p + 1];  // image y points down
      }
      track.at(f, 5)[0] = t.root[f * 2];
      track.at(f, 5)[1] = 2000.0f - t.root[f * 2 + 1];
    }
    const auto file = out / "trot.csv";
    io::write_csv2d(track, file);
    auto r = run_cli(fmt::format("gait {} --2d --map roles --az {} --el {} --json", file.string(),
                                 view.azimuth, view.elevation));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    ASSERT_EQ(j.size(), 1u);
    EXPECT_EQ(j[0]["input"], "2d");
    EXPECT_EQ(j[0]["length_unit"], "px");
    EXPECT_GE(j[0]["summary"]["used"].get<int>(), 8);
    for (int h = 0; h < 4; ++h)
      EXPECT_NEAR(j[0]["summary"]["hooves"][retrieval::kHoofNames[h]]["stance_s"]["mean"].get<double>(),
                  g3.summary.stance_s[h].mean, 1.0 / 30.0)
          << retrieval::kHoofNames[h];
  }
  std::filesystem::remove_all(out);
}

TEST(Gait, OptionsAreChecked) {
  gait::GaitOptions o;
  std::string error;
  EXPECT_TRUE(o.IsValid(&error));
  o.outlier_ratio = 1.0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("outlier"), std::string::npos);
  o = {};
  o.belt_speed_mm_s = -1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_THROW(gait::parse_cue("force"), InvalidArgument);
  EXPECT_EQ(gait::parse_cue("height+speed"), gait::ContactCue::kHeightAndSpeed);
  gait::Gait2DOptions o2;
  EXPECT_TRUE(o2.IsValid(&error));
  o2.speed_fraction = 1.5;
  EXPECT_FALSE(o2.IsValid(&error));
  EXPECT_NE(error.find("speed fraction"), std::string::npos) << error;
  const std::vector<float> points(10 * 40, 0.0f);
  EXPECT_THROW(gait::analyse_gait_2d(points, {}, 30.0, std::nullopt, {}, "t", o2), InvalidArgument);
  o = {};
  o.cue = gait::ContactCue::kHeightAndSpeed;
  EXPECT_THROW(gait::analyse_gait_2d(points, {}, 30.0, std::nullopt, o), InvalidArgument);
  EXPECT_THROW(gait::analyse_gait_2d(std::vector<float>(15), {}, 30.0, std::nullopt), InvalidArgument);
}

TEST(GaitCli, TableJsonCsvAndFootfallFigure) {
  const auto out = testing::temp_dir("gait-cli");
  const synth::SynthTrial t = synthetic(synth::Gait::kTrot, false);
  const auto file = out / "trot.csv";
  io::write_motion(t.motion, file);
  std::filesystem::create_directories(out / "fig");
  auto r = run_cli("gait " + file.string() + " --csv " + (out / "strides.csv").string() + " --json-file " +
                   (out / "gait.json").string() + " --figure " + (out / "fig" / "footfall").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("duty lf"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(out / "fig" / "footfall.svg"));
  EXPECT_TRUE(std::filesystem::exists(out / "fig" / "footfall.png"));
  std::ifstream js(out / "gait.json");
  const auto j = nlohmann::json::parse(js);
  ASSERT_EQ(j.size(), 1u);
  EXPECT_EQ(j[0]["reference_hoof"], "lh");
  EXPECT_EQ(j[0]["cue"], "height");
  EXPECT_GE(j[0]["summary"]["used"].get<int>(), 8);
  EXPECT_NEAR(j[0]["summary"]["hooves"]["lf"]["duty"]["mean"].get<double>(),
              synth::gait_pattern(synth::Gait::kTrot).duty[0], 0.06);
  // The CSV: one row per stride and hoof after the header.
  std::ifstream cs(out / "strides.csv");
  std::string line;
  int rows = 0;
  std::getline(cs, line);
  EXPECT_EQ(line.rfind("trial,stride,first,last,", 0), 0u);
  while (std::getline(cs, line)) ++rows;
  EXPECT_EQ(rows, 4 * j[0]["strides"].size());

  r = run_cli("gait " + file.string() + " --reference xx");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("xx"), std::string::npos) << r.err;
  r = run_cli("gait " + file.string() + " --cue force");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("height or height+speed"), std::string::npos) << r.err;
  std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace quadmotion
