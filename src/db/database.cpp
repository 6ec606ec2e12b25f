// The motion database on SQLite (see include/quadmotion/database.hpp and docs/database.md).
//
// Layout: meta(key, value), trials(...), markers(trial, idx, name), trial_data(trial, xyz)
// and annotations(...), foreign keys with ON DELETE CASCADE. Motion data is one float32
// little-endian blob per trial (frames x markers x 3), written straight from the Motion's
// buffer with sqlite3_blob_write (no copy on our side) and read back with sqlite3_blob_read
// straight into the new Motion's buffer.
//
// Atomicity and speed: the file uses a rollback journal (journal_mode=DELETE). SQLite does
// not journal pages that lie beyond the file's size at the start of a transaction, so an
// import that appends trials writes its data once (no WAL copy, no checkpoint), and a crash
// or a failed import leaves the file as it was. Large pages (64 KiB) keep the overflow
// chains of big blobs short. synchronous=NORMAL still syncs the journal before the database
// is touched, which is what atomicity needs; FULL only adds a sync of the directory entry.
#include "quadmotion/database.hpp"

#include <sqlite3.h>

#include <bit>
#include <chrono>
#include <cstring>
#include <ctime>
#include <unordered_map>

#include "quadmotion/error.hpp"

namespace quadmotion {

namespace {

constexpr int kPageSize = 65536;
constexpr int kCacheKiB = 64 * 1024;  // page cache per connection: 64 MiB
// 'QMDB' in PRAGMA application_id marks the file as ours (and lets `file` tools tell).
constexpr int kApplicationId = 0x514D4442;

const char* const kSchema = R"sql(
CREATE TABLE meta(key TEXT PRIMARY KEY NOT NULL, value TEXT NOT NULL);
CREATE TABLE trials(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  subject TEXT NOT NULL DEFAULT '',
  session TEXT NOT NULL DEFAULT '',
  label TEXT NOT NULL DEFAULT '',
  take TEXT NOT NULL DEFAULT '',
  fps REAL NOT NULL,
  frames INTEGER NOT NULL,
  markerset TEXT NOT NULL DEFAULT '',
  source TEXT NOT NULL DEFAULT '',
  imported_at TEXT NOT NULL DEFAULT '');
CREATE TABLE markers(
  trial INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
  idx INTEGER NOT NULL,
  name TEXT NOT NULL,
  PRIMARY KEY(trial, idx)) WITHOUT ROWID;
CREATE TABLE trial_data(
  trial INTEGER PRIMARY KEY REFERENCES trials(id) ON DELETE CASCADE,
  xyz BLOB NOT NULL);
CREATE TABLE annotations(
  id INTEGER PRIMARY KEY,
  trial INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
  first INTEGER NOT NULL,
  last INTEGER NOT NULL,
  kind TEXT NOT NULL,
  label TEXT NOT NULL DEFAULT '',
  source TEXT NOT NULL DEFAULT 'user');
CREATE INDEX annotations_trial_kind ON annotations(trial, kind);
)sql";

const char* const kTrialColumns =
    "id, name, subject, session, label, take, fps, frames, markerset, source, imported_at";

std::string now_iso8601() {
  std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string column_text(sqlite3_stmt* s, int i) {
  const unsigned char* p = sqlite3_column_text(s, i);
  return p ? std::string(reinterpret_cast<const char*>(p), static_cast<size_t>(sqlite3_column_bytes(s, i)))
           : std::string();
}

bool all_digits(const std::string& s) {
  if (s.empty() || s.size() > 18) return false;
  for (char c : s)
    if (c < '0' || c > '9') return false;
  return true;
}

// Resets a cached statement when the scope that used it ends, whatever happens.
class StmtUse {
 public:
  explicit StmtUse(sqlite3_stmt* s) : s_(s) {}
  ~StmtUse() {
    sqlite3_reset(s_);
    sqlite3_clear_bindings(s_);
  }
  StmtUse(const StmtUse&) = delete;
  sqlite3_stmt* get() const { return s_; }

 private:
  sqlite3_stmt* s_;
};

}  // namespace

struct Database::Impl {
  sqlite3* db = nullptr;
  std::filesystem::path path;
  bool read_only = false;
  bool in_transaction = false;
  std::unordered_map<std::string, sqlite3_stmt*> statements;

