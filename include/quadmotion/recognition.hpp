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
// default in the evaluation and the CLI (gate_quantile 0.99); it needs two subjects (sessions)
// in the visible database, else there is none.
//
// The Recognizer is the online form: it takes one feature frame at a time and keeps only
// the last w kNN sets (an LngGraph with a window), so a frame costs one kNN search plus
// O(w k log k). recognize() (offline) runs the same Recognizer over a whole query, and
// eval::evaluate_recognition (eval/recognition.hpp) runs it over every query trial of a
// split. Classes are the trials' labels.
// Thread safety: a Recognizer is single-threaded; several may share one database and index.
#pragma once

#include <array>
#include <cstddef>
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

namespace quadmotion::recognition {

// The recognition methods. Each is a row of kMethods (methods.cpp) with a vote function in a
// source file of its own (knn_voting.cpp, lng_voting.cpp); results, evaluations, figures,
// the CLI and the bindings index per-method data by this enum and read names and captions
// from the table (docs/extending.md, "A recognition method").
enum class Method { kKnn, kLng };
inline constexpr size_t kMethodCount = 2;

struct Votes;
struct FrameResult;
struct VoteContext;  // what a vote function sees (src/recognition/voting.hpp)

struct MethodInfo {
  Method method;
  const char* name;            // CLI, JSON keys and file names: "knn", "lng"
  const char* title;           // for people: "kNN", "LNG"
  const char* figure;          // the paper's figure of its per-frame votes: "fig4", "fig5"
  const char* figure_caption;  // the report's caption of that figure
  bool uses_graph;             // votes from the LNG (RecognizerOptions::lng switches it off)
  // Fills the frame's votes (counts zeroed, one per class) from the kNN set and the graph.
  void (*vote)(const VoteContext& context, Votes& votes, FrameResult& frame);
};
// In Method order: kMethods[static_cast<size_t>(m)].method == m.
extern const std::array<MethodInfo, kMethodCount> kMethods;
const MethodInfo& method_info(Method m);
std::string method_name(Method m);  // method_info(m).name
// Parses a method's name ("knn" | "lng"); throws InvalidArgument naming the accepted values.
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
  int k = 256;  // neighbours per frame
  // The LNG: s_max (largest database step per query frame, the graph's default 3), window w
  // in feature frames (10 at 30 Hz = 1/3 s; must be >= 1 here), max_gap (query frames a path
  // may skip, 0) and allow_zero_step: a path may also stay on a database frame (the query
  // slower than every database motion of its class: a new animal or session walking
  // slower). Zero steps are on here: chosen by cross-validation (docs/recognition.md,
  // "Decisions": a new horse at 0.8 x speed 34.7% -> 100% with the two-sided gate; VHDC
  // session against session 99.08% -> 98.92%; unbounded, they let walk's frames follow tölt
  // in the open set, which max_warp below prevents).
  retrieval::LngGraphOptions graph{.allow_zero_step = true, .window = 10};
  int min_votes = 1;  // fewer votes than this: unknown
  double margin = 0;  // (best - second) / votes below this: unknown; 0 = a plain majority
  bool lng = true;    // run the LNG (kNN votes are always counted; they are free)
  // LNG voting length: the paths of length min(t, w) vote; when none reaches it (the graph
  // broke within the window: a frame whose continuation fell out of the k nearest, a speed
  // the database lacks), the longest paths present vote if they cover at least
  // `path_fraction` of min(t, w). 1 = only full-length paths (the paper's rule).
  double path_fraction = 1.0;
  // LNG: voting paths whose database segments overlap in one trial are one match and cast
  // one vote (the cheapest stands for them), so a stretch of database frames that stays near
  // the query for long (a slow or still phase, whose consecutive frames all join the kNN
  // set) counts once, like a match of the motion search. false = one vote per end node.
  bool distinct_paths = false;
  // LNG time-warp bound: a path votes only when its net rate, the database frames it
  // advances per query frame ((frame(end) - frame(start)) / (length - 1)), lies within
  // [1 / max_warp, max_warp] (half a frame of rounding allowed over the path). Each step may
  // still be 0 (zero steps) to s_max, so a query slower or faster than the database follows
  // it, but not a gait of the same footfalls at another tempo (the synthetic tölt has twice
  // the walk's stride frequency). 0 = unbounded (s_max and zero steps alone bound the steps).
  // 1.3 (over a full window of 10 frames: 7 to 12 database frames in 9 steps) was chosen by
  // cross-validation over every stand-in (docs/recognition.md, "Decisions": walk left out of
  // the database 17.09% -> 80.93% unknown, tölt 84.00% -> 98.40%, a new horse 1.25 x as fast
  // 97.97% -> 98.79%; the dog's walk clips 74.80% -> 68.80%).
  double max_warp = 1.3;
  // LNG: only the voting paths whose cost is at most (1 + path_slack) x the cheapest voting
  // path's cost vote (within the gate), so that many connected but worse paths into one class
  // do not outvote fewer, closer ones into another. 0 = every path votes.
  double path_slack = 0;
  // Distance gate in feature units (mm, mm/s, ...; the index's Euclidean distance): kNN
  // neighbours farther than `radius` do not vote; LNG paths whose cost exceeds
  // `path_radius` do not vote (path_radius 0 = use `radius` for the paths too). 0 and 0 = no
  // gate. Set them from calibrate_gate(); the evaluation and the CLI do that when
  // gate_quantile > 0 and radius == 0.
  double radius = 0;
  double path_radius = 0;
  // Quantile of the calibration frames' nearest-neighbour distances (-> radius) and cheapest
  // voting-path costs (-> path_radius) used by the evaluation and the CLI; 0 = no gate. The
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

// The first gate's radius (kept for comparison; the evaluation and the CLI use calibrate_gate):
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
  // Per method (indexed by Method); a method that uses the graph has no counts when
  // options.lng is false.
  std::array<Votes, kMethodCount> method_votes;
  // Before the gate: distance of the nearest neighbour found (infinity: none), and the cost
  // of the cheapest LNG path of the voting length (infinity: none or options.lng false).
  double nearest = 0, best_path = 0;
  const Votes& votes(Method m) const { return method_votes[static_cast<size_t>(m)]; }
  Votes& votes(Method m) { return method_votes[static_cast<size_t>(m)]; }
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

}  // namespace quadmotion::recognition
