// Recognition from 2D: every labelled query trial, projected at every input view, through
// recognition::recognize over the multi-view index's entries (the Recognizer runs on them
// unchanged: LNG paths stay inside one (trial, view) pseudo-trial).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/parallel.hpp"
#include "quadmotion/progress.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion::reconstruction {

namespace {

using Clock = std::chrono::steady_clock;
using Json = nlohmann::ordered_json;

std::string percent(double v) {
  std::ostringstream ss;
  ss.setf(std::ios::fixed);
  ss.precision(1);
  ss << 100.0 * v;
  return ss.str();
}

std::string number(double v) {
  std::ostringstream ss;
  ss << v;
  return ss.str();
}

Json score_json(const recognition::Score& s) {
  Json j;
  j["frames"] = s.frames;
  j["correct"] = s.correct;
  j["unknown"] = s.unknown;
  j["wrong"] = s.wrong;
  j["accuracy"] = s.accuracy();
  return j;
}

struct Query {
  Motion motion;
  retrieval::QueryIdentity who;
  std::string label;
};

}  // namespace

bool Recognition2DEvalOptions::IsValid(std::string* error) const {
  if (!recognition.IsValid(error)) return false;
  if (!recognition.drop_classes.empty()) {
    if (error) *error = "drop_classes is not supported for recognition from 2D";
    return false;
  }
  if (!views.IsValid(error) || !index.IsValid(error)) return false;
  if (noise_mm < 0 || !std::isfinite(noise_mm)) {
    if (error) *error = "noise must be >= 0 mm, found " + number(noise_mm);
    return false;
  }
  if (frames_per_query < 0 || threads < 0) {
    if (error) *error = "frames_per_query and threads must be >= 0";
    return false;
  }
  return true;
}

Recognition2DEvalResult evaluate_recognition_2d(const Database& db, const Database* test,
                                                const Recognition2DEvalOptions& options, Progress* progress) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quadmotion: eval recognition-2d: " + error);
  const auto t0 = Clock::now();
  const MultiViewIndex mv = MultiViewIndex::build(db, options.index);
  Recognition2DEvalResult result;
  result.index_seconds = mv.build_seconds();
  result.views = options.views;
  result.entries = mv.size();
  result.split = test ? "test"
                      : (options.recognition.exclude == retrieval::Exclude::kSameSession   ? "session"
                         : options.recognition.exclude == retrieval::Exclude::kSameSubject ? "subject"
                         : options.recognition.exclude == retrieval::Exclude::kNone        ? "none"
                                                                                           : "trial");
  const recognition::ClassMap classes = recognition::class_map(mv.entries());
  result.classes = classes.names;
  const MarkerSet& set = mv.poses().markerset;

  // The labelled query trials (from the test database, else from db itself).
  const Database& qdb = test ? *test : db;
  std::vector<Query> queries;
  for (const TrialInfo& info : qdb.trials()) {
    if (info.label.empty()) continue;
    Query q;
    q.motion = qdb.load(info.id);
    q.motion.meta.name = info.name;
    q.who = {test ? -1 : info.id, info.session, info.subject};
    q.label = info.label;
    queries.push_back(std::move(q));
  }
  if (queries.empty()) throw InvalidArgument("quadmotion: eval recognition-2d: no labelled query trial");
  result.query_trials = static_cast<int64_t>(queries.size());

  const int nv = options.views.size();
  const std::vector<recognition::Method>& methods = options.recognition.methods;
  recognition::RecognizerOptions ro = options.recognition.recognizer;
  ro.lng = std::find(methods.begin(), methods.end(), recognition::Method::kLng) != methods.end();
  // Per (query, view) job: scores per method, per class.
  struct JobScore {
    std::map<std::string, recognition::Score> method;
    std::map<std::string, recognition::Score> method_class;  // only the job's own class
    int64_t frames = 0, invalid = 0;
  };
  const int64_t jobs = static_cast<int64_t>(queries.size()) * nv;
  std::vector<JobScore> scores(static_cast<size_t>(jobs));
  std::vector<index::RowRanges> excluded(queries.size());
  for (size_t q = 0; q < queries.size(); ++q)
    excluded[q] = retrieval::excluded_rows(mv.entries(), options.recognition.exclude, queries[q].who);
  std::mutex mutex;  // the progress bar
  parallel_for(static_cast<size_t>(jobs), options.threads, [&] {
    return [&](size_t job) {
      const auto j = static_cast<int64_t>(job);
      const size_t q = static_cast<size_t>(j / nv);
      const int v = static_cast<int>(j % nv);
      {
        SyntheticInputOptions so;
        so.view = options.views.view(v);
        so.fps = mv.options().fps;
        so.noise_mm = options.noise_mm;
        so.seed = static_cast<uint64_t>(j) + 1;
        Input2D in = synthetic_input(queries[q].motion, set, so);
        features::FeatureMatrix fm = features_2d(in);
        if (options.frames_per_query > 0 && fm.frames > options.frames_per_query) {
          const int64_t first = (fm.frames - options.frames_per_query) / 2;
          features::FeatureMatrix cut;
          cut.layout = fm.layout;
          cut.fps = fm.fps;
          cut.frames = options.frames_per_query;
          cut.values.assign(fm.values.begin() + first * kDim2D,
                            fm.values.begin() + (first + cut.frames) * kDim2D);
          cut.valid.assign(fm.valid.begin() + first, fm.valid.begin() + first + cut.frames);
          fm = std::move(cut);
        }
        const recognition::RecognitionResult rr =
            recognition::recognize(mv.entries(), mv.index(), classes, fm, ro, excluded[q]);
        const int truth = classes.index_of(queries[q].label);
        JobScore& s = scores[static_cast<size_t>(j)];
        for (const auto& fr : rr.frames) {
          if (!fr.valid) {
            ++s.invalid;
            continue;
          }
          ++s.frames;
          for (recognition::Method m : methods) {
            const std::string name = recognition::method_name(m);
            s.method[name].add(truth, fr.votes(m).label);
            s.method_class[name].add(truth, fr.votes(m).label);
          }
        }
      }
      if (progress) {
        std::lock_guard<std::mutex> lock(mutex);
        progress->add(1);
      }
    };
  });

  // Sum the jobs in a fixed order, so the result does not depend on the thread count.
  for (recognition::Method m : methods) {
    const std::string name = recognition::method_name(m);
    std::vector<recognition::Score> per_view(static_cast<size_t>(nv));
    recognition::Score all;
    for (int64_t j = 0; j < jobs; ++j) {
      const JobScore& s = scores[static_cast<size_t>(j)];
      auto it = s.method.find(name);
      if (it == s.method.end()) continue;
      auto add = [](recognition::Score& a, const recognition::Score& b) {
        a.frames += b.frames;
        a.correct += b.correct;
        a.unknown += b.unknown;
        a.wrong += b.wrong;
      };
      add(per_view[static_cast<size_t>(j % nv)], it->second);
      add(all, it->second);
      add(result.per_class[name][queries[static_cast<size_t>(j / nv)].label], s.method_class.at(name));
    }
    for (const auto& s : per_view) result.accuracy[name].push_back(s.accuracy());
    result.overall[name] = all;
  }
  for (const auto& s : scores) {
    result.query_frames += s.frames;
    result.invalid_frames += s.invalid;
  }
  result.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return result;
}

