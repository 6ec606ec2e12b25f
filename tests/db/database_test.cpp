// Database unit tests: create/open, schema checks, bit-exact round trips, annotations,
// cascades, meta and transactions. Uses only synthetic motions made here.
#include "quadmotion/database.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include "quadmotion/error.hpp"
#include "test_support.hpp"

namespace qm = quadmotion;
using qm::Database;

namespace {

// A motion whose every float is distinct (and some NaN), so a round trip must be bit-exact.
qm::Motion make_motion(const std::string& name, int64_t frames, int markers = 3, double fps = 60) {
  std::vector<std::string> names;
  for (int m = 0; m < markers; ++m) names.push_back("M" + std::to_string(m));
  qm::Motion mo(frames, names, fps);
  for (size_t i = 0; i < mo.xyz.size(); ++i) mo.xyz[i] = static_cast<float>(i) * 0.37f - 1000.0f + 1e-3f;
  if (frames > 2) {
    float* p = mo.at(1, markers - 1);
    p[0] = p[1] = p[2] = qm::kMissing;
  }
  mo.meta = {name, "Horse1", "M1", "walk", "1", "/data/" + name + ".csv"};
  return mo;
}

bool bit_equal(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const qm::Error& e) {
    return e.what();
  }
  return "";
}

struct DbTest : ::testing::Test {
  std::filesystem::path dir = qm::testing::temp_dir("db");
  std::filesystem::path file = dir / "t.qmdb";
  void TearDown() override { std::filesystem::remove_all(dir); }
};

}  // namespace

TEST_F(DbTest, CreateOpenReopen) {
  {
    Database db = Database::create(file);
    EXPECT_EQ(db.path(), file);
    EXPECT_EQ(db.meta("schema_version"), std::to_string(Database::kSchemaVersion));
    EXPECT_TRUE(db.trials().empty());
    EXPECT_EQ(db.total_frames(), 0);
    db.add_trial(make_motion("a", 10), "horse-vhdc");
  }
  {
    Database db = Database::open(file);
    ASSERT_EQ(db.trials().size(), 1u);
    EXPECT_EQ(db.trials()[0].name, "a");
    EXPECT_EQ(db.total_frames(), 10);
  }
  Database ro = Database::open(file, /*read_only=*/true);
  EXPECT_EQ(ro.trials().size(), 1u);
  EXPECT_NE(error_of([&] { ro.add_trial(make_motion("b", 3), ""); }).find("read-only"), std::string::npos);
}

TEST_F(DbTest, CreateRefusesExistingFileUnlessOverwrite) {
  { Database::create(file).add_trial(make_motion("a", 5), ""); }
  std::string e = error_of([&] { Database::create(file); });
  EXPECT_NE(e.find(file.string()), std::string::npos) << e;
  EXPECT_NE(e.find("exists"), std::string::npos) << e;
  Database db = Database::create(file, /*overwrite=*/true);
  EXPECT_TRUE(db.trials().empty());
}

TEST_F(DbTest, OpenMissingFileFails) {
  std::string e = error_of([&] { Database::open(dir / "nope.qmdb"); });
  EXPECT_NE(e.find("nope.qmdb"), std::string::npos) << e;
  EXPECT_FALSE(std::filesystem::exists(dir / "nope.qmdb"));
}

TEST_F(DbTest, OpenNonDatabaseFileFails) {
  { std::ofstream(file) << "Frame,Time,HeadX\n1,0,2\n" << std::string(200, 'x'); }
  std::string e = error_of([&] { Database::open(file); });
  EXPECT_NE(e.find(file.string()), std::string::npos) << e;
  EXPECT_NE(e.find("expected a quadmotion database"), std::string::npos) << e;
  EXPECT_NE(e.find("not an SQLite database"), std::string::npos) << e;

  std::ofstream(dir / "empty.qmdb").close();
  e = error_of([&] { Database::open(dir / "empty.qmdb"); });
  EXPECT_NE(e.find("found an empty file"), std::string::npos) << e;

  // An SQLite file of some other program.
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open((dir / "other.db").c_str(), &h), SQLITE_OK);
  sqlite3_exec(h, "CREATE TABLE x(a); INSERT INTO x VALUES (1);", nullptr, nullptr, nullptr);
  sqlite3_close(h);
  e = error_of([&] { Database::open(dir / "other.db"); });
  EXPECT_NE(e.find("without quadmotion tables"), std::string::npos) << e;
}

