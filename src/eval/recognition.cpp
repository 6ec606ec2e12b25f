// Recognition evaluation (include/quadmotion/eval/recognition.hpp): every frame of every
// labelled query trial through the Recognizer, scored per method, class and group, with a
// confusion matrix and the open-set counts (queries whose class the database does not hold,
// where `unknown` is the right answer).
#include "quadmotion/eval/recognition.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "quadmotion/error.hpp"
#include "quadmotion/parallel.hpp"
#include "quadmotion/progress.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion::eval {

using features::FeatureDatabase;
using recognition::ClassMap;
using recognition::FrameResult;
using recognition::GateRadii;
using recognition::Method;
using recognition::method_name;
using recognition::Recognizer;
using recognition::RecognizerOptions;
using recognition::Votes;

bool RecognitionOptions::IsValid(std::string* error) const {
  if (!recognizer.IsValid(error)) return false;
  if (!segments.IsValid(error)) return false;
  if (methods.empty()) {
    if (error) *error = "no recognition method given (expected knn, lng or both)";
    return false;
  }
  if (gate_stride < 1) {
    if (error) *error = "gate_stride must be >= 1, found " + std::to_string(gate_stride);
    return false;
  }
  if (figure_frames < 0) {
    if (error) *error = "figure_frames must be >= 0, found " + std::to_string(figure_frames);
    return false;
  }
  return true;
}

void Score::add(int truth, int label) {
  ++frames;
  if (label < 0)
    ++unknown;
  else if (label == truth)
    ++correct;
  else
    ++wrong;
}

const MethodEval* RecognitionEvaluation::find(Method m) const {
  for (const auto& me : methods)
    if (me.method == m) return &me;
  return nullptr;
}

namespace {

std::string split_name(quadmotion::retrieval::Exclude e, bool test) {
  if (test) return "test";
  switch (e) {
    case quadmotion::retrieval::Exclude::kSameSession:
      return "session";
    case quadmotion::retrieval::Exclude::kSameSubject:
      return "subject";
    default:
      return "trial";
  }
}

// The sessions of the database trials a query may see, joined with '+'.
std::string visible_sessions(const FeatureDatabase& db, const index::RowRanges& excluded) {
  std::set<std::string> s;
  for (const auto& t : db.trials)
    if (t.num_rows > 0 && !excluded.contains(t.first_row)) s.insert(t.session.empty() ? "?" : t.session);
  std::string out;
  for (const auto& x : s) out += (out.empty() ? "" : "+") + x;
  return out;
}

// What one query trial produced: per frame the label of each method.
struct TrialOutcome {
  int truth = -1;  // query class index (RecognitionEvaluation::query_classes)
  std::string group;
  std::vector<std::vector<int8_t>> labels;  // [method][frame], -1 = unknown
  std::vector<std::vector<int>> segmented;  // [method][frame], labels of the segments
  std::vector<int64_t> voters;              // [method] sum over valid frames
  int64_t valid = 0, invalid = 0;
  std::vector<FrameResult> trace;  // only for the representative queries
};

// The database the queries search: `db` itself, or for an open set `db` without the
// dropped classes (with its own index). Not copyable: it points into itself.
class SearchDatabase {
 public:
  SearchDatabase(const FeatureDatabase& db, const index::KnnIndex& index,
                 const std::vector<std::string>& drop_classes)
      : db_(&db), index_(&index) {
    if (drop_classes.empty()) return;
    reduced_ = recognition::subset(db, [&](const features::FeatureTrial& t) {
      return std::find(drop_classes.begin(), drop_classes.end(), t.label) == drop_classes.end();
    });
    if (reduced_.trials.empty())
      throw InvalidArgument("quadmotion: recognition evaluation: dropping the classes leaves no trials");
    reduced_index_ = index::KnnIndex(reduced_.values().data(), reduced_.rows(), reduced_.dim());
    db_ = &reduced_;
    index_ = &reduced_index_;
  }
  SearchDatabase(const SearchDatabase&) = delete;
  SearchDatabase& operator=(const SearchDatabase&) = delete;
  const FeatureDatabase& db() const { return *db_; }
  const index::KnnIndex& index() const { return *index_; }

