#include "server/api.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

#include "quadmotion/cycles.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/eval/recognition.hpp"
#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/markerset.hpp"
#include "quadmotion/prepare.hpp"
#include "quadmotion/recognition.hpp"
#include "quadmotion/reconstruction.hpp"
#include "server/params.hpp"

namespace quadmotion::server {
namespace {

using nlohmann::json;
namespace qf = quadmotion::features;
namespace qr = quadmotion::retrieval;
namespace qrec = quadmotion::recognition;
namespace qrc = quadmotion::reconstruction;

// Limits that keep one request from occupying the server (each is named in its 400).
constexpr int kMaxK = 1024;
constexpr int64_t kMaxMotionQueryFrames = 2000;  // LNG query length (feature frames)
constexpr double kMaxFps = 1000.0;
// The reconstruction costs 0.1-0.3 s per frame (Ceres view refinement over 512 candidate
// entries; 301 frames of horse-dlc took 80 s on a loaded 2-core machine): a request holds
// one worker for that long, so one upload is capped.
constexpr int64_t kMaxReconstructFrames = 2000;

// A float for JSON: NaN (a missing marker) becomes null.
json num(float v) { return std::isnan(v) ? json(nullptr) : json(v); }

struct Trial {
  TrialInfo info;
  Motion motion;
  MarkerSet set;
  RoleIndices roles;
  bool has_roles = false;
  std::string roles_error;                 // why the roles could not be resolved
  std::vector<std::pair<int, int>> edges;  // marker index pairs
  std::vector<Annotation> annotations;
  int feature_index = -1;  // index into the pose FeatureDatabase's trials, -1 = none
};

// Recognition state: the CLI's `recognize` defaults (vel features at 30 Hz, LNG, k 256, w 10,
// the 0.99 distance gate) so that an answer reads like the CLI's.
struct Recognition {
  qf::FeatureOptions features;
  qf::FeatureDatabase fdb;
  std::unique_ptr<index::KnnIndex> index;
  qrec::ClassMap classes;
  qrec::GateRadii gate;
  std::string error;  // set when the database cannot be recognised against (no labels, ...)
};

struct Reconstruction {
  qrc::MultiViewIndex mv;
  std::string error;
};

}  // namespace

struct Api::State {
  ApiOptions options;
  mutable std::mutex db_mutex;  // the one connection, for the lazy builds and writes
  std::unique_ptr<Database> db;
  std::vector<Trial> trials;
  qf::FeatureDatabase pose_fdb;  // pos features at each trial's own rate (the CLI's search default)
  std::unique_ptr<index::KnnIndex> pose_index;
  mutable std::mutex annotations_mutex;  // annotations change only through POST .../cycles

  mutable std::once_flag recognition_once, reconstruction_once;
  mutable std::unique_ptr<Recognition> recognition;
  mutable std::unique_ptr<Reconstruction> reconstruction;

  const Trial& trial(const std::string& id_or_name) const;
  const Recognition& recognition_state() const;
  const Reconstruction& reconstruction_state() const;

  ApiResponse info() const;
  ApiResponse list_trials(const Params& p) const;
  ApiResponse trial_meta(const Trial& t, const Params& p) const;
  ApiResponse frames(const Trial& t, const Params& p) const;
  ApiResponse cycles(const Trial& t, const Params& p) const;
  ApiResponse store_cycles(const Trial& t, const Params& p) const;
  ApiResponse search_pose(const Params& p) const;
  ApiResponse search_pose_posted(const Params& p, const std::string& body) const;
  ApiResponse search_motion(const Params& p) const;
  ApiResponse recognize(const Params& p, const std::string* body) const;
  ApiResponse reconstruct(const Params& p, const std::string& body) const;

