// The FeatureDatabase: every valid frame of every trial as one float32 row.
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/features.hpp"
#include "quadmotion/prepare.hpp"

namespace quadmotion::features {

int64_t FeatureTrial::source_frame(int64_t f) const {
  if (source_frames <= 0) return 0;
  const double sf = fps > 0.0 && source_fps > 0.0 ? std::round(static_cast<double>(f) * source_fps / fps)
                                                  : static_cast<double>(f);
  return std::clamp<int64_t>(static_cast<int64_t>(sf), 0, source_frames - 1);
}

int64_t FeatureTrial::feature_frame(int64_t sf) const {
  if (frames <= 0) return 0;
  const double f = fps > 0.0 && source_fps > 0.0 ? std::round(static_cast<double>(sf) * fps / source_fps)
                                                 : static_cast<double>(sf);
  return std::clamp<int64_t>(static_cast<int64_t>(f), 0, frames - 1);
}

int RowMap::trial_index(int64_t trial_id) const {
  for (size_t i = 0; i < trials.size(); ++i)
    if (trials[i].id == trial_id) return static_cast<int>(i);
  return -1;
}

int RowMap::find_trial(const std::string& id_or_name) const {
  for (size_t i = 0; i < trials.size(); ++i)
    if (trials[i].name == id_or_name) return static_cast<int>(i);
  if (!id_or_name.empty() &&
      std::all_of(id_or_name.begin(), id_or_name.end(), [](char c) { return c >= '0' && c <= '9'; }) &&
      id_or_name.size() < 18)
    return trial_index(std::stoll(id_or_name));
  return -1;
}

int64_t RowMap::row_of(int ti, int64_t frame) const {
  assert(row_trial.size() == row_frame.size());
  if (ti < 0 || ti >= static_cast<int>(trials.size())) return -1;
  const FeatureTrial& t = trials[static_cast<size_t>(ti)];
  const auto first = row_frame.begin() + t.first_row, last = first + t.num_rows;
  auto it = std::lower_bound(first, last, frame);
  if (it == last || *it != frame) return -1;
  return t.first_row + (it - first);
}

int64_t RowMap::total_skipped() const {
  int64_t n = 0;
  for (const auto& t : trials) n += t.skipped;
  return n;
}

FeatureDatabase::FeatureDatabase(FeatureLayout table_layout, double feature_fps)
    : fps(feature_fps), layout_(std::move(table_layout)) {}

void FeatureDatabase::add(const FeatureMatrix& fm, FeatureTrial info, int64_t source_frames,
                          double source_fps) {
  if (values_.empty() && trials.empty()) layout_ = fm.layout;
  if (fm.dim() != layout_.dim)
    throw InvalidArgument("quadmotion: features: trial '" + info.name + "' has " + std::to_string(fm.dim()) +
                          " feature dimensions, the database " + std::to_string(layout_.dim));
  if (fm.frames > std::numeric_limits<int32_t>::max() ||
      trials.size() >= static_cast<size_t>(std::numeric_limits<int32_t>::max()))
    throw InvalidArgument("quadmotion: features: trial '" + info.name + "' is too long");
  info.source_fps = source_fps;
  info.source_frames = source_frames;
  info.fps = fm.fps;
  info.frames = fm.frames;
  info.first_row = rows();
  info.num_rows = 0;
  info.skipped = 0;
  const int32_t ti = static_cast<int32_t>(trials.size());
  const size_t dim = static_cast<size_t>(layout_.dim);
  for (int64_t f = 0; f < fm.frames; ++f) {
    if (!fm.valid[static_cast<size_t>(f)]) {
      ++info.skipped;
      continue;
    }
    values_.insert(values_.end(), fm.row(f), fm.row(f) + dim);
    row_trial.push_back(ti);
    row_frame.push_back(static_cast<int32_t>(f));
    ++info.num_rows;
  }
  trials.push_back(std::move(info));
  assert(row_trial.size() == row_frame.size());
  assert(values_.size() == static_cast<size_t>(rows()) * dim);
}

void FeatureDatabase::append_trial(const FeatureDatabase& from, int trial_index) {
  assert(from.dim() == dim());
  FeatureTrial t = from.trials.at(static_cast<size_t>(trial_index));
  const int32_t ti = static_cast<int32_t>(trials.size());
  const int64_t first = t.first_row;
  t.first_row = rows();
  for (int64_t r = first; r < first + t.num_rows; ++r) {
    values_.insert(values_.end(), from.row(r), from.row(r) + layout_.dim);
    row_trial.push_back(ti);
    row_frame.push_back(from.row_frame[static_cast<size_t>(r)]);
  }
  trials.push_back(std::move(t));
  assert(row_trial.size() == row_frame.size());
  assert(values_.size() == static_cast<size_t>(rows()) * static_cast<size_t>(layout_.dim));
}

void FeatureDatabase::update_spread() {
  const int dim = layout_.dim;
  layout_.spread.assign(static_cast<size_t>(dim), 0.0f);
  const int64_t n = rows();
  assert(values_.size() == static_cast<size_t>(n) * static_cast<size_t>(dim));
  if (n < 2) return;
  for (int d = 0; d < dim; ++d) {
    double mean = 0.0, m2 = 0.0;
    for (int64_t r = 0; r < n; ++r) {
      const double x = values_[static_cast<size_t>(r * dim + d)];
      const double delta = x - mean;
      mean += delta / static_cast<double>(r + 1);
      m2 += delta * (x - mean);
    }
    layout_.spread[static_cast<size_t>(d)] = static_cast<float>(std::sqrt(m2 / static_cast<double>(n - 1)));
  }
}

namespace {

FeatureMatrix features_at_rate(const Motion& motion, const MarkerSet& set, const FeatureOptions& options) {
  const RoleIndices roles = resolve_roles(set, motion);
  if (options.fps > 0.0 && std::abs(options.fps - motion.fps) > 1e-9) {
    prepare::ResampleOptions ro;
    ro.target_fps = options.fps;
    return compute_features(prepare::resample(motion, ro), roles, options.set);
  }
  return compute_features(motion, roles, options.set);
}

void check(const FeatureOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quadmotion: features: " + error);
}

}  // namespace

FeatureDatabase build_feature_database(const Database& db, const FeatureOptions& options) {
  check(options);
  FeatureDatabase fdb(feature_layout(options.set), options.fps);
  std::optional<MarkerSet> fixed;
  if (!options.markerset.empty()) fixed = resolve_markerset(options.markerset);
  for (const TrialInfo& info : db.trials()) {
    const Motion motion = db.load(info.id);
    MarkerSet set;
    if (fixed)
      set = *fixed;
    else
      set = trial_markerset(info.name, info.markerset, motion.markers);
    FeatureTrial ft;
    ft.id = info.id;
    ft.name = info.name;
    ft.subject = info.subject;
    ft.session = info.session;
    ft.label = info.label;
    ft.take = info.take;
    fdb.add(features_at_rate(motion, set, options), std::move(ft), motion.num_frames, motion.fps);
  }
  fdb.update_spread();
  return fdb;
}

FeatureDatabase build_feature_database(std::span<const Motion> motions, const MarkerSet& markerset,
                                       const FeatureOptions& options) {
  check(options);
  FeatureDatabase fdb(feature_layout(options.set), options.fps);
  for (size_t i = 0; i < motions.size(); ++i) {
    const Motion& m = motions[i];
    FeatureTrial ft;
    ft.id = static_cast<int64_t>(i) + 1;
    ft.name = m.meta.name.empty() ? "motion" + std::to_string(i + 1) : m.meta.name;
    ft.subject = m.meta.subject;
    ft.session = m.meta.session;
    ft.label = m.meta.label;
    ft.take = m.meta.take;
    fdb.add(features_at_rate(m, markerset, options), std::move(ft), m.num_frames, m.fps);
  }
  fdb.update_spread();
  return fdb;
}

}  // namespace quadmotion::features
