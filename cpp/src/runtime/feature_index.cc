#include "rarbot/runtime/feature_index.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace rarbot::runtime {

void NormaliseRows(RowMajorMatrixXf& features, const std::string& what) {
  for (Eigen::Index i = 0; i < features.rows(); ++i) {
    const float n = features.row(i).norm();
    if (!std::isfinite(n) || n <= 0.0f) {
      throw std::invalid_argument(what + ": row " + std::to_string(i) + " has norm " +
                                  std::to_string(n) + " (expected a finite, non-zero feature)");
    }
    features.row(i) /= n;
  }
}

ExactCosineIndex::ExactCosineIndex(RowMajorMatrixXf features, std::vector<int> row_demo)
    : features_(std::move(features)), row_demo_(std::move(row_demo)) {
  if (features_.rows() == 0 || features_.cols() == 0) {
    throw std::invalid_argument(
        "ExactCosineIndex: features is " + std::to_string(features_.rows()) + "x" +
        std::to_string(features_.cols()) + " (expected at least one row and column)");
  }
  if (static_cast<Eigen::Index>(row_demo_.size()) != features_.rows()) {
    throw std::invalid_argument(
        "ExactCosineIndex: row_demo has " + std::to_string(row_demo_.size()) +
        " entries (expected one per feature row, " + std::to_string(features_.rows()) + ")");
  }
  NormaliseRows(features_, "ExactCosineIndex: features");
  query_.resize(features_.cols());
  scores_.resize(features_.rows());
  order_.resize(static_cast<std::size_t>(features_.rows()));
}

int ExactCosineIndex::Search(std::span<const float> query, int k, std::span<SearchHit> out) {
  if (static_cast<Eigen::Index>(query.size()) != features_.cols()) {
    throw std::invalid_argument("ExactCosineIndex::Search: query has " +
                                std::to_string(query.size()) + " floats (expected dim " +
                                std::to_string(features_.cols()) + ")");
  }
  const int n = std::min({k, static_cast<int>(out.size()), Size()});
  if (n <= 0) return 0;
  query_ = Eigen::Map<const Eigen::VectorXf>(query.data(), features_.cols());
  const float qn = query_.norm();
  if (!std::isfinite(qn) || qn <= 0.0f) {
    throw std::invalid_argument("ExactCosineIndex::Search: query norm is " + std::to_string(qn) +
                                " (expected a finite, non-zero feature)");
  }
  query_ /= qn;
  scores_.noalias() = features_ * query_;  // the one matrix-vector product

  auto hit = [&](int row) {
    return SearchHit{row, row_demo_[static_cast<std::size_t>(row)], scores_[row]};
  };
  if (n == 1) {
    Eigen::Index best = 0;
    scores_.maxCoeff(&best);
    out[0] = hit(static_cast<int>(best));
    return 1;
  }
  if (n <= 32) {
    // Insertion into a sorted list of n: one pass over the scores, O(N) for small k.
    int filled = 0;
    for (int row = 0; row < Size(); ++row) {
      const float s = scores_[row];
      if (filled == n && s <= out[static_cast<std::size_t>(n - 1)].score) continue;
      int pos = filled < n ? filled++ : n - 1;
      while (pos > 0 && out[static_cast<std::size_t>(pos - 1)].score < s) {
        out[static_cast<std::size_t>(pos)] = out[static_cast<std::size_t>(pos - 1)];
        --pos;
      }
      out[static_cast<std::size_t>(pos)] = hit(row);
    }
    return n;
  }
  std::iota(order_.begin(), order_.end(), 0);
  std::partial_sort(order_.begin(), order_.begin() + n, order_.end(), [&](int a, int b) {
    return scores_[a] > scores_[b] || (scores_[a] == scores_[b] && a < b);
  });
  for (int i = 0; i < n; ++i)
    out[static_cast<std::size_t>(i)] = hit(order_[static_cast<std::size_t>(i)]);
  return n;
}

}  // namespace rarbot::runtime
