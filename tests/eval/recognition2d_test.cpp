// Recognition from 2D: evaluate_recognition_2d on a small synthetic database (counts, the
// split, JSON keys, bad options) and on the VHDC sessions (one session as the database,
// the other as queries, side views).
#include "quadmotion/eval/recognition2d.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/import.hpp"
#include "quadmotion/report.hpp"
#include "quadmotion/synth.hpp"
#include "test_support.hpp"

namespace quadmotion::eval {
namespace {

using namespace quadmotion::reconstruction;

const std::filesystem::path& small_db() {
  static const std::filesystem::path path = [] {
    const auto dir = testing::temp_dir("recognition2d");
    synth::SynthOptions o;
    o.horses = 2;
    o.trials = 1;
    o.seconds = 3.0;
    o.markerset = "horse-vhdc";
    synth::create_database(o, dir / "small.qmdb", true, false);
    return dir / "small.qmdb";
  }();
  return path;
}

TEST(Recognition2D, SmallSyntheticCountsAndAccuracy) {
  const Database db = Database::open(small_db(), true);
  Recognition2DEvalOptions o;
  o.views = ViewGrid::parse("90,270", "0");
  o.recognition.exclude = retrieval::Exclude::kSameTrial;
  o.recognition.recognizer.k = 64;
  o.threads = 2;
  const auto r = evaluate_recognition_2d(db, nullptr, o);
  EXPECT_EQ(r.split, "trial");
  EXPECT_EQ(r.query_trials, 4);
  EXPECT_EQ(r.entries, 4 * 90 * 360);  // 3 s at 30 Hz = 90 frames per trial, 360 views
  EXPECT_EQ(r.query_frames, 4 * 2 * 90);
  EXPECT_EQ(r.invalid_frames, 0);
  ASSERT_EQ(r.classes, (std::vector<std::string>{"trot", "walk"}));
  ASSERT_EQ(r.accuracy.at("lng").size(), 2u);
  EXPECT_EQ(r.overall.at("lng").frames, 720);
  EXPECT_EQ(r.per_class.at("knn").at("walk").frames, 360);
  // Each query's own trial is excluded, so one trial per class is left, of the other horse
  // (different proportions): measured kNN 77.5%, LNG 67.4% (chance 50%). The real goal is
  // checked on VHDC below, where the other session has three trials per class.
  EXPECT_GE(r.overall.at("knn").accuracy(), 0.70);
  EXPECT_GE(r.overall.at("lng").accuracy(), 0.60);
  const auto j = nlohmann::json::parse(r.to_json());
  EXPECT_EQ(j["views"].size(), 2u);
  EXPECT_EQ(j["views"][1]["azimuth"], 270);
  EXPECT_TRUE(j["overall"]["lng"].contains("accuracy"));
  EXPECT_EQ(j["query_frames"], 720);
  const auto tables = r.tables();
  ASSERT_EQ(tables.size(), 4u);
  EXPECT_EQ(tables[2].rows.size(), 2u);
  // The same result with one thread and with frames_per_query.
  o.threads = 1;
  o.frames_per_query = 30;
  const auto r1 = evaluate_recognition_2d(db, nullptr, o);
  EXPECT_EQ(r1.query_frames, 4 * 2 * 30);
}

TEST(Recognition2D, BadOptions) {
  const Database db = Database::open(small_db(), true);
  Recognition2DEvalOptions o;
  o.views.azimuths.clear();
  try {
    evaluate_recognition_2d(db, nullptr, o);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("no cells"), std::string::npos) << e.what();
  }
  Recognition2DEvalOptions d;
  d.recognition.drop_classes = {"walk"};
  EXPECT_THROW(evaluate_recognition_2d(db, nullptr, d), InvalidArgument);
  Recognition2DEvalOptions n;
  n.noise_mm = -1;
  EXPECT_THROW(evaluate_recognition_2d(db, nullptr, n), InvalidArgument);
}

TEST(Recognition2D, VhdcOtherSessionSideView) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  const auto tmp = testing::temp_dir("recognition2d-vhdc");
  Database db = Database::create(tmp / "vhdc.qmdb");
  db::ImportOptions io;
  io.markerset = "horse-vhdc";
  io.meta_from_name = "{subject}_{session}_{label}{take}_kinematics";
  io.fix_swaps = true;
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".csv") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  ASSERT_EQ(files.size(), 12u);
  db::import_files(db, files, io);
  Recognition2DEvalOptions o;
  o.views = ViewGrid::parse("90", "10");
  o.recognition.exclude = retrieval::Exclude::kSameSession;
  o.threads = 2;
  const auto r = evaluate_recognition_2d(db, nullptr, o);
  EXPECT_EQ(r.split, "session");
  EXPECT_EQ(r.entries, 12 * 300 * 360);  // 10 s per trial at 30 Hz, 360 views
  EXPECT_EQ(r.query_frames, 12 * 300);
  // Measured: kNN 99.2%, LNG 98.8% of these frames; the goal is at least 95%.
  EXPECT_GE(r.overall.at("lng").accuracy(), 0.95);
  EXPECT_GE(r.overall.at("knn").accuracy(), 0.9);
}

}  // namespace
}  // namespace quadmotion::eval
