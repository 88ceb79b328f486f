#include "rarbot/runtime/registration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#if defined(RARBOT_HAS_sim)
#include "rarbot/sim/catalog.h"
#include "rarbot/sim/demonstrator.h"
#include "rarbot/sim/renderer.h"
#include "rarbot/sim/world.h"
#endif

namespace rarbot::runtime {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// A flat table 30 cm below the camera, seen as nothing but its depth.
RgbdImage FlatTable(int size = 64) {
  RgbdImage im(size, size);
  for (auto& d : im.depth) d = 0.3f;
  for (auto& c : im.rgb) c = 128;
  return im;
}

TEST(Registration, RejectsImagesOfDifferentSizes) {
  try {
    RegisterToGoal(FlatTable(64), FlatTable(32), {});
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("live image 64x64 and goal image 32x32"),
              std::string::npos)
        << e.what();
  }
  RgbdImage broken = FlatTable(64);
  broken.depth.pop_back();
  EXPECT_THROW(RegisterToGoal(broken, FlatTable(64), {}), std::invalid_argument);
  RgbdImage hole = FlatTable(64);
  hole.depth[5] = std::nanf("");  // not an observation (CheckObservation)
  EXPECT_THROW(RegisterToGoal(FlatTable(64), hole, {}), std::invalid_argument);
}

TEST(Registration, RejectsBadConfigNamingTheField) {
  RegistrationConfig c;
  c.gaussian_filter_size = 4;
  try {
    ValidateRegistrationConfig(c);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("RegistrationConfig.gaussian_filter_size"),
              std::string::npos);
  }
  c = {};
  c.fovy_deg = 0;
  EXPECT_THROW(ValidateRegistrationConfig(c), std::invalid_argument);
  c = {};
  c.pyramid_levels = 4;  // 64 px >> 3 = 8 px at the coarsest
  EXPECT_THROW(RegisterToGoal(FlatTable(64), FlatTable(64), c), std::invalid_argument);
}

TEST(Registration, AViewWithoutStructureIsNotTrusted) {
  // Nothing but the table: no shape to register, so ECC cannot converge (or correlates badly).
  const Registration r = RegisterToGoal(FlatTable(), FlatTable(), {});
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.reason.empty());
}

#if defined(RARBOT_HAS_sim)

TEST(Registration, CameraDefaultsAreTheSimulators) {
  const sim::WorldConfig w;
  const RegistrationConfig r;
  EXPECT_EQ(r.fovy_deg, w.wrist_camera.fovy_deg);
  // The camera's offset is in the gripper body's frame, flipped (GripperDown) from the yaw frame.
  const Vec3 in_yaw = GripperDown() * w.wrist_camera_offset;
  EXPECT_NEAR(r.camera_x_m, in_yaw.x(), 1e-12);
  EXPECT_NEAR(r.camera_y_m, in_yaw.y(), 1e-12);
}

// Renders the wrist view of catalog object `name` at its bottleneck (the goal) and at poses near
// it, as collection does (gripper teleported, geometry only).
class NearTheBottleneck : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    sim::WorldConfig cfg;
    cfg.settle_time = 0.02;
    world_ = std::make_unique<sim::World>(sim::Catalog::Procedural(0).Get(GetParam()), cfg);
    world_->Reset(3);
    renderer_ = std::make_unique<sim::Renderer>(*world_);
    b_ = sim::BottleneckInWorld(*world_);
    goal_ = View(b_);
  }
  RgbdImage View(const Pose4& p) {
    world_->TeleportGripper(EndEffectorToSE3(p));
    return renderer_->RenderWrist(*world_);
  }
  std::unique_ptr<sim::World> world_;
  std::unique_ptr<sim::Renderer> renderer_;
  Pose4 b_;
  RgbdImage goal_;
};

// One registration is accurate to about a tenth of the displacement (the object's depth stands
// for the whole scene's), and executing it again and again converges far inside the 5 mm / 2
// degree bar: what the servo loop's refinement does.
TEST_P(NearTheBottleneck, OneStepIsCloseAndRepeatedStepsConverge) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> t(-0.01, 0.01), a(-6 * kDeg, 6 * kDeg);
  for (int trial = 0; trial < 4; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    Pose4 p = ApplyDisplacement(b_, {t(rng), t(rng), t(rng), a(rng)});
    const Pose4 truth = DisplacementInEndEffector(p, b_);
    const Registration first = RegisterToGoal(View(p), goal_, {});
    ASSERT_TRUE(first.ok) << first.reason;
    EXPECT_GT(first.correlation, 0.5);
    const Pose4& d = first.displacement;
    EXPECT_LT((d.Translation() - truth.Translation()).norm(),
              0.5e-3 + 0.15 * truth.Translation().norm())
        << ToString(d) << " against " << ToString(truth);
    EXPECT_LT(std::abs(d.theta - truth.theta), 0.5 * kDeg + 0.1 * std::abs(truth.theta))
        << ToString(d) << " against " << ToString(truth);
    for (int k = 0; k < 4; ++k) {
      const Registration r = RegisterToGoal(View(p), goal_, {});
      ASSERT_TRUE(r.ok) << r.reason;
      p = ApplyDisplacement(p, r.displacement);
    }
    const Pose4 left = DisplacementInEndEffector(p, b_);
    EXPECT_LT(left.Translation().norm(), 0.5e-3) << ToString(left);
    EXPECT_LT(std::abs(left.theta), 0.25 * kDeg) << ToString(left);
  }
}

// The mug's turn shows only through its handle, the toaster's through its ends, the teapot's
// through its spout: the objects the network turns least well near the bottleneck.
INSTANTIATE_TEST_SUITE_P(Catalog, NearTheBottleneck,
                         ::testing::Values("mug_train_0", "toaster_train_0", "teapot_train_0",
                                           "box_intra_0"));

TEST(Registration, TranslationOnlyNeverTurns) {
  sim::WorldConfig cfg;
  cfg.settle_time = 0.02;
  sim::World w(sim::Catalog::Procedural(0).Get("can_train_0"), cfg);
  w.Reset(3);
  sim::Renderer renderer(w);
  const Pose4 b = sim::BottleneckInWorld(w);
  w.TeleportGripper(EndEffectorToSE3(b));
  const RgbdImage goal = renderer.RenderWrist(w);
  const Pose4 p = ApplyDisplacement(b, {0.006, -0.004, 0.0, 0.0});
  w.TeleportGripper(EndEffectorToSE3(p));
  const Registration r = RegisterToGoal(renderer.RenderWrist(w), goal, {}, /*rotate=*/false);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_EQ(r.displacement.theta, 0.0);
  const Pose4 truth = DisplacementInEndEffector(p, b);
  EXPECT_LT((r.displacement.Translation() - truth.Translation()).norm(), 1.5e-3)
      << ToString(r.displacement) << " against " << ToString(truth);
}

#endif  // RARBOT_HAS_sim

}  // namespace
}  // namespace rarbot::runtime
