// QuantisedKnnIndex (16-bit codes, exact re-rank from the source) against the obvious
// reference, brute_force_knn over the source's floats: rows and distances bit for bit, ties
// included, in several dimensions and value ranges, with duplicates, exclusions, k beyond the
// database, NaN rows, every SIMD level and batches.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "index/neighbours.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/index.hpp"

namespace qi = quadmotion::index;

namespace {

// Rows held in memory, read as a RowSource (what the index quantises and re-reads).
class VectorSource final : public qi::RowSource {
 public:
  VectorSource(std::vector<float> v, int dim) : v_(std::move(v)), dim_(dim) {}
  int64_t rows() const override { return static_cast<int64_t>(v_.size()) / dim_; }
  int dim() const override { return dim_; }
  void read(int64_t first, int64_t n, float* out) const override {
    std::copy_n(v_.data() + first * dim_, n * dim_, out);
  }
  const float* data() const { return v_.data(); }

 private:
  std::vector<float> v_;
  int dim_;
};

std::vector<float> make_random(int64_t rows, int dim, uint32_t seed, float sigma, int grid = 0) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, sigma);
  std::uniform_int_distribution<int> cell(0, grid > 0 ? grid - 1 : 0);
  std::vector<float> v(static_cast<size_t>(rows * dim));
  // grid > 0: a tiny integer grid, so many rows coincide and distances tie.
  for (auto& x : v) x = grid > 0 ? static_cast<float>(cell(rng)) : normal(rng);
  return v;
}

using quadmotion::index::test::expect_same;

// Queries: rows plus noise of `noise`, and a few far away.
std::vector<float> make_queries(const VectorSource& s, int nq, float noise, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, noise);
  std::uniform_int_distribution<int64_t> pick(0, std::max<int64_t>(s.rows() - 1, 0));
  std::vector<float> q(static_cast<size_t>(nq * s.dim()));
  for (int i = 0; i < nq; ++i) {
    const int64_t r = s.rows() > 0 ? pick(rng) : 0;
    for (int j = 0; j < s.dim(); ++j)
      q[static_cast<size_t>(i * s.dim() + j)] =
          (s.rows() > 0 ? s.data()[r * s.dim() + j] : 0.0f) + normal(rng) * (i % 5 == 4 ? 50.0f : 1.0f);
  }
  return q;
}

void compare(const VectorSource& s, const std::vector<int>& ks, int nq, float noise, const std::string& what,
             const qi::RowRanges* excluded = nullptr, int leaf = 64) {
  qi::QuantisedIndexOptions o;
  o.leaf_size = leaf;
  const qi::QuantisedKnnIndex index(s, o);
  ASSERT_EQ(index.rows(), s.rows());
  const std::vector<float> queries = make_queries(s, nq, noise, 7);
  for (int k : ks)
    for (int q = 0; q < nq; ++q) {
      const float* qp = queries.data() + q * s.dim();
      expect_same(index.knn(qp, k, excluded),
                  qi::brute_force_knn(s.data(), s.rows(), s.dim(), qp, k, excluded),
                  what + " k " + std::to_string(k) + " query " + std::to_string(q));
    }
}

}  // namespace

TEST(QuantisedKnnIndex, EqualsBruteForceInSeveralDimensionsAndScales) {
  for (int dim : {1, 3, 10, 15}) {
    for (float sigma : {0.01f, 100.0f, 3e4f}) {
      const VectorSource s(make_random(3000, dim, 11u + static_cast<uint32_t>(dim), sigma), dim);
      compare(s, {1, 16, 256}, 20, sigma * 0.05f,
              "dim " + std::to_string(dim) + " sigma " + std::to_string(sigma));
    }
  }
}

TEST(QuantisedKnnIndex, LeafSizesAndTinyDatabases) {
  for (int leaf : {1, 16, 40, 200})
    for (int64_t rows : {1, 15, 16, 17, 100, 1000}) {
      const VectorSource s(make_random(rows, 10, 3u + static_cast<uint32_t>(rows), 500.0f), 10);
      compare(s, {1, 5, 64, 2000}, 6, 20.0f, "leaf " + std::to_string(leaf) + " rows " + std::to_string(rows),
              nullptr, leaf);
    }
}

// Integer coordinates on a 3-value grid: most rows coincide with others, so the k-th place
// is a tie among many rows and the smaller rows must win, as in the reference.
TEST(QuantisedKnnIndex, DuplicatesAndTies) {
  const VectorSource s(make_random(5000, 4, 5, 0.0f, 3), 4);
  compare(s, {1, 7, 100, 999}, 15, 0.3f, "grid");
  // Every row the same point: one leaf that holds everything.
  const VectorSource same(std::vector<float>(static_cast<size_t>(700 * 3), 1.5f), 3);
  compare(same, {1, 50, 700}, 3, 0.1f, "identical rows");
}