  ~Impl() {
    for (auto& [sql, s] : statements) sqlite3_finalize(s);
    if (db) sqlite3_close_v2(db);
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw DatabaseError(path.string() + ": " + what + ": " + (db ? sqlite3_errmsg(db) : "no connection"));
  }

  void exec(const char* sql) {
    char* msg = nullptr;
    if (sqlite3_exec(db, sql, nullptr, nullptr, &msg) != SQLITE_OK) {
      std::string m = msg ? msg : "unknown error";
      sqlite3_free(msg);
      throw DatabaseError(path.string() + ": " + m + " (in: " + std::string(sql).substr(0, 60) + ")");
    }
  }

  // Prepared statements are compiled once per connection and reused.
  sqlite3_stmt* stmt(const std::string& sql) {
    auto it = statements.find(sql);
    if (it != statements.end()) return it->second;
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v3(db, sql.c_str(), -1, SQLITE_PREPARE_PERSISTENT, &s, nullptr) != SQLITE_OK)
      fail("preparing statement");
    statements.emplace(sql, s);
    return s;
  }

  void bind_text(sqlite3_stmt* s, int i, const std::string& v) {
    if (sqlite3_bind_text(s, i, v.data(), static_cast<int>(v.size()), SQLITE_STATIC) != SQLITE_OK)
      fail("binding text");
  }
  void bind_int(sqlite3_stmt* s, int i, int64_t v) {
    if (sqlite3_bind_int64(s, i, v) != SQLITE_OK) fail("binding integer");
  }
  void bind_double(sqlite3_stmt* s, int i, double v) {
    if (sqlite3_bind_double(s, i, v) != SQLITE_OK) fail("binding number");
  }
  void step_done(sqlite3_stmt* s, const std::string& what) {
    if (sqlite3_step(s) != SQLITE_DONE) fail(what);
  }

  void require_writable() const {
    if (read_only) throw DatabaseError(path.string() + ": database was opened read-only");
  }

  // Runs f inside the open transaction, or inside its own when none is open.
  template <class F>
  auto atomically(F&& f) {
    if (in_transaction) return f();
    exec("BEGIN IMMEDIATE");
    in_transaction = true;
    try {
      if constexpr (std::is_void_v<decltype(f())>) {
        f();
        exec("COMMIT");
        in_transaction = false;
      } else {
        auto r = f();
        exec("COMMIT");
        in_transaction = false;
        return r;
      }
    } catch (...) {
      sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
      in_transaction = false;
      throw;
    }
  }

  // Motion data goes in two steps: the row is written with a zero-filled blob of the right
  // size, then sqlite3_blob_write copies the Motion's buffer straight into the pages. That
  // skips building a record the size of the blob (measured: half the CPU time of binding
  // a 168 MB blob with sqlite3_bind_blob).
  void bind_blob_space(sqlite3_stmt* s, int i, const Motion& m) {
    const size_t bytes = m.xyz.size() * sizeof(float);
    const int limit = sqlite3_limit(db, SQLITE_LIMIT_LENGTH, -1);
    if (bytes > static_cast<size_t>(limit))
      throw DatabaseError(path.string() + ": trial '" + m.meta.name + "' holds " + std::to_string(bytes) +
                          " bytes of motion data, more than SQLite's blob limit of " + std::to_string(limit) +
                          " bytes; split the trial");
    if (sqlite3_bind_zeroblob64(s, i, bytes) != SQLITE_OK) fail("binding motion data");
  }

