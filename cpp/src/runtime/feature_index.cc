#include "rarbot/runtime/feature_index.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace rarbot::runtime {

namespace {

// Rows scored by one matrix-vector product: 1 KiB of scores on the stack, and enough rows that
// the blocked products stream the matrix as fast as one product over all of it.
constexpr Eigen::Index kBlockRows = 256;

// The order of the hits: higher score first, the lower row first on a tie.
bool RanksBefore(const SearchHit& a, const SearchHit& b) {
  return a.score > b.score || (a.score == b.score && a.row < b.row);
}

}  // namespace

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
}

int ExactCosineIndex::Search(std::span<const float> query, int k, std::span<SearchHit> out) const {
  if (static_cast<Eigen::Index>(query.size()) != features_.cols()) {
    throw std::invalid_argument("ExactCosineIndex::Search: query has " +
                                std::to_string(query.size()) + " floats (expected dim " +
                                std::to_string(features_.cols()) + ")");
  }
  const int n = std::min({k, static_cast<int>(out.size()), Size()});
  if (n <= 0) return 0;
  const Eigen::Map<const Eigen::VectorXf> q(query.data(), features_.cols());
  const float qn = q.norm();
  if (!std::isfinite(qn) || qn <= 0.0f) {
    throw std::invalid_argument("ExactCosineIndex::Search: query norm is " + std::to_string(qn) +
                                " (expected a finite, non-zero feature)");
  }

  // Rows are ranked by their dot product with the query as given: dividing by its norm (a
  // positive constant) keeps the order, so only the n scores returned are divided, and the
  // query needs no normalised copy. The scores of one block of rows live on this stack frame
  // and the best rows so far in `out`, which is what makes a concurrent Search safe.
  alignas(EIGEN_MAX_ALIGN_BYTES) float block[kBlockRows];
  int filled = 0;
  for (Eigen::Index first = 0; first < features_.rows(); first += kBlockRows) {
    const Eigen::Index rows = std::min(kBlockRows, features_.rows() - first);
    Eigen::Map<Eigen::VectorXf> scores(block, rows);
    scores.noalias() = features_.middleRows(first, rows) * q;
    if (n == 1) {
      Eigen::Index best = 0;
      const float s = scores.maxCoeff(&best);
      if (filled == 0 || s > out[0].score) {  // strict: the lower row keeps a tie
        out[0] = SearchHit{static_cast<int>(first + best), -1, s};
        filled = 1;
      }
    } else if (n <= 32) {
      // Insertion into a sorted list of n: one pass over the scores, O(N) for small k. Rows come
      // in increasing order, so a tie keeps the lower row ahead.
      for (Eigen::Index i = 0; i < rows; ++i) {
        const float s = scores[i];
        if (filled == n && s <= out[static_cast<std::size_t>(n - 1)].score) continue;
        int pos = filled < n ? filled++ : n - 1;
        while (pos > 0 && out[static_cast<std::size_t>(pos - 1)].score < s) {
          out[static_cast<std::size_t>(pos)] = out[static_cast<std::size_t>(pos - 1)];
          --pos;
        }
        out[static_cast<std::size_t>(pos)] = SearchHit{static_cast<int>(first + i), -1, s};
      }
    } else {
      // A heap of the n best in `out` with the worst on top: O(N log k).
      for (Eigen::Index i = 0; i < rows; ++i) {
        const SearchHit h{static_cast<int>(first + i), -1, scores[i]};
        if (filled < n) {
          out[static_cast<std::size_t>(filled++)] = h;
          std::push_heap(out.begin(), out.begin() + filled, RanksBefore);
        } else if (RanksBefore(h, out[0])) {
          std::pop_heap(out.begin(), out.begin() + n, RanksBefore);
          out[static_cast<std::size_t>(n - 1)] = h;
          std::push_heap(out.begin(), out.begin() + n, RanksBefore);
        }
      }
    }
  }
  if (n > 32) std::sort_heap(out.begin(), out.begin() + n, RanksBefore);
  for (int i = 0; i < n; ++i) {
    SearchHit& h = out[static_cast<std::size_t>(i)];
    h.demo = row_demo_[static_cast<std::size_t>(h.row)];
    h.score /= qn;
  }
  return n;
}

std::unique_ptr<FeatureIndex> ExactSubset(int rows, int dim, const std::vector<int>& row_demo,
                                          const std::vector<bool>& keep_demo,
                                          const std::function<void(int, float*)>& row,
                                          const std::string& who) {
  std::vector<int> kept;
  for (int i = 0; i < rows; ++i) {
    const int d = row_demo[static_cast<std::size_t>(i)];
    if (d < 0 || d >= static_cast<int>(keep_demo.size()))
      throw std::invalid_argument(who + "::Subset: row " + std::to_string(i) + " names demo " +
                                  std::to_string(d) + ", keep_demo covers " +
                                  std::to_string(keep_demo.size()) + " demos");
    if (keep_demo[static_cast<std::size_t>(d)]) kept.push_back(i);
  }
  if (kept.empty())
    throw std::invalid_argument(who +
                                "::Subset: keep_demo keeps no row (expected at least one "
                                "demonstration with features)");
  RowMajorMatrixXf features(static_cast<Eigen::Index>(kept.size()), dim);
  std::vector<int> demos(kept.size());
  for (std::size_t j = 0; j < kept.size(); ++j) {
    row(kept[j], features.row(static_cast<Eigen::Index>(j)).data());
    demos[j] = row_demo[static_cast<std::size_t>(kept[j])];
  }
  return std::make_unique<ExactCosineIndex>(std::move(features), std::move(demos));
}

std::unique_ptr<FeatureIndex> ExactCosineIndex::Subset(const std::vector<bool>& keep_demo) {
  return ExactSubset(
      Size(), Dim(), row_demo_, keep_demo,
      [this](int i, float* out) { std::copy_n(features_.row(i).data(), features_.cols(), out); },
      "ExactCosineIndex");
}

}  // namespace rarbot::runtime
