// The multi-view 2D index: F_2D10 of every database frame at every view of a grid in one
// KnnIndex, next to the frames' full normalised 3D poses (reconstruction.hpp).
//
// Layout (fixed by the header): the entries are a FeatureDatabase whose pseudo-trials are
// (database trial, view) pairs, trial-major, so entry rows of one trial (all its views) are
// contiguous. Within a pseudo-trial the rows are exactly the valid pose rows of its trial in
// frame order, so entry -> pose row is one subtraction and one addition (O(1)).
#include "quadmotion/reconstruction/multiview_index.hpp"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <optional>

#include "index_internal.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/parallel.hpp"
#include "quadmotion/prepare.hpp"
#include "quadmotion/progress.hpp"

namespace quadmotion::reconstruction {

namespace {

using Clock = std::chrono::steady_clock;

// Index of a marker set's marker in a motion: exact name, else after a "Subject:" prefix.
int find_marker(const Motion& motion, const std::string& name) {
  const int m = motion.marker_index(name);
  if (m >= 0) return m;
  for (int i = 0; i < motion.num_markers(); ++i) {
    const std::string& n = motion.markers[static_cast<size_t>(i)];
    const size_t colon = n.rfind(':');
    if (colon != std::string::npos && n.compare(colon + 1, std::string::npos, name) == 0) return i;
  }
  return -1;
}

void check(const MultiViewOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quadmotion: multi-view index: " + error);
}

// Accumulates the pose database one motion at a time (the same resampling and feature code
// as features::build_feature_database, so frame numbers agree with the rest of the project).
struct PoseBuilder {
  const MultiViewOptions& options;
  PoseDatabase db;
  bool started = false;

