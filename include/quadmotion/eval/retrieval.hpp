// Retrieval evaluation: the paper's section 7.1 (numerical similarity, Fig. 2, and logical
// similarity, Fig. 3) on any database with stride cycles.
//
// The unit of retrieval is a stride cycle of the reference hoof (kind "cycle", label "lf" by
// default; detected cycles, source "cycles", are preferred over any other source, and trials
// without stored cycles get them detected on the fly without storing). A cycle's class is its
// trial's label.
//
// Numerical similarity: one query per cycle of the query set (the test database, or the
// database itself with an exclusion). The query is the cycle's feature frames; the LNG motion
// search (lng.hpp) runs with growing k (k_start, then x k_growth, rounded up, until every
// cycle of the query's class is retrieved or k reaches k_cap). A match is any full-length
// path of the lazy neighbourhood graph (LngGraph; no top-N overlap suppression, which would
// hide cycles next to a misaligned match), and a database cycle is retrieved at k when a
// match overlaps it by at least `overlap` of the cycle's frames. Precision = retrieved cycles of the query's
// class / retrieved cycles; recall = retrieved cycles of the class / cycles of the class that the query may
// find (excluded trials do not count). "Precision at recall 0.97" is the precision at the smallest k whose
// recall is at least 0.97 (NaN when the cap is reached first).
//
// Logical similarity (Kovar and Gleicher 2004): a seed cycle is searched with k = logical_k;
// every newly retrieved cycle becomes a query of the next iteration, until an iteration adds
// nothing (or max_iterations). Reported per iteration: new cycles and new false positives
// (cycles of another class). Search results of database cycles do not depend on the seed, so
// they are computed once and shared by all seeds; every query cycle is used as a seed.
//
// Queries never find themselves: kNN sets skip the rows `exclude` removes for the query's
// trial (same-trial, same-session, same-subject; for a test database, session and subject
// are compared by name), and excluded trials' cycles are neither retrieved nor counted. With
// one database and exclude = none a query would find itself: that is an error.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "quadmotion/database.hpp"
#include "quadmotion/features.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion {
class Progress;
}

namespace quadmotion::eval::retrieval {

using quadmotion::retrieval::Exclude;

struct EvalOptions {
  std::vector<features::FeatureSet> feature_sets = {features::FeatureSet::kPos, features::FeatureSet::kVel,
                                                    features::FeatureSet::kAcc};
  double fps = 30.0;                      // feature rate (the paper searches at 30 Hz); 0 = own rate
  std::string markerset;                  // empty = each trial's own (see FeatureOptions)
  Exclude exclude = Exclude::kSameTrial;  // applied to every query (also with a test database)
  std::string hoof = "lf";                // reference hoof of the cycles
  // The LNG graph of both searches (s_max; window must be 0 and allow_zero_step false: the
  // logical search has its own logical_zero_step, the numerical search never stays on a frame).
  quadmotion::retrieval::LngGraphOptions graph;
  // Numerical search: k grows k_start, ceil(k * k_growth), ... up to k_cap.
  int k_start = 8;
  double k_growth = 1.25;
  int k_cap = 4096;
  double overlap = 0.5;        // fraction of a database cycle a match must cover
  double recall_level = 0.97;  // the paper's operating point
  // At most this many query cycles per class (evenly spread over the class's cycles in
  // database order); 0 = all.
  int max_queries_per_class = 0;
  bool numerical = true;
  bool logical = true;
  int logical_k = quadmotion::retrieval::LngOptions{}.k;  // the motion search's k (256)
  // k of the logical search per stride cycle of the database (0 = the fixed logical_k). A
  // pose's true neighbours are the same phase of every cycle of its class, so a fixed k covers
  // less of each cycle the larger the database: k = 256 is 3.9 frames per cycle on one VHDC
  // session (66 cycles), 1.9 on both (133), 0.8 on the synthetic DB_quad (318). Scaling k with
  // the cycles keeps the neighbourhood's share of every cycle. Default chosen by
  // cross-validation (docs/evaluation.md, "Logical search in a new session").
  double logical_k_per_cycle = 3;
  int logical_max_iterations = 50;
  // Time-warp tolerance of the logical search: also let the database stay on a frame (a
  // database motion faster than the query, e.g. a new session's slower walk).
  bool logical_zero_step = false;
  // Per-query acceptance of the logical search: a full-length path is a match only when its
  // cost is at most this multiple of the query's cheapest full-length path (0 = every full
  // path, the paper's fixed-k rule). Relative to the query's own costs, so it adapts to how
  // far the query's session is from the database.
  double logical_cost_ratio = 0;

