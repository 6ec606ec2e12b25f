// The kd-tree and the brute-force scan against the obvious reference: every row's
// distance, sorted by (distance, row). Random data in several dimensions, k from 1 to 4096,
// duplicates and ties, k beyond the database, exclusions, and real VHDC features.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "index/neighbours.hpp"
#include "quadmotion/error.hpp"
#include "quadmotion/features.hpp"
#include "quadmotion/index.hpp"
#include "quadmotion/io.hpp"
#include "quadmotion/markerset.hpp"
#include "test_support.hpp"

namespace qi = quadmotion::index;

namespace {

std::vector<float> make_random(int64_t rows, int dim, uint32_t seed, int grid = 0) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal(0.0f, 100.0f);
  std::uniform_int_distribution<int> cell(0, grid > 0 ? grid - 1 : 0);
  std::vector<float> v(static_cast<size_t>(rows * dim));
  // grid > 0: coordinates on a tiny integer grid, so many rows coincide and distances tie.
  for (auto& x : v) x = grid > 0 ? static_cast<float>(cell(rng)) : normal(rng);
  return v;
}

using quadmotion::index::test::expect_same;

void compare_all(const std::vector<float>& data, int64_t rows, int dim, const std::vector<int>& ks,
                 const std::vector<float>& queries, int nq, const qi::RowRanges* excluded = nullptr) {
  // kAuto with a row threshold above the database: the scan over the kd-tree's blocks.
  for (qi::IndexMethod method : {qi::IndexMethod::kKdTree, qi::IndexMethod::kBruteForce,
                                 qi::IndexMethod::kNanoflann, qi::IndexMethod::kAuto}) {
    for (int leaf : {1, 16, 40, 64}) {
      if (method == qi::IndexMethod::kBruteForce && leaf != 16) continue;
      qi::IndexOptions o;
      o.method = method;
      o.leaf_size = leaf;
      if (method == qi::IndexMethod::kAuto) o.brute_force_max_rows = rows;
      qi::KnnIndex index(data.data(), rows, dim, o);
      if (method == qi::IndexMethod::kAuto && rows > 0) {
        EXPECT_EQ(index.method(), qi::IndexMethod::kKdTree);
        EXPECT_EQ(index.method_for(1), qi::IndexMethod::kBruteForce);
      } else {
        EXPECT_EQ(index.method(), method);
      }
      for (int k : ks) {
        for (int q = 0; q < nq; ++q) {
          const float* qp = queries.data() + q * dim;
          const auto want = qi::brute_force_knn(data.data(), rows, dim, qp, k, excluded);
          expect_same(index.knn(qp, k, excluded), want,
                      "dim " + std::to_string(dim) + " k " + std::to_string(k) + " leaf " +
                          std::to_string(leaf) +
                          (method == qi::IndexMethod::kKdTree      ? " tree"
                           : method == qi::IndexMethod::kNanoflann ? " nanoflann"
                           : method == qi::IndexMethod::kAuto      ? " scan over tree blocks"
                                                                   : " brute") +
                          " query " + std::to_string(q));
        }
      }
    }
  }
}

}  // namespace

TEST(SquaredDistance, MatchesDoublePrecision) {
  const auto a = make_random(1, 15, 1), b = make_random(1, 15, 2);
  double want = 0;
  for (int d = 0; d < 15; ++d) want += (double(a[d]) - b[d]) * (double(a[d]) - b[d]);
  EXPECT_NEAR(qi::squared_distance(a.data(), b.data(), 15), want, want * 1e-6);
  EXPECT_EQ(qi::squared_distance(a.data(), a.data(), 15), 0.0f);
}

TEST(BruteForceReference, SortedByDistanceThenRow) {
  // Rows 0..3 at distances 2, 1, 1, 0 from the origin: order 3, 1, 2, 0.
  const std::vector<float> data = {2, 0, 0, 1, -1, 0, 0, 0};
  const float q[2] = {0, 0};
  const auto r = qi::brute_force_knn(data.data(), 4, 2, q, 10);
  ASSERT_EQ(r.size(), 4u);
  EXPECT_EQ(r[0].row, 3);
  EXPECT_EQ(r[1].row, 1);
  EXPECT_EQ(r[2].row, 2);
  EXPECT_EQ(r[3].row, 0);
  EXPECT_FLOAT_EQ(r[3].distance, 2.0f);  // not squared
}

