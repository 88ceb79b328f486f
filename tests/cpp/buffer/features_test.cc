#include "../../../cpp/src/buffer/features.h"  // private header of the buffer component

#include <gtest/gtest.h>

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
  f.demos["demo_00001"] = {{1, 2, 3, 4, 5, 6}, {7, 8, 9}};
  f.demos["demo_00000"] = {{0.5f, 0.25f, 0.125f}, {1, 1, 1}};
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

}  // namespace
}  // namespace rarbot
