// Action recognition (the paper's section 5 and 7.2, as DESIGN.md specifies it): which
// class (gait) is the animal in, frame by frame, from its feature vectors alone.
//
// Two voting methods share one kNN search per frame:
//   kNN voting  the k nearest database frames vote for their trial's class;
//   LNG voting  only the end poses of lazy-neighbourhood-graph paths that reach back over
//               the window vote: at the t-th frame (1-based) the paths of length min(t, w),
//               so the first frame votes like plain kNN and later frames only through
//               connected paths. Poses that are numerically close but reached from another
//               direction drop out, and a motion unlike anything in the database finds few
//               or no connected paths.
// A frame is `unknown` when it has fewer than `min_votes` votes, or when its best class
// leads the second by less than `margin` (as a fraction of the frame's votes).
//
// Distance gate (open set): a kNN neighbour farther than `radius` from the frame does not
// vote, and an LNG path votes only when its cost (mean node distance) is at most
// `path_radius`. Both are calibrated on the database alone (calibrate_gate): the recogniser
// runs over the database's own trials with each trial's subject (session, trial) left out,
// and the radii are a high quantile (0.99) of the same two numbers a query is judged by:
// each frame's nearest-neighbour distance and its cheapest voting path's cost, i.e. how far
// a new recording of a known class lies from the database. A motion unlike every class then
// finds no neighbours and no paths within the radii and comes out unknown. The gate is on by
// default in evaluate() and the CLI (gate_quantile 0.99); it needs two subjects (sessions)
// in the visible database, else there is none.
//
// The Recognizer is the online form: it takes one feature frame at a time and keeps only
// the last w kNN sets (an LngGraph with a window), so a frame costs one kNN search plus
// O(w k log k). recognize() (offline) runs the same Recognizer over a whole query, and
// evaluate() runs it over every query trial of a split. Classes are the trials' labels.
// Thread safety: a Recognizer is single-threaded; several may share one database and index.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/markerset.hpp"

namespace quadmotion {
class Database;
class Progress;
namespace report {
class HtmlReport;
struct Table;
}  // namespace report
}  // namespace quadmotion