TEST(KnnIndex, RandomDataAllDimensionsAndK) {
  const int64_t rows = 5000;
  for (int dim : {2, 3, 15, 30}) {
    const auto data = make_random(rows, dim, 10 + dim);
    // Queries: some database rows themselves (distance 0) and fresh points.
    auto queries = make_random(6, dim, 99 + dim);
    queries.insert(queries.end(), data.begin() + 17 * dim, data.begin() + 18 * dim);
    compare_all(data, rows, dim, {1, 2, 7, 64, 256, 1000, 4096}, queries, 7);
  }
}

TEST(KnnIndex, DuplicatesAndTiesAreDeterministic) {
  // 3000 rows on a 4 x 4 x 4 grid: every point has ~47 copies, every distance ties.
  const int64_t rows = 3000;
  const int dim = 3;
  const auto data = make_random(rows, dim, 5, 4);
  const std::vector<float> queries = {0, 0, 0, 1.5f, 1.5f, 1.5f, 3, 0, 2, 1, 1, 1};
  compare_all(data, rows, dim, {1, 5, 47, 48, 300, 2999}, queries, 4);
  // Ties come out in row order: all rows equal to the query at distance 0, ascending.
  qi::KnnIndex tree(data.data(), rows, dim, {qi::IndexMethod::kKdTree, 8, 0});
  const auto r = tree.knn(queries.data(), 5);
  for (size_t i = 0; i + 1 < r.size(); ++i)
    if (r[i].distance == r[i + 1].distance) {
      EXPECT_LT(r[i].row, r[i + 1].row);
    }
  // And all rows identical: the k smallest rows.
  const std::vector<float> same(300, 7.0f);
  qi::KnnIndex flat(same.data(), 100, 3, {qi::IndexMethod::kKdTree, 4, 0});
  const float q[3] = {7, 7, 8};
  const auto s = flat.knn(q, 10);
  ASSERT_EQ(s.size(), 10u);
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(s[i].row, i);
    EXPECT_EQ(s[i].distance, 1.0f);
  }
}

TEST(KnnIndex, KLargerThanDatabaseReturnsAllRows) {
  const auto data = make_random(50, 15, 3);
  const auto q = make_random(1, 15, 4);
  for (auto method : {qi::IndexMethod::kKdTree, qi::IndexMethod::kBruteForce, qi::IndexMethod::kNanoflann}) {
    qi::KnnIndex index(data.data(), 50, 15, {method, 16, 4096});
    const auto r = index.knn(q.data(), 4096);
    ASSERT_EQ(r.size(), 50u);
    expect_same(r, qi::brute_force_knn(data.data(), 50, 15, q.data(), 50), "all rows");
  }
  compare_all(data, 50, 15, {49, 50, 51, 4096}, q, 1);
}

TEST(KnnIndex, EmptyDatabaseAndBadArguments) {
  qi::KnnIndex empty(nullptr, 0, 15);
  const float q[15] = {};
  EXPECT_TRUE(empty.knn(q, 5).empty());
  const auto data = make_random(10, 15, 1);
  qi::KnnIndex index(data.data(), 10, 15);
  EXPECT_THROW(index.knn(q, 0), quadmotion::InvalidArgument);
  EXPECT_THROW(qi::KnnIndex(data.data(), 10, 0), quadmotion::InvalidArgument);
  EXPECT_THROW(qi::KnnIndex(data.data(), 10, 15, {qi::IndexMethod::kKdTree, 0, 0}),
               quadmotion::InvalidArgument);
}