  void add(const Motion& raw, const MarkerSet& set, features::FeatureTrial info) {
    if (!started) {
      db.markerset = set;
      for (const auto& [name, role] : set.markers) db.markers.push_back(name);
      for (size_t m = 0; m < set.markers.size(); ++m) {
        const Role r = set.markers[m].second;
        if (r == Role::kHead || r == Role::kHoofLF || r == Role::kHoofRF || r == Role::kHoofLH ||
            r == Role::kHoofRH)
          db.head_hoof_markers.push_back(static_cast<int>(m));
      }
      db.points =
          features::FeatureDatabase(features::feature_layout(features::FeatureSet::kPos), options.fps);
      started = true;
    } else if (set.name != db.markerset.name || set.markers != db.markerset.markers) {
      throw InvalidArgument("quadmotion: multi-view index: trial '" + info.name + "' uses marker set '" +
                            set.name + "', the others '" + db.markerset.name +
                            "' (all trials must share one marker set; pass one with --markerset)");
    }
    std::optional<Motion> resampled;
    if (options.fps > 0.0 && std::abs(options.fps - raw.fps) > 1e-9) {
      prepare::ResampleOptions ro;
      ro.target_fps = options.fps;
      resampled = prepare::resample(raw, ro);
    }
    const Motion& motion = resampled ? *resampled : raw;
    const features::FeatureMatrix fm = features::compute_features(motion, set, features::FeatureSet::kPos);
    const std::vector<float> pose = normalised_pose(motion, set);
    const size_t pd = static_cast<size_t>(db.pose_dim());
    for (int64_t f = 0; f < fm.frames; ++f)
      if (fm.valid[static_cast<size_t>(f)])
        db.poses.insert(db.poses.end(), pose.begin() + static_cast<std::ptrdiff_t>(f * pd),
                        pose.begin() + static_cast<std::ptrdiff_t>((f + 1) * pd));
    db.points.add(fm, std::move(info), raw.num_frames, raw.fps);
  }
};

}  // namespace

bool MultiViewOptions::IsValid(std::string* error) const {
  if (!grid.IsValid(error)) return false;
  if (fps < 0.0 || !std::isfinite(fps)) {
    if (error) *error = "fps must be 0 (own rate) or > 0, found " + std::to_string(fps);
    return false;
  }
  return index.IsValid(error);
}

std::vector<float> normalised_pose(const Motion& motion, const MarkerSet& set) {
  const RoleIndices roles = resolve_roles(set, motion);
  const int nm = static_cast<int>(set.markers.size());
  std::vector<int> source(static_cast<size_t>(nm));
  for (int m = 0; m < nm; ++m)
    source[static_cast<size_t>(m)] = find_marker(motion, set.markers[static_cast<size_t>(m)].first);
  std::vector<float> out(static_cast<size_t>(motion.num_frames) * static_cast<size_t>(nm) * 3, kMissing);
  for (int64_t f = 0; f < motion.num_frames; ++f) {
    // The same validity and transform as features::normalised_points: root at the origin,
    // rotated about Z so that root -> heading points along -X.
    const float* root = motion.at(f, roles.root);
    const float* heading = motion.at(f, roles.heading);
    if (std::isnan(root[0]) || std::isnan(heading[0])) continue;
    bool ok = true;
    for (int m : roles.head) ok = ok && motion.present(f, m);
    for (int m : roles.hooves) ok = ok && motion.present(f, m);
    if (!ok) continue;
    const double dx = static_cast<double>(heading[0]) - root[0];
    const double dy = static_cast<double>(heading[1]) - root[1];
    const double len = std::hypot(dx, dy);
    if (!(len > 1e-6)) continue;
    const double c = -dx / len, s = dy / len;
    float* row = out.data() + static_cast<size_t>(f) * static_cast<size_t>(nm) * 3;
    for (int m = 0; m < nm; ++m) {
      const int src = source[static_cast<size_t>(m)];
      if (src < 0 || !motion.present(f, src)) continue;
      const float* p = motion.at(f, src);
      const double vx = static_cast<double>(p[0]) - root[0], vy = static_cast<double>(p[1]) - root[1],
                   vz = static_cast<double>(p[2]) - root[2];
      row[m * 3 + 0] = static_cast<float>(c * vx - s * vy);
      row[m * 3 + 1] = static_cast<float>(s * vx + c * vy);
      row[m * 3 + 2] = static_cast<float>(vz);
    }
  }
  return out;
}

MultiViewIndex::MultiViewIndex() = default;
MultiViewIndex::MultiViewIndex(MultiViewIndex&&) noexcept = default;
MultiViewIndex& MultiViewIndex::operator=(MultiViewIndex&&) noexcept = default;
MultiViewIndex::~MultiViewIndex() = default;

namespace {

// The pseudo-trials (trial, view), trial-major, with their view and pose trial.
void pseudo_trials(const PoseDatabase& poses, int nv, features::RowMap& entries,
                   std::vector<int32_t>& entry_view, std::vector<int32_t>& entry_pose_trial) {
  entry_view.clear();
  entry_pose_trial.clear();
  int64_t next = 0;
  for (size_t ti = 0; ti < poses.points.trials.size(); ++ti) {
    const features::FeatureTrial& t = poses.points.trials[ti];
    for (int v = 0; v < nv; ++v) {
      features::FeatureTrial pt = t;
      pt.first_row = next;
      next += t.num_rows;
      entries.trials.push_back(std::move(pt));
      entry_view.push_back(v);
      entry_pose_trial.push_back(static_cast<int32_t>(ti));
    }
  }
}

// Entries of every (trial, view) and the kd-tree over them.
// The values go to `values` (the index takes them over), the row map to `entries`.
void build_entries(const PoseDatabase& poses, const ViewGrid& grid, features::RowMap& entries,
                   std::vector<float>& values, std::vector<int32_t>& entry_view,
                   std::vector<int32_t>& entry_pose_trial) {
  const int nv = grid.size();
  const int64_t rows = poses.points.rows();
  const int64_t total = rows * nv;
  entries = features::RowMap{};
  // Room for the kd-tree's padding to whole 16-row blocks and its 64-byte alignment (16
  // floats): the index takes this vector over and builds in it, which must not reallocate (a
  // second copy of every entry).
  values.clear();
  values.reserve(static_cast<size_t>((total + 15) / 16 * 16) * kDim2D + 16);
  values.resize(static_cast<size_t>(total) * kDim2D);
  entries.row_trial.resize(static_cast<size_t>(total));
  entries.row_frame.resize(static_cast<size_t>(total));
  entries.trials.reserve(poses.points.trials.size() * static_cast<size_t>(nv));
  std::vector<View> views;
  for (int v = 0; v < nv; ++v) views.push_back(grid.view(v));
  // Pseudo-trials first (cheap, in order), then the projections, which are independent per
  // (trial, view) and fill disjoint row ranges: split over the machine's cores.
  pseudo_trials(poses, nv, entries, entry_view, entry_pose_trial);
  parallel_for(entries.trials.size(), 0, [&] {
    return [&](size_t j) {
      const features::FeatureTrial& pt = entries.trials[j];
      const features::FeatureTrial& t = poses.points.trials[static_cast<size_t>(entry_pose_trial[j])];
      const View& view = views[static_cast<size_t>(entry_view[j])];
      for (int64_t r = 0; r < t.num_rows; ++r) {
        const int64_t src = t.first_row + r, dst = pt.first_row + r;
        project_f2d10(poses.points.row(src), view, values.data() + dst * kDim2D);
        entries.row_trial[static_cast<size_t>(dst)] = static_cast<int32_t>(j);
        entries.row_frame[static_cast<size_t>(dst)] = poses.points.row_frame[static_cast<size_t>(src)];
      }
    };
  });
}

}  // namespace

namespace {

// The pose database of every trial of `db` (progress: one step per trial, not finished).
PoseDatabase build_poses(const Database& db, const MultiViewOptions& options, Progress* progress) {
  PoseBuilder builder{options, {}, false};
  std::optional<MarkerSet> fixed;
  if (!options.markerset.empty()) fixed = resolve_markerset(options.markerset);
  const std::vector<TrialInfo> trials = db.trials();
  if (progress) progress->update(0);
  for (const TrialInfo& info : trials) {
    const Motion motion = db.load(info.id);
    MarkerSet set;
    if (fixed)
      set = *fixed;
    else
      set = trial_markerset(info.name, info.markerset, motion.markers);
    features::FeatureTrial ft;
    ft.id = info.id;
    ft.name = info.name;
    ft.subject = info.subject;
    ft.session = info.session;
    ft.label = info.label;
    ft.take = info.take;
    builder.add(motion, set, std::move(ft));
    if (progress) progress->add(1);
  }
  if (builder.db.points.rows() == 0)
    throw InvalidArgument(
        "quadmotion: multi-view index: the database has no frames with the feature markers");
  return std::move(builder.db);
}

PoseDatabase build_poses(std::span<const Motion> motions, const MarkerSet& markerset,
                         const MultiViewOptions& options, Progress* progress) {
  const MarkerSet set = options.markerset.empty() ? markerset : resolve_markerset(options.markerset);
  PoseBuilder builder{options, {}, false};
  for (size_t i = 0; i < motions.size(); ++i) {
    const Motion& m = motions[i];
    features::FeatureTrial ft;
    ft.id = static_cast<int64_t>(i) + 1;
    ft.name = m.meta.name.empty() ? "motion" + std::to_string(i + 1) : m.meta.name;
    ft.subject = m.meta.subject;
    ft.session = m.meta.session;
    ft.label = m.meta.label;
    ft.take = m.meta.take;
    builder.add(m, set, std::move(ft));
    if (progress) progress->add(1);
  }
  if (builder.db.points.rows() == 0)
    throw InvalidArgument("quadmotion: multi-view index: no frames with the feature markers");
  return std::move(builder.db);
}

}  // namespace

MultiViewPrior::MultiViewPrior(PoseDatabase poses, MultiViewOptions options)
    : options_(std::move(options)), poses_(std::move(poses)) {
  check(options_);
  // The entry layout (and so pose_row / view_of) needs the trials' rows one run after another.
  int64_t next = 0;
  for (const features::FeatureTrial& t : poses_.points.trials) {
    assert(t.first_row == next);
    next += t.num_rows;
  }
  assert(next == poses_.points.rows());
  (void)next;
}

MultiViewPrior MultiViewPrior::build(const Database& db, const MultiViewOptions& options,
                                     Progress* progress) {
  check(options);
  MultiViewPrior prior(build_poses(db, options, progress), options);
  if (progress) progress->finish();
  return prior;
}

MultiViewPrior MultiViewPrior::build(std::span<const Motion> motions, const MarkerSet& markerset,
                                     const MultiViewOptions& options, Progress* progress) {
  check(options);
  MultiViewPrior prior(build_poses(motions, markerset, options, progress), options);
  if (progress) progress->finish();
  return prior;
}

size_t MultiViewPrior::trial_of(int64_t entry) const {
  assert(entry >= 0 && entry < size());
  const auto& trials = poses_.points.trials;
  const int64_t nv = options_.grid.size();
  // The last trial whose first entry (nv x its first pose row) is <= entry: a trial without
  // rows starts where the next one does, so it is never the last such.
  const auto it =
      std::upper_bound(trials.begin(), trials.end(), entry,
                       [nv](int64_t e, const features::FeatureTrial& t) { return e < nv * t.first_row; });
  assert(it != trials.begin());
  return static_cast<size_t>(it - trials.begin()) - 1;
}

int64_t MultiViewPrior::pose_row(int64_t entry) const {
  const features::FeatureTrial& t = poses_.points.trials[trial_of(entry)];
  return t.first_row + (entry - options_.grid.size() * t.first_row) % t.num_rows;
}

int MultiViewPrior::view_of(int64_t entry) const {
  const features::FeatureTrial& t = poses_.points.trials[trial_of(entry)];
  return static_cast<int>((entry - options_.grid.size() * t.first_row) / t.num_rows);
}

std::array<float, kDim2D> MultiViewPrior::entry(int64_t row) const {
  std::array<float, kDim2D> out;
  project_f2d10(poses_.points.row(pose_row(row)), options_.grid.view(view_of(row)), out.data());
  return out;
}

size_t MultiViewPrior::memory_bytes() const {
  const features::FeatureDatabase& p = poses_.points;
  return poses_.poses.capacity() * sizeof(float) + p.values().size() * sizeof(float) +
         p.row_trial.capacity() * sizeof(int32_t) + p.row_frame.capacity() * sizeof(int32_t) +
         p.trials.capacity() * sizeof(features::FeatureTrial);
}

features::RowMap MultiViewPrior::entry_map() const {
  features::RowMap entries;
  const int nv = options_.grid.size();
  const int64_t total = size();
  entries.trials.reserve(poses_.points.trials.size() * static_cast<size_t>(nv));
  std::vector<int32_t> entry_view, entry_pose_trial;
  pseudo_trials(poses_, nv, entries, entry_view, entry_pose_trial);
  entries.row_trial.resize(static_cast<size_t>(total));
  entries.row_frame.resize(static_cast<size_t>(total));
  for (size_t j = 0; j < entries.trials.size(); ++j) {
    const features::FeatureTrial& pt = entries.trials[j];
    const features::FeatureTrial& t = poses_.points.trials[static_cast<size_t>(entry_pose_trial[j])];
    for (int64_t r = 0; r < t.num_rows; ++r) {
      entries.row_trial[static_cast<size_t>(pt.first_row + r)] = static_cast<int32_t>(j);
      entries.row_frame[static_cast<size_t>(pt.first_row + r)] =
          poses_.points.row_frame[static_cast<size_t>(t.first_row + r)];
    }
  }
  return entries;
}

std::vector<std::vector<index::Neighbour>> IndexNeighbours::knn_batch(
    const float* queries, int64_t n, int k, const index::RowRanges* excluded) const {
  if (n == 1) {
    std::vector<std::vector<index::Neighbour>> out(1);
    index_->knn(queries, k, out[0], excluded);
    return out;
  }
  return index_->knn_batch(queries, n, k, excluded);
}

void MultiViewIndex::build_entries_and_index(const MultiViewOptions& options) {
  std::vector<float> values;
  build_entries(prior_.poses(), options.grid, entries_, values, entry_view_, entry_pose_trial_);
  index_ = index::KnnIndex(std::move(values), kDim2D, options.index);
  assert(index_.rows() == entries_.rows());
}

MultiViewIndex MultiViewIndex::build(const Database& db, const MultiViewOptions& options,
                                     Progress* progress) {
  check(options);
  const auto t0 = Clock::now();
  MultiViewIndex mv;
  mv.prior_ = MultiViewPrior(build_poses(db, options, progress), options);
  mv.build_entries_and_index(options);
  mv.build_seconds_ = std::chrono::duration<double>(Clock::now() - t0).count();
  if (progress) progress->finish();
  return mv;
}

MultiViewIndex MultiViewIndex::build(std::span<const Motion> motions, const MarkerSet& markerset,
                                     const MultiViewOptions& options, Progress* progress) {
  check(options);
  const auto t0 = Clock::now();
  MultiViewIndex mv;
  mv.prior_ = MultiViewPrior(build_poses(motions, markerset, options, progress), options);
  mv.build_entries_and_index(options);
  mv.build_seconds_ = std::chrono::duration<double>(Clock::now() - t0).count();
  if (progress) progress->finish();
  return mv;
}

// The KnnIndex takes the entries' values over (it builds its kd-tree in that storage), so
// one copy of every entry exists, during the build and after; the RowMap keeps the row
// metadata and entry() reads values back from the index.
std::array<float, kDim2D> MultiViewIndex::entry(int64_t row) const {
  std::array<float, kDim2D> out;
  index_.point(row, out.data());
  return out;
}

int64_t MultiViewIndex::pose_row(int64_t entry) const {
  const int32_t pt = entries_.row_trial[static_cast<size_t>(entry)];
  const features::FeatureTrial& t = entries_.trials[static_cast<size_t>(pt)];
  const features::FeatureTrial& src =
      poses().points.trials[static_cast<size_t>(entry_pose_trial_[static_cast<size_t>(pt)])];
  return src.first_row + (entry - t.first_row);
}

int MultiViewIndex::view_of(int64_t entry) const {
  return entry_view_[static_cast<size_t>(entries_.row_trial[static_cast<size_t>(entry)])];
}

size_t MultiViewIndex::memory_bytes() const {
  return entries_.row_trial.capacity() * sizeof(int32_t) + entries_.row_frame.capacity() * sizeof(int32_t) +
         entries_.trials.capacity() * sizeof(features::FeatureTrial) +
         entry_view_.capacity() * sizeof(int32_t) + entry_pose_trial_.capacity() * sizeof(int32_t) +
         index_.memory_bytes();
}

}  // namespace quadmotion::reconstruction