namespace quadmotion::recognition {

enum class Method { kKnn, kLng };
std::string method_name(Method m);  // "knn", "lng"
// Parses "knn" | "lng"; throws InvalidArgument naming the accepted values.
Method parse_method(const std::string& name);
// Parses a comma-separated list such as "knn,lng" (duplicates removed, order kept).
std::vector<Method> parse_methods(const std::string& list);

// The classes of a feature database: its trials' labels, sorted, and the class of every row.
struct ClassMap {
  std::vector<std::string> names;    // sorted, unique
  std::vector<int32_t> trial_class;  // per FeatureDatabase trial
  std::vector<int32_t> row_class;    // per FeatureDatabase row
  int size() const { return static_cast<int>(names.size()); }
  int index_of(const std::string& name) const;  // -1 if absent
};
// Throws InvalidArgument ("the database has no class labels: trial X has none") when a
// trial has an empty label or the database has no trials.
ClassMap class_map(const features::RowMap& db);

struct RecognizerOptions {
  int k = 256;      // neighbours per frame
  int window = 10;  // w: LNG window in feature frames (10 at 30 Hz = 1/3 s)
  int s_max = 3;    // LNG: largest database step per query frame
  // LNG: a path may also stay on a database frame (the query slower than every database
  // motion of its class: a new animal or session walking slower). On by default: chosen by
  // cross-validation (docs/recognition.md: a new horse at 0.8 x speed 34.7% -> 100% with
  // the two-sided gate; VHDC session against session 99.08% -> 98.92%; open set unchanged).
  bool allow_zero_step = true;
  int min_votes = 1;  // fewer votes than this: unknown
  double margin = 0;  // (best - second) / votes below this: unknown; 0 = a plain majority
  bool lng = true;    // run the LNG (kNN votes are always counted; they are free)
  // LNG voting length: the paths of length min(t, w) vote; when none reaches it (the graph
  // broke within the window: a frame whose continuation fell out of the k nearest, a speed
  // the database lacks), the longest paths present vote if they cover at least
  // `path_fraction` of min(t, w). 1 = only full-length paths (the paper's rule).
  double path_fraction = 1.0;
  int max_gap = 0;  // LNG: query frames a path may skip (LngGraphOptions::max_gap)
  // LNG: voting paths whose database segments overlap in one trial are one match and cast
  // one vote (the cheapest stands for them), so a stretch of database frames that stays near
  // the query for long (a slow or still phase, whose consecutive frames all join the kNN
  // set) counts once, like a match of the motion search. false = one vote per end node.
  bool distinct_paths = false;
  // Distance gate in feature units (mm, mm/s, ...; the index's Euclidean distance): kNN
  // neighbours farther than `radius` do not vote; LNG paths whose cost exceeds
  // `path_radius` do not vote (path_radius 0 = use `radius` for the paths too). 0 and 0 = no
  // gate. Set them from calibrate_gate(); evaluate() and the CLI do that when
  // gate_quantile > 0 and radius == 0.
  double radius = 0;
  double path_radius = 0;
  // Quantile of the calibration frames' nearest-neighbour distances (-> radius) and cheapest
  // voting-path costs (-> path_radius) used by evaluate() and the CLI; 0 = no gate. The
  // default 0.99 was fixed before any open-set run (the gate then turns away about 1% of
  // the database's own frames of a left-out horse) and not tuned on the queries. The
  // Recognizer itself only uses radius and path_radius.
  double gate_quantile = 0.99;
  // Two-sided gate: calibrate_gate also runs each calibration trial with its own class left
  // out of the database (a gait the database does not have) and takes the
  // `gate_novel_quantile` of those distances per class, the smallest over the classes
  // (the class nearest to the others). When that lies beyond the one-sided radius r_known,
  // the radius becomes r_known^(1 - gate_mix) * r_novel^gate_mix: between how far a new
  // animal or session of a known class lies and how far a class the database lacks lies.
  // gate_novel_quantile 0 = the one-sided gate (r_known alone). Needs two classes.
  double gate_novel_quantile = 0.1;
  double gate_mix = 0.5;
  bool IsValid(std::string* error) const;
};

// The first gate's radius (kept for comparison; evaluate() and the CLI use calibrate_gate):
// the nearest-neighbour distance alone, for every `stride`-th database row
// not in `hidden` (rows the queries will not see either), the distance to its nearest row
// that is neither hidden nor shares its subject (`by` = kSameSubject), session
// (kSameSession) or trial (kSameTrial, kNone). Returns the `quantile` of these distances.
// Returns 0 (no gate) when the rows left visible hold fewer than two subjects (sessions)
// for kSameSubject (kSameSession): a database of one session cannot tell how far a new
// session lies. Runs the rows over `threads` (0 = all cores).
double calibrate_radius(const features::FeatureDatabase& db, const index::KnnIndex& index,
                        retrieval::Exclude by, double quantile, const index::RowRanges& hidden = {},
                        int stride = 1, int threads = 1);

// The distance gate's radii from the database alone, calibrated on exactly the numbers a
// query frame is judged by. The Recognizer (options' k, window, s_max; no gate) runs over
// every `stride`-th visible trial of each (subject, session, class) (the first always), each
// trial with its own subject (`by` = kSameSubject), session (kSameSession) or trial
// (kSameTrial, kNone) left out, and without the `hidden` rows (rows the queries will not
// see either). Over its valid frames, per left-out subject (session): the `quantile` of the
// nearest-neighbour distances and of the cheapest voting path's cost (paths of length
// min(t, w), as they vote; a frame without any counts as infinitely far; when the quantile
// lands there, the largest finite cost is taken); `radius` and `path_radius` are the
// largest of these over the subjects (sessions), so that every known animal, when it is the
// new one, keeps `quantile` of its frames (leave-one-trial-out pools all frames). Both 0 (no gate) when the
// visible rows hold fewer than two subjects (sessions) for kSameSubject (kSameSession).
// Trials run over `threads` (0 = all cores); the result does not depend on it.
struct GateRadii {
  double radius = 0;       // kNN neighbours (RecognizerOptions::radius)
  double path_radius = 0;  // LNG paths (RecognizerOptions::path_radius)
  int64_t frames = 0;      // calibration frames used
  // The two sides (0 = not measured): the one-sided radii of a new subject (session) of a
  // known class, and the novel-class radii (gate_novel_quantile, smallest over classes).
  double known_radius = 0, known_path_radius = 0;
  double novel_radius = 0, novel_path_radius = 0;
  bool empty() const { return radius <= 0 && path_radius <= 0; }
};
GateRadii calibrate_gate(const features::FeatureDatabase& db, const index::KnnIndex& index,
                         const ClassMap& classes, const RecognizerOptions& options, retrieval::Exclude by,
                         double quantile, const index::RowRanges& hidden = {}, int stride = 1,
                         int threads = 1);

// One method's votes at one frame.
struct Votes {
  std::vector<int32_t> counts;  // per class (ClassMap order)
  int32_t voters = 0;           // kNN: neighbours found; LNG: voting paths
  int label = -1;               // ClassMap index, -1 = unknown
};

struct FrameResult {
  int64_t frame = 0;  // 0-based feature frame of the query (or stream)
  bool valid = true;  // false: the frame had no feature vector; no votes, both unknown
  Votes knn, lng;     // lng is empty (no counts) when options.lng is false
  // Before the gate: distance of the nearest neighbour found (infinity: none), and the cost
  // of the cheapest LNG path of the voting length (infinity: none or options.lng false).
  double nearest = 0, best_path = 0;
  const Votes& votes(Method m) const { return m == Method::kKnn ? knn : lng; }
};

// The decision rule shared by both methods: unknown (-1) when voters < min_votes, or when
// the best class leads the second by less than margin * voters, or by nothing at all (a
// tie is never decided); otherwise the best class.
int decide(std::span<const int32_t> counts, int32_t voters, const RecognizerOptions& options);

class Recognizer {
 public:
  // `db`, `index` (built over db's rows) and `classes` (class_map(db)) must outlive the
  // recogniser. `excluded` rows are never returned by the kNN searches (a query's own
  // trial, session or subject). Throws InvalidArgument on invalid options or mismatches.
  Recognizer(const features::RowMap& db, const index::KnnIndex& index, const ClassMap& classes,
             const RecognizerOptions& options, index::RowRanges excluded = {});