// The default rule (by rows, k and dimension): small k searches the tree, large k on small
// databases scans, large databases always search the tree; answers exact either way,
// including exclusions (the scan over the tree's blocks maps excluded rows to positions).
TEST(KnnIndex, AutoDefaultChoosesByRowsAndKAndIsExact) {
  const auto data = make_random(9000, 15, 9);
  const qi::KnnIndex index(data.data(), 9000, 15);
  EXPECT_EQ(index.method(), qi::IndexMethod::kKdTree);
  EXPECT_EQ(index.method_for(1), qi::IndexMethod::kKdTree);
  EXPECT_EQ(index.method_for(16), qi::IndexMethod::kKdTree);
  EXPECT_EQ(index.method_for(256), qi::IndexMethod::kBruteForce);
  EXPECT_FALSE(qi::scan_is_faster(1000000, 15, 256));
  EXPECT_FALSE(qi::scan_is_faster(36000, 30, 256));
  EXPECT_TRUE(qi::scan_is_faster(36000, 10, 256));
  for (int64_t rows : {1000, 9000, 36000, 131072})
    for (int dim : {10, 15, 30})
      for (int k = 2; k <= 4096; k *= 2)  // monotone: a larger k never turns a scan into a tree search
        if (qi::scan_is_faster(rows, dim, k / 2)) {
          EXPECT_TRUE(qi::scan_is_faster(rows, dim, k));
        }
  const auto queries = make_random(6, 15, 10);
  qi::RowRanges ex;
  ex.add(100, 2100);
  ex.add(5000, 5001);
  for (int k : {1, 16, 64, 256, 1000})
    for (const qi::RowRanges* e :
         {static_cast<const qi::RowRanges*>(nullptr), static_cast<const qi::RowRanges*>(&ex)})
      for (int q = 0; q < 6; ++q)
        expect_same(index.knn(queries.data() + q * 15, k, e),
                    qi::brute_force_knn(data.data(), 9000, 15, queries.data() + q * 15, k, e),
                    "auto k " + std::to_string(k) + " query " + std::to_string(q));
}

// An index built over a moved-in vector answers like one over a pointer, reads its rows
// back, and leaves the vector empty; values that are not whole rows are refused.
TEST(KnnIndex, BuiltFromAMovedVectorEqualsBuiltFromAPointer) {
  const int64_t rows = 5000;
  const auto data = make_random(rows, 10, 41);
  const auto queries = make_random(4, 10, 42);
  for (qi::IndexMethod method : {qi::IndexMethod::kAuto, qi::IndexMethod::kKdTree,
                                 qi::IndexMethod::kBruteForce, qi::IndexMethod::kNanoflann}) {
    qi::IndexOptions o;
    o.method = method;
    const qi::KnnIndex by_pointer(data.data(), rows, 10, o);
    std::vector<float> moved = data;
    const qi::KnnIndex by_vector(std::move(moved), 10, o);
    EXPECT_TRUE(moved.empty());
    ASSERT_EQ(by_vector.rows(), rows);
    EXPECT_EQ(by_vector.method(), by_pointer.method());
    for (int k : {1, 16, 256})
      for (int q = 0; q < 4; ++q)
        expect_same(by_vector.knn(queries.data() + q * 10, k), by_pointer.knn(queries.data() + q * 10, k),
                    "moved vector k " + std::to_string(k));
    float row[10];
    by_vector.point(1234, row);
    for (int j = 0; j < 10; ++j) EXPECT_EQ(row[j], data[1234 * 10 + j]);
  }
  EXPECT_THROW(qi::KnnIndex(std::vector<float>(25), 10), quadmotion::InvalidArgument);
  EXPECT_EQ(qi::KnnIndex(std::vector<float>(), 10).rows(), 0);
}

TEST(KnnIndex, AutoWithAFixedRowThresholdScansSmallDatabases) {
  const auto data = make_random(5000, 15, 8);
  const qi::KnnIndex large(data.data(), 5000, 15, {qi::IndexMethod::kAuto, 16, 4096});
  const qi::KnnIndex small(data.data(), 4096, 15, {qi::IndexMethod::kAuto, 16, 4096});
  EXPECT_EQ(large.method(), qi::IndexMethod::kKdTree);
  EXPECT_EQ(small.method(), qi::IndexMethod::kKdTree);  // kAuto always builds the tree
  for (int k : {1, 16, 256}) {
    EXPECT_EQ(large.method_for(k), qi::IndexMethod::kKdTree);
    EXPECT_EQ(small.method_for(k), qi::IndexMethod::kBruteForce);
  }
  EXPECT_FALSE((qi::IndexOptions{qi::IndexMethod::kAuto, 16, -2}.IsValid(nullptr)));
}

