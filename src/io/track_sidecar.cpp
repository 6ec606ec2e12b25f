// The JSON sidecar of a 2D track file (`<file>.json`): the frame rate and image facts that a
// DeepLabCut CSV has no place for. Written by the tracker through write_dlc_csv, read by
// read_track2d. See include/quadmotion/io.hpp and docs/formats.md.
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "io/text_util.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "util/json_parse.hpp"

namespace quadmotion::io {

std::filesystem::path sidecar_path(const std::filesystem::path& track_file) {
  std::filesystem::path p = track_file;
  p += ".json";
  return p;
}

std::optional<TrackSidecar> read_track_sidecar(const std::filesystem::path& track_file) {
  const std::filesystem::path path = sidecar_path(track_file);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return std::nullopt;
  const std::string file = path.string();
  nlohmann::json j = util::parse_json(detail::slurp(path), file, "expected the JSON of a track sidecar");
  if (!j.is_object()) throw FormatError(file, "", "expected a JSON object {\"fps\": ...}");
  TrackSidecar s;
  auto number = [&](const char* key, double lo) -> double {
    const auto it = j.find(key);
    if (it == j.end()) return std::nan("");
    if (!it->is_number() || !std::isfinite(it->get<double>()) || it->get<double>() < lo)
      throw FormatError(
          file, std::string("key \"") + key + "\"",
          std::string("expected a number >= ") + detail::fmt_rate(lo) + ", found " + it->dump());
    return it->get<double>();
  };
  if (!j.contains("fps")) throw FormatError(file, "", "expected the key \"fps\" (frames per second)");
  s.fps = number("fps", 0);
  if (!(s.fps > 0)) throw FormatError(file, "key \"fps\"", "expected a rate > 0, found " + j["fps"].dump());
  if (const double f = number("frames", 0); !std::isnan(f)) s.frames = static_cast<int64_t>(f);
  if (const double w = number("width", 0); !std::isnan(w)) s.width = static_cast<int>(w);
  if (const double h = number("height", 0); !std::isnan(h)) s.height = static_cast<int>(h);
  for (auto [key, out] : {std::pair{"video", &s.video}, std::pair{"generator", &s.generator}}) {
    const auto it = j.find(key);
    if (it == j.end()) continue;
    if (!it->is_string())
      throw FormatError(file, std::string("key \"") + key + "\"", "expected a string, found " + it->dump());
    *out = it->get<std::string>();
  }
  return s;
}

void write_track_sidecar(const TrackSidecar& sidecar, const std::filesystem::path& track_file) {
  if (!(sidecar.fps > 0) || !std::isfinite(sidecar.fps))
    throw InvalidArgument("quadmotion: track sidecar: fps must be > 0, found " + std::to_string(sidecar.fps));
  nlohmann::ordered_json j;
  j["fps"] = sidecar.fps;
  if (sidecar.frames >= 0) j["frames"] = sidecar.frames;
  if (sidecar.width > 0) j["width"] = sidecar.width;
  if (sidecar.height > 0) j["height"] = sidecar.height;
  if (!sidecar.video.empty()) j["video"] = sidecar.video;
  j["generator"] = sidecar.generator.empty() ? std::string("quadmotion") : sidecar.generator;
  detail::write_atomically(sidecar_path(track_file), j.dump(2) + "\n");
}

}  // namespace quadmotion::io
