// Data-layer CLI on the real VHDC horse trials: db create/import/list/show/export/rm,
// info and check, and the bad-input contract (one line on stderr, non-zero exit, nothing
// changed). Skips when ../shared/data/horse-vhdc is absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "quadmotion/database.hpp"
#include "quadmotion/io.hpp"
#include "test_support.hpp"

namespace qm = quadmotion;
using qm::testing::run_cli;
using json = nlohmann::json;

namespace {

const char* kTemplate = "'{subject}_{session}_{label}{take}_kinematics'";

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::filesystem::path> vhdc_files(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".csv") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

std::string quoted(const std::vector<std::filesystem::path>& files) {
  std::string s;
  for (const auto& f : files) s += " '" + f.string() + "'";
  return s;
}

int lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

// One database with all 12 VHDC trials, imported once for the whole suite.
class DataCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    vhdc_ = qm::testing::shared_path("horse-vhdc");
    if (vhdc_.empty()) return;
    dir_ = qm::testing::temp_dir("data-cli");
    db_ = dir_ / "vhdc.qmdb";
    auto c = run_cli("db create '" + db_.string() + "'");
    ASSERT_EQ(c.exit_code, 0) << c.err;
    import_ = run_cli("db import '" + db_.string() + "'" + quoted(vhdc_files(vhdc_)) + " --meta-from-name " +
                      kTemplate);
  }
  static void TearDownTestSuite() {
    if (!dir_.empty()) std::filesystem::remove_all(dir_);
  }
  void SetUp() override {
    if (vhdc_.empty())
      GTEST_SKIP() << "shared data not found: " << (qm::testing::shared_data() / "horse-vhdc");
    ASSERT_EQ(import_.exit_code, 0) << import_.err;
  }
  static inline std::filesystem::path vhdc_, dir_, db_;
  static inline qm::testing::CommandResult import_;
};

}  // namespace

TEST_F(DataCli, ImportPrintsSummaryTable) {
  // Header, 12 rows, the closing line.
  EXPECT_EQ(lines(import_.out), 14) << import_.out;
  EXPECT_NE(import_.out.find("imported 12 trials (10800 frames)"), std::string::npos) << import_.out;
  EXPECT_NE(import_.out.find("Horse1_M2_trot3_kinematics"), std::string::npos);
  EXPECT_EQ(import_.err, "");  // no progress bar when stderr is not a terminal
}