namespace quadmotion::reconstruction {

// The entries projected from the prior's poses when asked: what the quantised index codes at
// build time and re-reads for its exact re-rank (project_f2d10 is deterministic, so a row is
// the same floats whenever it is read, and the same as MultiViewIndex's).
class CompactMultiViewIndex::Rows final : public index::RowSource {
 public:
  explicit Rows(const MultiViewPrior& prior) : prior_(prior) {}
  int64_t rows() const override { return prior_.size(); }
  int dim() const override { return kDim2D; }
  void read(int64_t first, int64_t n, float* out) const override {
    for (int64_t r = 0; r < n; ++r) {
      const std::array<float, kDim2D> e = prior_.entry(first + r);
      std::copy(e.begin(), e.end(), out + r * kDim2D);
    }
  }

 private:
  const MultiViewPrior& prior_;
};

CompactMultiViewIndex::CompactMultiViewIndex() = default;
CompactMultiViewIndex::CompactMultiViewIndex(CompactMultiViewIndex&&) noexcept = default;
CompactMultiViewIndex& CompactMultiViewIndex::operator=(CompactMultiViewIndex&&) noexcept = default;
CompactMultiViewIndex::~CompactMultiViewIndex() = default;

void CompactMultiViewIndex::index_entries(const MultiViewOptions& options) {
  rows_ = std::make_unique<Rows>(*prior_);
  index::QuantisedIndexOptions qo;
  qo.leaf_size = options.index.leaf_size;
  index_ = index::QuantisedKnnIndex(*rows_, qo);
  assert(index_.rows() == prior_->size());
}

CompactMultiViewIndex CompactMultiViewIndex::build(const Database& db, const MultiViewOptions& options,
                                                   Progress* progress) {
  check(options);
  const auto t0 = Clock::now();
  CompactMultiViewIndex mv;
  mv.prior_ = std::make_unique<MultiViewPrior>(build_poses(db, options, progress), options);
  mv.index_entries(options);
  mv.build_seconds_ = std::chrono::duration<double>(Clock::now() - t0).count();
  if (progress) progress->finish();
  return mv;
}

CompactMultiViewIndex CompactMultiViewIndex::build(std::span<const Motion> motions,
                                                   const MarkerSet& markerset,
                                                   const MultiViewOptions& options, Progress* progress) {
  check(options);
  const auto t0 = Clock::now();
  CompactMultiViewIndex mv;
  mv.prior_ = std::make_unique<MultiViewPrior>(build_poses(motions, markerset, options, progress), options);
  mv.index_entries(options);
  mv.build_seconds_ = std::chrono::duration<double>(Clock::now() - t0).count();
  if (progress) progress->finish();
  return mv;
}

// As IndexNeighbours: one query on the calling thread, several on the cores.
std::vector<std::vector<index::Neighbour>> CompactMultiViewIndex::knn_batch(
    const float* queries, int64_t n, int k, const index::RowRanges* excluded) const {
  std::vector<std::vector<index::Neighbour>> out;
  index_.knn_batch(queries, n, k, out, excluded, n == 1 ? 1 : 0);
  return out;
}

}  // namespace quadmotion::reconstruction
