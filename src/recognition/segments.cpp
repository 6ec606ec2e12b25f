// Segmentation of per-frame votes: HMM Viterbi decoding, then a minimum segment duration
// (include/quadmotion/segments.hpp for the model).
#include "quadmotion/segments.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "quadmotion/error.hpp"

namespace quadmotion::recognition {

bool SegmentOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = what;
    return false;
  };
  if (!(min_segment_seconds >= 0) || !std::isfinite(min_segment_seconds))
    return fail("min_segment_seconds must be finite and >= 0");
  if (!(mean_segment_seconds > 0) || !std::isfinite(mean_segment_seconds))
    return fail("mean_segment_seconds must be finite and > 0");
  if (!(vote_prior > 0) || !std::isfinite(vote_prior)) return fail("vote_prior must be finite and > 0");
  if (!(unknown_empty > 0 && unknown_empty < 1)) return fail("unknown_empty must be in (0, 1)");
  if (!(unknown_voted > 0 && unknown_voted < 1)) return fail("unknown_voted must be in (0, 1)");
  return true;
}

namespace {

// log p(votes_t | state) for every frame and state (classes, then unknown): frames x (C + 1).
std::vector<double> log_emissions(std::span<const FrameResult> frames, Method m, int classes,
                                  const SegmentOptions& o) {
  const size_t states = static_cast<size_t>(classes) + 1;
  std::vector<double> e(frames.size() * states);
  for (size_t t = 0; t < frames.size(); ++t) {
    const FrameResult& f = frames[t];
    const Votes& v = f.votes(m);
    const bool voted = f.valid && v.voters > 0 && static_cast<int>(v.counts.size()) == classes;
    const double u = voted ? o.unknown_voted : o.unknown_empty;
    double* row = e.data() + t * states;
    double n = 0;
    if (voted)
      for (int c = 0; c < classes; ++c) n += v.counts[static_cast<size_t>(c)];
    for (int c = 0; c < classes; ++c) {
      const double nc = voted ? v.counts[static_cast<size_t>(c)] : 0.0;
      row[c] = std::log((nc + o.vote_prior) / (n + o.vote_prior * classes)) + std::log1p(-u);
    }
    row[classes] = std::log(u);
  }
  return e;
}

std::vector<int> viterbi(const std::vector<double>& e, size_t frames, int classes, double p_switch) {
  const size_t states = static_cast<size_t>(classes) + 1;
  const double stay = std::log1p(-p_switch);
  const double move = std::log(p_switch / static_cast<double>(states - 1 > 0 ? states - 1 : 1));
  std::vector<double> score(states), next(states);
  std::vector<int32_t> back(frames * states, 0);
  for (size_t s = 0; s < states; ++s) score[s] = e[s];
  for (size_t t = 1; t < frames; ++t) {
    // The best predecessor other than s is the best overall unless that is s itself.
    size_t best = 0, second = states > 1 ? 1 : 0;
    if (states > 1 && score[second] > score[best]) std::swap(best, second);
    for (size_t s = 2; s < states; ++s) {
      if (score[s] > score[best]) {
        second = best;
        best = s;
      } else if (score[s] > score[second]) {
        second = s;
      }
    }
    for (size_t s = 0; s < states; ++s) {
      const size_t other = best == s ? second : best;
      const double via_stay = score[s] + stay;
      const double via_move = states > 1 ? score[other] + move : -std::numeric_limits<double>::infinity();
      // Ties keep the state (fewer segments).
      if (via_stay >= via_move) {
        next[s] = via_stay;
        back[t * states + s] = static_cast<int32_t>(s);
      } else {
        next[s] = via_move;
        back[t * states + s] = static_cast<int32_t>(other);
      }
      next[s] += e[t * states + s];
    }
    score.swap(next);
  }
  std::vector<int> path(frames);
  size_t s = static_cast<size_t>(std::max_element(score.begin(), score.end()) - score.begin());
  for (size_t t = frames; t-- > 0;) {
    path[t] = static_cast<int>(s);
    if (t > 0) s = static_cast<size_t>(back[t * states + s]);
  }
  return path;
}

}  // namespace