  json pose_answer(const float* feature, int k, qr::Exclude exclude, const qr::QueryIdentity& who,
                   const Trial* query_trial, int64_t query_frame) const;
};

bool ApiOptions::IsValid(std::string* error) const {
  if (database.empty()) {
    if (error) *error = "no database given";
    return false;
  }
  if (max_body_bytes < 1024 || max_body_bytes > (size_t{1} << 30)) {
    if (error)
      *error = "the upload limit must lie in [1 KiB, 1 GiB], found " + std::to_string(max_body_bytes);
    return false;
  }
  return true;
}

ApiResponse error_response(int status, const std::string& message) {
  ApiResponse r;
  r.status = status;
  // Messages may quote request bytes that are not UTF-8: replaced, never thrown on.
  r.body = json{{"status", status}, {"error", message}}.dump(-1, ' ', false, json::error_handler_t::replace);
  return r;
}

namespace {

ApiResponse json_response(const json& j) {
  ApiResponse r;
  r.body = j.dump(-1, ' ', false, json::error_handler_t::replace);
  return r;
}

json trial_summary(const Trial& t) {
  return {{"id", t.info.id},           {"name", t.info.name},     {"subject", t.info.subject},
          {"session", t.info.session}, {"label", t.info.label},   {"take", t.info.take},
          {"fps", t.info.fps},         {"frames", t.info.frames}, {"markerset", t.set.name}};
}

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> out;
  size_t pos = 1;
  while (pos <= path.size()) {
    size_t slash = path.find('/', pos);
    if (slash == std::string::npos) slash = path.size();
    out.push_back(path.substr(pos, slash - pos));
    pos = slash + 1;
  }
  if (!out.empty() && out.back().empty()) out.pop_back();
  return out;
}

qr::Exclude parse_exclude_param(const Params& p, const std::string& fallback) {
  return qr::parse_exclude(
      p.choice("exclude", {"none", "same-trial", "same-session", "same-subject"}, fallback));
}

// Heading angle (radians) of a frame: the horizontal direction root -> heading marker.
std::optional<std::array<double, 3>> frame_placement(const Trial& t, int64_t f) {
  if (!t.has_roles) return std::nullopt;
  const float* r = t.motion.at(f, t.roles.root);
  const float* h = t.motion.at(f, t.roles.heading);
  if (std::isnan(r[0]) || std::isnan(h[0])) return std::nullopt;
  return std::array<double, 3>{r[0], r[1], std::atan2(h[1] - r[1], h[0] - r[0])};
}

}  // namespace

Api::Api(const ApiOptions& options) : state_(std::make_unique<State>()) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quadmotion: serve: " + error);
  State& s = *state_;
  s.options = options;
  s.db = std::make_unique<Database>(Database::open(options.database, /*read_only=*/!options.writable));
  for (const TrialInfo& info : s.db->trials()) {
    Trial t;
    t.info = info;
    t.motion = s.db->load(info.id);
    try {
      t.set = trial_markerset(info.name, info.markerset, info.markers);
      t.roles = resolve_roles(t.set, t.motion);
      t.has_roles = true;
    } catch (const Error& e) {
      t.roles_error = e.what();
      if (t.set.name.empty()) t.set.name = info.markerset;
    }
    for (const auto& [a, b] : t.set.edges) {
      const int ia = t.motion.marker_index(a), ib = t.motion.marker_index(b);
      if (ia >= 0 && ib >= 0) t.edges.emplace_back(ia, ib);
    }
    t.annotations = s.db->annotations(info.id);
    s.trials.push_back(std::move(t));
  }
  qf::FeatureOptions fo;  // pos at the trials' own rates: `quadmotion search pose|motion`'s defaults
  s.pose_fdb = qf::build_feature_database(*s.db, fo);
  s.pose_index =
      std::make_unique<index::KnnIndex>(s.pose_fdb.values().data(), s.pose_fdb.rows(), s.pose_fdb.dim());
  for (auto& t : s.trials) t.feature_index = s.pose_fdb.trial_index(t.info.id);
}

Api::~Api() = default;

size_t Api::trials() const { return state_->trials.size(); }
int64_t Api::frames() const {
  int64_t n = 0;
  for (const auto& t : state_->trials) n += t.info.frames;
  return n;
}

const Trial& Api::State::trial(const std::string& id_or_name) const {
  for (const auto& t : trials)
    if (t.info.name == id_or_name) return t;
  if (!id_or_name.empty() && id_or_name.size() < 19 &&
      id_or_name.find_first_not_of("0123456789") == std::string::npos) {
    const int64_t id = std::stoll(id_or_name);
    for (const auto& t : trials)
      if (t.info.id == id) return t;
  }
  std::string shown = id_or_name.substr(0, 60);
  for (char& c : shown)
    if (static_cast<unsigned char>(c) < 0x20) c = '?';
  throw HttpError(404, "quadmotion: serve: no trial '" + shown + "' in " + options.database.string() +
                           " (GET /api/trials lists them)");
}

