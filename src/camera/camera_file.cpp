// The camera file: a posed pinhole camera and its image size as JSON
// (include/quadmotion/camera.hpp; keys in docs/camera.md).
#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "quadmotion/camera.hpp"
#include "quadmotion/error.hpp"
#include "util/json_parse.hpp"

namespace quadmotion::camera {
namespace {

constexpr const char* kFormat = "quadmotion-camera";

// A finite number at `key` of `obj` (dotted path `name` for messages).
double number(const nlohmann::json& obj, const char* key, const std::string& name,
              const std::string& source) {
  if (!obj.contains(key)) throw FormatError(source, "key '" + name + "'", "missing (expected a number)");
  const auto& v = obj.at(key);
  if (!v.is_number())
    throw FormatError(source, "key '" + name + "'", "expected a number, found " + std::string(v.type_name()));
  const double d = v.get<double>();
  if (!std::isfinite(d)) throw FormatError(source, "key '" + name + "'", "expected a finite number");
  return d;
}

}  // namespace

std::string CameraFile::to_json() const {
  const Intrinsics& k = camera.intrinsics;
  nlohmann::json j;
  j["format"] = kFormat;
  j["version"] = 1;
  j["model"] = "pinhole";
  j["units"] = {{"intrinsics", "px"}, {"t", "mm"}, {"centre", "mm"}, {"world", "mm, Z up"}};
  j["image_size"] = width > 0 && height > 0 ? nlohmann::json::array({width, height}) : nlohmann::json();
  j["intrinsics"] = {{"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy}, {"skew", k.skew}};
  const auto& R = camera.R;
  j["R"] = {{R[0], R[1], R[2]}, {R[3], R[4], R[5]}, {R[6], R[7], R[8]}};
  j["t"] = camera.t;
  j["centre"] = camera.centre();
  return j.dump(2);
}

// Over 80 lines: one check per key, each with its own message.
CameraFile CameraFile::from_json(const std::string& text, const std::string& source) {
  nlohmann::json j = util::parse_json(text, source, "not JSON");
  if (!j.is_object()) throw FormatError(source, "", "expected a JSON object (a camera file, docs/camera.md)");
  if (j.contains("format") && j["format"] != kFormat)
    throw FormatError(source, "key 'format'",
                      std::string("expected \"") + kFormat + "\", found " + j["format"].dump());
  if (j.contains("model") && j["model"] != "pinhole")
    throw FormatError(source, "key 'model'", "expected \"pinhole\", found " + j["model"].dump());
  CameraFile out;
  if (!j.contains("intrinsics") || !j["intrinsics"].is_object())
    throw FormatError(source, "key 'intrinsics'", "missing (expected an object with fx, fy, cx, cy)");
  const auto& ki = j["intrinsics"];
  Intrinsics& k = out.camera.intrinsics;
  k.fx = number(ki, "fx", "intrinsics.fx", source);
  k.fy = number(ki, "fy", "intrinsics.fy", source);
  k.cx = number(ki, "cx", "intrinsics.cx", source);
  k.cy = number(ki, "cy", "intrinsics.cy", source);
  k.skew = ki.contains("skew") ? number(ki, "skew", "intrinsics.skew", source) : 0.0;
  if (!(k.fx > 0))
    throw FormatError(source, "key 'intrinsics.fx'", fmt::format("expected > 0, found {}", k.fx));
  if (!(k.fy > 0))
    throw FormatError(source, "key 'intrinsics.fy'", fmt::format("expected > 0, found {}", k.fy));
  if (!j.contains("R") || !j["R"].is_array() || j["R"].size() != 3)
    throw FormatError(source, "key 'R'", "missing or not 3 rows (expected a 3x3 rotation, world to camera)");
  for (size_t r = 0; r < 3; ++r) {
    const auto& row = j["R"][r];
    if (!row.is_array() || row.size() != 3)
      throw FormatError(source, fmt::format("key 'R' row {}", r + 1), "expected 3 numbers");
    for (size_t c = 0; c < 3; ++c) {
      if (!row[c].is_number() || !std::isfinite(row[c].get<double>()))
        throw FormatError(source, fmt::format("key 'R' row {}", r + 1), "expected 3 finite numbers");
      out.camera.R[r * 3 + c] = row[c].get<double>();
    }
  }
  // R R^T = I and det R = +1, to the precision of a printed double.
  const auto& R = out.camera.R;
  double off = 0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      double d = 0;
      for (int c = 0; c < 3; ++c) d += R[static_cast<size_t>(a * 3 + c)] * R[static_cast<size_t>(b * 3 + c)];
      off = std::max(off, std::abs(d - (a == b ? 1.0 : 0.0)));
    }
  const double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                     R[2] * (R[3] * R[7] - R[4] * R[6]);
  if (off > 1e-6 || det < 0)
    throw FormatError(
        source, "key 'R'",
        fmt::format("not a rotation (|R R^T - I| = {:.3g}, det {:.6f}; expected 0 and 1)", off, det));
  if (!j.contains("t") || !j["t"].is_array() || j["t"].size() != 3)
    throw FormatError(source, "key 't'", "missing or not 3 numbers (expected the translation, mm)");
  for (size_t i = 0; i < 3; ++i) {
    if (!j["t"][i].is_number() || !std::isfinite(j["t"][i].get<double>()))
      throw FormatError(source, "key 't'", "expected 3 finite numbers (mm)");
    out.camera.t[i] = j["t"][i].get<double>();
  }
  if (j.contains("image_size") && !j["image_size"].is_null()) {
    const auto& s = j["image_size"];
    if (!s.is_array() || s.size() != 2 || !s[0].is_number_integer() || !s[1].is_number_integer() ||
        s[0].get<int64_t>() <= 0 || s[1].get<int64_t>() <= 0 || s[0].get<int64_t>() > 1000000 ||
        s[1].get<int64_t>() > 1000000)
      throw FormatError(source, "key 'image_size'",
                        "expected [width, height] in pixels (positive integers) or null");
    out.width = static_cast<int>(s[0].get<int64_t>());
    out.height = static_cast<int>(s[1].get<int64_t>());
  }
  return out;
}

CameraFile CameraFile::load(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FormatError(path.string(), "", "cannot open the camera file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return from_json(ss.str(), path.string());
}

void CameraFile::save(const std::filesystem::path& path) const {
  const auto tmp = path.string() + fmt::format(".tmp-{}", ::getpid());
  {
    std::ofstream out(tmp, std::ios::binary);
    out << to_json() << "\n";
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw Error(path.string() + ": cannot write the camera file");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw Error(path.string() + ": cannot write the camera file");
  }
}

}  // namespace quadmotion::camera
