// FaissIndex: HNSW-flat or IVF-flat (FAISS) over L2-normalised features, inner-product metric.
#include "rarbot/runtime/faiss_index.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#if defined(RARBOT_HAS_faiss)
#include <faiss/IndexFlat.h>
#include <faiss/IndexHNSW.h>
#include <faiss/IndexIVFFlat.h>
#include <faiss/impl/AuxIndexStructures.h>
#include <faiss/impl/DistanceComputer.h>
#include <faiss/impl/FaissException.h>
#include <faiss/utils/Heap.h>

#include <Eigen/Core>
#endif

namespace rarbot::runtime {
namespace {

std::string Field(const char* name, std::int64_t value, const std::string& expected) {
  return std::string("FaissIndexConfig.") + name + " = " + std::to_string(value) + " (expected " +
         expected + ")";
}

std::int64_t Nlist(const FaissIndexConfig& c, std::int64_t rows) {
  if (c.ivf_nlist > 0) return c.ivf_nlist;
  return std::max<std::int64_t>(1, std::llround(std::sqrt(static_cast<double>(rows))));
}

}  // namespace

void ValidateFaissConfig(const FaissIndexConfig& c, std::int64_t rows) {
  if (c.type == FaissIndexConfig::Type::kHnswFlat) {
    if (c.hnsw_m < 2 || c.hnsw_m > 512)
      throw std::invalid_argument(Field("hnsw_m", c.hnsw_m, "2..512"));
    if (c.hnsw_ef_construction < 1)
      throw std::invalid_argument(Field("hnsw_ef_construction", c.hnsw_ef_construction, ">= 1"));
    if (c.hnsw_ef_search < 1)
      throw std::invalid_argument(Field("hnsw_ef_search", c.hnsw_ef_search, ">= 1"));
  } else if (rows < 0) {  // the buffer is not known yet: only what holds for any size
    if (c.ivf_nlist < 0) throw std::invalid_argument(Field("ivf_nlist", c.ivf_nlist, ">= 0"));
    if (c.ivf_nprobe < 1) throw std::invalid_argument(Field("ivf_nprobe", c.ivf_nprobe, ">= 1"));
  } else {
    if (c.ivf_nlist < 0 || c.ivf_nlist > rows)
      throw std::invalid_argument(
          Field("ivf_nlist", c.ivf_nlist,
                "0 (auto) or 1.." + std::to_string(rows) + ", at most one list per feature row"));
    const std::int64_t nlist = Nlist(c, rows);
    if (c.ivf_nprobe < 1 || c.ivf_nprobe > nlist)
      throw std::invalid_argument(
          Field("ivf_nprobe", c.ivf_nprobe, "1..nlist = " + std::to_string(nlist)));
  }
}

#if defined(RARBOT_HAS_faiss)

namespace {

float Dot(const float* a, const float* b, int d) {
  return Eigen::Map<const Eigen::VectorXf>(a, d).dot(Eigen::Map<const Eigen::VectorXf>(b, d));
}

// Inner products by Eigen (vectorised here). Debian's libfaiss is built for the x86-64 baseline,
// where its distance kernels are the scalar reference loops; the HNSW build and search spend
// nearly all their time in this computer, so it is ours.
struct VectorisedInnerProduct final : faiss::DistanceComputer {
  VectorisedInnerProduct(const float* xb, int d) : base(xb), dim(d) {}
  void set_query(const float* x) override { query = x; }
  float operator()(idx_t i) override { return Dot(query, base + i * dim, dim); }
  float symmetric_dis(idx_t i, idx_t j) override {
    return Dot(base + i * dim, base + j * dim, dim);
  }
  const float* base;
  int dim;
  const float* query = nullptr;
};

// The flat vector storage of the HNSW graph, handing out the vectorised computer. FAISS asks
// for a fresh computer after every add, so a reallocated vector array is never read.
struct VectorisedFlatIP final : faiss::IndexFlatIP {
  explicit VectorisedFlatIP(int d) : faiss::IndexFlatIP(d) {}
  faiss::DistanceComputer* get_distance_computer() const override {
    return new VectorisedInnerProduct(get_xb(), static_cast<int>(d));
  }
};

// HNSW minimises a distance; for the inner product it walks the negated similarity (as FAISS's
// IndexHNSW does internally, whose wrapper is not public).
struct NegatedDistance final : faiss::DistanceComputer {
  explicit NegatedDistance(faiss::DistanceComputer* d) : base(d) {}
  void set_query(const float* x) override { base->set_query(x); }
  float operator()(idx_t i) override { return -(*base)(i); }
  float symmetric_dis(idx_t i, idx_t j) override { return -base->symmetric_dis(i, j); }
  std::unique_ptr<faiss::DistanceComputer> base;
};

}  // namespace

struct FaissIndex::Impl {
  int rows = 0, dim = 0;
  std::vector<int> row_demo;
  std::unique_ptr<faiss::IndexFlatIP> quantizer;  // IVF only (owned here, not by the IVF)
  std::unique_ptr<faiss::Index> index;
  faiss::IndexHNSW* hnsw = nullptr;  // views of `index`
  faiss::IndexIVFFlat* ivf = nullptr;
  // Query scratch, allocated once.
  std::vector<float> query;
  std::vector<float> distances;
  std::vector<faiss::Index::idx_t> labels;
  std::unique_ptr<faiss::VisitedTable> visited;
  std::unique_ptr<NegatedDistance> distance;
};

bool FaissAvailable() { return true; }

FaissIndex::FaissIndex(RowMajorMatrixXf features, std::vector<int> row_demo,
                       FaissIndexConfig config)
    : impl_(std::make_unique<Impl>()), config_(std::move(config)) {
  if (features.rows() == 0 || features.cols() == 0)
    throw std::invalid_argument("FaissIndex: features is " + std::to_string(features.rows()) + "x" +
                                std::to_string(features.cols()) +
                                " (expected at least one row and column)");
  if (static_cast<Eigen::Index>(row_demo.size()) != features.rows())
    throw std::invalid_argument("FaissIndex: row_demo has " + std::to_string(row_demo.size()) +
                                " entries (expected one per feature row, " +
                                std::to_string(features.rows()) + ")");
  if (features.rows() > std::numeric_limits<int>::max())
    throw std::invalid_argument("FaissIndex: more than 2^31 rows");
  ValidateFaissConfig(config_, features.rows());
  NormaliseRows(features, "FaissIndex: features");
  Impl& m = *impl_;
  m.rows = static_cast<int>(features.rows());
  m.dim = static_cast<int>(features.cols());
  m.row_demo = std::move(row_demo);
  try {
    if (config_.type == FaissIndexConfig::Type::kHnswFlat) {
      auto h = std::make_unique<faiss::IndexHNSW>(new VectorisedFlatIP(m.dim), config_.hnsw_m);
      h->own_fields = true;  // deletes the storage
      h->hnsw.efConstruction = config_.hnsw_ef_construction;
      h->hnsw.efSearch = config_.hnsw_ef_search;
      m.hnsw = h.get();
      m.index = std::move(h);
    } else {
      const std::int64_t nlist = Nlist(config_, m.rows);
      m.quantizer = std::make_unique<faiss::IndexFlatIP>(m.dim);
      auto v = std::make_unique<faiss::IndexIVFFlat>(
          m.quantizer.get(), m.dim, static_cast<std::size_t>(nlist), faiss::METRIC_INNER_PRODUCT);
      v->nprobe = static_cast<std::size_t>(config_.ivf_nprobe);
      v->cp.verbose = false;
      // k-means on at most 64 points per list (FAISS's own cap is 256), a random subset.
      v->cp.max_points_per_centroid = 64;
      v->train(m.rows, features.data());
      m.ivf = v.get();
      m.index = std::move(v);
    }
    // Added in chunks so that the caller sees progress on large buffers.
    const std::int64_t chunk = std::max<std::int64_t>(10000, m.rows / 50);
    for (std::int64_t i = 0; i < m.rows; i += chunk) {
      const std::int64_t n = std::min<std::int64_t>(chunk, m.rows - i);
      m.index->add(n, features.data() + i * m.dim);
      if (config_.progress) config_.progress(i + n, m.rows);
    }
  } catch (const faiss::FaissException& e) {
    throw std::runtime_error(std::string("FaissIndex: FAISS failed to build the index: ") +
                             e.what());
  }
  m.query.resize(static_cast<std::size_t>(m.dim));
  if (m.hnsw) {
    m.visited = std::make_unique<faiss::VisitedTable>(m.rows);
    m.distance = std::make_unique<NegatedDistance>(m.hnsw->storage->get_distance_computer());
  }
}

FaissIndex::~FaissIndex() = default;

int FaissIndex::Size() const { return impl_->rows; }
int FaissIndex::Dim() const { return impl_->dim; }
std::string FaissIndex::Kind() const { return impl_->hnsw ? "faiss_hnsw_flat" : "faiss_ivf_flat"; }

std::unique_ptr<FeatureIndex> FaissIndex::Subset(const std::vector<bool>& keep_demo) {
  Impl& m = *impl_;
  if (m.ivf && !m.ivf->direct_map.type) m.ivf->make_direct_map();  // reconstruct needs it
  faiss::Index* storage = m.hnsw ? m.hnsw->storage : m.index.get();
  return ExactSubset(
      m.rows, m.dim, m.row_demo, keep_demo,
      [storage](int i, float* out) { storage->reconstruct(i, out); }, "FaissIndex");
}

void FaissIndex::SetEfSearch(int ef_search) {
  if (!impl_->hnsw)
    throw std::invalid_argument("FaissIndex::SetEfSearch: this is an IVF index (use SetNprobe)");
  FaissIndexConfig c = config_;
  c.hnsw_ef_search = ef_search;
  ValidateFaissConfig(c, impl_->rows);
  config_ = c;
  impl_->hnsw->hnsw.efSearch = ef_search;
}

void FaissIndex::SetNprobe(int nprobe) {
  if (!impl_->ivf)
    throw std::invalid_argument("FaissIndex::SetNprobe: this is an HNSW index (use SetEfSearch)");
  FaissIndexConfig c = config_;
  c.ivf_nprobe = nprobe;
  ValidateFaissConfig(c, impl_->rows);
  config_ = c;
  impl_->ivf->nprobe = static_cast<std::size_t>(nprobe);
}

int FaissIndex::Search(std::span<const float> query, int k, std::span<SearchHit> out) {
  Impl& m = *impl_;
  if (static_cast<int>(query.size()) != m.dim)
    throw std::invalid_argument("FaissIndex::Search: query has " + std::to_string(query.size()) +
                                " floats (expected dim " + std::to_string(m.dim) + ")");
  const int n = std::min({k, static_cast<int>(out.size()), m.rows});
  if (n <= 0) return 0;
  double norm2 = 0.0;
  for (float q : query) norm2 += static_cast<double>(q) * q;
  const float qn = static_cast<float>(std::sqrt(norm2));
  if (!std::isfinite(qn) || qn <= 0.0f)
    throw std::invalid_argument("FaissIndex::Search: query norm is " + std::to_string(qn) +
                                " (expected a finite, non-zero feature)");
  for (int i = 0; i < m.dim; ++i) m.query[static_cast<std::size_t>(i)] = query[i] / qn;
  if (m.distances.size() < static_cast<std::size_t>(n)) {  // grows once to the largest k used
    m.distances.resize(static_cast<std::size_t>(n));
    m.labels.resize(static_cast<std::size_t>(n));
  }
  if (m.hnsw) {
    // The graph search for one query on this thread, with the visited table kept across
    // queries (IndexHNSW::search allocates one per query and opens an OpenMP region).
    // HNSW::search fills a max-heap on the (negated) distance, as IndexHNSW::search prepares
    // and then sorts it.
    m.distance->set_query(m.query.data());
    faiss::maxheap_heapify(n, m.distances.data(), m.labels.data());
    m.hnsw->hnsw.search(*m.distance, n, m.labels.data(), m.distances.data(), *m.visited);
    faiss::maxheap_reorder(n, m.distances.data(), m.labels.data());
    m.visited->advance();
    for (int i = 0; i < n; ++i) m.distances[static_cast<std::size_t>(i)] *= -1.0f;
  } else {
    m.index->search(1, m.query.data(), n, m.distances.data(), m.labels.data());
  }
  int written = 0;
  for (int i = 0; i < n; ++i) {
    const faiss::Index::idx_t row = m.labels[static_cast<std::size_t>(i)];
    if (row < 0 || row >= m.rows) continue;  // fewer than k found (e.g. too few IVF probes)
    out[static_cast<std::size_t>(written++)] =
        SearchHit{static_cast<int>(row), m.row_demo[static_cast<std::size_t>(row)],
                  m.distances[static_cast<std::size_t>(i)]};
  }
  return written;
}

#else  // no FAISS in this build

struct FaissIndex::Impl {};

bool FaissAvailable() { return false; }

FaissIndex::FaissIndex(RowMajorMatrixXf, std::vector<int>, FaissIndexConfig config)
    : config_(std::move(config)) {
  throw std::runtime_error(
      "FaissIndex: this build has no FAISS (apt-get install libfaiss-dev, then reconfigure "
      "CMake); use the exact index");
}
FaissIndex::~FaissIndex() = default;
int FaissIndex::Size() const { return 0; }
int FaissIndex::Dim() const { return 0; }
std::string FaissIndex::Kind() const { return "faiss_unavailable"; }
void FaissIndex::SetEfSearch(int) {}
void FaissIndex::SetNprobe(int) {}
int FaissIndex::Search(std::span<const float>, int, std::span<SearchHit>) { return 0; }
std::unique_ptr<FeatureIndex> FaissIndex::Subset(const std::vector<bool>&) {
  throw std::runtime_error("FaissIndex::Subset: this build has no FAISS");
}

#endif

}  // namespace rarbot::runtime
