#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>

#include "prepare/prepare_internal.hpp"
#include "prepare_test_support.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/prepare.hpp"

namespace quadmotion::prepare {
namespace {

using testing::one_marker;
constexpr double kPi = std::numbers::pi;

Motion resample_to(const Motion& m, double fps) {
  ResampleOptions o;
  o.target_fps = fps;
  return resample(m, o);
}

// Least-squares amplitude and phase of a sinusoid of frequency f (Hz) in x[j] at t = j / fps,
// over frames [first, last] (after removing the mean).
std::pair<double, double> fit_sine(const std::vector<double>& x, double fps, double f, size_t first,
                                   size_t last) {
  double mean = 0;
  for (size_t j = first; j <= last; ++j) mean += x[j];
  mean /= double(last - first + 1);
  std::complex<double> acc = 0;
  double norm = 0;
  for (size_t j = first; j <= last; ++j) {
    const double t = double(j) / fps;
    acc += (x[j] - mean) * std::exp(std::complex<double>(0, -2 * kPi * f * t));
    norm += 1;
  }
  return {2.0 * std::abs(acc) / norm, std::arg(acc)};
}

std::vector<double> axis(const Motion& m, int marker, int a) {
  std::vector<double> v(static_cast<size_t>(m.num_frames));
  for (int64_t f = 0; f < m.num_frames; ++f) v[static_cast<size_t>(f)] = m.at(f, marker)[a];
  return v;
}

TEST(Resample, FrameCountRule) {
  EXPECT_EQ(resampled_frame_count(1200, 120, 30), 300);
  EXPECT_EQ(resampled_frame_count(1200, 120, 25), 250);
  EXPECT_EQ(resampled_frame_count(600, 60, 30), 300);
  EXPECT_EQ(resampled_frame_count(600, 60, 120), 1199);
  EXPECT_EQ(resampled_frame_count(1, 120, 30), 1);
  EXPECT_EQ(resampled_frame_count(0, 120, 30), 0);
  EXPECT_EQ(resampled_frame_count(1201, 120, 30), 301);
  Motion m = one_marker(1200, 120.0, [](double t) { return t; });
  EXPECT_EQ(resample_to(m, 25).num_frames, 250);
}

TEST(Resample, KernelHasUnitDcGainAndStopband) {
  // 120 -> 30 Hz: cut-off 13.5 Hz, stopband from 15 Hz.
  auto h = detail::lowpass_kernel(0.9 * 15.0 / 120.0, 0.2 * 15.0 / 120.0);
  EXPECT_EQ(h.size() % 2, 1u);
  auto gain = [&](double hz) {
    std::complex<double> g = 0;
    for (size_t k = 0; k < h.size(); ++k)
      g += h[k] * std::exp(std::complex<double>(0, -2 * kPi * hz / 120 * k));
    return std::abs(g);
  };
  EXPECT_NEAR(gain(0), 1.0, 1e-12);
  EXPECT_NEAR(gain(5), 1.0, 1e-4);
  EXPECT_NEAR(gain(11.5), 1.0, 2e-3);  // pass band up to 0.8 x the new Nyquist
  EXPECT_LT(gain(15), 0.002);          // stopband from the new Nyquist on (> 54 dB)
  EXPECT_LT(gain(20), 0.0005);
}

struct SineCase {
  double fps, target, hz;
  double max_err_interior_mm, max_err_edge_mm;  // asserted bounds (amplitude 100 mm)
};

class PassbandSine : public ::testing::TestWithParam<SineCase> {};

TEST_P(PassbandSine, KeepsAmplitudeAndPhase) {
  const auto c = GetParam();
  const double amp = 100.0, phase = 0.7;
  auto sine = [&](double t) { return 500.0 + amp * std::sin(2 * kPi * c.hz * t + phase); };
  Motion in = one_marker(static_cast<int64_t>(10 * c.fps), c.fps, sine);
  Motion out = resample_to(in, c.target);
  ASSERT_EQ(out.num_frames, resampled_frame_count(in.num_frames, c.fps, c.target));
  EXPECT_DOUBLE_EQ(out.fps, c.target);
  // Time base: output frame j is the analytic sine at t = j / target.
  const auto x = axis(out, 0, 0);
  const size_t edge = static_cast<size_t>(std::ceil(c.target * 0.5));  // half a second
  double interior = 0, edges = 0;
  for (size_t j = 0; j < x.size(); ++j) {
    const double e = std::fabs(x[j] - sine(double(j) / c.target));
    double& worst = (j < edge || j + edge >= x.size()) ? edges : interior;
    worst = std::max(worst, e);
  }
  const std::string tag = std::to_string(int(c.fps)) + "->" + std::to_string(int(c.target)) + " Hz, sine " +
                          std::to_string(c.hz).substr(0, 4) + " Hz: ";
  testing::report_measured(tag + "max error interior (mm)", interior);
  testing::report_measured(tag + "max error first/last 0.5 s (mm)", edges);
  EXPECT_LT(interior, c.max_err_interior_mm) << tag;
  EXPECT_LT(edges, c.max_err_edge_mm) << tag;
  auto [a, ph] = fit_sine(x, c.target, c.hz, edge, x.size() - 1 - edge);
  testing::report_measured(tag + "amplitude ratio - 1", a / amp - 1.0);
  EXPECT_NEAR(a, amp, 0.01 * amp);
  // y = 2 x + 5 and z = -x go through the same filter.
  EXPECT_NEAR(out.at(out.num_frames / 2, 0)[1], 2.0 * x[x.size() / 2] + 5.0, 1e-2);
  EXPECT_NEAR(out.at(out.num_frames / 2, 0)[2], -x[x.size() / 2], 1e-2);
}

// Bounds measured on this implementation and rounded up (see docs/prepare.md).
INSTANTIATE_TEST_SUITE_P(
    Rates, PassbandSine,
    ::testing::Values(SineCase{120, 30, 1.5, 0.005, 0.1}, SineCase{120, 25, 2.0, 0.01, 0.25},
                      SineCase{60, 30, 2.0, 0.005, 0.3}, SineCase{120, 30, 8.0, 0.1, 2.8},
                      SineCase{100, 60, 3.0, 0.012, 0.2}, SineCase{30, 120, 1.0, 0.02, 0.3},
                      SineCase{60, 120, 2.0, 0.006, 0.25}));

TEST(Resample, AboveTheNewNyquistIsAttenuated) {
  // 20 Hz at 120 Hz would alias to 10 Hz at 30 Hz; 13 Hz at 60 Hz would alias to 12 Hz at 25 Hz.
  for (auto [fps, target, hz] : {std::tuple{120.0, 30.0, 20.0}, std::tuple{120.0, 30.0, 16.0},
                                 std::tuple{60.0, 25.0, 13.0}, std::tuple{120.0, 25.0, 30.0}}) {
    Motion in = one_marker(static_cast<int64_t>(10 * fps), fps,
                           [f = hz](double t) { return 100.0 * std::sin(2 * kPi * f * t); });
    Motion out = resample_to(in, target);
    const auto x = axis(out, 0, 0);
    double peak = 0, peak_interior = 0;
    const size_t edge = static_cast<size_t>(target);  // one second
    for (size_t j = 0; j < x.size(); ++j) {
      peak = std::max(peak, std::fabs(x[j]));
      if (j >= edge && j + edge < x.size()) peak_interior = std::max(peak_interior, std::fabs(x[j]));
    }
    const std::string tag = std::to_string(int(fps)) + "->" + std::to_string(int(target)) + " Hz, sine " +
                            std::to_string(int(hz)) + " Hz (100 mm): ";
    testing::report_measured(tag + "peak output more than 1 s from the ends (mm)", peak_interior);
    testing::report_measured(tag + "peak output anywhere (mm)", peak);
    // Inside, the stopband holds (> 66 dB). Within one filter half-length of the ends the
    // odd reflection pins the output to the end sample, so the attenuation fades there, but
    // the output never exceeds the input (no ringing blow-up).
    EXPECT_LT(peak_interior, 0.05) << tag;
    EXPECT_LT(peak, 35.0) << tag;
  }
}

TEST(Resample, TrendsAndConstantsSurviveTheEdges) {
  // Odd reflection continues a straight line exactly, so a marker moving at constant speed
  // (overground walking) has no edge error at all.
  Motion in = one_marker(1200, 120.0, [](double t) { return -3000.0 + 1500.0 * t; });
  Motion out = resample_to(in, 25);
  double e = 0;
  for (int64_t j = 0; j < out.num_frames; ++j)
    e = std::max(e, std::fabs(out.at(j, 0)[0] - (-3000.0 + 1500.0 * j / 25.0)));
  EXPECT_LT(e, 0.01);
  Motion still = one_marker(300, 60.0, [](double) { return 1234.5; });
  Motion s = resample_to(still, 30);
  for (int64_t j = 0; j < s.num_frames; ++j) EXPECT_NEAR(s.at(j, 0)[0], 1234.5f, 1e-3);
}

TEST(Resample, MetadataAndMarkersKept) {
  Motion in(100, {"A", "B"}, 120.0);
  for (auto& v : in.xyz) v = 1.0f;
  in.meta.name = "trial";
  in.meta.subject = "Horse1";
  in.meta.session = "M2";
  in.meta.label = "walk";
  in.meta.take = "1";
  in.meta.source = "/x.csv";
  Motion out = resample_to(in, 30);
  EXPECT_EQ(out.markers, in.markers);
  EXPECT_EQ(out.meta.subject, "Horse1");
  EXPECT_EQ(out.meta.label, "walk");
  EXPECT_EQ(out.meta.source, "/x.csv");
  EXPECT_EQ(out.meta.name, "trial");
  EXPECT_EQ(out.num_frames, 25);
  EXPECT_NO_THROW(out.validate());
}

TEST(Resample, GapsStayGapsAndDoNotSpread) {
  auto sine = [](double t) { return 100.0 * std::sin(2 * kPi * 1.0 * t); };
  Motion full = one_marker(1200, 120.0, sine);
  Motion in = full;
  for (int64_t f = 600; f < 640; ++f)
    for (int a = 0; a < 3; ++a) in.at(f, 0)[a] = kMissing;
  Motion out = resample_to(in, 30), ref = resample_to(full, 30);
  // Output frame j is input time 4 j: frames 150..159 fall into the gap.
  for (int64_t j = 0; j < out.num_frames; ++j) EXPECT_EQ(out.present(j, 0), j < 150 || j > 159) << j;
  // Next to the gap the run ends are reflected like trial ends: small error, no NaN spread.
  double near = 0, far = 0;
  for (int64_t j = 0; j < out.num_frames; ++j) {
    if (!out.present(j, 0)) continue;
    const double e = std::fabs(out.at(j, 0)[0] - ref.at(j, 0)[0]);
    double& worst = std::abs(j - 155) < 40 ? near : far;
    worst = std::max(worst, e);
  }
  EXPECT_LT(far, 1e-3);
  EXPECT_LT(near, 0.05);
  // A marker that is missing throughout stays missing; a single sample stays one sample.
  Motion empty(40, {"Q"}, 120.0);
  Motion e = resample_to(empty, 30);
  EXPECT_EQ(e.missing_fraction(), 1.0);
  Motion single(40, {"Q"}, 120.0);
  for (int a = 0; a < 3; ++a) single.at(8, 0)[a] = 7.0f;
  Motion s = resample_to(single, 30);
  EXPECT_TRUE(s.present(2, 0));
  EXPECT_FLOAT_EQ(s.at(2, 0)[0], 7.0f);
  EXPECT_NEAR(s.missing_fraction(), 9.0 / 10.0, 1e-12);
}

TEST(Resample, InvalidInputThrows) {
  Motion m = one_marker(10, 60.0, [](double t) { return t; });
  EXPECT_THROW(resample_to(m, 0), InvalidArgument);
  EXPECT_THROW(resample_to(m, -5), InvalidArgument);
  EXPECT_THROW(resample_to(m, std::nan("")), InvalidArgument);
  m.fps = 0;
  EXPECT_THROW(resample_to(m, 30), InvalidArgument);
  std::string err;
  ResampleOptions o;
  EXPECT_TRUE(o.IsValid(&err));
  o.target_fps = -1;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("target_fps"), std::string::npos);
}

// Largest absolute difference over all markers and axes between `out` frame j and `in`
// frame j * step, plus the same over the interior (one second from each end).
std::pair<double, double> decimation_error(const Motion& in, const Motion& out, int step) {
  double all = 0, interior = 0;
  const int64_t edge = static_cast<int64_t>(out.fps);
  for (int64_t j = 0; j < out.num_frames; ++j)
    for (int m = 0; m < in.num_markers(); ++m)
      for (int a = 0; a < 3; ++a) {
        const double e = std::fabs(double(out.at(j, m)[a]) - in.at(j * step, m)[a]);
        all = std::max(all, e);
        if (j >= edge && j + edge < out.num_frames) interior = std::max(interior, e);
      }
  return {all, interior};
}

TEST(RealData, Vhdc120To30MatchesDecimation) {
  // The VHDC markers are smooth: low-passing at 13.5 Hz and taking every 4th frame differs
  // from plain decimation by the high-frequency content only (hoof impacts).
  for (const auto& trial : {"Horse1_M2_walk1", "Horse1_M2_trot1"}) {
    QM_SHARED_OR_SKIP(path, testing::vhdc_rel(trial));
    Motion in = testing::read_vhdc(path);
    ASSERT_NEAR(in.fps, 120.0, 0.05);
    in.fps = 120.0;
    Motion out = resample_to(in, 30);
    EXPECT_EQ(out.num_frames, 300);
    auto [all, interior] = decimation_error(in, out, 4);
    testing::report_measured(std::string(trial) + " 120->30 vs decimation, interior (mm)", interior);
    testing::report_measured(std::string(trial) + " 120->30 vs decimation, all frames (mm)", all);
    EXPECT_LT(interior, 3.5) << trial;  // measured 2.85 (walk1), 2.84 (trot1)
    EXPECT_LT(all, 4.0) << trial;
  }
}

TEST(RealData, Vhdc60To30MatchesDecimation) {
  QM_SHARED_OR_SKIP(path, testing::vhdc_rel("Horse1_M1_trot1"));
  Motion in = testing::read_vhdc(path);
  ASSERT_NEAR(in.fps, 60.0, 0.05);
  in.fps = 60.0;
  Motion out = resample_to(in, 30);
  EXPECT_EQ(out.num_frames, 300);
  auto [all, interior] = decimation_error(in, out, 2);
  testing::report_measured("Horse1_M1_trot1 60->30 vs decimation, interior (mm)", interior);
  testing::report_measured("Horse1_M1_trot1 60->30 vs decimation, all frames (mm)", all);
  EXPECT_LT(interior, 4.0);  // measured 3.38
  EXPECT_LT(all, 5.0);       // measured 4.15
}

// Amplitude of the strongest component between 0.5 and 3 Hz (the stride band) of a signal.
std::pair<double, double> stride_peak(const std::vector<double>& x, double fps) {
  double best_a = 0, best_f = 0;
  for (double f = 0.5; f <= 3.0; f += 0.01) {
    auto [a, ph] = fit_sine(x, fps, f, 0, x.size() - 1);
    if (a > best_a) best_a = a, best_f = f;
  }
  return {best_a, best_f};
}

TEST(RealData, Vhdc120To25And60To30KeepStrideSignals) {
  for (auto [trial, target] : {std::pair{"Horse1_M2_trot2", 25.0}, std::pair{"Horse1_M2_walk3", 25.0},
                               std::pair{"Horse1_M1_walk1", 30.0}, std::pair{"Horse1_M1_trot3", 25.0}}) {
    QM_SHARED_OR_SKIP(path, testing::vhdc_rel(trial));
    Motion in = testing::read_vhdc(path);
    in.fps = std::round(in.fps);
    Motion out = resample_to(in, target);
    for (const std::string name : {"HFL", "HHR", "Head", "Withers"}) {
      const int m = in.marker_index(name);
      for (int a : {0, 2}) {  // fore-aft and vertical
        auto [ai, fi] = stride_peak(axis(in, m, a), in.fps);
        auto [ao, fo] = stride_peak(axis(out, m, a), out.fps);
        testing::report_measured(std::string(trial) + " -> " + std::to_string(int(target)) + " Hz " + name +
                                     " axis " + std::to_string(a) + " stride amplitude ratio - 1",
                                 ao / ai - 1.0);
        EXPECT_NEAR(fo, fi, 0.011) << trial << " " << name << " axis " << a;
        EXPECT_NEAR(ao, ai, 0.01 * ai + 0.05) << trial << " " << name << " axis " << a;
      }
    }
    // The vertical range of the hooves (lift height) is kept within a few millimetres.
    for (const std::string name : {"HFL", "HHL"}) {
      const int m = in.marker_index(name);
      auto zi = axis(in, m, 2), zo = axis(out, m, 2);
      const double ri = *std::max_element(zi.begin(), zi.end()) - *std::min_element(zi.begin(), zi.end());
      const double ro = *std::max_element(zo.begin(), zo.end()) - *std::min_element(zo.begin(), zo.end());
      testing::report_measured(std::string(trial) + " " + name + " vertical range ratio - 1", ro / ri - 1.0);
      EXPECT_NEAR(ro, ri, 0.05 * ri) << trial << " " << name;
    }
  }
}

}  // namespace
}  // namespace quadmotion::prepare
