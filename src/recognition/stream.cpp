// Live input for the recogniser: CSV lines of marker coordinates at the stream's rate,
// interpolated to the feature rate and turned into feature vectors one frame at a time.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>

#include "quadmotion/error.hpp"
#include "quadmotion/recognition.hpp"

namespace quadmotion::recognition {

namespace {
std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool any = false;
  // Commas, semicolons and tabs separate fields (empty fields kept); runs of spaces
  // separate fields only on lines without those.
  const bool delimited = line.find_first_of(",;\t") != std::string::npos;
  for (char c : line) {
    if (c == '\r' || c == '\n') continue;
    const bool sep = delimited ? (c == ',' || c == ';' || c == '\t') : c == ' ';
    if (sep) {
      if (delimited || !cur.empty()) out.push_back(cur);
      cur.clear();
      any = true;
    } else {
      cur += c;
    }
  }
  if (!cur.empty() || (delimited && any)) out.push_back(cur);
  for (auto& f : out) {
    size_t a = f.find_first_not_of(" \"'"), b = f.find_last_not_of(" \"'");
    f = a == std::string::npos ? std::string() : f.substr(a, b - a + 1);
  }
  return out;
}

bool parse_number(const std::string& s, float* v) {
  if (s.empty()) {
    *v = kMissing;
    return true;
  }
  std::string lower = s;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  if (lower == "nan" || lower == "na") {
    *v = kMissing;
    return true;
  }
  char* end = nullptr;
  const double d = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || *end != '\0' || std::isinf(d)) return false;
  *v = static_cast<float>(d);
  return true;
}

std::string simplify(const std::string& s) {
  std::string out;
  for (unsigned char c : s)
    if (std::isalnum(c)) out += static_cast<char>(std::tolower(c));
  return out;
}
}  // namespace

bool parse_stream_line(const std::string& line, int columns, std::vector<float>& out, std::string* error) {
  const auto fields = split_fields(line);
  if (columns < 0) columns = static_cast<int>(fields.size());
  if (static_cast<int>(fields.size()) != columns) {
    if (error)
      *error = "expected " + std::to_string(columns) + " numbers, found " + std::to_string(fields.size());
    return false;
  }
  out.resize(static_cast<size_t>(columns));
  for (int i = 0; i < columns; ++i)
    if (!parse_number(fields[static_cast<size_t>(i)], &out[static_cast<size_t>(i)])) {
      if (error)
        *error =
            "field " + std::to_string(i + 1) + " is not a number: '" + fields[static_cast<size_t>(i)] + "'";
      return false;
    }
  return true;
}

bool parse_stream_header(const std::string& line, const std::vector<std::string>& markers,
                         std::vector<int>& column_of) {
  const auto fields = split_fields(line);
  if (fields.empty()) return false;
  for (const auto& f : fields) {
    float v;
    if (!f.empty() && parse_number(f, &v)) return false;
  }
  std::vector<std::string> simple;
  for (const auto& f : fields) simple.push_back(simplify(f));
  column_of.assign(markers.size() * 3, -1);
  std::string missing;
  for (size_t m = 0; m < markers.size(); ++m)
    for (int a = 0; a < 3; ++a) {
      const std::string want = simplify(markers[m]) + static_cast<char>('x' + a);
      auto it = std::find(simple.begin(), simple.end(), want);
      if (it == simple.end())
        missing += (missing.empty() ? "" : ", ") + markers[m] + static_cast<char>('X' + a);
      else
        column_of[m * 3 + static_cast<size_t>(a)] = static_cast<int>(it - simple.begin());
    }
  if (!missing.empty())
    throw InvalidArgument("quadmotion: <stdin>: line 1: the header lacks the marker columns " + missing);
  return true;
}

StreamFeatures::StreamFeatures(const MarkerSet& set, features::FeatureSet features, double input_fps,
                               double feature_fps)
    : set_(features), input_fps_(input_fps), feature_fps_(feature_fps) {
  if (!(input_fps > 0) || !(feature_fps > 0))
    throw InvalidArgument("quadmotion: stream: frame rates must be > 0, found input " +
                          std::to_string(input_fps) + " Hz, features " + std::to_string(feature_fps) + " Hz");
  for (const auto& [name, role] : set.markers) names_.push_back(name);
  Motion probe(1, names_, input_fps);
  roles_ = resolve_roles(set, probe);
}

void StreamFeatures::add(std::span<const float> frame, const std::function<void(const float*)>& emit) {
  add_at(static_cast<double>(inputs_) / input_fps_, frame, emit);
}

void StreamFeatures::add_at(double seconds, std::span<const float> frame,
                            const std::function<void(const float*)>& emit) {
  const size_t cols = static_cast<size_t>(columns());
  const int64_t i = inputs_++;
  std::vector<float> current(frame.begin(),
                             frame.begin() + static_cast<std::ptrdiff_t>(std::min(cols, frame.size())));
  current.resize(cols, kMissing);
  // Times count from the first input frame; a time that does not increase is taken as the
  // previous one plus one nominal input period (the caller reports such lines).
  if (i == 0) first_time_ = seconds;
  double ti = seconds - first_time_;
  if (i > 0 && !(ti > previous_time_)) ti = previous_time_ + 1.0 / input_fps_;
  // Feature frames j with time in (t_{i-1}, t_i]; the first input frame gives frame 0.
  Motion one(1, names_, feature_fps_);
  while (static_cast<double>(outputs_) / feature_fps_ <= ti + 1e-9) {
    const double tj = static_cast<double>(outputs_) / feature_fps_;
    const double u = i == 0 ? 1.0 : std::clamp((tj - previous_time_) / (ti - previous_time_), 0.0, 1.0);
    for (size_t c = 0; c < cols; ++c) {
      const float a = i == 0 ? current[c] : previous_[c];
      one.xyz[c] = u >= 1.0 ? current[c] : static_cast<float>(a + u * (current[c] - a));
    }
    std::vector<float> pos = features::normalised_points(one, roles_);
    history_.push_back(pos);
    // The feature-set table says how many frames the backward differences need.
    if (history_.size() > static_cast<size_t>(features::feature_set_info(set_).max_derivative()) + 1)
      history_.erase(history_.begin());
    std::vector<float> out(static_cast<size_t>(features::feature_dim(set_)), kMissing);
    features::backward_features(history_, feature_fps_, set_, out.data());
    ++outputs_;
    emit(out.data());
  }
  previous_ = std::move(current);
  previous_time_ = ti;
}

int stream_time_column(const std::string& line) {
  const auto fields = split_fields(line);
  for (size_t i = 0; i < fields.size(); ++i) {
    const std::string s = simplify(fields[i]);
    if (s == "time" || s == "t" || s == "times" || s == "timesec" || s == "timeseconds" || s == "seconds" ||
        s == "sec")
      return static_cast<int>(i);
  }
  return -1;
}

}  // namespace quadmotion::recognition