  void fill_blob(int64_t trial, const Motion& m) {
    const size_t bytes = m.xyz.size() * sizeof(float);
    if (bytes == 0) return;
    sqlite3_blob* blob = nullptr;
    if (sqlite3_blob_open(db, "main", "trial_data", "xyz", trial, 1, &blob) != SQLITE_OK)
      fail("opening motion data of trial " + std::to_string(trial) + " for writing");
    int rc;
    if constexpr (std::endian::native == std::endian::little) {
      rc = sqlite3_blob_write(blob, m.xyz.data(), static_cast<int>(bytes), 0);
    } else {
      std::vector<uint32_t> swapped(m.xyz.size());
      std::memcpy(swapped.data(), m.xyz.data(), bytes);
      for (auto& w : swapped) w = __builtin_bswap32(w);
      rc = sqlite3_blob_write(blob, swapped.data(), static_cast<int>(bytes), 0);
    }
    sqlite3_blob_close(blob);
    if (rc != SQLITE_OK) fail("writing motion data of trial " + std::to_string(trial));
  }

  TrialInfo read_trial_row(sqlite3_stmt* s) {
    TrialInfo t;
    t.id = sqlite3_column_int64(s, 0);
    t.name = column_text(s, 1);
    t.subject = column_text(s, 2);
    t.session = column_text(s, 3);
    t.label = column_text(s, 4);
    t.take = column_text(s, 5);
    t.fps = sqlite3_column_double(s, 6);
    t.frames = sqlite3_column_int64(s, 7);
    t.markerset = column_text(s, 8);
    t.source = column_text(s, 9);
    t.imported_at = column_text(s, 10);
    return t;
  }

  std::vector<std::string> marker_names(int64_t id) {
    StmtUse u(stmt("SELECT name FROM markers WHERE trial = ? ORDER BY idx"));
    bind_int(u.get(), 1, id);
    std::vector<std::string> names;
    int rc;
    while ((rc = sqlite3_step(u.get())) == SQLITE_ROW) names.push_back(column_text(u.get(), 0));
    if (rc != SQLITE_DONE) fail("reading marker names");
    return names;
  }

  std::optional<TrialInfo> trial_by(const char* where, const std::string* text, int64_t id) {
    StmtUse u(stmt(std::string("SELECT ") + kTrialColumns + " FROM trials WHERE " + where));
    if (text)
      bind_text(u.get(), 1, *text);
    else
      bind_int(u.get(), 1, id);
    int rc = sqlite3_step(u.get());
    if (rc == SQLITE_DONE) return std::nullopt;
    if (rc != SQLITE_ROW) fail("reading trial");
    TrialInfo t = read_trial_row(u.get());
    t.markers = marker_names(t.id);
    return t;
  }

  std::vector<Annotation> read_annotations(sqlite3_stmt* s) {
    std::vector<Annotation> out;
    int rc;
    while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
      Annotation a;
      a.id = sqlite3_column_int64(s, 0);
      a.trial = sqlite3_column_int64(s, 1);
      a.first = sqlite3_column_int64(s, 2);
      a.last = sqlite3_column_int64(s, 3);
      a.kind = column_text(s, 4);
      a.label = column_text(s, 5);
      a.source = column_text(s, 6);
      out.push_back(std::move(a));
    }
    if (rc != SQLITE_DONE) fail("reading annotations");
    return out;
  }

  void configure() {
    sqlite3_extended_result_codes(db, 1);
    sqlite3_busy_timeout(db, 5000);
    exec("PRAGMA foreign_keys = ON");
    exec(("PRAGMA cache_size = -" + std::to_string(kCacheKiB)).c_str());
    exec("PRAGMA temp_store = MEMORY");
    if (!read_only) {
      exec("PRAGMA journal_mode = DELETE");
      exec("PRAGMA synchronous = NORMAL");
    }
  }
};

Database::Database() : impl_(std::make_unique<Impl>()) {}
Database::Database(Database&&) noexcept = default;
Database& Database::operator=(Database&&) noexcept = default;
Database::~Database() = default;

