// Retrieval evaluation (numerical precision-recall and logical similarity): see
// include/quadmotion/eval/retrieval.hpp for the definitions.
#include "quadmotion/eval/retrieval.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

#include "quadmotion/cycles.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/progress.hpp"

namespace quadmotion::eval::retrieval {
namespace {

using namespace quadmotion::retrieval;
using features::FeatureDatabase;
using features::FeatureSet;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

MarkerSet markerset_of(const TrialInfo& info, const std::string& override_name) {
  if (!override_name.empty()) return resolve_markerset(override_name);
  try {
    return resolve_markerset(info.markerset);
  } catch (const Error&) {
    if (auto d = detect_markerset(info.markers)) return *d;
  }
  throw InvalidArgument("evaluation: trial '" + info.name + "' has marker set '" + info.markerset +
                        "', which is neither built in nor detectable from its markers");
}

// Cycles of one database: the CycleRefs plus, per trial id, the indices into them.
struct CycleTable {
  std::vector<CycleRef> cycles;
  std::map<int64_t, std::vector<int>> by_trial;  // trial id -> cycle indices, by first frame
};

CycleTable load_cycles(const Database& db, const std::string& hoof, const std::string& markerset) {
  CycleTable t;
  const int h = parse_hoof(hoof);
  for (const auto& info : db.trials()) {
    std::vector<std::pair<int64_t, int64_t>> spans;
    for (const auto& a : stored_cycles(db, info.id, kHoofNames[h])) spans.push_back({a.first, a.last});
    if (spans.empty()) {
      // Detect on the fly (not stored: the database may be read-only).
      CycleOptions o;
      o.reference_hoof = h;
      const Motion m = db.load(info.id);
      const auto c = detect_cycles(m, resolve_roles(markerset_of(info, markerset), m), o);
      for (const auto& s : c.hooves[h].cycles) spans.push_back({s.first, s.last});
    }
    for (const auto& [first, last] : spans) {
      t.by_trial[info.id].push_back(static_cast<int>(t.cycles.size()));
      t.cycles.push_back({info.id, info.name, info.label, info.session, info.subject, first, last});
    }
  }
  return t;
}

// Whether `exclude` forbids a query from trial `q` (of the searched database when same_db)
// to find trial `t`, from metadata alone (the check behind QueryCurve::forbidden_matches and
// the cycle bookkeeping; the kNN exclusion itself is lng.hpp's excluded_rows).
bool forbidden(Exclude exclude, const CycleRef& q, bool same_db, const features::FeatureTrial& t) {
  if (exclude == Exclude::kNone) return false;
  if (same_db && t.id == q.trial) return true;
  if (exclude == Exclude::kSameSession)
    return !q.session.empty() && t.session == q.session && t.subject == q.subject;
  if (exclude == Exclude::kSameSubject) return !q.subject.empty() && t.subject == q.subject;
  return false;
}

// Everything one feature set needs: features, index, cycles mapped to the feature trials.
struct SearchSpace {
  FeatureDatabase fdb;
  // Built in place over fdb.values (never moved: the index keeps a pointer to the data).
  std::optional<index::KnnIndex> index;
  const CycleTable* cycles = nullptr;
};

// The query's feature rows, or empty when a frame lacks features.
std::vector<int64_t> query_rows(const FeatureDatabase& qdb, const CycleRef& c) {
  const int ti = qdb.trial_index(c.trial);
  if (ti < 0) return {};
  const auto& t = qdb.trials[static_cast<size_t>(ti)];
  std::vector<int64_t> rows;
  for (int64_t f = t.feature_frame(c.first); f <= t.feature_frame(c.last); ++f) {
    const int64_t r = qdb.row_of(ti, f);
    if (r < 0) return {};
    rows.push_back(r);
  }
  return rows;
}

// One query's search state: its kNN sets at the largest k it will need.
struct Query {
  const CycleRef* cycle = nullptr;
  std::vector<std::vector<index::Neighbour>> knn;
  std::vector<uint8_t> allowed;  // per database trial index: may this query find it
  int class_cycles = 0;
};

Query prepare_query(const SearchSpace& s, const FeatureDatabase& qdb, const CycleRef& c, bool same_db,
                    Exclude exclude, int k, const std::vector<int64_t>& rows) {
  Query q;
  q.cycle = &c;
  QueryIdentity who{same_db ? c.trial : -1, c.session, c.subject};
  const index::RowRanges excluded = excluded_rows(s.fdb, exclude, who);
  q.knn.resize(rows.size());
  for (size_t i = 0; i < rows.size(); ++i)
    s.index->knn(qdb.row(rows[i]), k, q.knn[i], excluded.empty() ? nullptr : &excluded);
  q.allowed.resize(s.fdb.trials.size());
  for (size_t ti = 0; ti < s.fdb.trials.size(); ++ti) {
    q.allowed[ti] = !forbidden(exclude, c, same_db, s.fdb.trials[ti]);
    if (!q.allowed[ti]) continue;
    auto it = s.cycles->by_trial.find(s.fdb.trials[ti].id);
    if (it == s.cycles->by_trial.end()) continue;
    for (int ci : it->second) q.class_cycles += s.cycles->cycles[static_cast<size_t>(ci)].label == c.label;
  }
  return q;
}

struct Retrieved {
  std::vector<int> cycles;  // database cycle indices, sorted, unique
  int matches = 0;
  int forbidden = 0;
};

// LNG search of `q` with the first k neighbours of every frame (the k-prefix of the sorted
// kNN set is exactly the kNN set at k). Every full-length path of the graph is a match: the
// paper grows the pose neighbourhood "until all motion cycles of the query class are
// returned as match", which the top-N overlap suppression of search_motion would prevent
// (it keeps non-overlapping matches only, so misaligned neighbours can hide cycles). The
// database cycles that some match covers by at least `overlap` are retrieved.
// How a search accepts matches: the numerical curve takes every full path; the logical
// search may allow zero steps and accept by cost relative to the query's cheapest full path.
struct Acceptance {
  bool zero_step = false;
  double cost_ratio = 0;  // 0 = every full path
};

Retrieved retrieve(const SearchSpace& s, const Query& q, int k, const EvalOptions& o,
                   const Acceptance& accept = {}) {
  LngGraphOptions go = o.graph;
  go.allow_zero_step = accept.zero_step;
  LngGraph graph(s.fdb, go);
  for (const auto& set : q.knn)
    graph.push(
        std::span<const index::Neighbour>(set.data(), std::min<size_t>(static_cast<size_t>(k), set.size())));
  const int full = static_cast<int>(q.knn.size());
  // The cheapest full path the query may see sets its own cost scale.
  double limit = std::numeric_limits<double>::infinity();
  if (accept.cost_ratio > 0) {
    double best = limit;
    for (const auto& p : graph.paths())
      if (p.length >= full && q.allowed[static_cast<size_t>(s.fdb.row_trial[static_cast<size_t>(p.row)])])
        best = std::min(best, p.cost());
    limit = best * accept.cost_ratio;
  }
  Retrieved r;
  for (const auto& p : graph.paths()) {
    if (p.length < full || p.cost() > limit) continue;
    ++r.matches;
    const int ti = s.fdb.row_trial[static_cast<size_t>(p.row)];
    if (!q.allowed[static_cast<size_t>(ti)]) {
      ++r.forbidden;
      continue;
    }
    const auto& t = s.fdb.trials[static_cast<size_t>(ti)];
    auto it = s.cycles->by_trial.find(t.id);
    if (it == s.cycles->by_trial.end()) continue;
    const int64_t start = t.source_frame(s.fdb.row_frame[static_cast<size_t>(p.start_row)]);
    const int64_t end = t.source_frame(s.fdb.row_frame[static_cast<size_t>(p.row)]);
    for (int ci : it->second) {
      const auto& c = s.cycles->cycles[static_cast<size_t>(ci)];
      if (c.first > end) break;  // cycles are sorted by first frame
      const int64_t ov = std::min(end, c.last) - std::max(start, c.first) + 1;
      if (ov > 0 && static_cast<double>(ov) >= o.overlap * static_cast<double>(c.last - c.first + 1))
        r.cycles.push_back(ci);
    }
  }
  std::sort(r.cycles.begin(), r.cycles.end());
  r.cycles.erase(std::unique(r.cycles.begin(), r.cycles.end()), r.cycles.end());
  return r;
}

std::vector<int> k_schedule(const EvalOptions& o, int cap) {
  std::vector<int> ks;
  for (double k = o.k_start; k < cap; k = std::max(k + 1, std::ceil(k * o.k_growth)))
    ks.push_back(static_cast<int>(k));
  ks.push_back(cap);
  return ks;
}

QueryCurve numerical_curve(const SearchSpace& s, const Query& q, const EvalOptions& o, int cap) {
  QueryCurve curve;
  curve.query = *q.cycle;
  curve.class_cycles = q.class_cycles;
  curve.precision_at_recall = kNaN;
  for (int k : k_schedule(o, cap)) {
    const Retrieved r = retrieve(s, q, k, o);
    PrPoint p;
    p.k = k;
    p.retrieved = static_cast<int>(r.cycles.size());
    for (int ci : r.cycles) p.relevant += s.cycles->cycles[static_cast<size_t>(ci)].label == q.cycle->label;
    p.matches = r.matches;
    // Nothing retrieved: no false retrievals either (precision 1 by convention).
    p.precision = p.retrieved > 0 ? static_cast<double>(p.relevant) / p.retrieved : 1.0;
    p.recall = q.class_cycles > 0 ? static_cast<double>(p.relevant) / q.class_cycles : 0.0;
    curve.forbidden_matches += r.forbidden;
    curve.points.push_back(p);
    if (curve.k_at_recall == 0 && p.recall >= o.recall_level - 1e-12) {
      curve.k_at_recall = k;
      curve.precision_at_recall = p.precision;
    }
    if (p.relevant >= q.class_cycles) {
      curve.complete = true;
      break;
    }
  }
  return curve;
}

// Queries per class: all, or at most n evenly spread over each class's cycles.
std::vector<int> pick_queries(const CycleTable& t, int n) {
  std::map<std::string, std::vector<int>> by_class;
  for (size_t i = 0; i < t.cycles.size(); ++i) by_class[t.cycles[i].label].push_back(static_cast<int>(i));
  std::vector<int> out;
  for (auto& [label, ids] : by_class) {
    if (n <= 0 || static_cast<int>(ids.size()) <= n) {
      out.insert(out.end(), ids.begin(), ids.end());
      continue;
    }
    for (int j = 0; j < n; ++j)
      out.push_back(ids[static_cast<size_t>((static_cast<int64_t>(j) * 2 + 1) *
                                            static_cast<int64_t>(ids.size()) / (2 * n))]);
  }
  std::sort(out.begin(), out.end());
  return out;
}

void summarise_class(ClassRetrieval& c, const EvalOptions& o) {
  std::vector<std::pair<double, int>> reached;
  for (size_t i = 0; i < c.queries.size(); ++i)
    if (c.queries[i].k_at_recall > 0)
      reached.push_back({c.queries[i].precision_at_recall, static_cast<int>(i)});
  c.reached = static_cast<int>(reached.size());
  c.mean_precision_at_recall = kNaN;
  c.min_precision_at_recall = kNaN;
  if (!reached.empty()) {
    double sum = 0, mn = 1;
    for (auto& [p, i] : reached) sum += p, mn = std::min(mn, p);
    c.mean_precision_at_recall = sum / static_cast<double>(reached.size());
    c.min_precision_at_recall = mn;
    std::sort(reached.begin(), reached.end());
    c.representative = reached[(reached.size() - 1) / 2].second;
  } else if (!c.queries.empty()) {
    c.representative = 0;
  }
  (void)o;
  c.mean_interpolated_precision.assign(101, 0.0);
  for (const auto& q : c.queries)
    for (int r = 0; r <= 100; ++r) {
      double best = 0;
      for (const auto& p : q.points)
        if (p.recall >= r / 100.0 - 1e-12) best = std::max(best, p.precision);
      c.mean_interpolated_precision[r] += best / static_cast<double>(c.queries.size());
    }
}

std::string fmt_pct(double x) { return std::isnan(x) ? "-" : fmt::format("{:.1f}", 100 * x); }

}  // namespace

bool EvalOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (feature_sets.empty()) return fail("no feature sets");
  if (!(fps >= 0)) return fail("fps must be >= 0");
  try {
    parse_hoof(hoof);
  } catch (const Error&) {
    return fail("hoof must be lf, rf, lh or rh, found '" + hoof + "'");
  }
  if (!graph.IsValid(error)) return false;
  if (graph.window != 0) return fail("graph.window must be 0 (a match covers the whole query cycle)");
  if (graph.allow_zero_step) return fail("graph.allow_zero_step must be off (use logical_zero_step)");
  if (k_start < 1 || k_cap < k_start) return fail("need 1 <= k_start <= k_cap");
  if (!(k_growth > 1)) return fail("k_growth must be > 1");
  if (!(overlap > 0 && overlap <= 1)) return fail("overlap must be in (0, 1]");
  if (!(recall_level > 0 && recall_level <= 1)) return fail("recall_level must be in (0, 1]");
  if (max_queries_per_class < 0) return fail("max_queries_per_class must be >= 0");
  if (logical_k < 1) return fail("logical_k must be >= 1");
  if (!(logical_k_per_cycle >= 0) || !std::isfinite(logical_k_per_cycle))
    return fail("logical_k_per_cycle must be >= 0 (0 = the fixed logical_k)");
  if (logical_max_iterations < 1) return fail("logical_max_iterations must be >= 1");
  if (!(logical_cost_ratio == 0 || logical_cost_ratio >= 1))
    return fail("logical_cost_ratio must be 0 (off) or >= 1");
  if (!numerical && !logical) return fail("nothing to do: neither numerical nor logical");
  return true;
}

