// The reconstruction evaluation (the paper's figure 6): every labelled query trial seen
// from every view of a grid, reconstructed with the full method and both baselines on the
// same synthetic 2D input; mean errors per (view, gait).
#include "quadmotion/eval/reconstruction.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numbers>
#include <thread>

#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/parallel.hpp"
#include "quadmotion/progress.hpp"
#include "quadmotion/reconstruction/input2d.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion::eval {

using namespace quadmotion::reconstruction;

namespace {
const char* const kMethods[4] = {"full", "nn", "mean", "oracle"};
constexpr int kMaxMethods = 4;

// Mean distance (mm) over `markers` between a pose and the truth (the same marker layout),
// after the alignment; NaN when no marker is present in both.
double metric_error(const float* pose, const float* truth, const std::vector<int>& markers,
                    ErrorMetric::Align align) {
  double off[3] = {0, 0, 0};
  int n = 0;
  auto ok = [&](int m) {
    const float* a = pose + m * 3;
    const float* b = truth + m * 3;
    return std::isfinite(a[0]) && std::isfinite(a[1]) && std::isfinite(a[2]) && std::isfinite(b[0]) &&
           std::isfinite(b[1]) && std::isfinite(b[2]);
  };
  if (align == ErrorMetric::Align::kCentroid) {
    for (int m : markers) {
      if (!ok(m)) continue;
      for (int d = 0; d < 3; ++d) off[d] += static_cast<double>(truth[m * 3 + d]) - pose[m * 3 + d];
      ++n;
    }
    if (n == 0) return std::numeric_limits<double>::quiet_NaN();
    for (double& o : off) o /= n;
  }
  double sum = 0;
  n = 0;
  for (int m : markers) {
    if (!ok(m)) continue;
    double ss = 0;
    for (int d = 0; d < 3; ++d) {
      const double e = static_cast<double>(pose[m * 3 + d]) + off[d] - truth[m * 3 + d];
      ss += e * e;
    }
    sum += std::sqrt(ss);
    ++n;
  }
  return n > 0 ? sum / n : std::numeric_limits<double>::quiet_NaN();
}

std::string fixed(double v, int digits = 2) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// Frames [first, first + n) of an input (points and truth).
Input2D slice(const Input2D& in, int64_t first, int64_t n) {
  Input2D out;
  out.source = in.source;
  out.fps = in.fps;
  out.units = in.units;
  out.true_view = in.true_view;
  out.truth_markers = in.truth_markers;
  out.frames = n;
  out.points.assign(in.points.begin() + first * kDim2D, in.points.begin() + (first + n) * kDim2D);
  if (!in.trunk.empty())
    out.trunk.assign(in.trunk.begin() + first * kDimTrunk, in.trunk.begin() + (first + n) * kDimTrunk);
  const int64_t ts = static_cast<int64_t>(in.truth_markers.size()) * 3;
  if (!in.truth.empty()) out.truth.assign(in.truth.begin() + first * ts, in.truth.begin() + (first + n) * ts);
  return out;
}

struct Job {
  int query = 0;  // index into the query list
  int view = 0;   // index into options.views
  // results: [method][0 = head+hooves, 1 = all] mean error (cm) and the frames it covers
  double error[kMaxMethods][2] = {{NAN, NAN}, {NAN, NAN}, {NAN, NAN}, {NAN, NAN}};
  int64_t frames = 0;
  double view_error = NAN;  // mean angle between the estimated and the true view, degrees
};

}  // namespace

std::string align_name(ErrorMetric::Align align) {
  return align == ErrorMetric::Align::kCentroid ? "centroid" : "root";
}

ErrorMetric::Align parse_align(const std::string& name) {
  if (name == "root") return ErrorMetric::Align::kRoot;
  if (name == "centroid") return ErrorMetric::Align::kCentroid;
  throw InvalidArgument("quadmotion: error alignment: expected root or centroid, found '" + name + "'");
}

bool ReconstructionEvalOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  std::string e;
  if (!views.IsValid(&e)) return fail("views: " + e);
  if (!index.IsValid(&e)) return fail("index: " + e);
  if (!reconstruction.IsValid(&e)) return fail("reconstruction: " + e);
  if (!(noise_mm >= 0) || !std::isfinite(noise_mm)) return fail("noise must be >= 0 mm");
  if (frames_per_query < 0) return fail("frames per query must be >= 0");
  if (max_queries_per_class < 0) return fail("max queries per class must be >= 0");
  if (threads < 0) return fail("threads must be >= 0");
  return true;
}