const Recognition& Api::State::recognition_state() const {
  std::call_once(recognition_once, [this] {
    auto r = std::make_unique<Recognition>();
    try {
      r->features.set = qf::FeatureSet::kVel;
      r->features.fps = 30.0;
      {
        std::lock_guard<std::mutex> lock(db_mutex);
        r->fdb = qf::build_feature_database(*db, r->features);
      }
      r->classes = qrec::class_map(r->fdb);
      r->index = std::make_unique<index::KnnIndex>(r->fdb.values().data(), r->fdb.rows(), r->fdb.dim());
      // One gate for every request, calibrated on the whole database as `recognize --stream`
      // does (leaving out each calibration trial's subject, else its session).
      qrec::RecognizerOptions o;
      const int stride = eval::RecognitionOptions{}.gate_stride;
      r->gate = qrec::calibrate_gate(r->fdb, *r->index, r->classes, o, qr::Exclude::kSameSubject,
                                     o.gate_quantile, {}, stride, 0);
      if (r->gate.empty())
        r->gate = qrec::calibrate_gate(r->fdb, *r->index, r->classes, o, qr::Exclude::kSameSession,
                                       o.gate_quantile, {}, stride, 0);
    } catch (const Error& e) {
      r->error = e.what();
    }
    recognition = std::move(r);
  });
  return *recognition;
}

const Reconstruction& Api::State::reconstruction_state() const {
  std::call_once(reconstruction_once, [this] {
    auto r = std::make_unique<Reconstruction>();
    try {
      std::lock_guard<std::mutex> lock(db_mutex);
      r->mv = qrc::MultiViewIndex::build(*db, qrc::MultiViewOptions{});
    } catch (const Error& e) {
      r->error = e.what();
    }
    reconstruction = std::move(r);
  });
  return *reconstruction;
}

// ---- routes ----

ApiResponse Api::State::info() const {
  json labels = json::array(), subjects = json::array(), sessions = json::array();
  std::set<std::string> l, su, se;
  int64_t total = 0;
  for (const auto& t : trials) {
    l.insert(t.info.label);
    su.insert(t.info.subject);
    se.insert(t.info.session);
    total += t.info.frames;
  }
  return json_response({{"database", options.database.string()},
                        {"writable", options.writable},
                        {"trials", trials.size()},
                        {"frames", total},
                        {"feature_rows", pose_fdb.rows()},
                        {"labels", l},
                        {"subjects", su},
                        {"sessions", se},
                        {"max_upload_bytes", options.max_body_bytes},
                        {"search",
                         {{"features", qf::feature_set_name(pose_fdb.layout().set)},
                          {"unit", pose_fdb.layout().unit},
                          {"fps", nullptr}}}});
}

ApiResponse Api::State::list_trials(const Params& p) const {
  p.only({"subject", "session", "label", "name"});
  const std::string subject = p.text("subject"), session = p.text("session"), label = p.text("label"),
                    name = p.text("name");
  json arr = json::array();
  for (const auto& t : trials) {
    if (!subject.empty() && t.info.subject != subject) continue;
    if (!session.empty() && t.info.session != session) continue;
    if (!label.empty() && t.info.label != label) continue;
    if (!name.empty() && t.info.name.find(name) == std::string::npos) continue;
    arr.push_back(trial_summary(t));
  }
  return json_response({{"trials", arr}, {"count", arr.size()}});
}

ApiResponse Api::State::trial_meta(const Trial& t, const Params& p) const {
  p.only({});
  json roles = json::object();
  for (const auto& [marker, role] : t.set.markers) roles[marker] = role_name(role);
  json edges = json::array();
  for (const auto& [a, b] : t.edges) edges.push_back({a, b});
  json j = trial_summary(t);
  j["source"] = t.info.source;
  j["imported_at"] = t.info.imported_at;
  j["markers"] = t.motion.markers;
  j["unit"] = "mm";
  j["up"] = "z";
  j["markerset"] = {{"name", t.set.name}, {"roles", roles}, {"edges", t.set.edges}};
  j["edges"] = edges;
  if (t.has_roles) {
    json r = {{"root", t.roles.root}, {"heading", t.roles.heading}, {"head", t.roles.head}};
    r["hooves"] = {{"lf", t.roles.hooves[0]},
                   {"rf", t.roles.hooves[1]},
                   {"lh", t.roles.hooves[2]},
                   {"rh", t.roles.hooves[3]}};
    j["role_indices"] = r;
  } else {
    j["role_indices"] = nullptr;
    j["roles_error"] = t.roles_error;
  }
  j["searchable"] = t.feature_index >= 0;
  return json_response(j);
}

