// Per-frame kNN voting and LNG-path voting, online (Recognizer) and offline (recognize);
// see include/quadmotion/recognition.hpp for the methods and the decision rule.
#include <algorithm>
#include <atomic>
#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <set>
#include <thread>
#include <tuple>

#include "quadmotion/error.hpp"
#include "quadmotion/parallel.hpp"
#include "quadmotion/recognition.hpp"
#include "voting.hpp"

namespace quadmotion::recognition {

using features::FeatureDatabase;
using index::Neighbour;

int ClassMap::index_of(const std::string& name) const {
  auto it = std::lower_bound(names.begin(), names.end(), name);
  return it != names.end() && *it == name ? static_cast<int>(it - names.begin()) : -1;
}

ClassMap class_map(const features::RowMap& db) {
  if (db.trials.empty()) throw InvalidArgument("quadmotion: recognition: the database has no trials");
  ClassMap map;
  for (const auto& t : db.trials) {
    if (t.label.empty())
      throw InvalidArgument("quadmotion: recognition: the database has no class labels: trial '" + t.name +
                            "' has none (import with --meta-from-name or --label)");
    map.names.push_back(t.label);
  }
  std::sort(map.names.begin(), map.names.end());
  map.names.erase(std::unique(map.names.begin(), map.names.end()), map.names.end());
  map.trial_class.reserve(db.trials.size());
  for (const auto& t : db.trials) map.trial_class.push_back(map.index_of(t.label));
  map.row_class.resize(static_cast<size_t>(db.rows()));
  for (int64_t r = 0; r < db.rows(); ++r)
    map.row_class[static_cast<size_t>(r)] =
        map.trial_class[static_cast<size_t>(db.row_trial[static_cast<size_t>(r)])];
  return map;
}

bool RecognizerOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (k < 1) return fail("k must be >= 1, found " + std::to_string(k));
  if (graph.window < 1) return fail("window must be >= 1 frame, found " + std::to_string(graph.window));
  if (!graph.IsValid(error)) return false;  // s_max >= 1, max_gap >= 0
  if (min_votes < 1) return fail("min_votes must be >= 1, found " + std::to_string(min_votes));
  if (!(margin >= 0 && margin < 1)) return fail("margin must be in [0, 1), found " + std::to_string(margin));
  if (!(radius >= 0) || !std::isfinite(radius))
    return fail("radius must be finite and >= 0 (0 = no gate), found " + std::to_string(radius));
  if (!(path_radius >= 0) || !std::isfinite(path_radius))
    return fail("path_radius must be finite and >= 0 (0 = radius), found " + std::to_string(path_radius));
  if (graph.max_gap >= graph.window)
    return fail("max_gap must be in [0, window), found " + std::to_string(graph.max_gap));
  if (!(max_warp == 0 || (max_warp >= 1 && std::isfinite(max_warp))))
    return fail("max_warp must be 0 (unbounded) or a finite ratio >= 1, found " + std::to_string(max_warp));
  if (!(path_slack >= 0) || !std::isfinite(path_slack))
    return fail("path_slack must be finite and >= 0 (0 = every path votes), found " +
                std::to_string(path_slack));
  if (!(path_fraction > 0 && path_fraction <= 1))
    return fail("path_fraction must be in (0, 1], found " + std::to_string(path_fraction));
  if (!(gate_quantile >= 0 && gate_quantile <= 1))
    return fail("gate_quantile must be in [0, 1] (0 = no gate), found " + std::to_string(gate_quantile));
  if (!(gate_novel_quantile >= 0 && gate_novel_quantile < 1))
    return fail("gate_novel_quantile must be in [0, 1) (0 = one-sided gate), found " +
                std::to_string(gate_novel_quantile));
  if (!(gate_mix >= 0 && gate_mix <= 1))
    return fail("gate_mix must be in [0, 1], found " + std::to_string(gate_mix));
  return true;
}

int decide(std::span<const int32_t> counts, int32_t voters, const RecognizerOptions& options) {
  if (voters < options.min_votes || counts.empty()) return -1;
  int best = 0;
  int32_t second = 0;
  for (size_t c = 1; c < counts.size(); ++c) {
    if (counts[c] > counts[static_cast<size_t>(best)]) {
      second = counts[static_cast<size_t>(best)];
      best = static_cast<int>(c);
    } else {
      second = std::max(second, counts[c]);
    }
  }
  const int32_t lead = counts[static_cast<size_t>(best)] - second;
  if (lead <= 0) return -1;
  if (static_cast<double>(lead) < options.margin * voters) return -1;
  return best;
}

