// Feature sets for retrieval and recognition (the paper's section 4.1 and 4.3).
//
// Every frame is first normalised: the root marker (Withers) is moved to the origin and the
// frame is rotated about the vertical Z axis so that the horizontal direction from the root
// to the heading marker (Sacrum) points along -X, i.e. the animal faces +X. The feature
// sets then take five points of the normalised frame, in this fixed order: head (the mean of
// the head markers), hoof LF, RF, LH, RH:
//   pos (F_M15)    the five normalised positions, 15 floats, mm;
//   vel (F_M15vel) their time derivative by central differences at the motion's own fps, mm/s;
//   acc (F_M15acc) their second derivative (central second difference), mm/s^2;
//   posvel         pos and vel side by side, 30 floats, the velocities multiplied by
//                  kPosVelSeconds (0.1 s) so that both halves are millimetres and weigh
//                  about alike (their spreads differ by about that factor on the synthetic
//                  and the VHDC data: 0.095-0.13 s); used for recognition (docs/recognition.md).
// A frame whose feature markers (root, heading, any head marker, the four hooves, and for
// vel/acc the neighbouring frames the difference needs) are missing has no feature vector:
// it is marked invalid, left out of a FeatureDatabase and counted per trial.
//
// A FeatureDatabase is the table the index and the LNG run on: one float32 row per valid
// frame of every trial (row-major, `dim` floats per row) and its RowMap (the row -> (trial,
// frame) mapping and per-trial row ranges). Rows of one trial are contiguous and in frame
// order; trials are in the database's order. Features are raw (scale 1 in every dimension:
// the paper's distances are plain Euclidean in mm, mm/s or mm/s^2); the per-dimension scale
// and spread are recorded in the layout so that a caller can see and, if wanted, change it.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "quadmotion/markerset.hpp"
#include "quadmotion/motion.hpp"

namespace quadmotion {
class Database;
}

namespace quadmotion::features {

enum class FeatureSet { kPos, kVel, kAcc, kPosVel };

inline constexpr int kNumPoints = 5;                // head, hoof LF, RF, LH, RH
inline constexpr int kFeatureDim = kNumPoints * 3;  // 15: the five points (pos, vel, acc)
// posvel: seconds the velocity half is multiplied by (mm/s -> mm).
inline constexpr double kPosVelSeconds = 0.1;

// ---- the feature-set table ----
// A feature set is a list of blocks; each block is one time derivative of the five
// normalised points (kFeatureDim floats) times a scale. The layout (offsets, names, scale)
// is computed from the table, compute_features() and the streaming features
// (backward_features) read it, so adding a set is one entry in kFeatureSets (features.cpp)
// and one test (docs/extending.md, "A feature set").
struct FeatureBlock {
  int derivative = 0;       // 0 = positions (mm), 1 = velocities (mm/s), 2 = accelerations (mm/s^2)
  double scale = 1.0;       // factor applied to the block's values
  const char* suffix = "";  // inserted before the axis in the names: "head_" + suffix + "x"
};
struct FeatureSetInfo {
  FeatureSet set = FeatureSet::kPos;
  const char* name = "";   // "pos"
  const char* alias = "";  // the paper's name ("M15"), "" = none
  const char* unit = "";   // of the values after scaling
  std::vector<FeatureBlock> blocks;
  int dim() const { return static_cast<int>(blocks.size()) * kFeatureDim; }
  int max_derivative() const;
};
// Every feature set, in enum order.
std::span<const FeatureSetInfo> feature_sets();
const FeatureSetInfo& feature_set_info(FeatureSet set);

// "pos", "vel", "acc", "posvel".
std::string feature_set_name(FeatureSet set);
// Parses a set's name (also the paper's names "M15", "M15vel", "M15acc"); throws
// InvalidArgument naming the accepted values.
FeatureSet parse_feature_set(const std::string& name);
// Parses a comma-separated list such as "pos,vel,acc".
std::vector<FeatureSet> parse_feature_sets(const std::string& list);
// The inverse of parse_feature_sets: "pos,vel,acc".
std::string join_feature_sets(std::span<const FeatureSet> sets);

// Floats per feature vector: kFeatureDim per block (30 for posvel).
int feature_dim(FeatureSet set);

// Layout of a feature vector, stored next to the data (STYLE lesson 5).
struct FeatureLayout {
  FeatureSet set = FeatureSet::kPos;
  int dim = kFeatureDim;
  std::vector<std::string> names;  // "head_x", "head_y", "head_z", "lf_x", ..., "rh_z"
  std::string unit;                // "mm", "mm/s" or "mm/s^2"
  std::vector<float> scale;        // per-dimension factor already applied to the values (1)
  std::vector<float> spread;       // per-dimension standard deviation over the rows (0 if unknown)
};
FeatureLayout feature_layout(FeatureSet set);

// Normalised five feature points of every frame: frames x 15 floats (head, LF, RF, LH, RH;
// x, y, z each), mm, root at the origin, facing +X. A frame where the root, the heading
// marker, any head marker or a hoof is missing, or where root and heading coincide
// horizontally, is NaN in all 15 values.
std::vector<float> normalised_points(const Motion& motion, const RoleIndices& roles);

// One motion's features: `frames` rows of `layout.dim` floats at `fps`; invalid rows are
// NaN and valid[f] == 0.
struct FeatureMatrix {
  FeatureLayout layout;
  double fps = 0.0;
  int64_t frames = 0;
  std::vector<float> values;   // frames * dim, row-major
  std::vector<uint8_t> valid;  // frames, 1 = has a feature vector

