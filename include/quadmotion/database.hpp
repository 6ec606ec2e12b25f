// The motion database: one SQLite file holding trials (metadata and marker names),
// their motion data as float32 blobs and annotations (cycles, contacts, events, class
// segments). Every write that changes several rows runs in one transaction, so an
// interrupted or failed import leaves the file as it was. The schema has a version row;
// opening a file with another version is an error.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "quadmotion/motion.hpp"

namespace quadmotion {

struct TrialInfo {
  int64_t id = 0;
  std::string name, subject, session, label, take;
  double fps = 0;
  int64_t frames = 0;
  std::string markerset;  // name of the marker set (built-in name or the set's JSON name)
  std::string source;
  std::string imported_at;  // ISO 8601 UTC
  std::vector<std::string> markers;
};

// An annotation covers frames [first, last] (inclusive) of one trial. Kinds used by the
// library: "cycle" (label = hoof, e.g. "lf"), "contact" (label = hoof), "strike" (first ==
// last, label = hoof), "class" (label = gait), "swap-fix" (label = "A<->B").
struct Annotation {
  int64_t id = 0;
  int64_t trial = 0;
  int64_t first = 0, last = 0;
  std::string kind, label;
  std::string source = "user";  // "user", "synth", "cycles", "import", ...
};

class Database {
 public:
  // Creates a new database file; throws DatabaseError if it exists and !overwrite.
  static Database create(const std::filesystem::path& path, bool overwrite = false);
  // Opens an existing database; throws DatabaseError if missing or not a quadmotion database.
  static Database open(const std::filesystem::path& path, bool read_only = false);

  Database(Database&&) noexcept;
  Database& operator=(Database&&) noexcept;
  ~Database();

  const std::filesystem::path& path() const;

  // One transaction: everything between begin() and commit() lands together or not at all;
  // a Transaction destroyed without commit() rolls back. Nested begin() is an error.
  class Transaction {
   public:
    explicit Transaction(Database& db);
    Transaction(const Transaction&) = delete;
    ~Transaction();
    void commit();

   private:
    Database* db_;
    bool done_ = false;
  };

  // Adds a trial (inside a transaction if one is open, else in its own) and returns its id.
  // Names must be unique; an empty name takes meta.name.
  int64_t add_trial(const Motion& motion, const std::string& markerset);
  // Replaces the motion data of an existing trial (same markers).
  void update_trial_data(int64_t id, const Motion& motion);
  void remove_trial(int64_t id);

  std::vector<TrialInfo> trials() const;
  TrialInfo trial(int64_t id) const;
  // Looks a trial up by numeric id or by name; nullopt if absent.
  std::optional<TrialInfo> find_trial(const std::string& id_or_name) const;
  Motion load(int64_t id) const;
  int64_t total_frames() const;

  void add_annotations(const std::vector<Annotation>& annotations);
  std::vector<Annotation> annotations(int64_t trial, const std::string& kind = "") const;
  // Every annotation of a kind across the database.
  std::vector<Annotation> all_annotations(const std::string& kind = "") const;
  void remove_annotations(int64_t trial, const std::string& kind, const std::string& source = "");

  // Free key/value metadata of the database (e.g. the synth seed).
  void set_meta(const std::string& key, const std::string& value);
  std::optional<std::string> meta(const std::string& key) const;

  static constexpr int kSchemaVersion = 1;

 private:
  Database();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace quadmotion
