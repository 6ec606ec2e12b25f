// One JSON parse for every reader of a JSON file (marker sets, keypoint maps, camera files,
// track sidecars, key frames): nlohmann's two parse failures become the reader's one-line
// FormatError. parse_error names its byte; a number beyond double is out_of_range (406), which
// would otherwise escape the readers' error handling (found by fuzz_markerset_json).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "quadmotion/error.hpp"

namespace quadmotion::util {

// `invalid` is the reader's message for text that is not JSON ("invalid JSON", "expected ...").
template <class JsonT = nlohmann::json>
JsonT parse_json(const std::string& text, const std::string& source, const std::string& invalid) {
  try {
    return JsonT::parse(text);
  } catch (const typename JsonT::parse_error& e) {
    throw FormatError(source, "byte " + std::to_string(e.byte), invalid);
  } catch (const typename JsonT::out_of_range&) {
    throw FormatError(source, "", "invalid JSON: a number out of range");
  }
}

}  // namespace quadmotion::util