  // Recognises the next frame from its feature vector (db.dim() floats). A NaN anywhere
  // makes it an invalid frame: unknown, no votes, and the graph starts again after it
  // (paths cannot cross a frame without features). The reference stays valid until the
  // next push/reset.
  const FrameResult& push(const float* feature);
  // Forgets every frame (the next frame is frame 0 and votes like kNN again).
  void reset();

  int64_t frames() const { return frames_; }
  const RecognizerOptions& options() const { return options_; }
  const ClassMap& classes() const { return *classes_; }
  // The kNN set of the latest valid frame (sorted by distance).
  std::span<const index::Neighbour> neighbours() const { return knn_; }

 private:
  const features::RowMap* db_;
  const index::KnnIndex* index_;
  const ClassMap* classes_;
  RecognizerOptions options_;
  index::RowRanges excluded_;
  retrieval::LngGraph graph_;
  std::vector<index::Neighbour> knn_;
  std::vector<std::pair<int64_t, int64_t>> segments_;  // distinct_paths: voting paths' row spans
  FrameResult result_;
  int64_t frames_ = 0;
};

// Fraction of frames per class label ("unknown" included when any frame is unknown).
using ClassFractions = std::map<std::string, double>;

struct RecognitionResult {
  std::vector<std::string> classes;  // ClassMap names
  std::vector<FrameResult> frames;
  double seconds = 0;  // wall time of the recognition (kNN + graph)
  ClassFractions summary(Method m) const;
  // The CLI's JSON: {"method", "classes", "frames": [{frame, label, votes: {class: count},
  // paths}], "summary": {class: fraction}}; `paths` is the number of voters (LNG paths, or
  // neighbours for kNN).
  std::string to_json(Method m) const;
};

// Every frame of `query` (db.dim() columns) through one Recognizer.
RecognitionResult recognize(const features::RowMap& db, const index::KnnIndex& index, const ClassMap& classes,
                            const features::FeatureMatrix& query, const RecognizerOptions& options,
                            const index::RowRanges& excluded = {});

// One frame's JSON object {frame, label, votes, paths} (used by the stream).
std::string frame_json(const FrameResult& frame, const ClassMap& classes, Method m);

// A copy of `db` holding only the trials for which keep(trial) is true (rows renumbered,
// trial order kept). Used to remove a class for open-set experiments.
features::FeatureDatabase subset(const features::FeatureDatabase& db,
                                 const std::function<bool(const features::FeatureTrial&)>& keep);

// ---- streaming input ----

// Turns a live stream of marker frames at `input_fps` into feature frames at
// `feature_fps`: feature frame j (time j / feature_fps) is interpolated linearly between
// the two input frames around it, then normalised as features::normalised_points does.
// Velocity and acceleration use backward differences (the stream cannot see the next
// frame), where the offline features use central ones. An input frame with a missing
// feature marker (NaN) makes the feature frames that need it NaN (invalid).
class StreamFeatures {
 public:
  // The input frame holds `set`'s markers in its order, x y z each, mm, Z up.
  StreamFeatures(const MarkerSet& set, features::FeatureSet features, double input_fps, double feature_fps);
  int columns() const { return static_cast<int>(names_.size()) * 3; }
  const std::vector<std::string>& marker_names() const { return names_; }
  // Adds the next input frame (columns() floats) and calls emit(feature) for each feature
  // frame that became due (zero, one or more; features::feature_dim(features) floats each).
  void add(std::span<const float> frame, const std::function<void(const float*)>& emit);
  // The same with the frame's own time stamp in seconds (a stream's Time column): feature
  // frames are interpolated at the stamped times instead of at i / input_fps. Stamps must
  // increase; one that does not is taken as the previous stamp plus 1 / input_fps.
  void add_at(double seconds, std::span<const float> frame, const std::function<void(const float*)>& emit);
  int64_t input_frames() const { return inputs_; }
  int64_t feature_frames() const { return outputs_; }