ApiResponse Api::State::frames(const Trial& t, const Params& p) const {
  p.only({"format", "first", "last", "fps"});
  const std::string format = p.choice("format", {"json", "f32"}, "json");
  const double fps = p.number("fps", 0.0, kMaxFps, 0.0);
  if (fps > 0 && fps < 1.0) bad_request("parameter 'fps' must be 0 (own rate) or in [1, 1000]");
  const Motion* m = &t.motion;
  Motion resampled;
  if (fps > 0 && fps != m->fps && m->num_frames > 0) {
    prepare::ResampleOptions ro;
    ro.target_fps = fps;
    resampled = prepare::resample(*m, ro);
    m = &resampled;
  }
  const int64_t n = m->num_frames;
  if (n == 0) bad_request("trial '" + t.info.name + "' has no frames");
  const int64_t first = p.integer("first", 0, n - 1, 0);
  const int64_t last = p.integer("last", first, n - 1, n - 1);
  const int64_t count = last - first + 1;
  const int nm = m->num_markers();
  if (format == "f32") {
    ApiResponse r;
    r.content_type = "application/octet-stream";
    const size_t floats = static_cast<size_t>(count * nm * 3);
    r.body.resize(floats * sizeof(float));
    std::memcpy(r.body.data(), m->xyz.data() + first * nm * 3, r.body.size());
    r.headers = {{"X-Quadmotion-Frames", std::to_string(count)},
                 {"X-Quadmotion-Markers", std::to_string(nm)},
                 {"X-Quadmotion-First", std::to_string(first)},
                 {"X-Quadmotion-Fps", fmt::format("{}", m->fps)},
                 {"X-Quadmotion-Layout",
                  "float32 little-endian, frames x markers x (x, y, z), mm, Z up, NaN = missing"}};
    return r;
  }
  json arr = json::array();
  for (int64_t f = first; f <= last; ++f) {
    json row = json::array();
    for (float v : m->frame(f)) row.push_back(num(v));
    arr.push_back(std::move(row));
  }
  return json_response({{"trial", t.info.name},
                        {"trial_id", t.info.id},
                        {"fps", m->fps},
                        {"source_fps", t.info.fps},
                        {"unit", "mm"},
                        {"up", "z"},
                        {"markers", m->markers},
                        {"first", first},
                        {"frames", arr}});
}

ApiResponse Api::State::cycles(const Trial& t, const Params& p) const {
  p.only({"hoof"});
  const int hoof = qr::parse_hoof(p.choice("hoof", {"lf", "rf", "lh", "rh"}, "lf"));
  if (!t.has_roles) throw HttpError(422, t.roles_error);
  qr::CycleOptions o;
  o.reference_hoof = hoof;
  qr::TrialCycles c = qr::detect_cycles(t.motion, t.roles, o);
  c.trial_id = t.info.id;
  c.trial = t.info.name;
  c.label = t.info.label;
  json j;
  j["detected"] = json::parse(c.to_json());
  json stored = json::array();
  {
    std::lock_guard<std::mutex> lock(annotations_mutex);
    for (const auto& a : t.annotations)
      if (a.kind == "cycle" || a.kind == "strike" || a.kind == "contact")
        stored.push_back({{"kind", a.kind},
                          {"label", a.label},
                          {"first", a.first},
                          {"last", a.last},
                          {"source", a.source}});
  }
  j["stored"] = stored;
  return json_response(j);
}

ApiResponse Api::State::store_cycles(const Trial& t, const Params& p) const {
  p.only({});
  if (!options.writable)
    throw HttpError(403, "quadmotion: serve: the database " + options.database.string() +
                             " is open read-only; start `quadmotion serve` with --writable to store cycles");
  std::vector<qr::TrialCycles> result;
  {
    std::lock_guard<std::mutex> lock(db_mutex);
    result = qr::detect_cycles(*db, qr::CycleOptions{}, {t.info.id}, /*store=*/true);
    std::lock_guard<std::mutex> lock2(annotations_mutex);
    const_cast<Trial&>(t).annotations = db->annotations(t.info.id);
  }
  int64_t strides = result.empty() ? 0 : result.front().stride.strides;
  return json_response({{"trial", t.info.name}, {"stored", true}, {"strides", strides}});
}

