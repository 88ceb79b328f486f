#include "rarbot/runtime/object_height.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

namespace rarbot::runtime {
namespace {

// A table `table` m from the camera with a block nearer by `height` in rows/cols [a, b).
RgbdImage View(float table, float height, int a = 12, int b = 20, int size = 32) {
  RgbdImage im(size, size);
  for (int r = 0; r < size; ++r)
    for (int c = 0; c < size; ++c)
      im.depth[static_cast<std::size_t>(r) * size + c] =
          (r >= a && r < b && c >= a && c < b) ? table - height : table;
  return im;
}

TEST(ObjectHeight, TheTopIsTheObjectsNearestSurfaceAndTheTableTheCommonDepth) {
  const auto top = FindObjectTop(View(0.30f, 0.12f));
  ASSERT_TRUE(top.has_value());
  EXPECT_NEAR(top->table_depth_m, 0.30, 1e-3);
  EXPECT_NEAR(top->top_depth_m, 0.18, 1e-6);
  EXPECT_EQ(top->pixels, 64);
}

TEST(ObjectHeight, ARimNearerThanTheBodyIsTheTopAndNoReturnIsNotTheObject) {
  RgbdImage im = View(0.30f, 0.05f, 8, 24);                   // 256 object pixels 5 cm tall
  for (int c = 8; c < 24; ++c) im.depth[8 * 32 + c] = 0.20f;  // a 10 cm rim along one edge
  im.depth[0] = 0.0f;                                         // a pixel with no depth return
  ObjectTopConfig c;
  c.percentile = 0.0;  // the nearest pixel
  const auto top = FindObjectTop(im, c);
  ASSERT_TRUE(top.has_value());
  EXPECT_NEAR(top->top_depth_m, 0.20, 1e-6);  // not 0: the missing return is left out
  EXPECT_EQ(top->pixels, 256);
  c.percentile = 0.5;  // the median: the body
  EXPECT_NEAR(FindObjectTop(im, c)->top_depth_m, 0.25, 1e-6);
}

TEST(ObjectHeight, NoObjectAboveTheTableIsNone) {
  EXPECT_FALSE(FindObjectTop(View(0.30f, 0.0f)).has_value());
  // 4 pixels above the table: fewer than min_pixels (20)
  EXPECT_FALSE(FindObjectTop(View(0.30f, 0.05f, 14, 16)).has_value());
  ObjectTopConfig c;
  c.min_pixels = 4;
  EXPECT_TRUE(FindObjectTop(View(0.30f, 0.05f, 14, 16), c).has_value());
  // 3 mm above the table is still table (min_above_table_m 5 mm)
  EXPECT_FALSE(FindObjectTop(View(0.30f, 0.003f)).has_value());
}

TEST(ObjectHeight, BadConfigAndBadImagesAreRefusedNamingTheField) {
  auto refused = [](const RgbdImage& im, const ObjectTopConfig& c, const std::string& field) {
    try {
      FindObjectTop(im, c);
      ADD_FAILURE() << "accepted: " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  ObjectTopConfig c;
  c.percentile = 1.5;
  refused(View(0.3f, 0.1f), c, "ObjectTopConfig.percentile");
  c = {};
  c.min_pixels = 0;
  refused(View(0.3f, 0.1f), c, "ObjectTopConfig.min_pixels");
  c = {};
  c.min_above_table_m = -1;
  refused(View(0.3f, 0.1f), c, "ObjectTopConfig.min_above_table_m");
  RgbdImage nan = View(0.3f, 0.1f);
  nan.depth[5] = std::nanf("");
  refused(nan, {}, "FindObjectTop");
}

}  // namespace
}  // namespace rarbot::runtime