int EvalOptions::logical_k_for(int64_t cycles, int64_t rows) const {
  const double k = logical_k_per_cycle > 0
                       ? std::max(1.0, std::round(logical_k_per_cycle * static_cast<double>(cycles)))
                       : static_cast<double>(logical_k);
  return static_cast<int>(std::min<double>(k, static_cast<double>(std::max<int64_t>(rows, 1))));
}

std::vector<CycleRef> database_cycles(const Database& db, const std::string& hoof) {
  return load_cycles(db, hoof, "").cycles;
}

namespace {

// The database's cycles and, with a test database, the query set's; the queries picked.
struct CycleSets {
  CycleTable db, test;
  bool same_db = true;
  std::vector<int> picked;  // query cycle indices into queries()
  const CycleTable& queries() const { return same_db ? db : test; }
};

void check_options(const EvalOptions& options, bool same_db) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("evaluation: " + error);
  if (same_db && options.exclude == Exclude::kNone)
    throw InvalidArgument(
        "evaluation: queries from the database itself would find themselves; use --exclude same-trial, "
        "same-session or same-subject, or --test with a separate database");
}

// Loads both cycle tables, fills the evaluation's cycle count and classes and picks the
// queries; throws when either side has no cycles.
CycleSets load_cycle_sets(const Database& db, const Database* test, const EvalOptions& options,
                          RetrievalEvaluation& ev) {
  CycleSets c;
  c.same_db = test == nullptr;
  c.db = load_cycles(db, options.hoof, options.markerset);
  if (!c.same_db) c.test = load_cycles(*test, options.hoof, options.markerset);
  if (c.db.cycles.empty())
    throw InvalidArgument("evaluation: database " + ev.database + " has no stride cycles");
  if (c.queries().cycles.empty())
    throw InvalidArgument("evaluation: test database " + ev.test_database + " has no stride cycles");
  ev.database_cycles = static_cast<int>(c.db.cycles.size());
  std::set<std::string> labels;
  for (const auto& cy : c.queries().cycles) labels.insert(cy.label);
  ev.classes.assign(labels.begin(), labels.end());
  c.picked = pick_queries(c.queries(), options.max_queries_per_class);
  return c;
}