 private:
  const FeatureDatabase* db_;
  const index::KnnIndex* index_;
  FeatureDatabase reduced_;
  index::KnnIndex reduced_index_;
};

// The queries: every labelled, non-empty trial of `qdb`. Sets result.query_classes: the
// database's classes first, then those only the queries have (sorted).
std::vector<int> select_queries(const FeatureDatabase& qdb, const ClassMap& classes,
                                RecognitionEvaluation& result) {
  result.query_classes = classes.names;
  std::set<std::string> novel;
  std::vector<int> queries;  // trial indices of qdb
  for (size_t ti = 0; ti < qdb.trials.size(); ++ti) {
    const auto& t = qdb.trials[ti];
    if (t.label.empty() || t.frames == 0) continue;
    queries.push_back(static_cast<int>(ti));
    if (classes.index_of(t.label) < 0) novel.insert(t.label);
  }
  result.query_classes.insert(result.query_classes.end(), novel.begin(), novel.end());
  return queries;
}

// Representative queries for the figures: the first walk and trot trial, else the first
// trials of the first two query classes.
std::vector<int> select_traces(const FeatureDatabase& qdb, const std::vector<int>& queries,
                               const std::vector<std::string>& query_classes) {
  std::vector<int> trace_trials;
  std::vector<std::string> wanted;
  for (const char* g : {"walk", "trot"})
    if (std::find(query_classes.begin(), query_classes.end(), g) != query_classes.end()) wanted.push_back(g);
  for (const auto& c : query_classes)
    if (wanted.size() < 2 && std::find(wanted.begin(), wanted.end(), c) == wanted.end()) wanted.push_back(c);
  for (const auto& w : wanted)
    for (int ti : queries)
      if (qdb.trials[static_cast<size_t>(ti)].label == w) {
        trace_trials.push_back(ti);
        break;
      }
  return trace_trials;
}

// What each query may not see and the group it is scored in.
struct QueryScope {
  const FeatureDatabase& db;      // the database the queries come from when there is no test
  const FeatureDatabase& search;  // the searched database (db without dropped classes)
  const FeatureDatabase& queries;
  bool test;
  quadmotion::retrieval::Exclude exclude;

