// The online reconstructor: the closed-form solve against an independent optimiser, exact
// reconstruction of a trial that is in the index, missing points, degenerate neighbour sets
// and option checks.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "quadmotion/error.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/synth.hpp"
#include "reconstruction/small_motions.hpp"

namespace quadmotion::reconstruction {
namespace {

using test::small_motions;

const std::vector<Motion>& motions() {
  static const std::vector<Motion> m = small_motions();
  return m;
}

const MultiViewIndex& small_index() {
  static const MultiViewIndex mv = [] {
    MultiViewOptions o;
    o.grid = ViewGrid::parse("0:10:350", "0:10:30");
    return MultiViewIndex::build(motions(), builtin_markerset("horse14"), o);
  }();
  return mv;
}

Input2D input_at(int trial, double az, double el, double drop = 0) {
  SyntheticInputOptions so;
  so.view = View{az, el};
  so.drop_rate = drop;
  so.seed = 7;
  return synthetic_input(motions()[static_cast<size_t>(trial)], builtin_markerset("horse14"), so);
}

index::RowRanges own_trial(const MultiViewIndex& mv, int trial) {
  retrieval::QueryIdentity who;
  who.trial = mv.poses().points.trials[static_cast<size_t>(trial)].id;
  return retrieval::excluded_rows(mv.entries(), retrieval::Exclude::kSameTrial, who);
}

bool all_finite(const std::vector<float>& v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

TEST(Reconstruction, OptionsValidate) {
  std::string error;
  ReconstructionOptions o;
  EXPECT_TRUE(o.IsValid(&error)) << error;
  o.k = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("k must be"), std::string::npos);
  o = {};
  o.alpha = 0;
  EXPECT_FALSE(o.IsValid(&error));
  o = {};
  o.variance = 1.5;
  EXPECT_FALSE(o.IsValid(&error));
  o = {};
  o.gamma = std::nan("");
  EXPECT_FALSE(o.IsValid(&error));
  o = {};
  o.placement_sigma = -1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("placement sigma"), std::string::npos) << error;
  o = {};
  o.k = -3;
  EXPECT_THROW(Reconstructor(small_index(), o), InvalidArgument);
}

// With the true trial in the index and its exact projection at a grid view, the nearest
// entry is the true pose itself: with k = 1 every method returns it exactly.
TEST(Reconstruction, TrueTrialInIndexGivesZeroError) {
  const MultiViewIndex& mv = small_index();
  const Input2D in = input_at(0, 90, 10);
  ReconstructionOptions o;
  o.k = 1;
  // No placement offset: with k = 1 it is the only freedom left, and the smoothness term
  // (a constant-velocity extrapolation, not the truth) would move it by about 0.5 mm.
  o.placement_sigma = 0;
  const ReconstructionResult r = reconstruct(mv, in, o);
  ASSERT_EQ(r.frames.size(), static_cast<size_t>(in.frames));
  EXPECT_LT(r.errors.at("nn").at("all"), 1e-3);
  EXPECT_LT(r.errors.at("mean").at("all"), 1e-3);
  EXPECT_LT(r.errors.at("full").at("all"), 1e-3);
  EXPECT_LT(r.errors.at("full").at("head+hooves"), 1e-3);
  for (const FrameReconstruction& f : r.frames) {
    ASSERT_TRUE(f.valid);
    EXPECT_NEAR(f.view.azimuth, 90, 1e-3);
    EXPECT_NEAR(f.view.elevation, 10, 1e-3);
    EXPECT_LT(f.e_control, 1e-6);
  }
  // With more neighbours the energy still fits the 2D input almost exactly and the full
  // method stays well below the plain mean of the neighbours. (The plain k nearest entries:
  // the true frame at several views and its neighbours in time, a tight prior around the
  // truth; ExactFitWithTheTrueViewReproducesTheTruth covers distinct frames.)
  o.k = 16;
  o.alpha = 1e-3;
  o.distinct_frames = false;
  const ReconstructionResult r16 = reconstruct(mv, in, o);
  EXPECT_LT(r16.errors.at("full").at("head+hooves"), 0.5 * r16.errors.at("mean").at("head+hooves"));
  double mean_ec = 0;
  for (const FrameReconstruction& f : r16.frames)
    mean_ec += f.e_control / static_cast<double>(r16.frames.size());
  EXPECT_LT(mean_ec, 1.0);  // mm^2 per coordinate
}

// The projection convention shared by the input, the index and E_c: the truth's five feature
// points projected at the true view and centred (project_f2d10, as the index entries are
// made) are exactly the centred synthetic input, so E_c of the true pose is 0.
TEST(Reconstruction, ControlEnergyOfTheTruthIsZero) {
  const MultiViewIndex& mv = small_index();
  const PoseDatabase& pdb = mv.poses();
  for (const View view : {View{90, 10}, View{37, 23}, View{200, 0}}) {
    const Input2D in = input_at(1, view.azimuth, view.elevation);
    ASSERT_EQ(in.truth.size(), static_cast<size_t>(in.frames * pdb.pose_dim()));
    double worst = 0;
    for (int64_t f = 0; f < in.frames; ++f) {
      const float* truth = in.truth.data() + f * pdb.pose_dim();
      float pts15[15] = {};
      int nh = 0;
      for (int m = 0; m < pdb.num_markers(); ++m) {
        const Role r = pdb.markerset.markers[static_cast<size_t>(m)].second;
        if (r == Role::kHead) {
          for (int d = 0; d < 3; ++d) pts15[d] += truth[m * 3 + d];
          ++nh;
        }
        for (int j = 0; j < 4; ++j)
          if (r == kHoofRoles[static_cast<size_t>(j)])
            for (int d = 0; d < 3; ++d) pts15[(j + 1) * 3 + d] = truth[m * 3 + d];
      }
      for (int d = 0; d < 3; ++d) pts15[d] /= static_cast<float>(nh);
      float f10[10];
      project_f2d10(pts15, view, f10);
      const float* p = in.frame(f);
      double cx = 0, cy = 0;
      for (int j = 0; j < 5; ++j) {
        cx += p[j * 2] / 5.0;
        cy += p[j * 2 + 1] / 5.0;
      }
      for (int j = 0; j < 5; ++j) {
        worst = std::max(worst, std::abs(f10[j * 2] - (p[j * 2] - cx)));
        worst = std::max(worst, std::abs(f10[j * 2 + 1] - (p[j * 2 + 1] - cy)));
      }
    }
    EXPECT_LT(worst, 1e-3) << "mm, view " << view.azimuth << " " << view.elevation;
  }
}

// Self-consistency of the whole solve: a trial that is in the index, exact 2D, the true view
// given. With k = 8 distinct frames (the truth among them, so the prior's span holds it: 7
// dimensions against 8 independent centred 2D coordinates) and a strong beta, the exact 2D
// fit has one solution, the truth: measured 0.003 cm. A mirrored or rotated view basis, 2D
// centred differently from the index, or a unit mismatch leaves centimetres (the mirrored
// view below: measured far above 1 cm).
TEST(Reconstruction, ExactFitWithTheTrueViewReproducesTheTruth) {
  const MultiViewIndex& mv = small_index();
  ReconstructionOptions o;
  o.k = 8;
  o.distinct_frames = true;
  o.variance = 1.0;
  o.beta = 100;
  o.refine_view = false;
  // The trunk points are used, the placement offset is not: its depth component is invisible
  // in 2D, so the smoothness term would move it (measured 0.06 cm with it).
  o.placement_sigma = 0;
  for (const View view : {View{90, 10}, View{63, 17}}) {
    const Input2D in = input_at(0, view.azimuth, view.elevation);
    o.known_view = view;
    const ReconstructionResult r = reconstruct(mv, in, o);  // no exclusion: the truth is in the index
    EXPECT_LT(r.errors.at("full").at("head+hooves"), 0.05) << "cm, view " << view.azimuth;
    EXPECT_LT(r.errors.at("full").at("all"), 0.1) << "cm, view " << view.azimuth;
    for (const FrameReconstruction& f : r.frames) {
      EXPECT_NEAR(f.view.azimuth, view.azimuth, 1e-9);
      EXPECT_LT(f.e_control, 1e-2);  // mm^2
    }
    // The mirror view (the other side) with the same input cannot fit it.
    o.known_view = View{view.azimuth + 180, view.elevation};
    const ReconstructionResult m = reconstruct(mv, in, o);
    EXPECT_GT(m.errors.at("full").at("head+hooves"), 1.0);
  }
}

// Distinct frames: the k neighbours are k different database frames. An index of one trial
// (2 s at 30 Hz = 60 frames) at 36 views has 2,160 entries but only 60 frames: asking for 100
// distinct frames (searching all entries) gives exactly 60, the plain search 100 entries.
TEST(Reconstruction, DistinctFramesGiveKDifferentPoses) {
  std::vector<Motion> one = {motions()[0]};
  MultiViewOptions mo;
  mo.grid = ViewGrid::parse("0:10:350", "0");
  const MultiViewIndex mv = MultiViewIndex::build(one, builtin_markerset("horse14"), mo);
  ASSERT_EQ(mv.poses().points.rows(), 60);
  ASSERT_EQ(mv.size(), 60 * 36);
  const Input2D in = input_at(2, 90, 0);  // another horse
  ReconstructionOptions o;
  o.k = 100;
  o.candidates = 40;
  o.distinct_frames = false;
  Reconstructor plain(mv, o);
  EXPECT_EQ(plain.push(in.frame(10)).neighbours, 100);
  o.distinct_frames = true;
  Reconstructor distinct(mv, o);
  const FrameReconstruction& f = distinct.push(in.frame(10));
  EXPECT_TRUE(f.valid);
  EXPECT_EQ(f.neighbours, 60);
  o.candidates = 0;
  EXPECT_FALSE(o.IsValid(nullptr));
  o = {};
  o.known_view = View{0, 95};
  EXPECT_FALSE(o.IsValid(nullptr));
  o = {};
  o.refine_range = 0;
  EXPECT_FALSE(o.IsValid(nullptr));
}

// The closed-form solve against conjugate gradients with numeric gradients on the energy
// written directly in terms of the pose (an independent PCA of the same neighbours).
TEST(Reconstruction, LinearSolveMatchesGenericOptimiser) {
  const MultiViewIndex& mv = small_index();
  const int trial = 2;
  const Input2D in = input_at(trial, 70, 20);
  const index::RowRanges excluded = own_trial(mv, trial);
  ReconstructionOptions o;
  o.k = 24;
  o.alpha = 0.5;
  o.beta = 1.0;
  o.gamma = 0.3;
  o.refine_view = false;
  o.scale = 1.0;
  o.distinct_frames = false;  // the reference below takes the plain k nearest entries
  Reconstructor rec(mv, o, excluded);
  const PoseDatabase& pdb = mv.poses();
  const int D = pdb.pose_dim();
  Eigen::VectorXd p1, p2;  // the previous two reconstructed poses
  for (int f = 0; f < 6; ++f) {
    const float* pts = in.frame(f * 3);
    const FrameReconstruction fr = rec.push(pts);
    ASSERT_TRUE(fr.valid);
    // Independent reference: the same query, the neighbours, their PCA.
    float q[10];
    double cx = 0, cy = 0;
    for (int j = 0; j < 5; ++j) {
      cx += pts[j * 2] / 5.0;
      cy += pts[j * 2 + 1] / 5.0;
    }
    for (int j = 0; j < 5; ++j) {
      q[j * 2] = static_cast<float>(pts[j * 2] - cx);
      q[j * 2 + 1] = static_cast<float>(pts[j * 2 + 1] - cy);
    }
    const auto nn = mv.index().knn(q, o.k, &excluded);
    Eigen::MatrixXd Y(o.k, D);
    for (int i = 0; i < o.k; ++i)
      for (int d = 0; d < D; ++d) Y(i, d) = pdb.pose(mv.pose_row(nn[static_cast<size_t>(i)].row))[d];
    const Eigen::VectorXd M = Y.colwise().mean().transpose();
    const Eigen::MatrixXd Xc = Y.rowwise() - M.transpose();
    const Eigen::MatrixXd C = Xc.transpose() * Xc / (o.k - 1);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C);
    const Eigen::VectorXd ev = es.eigenvalues();
    const double total = ev.cwiseMax(0).sum();
    int nc = 0;
    double acc = 0;
    for (int i = D - 1; i >= 0; --i) {
      acc += std::max(0.0, ev(i));
      ++nc;
      if (acc >= o.variance * total) break;
    }
    const Eigen::MatrixXd U = es.eigenvectors().rightCols(nc);
    Eigen::VectorXd s2(nc);
    for (int i = 0; i < nc; ++i) s2(i) = std::max(0.0, ev(D - nc + i)) + o.regularisation * total / D + 1e-9;
    // The energy of a pose P (all D coordinates), with the reconstructor's view.
    const View view = fr.view;
    const bool smooth = f >= 2;
    auto energy = [&](const Eigen::VectorXd& c) {
      const Eigen::VectorXd P = M + U * c;
      const double ep = (c.array().square() / s2.array()).sum() / nc;
      float pts15[15];
      std::fill(pts15, pts15 + 15, 0.0f);
      int nh = 0;
      for (int m = 0; m < pdb.num_markers(); ++m) {
        const Role r = pdb.markerset.markers[static_cast<size_t>(m)].second;
        int slot = -1;
        if (r == Role::kHead) {
          for (int d = 0; d < 3; ++d) pts15[d] += static_cast<float>(P(m * 3 + d));
          ++nh;
        }
        for (int j = 0; j < 4; ++j)
          if (r == kHoofRoles[static_cast<size_t>(j)]) slot = j + 1;
        if (slot > 0)
          for (int d = 0; d < 3; ++d) pts15[slot * 3 + d] = static_cast<float>(P(m * 3 + d));
      }
      for (int d = 0; d < 3; ++d) pts15[d] /= static_cast<float>(nh);
      float f10[10];
      project_f2d10(pts15, view, f10);
      double ec = 0;
      for (int j = 0; j < 10; ++j) ec += (f10[j] - q[j]) * (f10[j] - q[j]);
      ec /= 10.0;
      double esm = 0;
      if (smooth) esm = (P - 2 * p1 + p2).squaredNorm() / D;
      return o.alpha * ep + o.beta * ec + (smooth ? o.gamma * esm : 0.0);
    };
    // Conjugate gradients (Fletcher-Reeves) with central-difference gradients and an exact
    // line search along each direction from three energy samples (the energy is quadratic).
    Eigen::VectorXd c = Eigen::VectorXd::Zero(nc);
    auto grad = [&](const Eigen::VectorXd& x) {
      Eigen::VectorXd g(nc);
      for (int i = 0; i < nc; ++i) {
        const double h = 1e-3 * std::sqrt(s2(i));
        Eigen::VectorXd a = x, b = x;
        a(i) += h;
        b(i) -= h;
        g(i) = (energy(a) - energy(b)) / (2 * h);
      }
      return g;
    };
    Eigen::VectorXd g = grad(c), dir = -g;
    for (int it = 0; it < 4 * nc && g.norm() > 1e-12; ++it) {
      const double t = 1e-2 / (dir.norm() + 1e-30) * std::sqrt(s2.maxCoeff());
      const double e0 = energy(c), ep = energy(c + t * dir), em = energy(c - t * dir);
      const double curv = (ep - 2 * e0 + em) / (t * t);
      if (!(curv > 0)) break;
      const double step = -(ep - em) / (2 * t) / curv;
      c += step * dir;
      const Eigen::VectorXd gn = grad(c);
      dir = -gn + (gn.squaredNorm() / g.squaredNorm()) * dir;
      g = gn;
    }
    const Eigen::VectorXd P = M + U * c;
    double max_gap = 0;
    for (int d = 0; d < D; ++d) max_gap = std::max(max_gap, std::abs(P(d) - fr.pose[static_cast<size_t>(d)]));
    EXPECT_LT(max_gap, 0.5) << "frame " << f;  // mm (float features and numeric gradients)
    const double reported =
        o.alpha * fr.e_prior + o.beta * fr.e_control + (smooth ? o.gamma * fr.e_smooth : 0.0);
    EXPECT_NEAR(reported, energy(c), 1e-3 * std::max(1.0, energy(c))) << "frame " << f;
    // The optimum is no worse than the plain mean (c = 0).
    EXPECT_LE(energy(c), energy(Eigen::VectorXd::Zero(nc)) + 1e-9);
    p2 = p1;
    p1 = Eigen::Map<const Eigen::VectorXf>(fr.pose.data(), D).cast<double>();
    // The reconstructor consumed frames 0, 3, 6, ... as consecutive frames; the reference
    // uses the same history.
  }
}

