// Random but valid demonstrations for the buffer's tests (and anyone consuming the buffer).
#pragma once

#include <gtest/gtest.h>

#include <random>
#include <string>

#include "rarbot/buffer.h"

namespace rarbot::testing {

inline Demonstration RandomDemonstration(unsigned seed, int h = 16, int w = 16, int n = 4,
                                         int t = 6) {
  std::mt19937 gen(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_real_distribution<float> depth(0.1f, 1.0f);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto pose = [&] { return Pose4{normal(gen), normal(gen), normal(gen), normal(gen)}; };
  Demonstration d;
  d.object_id = "mug_" + std::to_string(seed);
  d.object_class = "mug";
  d.task = "grasp";
  d.split = "train";
  d.bottleneck_pose = pose();
  d.bottleneck = RgbdImage(h, w);
  for (auto& v : d.bottleneck.rgb) v = static_cast<std::uint8_t>(byte(gen));
  for (auto& v : d.bottleneck.depth) v = depth(gen);
  const size_t pixels = static_cast<size_t>(h) * static_cast<size_t>(w);
  d.obs_rgb.resize(static_cast<size_t>(n) * pixels * 3);
  for (auto& v : d.obs_rgb) v = static_cast<std::uint8_t>(byte(gen));
  d.obs_depth.resize(static_cast<size_t>(n) * pixels);
  for (auto& v : d.obs_depth) v = depth(gen);
  for (int i = 0; i < n; ++i) {
    d.obs_pose.push_back(pose());
    d.obs_label.push_back(pose());
  }
  for (int k = 0; k < t; ++k) {
    Twist tw;
    tw.v = Vec3(normal(gen), normal(gen), normal(gen));
    tw.w = Vec3(normal(gen), normal(gen), normal(gen));
    d.traj_twist.push_back(tw);
    d.traj_gripper.push_back(unit(gen));
  }
  d.dt = 0.05;
  d.attributes_json = "{\"seed\": " + std::to_string(seed) + "}";
  return d;
}

// Adds random frames (one RGB-D image per trajectory step) to `d`.
inline void AddRandomFrames(Demonstration& d, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_real_distribution<float> depth(0.1f, 1.0f);
  const size_t n = d.num_steps() * static_cast<size_t>(d.height()) * static_cast<size_t>(d.width());
  d.traj_rgb.resize(n * 3);
  for (auto& v : d.traj_rgb) v = static_cast<std::uint8_t>(byte(gen));
  d.traj_depth.resize(n);
  for (auto& v : d.traj_depth) v = depth(gen);
}

// An approach of `steps` random twists (gripper 0/1 alternating) and frames; needs frames.
inline void AddRandomApproach(Demonstration& d, size_t steps, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_real_distribution<float> depth(0.1f, 1.0f);
  d.approach_twist.resize(steps);
  d.approach_gripper.resize(steps);
  for (size_t k = 0; k < steps; ++k) {
    d.approach_twist[k].v = Vec3(u(gen), u(gen), u(gen));
    d.approach_twist[k].w = Vec3(u(gen), u(gen), u(gen));
    d.approach_gripper[k] = static_cast<double>(k % 2);
  }
  const size_t n = steps * static_cast<size_t>(d.height()) * static_cast<size_t>(d.width());
  d.approach_rgb.resize(n * 3);
  for (auto& v : d.approach_rgb) v = static_cast<std::uint8_t>(byte(gen));
  d.approach_depth.resize(n);
  for (auto& v : d.approach_depth) v = depth(gen);
}

// Field-by-field, bit-exact comparison (EXPECTs name the field).
inline void ExpectSameDemo(const Demonstration& a, const Demonstration& b,
                           bool observations = true) {
  EXPECT_EQ(a.object_id, b.object_id);
  EXPECT_EQ(a.object_class, b.object_class);
  EXPECT_EQ(a.task, b.task);
  EXPECT_EQ(a.split, b.split);
  EXPECT_EQ(a.bottleneck_pose, b.bottleneck_pose);
  EXPECT_EQ(a.bottleneck.height, b.bottleneck.height);
  EXPECT_EQ(a.bottleneck.width, b.bottleneck.width);
  EXPECT_EQ(a.bottleneck.rgb, b.bottleneck.rgb);
  EXPECT_EQ(a.bottleneck.depth, b.bottleneck.depth);
  if (observations) {
    EXPECT_EQ(a.obs_rgb, b.obs_rgb);
    EXPECT_EQ(a.obs_depth, b.obs_depth);
    EXPECT_EQ(a.obs_pose, b.obs_pose);
    EXPECT_EQ(a.obs_label, b.obs_label);
    EXPECT_EQ(a.traj_rgb, b.traj_rgb);
    EXPECT_EQ(a.traj_depth, b.traj_depth);
    EXPECT_EQ(a.approach_rgb, b.approach_rgb);
    EXPECT_EQ(a.approach_depth, b.approach_depth);
  }
  ASSERT_EQ(a.approach_twist.size(), b.approach_twist.size());
  for (size_t k = 0; k < a.approach_twist.size(); ++k)
    EXPECT_EQ(a.approach_twist[k].ToVector(), b.approach_twist[k].ToVector()) << "approach " << k;
  EXPECT_EQ(a.approach_gripper, b.approach_gripper);
  ASSERT_EQ(a.traj_twist.size(), b.traj_twist.size());
  for (size_t k = 0; k < a.traj_twist.size(); ++k) {
    EXPECT_EQ(a.traj_twist[k].v, b.traj_twist[k].v) << "twist " << k;
    EXPECT_EQ(a.traj_twist[k].w, b.traj_twist[k].w) << "twist " << k;
  }
  EXPECT_EQ(a.traj_gripper, b.traj_gripper);
  EXPECT_EQ(a.dt, b.dt);
  EXPECT_EQ(a.attributes_json, b.attributes_json);
}

}  // namespace rarbot::testing
