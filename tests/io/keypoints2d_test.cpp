// 2D keypoints: the DeepLabCut labelled data of the racehorse video, the prediction layout
// with a likelihood threshold, multi-animal headers, generic 2D CSV and the DLC writer.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "test_support.hpp"

namespace quadmotion::io {
namespace {

TEST(Dlc, LabelledHorseData) {
  QM_SHARED_OR_SKIP(path, "horse-dlc/CollectedData_lyphardcross.csv");
  Warnings w;
  const Track2D t = read_track2d(path, {}, &w);
  EXPECT_TRUE(w.empty());
  const std::vector<std::string> parts = {"nose",        "poll",        "withers",     "croup",
                                          "LF_carpi",    "LF_fetlock",  "LF_hoof_tip", "RF_carpi",
                                          "RF_fetlock",  "RF_hoof_tip", "LH_hock",     "LH_fetlock",
                                          "LH_hoof_tip", "RH_hock",     "RH_fetlock",  "RH_hoof_tip"};
  EXPECT_EQ(t.points, parts);
  ASSERT_EQ(t.num_frames, 301);
  EXPECT_DOUBLE_EQ(t.fps, 0.0);       // still images: no rate
  EXPECT_TRUE(t.likelihood.empty());  // labelled layout has none
  ASSERT_EQ(t.frame_names.size(), 301u);
  EXPECT_EQ(t.frame_names[0], "labeled-data/2025_silk_01_nologo/img000.png");
  EXPECT_EQ(t.frame_names[150], "labeled-data/2025_silk_01_nologo/img215.png");
  // Hand-checked cells of the raw file.
  EXPECT_FLOAT_EQ(t.at(0, 0)[0], 2748.226923820379f);
  EXPECT_FLOAT_EQ(t.at(0, 0)[1], 730.5146440269498f);
  EXPECT_FALSE(t.present(0, 9));  // RF_hoof_tip empty on img000
  EXPECT_FLOAT_EQ(t.at(150, 9)[0], 1977.1304931640625f);
  EXPECT_FLOAT_EQ(t.at(150, 9)[1], 1593.3016357421875f);
  EXPECT_FLOAT_EQ(t.at(300, 15)[0], 1502.60888671875f);
  EXPECT_FLOAT_EQ(t.at(300, 15)[1], 1569.77099609375f);
  // 1039 of the 301 x 16 samples are empty (counted independently from the CSV).
  int64_t missing = 0;
  for (int64_t f = 0; f < t.num_frames; ++f)
    for (int p = 0; p < t.num_points(); ++p) missing += !t.present(f, p);
  EXPECT_EQ(missing, 1039);
  EXPECT_NEAR(t.missing_fraction(), 1039.0 / (301 * 16), 1e-12);
}

class Files2d : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::temp_dir("kp2d"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path file(const std::string& name, const std::string& text) {
    auto p = dir_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  std::filesystem::path dir_;
};

const char* kPrediction =
    "scorer,DLC_resnet50,DLC_resnet50,DLC_resnet50,DLC_resnet50,DLC_resnet50,DLC_resnet50\n"
    "bodyparts,nose,nose,nose,withers,withers,withers\n"
    "coords,x,y,likelihood,x,y,likelihood\n"
    "0,10.5,20.5,0.99,30,40,0.2\n"
    "1,11.5,21.5,0.95,,,0.0\n"
    "2,12.5,22.5,0.5,32,42,0.9\n";

TEST_F(Files2d, PredictionLayoutAndThreshold) {
  const auto p = file("pred.csv", kPrediction);
  const Track2D all = read_track2d(p);
  EXPECT_EQ(all.points, (std::vector<std::string>{"nose", "withers"}));
  ASSERT_EQ(all.num_frames, 3);
  ASSERT_EQ(all.likelihood.size(), 6u);
  EXPECT_FLOAT_EQ(all.likelihood[1], 0.2f);
  EXPECT_TRUE(all.present(0, 1));   // threshold 0 keeps low-likelihood points
  EXPECT_FALSE(all.present(1, 1));  // empty cells
  EXPECT_EQ(all.frame_names[2], "2");
  Read2DOptions o;
  o.likelihood_threshold = 0.6;
  o.fps = 30;
  const Track2D cut = read_track2d(p, o);
  EXPECT_FALSE(cut.present(0, 1));  // 0.2 < 0.6
  EXPECT_FALSE(cut.present(2, 0));  // 0.5 < 0.6
  EXPECT_TRUE(cut.present(2, 1));
  EXPECT_FLOAT_EQ(cut.at(2, 1)[1], 42.0f);
  EXPECT_DOUBLE_EQ(cut.fps, 30.0);
  EXPECT_NEAR(cut.missing_fraction(), 3.0 / 6.0, 1e-12);
}

TEST_F(Files2d, MultiAnimalHeader) {
  const auto p =
      file("multi.csv",
           "scorer,s,s,s,s\nindividuals,horse1,horse1,horse2,horse2\nbodyparts,nose,nose,nose,nose\n"
           "coords,x,y,x,y\n0,1,2,3,4\n");
  const Track2D t = read_track2d(p);
  EXPECT_EQ(t.points, (std::vector<std::string>{"horse1_nose", "horse2_nose"}));
  EXPECT_FLOAT_EQ(t.at(0, 1)[0], 3.0f);
}

TEST_F(Files2d, GenericCsv) {
  const auto p = file(
      "gen.csv", "frame,time,nose_x,nose_y,HoofX,HoofY\n0,0.00,1,2,3,4\n1,0.04,5,6,,\n2,0.08,9,10,11,12\n");
  const Track2D t = read_track2d(p);
  EXPECT_EQ(t.points, (std::vector<std::string>{"nose", "Hoof"}));
  EXPECT_EQ(t.num_frames, 3);
  EXPECT_DOUBLE_EQ(t.fps, 25.0);
  EXPECT_FALSE(t.present(1, 1));
  EXPECT_FLOAT_EQ(t.at(2, 1)[1], 12.0f);
  Read2DOptions o;
  o.format = Format::kCsv2d;
  EXPECT_EQ(read_track2d(p, o).num_frames, 3);
}

TEST_F(Files2d, Errors) {
  try {
    read_track2d(file("bad.csv", "scorer,s,s\nbodyparts,nose,nose\ncoords,x,z\n0,1,2\n"));
    ADD_FAILURE();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("line 3, column 3"), std::string::npos) << e.what();
  }
  try {
    read_track2d(
        file("short.csv", std::string(kPrediction).insert(std::string(kPrediction).find("1,11.5"), "7,1\n")));
    ADD_FAILURE();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("line 5: expected 7 cells, found 2"), std::string::npos) << e.what();
  }
  Warnings w;
  const Track2D t = read_track2d(file("cut.csv", std::string(kPrediction) + "3,13.5,2"), {}, &w);
  EXPECT_EQ(t.num_frames, 3);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("line 7: last row is cut short"), std::string::npos);
  Read2DOptions o;
  o.format = Format::kBvh;
  EXPECT_THROW(read_track2d(file("x.csv", kPrediction), o), InvalidArgument);
}