TEST_F(DbTest, SchemaVersionMismatchFails) {
  { Database::create(file); }
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(file.c_str(), &h), SQLITE_OK);
  ASSERT_EQ(
      sqlite3_exec(h, "UPDATE meta SET value = '99' WHERE key = 'schema_version'", nullptr, nullptr, nullptr),
      SQLITE_OK);
  sqlite3_close(h);
  std::string e = error_of([&] { Database::open(file); });
  EXPECT_NE(e.find(file.string()), std::string::npos) << e;
  EXPECT_NE(e.find("expected schema version 1, found schema version 99"), std::string::npos) << e;
}

TEST_F(DbTest, AddLoadRoundTripIsBitExact) {
  Database db = Database::create(file);
  qm::Motion a = make_motion("trial-a", 257, 7, 120);
  // Odd floats: negative zero, denormal, infinity, a NaN with payload.
  a.xyz[0] = -0.0f;
  a.xyz[1] = 1e-42f;
  a.xyz[2] = INFINITY;
  uint32_t payload = 0x7fc01234u;
  std::memcpy(&a.xyz[3], &payload, 4);
  const int64_t id = db.add_trial(a, "horse-vhdc");
  qm::Motion empty = make_motion("empty", 0, 2, 25);
  const int64_t id0 = db.add_trial(empty, "");

  Database re = Database::open(file);
  qm::Motion b = re.load(id);
  EXPECT_TRUE(bit_equal(a.xyz, b.xyz));
  EXPECT_TRUE(std::isnan(b.at(1, 6)[0]));
  EXPECT_EQ(b.markers, a.markers);
  EXPECT_EQ(b.num_frames, 257);
  EXPECT_DOUBLE_EQ(b.fps, 120);
  EXPECT_EQ(b.meta.name, "trial-a");
  EXPECT_EQ(b.meta.subject, "Horse1");
  EXPECT_EQ(b.meta.session, "M1");
  EXPECT_EQ(b.meta.label, "walk");
  EXPECT_EQ(b.meta.take, "1");
  EXPECT_EQ(b.meta.source, "/data/trial-a.csv");
  EXPECT_NO_THROW(b.validate());

  qm::TrialInfo t = re.trial(id);
  EXPECT_EQ(t.markerset, "horse-vhdc");
  EXPECT_EQ(t.frames, 257);
  EXPECT_EQ(t.markers.size(), 7u);
  EXPECT_EQ(t.imported_at.size(), 20u);  // 2026-12-14T23:30:00Z
  EXPECT_EQ(t.imported_at.back(), 'Z');

  qm::Motion e = re.load(id0);
  EXPECT_EQ(e.num_frames, 0);
  EXPECT_EQ(e.markers.size(), 2u);
  EXPECT_TRUE(e.xyz.empty());
  EXPECT_EQ(re.total_frames(), 257);
}

TEST_F(DbTest, TrialsListAndFind) {
  Database db = Database::create(file);
  int64_t a = db.add_trial(make_motion("alpha", 4, 2), "x");
  int64_t b = db.add_trial(make_motion("beta", 6, 3), "y");
  auto all = db.trials();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].id, a);
  EXPECT_EQ(all[1].id, b);
  EXPECT_EQ(all[0].markers, (std::vector<std::string>{"M0", "M1"}));
  EXPECT_EQ(all[1].markers.size(), 3u);
  EXPECT_EQ(db.find_trial("beta")->id, b);
  EXPECT_EQ(db.find_trial(std::to_string(a))->name, "alpha");
  EXPECT_FALSE(db.find_trial("gamma").has_value());
  EXPECT_FALSE(db.find_trial("999").has_value());
  EXPECT_NE(error_of([&] { db.trial(999); }).find("no trial with id 999"), std::string::npos);
  EXPECT_EQ(db.total_frames(), 10);
}

