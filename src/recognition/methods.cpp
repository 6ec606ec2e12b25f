// The recognition methods' table (recognition.hpp) and the names every front end parses.
#include <algorithm>
#include <cassert>

#include "quadmotion/error.hpp"
#include "voting.hpp"

namespace quadmotion::recognition {

// In Method order (method_info asserts it). Figure numbers are the paper's.
const std::array<MethodInfo, kMethodCount> kMethods = {{
    {Method::kKnn, "knn", "kNN", "fig4",
     "kNN voting per frame (white = no vote, black = the most votes of any frame, see the colour bar), like "
     "the paper's figure 4; the red line is the number of voters",
     false, vote_knn},
    {Method::kLng, "lng", "LNG", "fig5",
     "LNG voting per frame (white = no vote, black = the most votes of a frame once paths span the window, "
     "see the colour bar), like the paper's figure 5; the red line is the number of voting paths",
     true, vote_lng},
}};

const MethodInfo& method_info(Method m) {
  const auto i = static_cast<size_t>(m);
  assert(i < kMethods.size() && kMethods[i].method == m);
  return kMethods[i];
}

std::string method_name(Method m) { return method_info(m).name; }

Method parse_method(const std::string& name) {
  std::string accepted;
  for (const MethodInfo& info : kMethods) {
    if (name == info.name) return info.method;
    accepted += (accepted.empty() ? "" : &info == &kMethods.back() ? " or " : ", ") + std::string(info.name);
  }
  throw InvalidArgument("quadmotion: recognition method: expected " + accepted + ", found '" + name + "'");
}

std::vector<Method> parse_methods(const std::string& list) {
  std::vector<Method> out;
  size_t start = 0;
  while (start <= list.size()) {
    const size_t comma = std::min(list.find(',', start), list.size());
    const std::string item = list.substr(start, comma - start);
    const Method m = parse_method(item);
    if (std::find(out.begin(), out.end(), m) == out.end()) out.push_back(m);
    start = comma + 1;
  }
  return out;
}

}  // namespace quadmotion::recognition