TEST_F(Files2d, DlcWriterRoundTrip) {
  Track2D t(40, {"nose", "withers", "LF_hoof_tip"}, 50.0);
  t.likelihood.assign(40 * 3, 0.75f);
  for (int64_t f = 0; f < t.num_frames; ++f)
    for (int p = 0; p < 3; ++p) t.at(f, p)[0] = 100.125f * p + f, t.at(f, p)[1] = 0.3f * f - p;
  for (int64_t f = 5; f < 9; ++f) t.at(f, 2)[0] = t.at(f, 2)[1] = kMissing;
  const auto p = dir_ / "out.csv";
  write_dlc_csv(t, p);
  EXPECT_EQ(detect_format(p), Format::kDlc);
  const Track2D r = read_track2d(p);
  EXPECT_EQ(r.points, t.points);
  ASSERT_EQ(r.num_frames, t.num_frames);
  EXPECT_EQ(r.likelihood, t.likelihood);
  for (size_t i = 0; i < t.xy.size(); ++i) {
    if (std::isnan(t.xy[i]))
      EXPECT_TRUE(std::isnan(r.xy[i])) << i;
    else
      EXPECT_EQ(r.xy[i], t.xy[i]) << i;
  }
  std::ifstream in(p);
  std::string first;
  std::getline(in, first);
  EXPECT_EQ(first,
            "scorer,quadmotion,quadmotion,quadmotion,quadmotion,quadmotion,quadmotion,quadmotion,quadmotion,"
            "quadmotion");
}

}  // namespace
}  // namespace quadmotion::io