Database Database::create(const std::filesystem::path& path, bool overwrite) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) {
    if (!overwrite)
      throw DatabaseError(path.string() + ": file exists (use --force / overwrite to replace it)");
    if (std::filesystem::is_directory(path, ec)) throw DatabaseError(path.string() + ": is a directory");
    std::filesystem::remove(path, ec);
    if (ec) throw DatabaseError(path.string() + ": cannot remove the existing file: " + ec.message());
    std::filesystem::remove(path.string() + "-journal", ec);
  }
  Database d;
  d.impl_->path = path;
  int rc = sqlite3_open_v2(path.c_str(), &d.impl_->db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  if (rc != SQLITE_OK) d.impl_->fail("cannot create database");
  // page_size only takes effect before the first table exists.
  d.impl_->exec(("PRAGMA page_size = " + std::to_string(kPageSize)).c_str());
  d.impl_->configure();
  d.impl_->exec(("PRAGMA application_id = " + std::to_string(kApplicationId)).c_str());
  try {
    d.impl_->atomically([&] {
      d.impl_->exec(kSchema);
      StmtUse u(
          d.impl_->stmt("INSERT INTO meta(key, value) VALUES ('schema_version', ?), ('created_at', ?)"));
      // Bound SQLITE_STATIC: the strings must outlive the step.
      const std::string version = std::to_string(kSchemaVersion), now = now_iso8601();
      d.impl_->bind_text(u.get(), 1, version);
      d.impl_->bind_text(u.get(), 2, now);
      d.impl_->step_done(u.get(), "writing schema version");
    });
  } catch (...) {
    d.impl_.reset();
    std::filesystem::remove(path, ec);
    throw;
  }
  return d;
}

Database Database::open(const std::filesystem::path& path, bool read_only) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw DatabaseError(path.string() + ": no such database file");
  if (std::filesystem::is_directory(path, ec))
    throw DatabaseError(path.string() + ": is a directory, not a database");
  if (std::filesystem::file_size(path, ec) == 0 && !ec)
    throw DatabaseError(path.string() + ": expected a quadmotion database (schema version " +
                        std::to_string(kSchemaVersion) + "), found an empty file");
  Database d;
  d.impl_->path = path;
  d.impl_->read_only = read_only;
  int flags = read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE;
  if (sqlite3_open_v2(path.c_str(), &d.impl_->db, flags, nullptr) != SQLITE_OK)
    d.impl_->fail("cannot open database");
  const std::string expected =
      "expected a quadmotion database (schema version " + std::to_string(kSchemaVersion) + ")";
  // A file that is not SQLite fails on the first read of the schema.
  sqlite3_stmt* s = nullptr;
  int rc =
      sqlite3_prepare_v2(d.impl_->db, "SELECT value FROM meta WHERE key = 'schema_version'", -1, &s, nullptr);
  if (rc != SQLITE_OK) {
    int code = sqlite3_errcode(d.impl_->db) & 0xff;
    std::string found = code == SQLITE_NOTADB ? "a file that is not an SQLite database"
                        : code == SQLITE_ERROR
                            ? "an SQLite database without quadmotion tables"
                            : std::string("an unreadable file (") + sqlite3_errmsg(d.impl_->db) + ")";
    throw DatabaseError(path.string() + ": " + expected + ", found " + found);
  }
  rc = sqlite3_step(s);
  std::string version = rc == SQLITE_ROW ? column_text(s, 0) : "";
  sqlite3_finalize(s);
  if (rc == SQLITE_DONE)
    throw DatabaseError(path.string() + ": " + expected + ", found no schema_version in its meta table");
  if (rc != SQLITE_ROW) d.impl_->fail("reading schema version");
  if (version != std::to_string(kSchemaVersion))
    throw DatabaseError(path.string() + ": expected schema version " + std::to_string(kSchemaVersion) +
                        ", found schema version " + version);
  d.impl_->configure();
  return d;
}

const std::filesystem::path& Database::path() const { return impl_->path; }

Database::Transaction::Transaction(Database& db) : db_(&db) {
  Impl& im = *db.impl_;
  if (im.in_transaction)
    throw DatabaseError(im.path.string() + ": a transaction is already open (nested begin)");
  im.require_writable();
  im.exec("BEGIN IMMEDIATE");
  im.in_transaction = true;
}

Database::Transaction::~Transaction() {
  if (done_ || !db_->impl_) return;
  sqlite3_exec(db_->impl_->db, "ROLLBACK", nullptr, nullptr, nullptr);
  db_->impl_->in_transaction = false;
}

