// The FAISS index against the exact one on the same random features: recall@1, the order and
// values of the top k, and clear errors for bad parameters and inputs.
#include "rarbot/runtime/faiss_index.h"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace rarbot::runtime {
namespace {

RowMajorMatrixXf RandomFeatures(int n, int d, unsigned seed) {
  std::mt19937 gen(seed);
  std::normal_distribution<float> g;
  RowMajorMatrixXf f(n, d);
  for (Eigen::Index i = 0; i < f.size(); ++i) f.data()[i] = g(gen);
  return f;
}

std::vector<int> RowDemo(int n) {
  std::vector<int> r(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) r[static_cast<std::size_t>(i)] = i % 7;
  return r;
}

FaissIndexConfig Hnsw() { return {}; }
FaissIndexConfig Ivf(int nprobe) {
  FaissIndexConfig c;
  c.type = FaissIndexConfig::Type::kIvfFlat;
  c.ivf_nprobe = nprobe;
  return c;
}

// recall@1 of `index` against the exact index over the same rows, on random queries.
double RecallAt1(FeatureIndex& index, ExactCosineIndex& exact, int queries, unsigned seed) {
  const RowMajorMatrixXf q = RandomFeatures(queries, exact.Dim(), seed);
  std::vector<SearchHit> a(1), e(1);
  int agree = 0;
  for (int i = 0; i < queries; ++i) {
    std::span<const float> row(q.row(i).data(), static_cast<std::size_t>(q.cols()));
    EXPECT_EQ(index.Search(row, 1, a), 1);
    exact.Search(row, 1, e);
    agree += a[0].row == e[0].row;
  }
  return double(agree) / queries;
}

class FaissIndexTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!FaissAvailable()) GTEST_SKIP() << "built without FAISS";
  }
  static constexpr int kRows = 5000, kDim = 32;
};

TEST_F(FaissIndexTest, HnswRecallAt1AgainstTheExactIndex) {
  const RowMajorMatrixXf f = RandomFeatures(kRows, kDim, 1);
  FaissIndex index(f, RowDemo(kRows), Hnsw());
  ExactCosineIndex exact(f, RowDemo(kRows));
  EXPECT_EQ(index.Kind(), "faiss_hnsw_flat");
  EXPECT_EQ(index.Size(), kRows);
  EXPECT_EQ(index.Dim(), kDim);
  EXPECT_GE(RecallAt1(index, exact, 300, 2), 0.9);
  index.SetEfSearch(1);  // a beam of one: greedy, worse
  EXPECT_LT(RecallAt1(index, exact, 300, 2), 0.9);
}

// A state-restricted search on a FAISS index is exact over the kept demos' rows.
TEST_F(FaissIndexTest, SubsetIsTheExactIndexOverTheKeptRows) {
  const RowMajorMatrixXf f = RandomFeatures(kRows, kDim, 7);
  const std::vector<bool> keep{true, false, false, true, false, false, true};
  RowMajorMatrixXf kept_rows(0, kDim);
  std::vector<int> kept_demo;
  for (int i = 0; i < kRows; ++i)
    if (keep[size_t(i % 7)]) {
      kept_rows.conservativeResize(kept_rows.rows() + 1, kDim);
      kept_rows.row(kept_rows.rows() - 1) = f.row(i);
      kept_demo.push_back(i % 7);
    }
  ExactCosineIndex expected(kept_rows, kept_demo);
  for (const FaissIndexConfig& c : {Hnsw(), Ivf(4)}) {
    FaissIndex index(f, RowDemo(kRows), c);
    const auto sub = index.Subset(keep);
    EXPECT_EQ(sub->Kind(), "exact_cosine");
    ASSERT_EQ(sub->Size(), expected.Size());
    const RowMajorMatrixXf q = RandomFeatures(50, kDim, 8);
    std::vector<SearchHit> a(1), e(1);
    for (int j = 0; j < q.rows(); ++j) {
      const std::span<const float> row(q.row(j).data(), size_t(kDim));
      sub->Search(row, 1, a);
      expected.Search(row, 1, e);
      EXPECT_EQ(a[0].demo, e[0].demo);
      EXPECT_NEAR(a[0].score, e[0].score, 1e-5f) << index.Kind();
    }
  }
}

TEST_F(FaissIndexTest, IvfRecallAt1AndExactWhenEveryListIsProbed) {
  const RowMajorMatrixXf f = RandomFeatures(kRows, kDim, 3);
  FaissIndex index(f, RowDemo(kRows), Ivf(16));  // nlist = sqrt(5000) = 71
  ExactCosineIndex exact(f, RowDemo(kRows));
  EXPECT_EQ(index.Kind(), "faiss_ivf_flat");
  EXPECT_GE(RecallAt1(index, exact, 300, 4), 0.75);
  index.SetNprobe(71);  // every list: exhaustive
  EXPECT_EQ(RecallAt1(index, exact, 300, 4), 1.0);
}