namespace {
const RecognizerOptions& checked(const RecognizerOptions& o) {
  std::string error;
  if (!o.IsValid(&error)) throw InvalidArgument("quadmotion: recognition: " + error);
  return o;
}
}  // namespace

Recognizer::Recognizer(const features::RowMap& db, const index::KnnIndex& index, const ClassMap& classes,
                       const RecognizerOptions& options, index::RowRanges excluded)
    : db_(&db),
      index_(&index),
      classes_(&classes),
      options_(checked(options)),
      excluded_(std::move(excluded)),
      graph_(db, options.graph) {
  if (index.rows() != db.rows())
    throw InvalidArgument("quadmotion: recognition: the index (" + std::to_string(index.rows()) + " rows x " +
                          std::to_string(index.dim()) + ") was not built over the database (" +
                          std::to_string(db.rows()) + " rows)");
  if (static_cast<int64_t>(classes.row_class.size()) != db.rows())
    throw InvalidArgument("quadmotion: recognition: the class map does not belong to the database");
  for (const MethodInfo& m : kMethods)
    if (!m.uses_graph || options_.lng)
      result_.votes(m.method).counts.assign(static_cast<size_t>(classes.size()), 0);
  knn_.reserve(static_cast<size_t>(options_.k));
}

void Recognizer::reset() {
  graph_.reset();
  knn_.clear();
  frames_ = 0;
}

const FrameResult& Recognizer::push(const float* feature) {
  FrameResult& r = result_;
  r.frame = frames_++;
  for (Votes& v : r.method_votes) {
    std::fill(v.counts.begin(), v.counts.end(), 0);
    v.voters = 0;
    v.label = -1;
  }
  r.nearest = r.best_path = std::numeric_limits<double>::infinity();
  const int dim = index_->dim();
  r.valid = true;
  for (int d = 0; d < dim; ++d)
    if (std::isnan(feature[d])) r.valid = false;
  if (!r.valid) {
    // No path can cross a frame without features: the window starts again after it.
    graph_.reset();
    knn_.clear();
    return r;
  }
  index_->knn(feature, options_.k, knn_, excluded_.empty() ? nullptr : &excluded_);
  assert(static_cast<int>(knn_.size()) <= options_.k);
  if (!knn_.empty()) r.nearest = knn_.front().distance;
  if (options_.lng) {
    graph_.push(knn_);
    assert(graph_.layers() >= 1 && graph_.layers() <= options_.graph.window);
  }
  // The gate: neighbours beyond the radius and paths beyond the path radius do not vote.
  const double kInf = std::numeric_limits<double>::infinity();
  const double radius = options_.radius > 0 ? options_.radius : kInf;
  const double path_radius = options_.path_radius > 0 ? options_.path_radius : radius;
  const VoteContext context{
      knn_, graph_, classes_->row_class.data(), db_->row_trial, options_, radius, path_radius, segments_};
  for (const MethodInfo& m : kMethods) {
    if (m.uses_graph && !options_.lng) continue;
    Votes& v = r.votes(m.method);
    m.vote(context, v, r);
    assert(std::accumulate(v.counts.begin(), v.counts.end(), int64_t{0}) == v.voters);
    v.label = decide(v.counts, v.voters, options_);
  }
  return r;
}

ClassFractions RecognitionResult::summary(Method m) const {
  ClassFractions out;
  if (frames.empty()) return out;
  for (const auto& c : classes) out[c] = 0;
  for (const FrameResult& f : frames) {
    const int label = f.votes(m).label;
    out[label < 0 ? "unknown" : classes[static_cast<size_t>(label)]] += 1;
  }
  for (auto& [name, v] : out) v /= static_cast<double>(frames.size());
  return out;
}

namespace {
nlohmann::json frame_object(const FrameResult& f, const std::vector<std::string>& classes, Method m) {
  const Votes& v = f.votes(m);
  nlohmann::json j;
  j["frame"] = f.frame;
  j["label"] = v.label < 0 ? std::string("unknown") : classes[static_cast<size_t>(v.label)];
  nlohmann::json votes = nlohmann::json::object();
  for (size_t c = 0; c < v.counts.size(); ++c) votes[classes[c]] = v.counts[c];
  j["votes"] = votes;
  j["paths"] = v.voters;
  if (!f.valid) j["valid"] = false;
  return j;
}
}  // namespace

std::string frame_json(const FrameResult& frame, const ClassMap& classes, Method m) {
  return frame_object(frame, classes.names, m).dump();
}