void Database::Transaction::commit() {
  Impl& im = *db_->impl_;
  if (done_) throw DatabaseError(im.path.string() + ": transaction already committed");
  im.exec("COMMIT");
  im.in_transaction = false;
  done_ = true;
}

int64_t Database::add_trial(const Motion& motion, const std::string& markerset) {
  Impl& im = *impl_;
  im.require_writable();
  motion.validate();
  const std::string& name = motion.meta.name;
  if (name.empty()) throw InvalidArgument("add_trial: the motion has no name (meta.name is empty)");
  return im.atomically([&]() -> int64_t {
    int64_t id;
    {
      StmtUse u(
          im.stmt("INSERT INTO trials(name, subject, session, label, take, fps, frames, markerset, source, "
                  "imported_at) "
                  "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"));
      sqlite3_stmt* s = u.get();
      im.bind_text(s, 1, name);
      im.bind_text(s, 2, motion.meta.subject);
      im.bind_text(s, 3, motion.meta.session);
      im.bind_text(s, 4, motion.meta.label);
      im.bind_text(s, 5, motion.meta.take);
      im.bind_double(s, 6, motion.fps);
      im.bind_int(s, 7, motion.num_frames);
      im.bind_text(s, 8, markerset);
      im.bind_text(s, 9, motion.meta.source);
      const std::string now = now_iso8601();
      im.bind_text(s, 10, now);
      int rc = sqlite3_step(s);
      if (rc == SQLITE_CONSTRAINT_UNIQUE)
        throw DatabaseError(im.path.string() + ": a trial named '" + name + "' already exists");
      if (rc != SQLITE_DONE) im.fail("adding trial '" + name + "'");
      id = sqlite3_last_insert_rowid(im.db);
    }
    {
      StmtUse u(im.stmt("INSERT INTO markers(trial, idx, name) VALUES (?, ?, ?)"));
      for (size_t i = 0; i < motion.markers.size(); ++i) {
        im.bind_int(u.get(), 1, id);
        im.bind_int(u.get(), 2, static_cast<int64_t>(i));
        im.bind_text(u.get(), 3, motion.markers[i]);
        im.step_done(u.get(), "adding marker names");
        sqlite3_reset(u.get());
      }
    }
    {
      StmtUse u(im.stmt("INSERT INTO trial_data(trial, xyz) VALUES (?, ?)"));
      im.bind_int(u.get(), 1, id);
      im.bind_blob_space(u.get(), 2, motion);
      im.step_done(u.get(), "adding motion data of '" + name + "'");
    }
    im.fill_blob(id, motion);
    return id;
  });
}

void Database::update_trial_data(int64_t id, const Motion& motion) {
  Impl& im = *impl_;
  im.require_writable();
  motion.validate();
  TrialInfo t = trial(id);
  if (t.markers != motion.markers)
    throw InvalidArgument("update_trial_data: trial " + std::to_string(id) +
                          " has markers that differ from the motion's");
  if (!(motion.fps > 0)) throw InvalidArgument("update_trial_data: fps must be positive");
  im.atomically([&] {
    {
      StmtUse u(im.stmt("UPDATE trial_data SET xyz = ? WHERE trial = ?"));
      im.bind_blob_space(u.get(), 1, motion);
      im.bind_int(u.get(), 2, id);
      im.step_done(u.get(), "updating motion data");
    }
    im.fill_blob(id, motion);
    StmtUse u(im.stmt("UPDATE trials SET frames = ?, fps = ? WHERE id = ?"));
    im.bind_int(u.get(), 1, motion.num_frames);
    im.bind_double(u.get(), 2, motion.fps);
    im.bind_int(u.get(), 3, id);
    im.step_done(u.get(), "updating trial");
  });
}

void Database::remove_trial(int64_t id) {
  Impl& im = *impl_;
  im.require_writable();
  im.atomically([&] {
    StmtUse u(im.stmt("DELETE FROM trials WHERE id = ?"));
    im.bind_int(u.get(), 1, id);
    im.step_done(u.get(), "removing trial");
    if (sqlite3_changes(im.db) == 0)
      throw DatabaseError(im.path.string() + ": no trial with id " + std::to_string(id));
  });
}

