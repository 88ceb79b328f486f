#include "rarbot/runtime/feature_index.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <thread>
#include <vector>

namespace rarbot::runtime {
namespace {

RowMajorMatrixXf RandomFeatures(int n, int d, unsigned seed) {
  std::mt19937 gen(seed);
  std::normal_distribution<float> g;
  RowMajorMatrixXf f(n, d);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < d; ++j) f(i, j) = g(gen);
  return f;
}

// Brute force: cosine of every row, computed independently in double, sorted.
std::vector<int> BruteForceTopK(const RowMajorMatrixXf& raw, const std::vector<float>& q, int k) {
  std::vector<double> score(static_cast<std::size_t>(raw.rows()));
  double qn = 0;
  for (float v : q) qn += double(v) * v;
  for (int i = 0; i < raw.rows(); ++i) {
    double dot = 0, rn = 0;
    for (int j = 0; j < raw.cols(); ++j) {
      dot += double(raw(i, j)) * q[static_cast<std::size_t>(j)];
      rn += double(raw(i, j)) * raw(i, j);
    }
    score[static_cast<std::size_t>(i)] = dot / std::sqrt(rn * qn);
  }
  std::vector<int> order(score.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return score[size_t(a)] > score[size_t(b)]; });
  order.resize(static_cast<std::size_t>(k));
  return order;
}

class TopK : public ::testing::TestWithParam<int> {};

TEST_P(TopK, MatchesBruteForce) {
  const int k = GetParam();
  const int n = 2000, d = 64;
  RowMajorMatrixXf raw = RandomFeatures(n, d, 7);
  std::vector<int> row_demo(n);
  for (int i = 0; i < n; ++i) row_demo[size_t(i)] = i / 10;
  ExactCosineIndex index(raw, row_demo);
  ASSERT_EQ(index.Size(), n);
  ASSERT_EQ(index.Dim(), d);
  std::mt19937 gen(3);
  std::normal_distribution<float> g;
  std::vector<SearchHit> hits(size_t(k) + 5);
  for (int trial = 0; trial < 10; ++trial) {
    std::vector<float> q(d);
    for (auto& v : q) v = g(gen) * 3.0f;  // not normalised on purpose
    const int got = index.Search(q, k, hits);
    ASSERT_EQ(got, k);
    const auto expected = BruteForceTopK(raw, q, k);
    for (int i = 0; i < k; ++i) {
      EXPECT_EQ(hits[size_t(i)].row, expected[size_t(i)]) << "rank " << i << " trial " << trial;
      EXPECT_EQ(hits[size_t(i)].demo, expected[size_t(i)] / 10);
      if (i > 0) {
        EXPECT_GE(hits[size_t(i - 1)].score, hits[size_t(i)].score);
      }
    }
    EXPECT_LE(hits[0].score, 1.0001f);
  }
}

// k = 1 (argmax), small k (insertion) and large k (partial sort) take different paths.
INSTANTIATE_TEST_SUITE_P(Paths, TopK, ::testing::Values(1, 5, 32, 100));

TEST(ExactCosineIndex, QueryEqualToARowFindsItWithScoreOne) {
  RowMajorMatrixXf raw = RandomFeatures(50, 16, 1);
  ExactCosineIndex index(raw, std::vector<int>(50, 0));
  std::vector<float> q(raw.row(17).data(), raw.row(17).data() + 16);
  SearchHit hit;
  ASSERT_EQ(index.Search(q, 1, std::span<SearchHit>(&hit, 1)), 1);
  EXPECT_EQ(hit.row, 17);
  EXPECT_NEAR(hit.score, 1.0f, 1e-5f);
}