TEST(Reconstruction, MissingPointsUseOnlyThePointsPresent) {
  const MultiViewIndex& mv = small_index();
  const int trial = 3;
  const index::RowRanges excluded = own_trial(mv, trial);
  ReconstructionOptions o;
  const ReconstructionResult full = reconstruct(mv, input_at(trial, 90, 0), o, excluded);
  const Input2D dropped = input_at(trial, 90, 0, 0.2);
  const ReconstructionResult r = reconstruct(mv, dropped, o, excluded);
  int64_t missing_frames = 0, invalid = 0;
  for (int64_t f = 0; f < dropped.frames; ++f) {
    int n = 0;
    for (int j = 0; j < 5; ++j) n += std::isfinite(dropped.frame(f)[j * 2]) ? 1 : 0;
    const FrameReconstruction& fr = r.frames[static_cast<size_t>(f)];
    EXPECT_EQ(fr.points, n);
    if (n < 5) ++missing_frames;
    if (n < 3) {
      EXPECT_FALSE(fr.valid);
      EXPECT_NE(fr.warning.find("of 5 points"), std::string::npos);
      ++invalid;
    } else {
      EXPECT_TRUE(fr.valid) << f;
      EXPECT_TRUE(all_finite(fr.pose)) << f;
    }
  }
  EXPECT_GT(missing_frames, 20);  // the test exercises missing points
  EXPECT_EQ(static_cast<int64_t>(r.warnings.size()) >= invalid, true);
  const double e_full = full.errors.at("full").at("head+hooves");

  const double e_drop = r.errors.at("full").at("head+hooves");
  EXPECT_LT(e_drop, 1.5 * e_full + 1.0) << "full " << e_full << " dropped " << e_drop;
  // Still better than the neighbour mean on the same (dropped) input.
  EXPECT_LT(e_drop, r.errors.at("mean").at("head+hooves"));
}