TEST_F(DbTest, NamesAreUnique) {
  Database db = Database::create(file);
  db.add_trial(make_motion("same", 4), "");
  std::string e = error_of([&] { db.add_trial(make_motion("same", 5), ""); });
  EXPECT_NE(e.find("'same' already exists"), std::string::npos) << e;
  EXPECT_EQ(db.trials().size(), 1u);
  EXPECT_EQ(db.total_frames(), 4);
  qm::Motion unnamed = make_motion("", 3);
  EXPECT_THROW(db.add_trial(unnamed, ""), qm::InvalidArgument);
  qm::Motion bad = make_motion("bad", 3);
  bad.xyz.pop_back();
  EXPECT_THROW(db.add_trial(bad, ""), qm::InvalidArgument);
  EXPECT_EQ(db.trials().size(), 1u);
}

TEST_F(DbTest, AnnotationsStoreAndFilter) {
  Database db = Database::create(file);
  int64_t a = db.add_trial(make_motion("a", 100), "");
  int64_t b = db.add_trial(make_motion("b", 100), "");
  db.add_annotations({{0, a, 10, 40, "cycle", "lf", "cycles"},
                      {0, a, 0, 5, "cycle", "lf", "cycles"},
                      {0, a, 12, 12, "strike", "rf", "cycles"},
                      {0, b, 3, 50, "class", "walk", "user"}});
  auto cyc = db.annotations(a, "cycle");
  ASSERT_EQ(cyc.size(), 2u);
  EXPECT_EQ(cyc[0].first, 0);  // ordered by first frame
  EXPECT_EQ(cyc[1].first, 10);
  EXPECT_EQ(cyc[1].last, 40);
  EXPECT_EQ(cyc[1].label, "lf");
  EXPECT_EQ(cyc[1].source, "cycles");
  EXPECT_EQ(cyc[1].trial, a);
  EXPECT_GT(cyc[1].id, 0);
  EXPECT_EQ(db.annotations(a).size(), 3u);
  EXPECT_EQ(db.annotations(b).size(), 1u);
  EXPECT_EQ(db.all_annotations("cycle").size(), 2u);
  EXPECT_EQ(db.all_annotations().size(), 4u);
  EXPECT_EQ(db.all_annotations("class")[0].label, "walk");

  // An annotation for a missing trial or with last < first rolls the whole batch back.
  EXPECT_THROW(db.add_annotations({{0, a, 1, 2, "cycle", "rf", "x"}, {0, 999, 1, 2, "cycle", "rf", "x"}}),
               qm::DatabaseError);
  EXPECT_THROW(db.add_annotations({{0, a, 1, 2, "cycle", "rf", "x"}, {0, a, 5, 2, "cycle", "rf", "x"}}),
               qm::InvalidArgument);
  EXPECT_EQ(db.all_annotations().size(), 4u);

  db.remove_annotations(a, "cycle", "other-source");
  EXPECT_EQ(db.annotations(a, "cycle").size(), 2u);
  db.remove_annotations(a, "cycle", "cycles");
  EXPECT_EQ(db.annotations(a, "cycle").size(), 0u);
  EXPECT_EQ(db.annotations(a, "strike").size(), 1u);
  db.remove_annotations(a, "");
  EXPECT_EQ(db.annotations(a).size(), 0u);
  EXPECT_EQ(db.annotations(b).size(), 1u);
}

TEST_F(DbTest, RemoveCascades) {
  Database db = Database::create(file);
  int64_t a = db.add_trial(make_motion("a", 20), "");
  int64_t b = db.add_trial(make_motion("b", 30), "");
  db.add_annotations({{0, a, 1, 2, "cycle", "lf"}, {0, b, 1, 2, "cycle", "lf"}});
  db.remove_trial(a);
  EXPECT_FALSE(db.find_trial("a").has_value());
  EXPECT_EQ(db.all_annotations().size(), 1u);
  EXPECT_EQ(db.total_frames(), 30);
  EXPECT_THROW(db.load(a), qm::DatabaseError);
  EXPECT_THROW(db.remove_trial(a), qm::DatabaseError);
  // No orphaned rows in markers or trial_data.
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(file.c_str(), &h), SQLITE_OK);
  auto count = [&](const char* sql) {
    sqlite3_stmt* s = nullptr;
    sqlite3_prepare_v2(h, sql, -1, &s, nullptr);
    sqlite3_step(s);
    int64_t n = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return n;
  };
  EXPECT_EQ(count("SELECT COUNT(*) FROM markers"), 3);
  EXPECT_EQ(count("SELECT COUNT(*) FROM trial_data"), 1);
  sqlite3_close(h);
  // The name is free again.
  EXPECT_NO_THROW(db.add_trial(make_motion("a", 5), ""));
}

