// The multi-view 2D index: layout (pseudo-trials per (trial, view)), the O(1) entry maps,
// the poses next to it, exact self-retrieval of a projected trial and exclusion.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <type_traits>

#include "quadmotion/error.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/synth.hpp"
#include "reconstruction/small_motions.hpp"

namespace quadmotion::reconstruction {
namespace {

using test::small_motions;

const MultiViewIndex& small_index() {
  static const MultiViewIndex mv = [] {
    MultiViewOptions o;
    o.grid = ViewGrid::parse("0:10:350", "0:10:30");  // 144 views
    const auto motions = small_motions();
    return MultiViewIndex::build(motions, builtin_markerset("horse14"), o);
  }();
  return mv;
}

double angle_gap(double a, double b) {
  const double d = std::fmod(std::abs(a - b), 360.0);
  return std::min(d, 360.0 - d);
}

TEST(MultiViewIndex, LayoutIsTrialMajorPseudoTrials) {
  const MultiViewIndex& mv = small_index();
  const PoseDatabase& poses = mv.poses();
  ASSERT_EQ(poses.points.trials.size(), 4u);
  // 2 s at 30 Hz: floor(239 * 30 / 120) + 1 = 60 frames per trial, all valid.
  EXPECT_EQ(poses.points.rows(), 240);
  EXPECT_EQ(mv.grid().size(), 144);
  EXPECT_EQ(mv.size(), 240 * 144);
  EXPECT_EQ(mv.index().dim(), 10);
  EXPECT_EQ(mv.entries().trials.size(), 4u * 144u);
  EXPECT_EQ(mv.index().rows(), mv.size());
  EXPECT_EQ(poses.num_markers(), 14);
  EXPECT_EQ(static_cast<int64_t>(poses.poses.size()), 240 * 14 * 3);
  // Head markers and four hooves of horse14.
  EXPECT_GE(poses.head_hoof_markers.size(), 5u);
  // Pseudo-trial 145 = trial 1 (H1 trot), view 1 (az 0, el 10); it keeps the trial's identity.
  const auto& pt = mv.entries().trials[145];
  EXPECT_EQ(pt.id, 2);
  EXPECT_EQ(pt.name, poses.points.trials[1].name);
  EXPECT_EQ(pt.label, "trot");
  EXPECT_EQ(pt.first_row, 145 * 60);
  EXPECT_EQ(pt.num_rows, 60);
}

TEST(MultiViewIndex, EntryMapsAgreeWithTheProjection) {
  const MultiViewIndex& mv = small_index();
  for (int64_t entry : {int64_t{0}, int64_t{59}, int64_t{60}, int64_t{145 * 60 + 17}, mv.size() - 1}) {
    const int64_t row = mv.pose_row(entry);
    const int view = mv.view_of(entry);
    ASSERT_GE(row, 0);
    ASSERT_LT(row, mv.poses().points.rows());
    float expect[10];
    project_f2d10(mv.poses().points.row(row), mv.grid().view(view), expect);
    for (int d = 0; d < 10; ++d) EXPECT_FLOAT_EQ(mv.entry(entry)[static_cast<size_t>(d)], expect[d]) << entry;
    // Same frame number and trial identity as the pose row.
    EXPECT_EQ(mv.entries().row_frame[static_cast<size_t>(entry)],
              mv.poses().points.row_frame[static_cast<size_t>(row)]);
  }
  EXPECT_EQ(mv.pose_row(145 * 60 + 17), 60 + 17);
  EXPECT_EQ(mv.view_of(145 * 60 + 17), 1);
  EXPECT_EQ(mv.view_of(mv.size() - 1), 143);
}

TEST(MultiViewIndex, PosesAreNormalisedLikeTheFeaturePoints) {
  const MultiViewIndex& mv = small_index();
  const PoseDatabase& p = mv.poses();
  int root = -1, lf = -1;
  for (int m = 0; m < p.num_markers(); ++m) {
    if (p.markerset.markers[static_cast<size_t>(m)].second == Role::kRoot) root = m;
    if (p.markerset.markers[static_cast<size_t>(m)].second == Role::kHoofLF) lf = m;
  }
  ASSERT_GE(root, 0);
  ASSERT_GE(lf, 0);
  for (int64_t r = 0; r < p.points.rows(); r += 37) {
    const float* pose = p.pose(r);
    EXPECT_NEAR(pose[root * 3], 0, 1e-3);
    EXPECT_NEAR(pose[root * 3 + 1], 0, 1e-3);
    EXPECT_NEAR(pose[root * 3 + 2], 0, 1e-3);
    // The LF hoof marker equals feature point 1 (LF) of the same row.
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(pose[lf * 3 + a], p.points.row(r)[3 + a], 1e-2);
  }
}

TEST(MultiViewIndex, ProjectedTrialFindsItsOwnFrameAndViewFirst) {
  const MultiViewIndex& mv = small_index();
  const auto motions = small_motions();
  const MarkerSet& set = builtin_markerset("horse14");
  for (const View v : {View{90, 0}, View{250, 20}, View{0, 30}}) {
    SyntheticInputOptions so;
    so.view = v;
    const Input2D in = synthetic_input(motions[2], set, so);
    ASSERT_EQ(in.frames, 60);
    const features::FeatureMatrix q = features_2d(in);
    for (int64_t f : {int64_t{0}, int64_t{31}, int64_t{59}}) {
      ASSERT_TRUE(q.valid[static_cast<size_t>(f)]);
      const auto nn = mv.index().knn(q.row(f), 8);
      ASSERT_EQ(nn.size(), 8u);
      // Exact: trial 3 (index 2), frame f, the view itself, distance 0 (float rounding).
      EXPECT_LT(nn[0].distance, 0.05f);
      EXPECT_EQ(
          mv.entries().trials[static_cast<size_t>(mv.entries().row_trial[static_cast<size_t>(nn[0].row)])].id,
          3);
      EXPECT_EQ(mv.entries().row_frame[static_cast<size_t>(nn[0].row)], f);
      const View found = mv.grid().view(mv.view_of(nn[0].row));
      EXPECT_EQ(found.azimuth, v.azimuth);
      EXPECT_EQ(found.elevation, v.elevation);
      // The next ones: neighbouring frames or views, never far around the sphere.
      for (const auto& n : nn) {
        const View w = mv.grid().view(mv.view_of(n.row));
        EXPECT_LE(angle_gap(w.azimuth, v.azimuth), 20.0);
        EXPECT_LE(std::abs(w.elevation - v.elevation), 20.0);
      }
    }
  }
}

TEST(MultiViewIndex, ExcludingATrialRemovesAllItsViews) {
  const MultiViewIndex& mv = small_index();
  const auto ex = retrieval::excluded_rows(mv.entries(), retrieval::Exclude::kSameTrial, {3, "", ""});
  int64_t covered = 0;
  for (const auto& [a, b] : ex.ranges) covered += b - a;
  EXPECT_EQ(covered, 60 * 144);
  ASSERT_EQ(ex.ranges.size(), 1u);  // contiguous: all views of trial 3
  EXPECT_EQ(ex.ranges[0].first, 2 * 144 * 60);
  const auto motions = small_motions();
  SyntheticInputOptions so;
  so.view = {90, 0};
  const auto q = features_2d(synthetic_input(motions[2], builtin_markerset("horse14"), so));
  const auto nn = mv.index().knn(q.row(10), 64, &ex);
  ASSERT_EQ(nn.size(), 64u);
  for (const auto& n : nn) EXPECT_NE(mv.pose_row(n.row) / 60, 2) << n.row;
  EXPECT_GT(nn[0].distance, 1.0f);  // the exact match is gone
  // Same subject: H2's walk and trot, 2 x 144 pseudo-trials.
  const auto subj = retrieval::excluded_rows(mv.entries(), retrieval::Exclude::kSameSubject,
                                             {-1, "", mv.poses().points.trials[2].subject});
  int64_t n = 0;
  for (const auto& [a, b] : subj.ranges) n += b - a;
  EXPECT_EQ(n, 2 * 60 * 144);
}

TEST(MultiViewIndex, MemoryAccounting) {
  // memory_bytes = the row maps (2 x int32 per entry), the pseudo-trials and their maps,
  // and the KnnIndex, which holds the only copy of the entries (entries() is a RowMap, no values).
  // Without the per-pseudo-trial bookkeeping that is within 2x the raw features (the goal;
  // measured at 3.24M entries in bench_reconstruction, docs/multiview.md); a second copy of
  // the entries would put it at 2.5x.
  const MultiViewIndex& mv = small_index();
  const size_t raw = static_cast<size_t>(mv.size()) * 10 * sizeof(float);
  const size_t maps = static_cast<size_t>(mv.size()) * 8;
  const size_t trials = mv.entries().trials.size() * (sizeof(features::FeatureTrial) + 8);
  static_assert(std::is_same_v<std::decay_t<decltype(mv.entries())>, features::RowMap>);
  EXPECT_GE(mv.memory_bytes(), maps + mv.index().memory_bytes());
  EXPECT_LE(mv.memory_bytes(), maps + mv.index().memory_bytes() + 2 * trials);
  EXPECT_LE(mv.memory_bytes() - 2 * trials, 2 * raw);
  EXPECT_GE(mv.index().memory_bytes(), raw);  // the entries themselves
  EXPECT_GT(mv.build_seconds(), 0);
}

TEST(MultiViewIndex, BadInput) {
  const auto motions = small_motions();
  MultiViewOptions o;
  o.grid.azimuths.clear();
  try {
    MultiViewIndex::build(motions, builtin_markerset("horse14"), o);
    FAIL() << "no error for an empty grid";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("no cells"), std::string::npos) << e.what();
  }
  MultiViewOptions ok;
  ok.grid = ViewGrid::parse("90", "0");
  EXPECT_THROW(MultiViewIndex::build(std::span<const Motion>{}, builtin_markerset("horse14"), ok),
               InvalidArgument);
  // A marker set whose roles the motion lacks.
  EXPECT_THROW(MultiViewIndex::build(motions, builtin_markerset("dog-mann"), ok), InvalidArgument);
  ok.fps = -1;
  EXPECT_THROW(MultiViewIndex::build(motions, builtin_markerset("horse14"), ok), InvalidArgument);
}

TEST(MultiViewIndex, MovedIndexStillSearches) {
  const auto motions = small_motions();
  MultiViewOptions o;
  o.grid = ViewGrid::parse("90", "0");
  MultiViewIndex a = MultiViewIndex::build(motions, builtin_markerset("horse14"), o);
  MultiViewIndex b = std::move(a);
  const auto nn = b.index().knn(b.entry(5).data(), 1);
  ASSERT_EQ(nn.size(), 1u);
  EXPECT_EQ(nn[0].row, 5);
  EXPECT_EQ(nn[0].distance, 0.0f);
}

}  // namespace
}  // namespace quadmotion::reconstruction