 private:
  std::vector<std::string> names_;
  RoleIndices roles_;
  features::FeatureSet set_;
  double input_fps_, feature_fps_;
  std::vector<float> previous_;                // the last input frame
  double first_time_ = 0, previous_time_ = 0;  // stamp of input frame 0; time of the last, from 0
  std::vector<std::vector<float>> history_;    // the last two normalised feature frames
  int64_t inputs_ = 0, outputs_ = 0;
};

// Parses one CSV line of `columns` numbers (commas, semicolons, tabs or spaces between
// them; an empty field or "nan" is a missing value). Returns false and sets `error`
// ("expected 21 numbers, found 20", "field 3 is not a number: 'abc'") otherwise.
// columns < 0 accepts any number of fields.
bool parse_stream_line(const std::string& line, int columns, std::vector<float>& out, std::string* error);
// When `line` is a header naming the marker columns (e.g. VHDC's "Frame","Time",HeadX,...),
// sets column_of[i] = the field holding input column i (marker i / 3, axis i % 3, named
// <marker>X, <marker>_x, <marker>.x, any case) and returns true; extra fields are ignored.
// Returns false when the line is not such a header (some field is a number).
// Throws InvalidArgument when it is a header but a marker column is missing.
bool parse_stream_header(const std::string& line, const std::vector<std::string>& markers,
                         std::vector<int>& column_of);
// The field of a header line that holds time in seconds ("Time", "time", "t", "Time (s)",
// "seconds", any case), or -1.
int stream_time_column(const std::string& line);

// ---- evaluation ----

// Settings of the segmentation of per-frame votes (segments.hpp has the model).
struct SegmentOptions {
  double min_segment_seconds = 0.5;   // shorter segments are merged into a neighbour
  double mean_segment_seconds = 5.0;  // expected length of a segment (switching probability)
  double vote_prior = 0.5;            // a: pseudo-votes per class
  double unknown_empty = 0.9;         // u_t for a frame without voters
  double unknown_voted = 0.02;        // u_t for a frame with voters
  bool IsValid(std::string* error) const;
};

struct EvalOptions {
  RecognizerOptions recognizer;
  std::vector<Method> methods = {Method::kKnn, Method::kLng};
  // What a query must not find: kSameTrial (split trial), kSameSession, kSameSubject; with
  // a separate test database kNone is usual (its trials are not in the database).
  retrieval::Exclude exclude = retrieval::Exclude::kSameTrial;
  // Open set: classes left out of the search database (queries of these classes stay, and
  // `unknown` is their right answer).
  std::vector<std::string> drop_classes;
  int figure_frames = 90;  // frames shown in the per-frame vote figures (0 = whole query)
  // With recognizer.gate_quantile > 0 (and recognizer.radius 0), the gate's radii are
  // calibrated (calibrate_gate) per group of queries on the search database without the
  // rows those queries may not see, leaving out the calibration trial's own subject
  // (subject split), session (session split or test database) or trial, on every
  // `gate_stride`-th trial of each subject, session and class.
  int gate_stride = 3;
  // The segmentation scored beside the per-frame labels (segments.hpp).
  SegmentOptions segments;
  bool IsValid(std::string* error) const;
};

struct Score {
  int64_t frames = 0, correct = 0, unknown = 0, wrong = 0;
  double accuracy() const { return frames ? static_cast<double>(correct) / frames : 0.0; }
  double unknown_rate() const { return frames ? static_cast<double>(unknown) / frames : 0.0; }
  void add(int truth, int label);  // truth = database class index or -1 (class not in the database)
};

struct MethodEval {
  Method method = Method::kLng;
  // Frames whose true class is in the database: correct = right label.
  Score known;
  // Frames whose true class is not in the database (open set): `unknown` is the right answer.
  Score novel;
  std::vector<Score> per_class;  // per query class (EvalResult::query_classes)
  // confusion[true query class][predicted database class, or the last column = unknown]
  std::vector<std::vector<int64_t>> confusion;
  // Per group of queries: the query session for a session split, the subject for a subject
  // split, the test database's session for a test database, "all" otherwise.
  std::map<std::string, Score> groups;
  std::map<std::string, std::vector<Score>> group_class;  // group -> per query class
  double mean_voters = 0;                                 // per valid frame
  // The same frames labelled by their segments (segment_votes over each query trial).
  Score segments_known, segments_novel;
  std::map<std::string, Score> segment_groups;
};

// The per-frame votes of one representative query (the paper's figures 4 and 5).
struct QueryTrace {
  std::string trial, label, group;
  std::vector<FrameResult> frames;  // the first figure_frames frames
};

struct EvalResult {
  std::string split;                       // "trial", "session", "subject" or "test"
  std::vector<std::string> classes;        // database classes (after drop_classes)
  std::vector<std::string> dropped;        // EvalOptions::drop_classes
  std::vector<std::string> query_classes;  // classes of the queries (database ones first)
  RecognizerOptions recognizer;
  std::string features;  // "pos", "vel", "acc", "posvel"
  double fps = 0;
  int64_t database_rows = 0, query_trials = 0, query_frames = 0, invalid_frames = 0;
  std::vector<MethodEval> methods;
  std::vector<QueryTrace> traces;            // first walk and trot query (or the first two classes)
  std::vector<std::string> figures;          // files written by write_figures (relative to its dir)
  std::map<std::string, double> radius;      // gate: LNG path radius per query group (empty: no gate)
  std::map<std::string, double> knn_radius;  // gate: kNN neighbour radius per query group
  std::map<std::string, GateRadii> gates;    // gate: both sides of the calibration per query group
  double seconds = 0;