json Api::State::pose_answer(const float* feature, int k, qr::Exclude exclude, const qr::QueryIdentity& who,
                             const Trial* query_trial, int64_t query_frame) const {
  const index::RowRanges excluded = qr::excluded_rows(pose_fdb, exclude, who);
  const auto matches = qr::search_pose(pose_fdb, *pose_index, feature, k, &excluded);
  const std::optional<std::array<double, 3>> place =
      query_trial ? frame_placement(*query_trial, query_frame) : std::nullopt;
  json arr = json::array();
  for (const auto& m : matches) {
    const auto& ft = pose_fdb.trials[static_cast<size_t>(m.trial_index)];
    json n = {{"trial", ft.name},
              {"trial_id", m.trial},
              {"frame", m.frame},
              {"distance", m.distance},
              {"label", ft.label}};
    // The neighbour's markers moved and turned so that its root and heading sit on the
    // query's (a ghost figure to draw over the query; the distance is measured after the
    // same normalisation).
    const Trial* nt = nullptr;
    for (const auto& t : trials)
      if (t.info.id == m.trial) nt = &t;
    if (nt && place) {
      if (const auto np = frame_placement(*nt, m.frame)) {
        const double a = (*place)[2] - (*np)[2], c = std::cos(a), s = std::sin(a);
        json pose = json::array();
        for (int mk = 0; mk < nt->motion.num_markers(); ++mk) {
          const float* xyz = nt->motion.at(m.frame, mk);
          const double x = xyz[0] - (*np)[0], y = xyz[1] - (*np)[1];
          pose.push_back(num(static_cast<float>(c * x - s * y + (*place)[0])));
          pose.push_back(num(static_cast<float>(s * x + c * y + (*place)[1])));
          pose.push_back(num(xyz[2]));
        }
        n["ghost"] = pose;
      }
    }
    arr.push_back(std::move(n));
  }
  return {{"features", qf::feature_set_name(pose_fdb.layout().set)},
          {"unit", pose_fdb.layout().unit},
          {"fps", nullptr},
          {"k", k},
          {"exclude", qr::exclude_name(exclude)},
          {"neighbours", arr}};
}

ApiResponse Api::State::search_pose(const Params& p) const {
  p.only({"trial", "frame", "k", "exclude"});
  const Trial& t = trial(p.text("trial"));
  const int k = static_cast<int>(p.integer("k", 1, kMaxK, 16));
  const qr::Exclude exclude = parse_exclude_param(p, "none");
  if (t.feature_index < 0) bad_request("trial '" + t.info.name + "' has no feature vectors");
  const auto& ft = pose_fdb.trials[static_cast<size_t>(t.feature_index)];
  const int64_t frame = p.integer("frame", 0, std::max<int64_t>(0, ft.source_frames - 1), std::nullopt);
  const int64_t row = pose_fdb.row_of(t.feature_index, ft.feature_frame(frame));
  if (row < 0)
    bad_request(
        fmt::format("frame {} of '{}' has missing feature markers (no pose to search)", frame, t.info.name));
  json j = pose_answer(pose_fdb.row(row), k, exclude, qr::identity_of(pose_fdb, t.feature_index), &t, frame);
  j["query"] = {{"source", t.info.name}, {"trial_id", t.info.id}, {"frame", frame}};
  return json_response(j);
}

ApiResponse Api::State::search_pose_posted(const Params& p, const std::string& body) const {
  p.only({});
  const PosedQuery q = parse_pose_body(body);
  const qr::Exclude exclude = qr::parse_exclude(q.exclude);
  std::vector<float> feature = q.feature;
  if (feature.empty()) {
    std::vector<std::string> names;
    for (const auto& [name, xyz] : q.markers) names.push_back(name);
    const auto set = detect_markerset(names);
    if (!set)
      bad_request(
          "no built-in marker set fits the posted markers (horse-vhdc, horse14 and dog-mann need their role "
          "markers)");
    Motion m(1, names, 1.0);
    for (size_t i = 0; i < q.markers.size(); ++i)
      std::copy(q.markers[i].second.begin(), q.markers[i].second.end(), m.at(0, static_cast<int>(i)));
    const qf::FeatureMatrix fm = qf::compute_features(m, *set, pose_fdb.layout().set);
    if (!fm.valid[0])
      bad_request("the posted pose has no feature vector (root and heading coincide horizontally?)");
    feature.assign(fm.row(0), fm.row(0) + fm.dim());
  }
  if (exclude != qr::Exclude::kNone)
    bad_request("a posted pose belongs to no trial: \"exclude\" must be \"none\"");
  json j = pose_answer(feature.data(), q.k, exclude, {}, nullptr, 0);
  j["query"] = {{"source", "posted"}, {"feature", feature}};
  return json_response(j);
}

