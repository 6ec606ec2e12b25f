// The figure-6 evaluation: a small synthetic database leave-one-horse-out, its JSON, tables,
// heat maps and the CLI; the VHDC session split on a few side views when the data is there.
#include "quadmotion/eval/reconstruction.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/import.hpp"
#include "quadmotion/reconstruction/input2d.hpp"
#include "quadmotion/report.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace quadmotion::eval {
namespace {

using namespace quadmotion::reconstruction;

const std::filesystem::path& small_db() {
  static const std::filesystem::path p = [] {
    const auto dir = quadmotion::testing::temp_dir("recon-eval");
    synth::SynthOptions o;
    o.horses = 3;
    o.trials = 1;
    o.seconds = 3.0;
    o.markerset = "horse14";
    synth::create_database(o, dir / "small.qmdb", true, false);
    return dir / "small.qmdb";
  }();
  return p;
}

ReconstructionEvalOptions small_options() {
  ReconstructionEvalOptions o;
  o.views = ViewGrid::parse("0,90", "0,20");
  o.index.grid = ViewGrid::parse("0:30:330", "0:30:60");
  o.exclude = retrieval::Exclude::kSameSubject;
  o.frames_per_query = 20;
  o.threads = 2;
  return o;
}

TEST(ReconstructionEval, OptionsValidate) {
  std::string error;
  ReconstructionEvalOptions o;
  EXPECT_TRUE(o.IsValid(&error)) << error;
  o.frames_per_query = -1;
  EXPECT_FALSE(o.IsValid(&error));
  o = {};
  o.views.azimuths.clear();
  EXPECT_FALSE(o.IsValid(&error));
  o = {};
  o.reconstruction.k = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("reconstruction"), std::string::npos);
}

