// The multi-view index (the paper's section 4.3). Every valid database frame (at the index
// rate, 30 Hz by default) at every view of a grid (default azimuth 0-350 step 10 x elevation
// 0-90 step 10 = 360 views) is one entry; all entries live in one KnnIndex (10 dimensions).
// The entries are laid out as a FeatureDatabase (dim 10) whose "trials" are (database trial,
// view) pairs, trial-major: all views of one trial are contiguous, and each pseudo-trial keeps
// the database trial's id, name, subject, session and label. So the LNG,
// retrieval::excluded_rows and the Recognizer work on it unchanged: LNG paths stay inside one
// trial and one view (a camera does not jump), and excluding a trial removes all its views.
// Next to it: the full normalised 3D pose (all markers of the marker set) of every database
// frame, for the reconstruction prior.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/reconstruction/views.hpp"

namespace quadmotion {
class Database;
class Progress;
struct Motion;
}  // namespace quadmotion

namespace quadmotion::reconstruction {

struct MultiViewOptions {
  ViewGrid grid;
  double fps = 30.0;      // index rate (database trials are resampled); 0 = own rate
  std::string markerset;  // empty = each trial's own (all trials must share one marker set)
  index::IndexOptions index;
  bool IsValid(std::string* error) const;
};

// The full normalised 3D poses of a database: one row per valid frame (the same frames and
// row order as `points`), markers x 3 floats, mm, normalised like features::normalised_points
// (root at the origin, facing +X). Frames whose feature markers are missing are left out (as
// in the FeatureDatabase); other missing markers are NaN in the row.
struct PoseDatabase {
  MarkerSet markerset;
  std::vector<std::string> markers;    // marker names, row layout order
  std::vector<int> head_hoof_markers;  // indices into markers: head markers and the four hooves
  features::FeatureDatabase points;    // pos features (the five normalised points), mm
  std::vector<float> poses;            // rows x markers.size() x 3
  int num_markers() const { return static_cast<int>(markers.size()); }
  int pose_dim() const { return num_markers() * 3; }
  const float* pose(int64_t row) const { return poses.data() + row * pose_dim(); }
};

// Normalised full pose of every frame of one motion (frames x markers x 3; NaN rows where the
// feature markers are missing), markers in `set` order.
std::vector<float> normalised_pose(const Motion& motion, const MarkerSet& set);

// What reconstruction needs of a multi-view index besides its kNN searches: the database
// frames' poses (PoseDatabase: full 3D poses, five points, row -> trial and frame), the view
// grid and the index rate, without the entries. It holds no per-entry data: entry rows follow
// the index's layout (trial-major; per trial every view of the grid in order; per view the
// trial's pose rows in order), so entry -> (pose row, view) is a binary search over the
// trials and entry(row) is project_f2d10 of the pose row's five points at the row's view (the
// value the index holds, bit for bit). Per database frame: pose_dim x 4 B (84 for horse-vhdc,
// 168 for horse14), 60 B of five points and 8 B of row maps (docs/python.md). This is the
// part a client keeps when the entries are sharded over other processes (quadmotion.dask).
class MultiViewPrior {
 public:
  MultiViewPrior() = default;
  // Throws InvalidArgument on invalid options; asserts that the trials' rows are contiguous.
  MultiViewPrior(PoseDatabase poses, MultiViewOptions options);
  // The prior of MultiViewIndex::build(db or motions, ...) with the same arguments (same pose
  // rows and entry rows), at a fraction of its memory and time: no entries, no kd-tree.
  static MultiViewPrior build(const Database& db, const MultiViewOptions& options,
                              Progress* progress = nullptr);
  static MultiViewPrior build(std::span<const Motion> motions, const MarkerSet& markerset,
                              const MultiViewOptions& options, Progress* progress = nullptr);

  const MultiViewOptions& options() const { return options_; }
  const ViewGrid& grid() const { return options_.grid; }
  const PoseDatabase& poses() const { return poses_; }
  int64_t size() const { return poses_.points.rows() * options_.grid.size(); }  // entries
  int64_t pose_row(int64_t entry) const;
  int view_of(int64_t entry) const;
  std::array<float, kDim2D> entry(int64_t row) const;
  // Bytes of the poses, the five points and their row maps.
  size_t memory_bytes() const;
  // The entries' row map as MultiViewIndex::entries() has it (pseudo-trials and a trial and
  // frame per entry: 8 B per entry), for the LNG of recognition from 2D.
  features::RowMap entry_map() const;

 private:
  size_t trial_of(int64_t entry) const;  // index into poses().points.trials
  MultiViewOptions options_;
  PoseDatabase poses_;
};

// Where the reconstructor takes its neighbours from: the in-process index (IndexNeighbours)
// or anything answering the same kNN over the same entries, e.g. an index sharded over other
// processes (quadmotion.dask). Rows are global entry rows (those of MultiViewIndex::build over
// the whole database and grid); the reconstructor maps them through its MultiViewPrior.
class NeighbourSource {
 public:
  virtual ~NeighbourSource() = default;
  // For each of `n` queries (n x kDim2D floats, row-major) its k nearest entries (fewer when
  // fewer remain), sorted by (distance, row) as index::KnnIndex gives them; rows in `excluded`
  // are never returned. Answer i belongs to query i.
  virtual std::vector<std::vector<index::Neighbour>> knn_batch(const float* queries, int64_t n, int k,
                                                               const index::RowRanges* excluded) const = 0;
};

// A KnnIndex (MultiViewIndex::index()) as a NeighbourSource: one query is KnnIndex::knn,
// several are KnnIndex::knn_batch (the same answers, on the machine's cores).
class IndexNeighbours final : public NeighbourSource {
 public:
  explicit IndexNeighbours(const index::KnnIndex& index) : index_(&index) {}
  std::vector<std::vector<index::Neighbour>> knn_batch(const float* queries, int64_t n, int k,
                                                       const index::RowRanges* excluded) const override;