TEST_F(FaissIndexTest, TopKIsOrderedWithCosineScoresAndDemoTags) {
  const RowMajorMatrixXf f = RandomFeatures(2000, 16, 5);
  for (const FaissIndexConfig& config : {Hnsw(), Ivf(45)}) {  // 45 = every list: exact
    FaissIndex index(f, RowDemo(2000), config);
    ExactCosineIndex exact(f, RowDemo(2000));
    const RowMajorMatrixXf q = RandomFeatures(1, 16, 6);
    std::span<const float> query(q.data(), 16);
    std::vector<SearchHit> hits(10), want(10);
    ASSERT_EQ(index.Search(query, 10, hits), 10);
    ASSERT_EQ(exact.Search(query, 10, want), 10);
    for (int i = 0; i < 10; ++i) {
      const SearchHit& h = hits[size_t(i)];
      if (i > 0) {
        EXPECT_GE(hits[size_t(i - 1)].score, h.score) << "rank " << i;
      }
      EXPECT_EQ(h.demo, h.row % 7);
      // The score is the cosine similarity the exact index computes for that row.
      const Eigen::VectorXf qn = q.row(0).transpose().normalized();
      EXPECT_NEAR(h.score, exact.features().row(h.row).dot(qn), 1e-5f);
    }
    EXPECT_EQ(hits[0].row, want[0].row) << index.Kind();
    // k beyond the output span or the size is clipped.
    std::vector<SearchHit> three(3);
    EXPECT_EQ(index.Search(query, 10, three), 3);
    EXPECT_EQ(index.Search(query, 0, three), 0);
  }
}

template <typename F>
std::string ErrorOf(F f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "<no std::invalid_argument>";
}

TEST_F(FaissIndexTest, BadParametersAreClearErrors) {
  const RowMajorMatrixXf f = RandomFeatures(100, 8, 7);
  auto make = [&](FaissIndexConfig c) { FaissIndex index(f, RowDemo(100), c); };
  FaissIndexConfig c = Hnsw();
  c.hnsw_m = 1;
  EXPECT_NE(ErrorOf([&] { make(c); }).find("FaissIndexConfig.hnsw_m = 1 (expected 2..512)"),
            std::string::npos);
  c = Hnsw();
  c.hnsw_ef_search = 0;
  EXPECT_NE(ErrorOf([&] { make(c); }).find("hnsw_ef_search = 0"), std::string::npos);
  c = Ivf(1);
  c.ivf_nlist = 101;
  EXPECT_NE(ErrorOf([&] { make(c); }).find("ivf_nlist = 101 (expected 0 (auto) or 1..100"),
            std::string::npos);
  c = Ivf(11);  // nlist = sqrt(100) = 10
  EXPECT_NE(ErrorOf([&] { make(c); }).find("ivf_nprobe = 11 (expected 1..nlist = 10)"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { FaissIndex index(f, RowDemo(99), Hnsw()); }).find("row_demo has 99"),
            std::string::npos);
  RowMajorMatrixXf zero = f;
  zero.row(3).setZero();
  EXPECT_NE(ErrorOf([&] { FaissIndex index(zero, RowDemo(100), Hnsw()); }).find("row 3"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              FaissIndex index(RowMajorMatrixXf(0, 8), {}, Hnsw());
            }).find("expected at least one row"),
            std::string::npos);

  FaissIndex index(f, RowDemo(100), Hnsw());
  std::vector<SearchHit> hits(1);
  std::vector<float> wrong(7, 1.0f), zeros(8, 0.0f);
  EXPECT_NE(ErrorOf([&] { index.Search(wrong, 1, hits); }).find("7 floats (expected dim 8)"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { index.Search(zeros, 1, hits); }).find("query norm"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { index.SetNprobe(3); }).find("HNSW index"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { index.SetEfSearch(0); }).find("hnsw_ef_search = 0"), std::string::npos);
}

#if !defined(RARBOT_HAS_faiss)
// Only in a build configured with -DRARBOT_WITH_FAISS=OFF: the index says FAISS is absent.
TEST(FaissIndexUnavailable, ConstructionSaysSo) {
  EXPECT_FALSE(FaissAvailable());
  EXPECT_THROW(FaissIndex(RandomFeatures(10, 4, 1), RowDemo(10)), std::runtime_error);
}
#endif

}  // namespace
}  // namespace rarbot::runtime