// Counts searched queries into a per-mille progress bar.
struct WorkCounter {
  Progress* progress = nullptr;
  int64_t total = 0, done = 0;
  void step() {
    ++done;
    if (progress && total > 0) progress->update(done * 1000 / total);
  }
};

// One feature set's search: the database features and index, the query features and the
// prepared queries (kNN sets at the largest k either search needs).
struct FeatureSearch {
  SearchSpace space;
  FeatureDatabase test_fdb;  // empty when the queries come from the database
  std::vector<Query> queries;
  int cap = 0;  // largest k of the numerical search
  int skipped = 0;
};

// Builds `f` in place (the index points into f.space.fdb's values, so `f` must not move).
void build_feature_search(FeatureSearch& f, FeatureSet set, const Database& db, const Database* test,
                          const CycleSets& cs, const EvalOptions& options) {
  features::FeatureOptions fo;
  fo.set = set;
  fo.fps = options.fps;
  fo.markerset = options.markerset;
  SearchSpace& s = f.space;
  s.fdb = features::build_feature_database(db, fo);
  s.index.emplace(s.fdb.values().data(), s.fdb.rows(), s.fdb.dim());
  s.cycles = &cs.db;
  if (!cs.same_db) f.test_fdb = features::build_feature_database(*test, fo);
  const FeatureDatabase& qdb = cs.same_db ? s.fdb : f.test_fdb;

  f.cap = static_cast<int>(std::min<int64_t>(options.k_cap, s.fdb.rows()));
  const int kmax = std::max(
      options.numerical ? f.cap : 0,
      options.logical ? options.logical_k_for(static_cast<int64_t>(cs.db.cycles.size()), s.fdb.rows()) : 0);
  const CycleTable& qc = cs.queries();
  for (int qi : cs.picked) {
    const auto rows = query_rows(qdb, qc.cycles[static_cast<size_t>(qi)]);
    if (rows.empty()) {
      ++f.skipped;
      continue;
    }
    f.queries.push_back(
        prepare_query(s, qdb, qc.cycles[static_cast<size_t>(qi)], cs.same_db, options.exclude, kmax, rows));
  }
}

