// Format names, detection and the read_motion / write_motion dispatch.
#include "quadmotion/io.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "quadmotion/error.hpp"
#include "test_support.hpp"

namespace quadmotion::io {
namespace {

TEST(Formats, NamesRoundTrip) {
  for (Format f : {Format::kAuto, Format::kC3d, Format::kBvh, Format::kTrc, Format::kCsv, Format::kDogJoints,
                   Format::kDlc, Format::kCsv2d})
    EXPECT_EQ(parse_format(format_name(f)), f);
  EXPECT_EQ(format_name(Format::kDogJoints), "dog-joints");
  EXPECT_EQ(parse_format("BVH"), Format::kBvh);
  EXPECT_THROW(parse_format("fbx"), InvalidArgument);
}

TEST(Formats, DetectSharedFiles) {
  QM_SHARED_OR_SKIP(vhdc, "horse-vhdc/Horse1_M1_walk1_kinematics.csv");
  QM_SHARED_OR_SKIP(dlc, "horse-dlc/CollectedData_lyphardcross.csv");
  QM_SHARED_OR_SKIP(dog, "dog-mann/joints/dog_trot_joint_pos.txt");
  QM_SHARED_OR_SKIP(bvh, "human-cmu-bvh/131_01.bvh");
  EXPECT_EQ(detect_format(vhdc), Format::kCsv);
  EXPECT_EQ(detect_format(dlc), Format::kDlc);
  EXPECT_EQ(detect_format(dog), Format::kDogJoints);
  EXPECT_EQ(detect_format(bvh), Format::kBvh);
  // A .txt that is not 81 numbers per line is refused with a hint to pass --format.
  EXPECT_THROW(detect_format(dog.parent_path().parent_path() / "dog_clips_info.txt"), FormatError);
}

class IoFiles : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::temp_dir("io"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path file(const std::string& name, const std::string& text) {
    auto p = dir_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  std::filesystem::path dir_;
};

TEST_F(IoFiles, DetectByExtensionAndContent) {
  EXPECT_EQ(detect_format(file("a.C3D", std::string(512, '\0'))), Format::kC3d);
  EXPECT_EQ(detect_format(file("a.trc", "PathFileType\t4\n")), Format::kTrc);
  EXPECT_EQ(detect_format(file("pts.csv", "frame,nose_x,nose_y\n0,1,2\n")), Format::kCsv2d);
  EXPECT_EQ(detect_format(file("m.csv", "Time,nose_x,nose_y,nose_z\n0,1,2,3\n")), Format::kCsv);
  EXPECT_EQ(detect_format(file("pts2.csv", "Time,NoseX,NoseY\n0,1,2\n")), Format::kCsv2d);
  EXPECT_EQ(detect_format(file("m2.csv", "\"Frame#\",\"Time\",\"HeadX\",\"HeadY\",\"HeadZ\"\n1,0,1,2,3\n")),
            Format::kCsv);
  EXPECT_EQ(detect_format(file("noext", "HIERARCHY\nROOT A\n")), Format::kBvh);
  EXPECT_EQ(detect_format(file("motion.data", "PathFileType\t4\n")), Format::kTrc);
  EXPECT_THROW(detect_format(file("notes.txt", "hello\n")), FormatError);
  EXPECT_THROW(detect_format(file("what.xyz", "hello\n")), InvalidArgument);
}

TEST_F(IoFiles, ReadMotionDispatchesAndRefuses2d) {
  const auto csv = file("Horse9_M1_walk1_kinematics.csv", "Frame,Time,AX,AY,AZ\n1,0,1,2,3\n2,0.5,4,5,6\n");
  const Motion m = read_motion(csv);
  EXPECT_EQ(m.num_frames, 2);
  EXPECT_DOUBLE_EQ(m.fps, 2.0);
  EXPECT_EQ(m.meta.name, "Horse9_M1_walk1_kinematics");
  EXPECT_EQ(m.meta.source, csv.string());
  const auto dlc = file("labels.csv", "scorer,s,s\nbodyparts,nose,nose\ncoords,x,y\n0,1,2\n");
  try {
    read_motion(dlc);
    ADD_FAILURE();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("2D keypoint file"), std::string::npos) << e.what();
  }
  ReadOptions o;
  o.format = Format::kCsv2d;
  EXPECT_THROW(read_motion(csv, o), InvalidArgument);
  EXPECT_THROW(read_motion(dir_ / "absent.csv"), InvalidArgument);
}

TEST_F(IoFiles, ReadMotionAppliesUpAndFpsToTrc) {
  Motion m(2, {"A"}, 50.0);
  m.at(0, 0)[0] = 1, m.at(0, 0)[1] = 2, m.at(0, 0)[2] = 3;
  m.at(1, 0)[0] = 4, m.at(1, 0)[1] = 5, m.at(1, 0)[2] = 6;
  const auto p = dir_ / "y_up.trc";
  write_motion(m, p);
  ReadOptions o;
  o.up = UpAxis::kY;
  o.fps = 25;
  const Motion r = read_motion(p, o);
  EXPECT_DOUBLE_EQ(r.fps, 25.0);
  EXPECT_FLOAT_EQ(r.at(0, 0)[0], 1.0f);
  EXPECT_FLOAT_EQ(r.at(0, 0)[1], -3.0f);
  EXPECT_FLOAT_EQ(r.at(0, 0)[2], 2.0f);
}

TEST_F(IoFiles, WriteMotionByExtension) {
  Motion m(3, {"A", "B"}, 100.0);
  for (size_t i = 0; i < m.xyz.size(); ++i) m.xyz[i] = static_cast<float>(i) * 1.5f;
  m.at(1, 1)[0] = m.at(1, 1)[1] = m.at(1, 1)[2] = kMissing;
  for (const char* name : {"out.csv", "out.trc"}) {
    write_motion(m, dir_ / name);
    const Motion r = read_motion(dir_ / name);
    EXPECT_EQ(r.markers, m.markers) << name;
    EXPECT_FALSE(r.present(1, 1)) << name;
    EXPECT_FLOAT_EQ(r.at(2, 1)[2], m.at(2, 1)[2]) << name;
  }
  EXPECT_THROW(write_motion(m, dir_ / "out.bvh"), InvalidArgument);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "out.bvh"));
  Motion bad = m;
  bad.fps = 0;
  EXPECT_THROW(write_motion(bad, dir_ / "bad.csv"), InvalidArgument);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "bad.csv"));
}

}  // namespace
}  // namespace quadmotion::io