// A database of one standing pose: all k neighbours are the same pose, the covariance is zero.
TEST(Reconstruction, IdenticalNeighboursGiveAFinitePose) {
  Motion m = motions()[0];
  for (int64_t f = 1; f < m.num_frames; ++f)
    std::copy(m.frame(0).begin(), m.frame(0).end(), m.frame(f).begin());
  std::vector<Motion> one = {m};
  MultiViewOptions mo;
  mo.grid = ViewGrid::parse("90", "0");
  const MultiViewIndex mv = MultiViewIndex::build(one, builtin_markerset("horse14"), mo);
  ReconstructionOptions o;
  o.k = 16;
  o.gamma = 1.0;
  const Input2D in = input_at(1, 90, 0);  // a different (trot) trial as input
  const ReconstructionResult r = reconstruct(mv, in, o);
  ASSERT_FALSE(r.frames.empty());
  for (const FrameReconstruction& fr : r.frames) {
    ASSERT_TRUE(fr.valid);
    ASSERT_TRUE(all_finite(fr.pose));
    // Nothing to vary but the placement offset: the pose is the standing pose (= the mean)
    // with every marker but the root moved by the same offset, up to rounding.
    const int root = 8;  // horse14: Withers
    for (size_t d = 0; d < fr.pose.size(); ++d) {
      const int marker = static_cast<int>(d / 3), a = static_cast<int>(d % 3);
      const double shift = marker == root ? 0.0 : fr.offset[static_cast<size_t>(a)];
      ASSERT_NEAR(fr.pose[d], fr.mean_pose[d] + shift, 1e-2) << "marker " << marker << " axis " << a;
    }
    EXPECT_TRUE(std::isfinite(fr.e_prior) && std::isfinite(fr.e_control) && std::isfinite(fr.e_smooth));
  }
}