TEST(QuantisedKnnIndex, ExclusionsNeverUseUpK) {
  const VectorSource s(make_random(4000, 10, 9, 300.0f), 10);
  qi::RowRanges ex;
  ex.add(0, 500);
  ex.add(1200, 2600);
  ex.add(3999, 4000);
  compare(s, {1, 32, 256, 3000}, 15, 10.0f, "excluded", &ex);
}

// NaN rows are never returned (their exact distance is NaN), infinite ones only when k reaches
// them, as in the reference; a NaN query finds nothing.
TEST(QuantisedKnnIndex, NonFiniteRowsAndQueries) {
  std::vector<float> v = make_random(600, 5, 13, 50.0f);
  for (int j = 0; j < 5; ++j) v[static_cast<size_t>(10 * 5 + j)] = NAN;
  v[static_cast<size_t>(20 * 5 + 2)] = INFINITY;
  v[static_cast<size_t>(30 * 5 + 1)] = -INFINITY;
  const VectorSource s(v, 5);
  const qi::QuantisedKnnIndex index(s);
  const std::vector<float> q(5, 1.0f);
  const auto all = index.knn(q.data(), 1000);
  ASSERT_EQ(all.size(), 599u);  // every row but the NaN one
  for (const auto& n : all) EXPECT_NE(n.row, 10);
  EXPECT_TRUE(std::isinf(all.back().distance));
  // brute_force_knn ranks NaN rows (the index never does): the reference skips row 10.
  qi::RowRanges nan_row;
  nan_row.add(10, 11);
  const auto want = qi::brute_force_knn(s.data(), s.rows(), 5, q.data(), 100, &nan_row);
  expect_same(index.knn(q.data(), 100), want, "finite top 100");
  const std::vector<float> nan_query(5, NAN);
  EXPECT_TRUE(index.knn(nan_query.data(), 5).empty());
}

TEST(QuantisedKnnIndex, EverySimdLevelAndBatches) {
  const VectorSource s(make_random(20000, 10, 17, 400.0f), 10);
  const qi::QuantisedKnnIndex index(s);
  const std::vector<float> queries = make_queries(s, 64, 5.0f, 3);
  std::vector<std::vector<qi::Neighbour>> want(64);
  for (int q = 0; q < 64; ++q)
    want[static_cast<size_t>(q)] = qi::brute_force_knn(s.data(), s.rows(), 10, queries.data() + q * 10, 256);
  const int previous = qi::detail::set_simd_cap_for_testing(0);
  for (int level = 0; level <= 2; ++level) {
    qi::detail::set_simd_cap_for_testing(level);
    for (int q = 0; q < 64; ++q)
      expect_same(index.knn(queries.data() + q * 10, 256), want[static_cast<size_t>(q)],
                  "simd " + std::to_string(level) + " query " + std::to_string(q));
  }
  qi::detail::set_simd_cap_for_testing(previous);
  for (int threads : {1, 2, 3}) {
    std::vector<std::vector<qi::Neighbour>> got;
    index.knn_batch(queries.data(), 64, 256, got, nullptr, threads);
    ASSERT_EQ(got.size(), 64u);
    for (int q = 0; q < 64; ++q)
      expect_same(got[static_cast<size_t>(q)], want[static_cast<size_t>(q)],
                  "batch query " + std::to_string(q));
  }
  // The re-rank reads a few candidates per neighbour, not the database.
  EXPECT_GT(index.exact_reads(), 0);
  EXPECT_LT(index.exact_reads(), int64_t{64} * 6 * 256 * 20);
}

TEST(QuantisedKnnIndex, MemoryIsCodesRowMapAndNodes) {
  const VectorSource s(make_random(16000, 10, 19, 400.0f), 10);
  const qi::QuantisedKnnIndex index(s);
  const double per_row = static_cast<double>(index.memory_bytes()) / 16000.0;
  EXPECT_GE(per_row, 24.0);  // 20 B of codes + 4 B of row map
  EXPECT_LT(per_row, 26.5);  // + about 1 B of nodes at leaf 64
  EXPECT_GT(index.step(), 0.0f);
  EXPECT_LE(index.step() * 32767.0f, 400.0f * 7.0f);
}

TEST(QuantisedKnnIndex, BadArguments) {
  const VectorSource s(make_random(100, 3, 1, 1.0f), 3);
  qi::QuantisedIndexOptions o;
  o.leaf_size = 0;
  EXPECT_THROW(qi::QuantisedKnnIndex(s, o), quadmotion::InvalidArgument);
  const qi::QuantisedKnnIndex index(s);
  const std::vector<float> q(3, 0.0f);
  EXPECT_THROW(index.knn(q.data(), 0), quadmotion::InvalidArgument);
  const VectorSource empty(std::vector<float>{}, 3);
  const qi::QuantisedKnnIndex none(empty);
  EXPECT_TRUE(none.knn(q.data(), 4).empty());
  const qi::QuantisedKnnIndex blank;
  EXPECT_EQ(blank.rows(), 0);
  EXPECT_TRUE(blank.knn(q.data(), 4).empty());
}
