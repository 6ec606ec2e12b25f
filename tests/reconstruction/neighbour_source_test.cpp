// The reconstructor and recognize_2d with their neighbours from outside (a NeighbourSource)
// and the poses from a MultiViewPrior built without the entries: the prior maps entry rows as
// the index does, and both give the in-process answers exactly.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "quadmotion/error.hpp"
#include "quadmotion/lng.hpp"
#include "quadmotion/reconstruction.hpp"
#include "quadmotion/synth.hpp"
#include "reconstruction/small_motions.hpp"

namespace quadmotion::reconstruction {
namespace {

using test::small_motions;

MultiViewOptions grid_options() {
  MultiViewOptions o;
  o.grid = ViewGrid::parse("0:20:340", "0:15:30");
  return o;
}

// The index behind the interface, split as a sharded index would: every query answered by
// two searches over the two halves' rows (excluded from each other) merged by (distance, row).
class SplitSource final : public NeighbourSource {
 public:
  explicit SplitSource(const MultiViewIndex& mv) : mv_(mv) {}
  std::vector<std::vector<index::Neighbour>> knn_batch(const float* queries, int64_t n, int k,
                                                       const index::RowRanges* excluded) const override {
    ++calls;
    const int64_t half = mv_.size() / 2;
    std::vector<std::vector<index::Neighbour>> out(static_cast<size_t>(n));
    for (int part = 0; part < 2; ++part) {
      index::RowRanges ex = excluded ? *excluded : index::RowRanges{};
      if (part == 0) ex.add(half, mv_.size());
      if (part == 1) ex.add(0, half);
      for (int64_t i = 0; i < n; ++i) {
        std::vector<index::Neighbour> got;
        mv_.index().knn(queries + i * kDim2D, k, got, &ex);
        out[static_cast<size_t>(i)].insert(out[static_cast<size_t>(i)].end(), got.begin(), got.end());
      }
    }
    for (auto& o : out) {
      std::sort(o.begin(), o.end(), [](const index::Neighbour& a, const index::Neighbour& b) {
        return a.distance < b.distance || (a.distance == b.distance && a.row < b.row);
      });
      if (o.size() > static_cast<size_t>(k)) o.resize(static_cast<size_t>(k));
    }
    return out;
  }
  mutable int calls = 0;