TEST(Reconstruction, WeakPerspectiveScaleIsEstimated) {
  const MultiViewIndex& mv = small_index();
  const int trial = 2;
  Input2D in = input_at(trial, 90, 0);
  for (float& v : in.points) v *= 0.01f;  // "normalised" units: 100 mm per unit
  for (float& v : in.trunk) v *= 0.01f;
  in.units = "normalised";
  ReconstructionOptions o;
  const ReconstructionResult r = reconstruct(mv, in, o, own_trial(mv, trial));
  double scale = 0;
  for (const FrameReconstruction& f : r.frames) scale += f.scale / static_cast<double>(r.frames.size());
  EXPECT_NEAR(scale, 100.0, 15.0);  // another horse's size in the index
  EXPECT_LT(r.errors.at("full").at("head+hooves"), 1.2 * r.errors.at("mean").at("head+hooves"));
}

// The input of `in` with every marker but the root moved by `d` (mm, normalised frame): a
// different placement of the root (withers) marker against the others. Projection is linear,
// so the five points and the heading point move by d's projection and the root stays.
Input2D with_placement_offset(Input2D in, const std::array<double, 3>& d, const MarkerSet& set) {
  const ViewBasis b = view_basis(*in.true_view);
  const double dx = b.right[0] * d[0] + b.right[1] * d[1] + b.right[2] * d[2];
  const double dy = b.up[0] * d[0] + b.up[1] * d[1] + b.up[2] * d[2];
  for (int64_t f = 0; f < in.frames; ++f) {
    for (int k = 0; k < 5; ++k) {
      in.points[static_cast<size_t>(f * kDim2D + k * 2)] += static_cast<float>(dx);
      in.points[static_cast<size_t>(f * kDim2D + k * 2 + 1)] += static_cast<float>(dy);
    }
    in.trunk[static_cast<size_t>(f * kDimTrunk + 2)] += static_cast<float>(dx);
    in.trunk[static_cast<size_t>(f * kDimTrunk + 3)] += static_cast<float>(dy);
  }
  const size_t nm = set.markers.size();
  for (int64_t f = 0; f < in.frames; ++f)
    for (size_t m = 0; m < nm; ++m) {
      if (set.markers[m].second == Role::kRoot) continue;
      for (size_t a = 0; a < 3; ++a)
        in.truth[(static_cast<size_t>(f) * nm + m) * 3 + a] += static_cast<float>(d[a]);
    }
  return in;
}