ApiResponse Api::State::search_motion(const Params& p) const {
  p.only({"trial", "first", "last", "k", "top", "s_max", "exclude", "zero_step", "merge_gap"});
  const Trial& t = trial(p.text("trial"));
  if (t.feature_index < 0) bad_request("trial '" + t.info.name + "' has no feature vectors");
  const auto& ft = pose_fdb.trials[static_cast<size_t>(t.feature_index)];
  const int64_t own = ft.source_frames;
  const int64_t first = p.integer("first", 0, own - 1, std::nullopt);
  const int64_t last = p.integer("last", first, own - 1, std::nullopt);
  qr::LngOptions o;  // the library's defaults where the request gives no value
  o.k = static_cast<int>(p.integer("k", 1, kMaxK, o.k));
  o.top = static_cast<int>(p.integer("top", 0, 1000, 10));
  o.graph.s_max = static_cast<int>(p.integer("s_max", 1, 100, o.graph.s_max));
  o.graph.allow_zero_step = p.flag("zero_step", o.graph.allow_zero_step);
  o.merge_gap = static_cast<int>(p.integer("merge_gap", -1, 1000, o.merge_gap));
  o.exclude = parse_exclude_param(p, "none");
  const int64_t f0 = ft.feature_frame(first), f1 = ft.feature_frame(last);
  if (f1 - f0 + 1 > kMaxMotionQueryFrames)
    bad_request(fmt::format("a motion query may span at most {} frames, found {}", kMaxMotionQueryFrames,
                            f1 - f0 + 1));
  qf::FeatureMatrix q;
  q.layout = pose_fdb.layout();
  q.fps = ft.fps;
  q.frames = f1 - f0 + 1;
  q.valid.assign(static_cast<size_t>(q.frames), 1);
  for (int64_t f = f0; f <= f1; ++f) {
    const int64_t row = pose_fdb.row_of(t.feature_index, f);
    if (row < 0)
      bad_request(
          fmt::format("query frame {} of '{}' has missing feature markers", ft.source_frame(f), t.info.name));
    q.values.insert(q.values.end(), pose_fdb.row(row), pose_fdb.row(row) + pose_fdb.dim());
  }
  const auto res = qr::search_motion(pose_fdb, *pose_index, q, o, qr::identity_of(pose_fdb, t.feature_index));
  json arr = json::array();
  for (const auto& m : res.matches) {
    const auto& mt = pose_fdb.trials[static_cast<size_t>(m.trial_index)];
    arr.push_back({{"trial", mt.name},
                   {"trial_id", m.trial},
                   {"label", mt.label},
                   {"start", m.start},
                   {"end", m.end},
                   {"cost", m.cost},
                   {"merged", m.merged},
                   {"merged_adjacent", m.merged_adjacent}});
  }
  return json_response({{"query",
                         {{"source", t.info.name},
                          {"trial_id", t.info.id},
                          {"start", first},
                          {"end", last},
                          {"frames", q.frames}}},
                        {"features", qf::feature_set_name(pose_fdb.layout().set)},
                        {"unit", pose_fdb.layout().unit},
                        {"k", o.k},
                        {"s_max", o.graph.s_max},
                        {"exclude", qr::exclude_name(o.exclude)},
                        {"full_paths", res.full_paths},
                        {"merge_gap", o.merge_gap},
                        {"merged", res.merged},
                        {"matches", arr}});
}

ApiResponse Api::State::recognize(const Params& p, const std::string* body) const {
  if (body)
    p.only({"name", "method", "k", "window", "exclude", "fps"});
  else
    p.only({"trial", "method", "k", "window", "exclude"});
  const Recognition& r = recognition_state();
  if (!r.error.empty()) throw HttpError(422, r.error);
  const qrec::Method method = qrec::parse_method(p.choice("method", {"lng", "knn"}, "lng"));
  qrec::RecognizerOptions o;
  o.k = static_cast<int>(p.integer("k", 1, kMaxK, 256));
  o.graph.window = static_cast<int>(p.integer("window", 1, 300, 10));
  o.radius = r.gate.radius;
  o.path_radius = r.gate.path_radius;
  qf::FeatureMatrix query;
  qr::QueryIdentity who;
  qr::Exclude exclude = qr::Exclude::kNone;
  std::string source;
  double source_fps = 0;
  if (!body) {
    const Trial& t = trial(p.text("trial"));
    if (!t.has_roles) throw HttpError(422, t.roles_error);
    query = qf::query_features(t.motion, t.set, r.features);
    const int ti = r.fdb.trial_index(t.info.id);
    if (ti >= 0) who = qr::identity_of(r.fdb, ti);
    exclude = parse_exclude_param(p, "same-trial");  // a trial never finds itself by default
    source = t.info.name;
    source_fps = t.info.fps;
  } else {
    const std::string name = p.text("name", "upload.csv");
    io::ReadOptions ro;
    ro.fps = p.number("fps", 0.0, kMaxFps, 0.0);
    io::Warnings warnings;
    const Motion m = io::read_motion_bytes(
        std::span<const std::byte>(reinterpret_cast<const std::byte*>(body->data()), body->size()), name, ro,
        &warnings);
    const auto set = detect_markerset(m.markers);
    if (!set) bad_request("no built-in marker set fits the markers of '" + name + "'");
    query = qf::query_features(m, *set, r.features);
    who = {-1, m.meta.session, m.meta.subject};
    exclude = parse_exclude_param(p, "none");
    source = name;
    source_fps = m.fps;
  }
  const index::RowRanges excluded = qr::excluded_rows(r.fdb, exclude, who);
  const qrec::RecognitionResult res = qrec::recognize(r.fdb, *r.index, r.classes, query, o, excluded);
  json j = json::parse(res.to_json(method));
  const double ratio = source_fps / r.features.fps;
  for (auto& f : j["frames"]) f["source_frame"] = std::llround(f["frame"].get<double>() * ratio);
  // Runs of equal decisions (the CLI's table), in feature frames and the source's frames.
  json segs = json::array();
  size_t i = 0;
  while (i < res.frames.size()) {
    const int label = res.frames[i].votes(method).label;
    size_t e = i;
    while (e + 1 < res.frames.size() && res.frames[e + 1].votes(method).label == label) ++e;
    segs.push_back({{"first", res.frames[i].frame},
                    {"last", res.frames[e].frame},
                    {"source_first", std::llround(static_cast<double>(res.frames[i].frame) * ratio)},
                    {"source_last", std::llround(static_cast<double>(res.frames[e].frame) * ratio)},
                    {"label", label < 0 ? "unknown" : res.classes[static_cast<size_t>(label)]}});
    i = e + 1;
  }
  j["segments"] = segs;
  j["source"] = source;
  j["fps"] = r.features.fps;
  j["source_fps"] = source_fps;
  j["features"] = qf::feature_set_name(r.features.set);
  j["k"] = o.k;
  j["window"] = o.graph.window;
  j["exclude"] = qr::exclude_name(exclude);
  j["gate"] = {{"radius", r.gate.radius}, {"path_radius", r.gate.path_radius}};
  return json_response(j);
}