  int dim() const { return layout.dim; }
  const float* row(int64_t f) const { return values.data() + f * layout.dim; }
  int64_t num_valid() const;
};

// Features of a motion at its own fps. Derivatives use central differences
// (x[f+1] - x[f-1]) * fps / 2 and (x[f+1] - 2 x[f] + x[f-1]) * fps^2; at the first and last
// frame, and next to a missing frame, the one-sided difference of the nearest complete
// stencil is used (velocity: forward/backward difference; acceleration: the second
// difference of the neighbouring frame), so a fully present motion has every frame valid.
FeatureMatrix compute_features(const Motion& motion, const RoleIndices& roles, FeatureSet set);
// Same, resolving the roles of `markerset` in the motion first (throws InvalidArgument when
// a role is missing).
FeatureMatrix compute_features(const Motion& motion, const MarkerSet& markerset, FeatureSet set);
// Features of the newest frame of a stream from its normalised points (`history`, oldest
// first, kFeatureDim floats each, the newest last) by backward differences at `fps`: all
// kMissing (NaN) until history holds feature_set_info(set).max_derivative() + 1 frames.
// `out` has feature_dim(set) floats.
void backward_features(std::span<const std::vector<float>> history, double fps, FeatureSet set, float* out);

struct FeatureOptions {
  FeatureSet set = FeatureSet::kPos;
  // Resample every trial (and every query) to this rate before computing features, with
  // prepare::resample; 0 = use each trial at its own rate. The paper searches at 30 Hz.
  double fps = 0.0;
  // Marker set for all trials: a built-in name or a JSON path; empty = the marker set stored
  // with each trial (and detect_markerset() when that name is not a built-in).
  std::string markerset;
  bool IsValid(std::string* error) const;
};

// Features of a query motion with the same options as the database (resampling included).
FeatureMatrix query_features(const Motion& motion, const MarkerSet& markerset, const FeatureOptions& options);

// One trial's entry in a FeatureDatabase. Frame numbers f are at the feature rate `fps`
// (equal to source_fps when no resampling was asked for); source_frame() maps them back to
// the trial's own frame numbers in the database.
struct FeatureTrial {
  int64_t id = 0;  // trial id in the Database (or the motion's position + 1 for in-memory ones)
  std::string name, subject, session, label, take;
  double source_fps = 0.0;
  int64_t source_frames = 0;
  double fps = 0.0;
  int64_t frames = 0;     // frames at the feature rate
  int64_t first_row = 0;  // rows [first_row, first_row + num_rows) of the FeatureDatabase
  int64_t num_rows = 0;
  int64_t skipped = 0;  // frames without a feature vector (missing feature markers)