std::string RecognitionResult::to_json(Method m) const {
  nlohmann::json j;
  j["method"] = method_name(m);
  j["classes"] = classes;
  nlohmann::json arr = nlohmann::json::array();
  for (const FrameResult& f : frames) arr.push_back(frame_object(f, classes, m));
  j["frames"] = std::move(arr);
  nlohmann::json s = nlohmann::json::object();
  for (const auto& [name, v] : summary(m)) s[name] = v;
  j["summary"] = s;
  j["seconds"] = seconds;
  return j.dump(2);
}

RecognitionResult recognize(const features::RowMap& db, const index::KnnIndex& index, const ClassMap& classes,
                            const features::FeatureMatrix& query, const RecognizerOptions& options,
                            const index::RowRanges& excluded) {
  if (query.dim() != index.dim())
    throw InvalidArgument("quadmotion: recognition: the query has " + std::to_string(query.dim()) +
                          " feature dimensions, the database " + std::to_string(index.dim()));
  const auto t0 = std::chrono::steady_clock::now();
  Recognizer rec(db, index, classes, options, excluded);
  RecognitionResult out;
  out.classes = classes.names;
  out.frames.reserve(static_cast<size_t>(query.frames));
  for (int64_t f = 0; f < query.frames; ++f) out.frames.push_back(rec.push(query.row(f)));
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

namespace {

void check_calibration(double quantile, int stride) {
  if (!(quantile >= 0 && quantile <= 1))
    throw InvalidArgument("quadmotion: recognition: gate quantile must be in [0, 1], found " +
                          std::to_string(quantile));
  if (stride < 1) throw InvalidArgument("quadmotion: recognition: gate stride must be >= 1");
}

// What a calibration trial leaves out: its subject, its session, else its trial.
retrieval::Exclude calibration_mode(retrieval::Exclude by) {
  return by == retrieval::Exclude::kSameSubject || by == retrieval::Exclude::kSameSession
             ? by
             : retrieval::Exclude::kSameTrial;
}

// Leaving out a subject (session) measures how far a new one lies only when the visible
// database has at least two; otherwise the distances between trials of one session would be
// taken for the distance of a new session, which they underestimate (VHDC: session M2 lies
// beyond every leave-one-trial-out distance of M1). No gate then.
bool can_leave_out(const FeatureDatabase& db, retrieval::Exclude mode, const index::RowRanges& hidden) {
  if (mode == retrieval::Exclude::kSameTrial) return true;
  std::set<std::string> groups;
  for (const auto& t : db.trials)
    if (t.num_rows > 0 && !hidden.contains(t.first_row))
      groups.insert(mode == retrieval::Exclude::kSameSubject ? t.subject : t.session);
  return groups.size() >= 2;
}

}  // namespace

double calibrate_radius(const FeatureDatabase& db, const index::KnnIndex& index, retrieval::Exclude by,
                        double quantile, const index::RowRanges& hidden, int stride, int threads) {
  check_calibration(quantile, stride);
  const retrieval::Exclude mode = calibration_mode(by);
  if (!can_leave_out(db, mode, hidden)) return 0;
  // The exclusion of each trial: its subject, session or trial, plus the hidden rows.
  const size_t nt = db.trials.size();
  std::vector<index::RowRanges> trial_excluded(nt);
  for (size_t ti = 0; ti < nt; ++ti) {
    index::RowRanges ex =
        retrieval::excluded_rows(db, mode, retrieval::identity_of(db, static_cast<int>(ti)));
    for (const auto& [a, b] : hidden.ranges) ex.add(a, b);
    trial_excluded[ti] = std::move(ex);
  }
  std::vector<int64_t> rows;
  for (int64_t r = 0; r < db.rows(); r += stride)
    if (!hidden.contains(r)) rows.push_back(r);
  std::vector<float> distance(rows.size(), std::numeric_limits<float>::quiet_NaN());
  // One nearest-neighbour search per row is cheap: at least 256 rows per thread.
  const int n = std::min(worker_count(threads, rows.size()), static_cast<int>(rows.size() / 256 + 1));
  parallel_for(rows.size(), n, [&] {
    // The row's features from the index (a multi-view index keeps no copy in `db`).
    return [&, nb = std::vector<Neighbour>{},
            q = std::vector<float>(static_cast<size_t>(index.dim()))](size_t i) mutable {
      const int64_t r = rows[i];
      const auto& ex = trial_excluded[static_cast<size_t>(db.row_trial[static_cast<size_t>(r)])];
      index.point(r, q.data());
      index.knn(q.data(), 1, nb, ex.empty() ? nullptr : &ex);
      if (!nb.empty()) distance[i] = nb.front().distance;
    };
  });
  distance.erase(std::remove_if(distance.begin(), distance.end(), [](float d) { return std::isnan(d); }),
                 distance.end());
  if (distance.empty()) return 0;
  const size_t at = static_cast<size_t>(std::llround(quantile * static_cast<double>(distance.size() - 1)));
  std::nth_element(distance.begin(), distance.begin() + static_cast<std::ptrdiff_t>(at), distance.end());
  return distance[at];
}

namespace {
// The q-quantile (nearest rank, as calibrate_radius) of `v`; infinite entries count as
// farther than everything, and when the quantile lands on one the largest finite value is
// returned (0 when there is none).
double quantile_of(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t at = static_cast<size_t>(std::llround(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(at), v.end());
  if (std::isfinite(v[at])) return v[at];
  double best = 0;
  for (double x : v)
    if (std::isfinite(x)) best = std::max(best, x);
  return best;
}
}  // namespace

namespace {

// Every stride-th visible trial of each (subject, session, class), in database order.
std::vector<int> calibration_trials(const FeatureDatabase& db, const index::RowRanges& hidden, int stride) {
  std::vector<int> trials;
  std::map<std::tuple<std::string, std::string, std::string>, int> seen;
  for (size_t ti = 0; ti < db.trials.size(); ++ti) {
    const auto& t = db.trials[ti];
    if (t.num_rows == 0 || hidden.contains(t.first_row)) continue;
    if (seen[{t.subject, t.session, t.label}]++ % stride == 0) trials.push_back(static_cast<int>(ti));
  }
  return trials;
}

// Per calibration trial, over its valid frames: the nearest-neighbour distance and the
// cheapest voting path's cost, with the trial's subject (session, trial) left out (known),
// and also with its class left out (novel: a gait the database lacks).
struct CalibrationFrames {
  std::vector<std::vector<double>> nearest, path, novel_nearest, novel_path;
};

CalibrationFrames run_calibration(const FeatureDatabase& db, const index::KnnIndex& index,
                                  const ClassMap& classes, const RecognizerOptions& ro,
                                  retrieval::Exclude mode, const index::RowRanges& hidden,
                                  const std::vector<int>& trials, bool novel_side, int threads) {
  CalibrationFrames c;
  c.nearest.resize(trials.size());
  c.path.resize(trials.size());
  c.novel_nearest.resize(trials.size());
  c.novel_path.resize(trials.size());
  parallel_for(trials.size(), threads, [&] {
    // Features are read from the index (a multi-view index keeps no copy in `db`).
    return
        [&,
         nan_row = std::vector<float>(static_cast<size_t>(db.dim()), std::numeric_limits<float>::quiet_NaN()),
         features = std::vector<float>(static_cast<size_t>(db.dim()))](size_t i) mutable {
          const int ti = trials[i];
          index::RowRanges ex = retrieval::excluded_rows(db, mode, retrieval::identity_of(db, ti));
          for (const auto& [a, b] : hidden.ranges) ex.add(a, b);
          const auto& t = db.trials[static_cast<size_t>(ti)];
          // The same trial as a gait the database lacks: its class's rows left out too.
          index::RowRanges novel_ex = ex;
          if (novel_side)
            for (const auto& u : db.trials)
              if (u.label == t.label && u.num_rows > 0) novel_ex.add(u.first_row, u.first_row + u.num_rows);
          Recognizer rec(db, index, classes, ro, std::move(ex));
          std::optional<Recognizer> novel;
          if (novel_side) novel.emplace(db, index, classes, ro, std::move(novel_ex));
          for (int64_t f = 0; f < t.frames; ++f) {
            const int64_t row = db.row_of(ti, f);
            if (row >= 0) index.point(row, features.data());
            const float* x = row >= 0 ? features.data() : nan_row.data();
            const FrameResult& r = rec.push(x);
            if (r.valid) {
              c.nearest[i].push_back(r.nearest);
              c.path[i].push_back(r.best_path);
            }
            if (novel) {
              const FrameResult& n = novel->push(x);
              if (n.valid) {
                c.novel_nearest[i].push_back(n.nearest);
                c.novel_path[i].push_back(n.best_path);
              }
            }
          }
        };
  });
  return c;
}

// The known side: the quantile per left-out subject (session), and the largest of them: the
// radius keeps `quantile` of the frames of every subject the database holds when that
// subject is the new one, the one farthest from the others included. A new animal is then
// not unknown just because the others are more alike among themselves. Leave-one-trial-out
// pools.
void known_side(const FeatureDatabase& db, const std::vector<int>& trials, const CalibrationFrames& c,
                retrieval::Exclude mode, double quantile, GateRadii& g) {
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> by_group;
  for (size_t i = 0; i < trials.size(); ++i) {
    const auto& t = db.trials[static_cast<size_t>(trials[i])];
    const std::string key = mode == retrieval::Exclude::kSameSubject   ? t.subject
                            : mode == retrieval::Exclude::kSameSession ? t.session
                                                                       : std::string();
    auto& [gn, gp] = by_group[key];
    gn.insert(gn.end(), c.nearest[i].begin(), c.nearest[i].end());
    gp.insert(gp.end(), c.path[i].begin(), c.path[i].end());
  }
  for (auto& [key, v] : by_group) {
    g.frames += static_cast<int64_t>(v.first.size());
    g.known_radius = std::max(g.known_radius, quantile_of(std::move(v.first), quantile));
    g.known_path_radius = std::max(g.known_path_radius, quantile_of(std::move(v.second), quantile));
  }
}

// The novel side: per left-out class, the low quantile of its distances to the other
// classes; the smallest over the classes (the class nearest to the others decides).
void novel_side_radii(const FeatureDatabase& db, const std::vector<int>& trials, const CalibrationFrames& c,
                      double novel_quantile, GateRadii& g) {
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> by_class;
  for (size_t i = 0; i < trials.size(); ++i) {
    auto& [cn, cp] = by_class[db.trials[static_cast<size_t>(trials[i])].label];
    cn.insert(cn.end(), c.novel_nearest[i].begin(), c.novel_nearest[i].end());
    cp.insert(cp.end(), c.novel_path[i].begin(), c.novel_path[i].end());
  }
  const double kInf = std::numeric_limits<double>::infinity();
  double novel_r = kInf, novel_p = kInf;
  for (auto& [label, v] : by_class) {
    if (v.first.empty()) continue;
    novel_r = std::min(novel_r, quantile_of(std::move(v.first), novel_quantile));
    novel_p = std::min(novel_p, quantile_of(std::move(v.second), novel_quantile));
  }
  if (std::isfinite(novel_r)) g.novel_radius = novel_r;
  if (std::isfinite(novel_p)) g.novel_path_radius = novel_p;
}

}  // namespace

GateRadii calibrate_gate(const FeatureDatabase& db, const index::KnnIndex& index, const ClassMap& classes,
                         const RecognizerOptions& options, retrieval::Exclude by, double quantile,
                         const index::RowRanges& hidden, int stride, int threads) {
  check_calibration(quantile, stride);
  RecognizerOptions ro = checked(options);
  ro.radius = ro.path_radius = 0;
  ro.lng = true;
  const retrieval::Exclude mode = calibration_mode(by);
  // As in calibrate_radius: leaving out a subject (session) says how far a new one lies only
  // when at least two are visible; trials of one session underestimate it (VHDC).
  if (!can_leave_out(db, mode, hidden)) return {};
  const std::vector<int> trials = calibration_trials(db, hidden, stride);
  // The novel side needs a class to leave out and one to remain.
  const bool novel_side = options.gate_novel_quantile > 0 && classes.size() >= 2;
  const CalibrationFrames frames =
      run_calibration(db, index, classes, ro, mode, hidden, trials, novel_side, threads);
  GateRadii g;
  known_side(db, trials, frames, mode, quantile, g);
  g.radius = g.known_radius;
  g.path_radius = g.known_path_radius;
  if (!novel_side) return g;
  novel_side_radii(db, trials, frames, options.gate_novel_quantile, g);
  auto mix = [&](double known, double novel) {
    if (!(novel > known) || !(known > 0)) return known;
    return std::exp((1 - options.gate_mix) * std::log(known) + options.gate_mix * std::log(novel));
  };
  g.radius = mix(g.known_radius, g.novel_radius);
  g.path_radius = mix(g.known_path_radius, g.novel_path_radius);
  return g;
}

FeatureDatabase subset(const FeatureDatabase& db,
                       const std::function<bool(const features::FeatureTrial&)>& keep) {
  FeatureDatabase out(db.layout(), db.fps);
  for (size_t ti = 0; ti < db.trials.size(); ++ti)
    if (keep(db.trials[ti])) out.append_trial(db, static_cast<int>(ti));
  out.update_spread();
  return out;
}

}  // namespace quadmotion::recognition
