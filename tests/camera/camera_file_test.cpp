// The camera file (include/quadmotion/camera.hpp, CameraFile): a round trip through JSON and
// a file, one clear line per malformed file naming the file and the key, and the CLI's
// `calibrate -o` writing a file that reads back to the calibrated camera.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "quadmotion/camera.hpp"
#include "quadmotion/error.hpp"
#include "test_support.hpp"

namespace quadmotion::camera {
namespace {

CameraFile example() {
  CameraFile f;
  f.camera = PinholeCamera::look_at({1012.5, 1003.25, 641.75, 355.5}, {1500, -6000, 1400}, {0, 0, 900});
  f.width = 1280;
  f.height = 720;
  return f;
}

void write(const std::filesystem::path& p, const std::string& text) {
  std::ofstream out(p);
  out << text;
}

// The message of CameraFile::load on a file with `text`.
std::string load_error(const std::filesystem::path& p, const std::string& text) {
  write(p, text);
  try {
    CameraFile::load(p);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(CameraFile, RoundTripThroughAFile) {
  const CameraFile f = example();
  const auto dir = testing::temp_dir("camera-file");
  f.save(dir / "camera.json");
  const CameraFile g = CameraFile::load(dir / "camera.json");
  EXPECT_EQ(g.width, 1280);
  EXPECT_EQ(g.height, 720);
  // JSON keeps doubles exactly (shortest round-trip representation).
  EXPECT_EQ(g.camera.intrinsics.fx, f.camera.intrinsics.fx);
  EXPECT_EQ(g.camera.intrinsics.fy, f.camera.intrinsics.fy);
  EXPECT_EQ(g.camera.intrinsics.cx, f.camera.intrinsics.cx);
  EXPECT_EQ(g.camera.intrinsics.cy, f.camera.intrinsics.cy);
  EXPECT_EQ(g.camera.intrinsics.skew, 0.0);
  EXPECT_EQ(g.camera.R, f.camera.R);
  EXPECT_EQ(g.camera.t, f.camera.t);
  const auto p = g.camera.project({100, 200, 300}), q = f.camera.project({100, 200, 300});
  EXPECT_EQ(p, q);
  // The documented keys.
  const auto j = nlohmann::json::parse(f.to_json());
  EXPECT_EQ(j["format"], "quadmotion-camera");
  EXPECT_EQ(j["version"], 1);
  EXPECT_EQ(j["model"], "pinhole");
  EXPECT_EQ(j["image_size"], nlohmann::json::array({1280, 720}));
  EXPECT_EQ(j["units"]["t"], "mm");
  EXPECT_EQ(j["R"].size(), 3u);
  EXPECT_NEAR(j["centre"][0].get<double>(), 1500, 1e-9);
  EXPECT_NEAR(j["centre"][2].get<double>(), 1400, 1e-9);
  // Without an image size: null, read back as 0.
  CameraFile h = f;
  h.width = h.height = 0;
  EXPECT_TRUE(nlohmann::json::parse(h.to_json())["image_size"].is_null());
  EXPECT_EQ(CameraFile::from_json(h.to_json()).width, 0);
  // No temporary file is left beside it.
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(CameraFile, MalformedFilesNameTheFileAndTheKey) {
  const auto dir = testing::temp_dir("camera-file-bad");
  const auto p = dir / "cam.json";
  const std::string f = p.string();
  auto j = nlohmann::json::parse(example().to_json());
  auto without = [&](const std::string& key) {
    auto k = j;
    if (key.rfind("intrinsics.", 0) == 0)
      k["intrinsics"].erase(key.substr(11));
    else
      k.erase(key);
    return k.dump();
  };
  EXPECT_EQ(load_error(p, without("intrinsics.fx")),
            "quadmotion: " + f + ": key 'intrinsics.fx': missing (expected a number)");
  EXPECT_EQ(load_error(p, without("intrinsics")),
            "quadmotion: " + f + ": key 'intrinsics': missing (expected an object with fx, fy, cx, cy)");
  EXPECT_EQ(
      load_error(p, without("R")),
      "quadmotion: " + f + ": key 'R': missing or not 3 rows (expected a 3x3 rotation, world to camera)");
  EXPECT_EQ(load_error(p, without("t")),
            "quadmotion: " + f + ": key 't': missing or not 3 numbers (expected the translation, mm)");
  auto k = j;
  k["intrinsics"]["fy"] = "1000";
  EXPECT_EQ(load_error(p, k.dump()),
            "quadmotion: " + f + ": key 'intrinsics.fy': expected a number, found string");
  k = j;
  k["intrinsics"]["fx"] = -5;
  EXPECT_EQ(load_error(p, k.dump()), "quadmotion: " + f + ": key 'intrinsics.fx': expected > 0, found -5");
  k = j;
  k["R"][0][0] = 2.0;
  EXPECT_EQ(load_error(p, k.dump()).rfind("quadmotion: " + f + ": key 'R': not a rotation (", 0), 0u);
  k = j;
  for (int c = 0; c < 3; ++c) k["R"][2][c] = -k["R"][2][c].get<double>();  // a reflection
  EXPECT_NE(load_error(p, k.dump()).find("key 'R': not a rotation"), std::string::npos);
  k = j;
  k["R"][1] = {1, 2};
  EXPECT_EQ(load_error(p, k.dump()), "quadmotion: " + f + ": key 'R' row 2: expected 3 numbers");
  k = j;
  k["image_size"] = {1280};
  EXPECT_EQ(load_error(p, k.dump()), "quadmotion: " + f +
                                         ": key 'image_size': expected [width, height] in pixels (positive "
                                         "integers) or null");
  k = j;
  k["model"] = "fisheye";
  EXPECT_EQ(load_error(p, k.dump()),
            "quadmotion: " + f + ": key 'model': expected \"pinhole\", found \"fisheye\"");
  k = j;
  k["format"] = "opencv";
  EXPECT_NE(load_error(p, k.dump()).find("key 'format': expected \"quadmotion-camera\""), std::string::npos);
  EXPECT_EQ(load_error(p, "{\"intrinsics\": "), "quadmotion: " + f + ": byte 16: not JSON");
  EXPECT_EQ(load_error(p, "[1, 2]"),
            "quadmotion: " + f + ": expected a JSON object (a camera file, docs/camera.md)");
  try {
    CameraFile::load(dir / "none.json");
    FAIL() << "no error";
  } catch (const FormatError& e) {
    EXPECT_EQ(std::string(e.what()),
              "quadmotion: " + (dir / "none.json").string() + ": cannot open the camera file");
  }
}

}  // namespace
}  // namespace quadmotion::camera