// Over 80 lines: the request's parameters, the 2D input, the run and the response, read top down.
ApiResponse Api::State::reconstruct(const Params& p, const std::string& body) const {
  p.only({"name", "likelihood", "map", "pixels_per_mm"});
  const Reconstruction& rc = reconstruction_state();
  if (!rc.error.empty()) throw HttpError(422, rc.error);
  const std::string name = p.text("name", "upload.csv");
  io::Read2DOptions ro;
  ro.likelihood_threshold = p.number("likelihood", 0.0, 1.0, 0.0);
  io::Warnings warnings;
  Track2D track = io::read_track2d_text(body, name, ro, &warnings);
  if (track.num_frames > kMaxReconstructFrames)
    bad_request(fmt::format("at most {} frames are reconstructed per request, found {}",
                            kMaxReconstructFrames, track.num_frames));
  qrc::KeypointMap map;
  if (p.has("map")) {
    map = qrc::resolve_keypoint_map(p.choice("map", {"horse-dlc", "roles"}, "horse-dlc"));
  } else {
    map = qrc::resolve_keypoint_map("roles");
    bool any = false;
    for (const auto& kp : map.keypoints) any = any || track.point_index(kp.first) >= 0;
    if (!any) map = qrc::resolve_keypoint_map("horse-dlc");
  }
  qrc::CameraModel cam;
  const double ppm = p.number("pixels_per_mm", 0.0, 1e6, 0.0);
  cam.pixels_per_mm = ppm > 0 ? ppm : 1.0;
  qrc::Input2D input = qrc::input_from_track(track, map, cam);
  if (ppm == 0) input.units = "normalised";  // pixels of unknown scale: estimated
  qrc::ReconstructionOptions o;
  o.scale = ppm > 0 ? 1.0 : 0.0;
  const qrc::ReconstructionResult r = qrc::reconstruct(rc.mv, input, o);
  const auto& set = rc.mv.poses().markerset;
  json edges = json::array();
  const auto& names = rc.mv.poses().markers;
  for (const auto& [a, b] : set.edges) {
    const auto ia = std::find(names.begin(), names.end(), a), ib = std::find(names.begin(), names.end(), b);
    if (ia != names.end() && ib != names.end()) edges.push_back({ia - names.begin(), ib - names.begin()});
  }
  json frames = json::array();
  for (const auto& f : r.frames) {
    json pose = json::array();
    for (float v : f.pose) pose.push_back(num(v));
    frames.push_back({{"frame", f.frame},
                      {"valid", f.valid},
                      {"pose", pose},
                      {"view", {{"azimuth", f.view.azimuth}, {"elevation", f.view.elevation}}},
                      {"scale", f.scale},
                      {"warning", f.warning}});
  }
  json points = json::array();
  for (int64_t f = 0; f < input.frames; ++f) {
    json row = json::array();
    for (int i = 0; i < qrc::kDim2D; ++i) row.push_back(num(input.frame(f)[i]));
    if (const float* tr = input.trunk_frame(f))
      for (int i = 0; i < qrc::kDimTrunk; ++i) row.push_back(num(tr[i]));
    points.push_back(std::move(row));
  }
  json track_json = json::array();
  for (int64_t f = 0; f < track.num_frames; ++f) {
    json row = json::array();
    for (int pt = 0; pt < track.num_points(); ++pt) {
      row.push_back(num(track.at(f, pt)[0]));
      row.push_back(num(track.at(f, pt)[1]));
    }
    track_json.push_back(std::move(row));
  }
  json view = nullptr;
  if (const auto v = r.mean_view()) view = {{"azimuth", v->azimuth}, {"elevation", v->elevation}};
  json warn = r.warnings;
  for (const auto& w : warnings) warn.push_back(w);
  int64_t valid = 0;
  for (const auto& f : r.frames) valid += f.valid ? 1 : 0;
  return json_response({{"source", name},
                        {"frames", r.frames.size()},
                        {"reconstructed", valid},
                        {"fps", r.fps},
                        {"view", view},
                        {"markers", r.markers},
                        {"edges", edges},
                        {"unit", "mm"},
                        {"input",
                         {{"units", input.units},
                          {"points", {"head", "lf", "rf", "lh", "rh"}},
                          {"trunk", input.trunk.empty() ? json::array() : json{"root", "heading"}},
                          {"frames", points}}},
                        {"track", {{"points", track.points}, {"frames", track_json}, {"y", "down, pixels"}}},
                        {"poses", frames},
                        {"warnings", warn}});
}