 private:
  const index::KnnIndex* index_;
};

class MultiViewIndex {
 public:
  MultiViewIndex();
  MultiViewIndex(MultiViewIndex&&) noexcept;
  MultiViewIndex& operator=(MultiViewIndex&&) noexcept;
  ~MultiViewIndex();

  // Every trial of `db` (or the in-memory motions, trial ids 1..n). Throws InvalidArgument
  // on invalid options, trials with different marker sets or a database without frames.
  static MultiViewIndex build(const Database& db, const MultiViewOptions& options,
                              Progress* progress = nullptr);
  static MultiViewIndex build(std::span<const Motion> motions, const MarkerSet& markerset,
                              const MultiViewOptions& options, Progress* progress = nullptr);

  const MultiViewOptions& options() const { return prior_.options(); }
  const ViewGrid& grid() const { return prior_.grid(); }
  const PoseDatabase& poses() const { return prior_.poses(); }
  // The poses, grid and rate without the entries (what a Reconstructor over another
  // NeighbourSource needs).
  const MultiViewPrior& prior() const { return prior_; }
  // The entries (dim 10, one pseudo-trial per (trial, view)) and the kd-tree over them.
  // entries() is the row map (trials and per-row maps; no values): the index keeps the only
  // copy of the values, read one entry back with entry(row). This keeps the index within 2x
  // the raw features.
  const features::RowMap& entries() const { return entries_; }
  std::array<float, kDim2D> entry(int64_t row) const;
  const index::KnnIndex& index() const { return index_; }
  int64_t size() const { return entries_.rows(); }
  // Pose row (into poses()) and view index (into grid()) of an entry.
  int64_t pose_row(int64_t entry) const;
  int view_of(int64_t entry) const;
  // Bytes of the entries, the per-entry maps and the index (what the 3D data does not count).
  size_t memory_bytes() const;
  double build_seconds() const { return build_seconds_; }

 private:
  // The entries of every pose in every view of the grid, and their index (both builds end here).
  void build_entries_and_index(const MultiViewOptions& options);
  MultiViewPrior prior_;
  features::RowMap entries_;
  std::vector<int32_t> entry_view_;        // per pseudo-trial: view index
  std::vector<int32_t> entry_pose_trial_;  // per pseudo-trial: index into poses_.points.trials
  index::KnnIndex index_;
  double build_seconds_ = 0;
};

}  // namespace quadmotion::reconstruction

namespace quadmotion::reconstruction {

// The multi-view index with compact entries, for databases whose float32 entries do not fit
// in memory (1M frames x 360 views: 360 M entries, 20.6 GB as MultiViewIndex, 9.1 GB here;
// docs/multiview.md, "Compact entries"). The entries are the same rows as MultiViewIndex's
// (same order: MultiViewPrior's layout) but held as 16-bit codes in an
// index::QuantisedKnnIndex; the candidates that can still make the k nearest are projected
// again from the 3D poses (MultiViewPrior::entry, the index's value bit for bit) and ranked
// exactly, so every kNN answer equals MultiViewIndex::index().knn's, rows and distances,
// ties included. No per-entry row map is kept (2D recognition's LNG takes
// prior().entry_map(), 8 B per entry, when it runs). Used through the MultiViewPrior and
// NeighbourSource overloads: reconstruct(prior(), *this, ...), recognize_2d(prior(),
// prior().entry_map(), *this, ...).
class CompactMultiViewIndex final : public NeighbourSource {
 public:
  CompactMultiViewIndex();
  CompactMultiViewIndex(CompactMultiViewIndex&&) noexcept;
  CompactMultiViewIndex& operator=(CompactMultiViewIndex&&) noexcept;
  ~CompactMultiViewIndex() override;

  // As MultiViewIndex::build (options.index.leaf_size is the tree's leaf size; the method is
  // always the quantised kd-tree). Throws InvalidArgument as it does.
  static CompactMultiViewIndex build(const Database& db, const MultiViewOptions& options,
                                     Progress* progress = nullptr);
  static CompactMultiViewIndex build(std::span<const Motion> motions, const MarkerSet& markerset,
                                     const MultiViewOptions& options, Progress* progress = nullptr);

  const MultiViewPrior& prior() const { return *prior_; }
  const index::QuantisedKnnIndex& index() const { return index_; }
  int64_t size() const { return index_.rows(); }
  // Bytes of the codes, the tree and its row map (what the 3D poses do not count).
  size_t memory_bytes() const { return index_.memory_bytes(); }
  double build_seconds() const { return build_seconds_; }
  std::vector<std::vector<index::Neighbour>> knn_batch(const float* queries, int64_t n, int k,
                                                       const index::RowRanges* excluded) const override;

 private:
  class Rows;  // the prior's entries as an index::RowSource
  void index_entries(const MultiViewOptions& options);
  std::unique_ptr<MultiViewPrior> prior_;  // heap-held: the index reads it by address
  std::unique_ptr<Rows> rows_;
  index::QuantisedKnnIndex index_;
  double build_seconds_ = 0;
};

}  // namespace quadmotion::reconstruction