  bool IsValid(std::string* error) const;
  // The logical search's k for a database of `cycles` stride cycles and `rows` feature rows:
  // round(logical_k_per_cycle x cycles) (at least 1), or logical_k; never more than rows.
  int logical_k_for(int64_t cycles, int64_t rows) const;
};

// One stride cycle: where it is and what class it belongs to.
struct CycleRef {
  int64_t trial = 0;  // trial id in its database
  std::string trial_name, label, session, subject;
  int64_t first = 0, last = 0;  // frames of the trial in its database, inclusive
};

struct PrPoint {
  int k = 0;
  double precision = 0, recall = 0;
  int retrieved = 0;  // database cycles retrieved
  int relevant = 0;   // of which of the query's class
  int matches = 0;    // full-length LNG paths
};

struct QueryCurve {
  CycleRef query;
  int class_cycles = 0;            // cycles of the query's class it may find (recall's denominator)
  std::vector<PrPoint> points;     // increasing k
  double precision_at_recall = 0;  // NaN when recall_level was not reached
  int k_at_recall = 0;             // 0 when not reached
  bool complete = false;           // recall 1 reached before the cap
  // Matches inside trials the exclusion forbids for this query, checked from the trial
  // metadata independently of the kNN exclusion: must be 0.
  int forbidden_matches = 0;
};

struct ClassRetrieval {
  std::string label;
  std::vector<QueryCurve> queries;
  int representative = -1;              // query with the median precision at recall (Fig. 2 shows one query)
  int reached = 0;                      // queries whose recall reached recall_level
  double mean_precision_at_recall = 0;  // over the queries that reached it (NaN if none)
  double min_precision_at_recall = 0;
  // Mean interpolated precision (max precision at recall >= r) over the queries, at
  // r = 0, 0.01, ..., 1 (101 values).
  std::vector<double> mean_interpolated_precision;
};

struct FeatureRetrieval {
  features::FeatureSet set = features::FeatureSet::kPos;
  std::vector<ClassRetrieval> classes;  // by label
  double seconds = 0;
};

struct LogicalRun {
  CycleRef seed;
  std::vector<int> new_cycles;  // per iteration (1-based: new_cycles[0] = iteration 1)
  std::vector<int> new_false;   // of which of another class
  int found = 0;                // distinct cycles found, seed excluded
  int false_positives = 0;
  int class_cycles = 0;  // cycles of the seed's class the seed may find
  int iterations() const { return static_cast<int>(new_cycles.size()); }
  bool converged = false;  // stopped because an iteration found nothing new
};

struct ClassLogical {
  std::string label;
  LogicalRun representative;  // the numerical representative's seed (else the first)
  int seeds = 0;
  double mean_iterations = 0;
  int max_iterations = 0;
  double mean_found_fraction = 0, min_found_fraction = 0;  // found / class_cycles
  int seeds_with_false_positives = 0;
  int total_false_positives = 0;
  std::vector<LogicalRun> runs;  // every seed's run, in query order
};

struct FeatureLogical {
  features::FeatureSet set = features::FeatureSet::kPos;
  int k = 0;  // the logical search's k (EvalOptions::logical_k_for)
  std::vector<ClassLogical> classes;
  double seconds = 0;
};

struct RetrievalEvaluation {
  EvalOptions options;
  std::string database, test_database;  // paths (test empty = queries from the database)
  int database_cycles = 0, query_cycles = 0;
  int skipped_queries = 0;  // query cycles with frames lacking features
  std::vector<std::string> classes;
  std::vector<FeatureRetrieval> numerical;
  std::vector<FeatureLogical> logical;

  // retrieval.json: {"database","test_database","fps","exclude","hoof","k_cap","overlap",
  //  "recall_level","database_cycles","query_cycles","skipped_queries",
  //  "feature_sets":[{"features","seconds","classes":[{"label","queries_used",
  //   "reached","mean_precision_at_recall","min_precision_at_recall","representative",
  //   "mean_interpolated_precision":[101],"queries":[{"trial","first","last","class_cycles",
  //   "precision_at_recall","k_at_recall","complete","forbidden_matches",
  //   "curve":[{"k","precision","recall","retrieved","relevant","matches"}]}]}]}]}
  // (NaN is written as null).
  std::string retrieval_json() const;
  // logical.json: {"database","test_database","k","exclude","fps","s_max","zero_step",
  //  "cost_ratio","k_per_cycle","feature_sets":[{"features","k" (the k used),"seconds",
  //  "classes":[{"label","seeds","mean_iterations","max_iterations","mean_found_fraction",
  //   "min_found_fraction","seeds_with_false_positives","total_false_positives",
  //   "seeds_found":[[trial, first frame, cycles of its class found, false positives], ...],
  //   "representative":{"trial","first","last","new_cycles":[..],"new_false":[..],"found",
  //   "false_positives","class_cycles","iterations","converged"}}]}]}
  std::string logical_json() const;
  // Headline rows: features, class, queries, precision at recall 0.97 (representative and
  // mean), k there, logical iterations / found / false positives.
  report::Table headline() const;
};

// Cycles of every trial of `db` for `hoof` (see the header paragraph for the source rules).
std::vector<CycleRef> database_cycles(const Database& db, const std::string& hoof = "lf");

// Runs the evaluation; `test` (may be null) supplies the queries. `progress` (may be null)
// is updated in per mille of the searched queries (construct it with a total of 1000).
RetrievalEvaluation evaluate_retrieval(const Database& db, const Database* test, const EvalOptions& options,
                                       Progress* progress = nullptr);

// Writes retrieval.json, logical.json and the figures precision_recall.{svg,png} (Fig. 2: a
// panel per class, a line per feature set, the representative query's curve plus the
// class mean, dashed) and logical.{svg,png} (Fig. 3: new cycles per iteration, a panel per
// class, a line per feature set) into `dir` (created if needed). Figures need gnuplot;
// without it the JSON is still written and the error is rethrown. figures = false writes
// the JSON only.
void write_evaluation(const RetrievalEvaluation& evaluation, const std::filesystem::path& dir,
                      bool figures = true);

}  // namespace quadmotion::eval::retrieval