TEST(ReconstructionEval, LeaveOneHorseOutOnSyntheticData) {
  const Database db = Database::open(small_db(), true);
  const ReconstructionEvalOptions o = small_options();
  ReconstructionEvalResult r = evaluate_reconstruction(db, nullptr, o);
  EXPECT_EQ(r.split, "subject");
  EXPECT_EQ(r.query_trials, 6);  // 3 horses x walk, trot
  EXPECT_EQ(r.frames, 6 * 4 * 20);
  ASSERT_EQ(r.classes, (std::vector<std::string>{"trot", "walk"}));
  for (const char* m : {"full", "nn", "mean"})
    for (const char* c : {"trot", "walk", "all"}) {
      const auto& v = r.error_cm.at(m).at(c);
      ASSERT_EQ(v.size(), 4u);
      for (double e : v) {
        EXPECT_TRUE(std::isfinite(e));
        EXPECT_GT(e, 0.1);    // another horse: never exact
        EXPECT_LT(e, 100.0);  // front views (azimuth 0) confuse front and back: ~60 cm here
      }
      for (size_t i = 0; i < 4; ++i) EXPECT_GE(r.error_all_cm.at(m).at(c)[i], 0.0);
    }
  // Side view (azimuth 90, elevation 0 and 20): the full method beats the k-neighbour mean.
  const double full = r.mean_error("full", "all", 60, 120, 0, 20),
               mean = r.mean_error("mean", "all", 60, 120, 0, 20);
  EXPECT_LT(full, mean);
  // mean_error over one cell is that cell (view index: azimuth-major, az 90 el 0 = 2).
  EXPECT_DOUBLE_EQ(r.mean_error("full", "walk", 90, 90, 0, 0), r.error_cm.at("full").at("walk")[2]);
  EXPECT_TRUE(std::isnan(r.mean_error("full", "walk", 200, 300, 0, 0)));
  // "all" is the frame-weighted mean of the two gaits (equal frames here).
  EXPECT_NEAR(r.error_cm.at("full").at("all")[0],
              0.5 * (r.error_cm.at("full").at("walk")[0] + r.error_cm.at("full").at("trot")[0]), 1e-9);

  // Threads do not change the answer.
  ReconstructionEvalOptions o1 = o;
  o1.threads = 1;
  const ReconstructionEvalResult r1 = evaluate_reconstruction(db, nullptr, o1);
  EXPECT_EQ(r1.error_cm, r.error_cm);

  // JSON, tables, heat maps.
  const auto dir = quadmotion::testing::temp_dir("recon-eval-fig");
  write_reconstruction_figures(r, dir);
  EXPECT_EQ(r.figures.size(), 9u);  // (trot, walk, all) x (full, mean, nn)
  for (const std::string& f : r.figures) {
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
    EXPECT_TRUE(std::filesystem::exists(dir / (f.substr(0, f.size() - 4) + ".png"))) << f;
    // Tics on the cell centres: the grid's azimuths 0, 90 and elevations 0, 20, none on the
    // cells' edges (gnuplot's own tics over [-45, 135] x [-10, 30] would be -40, -20, ... and
    // -10, -5, ...; the colour bar's tics are positive errors).
    std::ifstream svg(dir / f);
    const std::string text((std::istreambuf_iterator<char>(svg)), std::istreambuf_iterator<char>());
    for (const char* tic : {"> 0</tspan>", "> 90</tspan>", "> 20</tspan>"})
      EXPECT_NE(text.find(tic), std::string::npos) << f << " " << tic;
    for (const char* tic : {"> -40</tspan>", "> -20</tspan>", "> -10</tspan>", "> -5</tspan>"})
      EXPECT_EQ(text.find(tic), std::string::npos) << f << " " << tic;
  }
  const auto j = nlohmann::json::parse(r.to_json());
  EXPECT_EQ(j["split"], "subject");
  EXPECT_EQ(j["azimuths"].size(), 2u);
  EXPECT_EQ(j["error_cm"]["full"]["walk"].size(), 2u);     // azimuths
  EXPECT_EQ(j["error_cm"]["full"]["walk"][0].size(), 2u);  // elevations
  EXPECT_DOUBLE_EQ(j["error_cm"]["full"]["walk"][1][0].get<double>(), r.error_cm.at("full").at("walk")[2]);
  EXPECT_DOUBLE_EQ(j["summary"]["all"]["full"]["side"].get<double>(), full);
  EXPECT_EQ(j["options"]["k"], 64);
  const auto tables = r.tables();
  ASSERT_EQ(tables.size(), 2u);
  EXPECT_EQ(tables[0].rows.size(), 3u);
  EXPECT_EQ(tables[1].rows.size(), 2u);
}

TEST(ReconstructionEval, Cli) {
  const std::string db = small_db().string();
  const auto dir = quadmotion::testing::temp_dir("recon-eval-cli");
  auto r =
      quadmotion::testing::run_cli("eval reconstruction " + db +
                                   " --split subject --az 90 --el 0 --index-az 0:30:330 --index-el 0:30:60 "
                                   "--frames 10 --k 32 --out " +
                                   dir.string() + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["options"]["k"], 32);
  EXPECT_EQ(j["frames"], 6 * 10);
  EXPECT_TRUE(std::filesystem::exists(dir / "reconstruction.json"));
  EXPECT_TRUE(std::filesystem::exists(dir / "fig6_all_full.svg"));
  EXPECT_TRUE(j["options"]["trunk_points"].get<bool>());
  EXPECT_EQ(j["options"]["placement_sigma"], 30.0);
  // The paper's five points: a different answer on the same input.
  auto five =
      quadmotion::testing::run_cli("eval reconstruction " + db +
                                   " --split subject --az 90 --el 0 --index-az 0:30:330 --index-el 0:30:60 "
                                   "--frames 10 --k 32 --no-trunk --placement-sigma 10 --no-figures --json");
  ASSERT_EQ(five.exit_code, 0) << five.err;
  const auto j5 = nlohmann::json::parse(five.out);
  EXPECT_FALSE(j5["options"]["trunk_points"].get<bool>());
  EXPECT_EQ(j5["options"]["placement_sigma"], 10.0);
  EXPECT_NE(j5["summary"]["all"]["full"]["side"], j["summary"]["all"]["full"]["side"]);
  EXPECT_EQ(j5["summary"]["all"]["mean"]["side"], j["summary"]["all"]["mean"]["side"]);  // same kNN
  r = quadmotion::testing::run_cli("eval reconstruction " + db + " --placement-sigma -1 --az 90 --el 0");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("placement sigma"), std::string::npos) << r.err;
  r = quadmotion::testing::run_cli("eval reconstruction " + db + " --split horse");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--split"), std::string::npos) << r.err;
  r = quadmotion::testing::run_cli("eval reconstruction " + db + " --az 0:-5:90");
  EXPECT_EQ(r.exit_code, 1);
  r = quadmotion::testing::run_cli("eval reconstruction " + db + " --k 0 --az 90 --el 0");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("k must be"), std::string::npos) << r.err;
}

