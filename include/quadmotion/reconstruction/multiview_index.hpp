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

  const MultiViewOptions& options() const { return options_; }
  const ViewGrid& grid() const { return options_.grid; }
  const PoseDatabase& poses() const { return poses_; }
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
  MultiViewOptions options_;
  PoseDatabase poses_;
  features::RowMap entries_;
  std::vector<int32_t> entry_view_;        // per pseudo-trial: view index
  std::vector<int32_t> entry_pose_trial_;  // per pseudo-trial: index into poses_.points.trials
  index::KnnIndex index_;
  double build_seconds_ = 0;
};

}  // namespace quadmotion::reconstruction