// Over 80 lines: the job list, the parallel (query, view) loop and the merge of the errors in one place.
ReconstructionEvalResult evaluate_reconstruction(const Database& db, const Database* test,
                                                 const ReconstructionEvalOptions& options,
                                                 Progress* progress) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quadmotion: eval reconstruction: " + error);
  const MultiViewIndex mv = MultiViewIndex::build(db, options.index);
  const MarkerSet& set = mv.poses().markerset;
  const Database& qdb = test ? *test : db;

  ReconstructionEvalResult result;
  result.split = test                                                  ? "test"
                 : options.exclude == retrieval::Exclude::kSameSubject ? "subject"
                 : options.exclude == retrieval::Exclude::kSameSession ? "session"
                 : options.exclude == retrieval::Exclude::kNone        ? "none"
                                                                       : "trial";
  result.views = options.views;
  result.reconstruction = options.reconstruction;
  result.metric = options.metric;
  result.oracle_view = options.oracle_view;
  const int num_methods = options.oracle ? 4 : 3;
  for (int m = 0; m < num_methods; ++m) result.methods.push_back(kMethods[m]);
  // The markers the metric compares (indices into the pose = truth layout).
  const PoseDatabase& pdb = mv.poses();
  std::vector<int> metric_markers = pdb.head_hoof_markers, all_markers;
  for (int m = 0; m < pdb.num_markers(); ++m) {
    all_markers.push_back(m);
    if (options.metric.include_root && pdb.markerset.markers[static_cast<size_t>(m)].second == Role::kRoot)
      metric_markers.push_back(m);
  }

  // The query trials (labelled), at most max_queries_per_class per gait.
  std::vector<TrialInfo> queries;
  std::map<std::string, int> per_class;
  for (const TrialInfo& t : qdb.trials()) {
    if (t.label.empty()) continue;
    if (options.max_queries_per_class > 0 && per_class[t.label] >= options.max_queries_per_class) continue;
    ++per_class[t.label];
    queries.push_back(t);
  }
  if (queries.empty()) throw InvalidArgument("quadmotion: eval reconstruction: no labelled query trials");
  for (const auto& [label, n] : per_class) result.classes.push_back(label);
  std::vector<Input2D> base;  // per query: the motion at the index rate with its truth, view 0
  std::vector<Motion> motions;
  std::vector<index::RowRanges> excluded(queries.size()), excluded_poses(queries.size());
  for (size_t q = 0; q < queries.size(); ++q) {
    motions.push_back(qdb.load(queries[q].id));
    if (!test) {
      retrieval::QueryIdentity who;
      who.trial = queries[q].id;
      who.session = queries[q].session;
      who.subject = queries[q].subject;
      excluded[q] = retrieval::excluded_rows(mv.entries(), options.exclude, who);
      excluded_poses[q] = retrieval::excluded_rows(pdb.points, options.exclude, who);
    }
  }
  std::vector<Job> jobs;
  for (int q = 0; q < static_cast<int>(queries.size()); ++q)
    for (int v = 0; v < options.views.size(); ++v) jobs.push_back(Job{q, v});

  std::atomic<size_t> done{0};
  std::mutex mutex;  // the progress bar
  parallel_for(jobs.size(), options.threads, [&] {
    return [&](size_t i) {
      Job& job = jobs[i];
      {
        SyntheticInputOptions so;
        so.view = options.views.view(job.view);
        so.fps = options.index.fps;
        so.noise_mm = options.noise_mm;
        so.seed = 1 + static_cast<uint64_t>(i);
        Input2D in = synthetic_input(motions[static_cast<size_t>(job.query)], set, so);
        if (options.frames_per_query > 0 && in.frames > options.frames_per_query)
          in = slice(in, (in.frames - options.frames_per_query) / 2, options.frames_per_query);
        ReconstructionOptions ro = options.reconstruction;
        if (options.oracle_view) ro.known_view = in.true_view;
        const ReconstructionResult r = reconstruct(mv, in, ro, excluded[static_cast<size_t>(job.query)]);
        if (in.truth.size() != static_cast<size_t>(in.frames) * static_cast<size_t>(pdb.pose_dim()))
          throw Error("quadmotion: eval reconstruction: the truth of " + in.source +
                      " does not match the database's marker set");
        const index::RowRanges& banned = excluded_poses[static_cast<size_t>(job.query)];
        double sums[kMaxMethods][2] = {}, counts[kMaxMethods][2] = {}, view_sum = 0;
        for (const FrameReconstruction& f : r.frames) {
          if (!f.valid) continue;
          ++job.frames;
          if (in.true_view) view_sum += view_angle_deg(f.view, *in.true_view);
          const float* truth = in.truth.data() + f.frame * pdb.pose_dim();
          const float* poses[3] = {f.pose.data(), f.nn_pose.data(), f.mean_pose.data()};
          double e[kMaxMethods][2];
          for (int m = 0; m < 3; ++m) {
            e[m][0] = metric_error(poses[m], truth, metric_markers, options.metric.align);
            e[m][1] = metric_error(poses[m], truth, all_markers, options.metric.align);
          }
          if (options.oracle) {
            // The database frame nearest to the truth under the metric.
            double best = std::numeric_limits<double>::infinity();
            int64_t best_row = -1;
            for (int64_t row = 0; row < pdb.points.rows(); ++row) {
              if (!banned.empty() && banned.contains(row)) continue;
              const double d = metric_error(pdb.pose(row), truth, metric_markers, options.metric.align);
              if (d < best) {
                best = d;
                best_row = row;
              }
            }
            e[3][0] = best_row >= 0 ? best : NAN;
            e[3][1] = best_row >= 0
                          ? metric_error(pdb.pose(best_row), truth, all_markers, options.metric.align)
                          : NAN;
          }
          for (int m = 0; m < num_methods; ++m)
            for (int w = 0; w < 2; ++w)
              if (std::isfinite(e[m][w])) {
                sums[m][w] += e[m][w];
                counts[m][w] += 1;
              }
        }
        for (int m = 0; m < num_methods; ++m)
          for (int w = 0; w < 2; ++w)
            job.error[m][w] = counts[m][w] > 0 ? sums[m][w] / counts[m][w] / 10.0 : NAN;  // cm
        if (in.true_view && job.frames > 0) job.view_error = view_sum / static_cast<double>(job.frames);
      }
      const size_t d = done.fetch_add(1) + 1;
      if (progress) {
        std::lock_guard<std::mutex> lock(mutex);
        progress->update(static_cast<int64_t>(d * 1000 / jobs.size()));
      }
    };
  });

  // Frame-weighted means per (method, class, view), in job order (independent of threads).
  const int nv = options.views.size();
  std::vector<std::string> classes = result.classes;
  classes.push_back("all");
  for (int m = 0; m < num_methods; ++m)
    for (int w = 0; w < 2; ++w)
      for (const std::string& c : classes) {
        std::vector<double> sum(static_cast<size_t>(nv), 0.0), cnt(static_cast<size_t>(nv), 0.0);
        for (const Job& job : jobs) {
          if (c != "all" && queries[static_cast<size_t>(job.query)].label != c) continue;
          if (!std::isfinite(job.error[m][w]) || job.frames == 0) continue;
          sum[static_cast<size_t>(job.view)] += job.error[m][w] * static_cast<double>(job.frames);
          cnt[static_cast<size_t>(job.view)] += static_cast<double>(job.frames);
        }
        std::vector<double>& out = (w == 0 ? result.error_cm : result.error_all_cm)[kMethods[m]][c];
        out.resize(static_cast<size_t>(nv));
        for (int v = 0; v < nv; ++v)
          out[static_cast<size_t>(v)] = cnt[static_cast<size_t>(v)] > 0
                                            ? sum[static_cast<size_t>(v)] / cnt[static_cast<size_t>(v)]
                                            : std::numeric_limits<double>::quiet_NaN();
      }
  for (const std::string& c : classes) {
    std::vector<double> sum(static_cast<size_t>(nv), 0.0), cnt(static_cast<size_t>(nv), 0.0);
    for (const Job& job : jobs) {
      if (c != "all" && queries[static_cast<size_t>(job.query)].label != c) continue;
      if (!std::isfinite(job.view_error) || job.frames == 0) continue;
      sum[static_cast<size_t>(job.view)] += job.view_error * static_cast<double>(job.frames);
      cnt[static_cast<size_t>(job.view)] += static_cast<double>(job.frames);
    }
    std::vector<double>& out = result.view_error_deg[c];
    out.resize(static_cast<size_t>(nv));
    for (int v = 0; v < nv; ++v)
      out[static_cast<size_t>(v)] = cnt[static_cast<size_t>(v)] > 0
                                        ? sum[static_cast<size_t>(v)] / cnt[static_cast<size_t>(v)]
                                        : std::numeric_limits<double>::quiet_NaN();
  }
  result.query_trials = static_cast<int64_t>(queries.size());
  for (const Job& job : jobs) result.frames += job.frames;
  if (progress) progress->finish();
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