// The numerical precision-recall curves of every query, by class; records each class's
// representative query as an index into `qc` in `representative_seed`.
FeatureRetrieval run_numerical(const FeatureSearch& f, FeatureSet set, const CycleTable& qc,
                               const EvalOptions& options, std::map<std::string, int>& representative_seed,
                               WorkCounter& work) {
  const auto t0 = std::chrono::steady_clock::now();
  FeatureRetrieval fr;
  fr.set = set;
  std::map<std::string, ClassRetrieval> by_class;
  for (const auto& q : f.queries) {
    auto& c = by_class[q.cycle->label];
    c.label = q.cycle->label;
    c.queries.push_back(numerical_curve(f.space, q, options, f.cap));
    work.step();
  }
  for (auto& [label, c] : by_class) {
    summarise_class(c, options);
    if (c.representative >= 0) {
      const auto& rq = c.queries[static_cast<size_t>(c.representative)].query;
      for (size_t i = 0; i < qc.cycles.size(); ++i)
        if (qc.cycles[i].trial == rq.trial && qc.cycles[i].first == rq.first)
          representative_seed[label] = static_cast<int>(i);
    }
    fr.classes.push_back(std::move(c));
  }
  fr.seconds = seconds_since(t0);
  return fr;
}

// Results of database cycles as queries of the logical search, computed on first use and
// shared by all seeds (they do not depend on the seed).
class DatabaseResults {
 public:
  DatabaseResults(const SearchSpace& s, const EvalOptions& o, int k, Acceptance accept)
      : s_(s), o_(o), k_(k), accept_(accept), have_(s.cycles->cycles.size(), 0), memo_(have_.size()) {}
  const std::vector<int>& operator()(int ci) {
    const size_t i = static_cast<size_t>(ci);
    if (!have_[i]) {
      const auto& c = s_.cycles->cycles[i];
      const auto rows = query_rows(s_.fdb, c);
      if (!rows.empty())
        memo_[i] =
            retrieve(s_, prepare_query(s_, s_.fdb, c, true, o_.exclude, k_, rows), k_, o_, accept_).cycles;
      have_[i] = 1;
    }
    return memo_[i];
  }