// One VHDC session (M1 or M2) imported into its own database, once per test binary.
std::filesystem::path vhdc_session(const std::filesystem::path& dir, const std::string& session) {
  const auto path = quadmotion::testing::temp_dir("recon-eval-vhdc") / (session + ".qmdb");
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
}

// Self-consistency on real data: VHDC trials that are in the database, exact 2D, the true
// view, k = 8 distinct frames, a strong beta: the exact fit is the truth (measured 0.03 cm
// over 3 x 2 views; a convention bug between the input, the index and E_c leaves cm).
TEST(ReconstructionEval, VhdcExactFitInTheDatabaseIsTheTruth) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  const Database m1 = Database::open(vhdc_session(dir, "M1"), true);
  ReconstructionEvalOptions o;
  o.views = ViewGrid::parse("30,90,150", "0,20");
  o.frames_per_query = 20;
  o.max_queries_per_class = 1;
  o.threads = 2;
  o.oracle_view = true;
  o.reconstruction.k = 8;
  o.reconstruction.distinct_frames = true;
  o.reconstruction.variance = 1.0;
  o.reconstruction.beta = 100;
  o.reconstruction.refine_view = false;
  o.reconstruction.placement_sigma = 0;  // its depth component is not in the 2D (see test_reconstructor)
  const ReconstructionEvalResult r =
      evaluate_reconstruction(m1, &m1, o);  // --test with the database itself: no exclusion
  EXPECT_EQ(r.frames, 2 * 6 * 20);
  EXPECT_LT(r.mean_error("full", "all", -1e9, 1e9, -90, 90), 0.1);  // cm
  EXPECT_LT(r.mean_error("nn", "all", -1e9, 1e9, -90, 90), 0.01);   // the frame itself
  EXPECT_GT(r.mean_error("mean", "all", -1e9, 1e9, -90, 90), 1.0);  // the other 7 frames
  EXPECT_NEAR(r.mean_view_error("all", -1e9, 1e9, -90, 90), 0.0, 1e-9);
}