// ---- dispatch ----

ApiResponse Api::handle(const ApiRequest& request) const {
  const State& s = *state_;
  try {
    if (request.body.size() > s.options.max_body_bytes)
      throw HttpError(413, fmt::format("quadmotion: serve: the body has {} bytes, the limit is {} bytes",
                                       request.body.size(), s.options.max_body_bytes));
    const Params p = Params::from_query_string(request.query);
    const std::vector<std::string> seg = split_path(request.path);
    const bool get = request.method == "GET" || request.method == "HEAD", post = request.method == "POST";
    if (!get && !post)
      throw HttpError(
          405, "quadmotion: serve: method " + request.method.substr(0, 10) + " is not allowed (GET or POST)");
    if (seg.empty() || seg[0] != "api")
      throw HttpError(404, "quadmotion: serve: no route " + request.path.substr(0, 100));
    auto need = [&](bool want_post) {
      if (want_post != post)
        throw HttpError(405, "quadmotion: serve: " + request.path.substr(0, 100) + " takes " +
                                 (want_post ? "POST" : "GET"));
    };
    if (seg.size() == 2 && seg[1] == "info") return need(false), s.info();
    if (seg.size() == 2 && seg[1] == "trials") return need(false), s.list_trials(p);
    if (seg.size() >= 3 && seg[1] == "trials") {
      const Trial& t = s.trial(seg[2]);
      if (seg.size() == 3) return need(false), s.trial_meta(t, p);
      if (seg.size() == 4 && seg[3] == "frames") return need(false), s.frames(t, p);
      if (seg.size() == 4 && seg[3] == "cycles") return post ? s.store_cycles(t, p) : s.cycles(t, p);
    }
    if (seg.size() == 3 && seg[1] == "search" && seg[2] == "pose")
      return post ? s.search_pose_posted(p, request.body) : s.search_pose(p);
    if (seg.size() == 3 && seg[1] == "search" && seg[2] == "motion") return need(false), s.search_motion(p);
    if (seg.size() == 2 && seg[1] == "recognize") return s.recognize(p, post ? &request.body : nullptr);
    if (seg.size() == 2 && seg[1] == "reconstruct") return need(true), s.reconstruct(p, request.body);
    throw HttpError(
        404, "quadmotion: serve: no route " + request.path.substr(0, 100) + " (docs/server.md lists them)");
  } catch (const HttpError& e) {
    return error_response(e.status(), e.what());
  } catch (const Error& e) {
    // The library's own one-line message (bad input: a malformed upload, an invalid option).
    return error_response(400, e.what());
  } catch (const json::exception& e) {
    return error_response(400, std::string("quadmotion: serve: ") + e.what());
  } catch (const std::bad_alloc&) {
    return error_response(503, "quadmotion: serve: out of memory for this request");
  } catch (const std::exception& e) {
    return error_response(500, std::string("quadmotion: serve: internal error: ") + e.what());
  }
}

}  // namespace quadmotion::server
