#include "server/params.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>

namespace quadmotion::server {
namespace {

// At most this many characters are quoted back in a message, so an error never echoes a
// megabyte of input.
std::string shown(const std::string& s) {
  std::string out;
  for (char c : s.substr(0, 40)) out += (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) ? '?' : c;
  return "'" + out + (s.size() > 40 ? "...'" : "'");
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::string percent_decode(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '+') {
      out += ' ';
    } else if (s[i] == '%') {
      const int hi = i + 1 < s.size() ? hex_value(s[i + 1]) : -1;
      const int lo = i + 2 < s.size() ? hex_value(s[i + 2]) : -1;
      if (hi < 0 || lo < 0)
        bad_request("malformed percent escape in the query string near " + shown(s.substr(i)));
      out += static_cast<char>(hi * 16 + lo);
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

}  // namespace

void bad_request(const std::string& what) { throw HttpError(400, "quadmotion: serve: " + what); }

Params Params::from_query_string(const std::string& query) {
  std::map<std::string, std::string> values;
  size_t pos = 0;
  while (pos <= query.size()) {
    size_t amp = query.find('&', pos);
    if (amp == std::string::npos) amp = query.size();
    const std::string pair = query.substr(pos, amp - pos);
    if (!pair.empty()) {
      const size_t eq = pair.find('=');
      const std::string key = percent_decode(pair.substr(0, eq));
      const std::string value = eq == std::string::npos ? "" : percent_decode(pair.substr(eq + 1));
      if (key.empty()) bad_request("empty parameter name in the query string");
      values[key] = value;
    }
    pos = amp + 1;
  }
  return Params(std::move(values));
}

std::string Params::text(const std::string& key, const std::string& fallback) const {
  const auto it = values_.find(key);
  return it == values_.end() ? fallback : it->second;
}

int64_t parse_integer(const std::string& text, const std::string& what, int64_t lo, int64_t hi) {
  const bool negative = !text.empty() && text[0] == '-';
  const std::string digits = negative ? text.substr(1) : text;
  if (digits.empty() || digits.size() > 18 || digits.find_first_not_of("0123456789") != std::string::npos)
    bad_request("expected an integer for " + what + ", found " + shown(text));
  const int64_t v = (negative ? -1 : 1) * std::strtoll(digits.c_str(), nullptr, 10);
  if (v < lo || v > hi)
    bad_request(what + " must lie in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], found " +
                std::to_string(v));
  return v;
}

double parse_number(const std::string& text, const std::string& what, double lo, double hi) {
  if (text.empty() || text.size() > 40 || text.find_first_not_of("0123456789+-.eE") != std::string::npos)
    bad_request("expected a number for " + what + ", found " + shown(text));
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v))
    bad_request("expected a number for " + what + ", found " + shown(text));
  if (v < lo || v > hi)
    bad_request(what + " must lie in [" + nlohmann::json(lo).dump() + ", " + nlohmann::json(hi).dump() +
                "], found " + nlohmann::json(v).dump());
  return v;
}

int64_t Params::integer(const std::string& key, int64_t lo, int64_t hi,
                        std::optional<int64_t> fallback) const {
  const auto it = values_.find(key);
  if (it == values_.end()) {
    if (!fallback) bad_request("missing parameter '" + key + "'");
    return *fallback;
  }
  return parse_integer(it->second, "parameter '" + key + "'", lo, hi);
}

double Params::number(const std::string& key, double lo, double hi, std::optional<double> fallback) const {
  const auto it = values_.find(key);
  if (it == values_.end()) {
    if (!fallback) bad_request("missing parameter '" + key + "'");
    return *fallback;
  }
  return parse_number(it->second, "parameter '" + key + "'", lo, hi);
}

bool Params::flag(const std::string& key, bool fallback) const {
  const auto it = values_.find(key);
  if (it == values_.end()) return fallback;
  const std::string& v = it->second;
  if (v == "1" || v == "true" || v == "yes" || v.empty()) return true;
  if (v == "0" || v == "false" || v == "no") return false;
  bad_request("parameter '" + key + "' must be 1/true/yes or 0/false/no, found " + shown(v));
}

std::string Params::choice(const std::string& key, const std::vector<std::string>& choices,
                           const std::string& fallback) const {
  const auto it = values_.find(key);
  if (it == values_.end()) return fallback;
  for (const auto& c : choices)
    if (c == it->second) return c;
  std::string list;
  for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
  bad_request("parameter '" + key + "' must be one of " + list + ", found " + shown(it->second));
}

void Params::only(const std::vector<std::string>& known) const {
  for (const auto& [key, value] : values_) {
    bool ok = false;
    for (const auto& k : known) ok = ok || k == key;
    if (!ok) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      bad_request("unknown parameter " + shown(key) +
                  (list.empty() ? " (this route takes none)" : " (known: " + list + ")"));
    }
  }
}