  index::RowRanges excluded(int ti) const {
    const auto& t = queries.trials[static_cast<size_t>(ti)];
    // Trial ids of `db` survive subset(), so a query from `db` is excluded by id too.
    quadmotion::retrieval::QueryIdentity who =
        test ? quadmotion::retrieval::QueryIdentity{-1, t.session, t.subject}
             : quadmotion::retrieval::identity_of(db, ti);
    return quadmotion::retrieval::excluded_rows(search, exclude, who);
  }
  std::string group(int ti, const index::RowRanges& excluded_rows) const {
    const auto& t = queries.trials[static_cast<size_t>(ti)];
    switch (test ? quadmotion::retrieval::Exclude::kSameSession : exclude) {
      case quadmotion::retrieval::Exclude::kSameSession:
        return (t.session.empty() ? "?" : t.session) + " -> " + visible_sessions(search, excluded_rows);
      case quadmotion::retrieval::Exclude::kSameSubject:
        return t.subject.empty() ? "?" : t.subject;
      default:
        return "all";
    }
  }
};

using GateMap = std::map<std::vector<std::pair<int64_t, int64_t>>, GateRadii>;

// The distance gate: one pair of radii per set of rows the queries may not see (per
// held-out subject or session), calibrated on the search database without those rows.
// Calibration leaves out what the split leaves out: the trial's own subject, session or
// trial (a test database's queries are new sessions). Records the radii per group.
GateMap calibrate_gates(const QueryScope& scope, const index::KnnIndex& sindex, const ClassMap& classes,
                        const RecognizerOptions& ropt, const std::vector<int>& queries, int gate_stride,
                        int threads, RecognitionEvaluation& result) {
  GateMap radius_of;
  const quadmotion::retrieval::Exclude by =
      scope.test ? quadmotion::retrieval::Exclude::kSameSession : scope.exclude;
  for (int ti : queries) {
    const index::RowRanges ex = scope.excluded(ti);
    if (radius_of.count(ex.ranges)) continue;
    const GateRadii g = recognition::calibrate_gate(scope.search, sindex, classes, ropt, by,
                                                    ropt.gate_quantile, ex, gate_stride, threads);
    radius_of[ex.ranges] = g;
    if (!g.empty()) {
      const std::string group = scope.group(ti, ex);
      result.radius[group] = g.path_radius;
      result.knn_radius[group] = g.radius;
      result.gates[group] = g;
    }
  }
  return radius_of;
}

// One query trial through its own Recognizer: the label of each method per frame, the
// segments' labels, the voters and (for a traced query) the first figure_frames frames.
TrialOutcome run_query(const QueryScope& scope, const index::KnnIndex& sindex, const ClassMap& classes,
                       const RecognitionOptions& options, RecognizerOptions qopt, const GateMap* gates,
                       int ti, int truth, bool traced, const std::vector<float>& nan_row) {
  const FeatureDatabase& qdb = scope.queries;
  const auto& t = qdb.trials[static_cast<size_t>(ti)];
  const size_t nm = options.methods.size();
  index::RowRanges excluded = scope.excluded(ti);
  TrialOutcome out;
  out.truth = truth;
  out.group = scope.group(ti, excluded);
  if (gates) {
    const GateRadii& g = gates->at(excluded.ranges);
    qopt.radius = g.radius;
    qopt.path_radius = g.path_radius;
  }
  Recognizer rec(scope.search, sindex, classes, qopt, std::move(excluded));
  std::vector<FrameResult> all;  // every frame, for the segments
  all.reserve(static_cast<size_t>(t.frames));
  out.labels.assign(nm, std::vector<int8_t>(static_cast<size_t>(t.frames), -1));
  out.voters.assign(nm, 0);
  for (int64_t f = 0; f < t.frames; ++f) {
    const int64_t row = qdb.row_of(ti, f);
    const FrameResult& r = rec.push(row >= 0 ? qdb.row(row) : nan_row.data());
    if (r.valid)
      ++out.valid;
    else
      ++out.invalid;
    for (size_t m = 0; m < nm; ++m) {
      const Votes& v = r.votes(options.methods[m]);
      out.labels[m][static_cast<size_t>(f)] = static_cast<int8_t>(v.label);
      out.voters[m] += v.voters;
    }
    if (traced && (options.figure_frames == 0 || f < options.figure_frames)) out.trace.push_back(r);
    all.push_back(r);
  }
  const double fps = scope.db.fps > 0 ? scope.db.fps : 30.0;
  for (size_t m = 0; m < nm; ++m)
    out.segmented.push_back(recognition::segment_labels(
        recognition::segment_votes(all, options.methods[m], classes.size(), fps, options.segments),
        t.frames));
  return out;
}

// Adds the outcomes to the scores in query order (independent of the thread count).
void merge_outcomes(const FeatureDatabase& qdb, const std::vector<int>& queries,
                    const std::vector<TrialOutcome>& outcomes, const std::vector<Method>& method_list,
                    size_t ndb, RecognitionEvaluation& result) {
  const size_t nq = result.query_classes.size();
  const size_t nm = method_list.size();
  result.methods.resize(nm);
  int64_t valid_frames = 0;
  for (size_t m = 0; m < nm; ++m) {
    MethodEval& me = result.methods[m];
    me.method = method_list[m];
    me.per_class.assign(nq, {});
    me.confusion.assign(nq, std::vector<int64_t>(ndb + 1, 0));
  }
  for (size_t q = 0; q < queries.size(); ++q) {
    const TrialOutcome& o = outcomes[q];
    const auto& t = qdb.trials[static_cast<size_t>(queries[q])];
    result.query_trials += 1;
    result.query_frames += t.frames;
    result.invalid_frames += o.invalid;
    valid_frames += o.valid;
    const int truth_db = o.truth < static_cast<int>(ndb) ? o.truth : -1;
    for (size_t m = 0; m < nm; ++m) {
      MethodEval& me = result.methods[m];
      auto& gc = me.group_class[o.group];
      if (gc.empty()) gc.assign(nq, {});
      for (int8_t label : o.labels[m]) {
        (truth_db >= 0 ? me.known : me.novel).add(truth_db, label);
        me.per_class[static_cast<size_t>(o.truth)].add(truth_db, label);
        me.groups[o.group].add(truth_db, label);
        gc[static_cast<size_t>(o.truth)].add(truth_db, label);
        me.confusion[static_cast<size_t>(o.truth)][label < 0 ? ndb : static_cast<size_t>(label)] += 1;
      }
      for (int label : o.segmented[m]) {
        (truth_db >= 0 ? me.segments_known : me.segments_novel).add(truth_db, label);
        me.segment_groups[o.group].add(truth_db, label);
      }
      me.mean_voters += static_cast<double>(o.voters[m]);
    }
    if (!o.trace.empty()) result.traces.push_back({t.name, t.label, o.group, o.trace});
  }
  for (auto& me : result.methods) me.mean_voters = valid_frames ? me.mean_voters / valid_frames : 0.0;
}

}  // namespace

