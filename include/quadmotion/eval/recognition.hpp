// The recognition experiments (the paper's section 7.2): every frame of every labelled
// query trial through the Recognizer, scored per method, class and group, with a confusion
// matrix, the open-set counts (queries whose class the database does not hold, where
// `unknown` is the right answer), the segment scores and the per-frame vote figures (the
// paper's figures 4 and 5). The algorithms are in recognition.hpp and segments.hpp.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/recognition.hpp"
#include "quadmotion/segments.hpp"

namespace quadmotion {
class Progress;
namespace report {
struct Table;
}  // namespace report
}  // namespace quadmotion

namespace quadmotion::eval {

struct RecognitionOptions {
  recognition::RecognizerOptions recognizer;
  std::vector<recognition::Method> methods = {recognition::Method::kKnn, recognition::Method::kLng};
  // What a query must not find: kSameTrial (split trial), kSameSession, kSameSubject; with
  // a separate test database kNone is usual (its trials are not in the database).
  quadmotion::retrieval::Exclude exclude = quadmotion::retrieval::Exclude::kSameTrial;
  // Open set: classes left out of the search database (queries of these classes stay, and
  // `unknown` is their right answer).
  std::vector<std::string> drop_classes;
  int figure_frames = 90;  // frames shown in the per-frame vote figures (0 = whole query)
  // With recognizer.gate_quantile > 0 (and recognizer.radius 0), the gate's radii are
  // calibrated (recognition::calibrate_gate) per group of queries on the search database without the
  // rows those queries may not see, leaving out the calibration trial's own subject
  // (subject split), session (session split or test database) or trial, on every
  // `gate_stride`-th trial of each subject, session and class.
  int gate_stride = 3;
  // The segmentation scored beside the per-frame labels (segments.hpp).
  recognition::SegmentOptions segments;
  bool IsValid(std::string* error) const;
};

struct Score {
  int64_t frames = 0, correct = 0, unknown = 0, wrong = 0;
  double accuracy() const { return frames ? static_cast<double>(correct) / frames : 0.0; }
  double unknown_rate() const { return frames ? static_cast<double>(unknown) / frames : 0.0; }
  void add(int truth, int label);  // truth = database class index or -1 (class not in the database)
};

struct MethodEval {
  recognition::Method method = recognition::Method::kLng;
  // Frames whose true class is in the database: correct = right label.
  Score known;
  // Frames whose true class is not in the database (open set): `unknown` is the right answer.
  Score novel;
  std::vector<Score> per_class;  // per query class (RecognitionEvaluation::query_classes)
  // confusion[true query class][predicted database class, or the last column = unknown]
  std::vector<std::vector<int64_t>> confusion;
  // Per group of queries: the query session for a session split, the subject for a subject
  // split, the test database's session for a test database, "all" otherwise.
  std::map<std::string, Score> groups;
  std::map<std::string, std::vector<Score>> group_class;  // group -> per query class
  double mean_voters = 0;                                 // per valid frame
  // The same frames labelled by their segments (recognition::segment_votes over each query trial).
  Score segments_known, segments_novel;
  std::map<std::string, Score> segment_groups;
};

// The per-frame votes of one representative query (the paper's figures 4 and 5).
struct QueryTrace {
  std::string trial, label, group;
  std::vector<recognition::FrameResult> frames;  // the first figure_frames frames
};

struct RecognitionEvaluation {
  std::string split;                       // "trial", "session", "subject" or "test"
  std::vector<std::string> classes;        // database classes (after drop_classes)
  std::vector<std::string> dropped;        // RecognitionOptions::drop_classes
  std::vector<std::string> query_classes;  // classes of the queries (database ones first)
  recognition::RecognizerOptions recognizer;
  std::string features;  // "pos", "vel", "acc", "posvel"
  double fps = 0;
  int64_t database_rows = 0, query_trials = 0, query_frames = 0, invalid_frames = 0;
  std::vector<MethodEval> methods;
  std::vector<QueryTrace> traces;            // first walk and trot query (or the first two classes)
  std::vector<std::string> figures;          // files written by write_figures (relative to its dir)
  std::map<std::string, double> radius;      // gate: LNG path radius per query group (empty: no gate)
  std::map<std::string, double> knn_radius;  // gate: kNN neighbour radius per query group
  std::map<std::string, recognition::GateRadii> gates;  // gate: both sides of the calibration per query group
  double seconds = 0;

  const MethodEval* find(recognition::Method m) const;
  std::string to_json() const;  // recognition.json (keys documented in docs/recognition.md)
  // Headline table (method x known accuracy, unknown rate, open-set unknown rate) and the
  // per-class / per-group / confusion tables for people.
  std::vector<report::Table> tables() const;
};

// Recognises every frame of every labelled query trial: the trials of `test` when given
// (no rows of `db` are then the query itself; options.exclude still applies by session or
// subject name), else every trial of `db` with options.exclude. With drop_classes the
// search runs on recognition::subset(db) without them (its index built here) while the queries keep them.
// Queries run in parallel over `threads` (0 = hardware concurrency); results do not depend on it.
RecognitionEvaluation evaluate_recognition(const features::FeatureDatabase& db, const index::KnnIndex& index,
                                           const features::FeatureDatabase* test,
                                           const RecognitionOptions& options, int threads = 1,
                                           Progress* progress = nullptr);

// Writes the figures (per-frame class votes, white = 0 to black = k, like the paper's
// figures 4 and 5) as SVG and PNG into `dir` and records them in result.figures.
void write_recognition_figures(RecognitionEvaluation& result, const std::filesystem::path& dir);

}  // namespace quadmotion::eval