std::vector<TrialInfo> Database::trials() const {
  Impl& im = *impl_;
  std::vector<TrialInfo> out;
  {
    StmtUse u(im.stmt(std::string("SELECT ") + kTrialColumns + " FROM trials ORDER BY id"));
    int rc;
    while ((rc = sqlite3_step(u.get())) == SQLITE_ROW) out.push_back(im.read_trial_row(u.get()));
    if (rc != SQLITE_DONE) im.fail("listing trials");
  }
  // One pass over the markers table instead of one query per trial.
  std::unordered_map<int64_t, size_t> pos;
  for (size_t i = 0; i < out.size(); ++i) pos[out[i].id] = i;
  StmtUse u(im.stmt("SELECT trial, name FROM markers ORDER BY trial, idx"));
  int rc;
  while ((rc = sqlite3_step(u.get())) == SQLITE_ROW) {
    auto it = pos.find(sqlite3_column_int64(u.get(), 0));
    if (it != pos.end()) out[it->second].markers.push_back(column_text(u.get(), 1));
  }
  if (rc != SQLITE_DONE) im.fail("listing markers");
  return out;
}

TrialInfo Database::trial(int64_t id) const {
  auto t = impl_->trial_by("id = ?", nullptr, id);
  if (!t) throw DatabaseError(impl_->path.string() + ": no trial with id " + std::to_string(id));
  return *t;
}

std::optional<TrialInfo> Database::find_trial(const std::string& id_or_name) const {
  if (all_digits(id_or_name)) {
    auto t = impl_->trial_by("id = ?", nullptr, std::stoll(id_or_name));
    if (t) return t;
  }
  return impl_->trial_by("name = ?", &id_or_name, 0);
}

Motion Database::load(int64_t id) const {
  Impl& im = *impl_;
  TrialInfo t = trial(id);
  Motion m;
  m.fps = t.fps;
  m.markers = std::move(t.markers);
  m.num_frames = t.frames;
  m.meta = MotionMeta{t.name, t.subject, t.session, t.label, t.take, t.source, ""};
  const size_t expected = static_cast<size_t>(t.frames) * m.markers.size() * 3;
  sqlite3_blob* blob = nullptr;
  if (sqlite3_blob_open(im.db, "main", "trial_data", "xyz", id, 0, &blob) != SQLITE_OK)
    im.fail("opening motion data of trial " + std::to_string(id));
  const int bytes = sqlite3_blob_bytes(blob);
  if (static_cast<size_t>(bytes) != expected * sizeof(float)) {
    sqlite3_blob_close(blob);
    throw DatabaseError(im.path.string() + ": trial " + std::to_string(id) + " motion data: expected " +
                        std::to_string(expected * sizeof(float)) +
                        " bytes (frames x markers x 3 x 4), found " + std::to_string(bytes));
  }
  m.xyz.resize(expected);
  int rc = bytes > 0 ? sqlite3_blob_read(blob, m.xyz.data(), bytes, 0) : SQLITE_OK;
  sqlite3_blob_close(blob);
  if (rc != SQLITE_OK) im.fail("reading motion data of trial " + std::to_string(id));
  if constexpr (std::endian::native != std::endian::little) {
    auto* w = reinterpret_cast<uint32_t*>(m.xyz.data());
    for (size_t i = 0; i < expected; ++i) w[i] = __builtin_bswap32(w[i]);
  }
  return m;
}

int64_t Database::total_frames() const {
  Impl& im = *impl_;
  StmtUse u(im.stmt("SELECT COALESCE(SUM(frames), 0) FROM trials"));
  if (sqlite3_step(u.get()) != SQLITE_ROW) im.fail("counting frames");
  return sqlite3_column_int64(u.get(), 0);
}

