#include "quadmotion/error.hpp"

namespace quadmotion {

namespace {
std::string prefixed(const std::string& m) {
  if (m.rfind("quadmotion: ", 0) == 0) return m;
  return "quadmotion: " + m;
}
std::string join_format(const std::string& file, const std::string& place, const std::string& what) {
  std::string s = file;
  if (!place.empty()) s += (s.empty() ? "" : ": ") + place;
  if (!what.empty()) s += (s.empty() ? "" : ": ") + what;
  return s;
}
}  // namespace

Error::Error(const std::string& message) : std::runtime_error(prefixed(message)) {}

FormatError::FormatError(const std::string& file, const std::string& place, const std::string& what)
    : Error(join_format(file, place, what)), file_(file) {}

InvalidArgument::InvalidArgument(const std::string& what) : Error(what) {}

DatabaseError::DatabaseError(const std::string& what) : Error(what) {}

}  // namespace quadmotion
