// Recognition from 2D: every labelled query trial, projected at every input view, through
// recognition::recognize over the multi-view index's entries (the Recognizer runs on them
// unchanged: LNG paths stay inside one (trial, view) pseudo-trial).
#include "quadmotion/eval/recognition2d.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "quadmotion/database.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/parallel.hpp"
#include "quadmotion/progress.hpp"
#include "quadmotion/report.hpp"

namespace quadmotion::eval {

using namespace quadmotion::reconstruction;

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

Json score_json(const eval::Score& s) {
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

// Scores of one (query, view) job: per method, and per method for the job's own class.
struct JobScores {
  std::map<std::string, eval::Score> method;
  std::map<std::string, eval::Score> method_class;
  int64_t frames = 0, invalid = 0, tracks = 0, refused = 0;
};

// Track lengths of the stand-in: log-normal around the median (sigma 0.5), clamped; the last
// track takes what is left when that is at least the minimum.
std::vector<int64_t> track_lengths(int64_t frames, const Recognition2DEvalOptions& o, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<int64_t> out;
  int64_t left = frames;
  while (left >= o.track_min_frames) {
    const double len = o.track_median_frames * std::exp(0.5 * g(rng));
    int64_t n =
        std::clamp<int64_t>(static_cast<int64_t>(std::lround(len)), o.track_min_frames, o.track_max_frames);
    n = std::min(n, left);
    out.push_back(n);
    left -= n;
  }
  return out;
}

void run_dlc_job_impl(const MultiViewIndex& mv, const recognition::ClassMap& classes, const MarkerSet& set,
                      const Motion& motion, int truth, const Recognition2DEvalOptions& options,
                      const View& view, uint64_t seed, const recognition::RecognizerOptions& ro,
                      const index::RowRanges& excluded, const std::vector<recognition::Method>& methods,
                      JobScores& s) {
  std::mt19937_64 rng(seed * 0x9e3779b97f4a7c15ULL + 17);
  std::uniform_real_distribution<double> uniform(0.7, 1.4);
  // The trial at the model's rate, for its length.
  const int64_t frames = static_cast<int64_t>(std::floor(motion.duration() * options.dlc.fps + 1e-9));
  const std::vector<int64_t> lengths = track_lengths(frames, options, rng);
  int64_t first = 0;
  for (size_t ti = 0; ti < lengths.size(); ++ti) {
    SyntheticInputOptions so;
    so.view = view;
    so.fps = options.dlc.fps;
    so.dlc = options.dlc;
    so.dlc.distance_mm *= uniform(rng);
    so.dlc.min_distance_mm = std::min(so.dlc.min_distance_mm, so.dlc.distance_mm);
    so.dlc.pixels_per_mm *= uniform(rng);
    so.seed = seed * 1000003ULL + ti;
    so.first_frame = first;
    so.frames = lengths[ti];
    first += lengths[ti];
    const Input2D in = synthetic_input(motion, set, so);
    ++s.tracks;
    std::vector<int> labels_knn, labels_lng;
    std::vector<char> valid;
    if (options.robust) {
      try {
        const Recognition2DResult r = recognize_2d(mv, in, options.robust2d, excluded);
        for (const auto& fr : r.result.frames) {
          valid.push_back(fr.valid ? 1 : 0);
          labels_knn.push_back(fr.votes(recognition::Method::kKnn).label);
          labels_lng.push_back(fr.votes(recognition::Method::kLng).label);
        }
      } catch (const InvalidArgument&) {
        ++s.refused;  // no usable frame: every frame unknown
        valid.assign(static_cast<size_t>(in.frames), 0);
        labels_knn.assign(static_cast<size_t>(in.frames), -1);
        labels_lng = labels_knn;
      }
    } else {
      // Today's path: every point as given, the scale estimated, plain voting.
      double scale = 1.0;
      try {
        scale = estimate_scale(mv, in, 3, excluded.empty() ? nullptr : &excluded);
      } catch (const InvalidArgument&) {
        ++s.refused;
        s.invalid += in.frames;
        continue;
      }
      const recognition::RecognitionResult rr =
          recognition::recognize(mv.entries(), mv.index(), classes, features_2d(in, scale), ro, excluded);
      for (const auto& fr : rr.frames) {
        valid.push_back(fr.valid ? 1 : 0);
        labels_knn.push_back(fr.votes(recognition::Method::kKnn).label);
        labels_lng.push_back(fr.votes(recognition::Method::kLng).label);
      }
    }
    for (size_t f = 0; f < valid.size(); ++f) {
      if (!valid[f]) ++s.invalid;
      // The plain path scores only frames with features, as before; the robust one scores all.
      if (!valid[f] && !options.robust) continue;
      ++s.frames;
      for (recognition::Method m : methods) {
        const std::string name = recognition::method_name(m);
        const int label = m == recognition::Method::kKnn ? labels_knn[f] : labels_lng[f];
        s.method[name].add(truth, label);
        s.method_class[name].add(truth, label);
      }
    }
  }
}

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
  if (dlc.enabled) {
    if (!dlc.IsValid(error)) return false;
    if (!(track_median_frames >= 1) || track_min_frames < 1 || track_max_frames < track_min_frames) {
      if (error) *error = "track lengths need a median >= 1 and 1 <= min <= max frames";
      return false;
    }
  }
  if (robust && !robust2d.IsValid(error)) return false;
  return true;
}

// Over 80 lines: the job list, the parallel (query, view) loop and the merge of the scores in one place.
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
  using JobScore = JobScores;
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
      if (options.dlc.enabled) {
        run_dlc_job_impl(mv, classes, set, queries[q].motion, classes.index_of(queries[q].label), options,
                         options.views.view(v), (options.seed - 1) * 7919ULL + static_cast<uint64_t>(j) + 1,
                         ro, excluded[q], methods, scores[static_cast<size_t>(j)]);
      } else {
        SyntheticInputOptions so;
        so.view = options.views.view(v);
        so.fps = mv.options().fps;
        so.noise_mm = options.noise_mm;
        so.seed = (options.seed - 1) * 7919ULL + static_cast<uint64_t>(j) + 1;
        if (options.frames_per_query > 0) {
          // The same middle cut as below, at the index rate.
          const int64_t total =
              static_cast<int64_t>(std::floor(queries[q].motion.duration() * so.fps + 1e-9));
          if (total > options.frames_per_query) {
            so.first_frame = (total - options.frames_per_query) / 2;
            so.frames = options.frames_per_query;
          }
        }
        Input2D in = synthetic_input(queries[q].motion, set, so);
        if (options.robust) {
          // recognize_2d on the clean projection (mm: no scale to estimate); every frame scored.
          const int truth = classes.index_of(queries[q].label);
          JobScore& s = scores[static_cast<size_t>(j)];
          std::vector<int> kl, ll;
          std::vector<char> valid;
          try {
            const Recognition2DResult r = recognize_2d(mv, in, options.robust2d, excluded[q]);
            for (const auto& fr : r.result.frames) {
              valid.push_back(fr.valid ? 1 : 0);
              kl.push_back(fr.votes(recognition::Method::kKnn).label);
              ll.push_back(fr.votes(recognition::Method::kLng).label);
            }
          } catch (const InvalidArgument&) {
            ++s.refused;
            valid.assign(static_cast<size_t>(in.frames), 0);
            kl.assign(static_cast<size_t>(in.frames), -1);
            ll = kl;
          }
          ++s.tracks;
          for (size_t f = 0; f < valid.size(); ++f) {
            if (!valid[f]) ++s.invalid;
            ++s.frames;
            for (recognition::Method m : methods) {
              const std::string name = recognition::method_name(m);
              const int label = m == recognition::Method::kKnn ? kl[f] : ll[f];
              s.method[name].add(truth, label);
              s.method_class[name].add(truth, label);
            }
          }
        } else {
          if (so.frames > 0) {  // the plain path cuts the features (the same frames as before)
            so.first_frame = 0;
            so.frames = 0;
            in = synthetic_input(queries[q].motion, set, so);
          }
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
    std::vector<eval::Score> per_view(static_cast<size_t>(nv));
    eval::Score all;
    for (int64_t j = 0; j < jobs; ++j) {
      const JobScore& s = scores[static_cast<size_t>(j)];
      auto it = s.method.find(name);
      if (it == s.method.end()) continue;
      auto add = [](eval::Score& a, const eval::Score& b) {
        a.frames += b.frames;
        a.correct += b.correct;
        a.unknown += b.unknown;
        a.wrong += b.wrong;
      };
      add(per_view[static_cast<size_t>(j % nv)], it->second);
      add(all, it->second);
      add(result.per_class[name][queries[static_cast<size_t>(j / nv)].label], s.method_class.at(name));
      auto& pvc = result.per_view_class[name];
      pvc.resize(static_cast<size_t>(nv));
      add(pvc[static_cast<size_t>(j % nv)][queries[static_cast<size_t>(j / nv)].label], it->second);
    }
    for (const auto& s : per_view) result.accuracy[name].push_back(s.accuracy());
    result.overall[name] = all;
  }
  for (const auto& s : scores) {
    result.query_frames += s.frames;
    result.invalid_frames += s.invalid;
    result.tracks += s.tracks;
    result.refused_tracks += s.refused;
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
  j["tracks"] = tracks;
  j["refused_tracks"] = refused_tracks;
  j["index_seconds"] = index_seconds;
  j["seconds"] = seconds;
  Json v = Json::array();
  for (int i = 0; i < views.size(); ++i) {
    const View w = views.view(i);
    Json e;
    e["azimuth"] = w.azimuth;
    e["elevation"] = w.elevation;
    for (const auto& [m, acc] : accuracy) e[m] = acc[static_cast<size_t>(i)];
    Json pc = Json::object();
    for (const auto& [m, per] : per_view_class) {
      Json c = Json::object();
      if (static_cast<size_t>(i) < per.size())
        for (const auto& [cls, sc] : per[static_cast<size_t>(i)]) c[cls] = score_json(sc);
      pc[m] = c;
    }
    e["per_class"] = pc;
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
  report::Table pvc;
  pvc.title = "Per view and query class (% of that class's frames: correct / unknown / wrong)";
  pvc.header = {"azimuth", "elevation", "class", "method", "frames", "correct %", "unknown %", "wrong %"};
  for (int i = 0; i < views.size(); ++i) {
    const View w = views.view(i);
    for (const auto& c : classes)
      for (const auto& [m, per] : per_view_class) {
        if (static_cast<size_t>(i) >= per.size()) continue;
        auto it = per[static_cast<size_t>(i)].find(c);
        if (it == per[static_cast<size_t>(i)].end() || it->second.frames == 0) continue;
        const eval::Score& sc = it->second;
        pvc.rows.push_back({number(w.azimuth), number(w.elevation), c, m, std::to_string(sc.frames),
                            percent(sc.accuracy()), percent(sc.unknown_rate()),
                            percent(static_cast<double>(sc.wrong) / sc.frames)});
      }
  }
  out.push_back(pvc);
  return out;
}

}  // namespace quadmotion::eval