// Without trunk points the control energy is the paper's (five points): absent trunk points,
// all-NaN trunk points and trunk_points = false give the same poses, and the placement
// offset stays zero.
TEST(Reconstruction, TrunkPointsAbsentIsTheFivePointMethod) {
  const MultiViewIndex& mv = small_index();
  Input2D in = input_at(2, 80, 10);
  ASSERT_EQ(in.trunk.size(), static_cast<size_t>(in.frames) * kDimTrunk);
  ReconstructionOptions o;
  o.k = 16;
  o.scale = 1;
  ReconstructionOptions off = o;
  off.trunk_points = false;
  Reconstructor a(mv, o, own_trial(mv, 2)), b(mv, o, own_trial(mv, 2)), c(mv, off, own_trial(mv, 2));
  const std::vector<float> nan_trunk(kDimTrunk, std::numeric_limits<float>::quiet_NaN());
  for (int64_t f = 0; f < 30; ++f) {
    const std::vector<float> pa = a.push(in.frame(f)).pose;
    const FrameReconstruction& fb = b.push(in.frame(f), nan_trunk.data());
    const FrameReconstruction& fc = c.push(in.frame(f), in.trunk_frame(f));
    ASSERT_TRUE(fb.valid && fc.valid);
    EXPECT_EQ(pa, fb.pose) << "frame " << f;
    EXPECT_EQ(pa, fc.pose) << "frame " << f;
    EXPECT_EQ(fc.offset, (std::array<double, 3>{0, 0, 0}));
  }
  // The synthetic projection of the root is the origin (root-relative poses) and the heading
  // marker lies behind it (-X in the normalised frame: to the image's right at azimuth 80).
  EXPECT_NEAR(in.trunk[0], 0.0f, 1e-3);
  EXPECT_NEAR(in.trunk[1], 0.0f, 1e-3);
  EXPECT_GT(in.trunk[2], 300.0f);
}