 private:
  const SearchSpace& s_;
  const EvalOptions& o_;
  int k_;
  Acceptance accept_;
  std::vector<int8_t> have_;
  std::vector<std::vector<int>> memo_;
};

// One seed's iterations: every cycle retrieved in one iteration is a query of the next,
// until an iteration adds nothing new or max_iterations.
LogicalRun logical_run(const SearchSpace& s, const Query& q, int k, const EvalOptions& options,
                       const Acceptance& accept, DatabaseResults& db_result) {
  const CycleTable& dbc = *s.cycles;
  LogicalRun run;
  run.seed = *q.cycle;
  run.class_cycles = q.class_cycles;
  // Cycles the seed may not find stay out, whoever retrieves them.
  std::vector<uint8_t> found(dbc.cycles.size(), 0);
  for (size_t ci = 0; ci < dbc.cycles.size(); ++ci) {
    const int ti = s.fdb.trial_index(dbc.cycles[ci].trial);
    if (ti < 0 || !q.allowed[static_cast<size_t>(ti)]) found[ci] = 1;  // never counted
  }
  std::vector<int> frontier;
  const std::vector<int> first = retrieve(s, q, k, options, accept).cycles;
  for (int ci : first)
    if (!found[static_cast<size_t>(ci)]) frontier.push_back(ci);
  for (int it = 0; it < options.logical_max_iterations; ++it) {
    std::vector<int> fresh;
    if (it == 0) {
      fresh = frontier;
    } else {
      std::set<int> next;
      for (int ci : frontier)
        for (int cj : db_result(ci))
          if (!found[static_cast<size_t>(cj)]) next.insert(cj);
      fresh.assign(next.begin(), next.end());
    }
    if (fresh.empty()) {
      run.converged = true;
      break;
    }
    int wrong = 0;
    for (int ci : fresh) {
      found[static_cast<size_t>(ci)] = 1;
      wrong += dbc.cycles[static_cast<size_t>(ci)].label != q.cycle->label;
    }
    run.new_cycles.push_back(static_cast<int>(fresh.size()));
    run.new_false.push_back(wrong);
    run.found += static_cast<int>(fresh.size());
    run.false_positives += wrong;
    frontier = std::move(fresh);
  }
  assert(run.new_cycles.size() == run.new_false.size());
  return run;
}

// Adds one seed's run to its class's sums (means are divided at the end).
void add_run(ClassLogical& c, const LogicalRun& run, bool is_representative) {
  ++c.seeds;
  const double frac =
      run.class_cycles > 0 ? static_cast<double>(run.found - run.false_positives) / run.class_cycles : 0.0;
  c.mean_iterations += run.iterations();
  c.max_iterations = std::max(c.max_iterations, run.iterations());
  c.mean_found_fraction += frac;
  c.min_found_fraction = c.seeds == 1 ? frac : std::min(c.min_found_fraction, frac);
  c.seeds_with_false_positives += run.false_positives > 0;
  c.total_false_positives += run.false_positives;
  if (is_representative) c.representative = run;
  c.runs.push_back(run);
}

// The logical search from every query as a seed, by class.
FeatureLogical run_logical(const FeatureSearch& f, FeatureSet set, const CycleTable& qc,
                           const EvalOptions& options, const std::map<std::string, int>& representative_seed,
                           WorkCounter& work) {
  const auto t0 = std::chrono::steady_clock::now();
  const SearchSpace& s = f.space;
  const int lk = options.logical_k_for(static_cast<int64_t>(s.cycles->cycles.size()), s.fdb.rows());
  const Acceptance accept{options.logical_zero_step, options.logical_cost_ratio};
  DatabaseResults db_result(s, options, lk, accept);
  FeatureLogical fl;
  fl.set = set;
  fl.k = lk;
  std::map<std::string, ClassLogical> by_class;
  for (const auto& q : f.queries) {
    const LogicalRun run = logical_run(s, q, lk, options, accept, db_result);
    auto& c = by_class[q.cycle->label];
    c.label = q.cycle->label;
    auto rs = representative_seed.find(c.label);
    // The numerical representative's seed, else the class's first seed (c.seeds is 0 here).
    const bool is_rep = rs != representative_seed.end()
                            ? (&qc.cycles[static_cast<size_t>(rs->second)] == q.cycle)
                            : c.seeds == 0;
    add_run(c, run, is_rep);
    work.step();
  }
  for (auto& [label, c] : by_class) {
    if (c.seeds > 0) {
      c.mean_iterations /= c.seeds;
      c.mean_found_fraction /= c.seeds;
    }
    fl.classes.push_back(std::move(c));
  }
  fl.seconds = seconds_since(t0);
  return fl;
}

}  // namespace