double ReconstructionEvalResult::mean_error(const std::string& method, const std::string& cls, double az0,
                                            double az1, double el0, double el1) const {
  auto mit = error_cm.find(method);
  if (mit == error_cm.end()) return std::numeric_limits<double>::quiet_NaN();
  auto cit = mit->second.find(cls);
  if (cit == mit->second.end()) return std::numeric_limits<double>::quiet_NaN();
  double sum = 0;
  int n = 0;
  for (int v = 0; v < views.size() && v < static_cast<int>(cit->second.size()); ++v) {
    const View view = views.view(v);
    if (view.azimuth < az0 - 1e-9 || view.azimuth > az1 + 1e-9 || view.elevation < el0 - 1e-9 ||
        view.elevation > el1 + 1e-9)
      continue;
    const double e = cit->second[static_cast<size_t>(v)];
    if (!std::isfinite(e)) continue;
    sum += e;
    ++n;
  }
  return n > 0 ? sum / n : std::numeric_limits<double>::quiet_NaN();
}

double ReconstructionEvalResult::mean_view_error(const std::string& cls, double az0, double az1, double el0,
                                                 double el1) const {
  auto it = view_error_deg.find(cls);
  if (it == view_error_deg.end()) return std::numeric_limits<double>::quiet_NaN();
  double sum = 0;
  int n = 0;
  for (int v = 0; v < views.size() && v < static_cast<int>(it->second.size()); ++v) {
    const View view = views.view(v);
    if (view.azimuth < az0 - 1e-9 || view.azimuth > az1 + 1e-9 || view.elevation < el0 - 1e-9 ||
        view.elevation > el1 + 1e-9)
      continue;
    const double e = it->second[static_cast<size_t>(v)];
    if (!std::isfinite(e)) continue;
    sum += e;
    ++n;
  }
  return n > 0 ? sum / n : std::numeric_limits<double>::quiet_NaN();
}