RecognitionEvaluation evaluate_recognition(const FeatureDatabase& db, const index::KnnIndex& index,
                                           const FeatureDatabase* test, const RecognitionOptions& options,
                                           int threads, Progress* progress) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quadmotion: recognition evaluation: " + error);
  const auto t0 = std::chrono::steady_clock::now();
  // Open set: the search database without the dropped classes; queries keep them.
  const SearchDatabase search(db, index, options.drop_classes);
  const FeatureDatabase& sdb = search.db();
  const ClassMap classes = recognition::class_map(sdb);
  const FeatureDatabase& qdb = test ? *test : db;
  if (qdb.dim() != db.dim() || qdb.layout().set != db.layout().set)
    throw InvalidArgument("quadmotion: recognition evaluation: the test database has other features (" +
                          features::feature_set_name(qdb.layout().set) + ") than the database (" +
                          features::feature_set_name(db.layout().set) + ")");

  RecognitionEvaluation result;
  result.split = split_name(options.exclude, test != nullptr);
  result.classes = classes.names;
  result.recognizer = options.recognizer;
  result.features = features::feature_set_name(db.layout().set);
  result.fps = db.fps;
  result.database_rows = sdb.rows();
  result.dropped = options.drop_classes;
  const std::vector<int> queries = select_queries(qdb, classes, result);
  const std::vector<int> trace_trials = select_traces(qdb, queries, result.query_classes);

  RecognizerOptions ropt = options.recognizer;
  // The graph runs when a method asked for votes from it.
  ropt.lng = std::any_of(options.methods.begin(), options.methods.end(),
                         [](Method m) { return recognition::method_info(m).uses_graph; });
  const QueryScope scope{db, sdb, qdb, test != nullptr, options.exclude};
  const bool gated = ropt.radius == 0 && ropt.path_radius == 0 && ropt.gate_quantile > 0;
  GateMap gates;
  if (gated)
    gates =
        calibrate_gates(scope, search.index(), classes, ropt, queries, options.gate_stride, threads, result);

  std::vector<TrialOutcome> outcomes(queries.size());
  std::atomic<int64_t> done_frames{0};
  parallel_for(queries.size(), threads, [&] {
    return [&, nan_row = std::vector<float>(static_cast<size_t>(db.dim()),
                                            std::numeric_limits<float>::quiet_NaN())](size_t q) {
      const int ti = queries[q];
      const auto& t = qdb.trials[static_cast<size_t>(ti)];
      const int truth =
          static_cast<int>(std::find(result.query_classes.begin(), result.query_classes.end(), t.label) -
                           result.query_classes.begin());
      const bool traced = std::find(trace_trials.begin(), trace_trials.end(), ti) != trace_trials.end();
      outcomes[q] = run_query(scope, search.index(), classes, options, ropt, gated ? &gates : nullptr, ti,
                              truth, traced, nan_row);
      done_frames += t.frames;
    };
  });
  if (progress) progress->update(done_frames.load());

  merge_outcomes(qdb, queries, outcomes, options.methods, classes.names.size(), result);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