RetrievalEvaluation evaluate_retrieval(const Database& db, const Database* test, const EvalOptions& options,
                                       Progress* progress) {
  check_options(options, test == nullptr);
  RetrievalEvaluation ev;
  ev.options = options;
  ev.database = db.path().string();
  if (test) ev.test_database = test->path().string();
  const CycleSets cs = load_cycle_sets(db, test, options, ev);

  WorkCounter work{progress, static_cast<int64_t>(options.feature_sets.size()) *
                                 static_cast<int64_t>(cs.picked.size()) *
                                 ((options.numerical ? 1 : 0) + (options.logical ? 1 : 0))};
  for (FeatureSet set : options.feature_sets) {
    FeatureSearch f;
    build_feature_search(f, set, db, test, cs, options);
    ev.skipped_queries = std::max(ev.skipped_queries, f.skipped);
    ev.query_cycles = static_cast<int>(f.queries.size());
    std::map<std::string, int> representative_seed;  // label -> query cycle index (cs.queries())
    if (options.numerical)
      ev.numerical.push_back(run_numerical(f, set, cs.queries(), options, representative_seed, work));
    if (options.logical)
      ev.logical.push_back(run_logical(f, set, cs.queries(), options, representative_seed, work));
  }
  if (progress) progress->finish();
  return ev;
}

std::string RetrievalEvaluation::retrieval_json() const {
  using nlohmann::json;
  json j = {{"database", database},
            {"test_database", test_database},
            {"fps", options.fps},
            {"exclude", exclude_name(options.exclude)},
            {"hoof", options.hoof},
            {"s_max", options.graph.s_max},
            {"k_start", options.k_start},
            {"k_growth", options.k_growth},
            {"k_cap", options.k_cap},
            {"overlap", options.overlap},
            {"recall_level", options.recall_level},
            {"database_cycles", database_cycles},
            {"query_cycles", query_cycles},
            {"skipped_queries", skipped_queries},
            {"classes", classes}};
  j["feature_sets"] = json::array();
  for (const auto& fr : numerical) {
    json f = {{"features", features::feature_set_name(fr.set)},
              {"seconds", fr.seconds},
              {"classes", json::array()}};
    for (const auto& c : fr.classes) {
      json cj = {{"label", c.label},
                 {"queries_used", c.queries.size()},
                 {"reached", c.reached},
                 {"mean_precision_at_recall", c.mean_precision_at_recall},
                 {"min_precision_at_recall", c.min_precision_at_recall},
                 {"representative", c.representative},
                 {"mean_interpolated_precision", c.mean_interpolated_precision},
                 {"queries", json::array()}};
      for (const auto& q : c.queries) {
        json qj = {{"trial", q.query.trial_name},
                   {"trial_id", q.query.trial},
                   {"first", q.query.first},
                   {"last", q.query.last},
                   {"class_cycles", q.class_cycles},
                   {"precision_at_recall", q.precision_at_recall},
                   {"k_at_recall", q.k_at_recall},
                   {"complete", q.complete},
                   {"forbidden_matches", q.forbidden_matches},
                   {"curve", json::array()}};
        for (const auto& p : q.points)
          qj["curve"].push_back({{"k", p.k},
                                 {"precision", p.precision},
                                 {"recall", p.recall},
                                 {"retrieved", p.retrieved},
                                 {"relevant", p.relevant},
                                 {"matches", p.matches}});
        cj["queries"].push_back(std::move(qj));
      }
      f["classes"].push_back(std::move(cj));
    }
    j["feature_sets"].push_back(std::move(f));
  }
  return j.dump(1);
}

namespace {
// Per seed: [trial, first frame, found of its class, false positives], compact for the JSON.
nlohmann::json seed_summary(const std::vector<LogicalRun>& runs) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& r : runs)
    a.push_back({r.seed.trial_name, r.seed.first, r.found - r.false_positives, r.false_positives});
  return a;
}
}  // namespace