  const MethodEval* find(Method m) const;
  std::string to_json() const;  // recognition.json (keys documented in docs/recognition.md)
  // Headline table (method x known accuracy, unknown rate, open-set unknown rate) and the
  // per-class / per-group / confusion tables for people.
  std::vector<report::Table> tables() const;
};

// Recognises every frame of every labelled query trial: the trials of `test` when given
// (no rows of `db` are then the query itself; options.exclude still applies by session or
// subject name), else every trial of `db` with options.exclude. With drop_classes the
// search runs on subset(db) without them (its index built here) while the queries keep them. Queries run in
// parallel over `threads` (0 = hardware concurrency); results do not depend on it.
EvalResult evaluate(const features::FeatureDatabase& db, const index::KnnIndex& index,
                    const features::FeatureDatabase* test, const EvalOptions& options, int threads = 1,
                    Progress* progress = nullptr);

// Writes the figures (per-frame class votes, white = 0 to black = k, like the paper's
// figures 4 and 5) as SVG and PNG into `dir` and records them in result.figures.
void write_figures(EvalResult& result, const std::filesystem::path& dir);

// The demo's step: builds the feature database of `db` at 30 Hz (vel features, the recognition default),
// evaluates with options.exclude (the demo uses kSameSubject), writes recognition.json and the figures into
// `dir`, and adds a heading, the headline and per-group tables and the figures to `report` (figure references
// are `figure_prefix` + file name, e.g. "figures/recognition/"). Returns the result.
EvalResult run_demo_evaluation(const Database& db, const std::filesystem::path& dir,
                               const std::string& figure_prefix, report::HtmlReport& report,
                               const EvalOptions& options = {});

}  // namespace quadmotion::recognition