// The scan takes its candidate threshold from a strided sample of the distances. Rows where
// the sample is close to the query and everything else far make the sample's threshold pass
// far fewer than k rows: the scan must notice and fall back to taking every row, and still
// give the exact answer; with the sampled rows far and the rest close it passes many.
TEST(KnnIndex, ScanThresholdFromAnUnluckySampleIsStillExact) {
  const int64_t rows = 10000;
  const int dim = 3;
  const int k = 256;
  const int64_t stride = rows / 512;  // the scan's sampling stride for k = 256
  for (bool sampled_close : {true, false}) {
    std::vector<float> data(static_cast<size_t>(rows * dim));
    for (int64_t r = 0; r < rows; ++r) {
      const bool sampled = r % stride == 0;
      const float x =
          sampled == sampled_close ? static_cast<float>(r / stride) : 1e5f + static_cast<float>(r);
      data[static_cast<size_t>(r * dim)] = x;
    }
    const std::vector<float> q = {0.0f, 0.0f, 0.0f};
    qi::IndexOptions o;
    o.method = qi::IndexMethod::kBruteForce;
    qi::KnnIndex index(data.data(), rows, dim, o);
    for (int kk : {1, 64, k, 1000})
      expect_same(index.knn(q.data(), kk), qi::brute_force_knn(data.data(), rows, dim, q.data(), kk),
                  std::string(sampled_close ? "sample close" : "sample far") + " k " + std::to_string(kk));
  }
}

TEST(KnnIndex, NanQueryFindsNothing) {
  const auto data = make_random(3000, 15, 10);
  std::vector<float> q(15, 0.0f);
  q[3] = std::nanf("");
  for (qi::IndexMethod m :
       {qi::IndexMethod::kBruteForce, qi::IndexMethod::kKdTree, qi::IndexMethod::kNanoflann}) {
    qi::IndexOptions o;
    o.method = m;
    EXPECT_TRUE(qi::KnnIndex(data.data(), 3000, 15, o).knn(q.data(), 10).empty());
  }
}

TEST(KnnIndex, ExcludedRowsNeverReturnedAndKStillFilled) {
  const int64_t rows = 4000;
  const auto data = make_random(rows, 15, 21);
  qi::RowRanges ex;
  ex.add(0, 100);
  ex.add(1500, 2600);
  ex.add(2590, 2700);  // merges with the previous range
  ex.add(3999, 4000);
  ASSERT_EQ(ex.ranges.size(), 3u);
  EXPECT_TRUE(ex.contains(0));
  EXPECT_TRUE(ex.contains(2650));
  EXPECT_FALSE(ex.contains(2700));
  EXPECT_FALSE(ex.contains(100));
  std::vector<float> queries(data.begin() + 2000 * 15, data.begin() + 2001 * 15);  // an excluded row
  const auto fresh = make_random(2, 15, 22);
  queries.insert(queries.end(), fresh.begin(), fresh.end());
  compare_all(data, rows, 15, {1, 256, 3000}, queries, 3, &ex);
  qi::KnnIndex index(data.data(), rows, 15, {qi::IndexMethod::kKdTree, 16, 0});
  const auto r = index.knn(queries.data(), 256, &ex);
  ASSERT_EQ(r.size(), 256u);
  for (const auto& n : r) EXPECT_FALSE(ex.contains(n.row));
  EXPECT_GT(r[0].distance, 0.0f);  // the query row itself is excluded
  EXPECT_EQ(index.knn(queries.data(), 5000, &ex).size(), static_cast<size_t>(rows - 100 - 1200 - 1));
}

TEST(KnnIndex, BatchEqualsSingleQueries) {
  const auto data = make_random(6000, 15, 31);
  const auto queries = make_random(20, 15, 32);
  qi::KnnIndex index(data.data(), 6000, 15);
  const auto batch = index.knn_batch(queries.data(), 20, 256);
  ASSERT_EQ(batch.size(), 20u);
  for (int i = 0; i < 20; ++i) expect_same(batch[i], index.knn(queries.data() + i * 15, 256), "batch");
}