std::string ReconstructionEvalResult::to_json() const {
  using nlohmann::json;
  json j;
  j["split"] = split;
  j["azimuths"] = views.azimuths;
  j["elevations"] = views.elevations;
  j["classes"] = classes;
  j["options"] = {{"k", reconstruction.k},
                  {"alpha", reconstruction.alpha},
                  {"beta", reconstruction.beta},
                  {"gamma", reconstruction.gamma},
                  {"components", reconstruction.components},
                  {"variance", reconstruction.variance},
                  {"regularisation", reconstruction.regularisation},
                  {"refine_view", reconstruction.refine_view},
                  {"distinct_frames", reconstruction.distinct_frames},
                  {"candidates", reconstruction.candidates},
                  {"refine_range", reconstruction.refine_range},
                  {"static_camera", reconstruction.static_camera},
                  {"view_gate", reconstruction.view_gate},
                  {"trunk_points", reconstruction.trunk_points},
                  {"placement_sigma", reconstruction.placement_sigma}};
  j["metric"] = {{"align", align_name(metric.align)}, {"include_root", metric.include_root}};
  j["oracle_view"] = oracle_view;
  j["methods"] = methods;
  auto grid = [&](const std::map<std::string, std::map<std::string, std::vector<double>>>& e) {
    json g = json::object();
    for (const auto& [m, per] : e)
      for (const auto& [c, vals] : per) {
        // error[method][class][azimuth index][elevation index]; null = no frames
        json rows = json::array();
        const size_t ne = views.elevations.size();
        for (size_t a = 0; a < views.azimuths.size(); ++a) {
          json row = json::array();
          for (size_t el = 0; el < ne; ++el) {
            const double v = vals[a * ne + el];
            row.push_back(std::isfinite(v) ? json(v) : json(nullptr));
          }
          rows.push_back(row);
        }
        g[m][c] = rows;
      }
    return g;
  };
  j["error_cm"] = grid(error_cm);
  j["error_all_cm"] = grid(error_all_cm);
  json summary = json::object();
  std::vector<std::string> cls = classes;
  cls.push_back("all");
  for (const std::string& c : cls) {
    json s;
    for (const std::string& m : methods) {
      const double side = mean_error(m, c, 60, 120, 0, 20), all = mean_error(m, c, -1e9, 1e9, -90, 90);
      s[m] = {{"side", std::isfinite(side) ? json(side) : json(nullptr)},
              {"grid", std::isfinite(all) ? json(all) : json(nullptr)}};
    }
    // Cells where the full method is worse than the k-neighbour mean.
    int worse = 0;
    auto fit = error_cm.find("full");
    auto mit = error_cm.find("mean");
    if (fit != error_cm.end() && mit != error_cm.end() && fit->second.count(c) && mit->second.count(c)) {
      const auto& f = fit->second.at(c);
      const auto& mm = mit->second.at(c);
      for (size_t v = 0; v < f.size(); ++v)
        if (std::isfinite(f[v]) && std::isfinite(mm[v]) && f[v] > mm[v]) ++worse;
    }
    s["cells_full_worse_than_mean"] = worse;
    const double vs = mean_view_error(c, 60, 120, 0, 20), vg = mean_view_error(c, -1e9, 1e9, -90, 90);
    s["view_error_deg"] = {{"side", std::isfinite(vs) ? json(vs) : json(nullptr)},
                           {"grid", std::isfinite(vg) ? json(vg) : json(nullptr)}};
    summary[c] = s;
  }
  j["summary"] = summary;
  j["query_trials"] = query_trials;
  j["frames"] = frames;
  j["figures"] = figures;
  j["seconds"] = seconds;
  return j.dump(2);
}