// A placement offset (every marker but the root moved by 60 mm back and 40 mm down, as
// another session's withers marker sits elsewhere) is invisible in the centred five points
// but not against the trunk points: the reconstructor estimates it and the root-relative
// error falls well below the five-point method's.
TEST(Reconstruction, TrunkPointsRecoverAPlacementOffset) {
  const MultiViewIndex& mv = small_index();
  const MarkerSet set = builtin_markerset("horse14");
  const std::array<double, 3> d = {-60.0, 0.0, -40.0};
  const Input2D in = with_placement_offset(input_at(2, 90, 10), d, set);
  ReconstructionOptions o;
  o.k = 32;
  const ReconstructionResult with = reconstruct(mv, in, o, own_trial(mv, 2));
  ReconstructionOptions five = o;
  five.trunk_points = false;
  const ReconstructionResult without = reconstruct(mv, in, five, own_trial(mv, 2));
  const double e_with = with.errors.at("full").at("head+hooves"),
               e_without = without.errors.at("full").at("head+hooves");
  EXPECT_LT(e_with, 0.6 * e_without) << "with trunk " << e_with << " cm, five points " << e_without << " cm";
  const auto j = nlohmann::json::parse(with.summary_json());
  const auto est = j["offset_mm"];
  // X and Z lie in the image plane at azimuth 90; Y is depth, held by its prior at 0.
  // Measured (-49, 5, -68) mm: the offset also absorbs the other horses' proportions.
  EXPECT_NEAR(est[0].get<double>(), d[0], 30.0) << j.dump();
  EXPECT_NEAR(est[2].get<double>(), d[2], 30.0) << j.dump();
  EXPECT_NEAR(est[1].get<double>(), 0.0, 15.0) << j.dump();
  const auto k = nlohmann::json::parse(without.summary_json());
  EXPECT_EQ(k["offset_mm"][0].get<double>(), 0.0);
}

