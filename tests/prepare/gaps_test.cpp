#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "prepare_test_support.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/prepare.hpp"

namespace quadmotion::prepare {
namespace {

using testing::one_marker;

void blank(Motion& m, int marker, int64_t first, int64_t last) {
  for (int64_t f = first; f <= last; ++f)
    for (int a = 0; a < 3; ++a) m.at(f, marker)[a] = kMissing;
}

double max_error(const Motion& filled, const Motion& truth, int marker, int64_t first, int64_t last) {
  double e = 0;
  for (int64_t f = first; f <= last; ++f)
    for (int a = 0; a < 3; ++a)
      e = std::max(e, std::fabs(static_cast<double>(filled.at(f, marker)[a]) - truth.at(f, marker)[a]));
  return e;
}

TEST(FillGaps, CubicPolynomialIsReproduced) {
  // 120 Hz, p(t) in mm; the gap of 10 frames (< 0.1 s) is bridged by the cubic through the two
  // samples on each side, which is exact for a cubic.
  auto p = [](double t) { return 2000.0 * t * t * t - 900.0 * t * t + 300.0 * t + 50.0; };
  Motion truth = one_marker(60, 120.0, p);
  Motion m = truth;
  blank(m, 0, 20, 29);
  auto s = fill_gaps(m);
  EXPECT_LT(max_error(m, truth, 0, 20, 29), 1e-3);
  ASSERT_EQ(s.markers.size(), 1u);
  EXPECT_EQ(s.markers[0].marker, "P");
  EXPECT_EQ(s.markers[0].filled, 1);
  EXPECT_EQ(s.markers[0].left, 0);
  EXPECT_EQ(s.markers[0].frames_left, 0);
  EXPECT_EQ(s.samples_filled, 10);
  EXPECT_DOUBLE_EQ(m.missing_fraction(), 0.0);
}

TEST(FillGaps, SineWithinCubicErrorBound) {
  // A 2 Hz, 100 mm sine at 120 Hz with a 12-frame gap (the longest that 0.1 s allows). The
  // cubic's error bound is A w^4 / 4! * max|(t+1) t (t-13) (t-14)| = 1.19 mm (w in rad/frame);
  // a straight line would be off by up to A (1 - cos(13 w / 2)) = 22 mm.
  const double w = 2.0 * std::numbers::pi * 2.0;
  Motion truth = one_marker(240, 120.0, [&](double t) { return 100.0 * std::sin(w * t + 0.3); });
  for (int64_t start : {40, 70, 100}) {
    Motion m = truth;
    blank(m, 0, start, start + 11);
    auto s = fill_gaps(m);
    EXPECT_EQ(s.samples_filled, 12);
    // Coordinate x carries the sine itself; y = 2 x + 5 doubles the error.
    double ex = 0;
    for (int64_t f = start; f < start + 12; ++f)
      ex = std::max(ex, std::fabs(double(m.at(f, 0)[0]) - truth.at(f, 0)[0]));
    testing::report_measured("2 Hz sine, 12-frame gap at " + std::to_string(start) + ": max error (mm)", ex);
    EXPECT_LT(ex, 1.19) << "gap at " << start;
    EXPECT_GT(ex, 0.01);  // interpolated, not copied
  }
}

TEST(FillGaps, LongAndEdgeGapsStayAndAreReported) {
  Motion truth = one_marker(200, 120.0, [](double t) { return 100.0 * t; });
  Motion m = truth;
  blank(m, 0, 0, 2);      // start: never extrapolated
  blank(m, 0, 50, 62);    // 13 frames > 0.1 s at 120 Hz
  blank(m, 0, 100, 111);  // 12 frames: filled
  blank(m, 0, 198, 199);  // end
  auto s = fill_gaps(m);
  ASSERT_EQ(s.markers.size(), 1u);
  EXPECT_EQ(s.markers[0].filled, 1);
  EXPECT_EQ(s.markers[0].left, 3);
  EXPECT_EQ(s.markers[0].frames_left, 3 + 13 + 2);
  EXPECT_EQ(s.markers[0].longest_left, 13);
  EXPECT_EQ(s.samples_filled, 12);
  for (int64_t f : {0, 2, 50, 62, 198, 199}) EXPECT_FALSE(m.present(f, 0)) << f;
  EXPECT_LT(max_error(m, truth, 0, 100, 111), 1e-3);  // a line is a cubic too
  // A longer limit fills the 13-frame gap, never the edges.
  Motion m2 = truth;
  blank(m2, 0, 0, 2);
  blank(m2, 0, 50, 62);
  GapFillOptions o;
  o.max_gap_seconds = 0.2;
  auto s2 = fill_gaps(m2, o);
  EXPECT_EQ(s2.markers[0].filled, 1);
  EXPECT_EQ(s2.markers[0].left, 1);
  EXPECT_EQ(s2.markers[0].longest_left, 3);
}

TEST(FillGaps, LinearWhenOnlyOneSampleOnASide) {
  Motion truth = one_marker(40, 60.0, [](double t) { return 1000.0 * t * t; });
  Motion m = truth;
  blank(m, 0, 10, 10);  // right neighbour 11 is alone (12-13 missing)
  blank(m, 0, 12, 13);
  auto s = fill_gaps(m);
  EXPECT_EQ(s.markers[0].filled, 2);
  for (int a = 0; a < 3; ++a) {
    EXPECT_FLOAT_EQ(m.at(10, 0)[a], 0.5f * (truth.at(9, 0)[a] + truth.at(11, 0)[a]));
    EXPECT_NEAR(m.at(12, 0)[a], truth.at(11, 0)[a] + (truth.at(14, 0)[a] - truth.at(11, 0)[a]) / 3.0, 1e-4);
  }
}

TEST(FillGaps, PartialNanSampleIsMissingAndMarkersWithoutGapsAreNotListed) {
  Motion m(20, {"A", "B"}, 100.0);
  for (int64_t f = 0; f < 20; ++f)
    for (int k = 0; k < 2; ++k)
      for (int a = 0; a < 3; ++a) m.at(f, k)[a] = static_cast<float>(f * (k + 1) + a);
  m.at(7, 1)[1] = kMissing;  // only y missing
  auto s = fill_gaps(m);
  ASSERT_EQ(s.markers.size(), 1u);
  EXPECT_EQ(s.markers[0].marker, "B");
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(m.at(7, 1)[a], 14.0f + a, 1e-4);
}

TEST(FillGaps, OptionsAreValidated) {
  std::string err;
  GapFillOptions o;
  EXPECT_TRUE(o.IsValid(&err));
  o.max_gap_seconds = -1;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("max_gap_seconds"), std::string::npos);
  Motion m = one_marker(10, 60.0, [](double t) { return t; });
  EXPECT_THROW(fill_gaps(m, o), InvalidArgument);
  o.max_gap_seconds = 0;  // nothing is filled
  blank(m, 0, 4, 4);
  EXPECT_EQ(fill_gaps(m, o).markers[0].left, 1);
}

TEST(FillGaps, RealHoofSwingGap) {
  // A 0.1 s gap cut into the fastest hoof movement of a 120 Hz trot trial: the filled samples
  // stay within a few millimetres of the recorded ones.
  QM_SHARED_OR_SKIP(path, testing::vhdc_rel("Horse1_M2_trot1"));
  Motion truth = testing::read_vhdc(path);
  const int hfl = truth.marker_index("HFL");
  ASSERT_GE(hfl, 0);
  // The frame of the highest HFL speed, away from the ends.
  int64_t fastest = 0;
  double best = 0;
  for (int64_t f = 20; f + 20 < truth.num_frames; ++f) {
    double d = 0;
    for (int a = 0; a < 3; ++a) d += std::pow(double(truth.at(f, hfl)[a]) - truth.at(f - 1, hfl)[a], 2);
    if (d > best) best = d, fastest = f;
  }
  Motion m = truth;
  blank(m, hfl, fastest - 6, fastest + 5);
  auto s = fill_gaps(m);
  EXPECT_EQ(s.samples_filled, 12);
  const double err = max_error(m, truth, hfl, fastest - 6, fastest + 5);
  testing::report_measured("HFL swing gap (12 frames, M2_trot1): max error (mm)", err);
  testing::report_measured("HFL peak speed (mm/s)", std::sqrt(best) * 120);
  EXPECT_LT(err, 25.0) << "measured " << err << " mm at a hoof speed of " << std::sqrt(best) * 120 << " mm/s";
}

}  // namespace
}  // namespace quadmotion::prepare
