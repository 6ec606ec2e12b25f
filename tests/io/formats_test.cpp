// The format table (io_formats.hpp): one row per format, consistent with the enum, the
// readers and writers; detection by extension and content; the messages that list formats
// are built from the table in its order.
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <string>

#include "quadmotion/convert.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/io_formats.hpp"
#include "test_support.hpp"

namespace quadmotion::io {
namespace {

template <class F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(FormatTable, OneConsistentRowPerFormat) {
  std::set<std::string> names;
  std::set<Format> seen;
  for (const FormatSpec& s : formats()) {
    EXPECT_TRUE(names.insert(std::string(s.name)).second) << s.name;
    EXPECT_TRUE(seen.insert(s.format).second) << s.name;
    EXPECT_EQ(format_name(s.format), s.name);
    EXPECT_EQ(parse_format(std::string(s.name)), s.format);
    EXPECT_EQ(&format_spec(s.format), &s);
    EXPECT_FALSE(s.extensions.empty()) << s.name;
    EXPECT_EQ(is_2d_format(s.format), s.two_d);
    // 3D rows read and write motions, 2D rows tracks.
    EXPECT_EQ(s.read != nullptr, !s.two_d) << s.name;
    EXPECT_EQ(s.read_track != nullptr, s.two_d) << s.name;
    EXPECT_TRUE(s.write == nullptr || !s.two_d) << s.name;
    EXPECT_TRUE(s.write_track == nullptr || s.two_d) << s.name;
    // A read-only row says why; a writable one needs no reason.
    EXPECT_EQ(s.writable(), s.read_only_reason.empty()) << s.name;
    EXPECT_EQ(s.sniff != nullptr, s.sniff_scope != SniffScope::kNone) << s.name;
  }
  EXPECT_EQ(seen.size(), 8u);
  EXPECT_THROW(format_spec(Format::kAuto), InvalidArgument);
  EXPECT_EQ(format_list([](const FormatSpec&) { return true; }, ", ", " or "),
            "c3d, bvh, trc, csv, dog-joints, dlc, dlc-h5 or csv2d");
  EXPECT_EQ(format_list([](const FormatSpec& s) { return s.writable(); }, "|", "|"), "c3d|trc|csv|dlc|csv2d");
  EXPECT_EQ(format_list([](const FormatSpec& s) { return s.writable(); }, ", ", ", ", true),
            ".c3d, .trc, .csv");
}

TEST(FormatTable, MessagesListTheFormatsInTableOrder) {
  EXPECT_NE(
      message_of([] {
        parse_format("fbx");
      }).find("unknown format 'fbx'; expected auto, c3d, bvh, trc, csv, dog-joints, dlc, dlc-h5 or csv2d"),
      std::string::npos);
  Motion m(3, {"A"}, 10.0);
  EXPECT_NE(message_of([&] { write_motion(m, "x.xyz"); }).find("the extension must be .c3d, .trc or .csv"),
            std::string::npos);
  const std::string none;
  const auto bytes = std::as_bytes(std::span(none.data(), none.size()));
  EXPECT_NE(message_of([&] {
              read_motion_bytes(bytes, "x.h5");
            }).find("cannot tell the format of x.h5 from its extension: expected .c3d, .bvh, .trc or .csv"),
            std::string::npos);
  EXPECT_NE(message_of([&] {
              output_format_for("x.xyz", Format::kTrc, Format::kAuto);
            }).find("from its extension (.c3d, .trc, .csv); pass --format c3d|trc|csv|dlc|csv2d"),
            std::string::npos);
  EXPECT_NE(message_of([&] {
              output_format_for("x.csv", Format::kDlc, Format::kC3d);
            }).find("choose a 2D format (dlc or csv2d)"),
            std::string::npos);
  EXPECT_NE(message_of([&] {
              output_format_for("x.trc", Format::kTrc, Format::kDlc);
            }).find("choose a 3D format (c3d, trc or csv)"),
            std::string::npos);
  EXPECT_NE(message_of([&] {
              output_format_for("x.txt", Format::kTrc, Format::kAuto);
            }).find("the MANN dog joint text is read only"),
            std::string::npos);
  Read2DOptions o2;
  o2.format = Format::kTrc;
  EXPECT_NE(
      message_of([&] { read_track2d("x.csv", o2); }).find("2D input format must be dlc, dlc-h5 or csv2d"),
      std::string::npos);
}

TEST(FormatTable, OutputFormatFollowsTheInputForSharedExtensions) {
  EXPECT_EQ(output_format_for("o.csv", Format::kC3d, Format::kAuto), Format::kCsv);
  EXPECT_EQ(output_format_for("o.csv", Format::kDlc, Format::kAuto), Format::kDlc);
  EXPECT_EQ(output_format_for("o.csv", Format::kDlcH5, Format::kAuto), Format::kDlc);
  EXPECT_EQ(output_format_for("o.csv", Format::kCsv2d, Format::kAuto), Format::kCsv2d);
  EXPECT_EQ(output_format_for("o.C3D", Format::kBvh, Format::kAuto), Format::kC3d);
}

class FormatDetection : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::temp_dir("formats"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path file(const std::string& name, const std::string& content) {
    const auto p = dir_ / name;
    std::ofstream(p, std::ios::binary) << content;
    return p;
  }
  std::filesystem::path dir_;
};

TEST_F(FormatDetection, ByExtensionThenContent) {
  EXPECT_EQ(detect_format(file("a.dat", "HIERARCHY\nROOT Hips\n")), Format::kBvh);
  EXPECT_EQ(detect_format(file("b.dat", "  PathFileType\t4\t(X/Y/Z)\tb.trc\n")), Format::kTrc);
  EXPECT_EQ(detect_format(file("c.csv", "scorer,me,me\nbodyparts,nose,nose\n")), Format::kDlc);
  EXPECT_EQ(detect_format(file("d.csv", "Frame,Nose_x,Nose_y\n0,1,2\n")), Format::kCsv2d);
  EXPECT_EQ(detect_format(file("e.csv", "Frame,HeadX,HeadY,HeadZ\n0,1,2,3\n")), Format::kCsv);
  EXPECT_EQ(detect_format(file("f.csv", std::string("\x89HDF\r\n\x1a\n", 8) + "rest")), Format::kDlcH5);
  EXPECT_EQ(detect_format(file("g.HDF", "anything")), Format::kDlcH5);
  std::string dog;
  for (int i = 0; i < 81; ++i) dog += (i ? " " : "") + std::to_string(i);
  EXPECT_EQ(detect_format(file("h.txt", dog + "\n")), Format::kDogJoints);
  EXPECT_EQ(detect_format(file("h.joints", dog + "\n")), Format::kDogJoints);
  std::string c3d(512, '\0');
  c3d[0] = 2, c3d[1] = 'P';
  EXPECT_EQ(detect_format(file("i.bin", c3d)), Format::kC3d);
  EXPECT_NE(message_of([&] {
              detect_format(file("j.txt", "1 2 3\n"));
            }).find("a .txt file must hold 81 numbers per line (MANN dog joints); pass --format"),
            std::string::npos);
  EXPECT_THROW(detect_format(file("j.txt", "1 2 3\n")), FormatError);
  EXPECT_NE(message_of([&] { detect_format(file("k.xyz", "hello\n")); })
                .find("from its extension or content; pass --format (c3d, bvh, trc, csv, dog-joints, dlc, "
                      "dlc-h5, csv2d)"),
            std::string::npos);
}

TEST_F(FormatDetection, EveryWriterRoundTripsThroughDetectionAndItsReader) {
  Motion m(4, {"Head", "Withers"}, 50.0);
  for (size_t i = 0; i < m.xyz.size(); ++i) m.xyz[i] = static_cast<float>(i) * 1.5f;
  for (const FormatSpec& s : formats()) {
    if (!s.write) continue;
    const auto p = dir_ / ("m" + std::string(s.extensions.front()));
    s.write(m, p);
    EXPECT_EQ(detect_format(p), s.format) << s.name;
    const Motion back = read_motion(p);
    EXPECT_EQ(back.markers, m.markers) << s.name;
    ASSERT_EQ(back.xyz.size(), m.xyz.size()) << s.name;
    for (size_t i = 0; i < m.xyz.size(); ++i) EXPECT_NEAR(back.xyz[i], m.xyz[i], 1e-3) << s.name << " " << i;
    EXPECT_NEAR(back.fps, 50.0, 1e-9) << s.name;
  }
}

}  // namespace
}  // namespace quadmotion::io
