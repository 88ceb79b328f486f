// Approximate retrieval through FAISS (Debian libfaiss-dev) behind the FeatureIndex interface,
// for buffers where one exact scan per query is too slow: HNSW over the flat vectors, or an
// inverted file (IVF) over them. Inner product on L2-normalised features, i.e. the cosine
// similarity of the exact index. Compiled in when CMake finds FAISS (RARBOT_HAS_faiss); without
// it, constructing a FaissIndex throws std::runtime_error saying so.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "rarbot/runtime/feature_index.h"

namespace rarbot::runtime {

struct FaissIndexConfig {
  enum class Type { kHnswFlat, kIvfFlat };
  Type type = Type::kHnswFlat;
  // HNSW: graph degree, build-time and query-time beam widths (recall vs time).
  int hnsw_m = 32;
  int hnsw_ef_construction = 40;
  int hnsw_ef_search = 64;
  // IVF: number of lists (0: round(sqrt(N)), at least 1) and lists visited per query.
  int ivf_nlist = 0;
  int ivf_nprobe = 16;
  // Called while the index is built with (rows added, total rows); may be empty.
  std::function<void(std::int64_t, std::int64_t)> progress;
};

// Whether this build has FAISS.
bool FaissAvailable();

// Throws std::invalid_argument naming the field and the expected range for `rows` features
// (rows < 0: the size is not known yet, only the size-independent ranges are checked).
void ValidateFaissConfig(const FaissIndexConfig& config, std::int64_t rows);

// Search runs single-threaded on the caller's thread. Its scratch (query, results, visited
// table) is allocated at construction; FAISS itself still allocates a few small buffers per
// query (its candidate heaps), which rarbot_runtime_bench counts (allocs_per_query).
class FaissIndex final : public FeatureIndex {
 public:
  // features: [N, D] (rows are L2-normalised here; an all-zero row is rejected), row_demo: [N].
  // Throws std::invalid_argument naming the bad field, std::runtime_error without FAISS.
  FaissIndex(RowMajorMatrixXf features, std::vector<int> row_demo, FaissIndexConfig config = {});
  ~FaissIndex() override;
  FaissIndex(const FaissIndex&) = delete;
  FaissIndex& operator=(const FaissIndex&) = delete;

  int Size() const override;
  int Dim() const override;
  int Search(std::span<const float> query, int k, std::span<SearchHit> out) override;
  std::string Kind() const override;
  // Exact over the kept rows, reconstructed from the FAISS storage (a state's share of the
  // memory is searched exactly).
  std::unique_ptr<FeatureIndex> Subset(
      const std::vector<bool>& keep_demo) override;  // "faiss_hnsw_flat" or "faiss_ivf_flat"

  // Query-time knobs, validated like the config.
  void SetEfSearch(int ef_search);
  void SetNprobe(int nprobe);
  const FaissIndexConfig& config() const { return config_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  FaissIndexConfig config_;
};

}  // namespace rarbot::runtime