namespace {

nlohmann::json score_json(const Score& s) {
  return {{"frames", s.frames}, {"correct", s.correct},     {"unknown", s.unknown},
          {"wrong", s.wrong},   {"accuracy", s.accuracy()}, {"unknown_rate", s.unknown_rate()}};
}

// One method's scores: methods.<m> of recognition.json.
nlohmann::json method_json(const MethodEval& me, const std::vector<std::string>& classes,
                           const std::vector<std::string>& query_classes) {
  nlohmann::json m;
  m["known"] = score_json(me.known);
  m["segments"] = {{"known", score_json(me.segments_known)}, {"novel", score_json(me.segments_novel)}};
  for (const auto& [g, sg] : me.segment_groups) m["segments"]["groups"][g] = score_json(sg);
  m["accuracy"] = me.known.accuracy();
  m["unknown_rate"] = me.known.unknown_rate();
  m["novel"] = score_json(me.novel);
  m["mean_voters"] = me.mean_voters;
  nlohmann::json pc = nlohmann::json::object();
  for (size_t c = 0; c < query_classes.size(); ++c) pc[query_classes[c]] = score_json(me.per_class[c]);
  m["per_class"] = pc;
  nlohmann::json groups_j = nlohmann::json::object();
  for (const auto& [g, s] : me.groups) {
    nlohmann::json gj = score_json(s);
    nlohmann::json gpc = nlohmann::json::object();
    const auto& gc = me.group_class.at(g);
    for (size_t c = 0; c < query_classes.size(); ++c)
      if (gc[c].frames > 0) gpc[query_classes[c]] = score_json(gc[c]);
    gj["per_class"] = gpc;
    groups_j[g] = gj;
  }
  m["groups"] = groups_j;
  std::vector<std::string> cols = classes;
  cols.push_back("unknown");
  m["confusion"] = {{"rows", query_classes}, {"columns", cols}, {"counts", me.confusion}};
  return m;
}

std::string percent(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f%%", 100.0 * x);
  return buf;
}

}  // namespace

std::string RecognitionEvaluation::to_json() const {
  nlohmann::json j;
  j["split"] = split;
  j["features"] = features;
  j["fps"] = fps;
  j["k"] = recognizer.k;
  j["window"] = recognizer.graph.window;
  j["s_max"] = recognizer.graph.s_max;
  j["min_votes"] = recognizer.min_votes;
  j["margin"] = recognizer.margin;
  j["gate_quantile"] = radius.empty() ? 0.0 : recognizer.gate_quantile;
  j["radius"] = radius;          // LNG path radius per query group; {} = no gate (or a fixed one)
  j["knn_radius"] = knn_radius;  // kNN neighbour radius per query group
  nlohmann::json gate_sides = nlohmann::json::object();
  for (const auto& [group, g] : gates)
    gate_sides[group] = {{"known_radius", g.known_radius},
                         {"known_path_radius", g.known_path_radius},
                         {"novel_radius", g.novel_radius},
                         {"novel_path_radius", g.novel_path_radius},
                         {"frames", g.frames}};
  j["gate_sides"] = gate_sides;
  j["gate_novel_quantile"] = radius.empty() ? 0.0 : recognizer.gate_novel_quantile;
  j["gate_mix"] = recognizer.gate_mix;
  j["allow_zero_step"] = recognizer.graph.allow_zero_step;
  j["max_warp"] = recognizer.max_warp;
  if (recognizer.radius > 0) j["fixed_radius"] = recognizer.radius;
  if (recognizer.path_radius > 0) j["fixed_path_radius"] = recognizer.path_radius;
  j["classes"] = classes;
  j["dropped_classes"] = dropped;
  j["query_classes"] = query_classes;
  j["database_rows"] = database_rows;
  j["query_trials"] = query_trials;
  j["query_frames"] = query_frames;
  j["invalid_frames"] = invalid_frames;
  j["seconds"] = seconds;
  nlohmann::json methods_j = nlohmann::json::object();
  for (const MethodEval& me : methods)
    methods_j[method_name(me.method)] = method_json(me, classes, query_classes);
  j["methods"] = methods_j;
  nlohmann::json traces_j = nlohmann::json::array();
  for (const QueryTrace& t : traces) {
    nlohmann::json tj;
    tj["trial"] = t.trial;
    tj["label"] = t.label;
    tj["group"] = t.group;
    tj["frames"] = t.frames.size();
    for (const MethodEval& me : methods) {
      std::vector<int32_t> voters;
      for (const auto& f : t.frames) voters.push_back(f.votes(me.method).voters);
      tj["voters"][method_name(me.method)] = voters;
    }
    traces_j.push_back(tj);
  }
  j["traces"] = traces_j;
  j["figures"] = figures;
  return j.dump(2);
}