// The threaded batch: every method, 1 to 3 threads and one per core, with and without
// exclusions, a batch that is not a multiple of the chunk size; every answer equals the
// single query's, in the query's slot.
TEST(KnnIndex, ThreadedBatchEqualsSingleQueriesForEveryMethod) {
  const int64_t rows = 20000;
  const int nq = 1003;
  const auto data = make_random(rows, 15, 33);
  auto queries = make_random(nq, 15, 34);
  std::copy_n(data.begin() + 700 * 15, 15, queries.begin() + 5 * 15);  // a database row
  qi::RowRanges ex;
  ex.add(600, 900);
  for (qi::IndexMethod method :
       {qi::IndexMethod::kKdTree, qi::IndexMethod::kBruteForce, qi::IndexMethod::kNanoflann}) {
    qi::IndexOptions o;
    o.method = method;
    const qi::KnnIndex index(data.data(), rows, 15, o);
    for (const qi::RowRanges* excluded :
         {static_cast<const qi::RowRanges*>(nullptr), static_cast<const qi::RowRanges*>(&ex)}) {
      std::vector<std::vector<qi::Neighbour>> want(nq);
      for (int i = 0; i < nq; ++i) want[i] = index.knn(queries.data() + i * 15, 64, excluded);
      for (int threads : {1, 2, 3, 0}) {
        const auto got = index.knn_batch(queries.data(), nq, 64, excluded, threads);
        ASSERT_EQ(got.size(), static_cast<size_t>(nq));
        for (int i = 0; i < nq; ++i)
          expect_same(got[i], want[i], "threads " + std::to_string(threads) + " query " + std::to_string(i));
      }
    }
    // Into reused results: a previous, larger batch's vectors are resized and overwritten.
    std::vector<std::vector<qi::Neighbour>> reused;
    index.knn_batch(queries.data(), nq, 16, reused, nullptr, 2);
    index.knn_batch(queries.data(), 40, 64, reused, &ex, 2);
    ASSERT_EQ(reused.size(), 40u);
    for (int i = 0; i < 40; ++i)
      expect_same(reused[i], index.knn(queries.data() + i * 15, 64, &ex), "reused " + std::to_string(i));
    EXPECT_EQ(index.knn_batch(queries.data(), 5, 64, nullptr, 2)[4].size(), 64u);
    EXPECT_TRUE(index.knn_batch(queries.data(), 0, 64).empty());
    EXPECT_THROW(index.knn_batch(queries.data(), 100, 0, nullptr, 2), quadmotion::InvalidArgument);
  }
}

TEST(KnnIndex, RealVhdcFeaturesMatchBruteForce) {
  QM_SHARED_OR_SKIP(dir, "horse-vhdc");
  // Every trial of session M1 (60 Hz), pos and vel features, one database.
  std::vector<quadmotion::Motion> motions;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().filename().string().find("_M1_") != std::string::npos && e.path().extension() == ".csv")
      motions.push_back(quadmotion::io::read_marker_csv(e.path()));
  ASSERT_EQ(motions.size(), 6u);
  const auto& set = quadmotion::builtin_markerset("horse-vhdc");
  for (auto fs : {quadmotion::features::FeatureSet::kPos, quadmotion::features::FeatureSet::kVel}) {
    quadmotion::features::FeatureOptions fo;
    fo.set = fs;
    const auto fdb = quadmotion::features::build_feature_database(motions, set, fo);
    ASSERT_EQ(fdb.rows(), 3600);
    qi::KnnIndex tree(fdb.values().data(), fdb.rows(), fdb.dim(), {qi::IndexMethod::kKdTree, 16, 0});
    qi::KnnIndex brute(fdb.values().data(), fdb.rows(), fdb.dim(), {qi::IndexMethod::kBruteForce, 16, 0});
    for (int64_t r = 0; r < fdb.rows(); r += 97) {
      const auto want = qi::brute_force_knn(fdb.values().data(), fdb.rows(), fdb.dim(), fdb.row(r), 256);
      expect_same(tree.knn(fdb.row(r), 256), want, "vhdc tree row " + std::to_string(r));
      expect_same(brute.knn(fdb.row(r), 256), want, "vhdc brute row " + std::to_string(r));
      EXPECT_EQ(want[0].distance, 0.0f);
    }
  }
}

