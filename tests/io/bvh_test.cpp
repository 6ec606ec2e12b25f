// BVH reader: the MANN dog BVH against its joint-position text, the CMU files, channel
// orders and axis conventions on hand-made skeletons, and malformed input.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "quadmotion/error.hpp"
#include "quadmotion/io.hpp"
#include "test_support.hpp"

namespace quadmotion::io {
namespace {

struct YawFit {
  double yaw_deg = 0;       // rotation about +Z applied to the BVH positions
  double tx = 0, ty = 0;    // horizontal translation (only in the fit with translation)
  double max_error_mm = 0;  // largest joint distance after the fit
};

// Best rotation about the vertical axis (through the origin, or with a horizontal
// translation) mapping `a` frames [shift, ...) onto `b` frames [0, ...).
YawFit fit_yaw(const Motion& a, const Motion& b, int64_t shift, bool with_translation) {
  double ca[2] = {0, 0}, cb[2] = {0, 0};
  int64_t n = 0;
  const int64_t frames = std::min(a.num_frames - std::max<int64_t>(shift, 0), b.num_frames);
  for (int64_t f = 0; f < frames; ++f)
    for (int m = 0; m < a.num_markers(); ++m) {
      const float *p = a.at(f + shift, m), *q = b.at(f, m);
      ca[0] += p[0], ca[1] += p[1], cb[0] += q[0], cb[1] += q[1], ++n;
    }
  if (!with_translation)
    ca[0] = ca[1] = cb[0] = cb[1] = 0;
  else
    ca[0] /= n, ca[1] /= n, cb[0] /= n, cb[1] /= n;
  double sxx = 0, sxy = 0;
  for (int64_t f = 0; f < frames; ++f)
    for (int m = 0; m < a.num_markers(); ++m) {
      const float *p = a.at(f + shift, m), *q = b.at(f, m);
      const double px = p[0] - ca[0], py = p[1] - ca[1], qx = q[0] - cb[0], qy = q[1] - cb[1];
      sxx += px * qx + py * qy;
      sxy += px * qy - py * qx;
    }
  YawFit r;
  const double th = std::atan2(sxy, sxx), c = std::cos(th), s = std::sin(th);
  r.yaw_deg = th * 180.0 / M_PI;
  r.tx = cb[0] - (c * ca[0] - s * ca[1]);
  r.ty = cb[1] - (s * ca[0] + c * ca[1]);
  for (int64_t f = 0; f < frames; ++f)
    for (int m = 0; m < a.num_markers(); ++m) {
      const float *p = a.at(f + shift, m), *q = b.at(f, m);
      const double x = c * p[0] - s * p[1] + r.tx, y = s * p[0] + c * p[1] + r.ty;
      r.max_error_mm = std::max(r.max_error_mm, std::hypot(x - q[0], y - q[1], p[2] - q[2]));
    }
  return r;
}

bool has_warning(const Warnings& w, const std::string& part) {
  for (const auto& s : w)
    if (s.find(part) != std::string::npos) return true;
  return false;
}

// D1_007_KAN01_001.bvh is the recording behind dog_walk00. Measured: the two hold the same
// 593 frames (no offset, no subset); one rotation of 103.2468 degrees about the vertical
// axis through the origin maps the BVH onto the text (max 0.0115 mm, the text's 5-decimal
// rounding); a fit that also allows a horizontal translation finds none (< 0.01 mm).
// Shifting the frames by one gives errors of about 80 mm, so the correspondence is exact.
TEST(Bvh, DogWalkReproducesJointText) {
  QM_SHARED_OR_SKIP(bvh_path, "dog-mann/bvh/D1_007_KAN01_001.bvh");
  QM_SHARED_OR_SKIP(txt_path, "dog-mann/joints/dog_walk00_joint_pos.txt");
  Warnings w;
  const Motion bvh = read_bvh(bvh_path, {}, &w);
  const Motion txt = read_dog_joints(txt_path);
  EXPECT_TRUE(has_warning(w, "assuming metres")) << (w.empty() ? "" : w[0]);
  ASSERT_EQ(bvh.num_frames, 593);
  ASSERT_EQ(txt.num_frames, 593);
  ASSERT_EQ(bvh.markers, txt.markers);
  EXPECT_DOUBLE_EQ(bvh.fps, 60.0);
  EXPECT_EQ(bvh.meta.name, "D1_007_KAN01_001");

  const YawFit fit = fit_yaw(bvh, txt, 0, false);
  EXPECT_LT(fit.max_error_mm, 0.1);
  EXPECT_NEAR(fit.yaw_deg, 103.2468, 0.001);
  const YawFit with_t = fit_yaw(bvh, txt, 0, true);
  EXPECT_LT(std::hypot(with_t.tx, with_t.ty), 0.01);
  EXPECT_LT(with_t.max_error_mm, 0.1);
  EXPECT_GT(fit_yaw(bvh, txt, 1, false).max_error_mm, 50.0);
  // The root starts on the vertical axis, at 82.17 mm height (Y up in the file -> Z here).
  EXPECT_NEAR(bvh.at(0, 0)[2], 82.1667, 1e-3);
  EXPECT_NEAR(bvh.at(0, 0)[0], 0.0, 1e-6);
}

TEST(Bvh, DogRunReproducesJointText) {
  QM_SHARED_OR_SKIP(bvh_path, "dog-mann/bvh/D1_010_KAN01_002.bvh");
  QM_SHARED_OR_SKIP(txt_path, "dog-mann/joints/dog_run01_joint_pos.txt");
  const Motion bvh = read_bvh(bvh_path);
  const Motion txt = read_dog_joints(txt_path);
  ASSERT_EQ(bvh.num_frames, 155);
  ASSERT_EQ(txt.num_frames, 155);
  EXPECT_LT(fit_yaw(bvh, txt, 0, false).max_error_mm, 0.1);
}

TEST(Bvh, DogHopReads) {
  QM_SHARED_OR_SKIP(path, "dog-mann/bvh/D1_047z_KAN01_003.bvh");
  const Motion m = read_bvh(path);
  EXPECT_EQ(m.num_frames, 4686);
  EXPECT_EQ(m.num_markers(), 27);
  EXPECT_DOUBLE_EQ(m.fps, 60.0);
  EXPECT_EQ(m.missing_fraction(), 0.0);
}

// CMU subject 131: 31 joints plus 7 end sites, 120 fps, CMU units (56.444 mm).
TEST(Bvh, CmuFilesRead) {
  const std::pair<const char*, int64_t> files[] = {{"131_01", 994}, {"131_02", 1247}, {"131_03", 1102}};
  for (const auto& [name, frames] : files) {
    QM_SHARED_OR_SKIP(path, (std::string("human-cmu-bvh/") + name + ".bvh"));
    Warnings w;
    const Motion m = read_bvh(path, {}, &w);
    EXPECT_EQ(m.num_frames, frames) << name;
    EXPECT_EQ(m.num_markers(), 38) << name;
    EXPECT_DOUBLE_EQ(m.fps, 120.0) << name;
    EXPECT_TRUE(has_warning(w, "assuming CMU units")) << name;
    EXPECT_EQ(m.markers[6], "LeftToeSite");
    // A standing human: the head joint about 1.25-1.45 m above the toe joint in frame 0
    // (metres would give 23 mm, centimetres 126 mm).
    const float head = m.at(0, m.marker_index("Head"))[2], toe = m.at(0, m.marker_index("LeftToe"))[2];
    EXPECT_GT(head - toe, 1200.0f) << name;
    EXPECT_LT(head - toe, 1900.0f) << name;

    // An explicit unit gives the same numbers and no unit warning.
    ReadOptions o;
    o.unit_mm = 56.444;
    Warnings w2;
    const Motion same = read_bvh(path, o, &w2);
    EXPECT_FALSE(has_warning(w2, "unit"));
    EXPECT_EQ(same.xyz, m.xyz);
  }
}

// Root with offset and one child; channel order and position channels on a non-root joint.
std::string two_joint_bvh(const std::string& root_channels, const std::string& child_channels,
                          const std::string& frame) {
  return "HIERARCHY\nROOT Root\n{\n  OFFSET 0 0 0\n  CHANNELS " + root_channels +
         "\n  JOINT Child\n  {\n    OFFSET 1 0 0\n    CHANNELS " + child_channels +
         "\n    End Site\n    {\n      OFFSET 0 2 0\n    }\n  }\n}\nMOTION\nFrames: 1\nFrame Time: 0.01\n" +
         frame + "\n";
}

void expect_point(const Motion& m, const char* name, double x, double y, double z) {
  const int i = m.marker_index(name);
  ASSERT_GE(i, 0) << name;
  EXPECT_NEAR(m.at(0, i)[0], x, 1e-3) << name;
  EXPECT_NEAR(m.at(0, i)[1], y, 1e-3) << name;
  EXPECT_NEAR(m.at(0, i)[2], z, 1e-3) << name;
}

TEST(Bvh, ChannelOrderIsRespected) {
  ReadOptions o;
  o.unit_mm = 1.0;
  o.up = UpAxis::kZ;  // keep the file's axes to check the kinematics alone
  // R = Rx(90) * Rz(90): the child's offset (1,0,0) -> Rz -> (0,1,0) -> Rx -> (0,0,1).
  Motion a = read_bvh_text(
      two_joint_bvh("5 Xposition Yposition Zposition Xrotation Zrotation", "0", "10 20 30 90 90"), "a.bvh",
      o);
  EXPECT_EQ(a.markers, (std::vector<std::string>{"Root", "Child", "ChildSite"}));
  expect_point(a, "Root", 10, 20, 30);
  expect_point(a, "Child", 10, 20, 31);
  // The end site (0,2,0) in the child's frame, which has the root's rotation: Rx Rz (0,2,0)
  // = Rx (-2,0,0) = (-2,0,0).
  expect_point(a, "ChildSite", 8, 20, 31);
  // R = Rz(90) * Rx(90): (1,0,0) -> Rx -> (1,0,0) -> Rz -> (0,1,0).
  Motion b = read_bvh_text(
      two_joint_bvh("5 Xposition Yposition Zposition Zrotation Xrotation", "0", "10 20 30 90 90"), "b.bvh",
      o);
  expect_point(b, "Child", 10, 21, 30);
  // Position channels on the child add to its offset, rotations follow in listed order.
  Motion c = read_bvh_text(two_joint_bvh("3 Xposition Yposition Zposition",
                                         "4 Yrotation Xposition Yposition Zposition", "0 0 0 90 1 2 3"),
                           "c.bvh", o);
  expect_point(c, "Child", 2, 2, 3);
  // Ry(90) maps the site offset (0,2,0) to itself.
  expect_point(c, "ChildSite", 2, 4, 3);
}

// Y up -> Z up is the proper rotation (x, y, z) -> (x, -z, y): right-handed axes stay right-handed.
TEST(Bvh, YUpBecomesZUpAsAProperRotation) {
  const std::string text =
      "HIERARCHY\nROOT R\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n"
      "JOINT A\n{\nOFFSET 1 0 0\nCHANNELS 0\n}\nJOINT B\n{\nOFFSET 0 1 0\nCHANNELS 0\n}\n"
      "JOINT C\n{\nOFFSET 0 0 1\nCHANNELS 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.5\n0 0 0\n";
  ReadOptions o;
  o.unit_mm = 10.0;  // centimetres
  Warnings w;
  const Motion m = read_bvh_text(text, "axes.bvh", o, &w);
  EXPECT_TRUE(w.empty());
  EXPECT_DOUBLE_EQ(m.fps, 2.0);
  expect_point(m, "A", 10, 0, 0);
  expect_point(m, "B", 0, 0, 10);   // file up (Y) is Z
  expect_point(m, "C", 0, -10, 0);  // file +Z (towards the viewer) is -Y
  const float *a = m.at(0, 1), *b = m.at(0, 2), *c = m.at(0, 3);
  // (a x b) . c > 0 for a right-handed triple.
  const double cross[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  EXPECT_GT(cross[0] * c[0] + cross[1] * c[1] + cross[2] * c[2], 0.0);
}

// A FormatError whose message names `line`.
void expect_error_at(const std::string& text, const std::string& place, const std::string& what = "") {
  try {
    read_bvh_text(text, "bad.bvh");
    ADD_FAILURE() << "no error for:\n" << text;
  } catch (const FormatError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("bad.bvh: " + place + ":"), std::string::npos) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}

const std::string kGood =
    two_joint_bvh("3 Xposition Yposition Zposition", "3 Zrotation Xrotation Yrotation", "1 2 3 4 5 6");

TEST(Bvh, GoodTextReads) {
  const Motion m = read_bvh_text(kGood, "good.bvh");
  EXPECT_EQ(m.num_frames, 1);
  EXPECT_EQ(m.meta.name, "good.bvh");
}

TEST(Bvh, MalformedInputNamesTheLine) {
  // Line numbers of two_joint_bvh: 1 HIERARCHY, 2 ROOT, 3 {, 4 OFFSET, 5 CHANNELS, 6 JOINT,
  // 7 {, 8 OFFSET, 9 CHANNELS, 10 End Site, 11 {, 12 OFFSET, 13 }, 14 }, 15 }, 16 MOTION,
  // 17 Frames, 18 Frame Time, 19 values.
  std::string missing_brace = kGood;
  const std::string closing = "    }\n  }\n}\n";
  missing_brace.replace(missing_brace.find(closing), closing.size(), "    }\n}\n");
  expect_error_at(missing_brace, "line 15", "expected OFFSET, CHANNELS, JOINT, End Site or '}'");
  expect_error_at(two_joint_bvh("7 Xposition Yposition Zposition", "0", "1 2 3"), "line 5", "channel count");
  // Two channel names where three are announced: the third is "JOINT".
  expect_error_at(two_joint_bvh("3 Xposition Yposition", "0", "1 2 3"), "line 6", "expected channel 3");
  expect_error_at(
      two_joint_bvh("3 Xposition Yposition Zposition", "3 Zrotation Xrotation Yrotation", "1 2 3 4 5"),
      "line 19", "expected 6 channel values, found 5");
  std::string too_many_frames = kGood;
  too_many_frames.replace(too_many_frames.find("Frames: 1"), 9, "Frames: 5");
  expect_error_at(too_many_frames, "line 19", "promises 5 frames, the file holds 1");
  expect_error_at(two_joint_bvh("3 Xposition Yposition Zposition", "0", "1 x 3"), "line 19", "found 'x'");
  expect_error_at("HIERARCHY\nROOT A\n{\nOFFSET 0 0\n}\n", "line 5", "expected an OFFSET value");
  expect_error_at("HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 0\n", "line 6", "end of file");
  expect_error_at("MOTION\n", "line 1", "expected 'HIERARCHY'");
  expect_error_at("", "line 1", "expected 'HIERARCHY'");
  std::string zero_time = kGood;
  zero_time.replace(zero_time.find("Frame Time: 0.01"), 16, "Frame Time: 0");
  expect_error_at(zero_time, "line 18", "frame time must be positive");
}

TEST(Bvh, CutShortLastFrameIsAnError) {
  // BVH frame lines are all required: a short last line is an error, not a warning.
  std::string text = kGood;
  text.replace(text.find("Frames: 1"), 9, "Frames: 2");
  text += "1 2 3 4";
  expect_error_at(text, "line 20", "expected 6 channel values, found 4");
}

TEST(Bvh, ExtraFrameLinesWarn) {
  Warnings w;
  const Motion m = read_bvh_text(kGood + "1 2 3 4 5 6\n", "extra.bvh", {}, &w);
  EXPECT_EQ(m.num_frames, 1);
  EXPECT_TRUE(has_warning(w, "ignored 1 lines"));
}

}  // namespace
}  // namespace quadmotion::io
