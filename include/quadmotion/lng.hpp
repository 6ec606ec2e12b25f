// Pose search and motion search with the lazy neighbourhood graph (LNG; the paper's
// section 4.2 after Krueger et al. 2010, as DESIGN.md specifies it).
//
// For a query of M feature frames q_1..q_M the k nearest database rows N_i of every query
// frame are the graph's nodes (i, n), n in N_i sorted by row. An edge (i-1, m) -> (i, n)
// exists when rows m and n belong to the same trial and 1 <= frame(n) - frame(m) <= s_max
// (frame(n) == frame(m) too when allow_zero_step is set); edges are never stored: the
// predecessors of (i, n) are found by a binary search of N_{i-1} for rows in
// [n - s_max, n - 1] (n included with zero steps). Rows of a trial are contiguous and in
// frame order, so when no frame of the trial was skipped this is exactly the row
// difference; a skipped frame only makes a gap wider, never an edge across trials.
//
// Dynamic programme: best(i, n) = d(q_i, n) + best(i-1, m*) where m* is the predecessor
// whose path is the longest and, among equally long ones, has the smallest total (then the
// smallest row). A node without a predecessor starts a path of length 1. Each node keeps
// its path's total, length and start row; cost = total / length (feature units). Taking
// the longest predecessor first is the project's reading of "min over predecessors": among
// paths of equal length the minimum total is the minimum average, and a full-length path
// (the only kind that can become a match, or vote in recognition) is never displaced by a
// shorter path that merely sums fewer distances. With a window w the graph keeps only the
// last w kNN sets and path lengths are at most w.
//
// A motion match is a path that ends in the last query frame and covers min_length query
// frames (default: all M); its database segment is [start frame, end frame] of one trial.
// Matches are returned by cost, one per database stretch: a path whose segment overlaps a
// cheaper match of the same trial, or lies at most merge_gap database frames before or after
// it, is a near-duplicate of that match and is merged into it (counted in its `merged`).
// Cost per query: M kNN searches plus O(M k log k).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"

namespace quadmotion::retrieval {

// Which database rows a query must not find.
enum class Exclude { kNone, kSameTrial, kSameSession, kSameSubject };
std::string exclude_name(Exclude e);             // "none", "same-trial", "same-session", "same-subject"
Exclude parse_exclude(const std::string& name);  // throws InvalidArgument

// Where a query comes from, for exclusions: a database trial (trial id >= 0), or an outside
// file (trial = -1; session/subject from its metadata, may be empty = matches nothing).
struct QueryIdentity {
  int64_t trial = -1;
  std::string session, subject;
};
// The rows of `db` that `exclude` removes for a query from `who` (sorted ranges).
index::RowRanges excluded_rows(const features::RowMap& db, Exclude exclude, const QueryIdentity& who);
// The identity of trials[trial_index] of `db`.
QueryIdentity identity_of(const features::RowMap& db, int trial_index);

// ---- pose search ----
struct PoseMatch {
  int64_t trial = 0;    // database trial id
  int trial_index = 0;  // index into FeatureDatabase::trials
  int64_t frame = 0;    // the trial's own frame number in the database
  int64_t row = 0;      // FeatureDatabase row
  float distance = 0;   // Euclidean, feature units
};
// The k nearest database frames of one feature vector (db.dim() floats), by (distance, row).
std::vector<PoseMatch> search_pose(const features::RowMap& db, const index::KnnIndex& index,
                                   const float* feature, int k, const index::RowRanges* excluded = nullptr);

// ---- the incremental graph (offline search and online recognition share it) ----
struct LngGraphOptions {
  int s_max = 3;                 // largest database step per query frame
  bool allow_zero_step = false;  // also n == m (database slower than the query)
  int window = 0;                // keep the last `window` kNN sets; 0 = keep all
  // Gap tolerance: a path may skip up to `max_gap` consecutive query frames whose kNN sets
  // lack its continuation (edge (i-1-g, m) -> (i, n) with (g+1) min_step <= frame(n) -
  // frame(m) <= (g+1) s_max). A skipped frame counts in the path's length and adds that
  // frame's largest kNN distance to its total (the missing node was at least that far), so
  // a path without a gap is preferred at equal length. 0 = the paper's graph.
  int max_gap = 0;
  bool IsValid(std::string* error) const;
};

// The best path ending at one node of the newest layer.
struct LngPath {
  int64_t row = 0;        // database row of the end pose (a member of the newest kNN set)
  float distance = 0;     // d(q_newest, row)
  double total = 0;       // sum of the node distances along the path
  int length = 1;         // number of query frames (layers) the path covers
  int64_t start_row = 0;  // database row of the path's first node
  double cost() const { return total / length; }
};

class LngGraph {
 public:
  // `db` gives the row -> (trial, frame) mapping; it must outlive the graph.
  LngGraph(const features::RowMap& db, const LngGraphOptions& options);