PosedQuery parse_pose_body(const std::string& body) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(body);
  } catch (const nlohmann::json::exception& e) {
    bad_request(std::string("the body is not valid JSON: ") + e.what());
  }
  if (!j.is_object()) bad_request("the body must be a JSON object with \"feature\" or \"markers\"");
  PosedQuery q;
  for (const auto& [key, value] : j.items()) {
    if (key == "k") {
      if (!value.is_number_integer()) bad_request("\"k\" must be an integer");
      const int64_t k = value.get<int64_t>();
      if (k < 1 || k > 4096) bad_request("\"k\" must lie in [1, 4096], found " + std::to_string(k));
      q.k = static_cast<int>(k);
    } else if (key == "exclude") {
      if (!value.is_string()) bad_request("\"exclude\" must be a string");
      q.exclude = value.get<std::string>();
    } else if (key == "feature") {
      if (!value.is_array() || value.size() != 15)
        bad_request("\"feature\" must be an array of 15 numbers (head, LF, RF, LH, RH; x, y, z; mm)");
      for (const auto& v : value) {
        if (!v.is_number()) bad_request("\"feature\" must hold numbers only");
        const double d = v.get<double>();
        if (!std::isfinite(d) || std::fabs(d) > 1e7) bad_request("\"feature\" values must be finite mm");
        q.feature.push_back(static_cast<float>(d));
      }
    } else if (key == "markers") {
      if (!value.is_object() || value.empty() || value.size() > 512)
        bad_request("\"markers\" must be an object {name: [x, y, z], ...} (mm, Z up)");
      for (const auto& [name, xyz] : value.items()) {
        if (!xyz.is_array() || xyz.size() != 3)
          bad_request("marker " + shown(name) + " must be [x, y, z] (mm)");
        std::vector<float> p;
        for (const auto& v : xyz) {
          if (!v.is_number()) bad_request("marker " + shown(name) + " must hold numbers");
          const double d = v.get<double>();
          if (!std::isfinite(d) || std::fabs(d) > 1e7)
            bad_request("marker " + shown(name) + " must be finite mm");
          p.push_back(static_cast<float>(d));
        }
        q.markers.emplace_back(name, std::move(p));
      }
    } else {
      bad_request("unknown key " + shown(key) + " in the body (known: feature, markers, k, exclude)");
    }
  }
  if (q.feature.empty() == q.markers.empty())
    bad_request("the body needs exactly one of \"feature\" and \"markers\"");
  return q;
}

std::optional<std::string> static_relative_path(const std::string& decoded_path) {
  if (decoded_path.empty() || decoded_path[0] != '/') return std::nullopt;
  if (decoded_path == "/") return std::string("index.html");
  std::string rel = decoded_path.substr(1);
  if (rel.size() > 200) return std::nullopt;
  for (char c : rel)
    if (c == '\\' || c == '\0' || c == ':' || static_cast<unsigned char>(c) < 0x20) return std::nullopt;
  size_t pos = 0;
  while (pos <= rel.size()) {
    size_t slash = rel.find('/', pos);
    if (slash == std::string::npos) slash = rel.size();
    const std::string seg = rel.substr(pos, slash - pos);
    if (seg.empty() || seg == "." || seg == ".." || seg[0] == '.') return std::nullopt;
    pos = slash + 1;
  }
  return rel;
}

}  // namespace quadmotion::server