std::string Recognition2DEvalResult::to_json() const {
  Json j;
  j["split"] = split;
  j["classes"] = classes;
  j["entries"] = entries;
  j["query_trials"] = query_trials;
  j["query_frames"] = query_frames;
  j["invalid_frames"] = invalid_frames;
  j["index_seconds"] = index_seconds;
  j["seconds"] = seconds;
  Json v = Json::array();
  for (int i = 0; i < views.size(); ++i) {
    const View w = views.view(i);
    Json e;
    e["azimuth"] = w.azimuth;
    e["elevation"] = w.elevation;
    for (const auto& [m, acc] : accuracy) e[m] = acc[static_cast<size_t>(i)];
    v.push_back(e);
  }
  j["views"] = v;
  Json o = Json::object();
  for (const auto& [m, s] : overall) o[m] = score_json(s);
  j["overall"] = o;
  Json pc = Json::object();
  for (const auto& [m, per] : per_class) {
    Json c = Json::object();
    for (const auto& [cls, s] : per) c[cls] = score_json(s);
    pc[m] = c;
  }
  j["per_class"] = pc;
  return j.dump(2);
}

std::vector<report::Table> Recognition2DEvalResult::tables() const {
  std::vector<report::Table> out;
  report::Table head;
  head.title = "Recognition from 2D (" + split + " split, " + std::to_string(views.size()) +
               " input views, " + std::to_string(query_frames) + " query frames)";
  head.header = {"method", "frames", "correct %", "unknown %", "wrong %"};
  for (const auto& [m, s] : overall)
    head.rows.push_back({m, std::to_string(s.frames), percent(s.accuracy()), percent(s.unknown_rate()),
                         percent(s.frames ? static_cast<double>(s.wrong) / s.frames : 0.0)});
  out.push_back(head);
  report::Table cls;
  cls.title = "Per class (correct %)";
  cls.header = {"method"};
  for (const auto& c : classes) cls.header.push_back(c);
  for (const auto& [m, per] : per_class) {
    std::vector<std::string> row = {m};
    for (const auto& c : classes) {
      auto it = per.find(c);
      row.push_back(it == per.end() ? "-" : percent(it->second.accuracy()));
    }
    cls.rows.push_back(row);
  }
  out.push_back(cls);
  report::Table views_table;
  views_table.title = "Per view (correct %)";
  views_table.header = {"azimuth", "elevation"};
  for (const auto& [m, acc] : accuracy) views_table.header.push_back(m);
  for (int i = 0; i < views.size(); ++i) {
    const View w = views.view(i);
    std::vector<std::string> row = {number(w.azimuth), number(w.elevation)};
    for (const auto& [m, acc] : accuracy) row.push_back(percent(acc[static_cast<size_t>(i)]));
    views_table.rows.push_back(row);
  }
  out.push_back(views_table);
  return out;
}

}  // namespace quadmotion::reconstruction