  // Adds the kNN set of the next query frame (any order; rows of `db`). Cost: O(k log k)
  // while fewer than `window` sets have been pushed (or with window 0), then O(w k log k)
  // per push, since dropping the oldest set changes every path.
  void push(std::span<const index::Neighbour> knn);
  void reset();

  int64_t frames_pushed() const { return pushed_; }
  // Layers held now: min(frames_pushed, window) (frames_pushed with window 0).
  int layers() const { return static_cast<int>(layers_.size()); }
  // One path per node of the newest kNN set, sorted by end row. Empty before the first push.
  std::span<const LngPath> paths() const;
  // Paths of the newest layer whose length is at least `min_length`.
  int64_t count_paths(int min_length) const;
  const LngGraphOptions& options() const { return options_; }
  // The database's row -> (trial, frame) mapping the graph was built over.
  const features::RowMap& db() const { return *db_; }

 private:
  struct Layer {
    std::vector<index::Neighbour> nodes;  // sorted by row
    std::vector<LngPath> paths;           // same order as nodes
    float farthest = 0;                   // largest distance in the kNN set (a skipped node's cost)
  };
  // Fills layers_[i].paths from its nodes and the paths of the layers before it.
  void extend(size_t i);
  const features::RowMap* db_;
  LngGraphOptions options_;
  std::vector<Layer> layers_;  // oldest first
  int64_t pushed_ = 0;
};

// ---- motion search ----
struct LngOptions {
  int k = 256;  // neighbours per query frame
  // The graph the search runs on (s_max, allow_zero_step, max_gap). window must stay 0: a
  // match covers the whole query (or min_length frames), so every kNN set is kept.
  LngGraphOptions graph;
  int top = 20;  // matches returned; 0 = every non-overlapping match
  Exclude exclude = Exclude::kNone;
  int min_length = 0;  // query frames a match must cover; 0 = the whole query
  // Near-adjacent matches of one trial merge into the cheaper: segments at most merge_gap
  // database frames apart (at the search rate) are one stretch; -1 = overlapping ones only
  // (the paper's suppression). The default is the default s_max: two segments less than one
  // LNG step apart are closer than the graph can tell apart.
  int merge_gap = 3;
  bool IsValid(std::string* error) const;
};

struct MotionMatch {
  int64_t trial = 0;                    // database trial id
  int trial_index = 0;                  // index into FeatureDatabase::trials
  int64_t start = 0, end = 0;           // the trial's own frame numbers in the database, inclusive
  int64_t first_row = 0, last_row = 0;  // FeatureDatabase rows of the path's ends
  int length = 0;                       // query frames covered
  double cost = 0;                      // total distance / length, feature units
  // Full paths merged into this match: their segments overlap it or lie at most
  // LngOptions::merge_gap frames from it in the same trial (near-duplicates).
  int64_t merged = 0;
  int64_t merged_adjacent = 0;  // of those, the ones that do not overlap it (near-adjacent)
};

struct MotionSearchResult {
  std::vector<MotionMatch> matches;  // by cost, then trial, then start
  int64_t query_frames = 0;
  int64_t full_paths = 0;  // paths of the required length before merging
  int64_t merged = 0;      // sum of the returned matches' `merged`
  double knn_seconds = 0, graph_seconds = 0;
};

// Motion search for every frame of `query` (all frames must be valid: InvalidArgument
// naming the first invalid frame otherwise). `query` must have db.dim() columns.
MotionSearchResult search_motion(const features::FeatureDatabase& db, const index::KnnIndex& index,
                                 const features::FeatureMatrix& query, const LngOptions& options,
                                 const QueryIdentity& who = {});
// Same over precomputed kNN sets (one per query frame): the matches of search_motion
// without the kNN searches (evaluation reuses the sets while it grows k).
MotionSearchResult search_motion(const features::RowMap& db,
                                 std::span<const std::vector<index::Neighbour>> knn_sets,
                                 const LngOptions& options);

}  // namespace quadmotion::retrieval