// Threads searching one index at once (as Python threads do through the binding, which releases
// the GIL) get what a lone search gets. Each k takes its own selection path; the rows are more
// than one block of scores, so the per-block merge is exercised too.
TEST(ExactCosineIndex, ConcurrentSearchesMatchALoneSearch) {
  const int n = 3000, d = 48, queries = 24, threads = 4, rounds = 40;
  std::vector<int> row_demo(n);
  for (int i = 0; i < n; ++i) row_demo[size_t(i)] = i / 7;
  const ExactCosineIndex index(RandomFeatures(n, d, 11), row_demo);
  const RowMajorMatrixXf q = RandomFeatures(queries, d, 12);
  const std::vector<int> ks = {1, 5, 100};
  // expected[kk][query]: the hits of a search on this thread alone.
  std::vector<std::vector<std::vector<SearchHit>>> expected(ks.size());
  for (size_t kk = 0; kk < ks.size(); ++kk) {
    for (int j = 0; j < queries; ++j) {
      std::vector<SearchHit> hits(size_t(ks[kk]));
      ASSERT_EQ(index.Search({q.row(j).data(), size_t(d)}, ks[kk], hits), ks[kk]);
      expected[kk].push_back(hits);
    }
  }
  std::vector<int> mismatches(threads, 0);
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      std::vector<SearchHit> hits(100);
      for (int r = 0; r < rounds; ++r) {
        for (int j = 0; j < queries; ++j) {
          // Threads start at different queries and k, so they race on different work.
          const int jj = (j + t * 5) % queries;
          const size_t kk = size_t(r + t + j) % ks.size();
          const int got = index.Search({q.row(jj).data(), size_t(d)}, ks[kk], hits);
          bool same = got == ks[kk];
          for (int i = 0; same && i < got; ++i) {
            const SearchHit& a = hits[size_t(i)];
            const SearchHit& b = expected[kk][size_t(jj)][size_t(i)];
            same = a.row == b.row && a.demo == b.demo && a.score == b.score;
          }
          if (!same) ++mismatches[size_t(t)];
        }
      }
    });
  }
  for (auto& th : pool) th.join();
  for (int t = 0; t < threads; ++t)
    EXPECT_EQ(mismatches[size_t(t)], 0) << "thread " << t << " of " << rounds * queries;
}

TEST(ExactCosineIndex, KLargerThanSizeReturnsAllRows) {
  ExactCosineIndex index(RandomFeatures(3, 4, 2), {0, 1, 2});
  std::vector<SearchHit> hits(10);
  EXPECT_EQ(index.Search(std::vector<float>{1, 0, 0, 0}, 10, hits), 3);
}

// Retrieval restricted to some demos (the robot's state): the subset's hits are the full index's
// best rows among the kept demos, with the full index's demo numbers.
TEST(ExactCosineIndex, SubsetSearchesOnlyTheKeptDemosRows) {
  const int n = 300, d = 16;
  std::vector<int> row_demo(n);
  for (int i = 0; i < n; ++i) row_demo[size_t(i)] = i % 6;
  const RowMajorMatrixXf raw = RandomFeatures(n, d, 5);
  ExactCosineIndex index(raw, row_demo);
  const std::vector<bool> keep{false, true, false, true, true, false};
  const auto sub = index.Subset(keep);
  EXPECT_EQ(sub->Size(), n / 2);
  const RowMajorMatrixXf q = RandomFeatures(20, d, 6);
  std::vector<SearchHit> all(static_cast<size_t>(n)), got(5);
  for (int j = 0; j < q.rows(); ++j) {
    const std::span<const float> query(q.row(j).data(), size_t(d));
    ASSERT_EQ(sub->Search(query, 5, got), 5);
    index.Search(query, n, all);
    std::vector<SearchHit> expected;
    for (const SearchHit& h : all)
      if (keep[size_t(h.demo)] && expected.size() < 5) expected.push_back(h);
    for (int i = 0; i < 5; ++i) {
      EXPECT_EQ(got[size_t(i)].demo, expected[size_t(i)].demo) << "query " << j << " rank " << i;
      EXPECT_NEAR(got[size_t(i)].score, expected[size_t(i)].score, 1e-5f);
    }
  }
  EXPECT_THROW(index.Subset(std::vector<bool>(6, false)), std::invalid_argument);  // no row
  EXPECT_THROW(index.Subset({true, true}), std::invalid_argument);  // demo 2..5 not covered
}

TEST(ExactCosineIndex, RejectsBadInput) {
  EXPECT_THROW(ExactCosineIndex(RandomFeatures(3, 4, 2), {0, 1}),
               std::invalid_argument);  // row_demo size
  RowMajorMatrixXf zero = RandomFeatures(3, 4, 2);
  zero.row(1).setZero();
  EXPECT_THROW(ExactCosineIndex(zero, {0, 1, 2}), std::invalid_argument);
  ExactCosineIndex index(RandomFeatures(3, 4, 2), {0, 1, 2});
  std::vector<SearchHit> hits(1);
  EXPECT_THROW(index.Search(std::vector<float>{1, 0, 0}, 1, hits), std::invalid_argument);  // dim
  EXPECT_THROW(index.Search(std::vector<float>{0, 0, 0, 0}, 1, hits),
               std::invalid_argument);  // zero query
}

}  // namespace
}  // namespace rarbot::runtime