void Database::add_annotations(const std::vector<Annotation>& annotations) {
  Impl& im = *impl_;
  im.require_writable();
  if (annotations.empty()) return;
  im.atomically([&] {
    StmtUse u(im.stmt(
        "INSERT INTO annotations(trial, first, last, kind, label, source) VALUES (?, ?, ?, ?, ?, ?)"));
    for (const auto& a : annotations) {
      if (a.kind.empty())
        throw InvalidArgument("annotation of trial " + std::to_string(a.trial) + " has no kind");
      if (a.last < a.first)
        throw InvalidArgument("annotation of trial " + std::to_string(a.trial) + ": last frame " +
                              std::to_string(a.last) + " before first frame " + std::to_string(a.first));
      im.bind_int(u.get(), 1, a.trial);
      im.bind_int(u.get(), 2, a.first);
      im.bind_int(u.get(), 3, a.last);
      im.bind_text(u.get(), 4, a.kind);
      im.bind_text(u.get(), 5, a.label);
      im.bind_text(u.get(), 6, a.source);
      int rc = sqlite3_step(u.get());
      if (rc == SQLITE_CONSTRAINT_FOREIGNKEY)
        throw DatabaseError(im.path.string() + ": annotation for unknown trial " + std::to_string(a.trial));
      if (rc != SQLITE_DONE) im.fail("adding annotation");
      sqlite3_reset(u.get());
    }
  });
}

std::vector<Annotation> Database::annotations(int64_t trial, const std::string& kind) const {
  Impl& im = *impl_;
  const char* cols = "SELECT id, trial, first, last, kind, label, source FROM annotations ";
  if (kind.empty()) {
    StmtUse u(im.stmt(std::string(cols) + "WHERE trial = ? ORDER BY first, last, id"));
    im.bind_int(u.get(), 1, trial);
    return im.read_annotations(u.get());
  }
  StmtUse u(im.stmt(std::string(cols) + "WHERE trial = ? AND kind = ? ORDER BY first, last, id"));
  im.bind_int(u.get(), 1, trial);
  im.bind_text(u.get(), 2, kind);
  return im.read_annotations(u.get());
}

std::vector<Annotation> Database::all_annotations(const std::string& kind) const {
  Impl& im = *impl_;
  const char* cols = "SELECT id, trial, first, last, kind, label, source FROM annotations ";
  if (kind.empty()) {
    StmtUse u(im.stmt(std::string(cols) + "ORDER BY trial, first, last, id"));
    return im.read_annotations(u.get());
  }
  StmtUse u(im.stmt(std::string(cols) + "WHERE kind = ? ORDER BY trial, first, last, id"));
  im.bind_text(u.get(), 1, kind);
  return im.read_annotations(u.get());
}

void Database::remove_annotations(int64_t trial, const std::string& kind, const std::string& source) {
  Impl& im = *impl_;
  im.require_writable();
  // Empty kind / source match everything.
  StmtUse u(im.stmt(
      "DELETE FROM annotations WHERE trial = ? AND (?2 = '' OR kind = ?2) AND (?3 = '' OR source = ?3)"));
  im.bind_int(u.get(), 1, trial);
  im.bind_text(u.get(), 2, kind);
  im.bind_text(u.get(), 3, source);
  im.step_done(u.get(), "removing annotations");
}

void Database::set_meta(const std::string& key, const std::string& value) {
  Impl& im = *impl_;
  im.require_writable();
  if (key == "schema_version") throw InvalidArgument("set_meta: schema_version is managed by the database");
  StmtUse u(im.stmt(
      "INSERT INTO meta(key, value) VALUES (?, ?) ON CONFLICT(key) DO UPDATE SET value = excluded.value"));
  im.bind_text(u.get(), 1, key);
  im.bind_text(u.get(), 2, value);
  im.step_done(u.get(), "writing meta");
}

std::optional<std::string> Database::meta(const std::string& key) const {
  Impl& im = *impl_;
  StmtUse u(im.stmt("SELECT value FROM meta WHERE key = ?"));
  im.bind_text(u.get(), 1, key);
  int rc = sqlite3_step(u.get());
  if (rc == SQLITE_DONE) return std::nullopt;
  if (rc != SQLITE_ROW) im.fail("reading meta");
  return column_text(u.get(), 0);
}

}  // namespace quadmotion
