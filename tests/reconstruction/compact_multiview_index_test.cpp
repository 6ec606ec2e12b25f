// The multi-view index with compact entries (16-bit codes, exact re-rank from the poses)
// against MultiViewIndex over the same motions and grid: the same kNN rows and distances bit
// for bit, with and without exclusions, the same reconstruction, and its memory per entry.
#include <gtest/gtest.h>

#include <random>

#include "index/neighbours.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/reconstruction.hpp"
#include "reconstruction/small_motions.hpp"

namespace quadmotion::reconstruction {
namespace {

using test::small_motions;

MultiViewOptions grid_options() {
  MultiViewOptions o;
  o.grid = ViewGrid::parse("0:10:350", "0:10:30");  // 144 views, 34,560 entries
  return o;
}

const MultiViewIndex& float_index() {
  static const MultiViewIndex mv =
      MultiViewIndex::build(small_motions(), builtin_markerset("horse14"), grid_options());
  return mv;
}

const CompactMultiViewIndex& compact_index() {
  static const CompactMultiViewIndex mv =
      CompactMultiViewIndex::build(small_motions(), builtin_markerset("horse14"), grid_options());
  return mv;
}

using quadmotion::index::test::expect_same;

TEST(CompactMultiViewIndex, SameEntriesAsTheFloatIndex) {
  const MultiViewIndex& f = float_index();
  const CompactMultiViewIndex& c = compact_index();
  ASSERT_EQ(c.size(), f.size());
  ASSERT_EQ(c.prior().size(), f.size());
  for (int64_t e : {int64_t{0}, int64_t{777}, f.size() / 2, f.size() - 1}) {
    EXPECT_EQ(c.prior().entry(e), f.entry(e)) << e;
    EXPECT_EQ(c.prior().pose_row(e), f.pose_row(e));
    EXPECT_EQ(c.prior().view_of(e), f.view_of(e));
  }
}

// Synthetic 2D input between the grid's views, with noise, and the entries themselves
// (distance 0 and ties between views that project a frame alike).
TEST(CompactMultiViewIndex, KnnEqualsTheFloatIndexBitForBit) {
  const MultiViewIndex& f = float_index();
  const CompactMultiViewIndex& c = compact_index();
  const auto motions = small_motions();
  const MarkerSet& set = builtin_markerset("horse14");
  index::RowRanges excluded;
  for (const auto& t : f.entries().trials)
    if (t.id == 2) excluded.add(t.first_row, t.first_row + t.num_rows);
  std::vector<float> queries;
  for (const View v : {View{45, 20}, View{93, 3}, View{270, 0}, View{181, 28}}) {
    SyntheticInputOptions so;
    so.view = v;
    so.noise_mm = 4.0;
    const features::FeatureMatrix q = features_2d(synthetic_input(motions[1], set, so));
    for (int64_t fr = 0; fr < q.frames; fr += 7)
      if (q.valid[static_cast<size_t>(fr)]) queries.insert(queries.end(), q.row(fr), q.row(fr) + 10);
  }
  for (int64_t e : {int64_t{5}, int64_t{9000}, int64_t{30001}}) {
    const auto v = f.entry(e);
    queries.insert(queries.end(), v.begin(), v.end());
  }
  const int64_t nq = static_cast<int64_t>(queries.size()) / 10;
  ASSERT_GT(nq, 30);
  for (int k : {1, 64, 256})
    for (const index::RowRanges* ex :
         {static_cast<const index::RowRanges*>(nullptr), static_cast<const index::RowRanges*>(&excluded)})
      for (int64_t i = 0; i < nq; ++i) {
        const float* q = queries.data() + i * 10;
        expect_same(c.index().knn(q, k, ex), f.index().knn(q, k, ex),
                    "k " + std::to_string(k) + " query " + std::to_string(i) + (ex ? " excluded" : ""));
      }
  // The NeighbourSource the reconstructor and recognize_2d call: the same answers in a batch.
  const auto batch = c.knn_batch(queries.data(), nq, 64, &excluded);
  ASSERT_EQ(static_cast<int64_t>(batch.size()), nq);
  for (int64_t i = 0; i < nq; ++i)
    expect_same(batch[static_cast<size_t>(i)], f.index().knn(queries.data() + i * 10, 64, &excluded),
                "batch " + std::to_string(i));
}

TEST(CompactMultiViewIndex, ReconstructionEqualsTheFloatIndex) {
  const MultiViewIndex& f = float_index();
  const CompactMultiViewIndex& c = compact_index();
  const auto motions = small_motions();
  SyntheticInputOptions so;
  so.view = {100, 10};
  so.noise_mm = 2.0;
  const Input2D input = synthetic_input(motions[0], builtin_markerset("horse14"), so);
  index::RowRanges excluded;
  for (const auto& t : f.entries().trials)
    if (t.id == 1) excluded.add(t.first_row, t.first_row + t.num_rows);
  const ReconstructionResult a = reconstruct(f, input, ReconstructionOptions{}, excluded);
  const ReconstructionResult b = reconstruct(c.prior(), c, input, ReconstructionOptions{}, excluded);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  ASSERT_FALSE(a.frames.empty());
  for (size_t i = 0; i < a.frames.size(); ++i) {
    ASSERT_EQ(a.frames[i].valid, b.frames[i].valid) << i;
    ASSERT_EQ(a.frames[i].pose, b.frames[i].pose) << "frame " << i;
  }
  EXPECT_EQ(a.errors.at("full").at("head+hooves"), b.errors.at("full").at("head+hooves"));
}

TEST(CompactMultiViewIndex, MemoryPerEntry) {
  const CompactMultiViewIndex& c = compact_index();
  const double per_entry = static_cast<double>(c.memory_bytes()) / static_cast<double>(c.size());
  EXPECT_GE(per_entry, 24.0);  // 10 codes of 2 B and a 4 B row map
  EXPECT_LT(per_entry, 26.5);  // and the nodes
  EXPECT_LT(c.memory_bytes(), float_index().memory_bytes() / 2);
  EXPECT_GT(c.build_seconds(), 0.0);
  // Codes of the centred 2D points: a step of at most 0.1 mm for a horse.
  EXPECT_GT(c.index().step(), 0.0f);
  EXPECT_LT(c.index().step(), 0.1f);
}

TEST(CompactMultiViewIndex, MovedIndexStillSearchesAndBadInput) {
  const auto motions = small_motions();
  MultiViewOptions o;
  o.grid = ViewGrid::parse("90", "0");
  CompactMultiViewIndex a = CompactMultiViewIndex::build(motions, builtin_markerset("horse14"), o);
  CompactMultiViewIndex b = std::move(a);
  const auto nn = b.index().knn(b.prior().entry(5).data(), 1);
  ASSERT_EQ(nn.size(), 1u);
  EXPECT_EQ(nn[0].row, 5);
  EXPECT_EQ(nn[0].distance, 0.0f);
  MultiViewOptions bad;
  bad.grid.azimuths.clear();
  EXPECT_THROW(CompactMultiViewIndex::build(motions, builtin_markerset("horse14"), bad), InvalidArgument);
  EXPECT_THROW(CompactMultiViewIndex::build(std::span<const Motion>{}, builtin_markerset("horse14"), o),
               InvalidArgument);
}

}  // namespace
}  // namespace quadmotion::reconstruction
