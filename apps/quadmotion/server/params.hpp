// Parsing of the JSON API's request parameters (query strings and JSON bodies), kept apart
// from the HTTP library so that the libFuzzer target and the mutation test call exactly what
// the server calls. Every parser either returns a value inside its documented range or throws
// HttpError(400, "quadmotion: serve: ...") naming the parameter, what was expected and what
// was found; nothing else escapes (no std::stoi exceptions, no NaN, no overflow).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace quadmotion::server {

// An error with its HTTP status; the message is the one line the CLI would print.
class HttpError : public std::runtime_error {
 public:
  HttpError(int status, const std::string& message) : std::runtime_error(message), status_(status) {}
  int status() const { return status_; }

 private:
  int status_;
};

[[noreturn]] void bad_request(const std::string& what);  // HttpError(400, "quadmotion: serve: " + what)

// Query parameters of one request (the last value wins for a repeated key).
class Params {
 public:
  Params() = default;
  explicit Params(std::map<std::string, std::string> values) : values_(std::move(values)) {}
  // Parses "a=1&b=x%20y" (percent and '+' decoding; a malformed escape is a 400).
  static Params from_query_string(const std::string& query);

  bool has(const std::string& key) const { return values_.count(key) > 0; }
  std::string text(const std::string& key, const std::string& fallback = "") const;
  // Integers in [lo, hi]; a missing key gives `fallback` (nullopt: the key is required).
  int64_t integer(const std::string& key, int64_t lo, int64_t hi, std::optional<int64_t> fallback) const;
  // Finite numbers in [lo, hi].
  double number(const std::string& key, double lo, double hi, std::optional<double> fallback) const;
  // "1", "true", "yes" / "0", "false", "no".
  bool flag(const std::string& key, bool fallback) const;
  // One of `choices`.
  std::string choice(const std::string& key, const std::vector<std::string>& choices,
                     const std::string& fallback) const;
  // Throws a 400 naming the first key that is not in `known` (a typo is never ignored).
  void only(const std::vector<std::string>& known) const;

  const std::map<std::string, std::string>& values() const { return values_; }

 private:
  std::map<std::string, std::string> values_;
};

// Strict parsers of one value (also used for path segments such as a trial id).
int64_t parse_integer(const std::string& text, const std::string& what, int64_t lo, int64_t hi);
double parse_number(const std::string& text, const std::string& what, double lo, double hi);

// A posted pose: either "feature" (the 15 normalised F_M15 numbers, mm) or "markers"
// ({name: [x, y, z], ...} in mm, Z up). Parsed from a JSON body; any other shape is a 400.
struct PosedQuery {
  std::vector<float> feature;                                       // 15 values, or empty
  std::vector<std::pair<std::string, std::vector<float>>> markers;  // or these
  int k = 16;
  std::string exclude = "none";
};
PosedQuery parse_pose_body(const std::string& body);

// Static files: the relative path below the viewer folder for a request path, or nullopt
// when the path tries to leave it (a ".." segment, a backslash, a NUL, a drive or an empty
// segment after decoding). "/" maps to "index.html".
std::optional<std::string> static_relative_path(const std::string& decoded_path);

}  // namespace quadmotion::server
