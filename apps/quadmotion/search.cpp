// `quadmotion search pose|motion DB --query ...`: pose kNN and LNG motion search.
//
// Frame numbers on the command line and in the output are always the trial's (or file's)
// own 0-based frame numbers, also with --fps: a query frame sf maps to the feature frame
// round(sf * fps / own fps), and a found feature frame f back to round(f * own fps / fps).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "commands.hpp"
#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/markerset.hpp"

namespace quadmotion::cli {
namespace {

namespace qf = quadmotion::features;
namespace qr = quadmotion::retrieval;

// --k, --top, --s-max and --zero-step bind straight to the library's LngOptions (their
// defaults are the CLI's); pose search uses its k too.
struct SearchArgs {
  std::string db, query, features = "pos", exclude = "none", markerset, unit;
  qr::LngOptions lng;
  double fps = 0.0, input_fps = 0.0;
  bool json = false;
};

[[noreturn]] void fail(const std::string& what) { throw InvalidArgument("quadmotion: search: " + what); }

int64_t parse_int(const std::string& s, const std::string& what) {
  if (s.empty() || s.size() > 15 || s.find_first_not_of("0123456789") != std::string::npos)
    fail("expected a frame number for " + what + ", found '" + s + "'");
  return std::stoll(s);
}

// The query as given: a database trial or a motion file, and an optional frame range in
// its own frame numbers.
struct QuerySpec {
  int trial_index = -1;  // into the FeatureDatabase, or -1 for a file
  std::filesystem::path file;
  bool has_range = false;
  int64_t start = 0, end = 0;
};

QuerySpec parse_query(const std::string& text, const qf::FeatureDatabase& fdb, bool pose) {
  QuerySpec q;
  std::string source = text, range;
  // TRIAL or FILE, then ":" and the frame part; a name without ":" is a whole trial/file.
  const size_t colon = text.rfind(':');
  if (colon != std::string::npos) {
    source = text.substr(0, colon);
    range = text.substr(colon + 1);
  }
  q.trial_index = fdb.find_trial(source);
  if (q.trial_index < 0) {
    if (!std::filesystem::is_regular_file(source))
      fail("unknown trial or file '" + source + "' in --query '" + text + "'");
    q.file = source;
  }
  if (pose) {
    if (range.empty()) fail("--query for a pose needs TRIAL:FRAME or FILE:FRAME, found '" + text + "'");
    q.has_range = true;
    q.start = q.end = parse_int(range, "the query frame");
  } else if (!range.empty()) {
    const size_t dash = range.find('-');
    if (dash == std::string::npos) fail("--query range must be START-END, found '" + range + "'");
    q.has_range = true;
    q.start = parse_int(range.substr(0, dash), "the query start");
    q.end = parse_int(range.substr(dash + 1), "the query end");
    if (q.end < q.start) fail("--query range " + range + " ends before it starts");
  }
  return q;
}

// Query features for the frames [start, end] (own frame numbers) of a database trial or a
// file, at the database's feature rate; every frame must have a feature vector.
struct Query {
  qf::FeatureMatrix features;
  qr::QueryIdentity who;
  std::string name;
  int64_t start = 0, end = 0;  // own frame numbers
};

Query make_query(const QuerySpec& spec, const qf::FeatureDatabase& fdb, const SearchArgs& a) {
  Query out;
  qf::FeatureMatrix all;
  qf::FeatureTrial map;  // frame mapping of the source (own rate <-> feature rate)
  if (spec.trial_index >= 0) {
    const qf::FeatureTrial& t = fdb.trials[static_cast<size_t>(spec.trial_index)];
    map = t;
    out.who = qr::identity_of(fdb, spec.trial_index);
    out.name = t.name;
    // The trial's feature rows, with invalid frames as gaps.
    all.layout = fdb.layout();
    all.fps = t.fps;
    all.frames = t.frames;
    all.values.assign(static_cast<size_t>(t.frames * fdb.dim()), kMissing);
    all.valid.assign(static_cast<size_t>(t.frames), 0);
    for (int64_t r = t.first_row; r < t.first_row + t.num_rows; ++r) {
      const int64_t f = fdb.row_frame[static_cast<size_t>(r)];
      std::copy(fdb.row(r), fdb.row(r) + fdb.dim(), all.values.begin() + f * fdb.dim());
      all.valid[static_cast<size_t>(f)] = 1;
    }
  } else {
    io::Warnings warnings;
    io::ReadOptions rd;
    rd.fps = a.input_fps;
    if (!a.unit.empty()) rd.unit_mm = io::parse_length_unit(a.unit);
    const Motion motion = io::read_motion(spec.file, rd, &warnings);
    for (const auto& w : warnings) std::fprintf(stderr, "quadmotion: warning: %s\n", w.c_str());
    std::optional<MarkerSet> set;
    if (!a.markerset.empty())
      set = resolve_markerset(a.markerset);
    else
      set = detect_markerset(motion.markers);
    if (!set)
      fail("no built-in marker set fits the markers of '" + spec.file.string() + "' (use --markerset)");
    qf::FeatureOptions fo;
    fo.set = fdb.layout().set;
    fo.fps = fdb.fps;
    all = qf::query_features(motion, *set, fo);
    map.source_fps = motion.fps;
    map.source_frames = motion.num_frames;
    map.fps = all.fps;
    map.frames = all.frames;
    out.who = {-1, motion.meta.session, motion.meta.subject};
    out.name = spec.file.string();
  }
  const int64_t own_frames = map.source_frames;
  out.start = spec.has_range ? spec.start : 0;
  out.end = spec.has_range ? spec.end : own_frames - 1;
  if (own_frames <= 0) fail("'" + out.name + "' has no frames");
  if (out.start >= own_frames || out.end >= own_frames)
    fail(fmt::format("frame {} is out of range for '{}' (frames 0-{})", std::max(out.start, out.end),
                     out.name, own_frames - 1));
  const int64_t f0 = map.feature_frame(out.start), f1 = map.feature_frame(out.end);
  out.features.layout = all.layout;
  out.features.fps = all.fps;
  out.features.frames = f1 - f0 + 1;
  out.features.valid.assign(static_cast<size_t>(out.features.frames), 1);
  for (int64_t f = f0; f <= f1; ++f) {
    if (!all.valid[static_cast<size_t>(f)])
      fail(fmt::format("query frame {} of '{}' has missing feature markers", map.source_frame(f), out.name));
    out.features.values.insert(out.features.values.end(), all.row(f), all.row(f) + all.dim());
  }
  return out;
}

struct Loaded {
  qf::FeatureDatabase fdb;
  std::unique_ptr<index::KnnIndex> index;
  double fps = 0;          // the rate searched at (database and query resampled to it)
  std::string fps_source;  // "option", or "database" (all trials' rate), or "common" (their lowest)
};

// The search rate: --fps when given, else the trials' rate, or with trials at several rates
// the lowest of them (LNG steps count database frames per query frame, so every trial and
// the query must share one rate; the lowest needs no trial upsampled). Said on stderr when
// it is a choice.
void choose_rate(const Database& db, const SearchArgs& a, Loaded* l) {
  if (a.fps > 0) {
    l->fps = a.fps, l->fps_source = "option";
    return;
  }
  std::vector<double> rates;
  for (const auto& t : db.trials())
    if (t.fps > 0 && std::find(rates.begin(), rates.end(), t.fps) == rates.end()) rates.push_back(t.fps);
  if (rates.empty()) fail("the database '" + a.db + "' has no trials with a frame rate");
  std::sort(rates.begin(), rates.end());
  l->fps = rates.front();
  l->fps_source = rates.size() == 1 ? "database" : "common";
  if (rates.size() > 1) {
    std::string list;
    for (size_t i = 0; i < rates.size(); ++i)
      list += fmt::format("{}{:g}", i == 0 ? "" : (i + 1 == rates.size() ? " and " : ", "), rates[i]);
    std::fprintf(stderr,
                 "quadmotion: search: the database's trials are at %s Hz; searching at their common rate "
                 "%g Hz (set --fps to choose another)\n",
                 list.c_str(), l->fps);
  }
}

Loaded load(const SearchArgs& a) {
  if (a.lng.k < 1) fail("--k must be >= 1, found " + std::to_string(a.lng.k));
  if (a.fps < 0 || !std::isfinite(a.fps)) fail("--fps must be > 0, found " + std::to_string(a.fps));
  const Database db = Database::open(a.db, /*read_only=*/true);
  Loaded l;
  choose_rate(db, a, &l);
  qf::FeatureOptions fo;
  fo.set = qf::parse_feature_set(a.features);
  fo.fps = l.fps;
  l.fdb = qf::build_feature_database(db, fo);
  if (l.fdb.rows() == 0) fail("the database '" + a.db + "' has no frames with feature vectors");
  l.index = std::make_unique<index::KnnIndex>(l.fdb.values().data(), l.fdb.rows(), l.fdb.dim());
  return l;
}

void run_pose(const SearchArgs& a) {
  const Loaded l = load(a);
  const QuerySpec spec = parse_query(a.query, l.fdb, true);
  const Query q = make_query(spec, l.fdb, a);
  const qr::Exclude exclude = qr::parse_exclude(a.exclude);
  const index::RowRanges excluded = qr::excluded_rows(l.fdb, exclude, q.who);
  const auto matches = qr::search_pose(l.fdb, *l.index, q.features.row(0), a.lng.k, &excluded);
  if (a.json) {
    nlohmann::json j;
    j["query"] = {{"source", q.name}, {"frame", q.start}};
    j["features"] = qf::feature_set_name(l.fdb.layout().set);
    j["unit"] = l.fdb.layout().unit;
    j["fps"] = l.fps;
    j["fps_source"] = l.fps_source;
    j["k"] = a.lng.k;
    j["exclude"] = qr::exclude_name(exclude);
    j["neighbours"] = nlohmann::json::array();
    for (const auto& m : matches)
      j["neighbours"].push_back({{"trial", l.fdb.trials[static_cast<size_t>(m.trial_index)].name},
                                 {"trial_id", m.trial},
                                 {"frame", m.frame},
                                 {"distance", m.distance}});
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf("%zu nearest frames to %s frame %lld (%s features at %g Hz, distance in %s)\n", matches.size(),
              q.name.c_str(), static_cast<long long>(q.start),
              qf::feature_set_name(l.fdb.layout().set).c_str(), l.fps, l.fdb.layout().unit.c_str());
  std::printf("%5s  %-40s %7s %12s\n", "rank", "trial", "frame", "distance");
  for (size_t i = 0; i < matches.size(); ++i)
    std::printf("%5zu  %-40s %7lld %12.3f\n", i + 1,
                l.fdb.trials[static_cast<size_t>(matches[i].trial_index)].name.c_str(),
                static_cast<long long>(matches[i].frame), matches[i].distance);
}

void run_motion(const SearchArgs& a) {
  const Loaded l = load(a);
  const QuerySpec spec = parse_query(a.query, l.fdb, false);
  const Query q = make_query(spec, l.fdb, a);
  qr::LngOptions o = a.lng;
  o.exclude = qr::parse_exclude(a.exclude);
  std::string error;
  if (!o.IsValid(&error)) fail(error);
  const auto res = qr::search_motion(l.fdb, *l.index, q.features, o, q.who);
  if (a.json) {
    nlohmann::json j;
    j["query"] = {{"source", q.name}, {"start", q.start}, {"end", q.end}, {"frames", q.features.frames}};
    j["features"] = qf::feature_set_name(l.fdb.layout().set);
    j["fps"] = l.fps;
    j["fps_source"] = l.fps_source;
    j["k"] = o.k;
    j["s_max"] = o.graph.s_max;
    j["exclude"] = qr::exclude_name(o.exclude);
    j["full_paths"] = res.full_paths;
    j["merge_gap"] = o.merge_gap;
    j["merged"] = res.merged;
    j["matches"] = nlohmann::json::array();
    for (const auto& m : res.matches)
      j["matches"].push_back({{"trial", l.fdb.trials[static_cast<size_t>(m.trial_index)].name},
                              {"trial_id", m.trial},
                              {"start", m.start},
                              {"end", m.end},
                              {"cost", m.cost},
                              {"merged", m.merged},
                              {"merged_adjacent", m.merged_adjacent}});
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf(
      "%zu matches for %s frames %lld-%lld (%lld feature frames at %g Hz, %s, k = %d, %lld full paths, %lld "
      "merged into the matches: overlapping or within %d frames)\n",
      res.matches.size(), q.name.c_str(), static_cast<long long>(q.start), static_cast<long long>(q.end),
      static_cast<long long>(q.features.frames), l.fps, qf::feature_set_name(l.fdb.layout().set).c_str(), o.k,
      static_cast<long long>(res.full_paths), static_cast<long long>(res.merged), o.merge_gap);
  std::printf("%5s  %-40s %-8s %7s %7s %12s %7s\n", "rank", "trial", "label", "start", "end", "cost",
              "merged");
  for (size_t i = 0; i < res.matches.size(); ++i) {
    const auto& m = res.matches[i];
    const auto& t = l.fdb.trials[static_cast<size_t>(m.trial_index)];
    std::printf("%5zu  %-40s %-8s %7lld %7lld %12.3f %7lld\n", i + 1, t.name.c_str(), t.label.c_str(),
                static_cast<long long>(m.start), static_cast<long long>(m.end), m.cost,
                static_cast<long long>(m.merged));
  }
}

void add_common(CLI::App* sub, SearchArgs& a) {
  sub->add_option("db", a.db, "database file (.qmdb)")->required();
  sub->add_option("--k", a.lng.k, "nearest neighbours (per query frame)")->capture_default_str();
  sub->add_option("--features", a.features, "feature set: pos, vel or acc")->capture_default_str();
  sub->add_option(
      "--fps", a.fps,
      "resample database and query to this rate first, Hz (default: the trials' rate; with trials "
      "at several rates the lowest of them)");
  sub->add_option("--input-fps", a.input_fps,
                  "frame rate of a FILE query without one, Hz (wins over the file's)");
  sub->add_option("--markerset", a.markerset, "marker set of a FILE query (default: detected)");
  sub->add_option("--unit", a.unit,
                  "length unit of a FILE query that states none (BVH, dog joints, CSV): mm|cm|m");
  sub->add_flag("--json", a.json, "machine-readable output");
}

}  // namespace

void add_search_command(CLI::App& app) {
  auto* search = app.add_subcommand("search", "find similar poses (kNN) or motions (LNG) in a database");
  search->require_subcommand(1);
  auto pose_args = std::make_shared<SearchArgs>();
  auto* pose = search->add_subcommand("pose", "the k nearest database frames of one pose");
  add_common(pose, *pose_args);
  pose->add_option("--query", pose_args->query, "TRIAL:FRAME or FILE:FRAME (own frame numbers)")->required();
  pose->add_option("--exclude", pose_args->exclude,
                   "what the query must not find: none, same-trial, same-session or same-subject")
      ->capture_default_str();
  pose->callback([pose_args] { run_pose(*pose_args); });

  auto motion_args = std::make_shared<SearchArgs>();
  auto* motion = search->add_subcommand("motion", "the most similar database segments of a motion (LNG)");
  add_common(motion, *motion_args);
  motion->add_option("--query", motion_args->query, "TRIAL:START-END, TRIAL, FILE or FILE:START-END")
      ->required();
  motion->add_option("--top", motion_args->lng.top, "matches to return (0 = all)")->capture_default_str();
  motion->add_option("--s-max", motion_args->lng.graph.s_max, "largest database step per query frame")
      ->capture_default_str();
  motion->add_flag("--zero-step", motion_args->lng.graph.allow_zero_step,
                   "allow the database to stay on a frame (slower playback)");
  motion
      ->add_option("--merge-gap", motion_args->lng.merge_gap,
                   "matches of one trial at most this many frames apart (at the search rate) merge into "
                   "the cheapest; -1 = overlapping ones only")
      ->capture_default_str();
  motion->add_option("--exclude", motion_args->exclude, "none, same-trial, same-session or same-subject")
      ->capture_default_str();
  motion->callback([motion_args] { run_motion(*motion_args); });
}

}  // namespace quadmotion::cli