std::string RetrievalEvaluation::logical_json() const {
  using nlohmann::json;
  json j = {{"database", database},
            {"test_database", test_database},
            {"k", options.logical_k},
            {"exclude", exclude_name(options.exclude)},
            {"fps", options.fps},
            {"s_max", options.graph.s_max},
            {"zero_step", options.logical_zero_step},
            {"cost_ratio", options.logical_cost_ratio},
            {"k_per_cycle", options.logical_k_per_cycle},
            {"feature_sets", json::array()}};
  for (const auto& fl : logical) {
    json f = {{"features", features::feature_set_name(fl.set)},
              {"k", fl.k},
              {"seconds", fl.seconds},
              {"classes", json::array()}};
    for (const auto& c : fl.classes) {
      const auto& r = c.representative;
      f["classes"].push_back({{"label", c.label},
                              {"seeds", c.seeds},
                              {"mean_iterations", c.mean_iterations},
                              {"max_iterations", c.max_iterations},
                              {"mean_found_fraction", c.mean_found_fraction},
                              {"min_found_fraction", c.min_found_fraction},
                              {"seeds_with_false_positives", c.seeds_with_false_positives},
                              {"total_false_positives", c.total_false_positives},
                              {"seeds_found", seed_summary(c.runs)},
                              {"representative",
                               {{"trial", r.seed.trial_name},
                                {"first", r.seed.first},
                                {"last", r.seed.last},
                                {"new_cycles", r.new_cycles},
                                {"new_false", r.new_false},
                                {"found", r.found},
                                {"false_positives", r.false_positives},
                                {"class_cycles", r.class_cycles},
                                {"iterations", r.iterations()},
                                {"converged", r.converged}}}});
    }
    j["feature_sets"].push_back(std::move(f));
  }
  return j.dump(1);
}

report::Table RetrievalEvaluation::headline() const {
  report::Table t;
  t.title = "Retrieval of stride cycles (" +
            (test_database.empty() ? "exclude " + exclude_name(options.exclude)
                                   : std::string("queries from the test database")) +
            fmt::format(", {:g} Hz)", options.fps);
  t.header = {
      "features", "class",    "queries", "P@R" + fmt::format("{:g}", 100 * options.recall_level) + " rep %",
      "mean %",   "min %",    "reached", "logical iter",
      "found %",  "false pos"};
  for (const auto& set : options.feature_sets) {
    const FeatureRetrieval* fr = nullptr;
    const FeatureLogical* fl = nullptr;
    for (const auto& x : numerical)
      if (x.set == set) fr = &x;
    for (const auto& x : logical)
      if (x.set == set) fl = &x;
    for (const auto& label : classes) {
      std::vector<std::string> row = {features::feature_set_name(set), label};
      const ClassRetrieval* c = nullptr;
      if (fr)
        for (const auto& x : fr->classes)
          if (x.label == label) c = &x;
      if (c) {
        const double rep = c->representative >= 0
                               ? c->queries[static_cast<size_t>(c->representative)].precision_at_recall
                               : kNaN;
        row.insert(row.end(), {std::to_string(c->queries.size()), fmt_pct(rep),
                               fmt_pct(c->mean_precision_at_recall), fmt_pct(c->min_precision_at_recall),
                               fmt::format("{}/{}", c->reached, c->queries.size())});
      } else {
        row.insert(row.end(), {"-", "-", "-", "-", "-"});
      }
      const ClassLogical* l = nullptr;
      if (fl)
        for (const auto& x : fl->classes)
          if (x.label == label) l = &x;
      if (l) {
        row.insert(
            row.end(),
            {fmt::format("{} (mean {:.1f})", l->representative.iterations(), l->mean_iterations),
             fmt::format("{:.1f}", 100 * l->mean_found_fraction), std::to_string(l->total_false_positives)});
      } else {
        row.insert(row.end(), {"-", "-", "-"});
      }
      t.rows.push_back(std::move(row));
    }
  }
  return t;
}

