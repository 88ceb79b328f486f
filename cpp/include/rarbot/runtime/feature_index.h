// Retrieval index over the memory buffer's observation features: the argmax of Algorithm 2
// (o_j = argmax_i g(o_live, o_i)) with g the cosine similarity of encoder features.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace rarbot::runtime {

// One retrieved row: its index in the feature matrix, the demonstration it belongs to and the
// cosine similarity to the query.
struct SearchHit {
  int row = -1;
  int demo = -1;
  float score = 0.0f;
};

// The interface any retrieval index implements (the exact one below, or an approximate one).
// Search must not allocate: callers pass the output span, the index owns any scratch memory.
// Through this interface one Search at a time per index (FaissIndex keeps per-index scratch);
// ExactCosineIndex's const Search is thread-safe.
class FeatureIndex {
 public:
  virtual ~FeatureIndex() = default;
  virtual int Size() const = 0;  // rows
  virtual int Dim() const = 0;   // feature dimension
  // Writes the min(k, out.size(), Size()) best rows, best first; returns how many it wrote.
  // The query has Dim() floats; it need not be normalised.
  virtual int Search(std::span<const float> query, int k, std::span<SearchHit> out) = 0;
  virtual std::string Kind() const = 0;
  // An exact index over the rows of the demonstrations with keep_demo[demo] true (hits keep
  // the demo indices of this index): retrieval restricted to the demonstrations that start in
  // the robot's state. keep_demo must cover every demo a row names. Throws
  // std::invalid_argument when no row is kept, naming the field.
  virtual std::unique_ptr<FeatureIndex> Subset(const std::vector<bool>& keep_demo) = 0;
};

using RowMajorMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Exact cosine index: the features live in memory as one row-major float matrix with
// L2-normalised rows, and every query is one pass of matrix-vector products over it (Eigen,
// vectorised, a block of rows at a time) with the top k selected as the pass goes. Exact, and
// memory-bandwidth bound up to ~10^6 rows.
class ExactCosineIndex final : public FeatureIndex {
 public:
  // features: [N, D] (rows are normalised here; an all-zero row is rejected), row_demo: [N]
  // demonstration index of each row. Throws std::invalid_argument naming the bad field.
  ExactCosineIndex(RowMajorMatrixXf features, std::vector<int> row_demo);

  int Size() const override { return static_cast<int>(features_.rows()); }
  int Dim() const override { return static_cast<int>(features_.cols()); }
  // Const and thread-safe: its only scratch (one block of scores) is on the caller's stack and
  // the top k is kept in `out`, so threads may search one index at once (the Python binding
  // searches with the GIL released). Allocates nothing.
  int Search(std::span<const float> query, int k, std::span<SearchHit> out) const;
  int Search(std::span<const float> query, int k, std::span<SearchHit> out) override {
    return std::as_const(*this).Search(query, k, out);
  }
  std::string Kind() const override { return "exact_cosine"; }
  std::unique_ptr<FeatureIndex> Subset(const std::vector<bool>& keep_demo) override;

  const RowMajorMatrixXf& features() const { return features_; }
  const std::vector<int>& row_demo() const { return row_demo_; }
  // Bytes one Search reads from the feature matrix (for bandwidth-bound comparisons).
  std::size_t BytesScanned() const {
    return static_cast<std::size_t>(features_.size()) * sizeof(float);
  }

 private:
  RowMajorMatrixXf features_;
  std::vector<int> row_demo_;
};

// The rows of `features` whose row_demo entry is kept, as an ExactCosineIndex (the
// implementation of FeatureIndex::Subset; `row` yields row i as `dim` floats).
std::unique_ptr<FeatureIndex> ExactSubset(int rows, int dim, const std::vector<int>& row_demo,
                                          const std::vector<bool>& keep_demo,
                                          const std::function<void(int, float*)>& row,
                                          const std::string& who);

// L2-normalises each row in place; throws std::invalid_argument for a zero or non-finite row.
void NormaliseRows(RowMajorMatrixXf& features, const std::string& what);

}  // namespace rarbot::runtime
