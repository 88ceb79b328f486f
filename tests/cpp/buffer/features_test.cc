#include "../../../cpp/src/buffer/features.h"  // private header of the buffer component

#include <gtest/gtest.h>
#include <hdf5.h>

#include "rarbot/buffer.h"
#include "test_support.h"

namespace rarbot {
namespace {

TEST(FeatureSet, AddBuildsTheRowLayout) {
  FeatureSet s;
  s.Add("demo_00000", {1, 2, 3, 4, 5, 6}, {0, 1});  // 3 rows of D = 2
  s.Add("demo_00003", {7, 8}, {2, 3});
  EXPECT_EQ(s.dim, 2);
  EXPECT_EQ(s.rows(), 4u);
  EXPECT_EQ(s.num_demos(), 2u);
  EXPECT_EQ(s.row_demo, (std::vector<std::int32_t>{0, 0, 0, 1}));
  EXPECT_EQ(s.row_obs, (std::vector<std::int32_t>{0, 1, 2, 0}));
  EXPECT_EQ(s.obs, (std::vector<float>{1, 2, 3, 4, 5, 6, 7, 8}));
  EXPECT_EQ(s.bottleneck, (std::vector<float>{0, 1, 2, 3}));
  EXPECT_THROW(s.Add("demo_00004", {1, 2, 3}, {1, 2}), BufferError);  // not I x D
  EXPECT_THROW(s.Add("demo_00004", {1, 2}, {1, 2, 3}), BufferError);  // wrong D
  EXPECT_THROW(s.Add("demo_00000", {1, 2}, {1, 2}), BufferError);     // twice
}

TEST(FeatureKey, FormatAndValidation) {
  EXPECT_EQ(FeatureKey("open_clip-ViT-B-32", "0123456789abcdef0123"),
            "open_clip-ViT-B-32@0123456789ab");
  EXPECT_THROW(FeatureKey("../evil", "0123456789abcdef"), BufferError);
  EXPECT_THROW(FeatureKey("dino", "short"), BufferError);
  EXPECT_THROW(FeatureKey("", "0123456789abcdef"), BufferError);
}

TEST(FeatureFile, RoundTripAndListing) {
  testing::TempDir dir;
  const auto path = features::PathFor(dir.path(), "dino", "feedfacecafebeef");
  features::File f{"dino", "feedfacecafebeef", 3, {}};
  f.demos["demo_00001"] = {{1, 2, 3, 4, 5, 6}, {7, 8, 9}, {}};
  f.demos["demo_00000"] = {{0.5f, 0.25f, 0.125f}, {1, 1, 1}, {}};
  features::Write(path, f);
  const features::File back = features::Read(path);
  EXPECT_EQ(back.encoder, "dino");
  EXPECT_EQ(back.weights_hash, "feedfacecafebeef");
  EXPECT_EQ(back.dim, 3);
  ASSERT_EQ(back.demos.size(), 2u);
  EXPECT_EQ(back.demos.at("demo_00001").obs, f.demos["demo_00001"].obs);
  EXPECT_EQ(back.demos.at("demo_00000").bottleneck, f.demos["demo_00000"].bottleneck);
  EXPECT_EQ(features::ListKeys(dir.path()), (std::vector<std::string>{"dino@feedfacecafe"}));
  EXPECT_TRUE(features::ListKeys(dir.path() / "nowhere").empty());
}

// A demo's obs declared with more rows than the file can hold (never written, so the file stays
// small) is corrupt, not a giant allocation; (2^62 + 1) x 4 floats also wraps 2^64 to 4 values
// in a size computed without a check.
TEST(FeatureFile, RowsBeyondTheFileAreCorrupt) {
  for (const hsize_t rows : {hsize_t{1} << 40, (hsize_t{1} << 62) + 1}) {
    testing::TempDir dir;
    const auto path = features::PathFor(dir.path(), "dino", "feedfacecafebeef");
    features::File f{"dino", "feedfacecafebeef", 4, {}};
    f.demos["demo_00000"] = {{1, 2, 3, 4}, {5, 6, 7, 8}, {}};
    f.demos["demo_00001"] = {{1, 2, 3, 4}, {5, 6, 7, 8}, {}};
    features::Write(path, f);
    {
      const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
      ASSERT_GE(file, 0);
      ASSERT_GE(H5Ldelete(file, "demo_00001/obs", H5P_DEFAULT), 0);
      const hsize_t dims[2] = {rows, 4}, chunk[2] = {1, 4};
      const hid_t space = H5Screate_simple(2, dims, nullptr);
      const hid_t plist = H5Pcreate(H5P_DATASET_CREATE);
      H5Pset_chunk(plist, 2, chunk);
      const hid_t ds = H5Dcreate2(file, "demo_00001/obs", H5T_IEEE_F32LE, space, H5P_DEFAULT, plist,
                                  H5P_DEFAULT);
      ASSERT_GE(ds, 0);
      H5Dclose(ds);
      H5Pclose(plist);
      H5Sclose(space);
      H5Fclose(file);
    }
    try {
      features::Read(path);
      ADD_FAILURE() << rows << " rows were read";
    } catch (const BufferError& e) {
      EXPECT_EQ(e.kind(), BufferError::Kind::kCorrupt) << e.what();
      EXPECT_NE(std::string(e.what()).find("demo_00001/obs"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("got " + std::to_string(rows) + " rows"),
                std::string::npos)
          << e.what();
    }
  }
}

}  // namespace
}  // namespace rarbot