// A KnnIndex is moved into containers and structs (evaluation, recognition): the moved-to
// index must answer exactly like the original, for both methods.
TEST(KnnIndex, MoveConstructionAndAssignmentKeepResults) {
  const auto data = make_random(6000, 15, 41);
  const auto queries = make_random(5, 15, 42);
  for (qi::IndexMethod method :
       {qi::IndexMethod::kKdTree, qi::IndexMethod::kBruteForce, qi::IndexMethod::kNanoflann}) {
    qi::IndexOptions o;
    o.method = method;
    qi::KnnIndex original(data.data(), 6000, 15, o);
    std::vector<std::vector<qi::Neighbour>> want;
    for (int q = 0; q < 5; ++q) want.push_back(original.knn(queries.data() + q * 15, 64));
    qi::KnnIndex moved(std::move(original));
    qi::KnnIndex assigned;
    assigned = std::move(moved);
    std::vector<qi::KnnIndex> many;
    many.push_back(std::move(assigned));
    many.emplace_back(data.data(), 100, 15, o);  // reallocation moves the first one again
    for (int q = 0; q < 5; ++q) expect_same(many[0].knn(queries.data() + q * 15, 64), want[q], "moved");
  }
}

// The kd-tree and the scan keep their own copy of the rows: point() gives every row back
// exactly, and the index still answers exactly after the caller's data is gone.
TEST(KnnIndex, PointReadsRowsBackAndDataMayBeFreed) {
  const int64_t rows = 5003;  // not a multiple of the 16-row block
  for (int dim : {1, 10, 15}) {
    auto data = make_random(rows, dim, 77 + dim);
    const auto queries = make_random(4, dim, 78);
    for (qi::IndexMethod method : {qi::IndexMethod::kKdTree, qi::IndexMethod::kBruteForce}) {
      auto copy = data;
      qi::IndexOptions o;
      o.method = method;
      qi::KnnIndex index(copy.data(), rows, dim, o);
      std::fill(copy.begin(), copy.end(), 1e9f);  // the caller reuses its buffer
      copy.clear();
      copy.shrink_to_fit();
      std::vector<float> p(static_cast<size_t>(dim));
      for (int64_t r = 0; r < rows; ++r) {
        index.point(r, p.data());
        for (int d = 0; d < dim; ++d)
          ASSERT_EQ(p[static_cast<size_t>(d)], data[static_cast<size_t>(r * dim + d)]);
      }
      for (int q = 0; q < 4; ++q) {
        const float* qp = queries.data() + q * dim;
        expect_same(index.knn(qp, 100), qi::brute_force_knn(data.data(), rows, dim, qp, 100), "freed data");
      }
      EXPECT_THROW(index.point(rows, p.data()), quadmotion::InvalidArgument);
      EXPECT_THROW(index.point(-1, p.data()), quadmotion::InvalidArgument);
    }
  }
}

// Many duplicates (a database of a few distinct poses): median splits stay balanced and the
// answers exact, ties in row order.
TEST(KnnIndex, KdTreeWithHeavyDuplicatesIsExact) {
  const int64_t rows = 20000;
  const auto base = make_random(7, 10, 91);
  std::vector<float> data(static_cast<size_t>(rows * 10));
  for (int64_t r = 0; r < rows; ++r) std::copy_n(base.data() + (r % 7) * 10, 10, data.data() + r * 10);
  for (auto method : {qi::IndexMethod::kKdTree, qi::IndexMethod::kBruteForce}) {
    // The scan: its candidates fall in 7 buckets of ~2,857 pairs each (the select-then-sort path).
    qi::KnnIndex index(data.data(), rows, 10, {method, 16, 0});
    for (int q = 0; q < 7; ++q) {
      for (int k : {1, 256, 3000}) {
        const auto want = qi::brute_force_knn(data.data(), rows, 10, base.data() + q * 10, k);
        expect_same(index.knn(base.data() + q * 10, k), want, "duplicates k " + std::to_string(k));
      }
    }
  }
}