TEST_F(DbTest, UpdateTrialData) {
  Database db = Database::create(file);
  int64_t a = db.add_trial(make_motion("a", 20), "");
  qm::Motion m = make_motion("a", 35);
  for (float& v : m.xyz) v *= 2;
  db.update_trial_data(a, m);
  qm::Motion back = db.load(a);
  EXPECT_EQ(back.num_frames, 35);
  EXPECT_TRUE(bit_equal(back.xyz, m.xyz));
  EXPECT_THROW(db.update_trial_data(a, make_motion("a", 5, 4)), qm::InvalidArgument);
}

TEST_F(DbTest, MetaKeyValue) {
  Database db = Database::create(file);
  EXPECT_FALSE(db.meta("seed").has_value());
  db.set_meta("seed", "42");
  db.set_meta("seed", "43");
  EXPECT_EQ(db.meta("seed"), "43");
  EXPECT_THROW(db.set_meta("schema_version", "2"), qm::InvalidArgument);
  Database re = Database::open(file, true);
  EXPECT_EQ(re.meta("seed"), "43");
}

TEST_F(DbTest, TransactionCommitsTogether) {
  Database db = Database::create(file);
  {
    Database::Transaction tx(db);
    db.add_trial(make_motion("a", 10), "");
    db.add_trial(make_motion("b", 10), "");
    db.set_meta("k", "v");
    tx.commit();
  }
  Database re = Database::open(file);
  EXPECT_EQ(re.trials().size(), 2u);
  EXPECT_EQ(re.meta("k"), "v");
}

TEST_F(DbTest, TransactionRollsBackOnException) {
  Database db = Database::create(file);
  db.add_trial(make_motion("keep", 10), "");
  const auto size_before = std::filesystem::file_size(file);
  try {
    Database::Transaction tx(db);
    db.add_trial(make_motion("x", 1000, 14), "");
    db.add_annotations({{0, 1, 0, 3, "cycle", "lf"}});
    db.set_meta("k", "v");
    db.add_trial(make_motion("keep", 10), "");  // duplicate name throws
    tx.commit();
    FAIL() << "duplicate name did not throw";
  } catch (const qm::DatabaseError& e) {
    EXPECT_NE(std::string(e.what()).find("'keep' already exists"), std::string::npos);
  }
  EXPECT_EQ(db.trials().size(), 1u);
  EXPECT_TRUE(db.all_annotations().empty());
  EXPECT_FALSE(db.meta("k").has_value());
  EXPECT_FALSE(db.find_trial("x").has_value());
  // The database is usable afterwards and a new transaction can start.
  {
    Database::Transaction tx(db);
    db.add_trial(make_motion("y", 3), "");
  }  // no commit: rolled back
  EXPECT_FALSE(db.find_trial("y").has_value());
  db.add_trial(make_motion("z", 3), "");
  EXPECT_TRUE(db.find_trial("z").has_value());
  (void)size_before;
}

TEST_F(DbTest, NestedTransactionIsAnError) {
  Database db = Database::create(file);
  Database::Transaction tx(db);
  EXPECT_THROW(Database::Transaction inner(db), qm::DatabaseError);
  db.add_trial(make_motion("a", 3), "");
  tx.commit();
  EXPECT_THROW(tx.commit(), qm::DatabaseError);
  EXPECT_EQ(db.trials().size(), 1u);
}

TEST_F(DbTest, MovedDatabaseKeepsWorking) {
  Database db = Database::create(file);
  Database other = std::move(db);
  other.add_trial(make_motion("a", 3), "");
  EXPECT_EQ(other.trials().size(), 1u);
}
