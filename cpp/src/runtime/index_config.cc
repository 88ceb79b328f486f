#include "rarbot/runtime/index_config.h"

#include <stdexcept>

namespace rarbot::runtime {
namespace {

FaissIndexConfig FaissConfigFor(const IndexConfig& c) {
  FaissIndexConfig f = c.faiss;
  f.type = c.kind == IndexKind::kFaissIvf ? FaissIndexConfig::Type::kIvfFlat
                                          : FaissIndexConfig::Type::kHnswFlat;
  return f;
}

}  // namespace

std::string_view IndexKindName(IndexKind kind) {
  switch (kind) {
    case IndexKind::kExact:
      return "exact";
    case IndexKind::kFaissHnsw:
      return "faiss-hnsw";
    case IndexKind::kFaissIvf:
      return "faiss-ivf";
  }
  return "unknown";
}

IndexKind IndexKindFromName(std::string_view name) {
  for (IndexKind k : {IndexKind::kExact, IndexKind::kFaissHnsw, IndexKind::kFaissIvf})
    if (IndexKindName(k) == name) return k;
  throw std::invalid_argument("index kind '" + std::string(name) +
                              "' is unknown (expected exact, faiss-hnsw or faiss-ivf)");
}

void ValidateIndexConfig(const IndexConfig& c) {
  if (c.kind == IndexKind::kExact) return;
  if (!FaissAvailable())
    throw std::runtime_error("index '" + std::string(IndexKindName(c.kind)) +
                             "' needs FAISS, which this build lacks (apt-get install "
                             "libfaiss-dev, then reconfigure CMake); use --index exact");
  ValidateFaissConfig(FaissConfigFor(c), -1);
}

std::unique_ptr<FeatureIndex> MakeFeatureIndex(RowMajorMatrixXf features, std::vector<int> row_demo,
                                               const IndexConfig& config) {
  ValidateIndexConfig(config);
  if (config.kind == IndexKind::kExact)
    return std::make_unique<ExactCosineIndex>(std::move(features), std::move(row_demo));
  return std::make_unique<FaissIndex>(std::move(features), std::move(row_demo),
                                      FaissConfigFor(config));
}

}  // namespace rarbot::runtime