std::vector<Segment> segment_votes(std::span<const FrameResult> frames, Method m, int classes, double fps,
                                   const SegmentOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw InvalidArgument("quadmotion: segments: " + error);
  if (!(fps > 0)) throw InvalidArgument("quadmotion: segments: fps must be > 0");
  if (classes < 1) throw InvalidArgument("quadmotion: segments: need at least one class");
  std::vector<Segment> out;
  if (frames.empty()) return out;
  const size_t states = static_cast<size_t>(classes) + 1;
  const std::vector<double> e = log_emissions(frames, m, classes, options);
  const double expected = std::max(2.0, options.mean_segment_seconds * fps);
  const std::vector<int> path = viterbi(e, frames.size(), classes, 1.0 / expected);

  // Runs of equal states.
  struct Run {
    size_t first, last;
    int state;
  };
  std::vector<Run> runs;
  for (size_t t = 0; t < path.size(); ++t) {
    if (runs.empty() || runs.back().state != path[t])
      runs.push_back({t, t, path[t]});
    else
      runs.back().last = t;
  }
  // Minimum duration: merge the shortest run below it into the neighbour whose state the
  // run's own frames support more, until none is left (or one run remains).
  const size_t min_frames = static_cast<size_t>(std::llround(options.min_segment_seconds * fps));
  auto support = [&](const Run& r, int state) {
    double sum = 0;
    for (size_t t = r.first; t <= r.last; ++t) sum += e[t * states + static_cast<size_t>(state)];
    return sum;
  };
  while (runs.size() > 1) {
    size_t shortest = 0;
    for (size_t i = 1; i < runs.size(); ++i)
      if (runs[i].last - runs[i].first < runs[shortest].last - runs[shortest].first) shortest = i;
    const Run& r = runs[shortest];
    if (r.last - r.first + 1 >= min_frames) break;
    int into;
    if (shortest == 0)
      into = runs[1].state;
    else if (shortest + 1 == runs.size())
      into = runs[shortest - 1].state;
    else
      into = support(r, runs[shortest - 1].state) >= support(r, runs[shortest + 1].state)
                 ? runs[shortest - 1].state
                 : runs[shortest + 1].state;
    runs[shortest].state = into;
    // Join equal neighbours.
    std::vector<Run> joined;
    for (const Run& x : runs) {
      if (!joined.empty() && joined.back().state == x.state)
        joined.back().last = x.last;
      else
        joined.push_back(x);
    }
    runs.swap(joined);
  }
  for (const Run& r : runs) {
    Segment s;
    s.first = frames[r.first].frame;
    s.last = frames[r.last].frame;
    s.label = r.state == classes ? -1 : r.state;
    double sum = 0;
    for (size_t t = r.first; t <= r.last; ++t) {
      const FrameResult& f = frames[t];
      const Votes& v = f.votes(m);
      const bool voted = f.valid && v.voters > 0;
      if (s.label < 0)
        sum += voted ? 0.0 : 1.0;
      else if (voted)
        sum += static_cast<double>(v.counts[static_cast<size_t>(s.label)]) / v.voters;
    }
    s.confidence = sum / static_cast<double>(r.last - r.first + 1);
    out.push_back(s);
  }
  assert(out.front().first == frames.front().frame && out.back().last == frames.back().frame);
  return out;
}

std::vector<int> segment_labels(std::span<const Segment> segments, int64_t frames) {
  std::vector<int> labels(static_cast<size_t>(std::max<int64_t>(frames, 0)), -1);
  for (const Segment& s : segments)
    for (int64_t f = std::max<int64_t>(s.first, 0); f <= s.last && f < frames; ++f)
      labels[static_cast<size_t>(f)] = s.label;
  return labels;
}

namespace {
std::string label_name(int label, const std::vector<std::string>& classes) {
  return label < 0 || label >= static_cast<int>(classes.size()) ? std::string("unknown")
                                                                : classes[static_cast<size_t>(label)];
}
}  // namespace

std::string segments_json(std::span<const Segment> segments, const std::vector<std::string>& classes) {
  nlohmann::json arr = nlohmann::json::array();
  for (const Segment& s : segments)
    arr.push_back({{"first", s.first},
                   {"last", s.last},
                   {"label", label_name(s.label, classes)},
                   {"confidence", std::round(s.confidence * 1e4) / 1e4}});
  return arr.dump();
}

std::string segments_csv(std::span<const Segment> segments, const std::vector<std::string>& classes) {
  std::ostringstream out;
  out << "first,last,label,confidence\n";
  for (const Segment& s : segments) {
    char conf[32];
    std::snprintf(conf, sizeof conf, "%.4f", s.confidence);
    out << s.first << ',' << s.last << ',' << label_name(s.label, classes) << ',' << conf << '\n';
  }
  return out.str();
}

}  // namespace quadmotion::recognition
