#include "rarbot/runtime/index_config.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace rarbot::runtime {
namespace {

RowMajorMatrixXf Features() {
  RowMajorMatrixXf f(50, 4);
  for (Eigen::Index i = 0; i < f.size(); ++i) f.data()[i] = float((i * 37) % 11) - 5.0f + 0.5f;
  return f;
}

TEST(IndexConfig, NamesRoundTripAndUnknownNamesListTheValidOnes) {
  for (IndexKind k : {IndexKind::kExact, IndexKind::kFaissHnsw, IndexKind::kFaissIvf})
    EXPECT_EQ(IndexKindFromName(IndexKindName(k)), k);
  try {
    IndexKindFromName("annoy");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'annoy' is unknown (expected exact, faiss-hnsw"),
              std::string::npos);
  }
}

TEST(IndexConfig, MakesTheConfiguredIndex) {
  IndexConfig c;
  EXPECT_EQ(MakeFeatureIndex(Features(), std::vector<int>(50, 0), c)->Kind(), "exact_cosine");
  c.kind = IndexKind::kFaissHnsw;
  if (!FaissAvailable()) {
    EXPECT_THROW(ValidateIndexConfig(c), std::runtime_error);
    EXPECT_THROW(MakeFeatureIndex(Features(), std::vector<int>(50, 0), c), std::runtime_error);
    return;
  }
  EXPECT_EQ(MakeFeatureIndex(Features(), std::vector<int>(50, 0), c)->Kind(), "faiss_hnsw_flat");
  c.kind = IndexKind::kFaissIvf;
  c.faiss.ivf_nprobe = 2;
  EXPECT_EQ(MakeFeatureIndex(Features(), std::vector<int>(50, 0), c)->Kind(), "faiss_ivf_flat");
}

TEST(IndexConfig, ValidationBeforeTheBufferIsKnown) {
  if (!FaissAvailable()) GTEST_SKIP() << "built without FAISS";
  IndexConfig c;
  c.kind = IndexKind::kFaissIvf;
  c.faiss.ivf_nprobe = 0;
  EXPECT_THROW(ValidateIndexConfig(c), std::invalid_argument);
  c.faiss.ivf_nprobe = 10000;  // may exceed nlist only once the size is known
  EXPECT_NO_THROW(ValidateIndexConfig(c));
  c.kind = IndexKind::kExact;  // FAISS fields are ignored for the exact index
  c.faiss.hnsw_m = 0;
  EXPECT_NO_THROW(ValidateIndexConfig(c));
}

}  // namespace
}  // namespace rarbot::runtime