  // Database frame of feature frame f: round(f * source_fps / fps), clamped to the trial.
  int64_t source_frame(int64_t f) const;
  // Feature frame nearest to database frame sf: round(sf * fps / source_fps), clamped.
  int64_t feature_frame(int64_t sf) const;
};

// Which trial and frame every row of a feature table is: the trials with their row ranges
// and, per row, the trial index and the frame at the feature rate. Rows of one trial are
// contiguous and in frame order. A plain struct: the LNG, exclusions and recognition need
// only this, and the multi-view index keeps one beside its kd-tree (which holds the values).
// Invariant: row_trial.size() == row_frame.size() == the sum of trials' num_rows.
struct RowMap {
  std::vector<int32_t> row_trial;  // row -> index into `trials`
  std::vector<int32_t> row_frame;  // row -> frame at the feature rate
  std::vector<FeatureTrial> trials;

  int64_t rows() const { return static_cast<int64_t>(row_trial.size()); }
  // Index into `trials` of a Database trial id, or -1.
  int trial_index(int64_t trial_id) const;
  // Index into `trials` of a trial by name or numeric id text, or -1.
  int find_trial(const std::string& id_or_name) const;
  // Row of feature frame f of trials[trial_index], or -1 when that frame was skipped or
  // is out of range.
  int64_t row_of(int trial_index, int64_t frame) const;
  int64_t total_skipped() const;
};

// The feature table the index and the LNG run on: its RowMap plus one float32 row of
// layout().dim values per row (row-major). Rows are added with add() and append_trial()
// only, so values and map cannot disagree (values().size() == rows() * dim()); the values
// and the layout are read through accessors. The map's data stays public (a trial's label
// may be edited), but rows must not be added to it directly.
class FeatureDatabase : public RowMap {
 public:
  FeatureDatabase() = default;
  // An empty table of `table_layout`'s vectors at `feature_fps` (0 = each trial's own rate).
  FeatureDatabase(FeatureLayout table_layout, double feature_fps);

  double fps = 0.0;  // the requested rate (0 = each trial at its own rate)

  const FeatureLayout& layout() const { return layout_; }
  int dim() const { return layout_.dim; }
  const RowMap& map() const { return *this; }
  const float* row(int64_t r) const { return values_.data() + r * layout_.dim; }
  std::span<const float> values() const { return values_; }

  // Appends one motion as a trial (rows of its valid frames); `trial.id` and the names
  // are taken from `info`, the frame counts and rows are filled in here. The first add()
  // to a default-constructed table takes the matrix's layout.
  void add(const FeatureMatrix& features, FeatureTrial info, int64_t source_frames, double source_fps);
  // Appends trials[trial_index] of `from` (same layout) with its rows and values.
  void append_trial(const FeatureDatabase& from, int trial_index);
  // Recomputes layout().spread from the rows.
  void update_spread();

 private:
  FeatureLayout layout_;
  std::vector<float> values_;  // rows * dim, row-major
};

// Every trial of `db` (loaded one at a time), resampled when options.fps > 0.
// Throws InvalidArgument when a trial's marker set lacks a role, DatabaseError on read errors.
FeatureDatabase build_feature_database(const Database& db, const FeatureOptions& options);
// In-memory motions (tests, the synthetic generator): trial ids are 1..motions.size(), names
// and labels from each motion's meta.
FeatureDatabase build_feature_database(std::span<const Motion> motions, const MarkerSet& markerset,
                                       const FeatureOptions& options);

}  // namespace quadmotion::features