TEST_F(DataCli, ListJsonHasAllTrialsWithMetadataFromTheirNames) {
  auto r = run_cli("db list '" + db_.string() + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  json arr = json::parse(r.out);
  ASSERT_EQ(arr.size(), 12u);
  std::set<std::string> names;
  for (const auto& t : arr) {
    for (const char* k : {"id", "name", "subject", "session", "label", "take", "fps", "frames"})
      EXPECT_TRUE(t.contains(k)) << k;
    const std::string name = t["name"];
    names.insert(name);
    EXPECT_EQ(t["subject"], "Horse1");
    const std::string session = t["session"], label = t["label"], take = t["take"];
    EXPECT_EQ(name, "Horse1_" + session + "_" + label + take + "_kinematics");
    EXPECT_TRUE(session == "M1" || session == "M2") << session;
    EXPECT_TRUE(label == "walk" || label == "trot") << label;
    EXPECT_TRUE(take == "1" || take == "2" || take == "3") << take;
    EXPECT_EQ(t["frames"].get<int64_t>(), session == "M1" ? 600 : 1200) << name;
    EXPECT_NEAR(t["fps"].get<double>(), session == "M1" ? 60.0 : 120.0, 1e-6) << name;
  }
  EXPECT_EQ(names.size(), 12u);
  EXPECT_EQ(arr[0]["id"].get<int64_t>(), 1);
  EXPECT_EQ(arr[0]["name"], "Horse1_M1_trot1_kinematics");  // sorted file order
}

TEST_F(DataCli, ListTable) {
  auto r = run_cli("db list '" + db_.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(lines(r.out), 14) << r.out;
  EXPECT_EQ(r.out.rfind("id  name", 0), 0u) << r.out;
  EXPECT_NE(r.out.find("12 trials, 10800 frames"), std::string::npos) << r.out;
}

TEST_F(DataCli, ShowByNameAndId) {
  auto r = run_cli("db show '" + db_.string() + "' Horse1_M2_walk2_kinematics --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  json j = json::parse(r.out);
  EXPECT_EQ(j["frames"], 1200);
  EXPECT_NEAR(j["fps"].get<double>(), 120.0, 1e-6);
  EXPECT_NEAR(j["duration_s"].get<double>(), 10.0, 1e-6);
  EXPECT_EQ(j["label"], "walk");
  EXPECT_EQ(j["take"], "2");
  EXPECT_EQ(j["markerset"], "horse-vhdc");
  EXPECT_EQ(j["markers"], json({"Head", "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"}));
  EXPECT_TRUE(j["annotations"].is_object());
  EXPECT_NE(j["source"].get<std::string>().find("Horse1_M2_walk2_kinematics.csv"), std::string::npos);
  const int64_t id = j["id"];

  auto byid = run_cli("db show '" + db_.string() + "' " + std::to_string(id));
  ASSERT_EQ(byid.exit_code, 0) << byid.err;
  EXPECT_NE(byid.out.find("Horse1_M2_walk2_kinematics"), std::string::npos) << byid.out;
  EXPECT_NE(byid.out.find("1200"), std::string::npos);
  EXPECT_NE(byid.out.find("7 (Head, Withers, Sacrum, HFL, HFR, HHL, HHR)"), std::string::npos) << byid.out;
}

TEST_F(DataCli, UnknownTrialIsOneLineAndExit1) {
  for (const char* cmd : {"show", "rm"}) {
    auto r = run_cli(std::string("db ") + cmd + " '" + db_.string() + "' no_such_trial");
    EXPECT_EQ(r.exit_code, 1) << cmd;
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_EQ(r.err.rfind("quadmotion: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find("no trial 'no_such_trial'"), std::string::npos) << r.err;
  }
  auto r = run_cli("db export '" + db_.string() + "' 999 -o '" + (dir_ / "x.csv").string() + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "x.csv"));
}

TEST_F(DataCli, ExportCsvRereadsAsStored) {
  const auto out = dir_ / "walk1.csv";
  auto r = run_cli("db export '" + db_.string() + "' Horse1_M1_walk1_kinematics --format csv -o '" +
                   out.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  qm::Motion back = qm::io::read_marker_csv(out);
  qm::Database db = qm::Database::open(db_, true);
  qm::Motion stored = db.load(db.find_trial("Horse1_M1_walk1_kinematics")->id);
  ASSERT_EQ(back.num_frames, 600);
  ASSERT_EQ(back.markers, stored.markers);
  EXPECT_NEAR(back.fps, 60.0, 1e-6);
  ASSERT_EQ(back.xyz.size(), stored.xyz.size());
  double worst = 0;
  for (size_t i = 0; i < back.xyz.size(); ++i)
    worst = std::max(worst, std::abs(double(back.xyz[i]) - stored.xyz[i]));
  EXPECT_LT(worst, 1e-3) << "mm";
  // And what is stored is the source file (no gaps, nothing changed on import).
  qm::Motion src = qm::io::read_marker_csv(vhdc_ / "Horse1_M1_walk1_kinematics.csv");
  ASSERT_EQ(src.xyz.size(), stored.xyz.size());
  EXPECT_TRUE(std::equal(src.xyz.begin(), src.xyz.end(), stored.xyz.begin()));
  EXPECT_FLOAT_EQ(stored.at(0, 0)[0], 498.09637f);  // first Head X of the file

  auto bad =
      run_cli("db export '" + db_.string() + "' 1 --format bvh -o '" + (dir_ / "y.bvh").string() + "'");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "y.bvh"));
}

TEST_F(DataCli, RmRemovesOneTrial) {
  // Work on a copy so the other tests keep 12 trials.
  const auto copy = dir_ / "rm.qmdb";
  std::filesystem::copy_file(db_, copy, std::filesystem::copy_options::overwrite_existing);
  auto r = run_cli("db rm '" + copy.string() + "' Horse1_M1_trot2_kinematics");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("removed trial 2 (Horse1_M1_trot2_kinematics)"), std::string::npos) << r.out;
  auto l = run_cli("db list '" + copy.string() + "' --json");
  json arr = json::parse(l.out);
  EXPECT_EQ(arr.size(), 11u);
  for (const auto& t : arr) EXPECT_NE(t["name"], "Horse1_M1_trot2_kinematics");
  auto again = run_cli("db show '" + copy.string() + "' 2");
  EXPECT_EQ(again.exit_code, 1);
}

TEST_F(DataCli, FailingFileInTheMiddleOfABatchLeavesTheDatabaseUnchanged) {
  const auto tmp = dir_ / "batch";
  std::filesystem::create_directories(tmp);
  const auto db = tmp / "batch.qmdb";
  ASSERT_EQ(run_cli("db create '" + db.string() + "'").exit_code, 0);
  ASSERT_EQ(run_cli("db import '" + db.string() + "' '" +
                    (vhdc_ / "Horse1_M1_walk1_kinematics.csv").string() + "' --meta-from-name " + kTemplate)
                .exit_code,
            0);
  // A corrupt copy of a real trial: a value in the middle replaced by text.
  std::string text = slurp(vhdc_ / "Horse1_M1_walk2_kinematics.csv");
  size_t line300 = 0;
  for (int i = 0; i < 300; ++i) line300 = text.find('\n', line300) + 1;
  size_t comma = text.find(',', text.find(',', line300) + 1);
  text.replace(comma + 1, 3, "abc");
  const auto corrupt = tmp / "Horse1_M1_walk2_kinematics.csv";
  std::ofstream(corrupt, std::ios::binary) << text;

  const std::string before = slurp(db);
  std::vector<std::filesystem::path> batch = {vhdc_ / "Horse1_M1_trot1_kinematics.csv",
                                              vhdc_ / "Horse1_M2_trot1_kinematics.csv", corrupt,
                                              vhdc_ / "Horse1_M2_walk3_kinematics.csv"};
  auto r = run_cli("db import '" + db.string() + "'" + quoted(batch) + " --meta-from-name " + kTemplate);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(corrupt.string()), std::string::npos) << r.err;
  EXPECT_EQ(slurp(db), before) << "database file changed by a failed import";
  EXPECT_FALSE(std::filesystem::exists(db.string() + "-journal"));
  auto l = run_cli("db list '" + db.string() + "' --json");
  ASSERT_EQ(l.exit_code, 0) << l.err;
  EXPECT_EQ(json::parse(l.out).size(), 1u);

  // A name that does not fit the template fails the same way, naming file and template.
  const auto odd = tmp / "odd_name.csv";
  std::filesystem::copy_file(vhdc_ / "Horse1_M1_walk3_kinematics.csv", odd);
  auto t = run_cli("db import '" + db.string() + "' '" + (vhdc_ / "Horse1_M1_walk3_kinematics.csv").string() +
                   "' '" + odd.string() + "' --meta-from-name " + kTemplate);
  EXPECT_NE(t.exit_code, 0);
  EXPECT_NE(t.err.find(odd.string()), std::string::npos) << t.err;
  EXPECT_NE(t.err.find("{subject}_{session}_{label}{take}_kinematics"), std::string::npos) << t.err;
  EXPECT_EQ(slurp(db), before);

  // Importing the same trial twice is refused (names are unique) and changes nothing.
  auto dup = run_cli("db import '" + db.string() + "' '" +
                     (vhdc_ / "Horse1_M1_walk1_kinematics.csv").string() + "'");
  EXPECT_NE(dup.exit_code, 0);
  EXPECT_NE(dup.err.find("already exists"), std::string::npos) << dup.err;
  EXPECT_EQ(slurp(db), before);
}

TEST_F(DataCli, CreateRefusesAnExistingFileWithoutForce) {
  const auto f = dir_ / "exists.qmdb";
  ASSERT_EQ(run_cli("db create '" + f.string() + "'").exit_code, 0);
  ASSERT_EQ(
      run_cli("db import '" + f.string() + "' '" + (vhdc_ / "Horse1_M1_walk1_kinematics.csv").string() + "'")
          .exit_code,
      0);
  const std::string before = slurp(f);
  auto r = run_cli("db create '" + f.string() + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("exists"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(f), before);
  auto forced = run_cli("db create '" + f.string() + "' --force");
  EXPECT_EQ(forced.exit_code, 0) << forced.err;
  EXPECT_EQ(json::parse(run_cli("db list '" + f.string() + "' --json").out).size(), 0u);
}

TEST_F(DataCli, OpeningANonDatabaseFails) {
  auto r = run_cli("db list '" + (vhdc_ / "Horse1_M1_walk1_kinematics.csv").string() + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("expected a quadmotion database"), std::string::npos) << r.err;
}

TEST_F(DataCli, InfoJsonOnVhdcFile) {
  auto r = run_cli("info '" + (vhdc_ / "Horse1_M2_trot1_kinematics.csv").string() + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  json j = json::parse(r.out);
  EXPECT_EQ(j["format"], "csv");
  EXPECT_NEAR(j["fps"].get<double>(), 120.0, 1e-6);
  EXPECT_EQ(j["frames"], 1200);
  EXPECT_EQ(j["markers"], json({"Head", "Withers", "Sacrum", "HFL", "HFR", "HHL", "HHR"}));
  EXPECT_EQ(j["missing_fraction"].get<double>(), 0.0);
  EXPECT_NEAR(j["duration_s"].get<double>(), 10.0, 1e-6);
  EXPECT_TRUE(j["warnings"].is_array());

  auto t = run_cli("info '" + (vhdc_ / "Horse1_M1_walk1_kinematics.csv").string() + "'");
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_NE(t.out.find("frames            600"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("markers (7):"), std::string::npos) << t.out;
}

TEST_F(DataCli, CheckDatabaseGivesOneReportPerTrial) {
  auto r = run_cli("check '" + db_.string() + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  json arr = json::parse(r.out);
  ASSERT_EQ(arr.size(), 12u);
  EXPECT_EQ(arr[0]["trial"], "Horse1_M1_trot1_kinematics");
  auto f = run_cli("check '" + (vhdc_ / "Horse1_M1_walk1_kinematics.csv").string() + "'");
  ASSERT_EQ(f.exit_code, 0) << f.err;
  EXPECT_NE(f.out.find("Horse1_M1_walk1_kinematics"), std::string::npos) << f.out;
}

// Horse1_M2_trot2 has HFL and HFR swapped over the whole trial: the plain import keeps the
// swap (check finds it), --fix-swaps repairs it, records a swap-fix annotation, and the
// repaired trial's fore hooves equal the original ones with the labels exchanged.
TEST_F(DataCli, ImportFixSwapsRepairsAndRecords) {
  if (vhdc_.empty()) GTEST_SKIP() << "shared data not found: horse-vhdc";
  const auto file = vhdc_ / "Horse1_M2_trot2_kinematics.csv";
  const auto fixed_db = dir_ / "fixed.qmdb";
  ASSERT_EQ(run_cli("db create '" + fixed_db.string() + "' --force").exit_code, 0);
  auto imp = run_cli("db import '" + fixed_db.string() + "' '" + file.string() + "' --meta-from-name " +
                     kTemplate + " --fix-swaps --json");
  ASSERT_EQ(imp.exit_code, 0) << imp.err;
  json summary = json::parse(imp.out);
  ASSERT_EQ(summary.size(), 1u);
  EXPECT_EQ(summary[0]["swaps_fixed"], 1);

  auto show = run_cli("db show '" + fixed_db.string() + "' Horse1_M2_trot2_kinematics --json");
  ASSERT_EQ(show.exit_code, 0) << show.err;
  EXPECT_EQ(json::parse(show.out)["annotations"]["swap-fix"], 1);

  auto check_fixed = run_cli("check '" + fixed_db.string() + "' --json");
  ASSERT_EQ(check_fixed.exit_code, 0) << check_fixed.err;
  EXPECT_TRUE(json::parse(check_fixed.out)[0]["swaps"].empty()) << check_fixed.out;

  auto check_plain = run_cli("check '" + db_.string() + "' --json");
  ASSERT_EQ(check_plain.exit_code, 0) << check_plain.err;
  bool found = false;
  for (const auto& rep : json::parse(check_plain.out))
    if (rep["trial"] == "Horse1_M2_trot2_kinematics") found = !rep["swaps"].empty();
  EXPECT_TRUE(found) << "the unrepaired import must still show the swap";

  const auto original = qm::io::read_marker_csv(file);
  auto db = qm::Database::open(fixed_db, true);
  const auto repaired = db.load(db.find_trial("Horse1_M2_trot2_kinematics")->id);
  const int lf = original.marker_index("HFL"), rf = original.marker_index("HFR");
  ASSERT_EQ(repaired.num_frames, original.num_frames);
  for (int64_t f = 0; f < original.num_frames; f += 97) {
    for (int a = 0; a < 3; ++a) {
      EXPECT_FLOAT_EQ(repaired.at(f, lf)[a], original.at(f, rf)[a]) << "frame " << f;
      EXPECT_FLOAT_EQ(repaired.at(f, rf)[a], original.at(f, lf)[a]) << "frame " << f;
    }
  }
}