// Every kernel level (scalar, AVX2, AVX-512 as far as the CPU has them) gives the same
// answers: distances of the scan and of the kd-tree leaves, the scan's candidate collection
// (branch-free scalar, movemask, in-register compress), with ties, exclusions and k > rows.
TEST(KnnIndex, EverySimdLevelMatchesBruteForce) {
  const int cpu = qi::detail::simd_level_in_use();
  const int64_t rows = 3001;  // not a multiple of 16: a padded last block
  const auto data = make_random(rows, 15, 51);
  auto queries = make_random(3, 15, 52);
  queries.insert(queries.end(), data.begin() + 1234 * 15, data.begin() + 1235 * 15);
  const auto grid = make_random(2000, 3, 53, 3);  // 27 distinct points: heavy ties
  const std::vector<float> grid_queries = {0, 0, 0, 1, 1, 1, 2, 0.5f, 1};
  qi::RowRanges ex;
  ex.add(100, 900);
  ex.add(2990, 3001);
  for (int level = 0; level <= cpu; ++level) {
    SCOPED_TRACE("simd level " + std::to_string(level));
    qi::detail::set_simd_cap_for_testing(level);
    EXPECT_EQ(qi::detail::simd_level_in_use(), level);
    compare_all(data, rows, 15, {1, 16, 256, 3001, 5000}, queries, 4);
    compare_all(data, rows, 15, {1, 256, 2000}, queries, 4, &ex);
    compare_all(grid, 2000, 3, {1, 74, 75, 256, 1999}, grid_queries, 3);
  }
  qi::detail::set_simd_cap_for_testing(2);
  EXPECT_EQ(qi::detail::simd_level_in_use(), cpu);
}

// Rows with a NaN coordinate have a NaN distance to every query: the scan and the kd-tree
// never return them (whatever k), and rank the other rows exactly.
TEST(KnnIndex, NanRowsAreNeverReturned) {
  const int64_t rows = 4000;
  auto data = make_random(rows, 15, 61);
  qi::RowRanges nan_rows;
  for (int64_t r : {0, 7, 8, 9, 500, 2047, 2048, 3999}) {
    data[static_cast<size_t>(r * 15 + (r % 15))] = std::nanf("");
    nan_rows.add(r, r + 1);
  }
  for (int64_t r = 1000; r < 1100; ++r) data[static_cast<size_t>(r * 15)] = std::nanf("");  // a run
  nan_rows.add(1000, 1100);
  std::vector<float> queries(data.begin() + 10 * 15, data.begin() + 11 * 15);
  const auto fresh = make_random(2, 15, 62);
  queries.insert(queries.end(), fresh.begin(), fresh.end());
  for (auto method : {qi::IndexMethod::kBruteForce, qi::IndexMethod::kKdTree}) {
    qi::IndexOptions o;
    o.method = method;
    qi::KnnIndex index(data.data(), rows, 15, o);
    for (int k : {1, 256, 3891, 3892, 4000}) {
      for (int q = 0; q < 3; ++q) {
        const float* qp = queries.data() + q * 15;
        const auto got = index.knn(qp, k);
        expect_same(got, qi::brute_force_knn(data.data(), rows, 15, qp, k, &nan_rows),
                    "nan rows k " + std::to_string(k));
        EXPECT_EQ(got.size(), static_cast<size_t>(std::min(k, 4000 - 108)));
      }
    }
  }
}

// The scan's second threshold: the sample (one row in `stride`) sees one in 5 (8) of the
// rows near the query, so the first threshold, the sample's j-th (j = 22 here), passes
// about 5 (8) x 23 < k rows and the second, the sample's (4j + 8)-th, about 5 (8) x 97 >= k.
// (ScanThresholdFromAnUnluckySampleIsStillExact covers the last resort, every row.)
TEST(KnnIndex, ScanSecondThresholdIsExact) {
  const int64_t rows = 10000;
  const int dim = 2;
  const int64_t stride = rows / 512;
  for (int near_per_sample : {5, 8}) {
    std::vector<float> data(static_cast<size_t>(rows * dim));
    for (int64_t r = 0; r < rows; ++r) {
      // Rows r with r % stride < near_per_sample lie near the origin in row order, the sampled
      // one of each stride first; the rest far away.
      const int64_t base = r / stride, off = r % stride;
      data[static_cast<size_t>(r * dim)] = off < near_per_sample
                                               ? static_cast<float>(base) + 0.01f * static_cast<float>(off)
                                               : 1e6f + static_cast<float>(r);
    }
    qi::IndexOptions o;
    o.method = qi::IndexMethod::kBruteForce;
    qi::KnnIndex index(data.data(), rows, dim, o);
    const std::vector<float> q = {-1.0f, 0.0f};
    for (int k : {1, 100, 256, 600, 2000})
      expect_same(index.knn(q.data(), k), qi::brute_force_knn(data.data(), rows, dim, q.data(), k),
                  "near per sample " + std::to_string(near_per_sample) + " k " + std::to_string(k));
  }
}
