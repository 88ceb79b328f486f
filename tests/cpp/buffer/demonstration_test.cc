#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

#include "buffer_fixtures.h"
#include "rarbot/buffer.h"

namespace rarbot {
namespace {

using testing::RandomDemonstration;
using Kind = BufferError::Kind;

// Runs Validate on a mutated copy and returns the error (fails the test if none).
BufferError ValidateError(const std::function<void(Demonstration&)>& mutate,
                          bool observations = true) {
  Demonstration d = RandomDemonstration(1);
  mutate(d);
  try {
    d.Validate("demo_x.h5", observations);
  } catch (const BufferError& e) {
    return e;
  }
  ADD_FAILURE() << "no BufferError";
  return BufferError(Kind::kInvalid, "", "", "", "");
}

TEST(Demonstration, RandomIsValid) {
  EXPECT_NO_THROW(RandomDemonstration(3).Validate("<memory>"));
  EXPECT_EQ(RandomDemonstration(3).num_observations(), 4u);
}

TEST(Demonstration, NanLabelNamesFileAndField) {
  BufferError e = ValidateError([](Demonstration& d) { d.obs_label[2].y = std::nan(""); });
  EXPECT_EQ(e.kind(), Kind::kInvalid);
  EXPECT_EQ(e.file(), "demo_x.h5");
  EXPECT_EQ(e.field(), "observations/label");
  EXPECT_EQ(e.expected(), "finite values");
  EXPECT_NE(std::string(e.what()).find("demo_x.h5: observations/label: expected finite values"),
            std::string::npos);
}

TEST(Demonstration, ShapeErrors) {
  EXPECT_EQ(ValidateError([](Demonstration& d) { d.obs_rgb.pop_back(); }).field(),
            "observations/rgb");
  EXPECT_EQ(ValidateError([](Demonstration& d) { d.obs_depth.push_back(1); }).field(),
            "observations/depth");
  EXPECT_EQ(ValidateError([](Demonstration& d) { d.obs_label.pop_back(); }).field(),
            "observations/label");
  EXPECT_EQ(ValidateError([](Demonstration& d) { d.bottleneck.depth.pop_back(); }).field(),
            "bottleneck/depth");
  EXPECT_EQ(ValidateError([](Demonstration& d) { d.traj_gripper.pop_back(); }).field(),
            "trajectory/gripper");
  EXPECT_EQ(ValidateError([](Demonstration& d) { d.traj_twist.clear(); }).field(),
            "trajectory/twist");
  EXPECT_EQ(ValidateError([](Demonstration& d) { d.bottleneck.height = 0; }).kind(), Kind::kShape);
  EXPECT_EQ(ValidateError([](Demonstration& d) {
              d.obs_pose.clear();
              d.obs_label.clear();
            }).field(),
            "observations/pose");
}

TEST(Demonstration, ValueErrors) {
  EXPECT_EQ(ValidateError([](Demonstration& d) { d.traj_gripper[0] = 1.5; }).field(),
            "trajectory/gripper");
  EXPECT_EQ(ValidateError([](Demonstration& d) { d.dt = 0; }).field(), "trajectory@dt");
  EXPECT_EQ(ValidateError([](Demonstration& d) { d.split = "test"; }).field(), "split");
  EXPECT_EQ(ValidateError([](Demonstration& d) { d.task = ""; }).field(), "task");
  EXPECT_EQ(ValidateError([](Demonstration& d) { d.attributes_json = "[1]"; }).field(),
            "attributes_json");
  EXPECT_EQ(ValidateError([](Demonstration& d) {
              d.attributes_json = "{\"unterminated\": [1, 2";
            }).field(),
            "attributes_json");
  EXPECT_EQ(ValidateError([](Demonstration& d) {
              d.bottleneck_pose.theta = std::numeric_limits<double>::infinity();
            }).field(),
            "bottleneck/pose");
  EXPECT_EQ(ValidateError([](Demonstration& d) { d.traj_twist[1].w.x() = std::nan(""); }).field(),
            "trajectory/twist");
}

TEST(Demonstration, WithoutObservations) {
  Demonstration d = RandomDemonstration(2);
  EXPECT_EQ(ValidateError([](Demonstration&) {}, /*observations=*/false).field(), "observations");
  d.obs_rgb.clear();
  d.obs_depth.clear();
  d.obs_pose.clear();
  d.obs_label.clear();
  EXPECT_NO_THROW(d.Validate("<memory>", false));
}

}  // namespace
}  // namespace rarbot