// Cross-session regression (M1 as database, M2 as input, side views, 20 frames per trial and
// view, the defaults: trunk points and the placement offset). Issue 6's goals on the side
// views: at most 6.5 cm, at least 15% below the k-neighbour mean, no view worse than it.
// Measured: full 6.32 cm, k-neighbour mean 10.20 cm, nearest neighbour 10.03 cm; the oracle (the
// M1 frame nearest to the truth) 8.47 cm: the floor of every method that returns a database
// pose, which the placement offset takes the full method below.
TEST(ReconstructionEval, VhdcOtherSessionMeetsTheSideViewGoals) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  const Database m1 = Database::open(vhdc_session(dir, "M1"), true);
  const Database m2 = Database::open(vhdc_session(dir, "M2"), true);
  ReconstructionEvalOptions o;
  o.views = ViewGrid::parse("60,90,120", "0,20");
  o.frames_per_query = 20;
  o.threads = 2;
  o.oracle = true;
  ReconstructionEvalResult r = evaluate_reconstruction(m1, &m2, o);
  EXPECT_EQ(r.split, "test");
  EXPECT_EQ(r.methods, (std::vector<std::string>{"full", "nn", "mean", "oracle"}));
  const double full = r.mean_error("full", "all", 60, 120, 0, 20),
               mean = r.mean_error("mean", "all", 60, 120, 0, 20),
               oracle = r.mean_error("oracle", "all", 60, 120, 0, 20);
  EXPECT_LT(full, 6.5) << "full " << full << " mean " << mean;
  EXPECT_LT(full, 0.85 * mean) << "full " << full << " mean " << mean;
  EXPECT_LT(full, r.mean_error("nn", "all", 60, 120, 0, 20));
  EXPECT_GT(oracle, 7.0);  // the session offset: no M1 pose is within 6.5 cm root-relative
  EXPECT_LT(full, oracle);
  for (size_t v = 0; v < r.error_cm.at("full").at("all").size(); ++v)
    EXPECT_LT(r.error_cm.at("full").at("all")[v], r.error_cm.at("mean").at("all")[v]) << "view " << v;
  const auto j = nlohmann::json::parse(r.to_json());
  EXPECT_EQ(j["metric"]["align"], "root");
  EXPECT_TRUE(j["options"]["distinct_frames"].get<bool>());
  EXPECT_TRUE(j["options"]["trunk_points"].get<bool>());
  EXPECT_TRUE(j["summary"]["all"]["oracle"]["side"].is_number());

  // The paper's five points only: the unobservable offset keeps the full method above the
  // oracle (measured: full 9.27 cm), and centroid alignment, which removes the offset from
  // the metric, halves the error (measured 4.90 cm).
  o.reconstruction.trunk_points = false;
  o.oracle = false;
  const ReconstructionEvalResult five = evaluate_reconstruction(m1, &m2, o);
  const double full5 = five.mean_error("full", "all", 60, 120, 0, 20);
  EXPECT_GT(full5, oracle);
  EXPECT_LT(full5, 0.97 * mean);
  EXPECT_GT(full5, full + 2.0);
  o.metric.align = ErrorMetric::Align::kCentroid;
  const ReconstructionEvalResult c = evaluate_reconstruction(m1, &m2, o);
  EXPECT_LT(c.mean_error("full", "all", 60, 120, 0, 20), 0.7 * full5);
  EXPECT_LT(c.mean_error("full", "all", 60, 120, 0, 20), 0.85 * c.mean_error("mean", "all", 60, 120, 0, 20));
}

// The weak-perspective scale of input in unknown units: M2 trials seen from several views,
// in units of 10 cm, against the M1 index. The size ratio alone settles 9% low at the side
// (a scaled-down side view finds a more frontal, smaller entry); the shape criterion finds
// the scale within 3% (measured 0.975-1.015 x the truth at five views of a walk and a trot).
TEST(ReconstructionEval, VhdcScaleEstimateFromShape) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  const Database m1 = Database::open(vhdc_session(dir, "M1"), true);
  const Database m2 = Database::open(vhdc_session(dir, "M2"), true);
  MultiViewOptions mo;
  const MultiViewIndex mv = MultiViewIndex::build(m1, mo);
  const MarkerSet& set = builtin_markerset("horse-vhdc");
  const auto trials = m2.trials();
  for (size_t t : {size_t{0}, size_t{3}})
    for (const View v : {View{90, 0}, View{60, 20}, View{120, 40}}) {
      SyntheticInputOptions so;
      so.view = v;
      Input2D in = synthetic_input(m2.load(trials[t].id), set, so);
      for (float& x : in.points) x *= 0.01f;
      in.units = "normalised";
      const double s = estimate_scale(mv, in);
      EXPECT_NEAR(s / 100.0, 1.0, 0.04) << trials[t].name << " at " << v.azimuth << "/" << v.elevation;
    }
}

}  // namespace
}  // namespace quadmotion::eval
