// Which retrieval index the runtime builds over the memory buffer's features: the exact cosine
// scan (default; exact up to ~10^6 rows) or an approximate FAISS index for larger buffers.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "rarbot/runtime/faiss_index.h"
#include "rarbot/runtime/feature_index.h"

namespace rarbot::runtime {

enum class IndexKind { kExact, kFaissHnsw, kFaissIvf };

// "exact", "faiss-hnsw", "faiss-ivf" (the rarbot-deploy --index values).
std::string_view IndexKindName(IndexKind kind);
// Inverse of IndexKindName; throws std::invalid_argument listing the valid names.
IndexKind IndexKindFromName(std::string_view name);

struct IndexConfig {
  IndexKind kind = IndexKind::kExact;
  FaissIndexConfig faiss;  // for the FAISS kinds (faiss.type follows `kind`)
  // A demo that the encoder's feature file lacks can never be retrieved: loading refuses such a
  // buffer and names the demos, unless this is set; then they are left out of retrieval and
  // Memory::demos_without_features names them (for a warning).
  bool allow_demos_without_features = false;
};

// Throws std::invalid_argument naming the field; std::runtime_error for a FAISS kind in a
// build without FAISS.
void ValidateIndexConfig(const IndexConfig& config);

// Builds the configured index over features [N, D] with row_demo [N].
std::unique_ptr<FeatureIndex> MakeFeatureIndex(RowMajorMatrixXf features, std::vector<int> row_demo,
                                               const IndexConfig& config);

}  // namespace rarbot::runtime