 private:
  const MultiViewIndex& mv_;
};

struct Fixture : ::testing::Test {
  static void SetUpTestSuite() {
    motions = new std::vector<Motion>(small_motions());
    mv = new MultiViewIndex(MultiViewIndex::build(*motions, builtin_markerset("horse14"), grid_options()));
    prior = new MultiViewPrior(MultiViewPrior::build(*motions, builtin_markerset("horse14"), grid_options()));
  }
  static void TearDownTestSuite() {
    delete prior;
    delete mv;
    delete motions;
  }
  static Input2D input_at(int trial, double az, double el, double drop) {
    SyntheticInputOptions so;
    so.view = View{az, el};
    so.drop_rate = drop;
    so.seed = 3;
    return synthetic_input((*motions)[static_cast<size_t>(trial)], builtin_markerset("horse14"), so);
  }
  static index::RowRanges own_trial(int trial) {
    retrieval::QueryIdentity who;
    who.trial = mv->poses().points.trials[static_cast<size_t>(trial)].id;
    return retrieval::excluded_rows(mv->entries(), retrieval::Exclude::kSameTrial, who);
  }
  static std::vector<Motion>* motions;
  static MultiViewIndex* mv;
  static MultiViewPrior* prior;
};
std::vector<Motion>* Fixture::motions = nullptr;
MultiViewIndex* Fixture::mv = nullptr;
MultiViewPrior* Fixture::prior = nullptr;

TEST_F(Fixture, PriorMapsEveryEntryAsTheIndex) {
  ASSERT_EQ(prior->size(), mv->size());
  ASSERT_EQ(prior->poses().poses, mv->poses().poses);
  for (int64_t r = 0; r < mv->size(); ++r) {
    ASSERT_EQ(prior->pose_row(r), mv->pose_row(r)) << r;
    ASSERT_EQ(prior->view_of(r), mv->view_of(r)) << r;
    const auto a = prior->entry(r), b = mv->entry(r);
    ASSERT_EQ(std::memcmp(a.data(), b.data(), sizeof(float) * kDim2D), 0) << r;
  }
  const features::RowMap e = prior->entry_map();
  EXPECT_EQ(e.row_trial, mv->entries().row_trial);
  EXPECT_EQ(e.row_frame, mv->entries().row_frame);
  ASSERT_EQ(e.trials.size(), mv->entries().trials.size());
  for (size_t j = 0; j < e.trials.size(); ++j) {
    EXPECT_EQ(e.trials[j].first_row, mv->entries().trials[j].first_row);
    EXPECT_EQ(e.trials[j].num_rows, mv->entries().trials[j].num_rows);
    EXPECT_EQ(e.trials[j].name, mv->entries().trials[j].name);
  }
  // The prior holds no entries: far less than the index.
  EXPECT_LT(prior->memory_bytes() * 5, mv->memory_bytes());
}

TEST_F(Fixture, ReconstructionFromASourceEqualsTheIndex) {
  for (const bool known_scale : {true, false}) {
    Input2D in = input_at(1, 70, 10, 0.1);
    if (!known_scale) {
      for (float& v : in.points) v *= 0.5f;
      for (float& v : in.trunk) v *= 0.5f;
      in.units = "normalised";
    }
    ReconstructionOptions o;
    const index::RowRanges ex = own_trial(1);
    const ReconstructionResult a = reconstruct(*mv, in, o, ex);
    const SplitSource source(*mv);
    const ReconstructionResult b = reconstruct(*prior, source, in, o, ex);
    EXPECT_GT(source.calls, 0);
    ASSERT_EQ(a.frames.size(), b.frames.size());
    int valid = 0;
    double scale = 0;
    for (size_t f = 0; f < a.frames.size(); ++f) {
      ASSERT_EQ(a.frames[f].valid, b.frames[f].valid) << f;
      if (!a.frames[f].valid) continue;
      ++valid;
      scale += a.frames[f].scale;
      EXPECT_EQ(a.frames[f].pose, b.frames[f].pose) << f;
      EXPECT_EQ(a.frames[f].view.azimuth, b.frames[f].view.azimuth) << f;
      EXPECT_EQ(a.frames[f].scale, b.frames[f].scale) << f;
    }
    EXPECT_GT(valid, static_cast<int>(a.frames.size()) / 2);
    // mm per input unit: 1 for mm input, about 2 for the input at half size.
    EXPECT_NEAR(scale / valid, known_scale ? 1.0 : 2.0, known_scale ? 1e-12 : 0.4);
  }
}

TEST_F(Fixture, Recognition2DFromASourceEqualsTheIndex) {
  const Input2D in = input_at(2, 100, 0, 0.15);
  Recognition2DOptions o;
  const index::RowRanges ex = own_trial(2);
  const Recognition2DResult a = recognize_2d(*mv, in, o, ex);
  const SplitSource source(*mv);
  const features::RowMap entries = prior->entry_map();
  const Recognition2DResult b = recognize_2d(*prior, entries, source, in, o, ex);
  EXPECT_GT(source.calls, 0);
  ASSERT_EQ(a.result.frames.size(), b.result.frames.size());
  for (size_t f = 0; f < a.result.frames.size(); ++f)
    for (recognition::Method m : {recognition::Method::kKnn, recognition::Method::kLng}) {
      EXPECT_EQ(a.result.frames[f].votes(m).label, b.result.frames[f].votes(m).label) << f;
      EXPECT_EQ(a.result.frames[f].votes(m).counts, b.result.frames[f].votes(m).counts) << f;
    }
  EXPECT_EQ(a.swapped, b.swapped);
  EXPECT_GT(a.complete, 0);
  EXPECT_LT(a.complete, a.usable);  // some frames went through the subset scan
  // A wrong entry map is refused.
  features::RowMap wrong = entries;
  wrong.row_trial.pop_back();
  wrong.row_frame.pop_back();
  EXPECT_THROW(recognize_2d(*prior, wrong, source, in, o, ex), InvalidArgument);
}

}  // namespace
}  // namespace quadmotion::reconstruction