std::vector<report::Table> RecognitionEvaluation::tables() const {
  std::vector<report::Table> out;
  const bool open_set =
      std::any_of(methods.begin(), methods.end(), [](const MethodEval& m) { return m.novel.frames > 0; });
  report::Table head;
  head.title = "Recognition (" + split + " split, " + features + " features at " +
               std::to_string(static_cast<int>(fps)) + " Hz, k = " + std::to_string(recognizer.k) +
               ", w = " + std::to_string(recognizer.graph.window) + ")";
  head.header = {"method", "frames", "correct", "unknown", "wrong", "mean voters"};
  if (open_set) head.header.insert(head.header.end(), {"novel frames", "novel unknown"});
  for (const MethodEval& me : methods) {
    std::vector<std::string> row = {
        method_name(me.method),
        std::to_string(me.known.frames),
        percent(me.known.accuracy()),
        percent(me.known.unknown_rate()),
        percent(me.known.frames ? static_cast<double>(me.known.wrong) / me.known.frames : 0),
        std::to_string(static_cast<int>(std::lround(me.mean_voters)))};
    if (open_set) {
      row.push_back(std::to_string(me.novel.frames));
      row.push_back(percent(me.novel.unknown_rate()));
    }
    head.rows.push_back(row);
  }
  out.push_back(head);

  report::Table per;
  per.title = "Per group and class (correct / unknown; a class outside the database is correct when unknown)";
  per.header = {"group", "class"};
  for (const MethodEval& me : methods) {
    per.header.push_back(method_name(me.method) + " correct");
    per.header.push_back(method_name(me.method) + " unknown");
  }
  if (!methods.empty())
    for (const auto& [g, gc] : methods.front().group_class)
      for (size_t c = 0; c < query_classes.size(); ++c) {
        if (gc[c].frames == 0) continue;
        std::vector<std::string> row = {g, query_classes[c]};
        for (const MethodEval& me : methods) {
          const Score& s = me.group_class.at(g)[c];
          const bool is_novel = c >= classes.size();
          row.push_back(is_novel ? "-" : percent(s.accuracy()));
          row.push_back(percent(s.unknown_rate()));
        }
        per.rows.push_back(row);
      }
  out.push_back(per);

  for (const MethodEval& me : methods) {
    report::Table conf;
    conf.title =
        "Confusion matrix, " + method_name(me.method) + " (rows: true class, columns: decision; frames)";
    conf.header = {"true \\ decided"};
    for (const auto& c : classes) conf.header.push_back(c);
    conf.header.push_back("unknown");
    for (size_t r = 0; r < query_classes.size(); ++r) {
      std::vector<std::string> row = {query_classes[r]};
      for (int64_t v : me.confusion[r]) row.push_back(std::to_string(v));
      conf.rows.push_back(row);
    }
    out.push_back(conf);
  }
  return out;
}

}  // namespace quadmotion::eval