namespace {

// Shared by both figures: one panel per class, a colour per feature set, the query source.
struct FigureStyle {
  int panels = 1;
  std::string where;
  const char* colour(FeatureSet s) const {
    static const char* colours[] = {"#1b9e77", "#d95f02", "#7570b3"};
    return colours[static_cast<int>(s) % 3];
  }
};

FigureStyle figure_style(const RetrievalEvaluation& ev) {
  FigureStyle st;
  st.panels = std::max<int>(1, static_cast<int>(ev.classes.size()));
  st.where = ev.test_database.empty() ? "exclude " + exclude_name(ev.options.exclude) : "test database";
  return st;
}

// Fig. 2: a panel per class, per feature set the representative query's curve and the
// class mean (dashed).
void precision_recall_figure(const RetrievalEvaluation& ev, const std::filesystem::path& dir) {
  const FigureStyle st = figure_style(ev);
  const int panels = st.panels;
  const std::string& where = st.where;
  auto colour = [&](FeatureSet s) { return st.colour(s); };
  std::string script, data;
  int block = 0;
  script += fmt::format("set multiplot layout 1,{} title 'Precision-recall of stride cycles ({}, {:g} Hz)'\n",
                        panels, where, ev.options.fps);
  script +=
      "set xrange [0:1.02]\nset yrange [0:1.02]\nset xlabel 'recall'\nset ylabel 'precision'\n"
      "set key bottom left\nset grid\n";
  for (const auto& label : ev.classes) {
    std::string plot;
    for (const auto& fr : ev.numerical)
      for (const auto& c : fr.classes) {
        if (c.label != label || c.representative < 0) continue;
        const auto& q = c.queries[static_cast<size_t>(c.representative)];
        data += fmt::format("$d{} << EOD\n0 1\n", block);
        for (const auto& p : q.points) data += fmt::format("{:.5f} {:.5f}\n", p.recall, p.precision);
        data += "EOD\n";
        plot +=
            fmt::format("{}$d{} using 1:2 with linespoints pt 7 ps 0.4 lw 2 lc rgb '{}' title '{}'",
                        plot.empty() ? "" : ", ", block, colour(fr.set), features::feature_set_name(fr.set));
        ++block;
        data += fmt::format("$d{} << EOD\n", block);
        for (int r = 0; r <= 100; ++r)
          data += fmt::format("{:.2f} {:.5f}\n", r / 100.0, c.mean_interpolated_precision[r]);
        data += "EOD\n";
        plot += fmt::format(", $d{} using 1:2 with lines dt 2 lw 1 lc rgb '{}' title '{} mean of {}'", block,
                            colour(fr.set), features::feature_set_name(fr.set), c.queries.size());
        ++block;
      }
    script += fmt::format("set title '{}'\n", label);
    script += plot.empty() ? "plot 2 notitle\n" : "plot " + plot + "\n";
  }
  script += "unset multiplot\n";
  report::gnuplot(data + script, dir / "precision_recall", 450 * panels, 450);
}

// Fig. 3: new cycles per iteration of the representative seed, a panel per class.
void logical_figure(const RetrievalEvaluation& ev, const std::filesystem::path& dir) {
  const FigureStyle st = figure_style(ev);
  const int panels = st.panels;
  const std::string& where = st.where;
  auto colour = [&](FeatureSet s) { return st.colour(s); };
  std::string script, data;
  int block = 0;
  script +=
      fmt::format("set multiplot layout 1,{} title 'Logical search: new cycles per iteration (k = {}, {})'\n",
                  panels, ev.logical.front().k, where);
  script +=
      // The legend below each panel: inside, it would cover the first iterations' points.
      "set xlabel 'iteration'\nset ylabel 'new cycles'\nset key below vertical\nset grid\nset xtics 1\n"
      "set yrange [0:*]\n";
  for (const auto& label : ev.classes) {
    std::string plot;
    int maxit = 1;
    for (const auto& fl : ev.logical)
      for (const auto& c : fl.classes) {
        if (c.label != label) continue;
        const auto& r = c.representative;
        maxit = std::max(maxit, r.iterations());
        data += fmt::format("$d{} << EOD\n", block);
        for (int i = 0; i < r.iterations(); ++i)
          data += fmt::format("{} {} {}\n", i + 1, r.new_cycles[i], r.new_false[i]);
        data += "EOD\n";
        plot += fmt::format(
            "{}$d{} using 1:2 with linespoints pt 7 lw 2 lc rgb '{}' title '{} ({} found, {} false)'",
            plot.empty() ? "" : ", ", block, colour(fl.set), features::feature_set_name(fl.set), r.found,
            r.false_positives);
        ++block;
      }
    script += fmt::format("set title '{}'\nset xrange [0.5:{}]\n", label, maxit + 0.5);
    script += plot.empty() ? "plot 0 notitle\n" : "plot " + plot + "\n";
  }
  script += "unset multiplot\n";
  report::gnuplot(data + script, dir / "logical", 450 * panels, 440);
}

}  // namespace

void write_evaluation(const RetrievalEvaluation& ev, const std::filesystem::path& dir, bool figures) {
  std::filesystem::create_directories(dir);
  auto write_text = [](const std::filesystem::path& p, const std::string& text) {
    // Write beside and rename, so a failure never leaves half a file.
    const auto tmp = p.string() + ".tmp";
    {
      FILE* f = std::fopen(tmp.c_str(), "wb");
      if (!f) throw Error("quadmotion: cannot write " + tmp);
      const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
      if (std::fclose(f) != 0 || !ok) throw Error("quadmotion: cannot write " + tmp);
    }
    std::filesystem::rename(tmp, p);
  };
  if (!ev.numerical.empty()) write_text(dir / "retrieval.json", ev.retrieval_json() + "\n");
  if (!ev.logical.empty()) write_text(dir / "logical.json", ev.logical_json() + "\n");
  if (!figures) return;
  if (!ev.numerical.empty()) precision_recall_figure(ev, dir);
  if (!ev.logical.empty()) logical_figure(ev, dir);
}

}  // namespace quadmotion::eval::retrieval