std::vector<report::Table> ReconstructionEvalResult::tables() const {
  std::vector<report::Table> out;
  report::Table t;
  t.title =
      "Reconstruction error (cm, head and hooves): side views (azimuth 60-120, elevation 0-20) and the grid";
  const bool with_oracle = std::find(methods.begin(), methods.end(), "oracle") != methods.end();
  t.header = {"gait",      "full side", "mean side",    "nn side",    "full grid",
              "mean grid", "nn grid",   "full vs mean", "cells worse"};
  if (with_oracle) {
    t.header.push_back("oracle side");
    t.header.push_back("oracle grid");
  }
  t.header.push_back("view error side/grid (deg)");
  std::vector<std::string> cls = classes;
  cls.push_back("all");
  for (const std::string& c : cls) {
    const double fs = mean_error("full", c, 60, 120, 0, 20), ms = mean_error("mean", c, 60, 120, 0, 20),
                 ns = mean_error("nn", c, 60, 120, 0, 20);
    const double fg = mean_error("full", c, -1e9, 1e9, -90, 90),
                 mg = mean_error("mean", c, -1e9, 1e9, -90, 90), ng = mean_error("nn", c, -1e9, 1e9, -90, 90);
    int worse = 0;
    if (error_cm.count("full") && error_cm.count("mean") && error_cm.at("full").count(c)) {
      const auto& f = error_cm.at("full").at(c);
      const auto& m = error_cm.at("mean").at(c);
      for (size_t v = 0; v < f.size(); ++v)
        if (std::isfinite(f[v]) && std::isfinite(m[v]) && f[v] > m[v]) ++worse;
    }
    t.rows.push_back({c, fixed(fs), fixed(ms), fixed(ns), fixed(fg), fixed(mg), fixed(ng),
                      mg > 0 ? fixed(100.0 * (fg - mg) / mg, 1) + "%" : "-",
                      std::to_string(worse) + "/" + std::to_string(views.size())});
    if (with_oracle) {
      t.rows.back().push_back(fixed(mean_error("oracle", c, 60, 120, 0, 20)));
      t.rows.back().push_back(fixed(mean_error("oracle", c, -1e9, 1e9, -90, 90)));
    }
    t.rows.back().push_back(fixed(mean_view_error(c, 60, 120, 0, 20), 1) + " / " +
                            fixed(mean_view_error(c, -1e9, 1e9, -90, 90), 1));
  }
  out.push_back(t);
  // Per-cell table of the full method (all gaits): rows azimuth, columns elevation.
  report::Table g;
  g.title = "Full method, all gaits: error (cm) per azimuth (rows) and elevation (columns)";
  g.header = {"azimuth"};
  for (double e : views.elevations) g.header.push_back(fixed(e, 0));
  if (error_cm.count("full") && error_cm.at("full").count("all")) {
    const auto& v = error_cm.at("full").at("all");
    const size_t ne = views.elevations.size();
    for (size_t a = 0; a < views.azimuths.size(); ++a) {
      std::vector<std::string> row = {fixed(views.azimuths[a], 0)};
      for (size_t e = 0; e < ne; ++e) row.push_back(fixed(v[a * ne + e]));
      g.rows.push_back(row);
    }
  }
  out.push_back(g);
  return out;
}

}  // namespace quadmotion::eval