TEST(Reconstruction, ResultWritesCsvAndSummary) {
  const MultiViewIndex& mv = small_index();
  Input2D in = input_at(1, 90, 0);
  in.points[5 * 10 + 0] = in.points[5 * 10 + 2] = in.points[5 * 10 + 4] = std::nanf("");  // frame 5: 2 points
  const ReconstructionResult r = reconstruct(mv, in, {}, own_trial(mv, 1));
  const auto dir = std::filesystem::temp_directory_path() / "qm_recon_result";
  std::filesystem::create_directories(dir);
  r.write(dir / "out.csv");
  std::ifstream f(dir / "out.csv");
  std::string header, line;
  std::getline(f, header);
  EXPECT_EQ(header.rfind("frame,", 0), 0u);
  EXPECT_NE(header.find(",azimuth,elevation,scale,e_prior,e_control,e_smooth,points,neighbours,offset_x,"
                        "offset_y,offset_z"),
            std::string::npos);
  const auto columns = std::count(header.begin(), header.end(), ',');
  int lines = 0;
  bool saw_invalid = false;
  while (std::getline(f, line)) {
    ++lines;
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), columns) << line;
    EXPECT_EQ(line.find("nan"), std::string::npos) << line;
    if (line.rfind("5,", 0) == 0) saw_invalid = line.find(",,,") != std::string::npos;
  }
  EXPECT_EQ(lines, in.frames);
  EXPECT_TRUE(saw_invalid);
  EXPECT_FALSE(r.frames[5].valid);
  EXPECT_EQ(r.frames[5].offset, (std::array<double, 3>{0, 0, 0}));  // not the previous frame's
  EXPECT_NE(r.frames[4].offset, (std::array<double, 3>{0, 0, 0}));
  // mean_offset() and mean_view() are over the valid frames only.
  std::array<double, 3> sum{};
  int valid = 0;
  for (const FrameReconstruction& fr : r.frames)
    if (fr.valid) {
      ++valid;
      for (size_t a = 0; a < 3; ++a) sum[a] += fr.offset[a];
    }
  for (size_t a = 0; a < 3; ++a) EXPECT_NEAR(r.mean_offset()[a], sum[a] / valid, 1e-9);
  ASSERT_TRUE(r.mean_view().has_value());
  EXPECT_NEAR(r.mean_view()->azimuth, 90.0, 10.0);  // the input's view
  EXPECT_FALSE(ReconstructionResult{}.mean_view().has_value());
  EXPECT_FALSE(r.warnings.empty());
  const std::string js = r.summary_json();
  EXPECT_NE(js.find("\"mean_view\""), std::string::npos);
  EXPECT_NE(js.find("\"head+hooves\""), std::string::npos);
  EXPECT_THROW(r.write(dir / "out.txt"), InvalidArgument);
  const Motion m = r.to_motion();
  EXPECT_EQ(m.num_frames, in.frames);
  EXPECT_FALSE(m.present(5, 0));
  EXPECT_TRUE(m.present(6, 0));
}

}  // namespace
}  // namespace quadmotion::reconstruction
