// The figure-6 evaluation: a small synthetic database leave-one-horse-out, its JSON, tables,
// heat maps and the CLI; the VHDC session split on a few side views when the data is there.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/report.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace quadmotion::reconstruction {
namespace {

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

EvalOptions small_options() {
  EvalOptions o;
  o.views = ViewGrid::parse("0,90", "0,20");
  o.index.grid = ViewGrid::parse("0:30:330", "0:30:60");
  o.exclude = retrieval::Exclude::kSameSubject;
  o.frames_per_query = 20;
  o.threads = 2;
  return o;
}

TEST(ReconstructionEval, OptionsValidate) {
  std::string error;
  EvalOptions o;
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
  const EvalOptions o = small_options();
  EvalResult r = evaluate(db, nullptr, o);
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
  EvalOptions o1 = o;
  o1.threads = 1;
  const EvalResult r1 = evaluate(db, nullptr, o1);
  EXPECT_EQ(r1.error_cm, r.error_cm);

  // JSON, tables, heat maps.
  const auto dir = quadmotion::testing::temp_dir("recon-eval-fig");
  write_figures(r, dir);
  EXPECT_EQ(r.figures.size(), 9u);  // (trot, walk, all) x (full, mean, nn)
  for (const std::string& f : r.figures) {
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
    EXPECT_TRUE(std::filesystem::exists(dir / (f.substr(0, f.size() - 4) + ".png"))) << f;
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
  r = quadmotion::testing::run_cli("eval reconstruction " + db + " --split horse");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--split"), std::string::npos) << r.err;
  r = quadmotion::testing::run_cli("eval reconstruction " + db + " --az 0:-5:90");
  EXPECT_EQ(r.exit_code, 1);
  r = quadmotion::testing::run_cli("eval reconstruction " + db + " --k 0 --az 90 --el 0");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("k must be"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace quadmotion::reconstruction
