// FitObservation against the simulator's own renders: a 256x256 and a 4:3 192x256 wrist view
// fitted to 128x128 must look like the 128x128 render of the same scene, and carry the pinhole
// model that a 128x128 camera of the same lens has.
#include "rarbot/runtime/image_fit.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <set>
#include <vector>

#include "rarbot/sim/catalog.h"
#include "rarbot/sim/demonstrator.h"
#include "rarbot/sim/renderer.h"
#include "rarbot/sim/world.h"

namespace rarbot::runtime {
namespace {

// The wrist view of the mug at its bottleneck, with a camera of `height` x `width` pixels.
RgbdImage Render(int height, int width) {
  sim::WorldConfig cfg;
  cfg.settle_time = 0.02;
  cfg.wrist_camera = {height, width, 42.0};
  sim::World world(sim::Catalog::Procedural(0).Get("mug_train_0"), cfg);
  world.Reset(3);
  sim::Renderer renderer(world);
  world.TeleportGripper(EndEffectorToSE3(sim::BottleneckInWorld(world)));
  return renderer.RenderWrist(world);
}

double MeanAbsRgb(const RgbdImage& a, const RgbdImage& b) {
  double sum = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) sum += std::abs(a.rgb[i] - b.rgb[i]);
  return sum / static_cast<double>(a.rgb.size());
}

double MedianAbsDepth(const RgbdImage& a, const RgbdImage& b) {
  std::vector<double> d(a.depth.size());
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = std::abs(a.depth[i] - b.depth[i]);
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

TEST(FitObservation, LargerSquareRenderFitsTheSmallRender) {
  const RgbdImage big = Render(256, 256), small = Render(128, 128);
  const FittedObservation fit =
      FitObservation(big, CameraModel::FromFovy(256, 256, 42.0, 0.0, -0.07), 128, 128);
  ASSERT_EQ(fit.image.height, 128);
  ASSERT_EQ(fit.image.width, 128);
  EXPECT_LT(MeanAbsRgb(fit.image, small), 6.0);
  EXPECT_LT(MedianAbsDepth(fit.image, small), 2e-3);
  const CameraModel want = CameraModel::FromFovy(128, 128, 42.0, 0.0, -0.07);
  ASSERT_TRUE(fit.camera.has_value());
  EXPECT_NEAR(fit.camera->fx, want.fx, 1e-9);
  EXPECT_NEAR(fit.camera->fy, want.fy, 1e-9);
  EXPECT_NEAR(fit.camera->cx, want.cx, 1e-9);
  EXPECT_NEAR(fit.camera->cy, want.cy, 1e-9);
  EXPECT_EQ(fit.camera->offset_y_m, -0.07);
  EXPECT_NEAR(fit.camera->FovyDeg(), 42.0, 1e-9);
}

// A 4:3 camera with the same vertical field of view: the centre crop drops the sides, and what
// is left is the square camera's view.
TEST(FitObservation, WideRenderIsCroppedToTheSquareView) {
  const RgbdImage wide = Render(192, 256), small = Render(128, 128);
  const FittedObservation fit =
      FitObservation(wide, CameraModel::FromFovy(192, 256, 42.0), 128, 128);
  EXPECT_LT(MeanAbsRgb(fit.image, small), 6.0);
  EXPECT_LT(MedianAbsDepth(fit.image, small), 2e-3);
  const CameraModel want = CameraModel::FromFovy(128, 128, 42.0);
  EXPECT_NEAR(fit.camera->fx, want.fx, 1e-9);
  EXPECT_NEAR(fit.camera->cx, want.cx, 1e-9);
  EXPECT_NEAR(fit.camera->cy, want.cy, 1e-9);
}

// Depth is resampled by nearest neighbour: every depth out is one that was measured.
TEST(FitObservation, DepthIsNeverInterpolated) {
  const RgbdImage big = Render(256, 256);
  const FittedObservation fit = FitObservation(big, std::nullopt, 100, 100);
  const std::set<float> measured(big.depth.begin(), big.depth.end());
  for (float d : fit.image.depth) ASSERT_TRUE(measured.count(d)) << d;
  EXPECT_FALSE(fit.camera.has_value());
}

TEST(FitObservation, SameSizeIsUnchangedAndBadInputIsNamed) {
  RgbdImage image(4, 6);
  std::fill(image.depth.begin(), image.depth.end(), 0.5f);
  image.rgb[5] = 200;
  const FittedObservation same = FitObservation(image, std::nullopt, 4, 6);
  EXPECT_EQ(same.image.rgb, image.rgb);
  EXPECT_EQ(same.image.depth, image.depth);
  EXPECT_THROW(FitObservation(image, std::nullopt, 0, 6), std::invalid_argument);
  try {
    FitObservation(image, CameraModel::FromFovy(8, 8, 42.0), 2, 2);
    FAIL() << "a camera model of another size was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("8x8"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("4x6"), std::string::npos) << e.what();
  }
  image.depth[3] = std::nanf("");
  EXPECT_THROW(FitObservation(image, std::nullopt, 2, 3), std::invalid_argument);
}

}  // namespace
}  // namespace rarbot::runtime
