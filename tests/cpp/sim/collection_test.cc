// Algorithm 1 in simulation: labels are d^E of the visited poses, poses cover the protocol's
// start region, the object is not disturbed, the demonstration is written to a real buffer and
// the same seed gives the same first observation bytes.
#include "rarbot/sim/collection.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "test_support.h"

namespace rarbot::sim {
namespace {

TEST(Collection, SamplerCoversTheStartRegionAndIsDeterministic) {
  const Catalog c = Catalog::Procedural(0);
  World w(c.Get("can_train_0"));
  w.Reset(0);
  const Pose4 b = BottleneckInWorld(w);
  const auto a = SamplePoses(w, b, 2000, 5), a2 = SamplePoses(w, b, 2000, 5);
  ASSERT_EQ(a.size(), 2000u);
  EXPECT_EQ(a, a2);
  double max_z = 0, max_x = 0;
  int near = 0;
  for (const Pose4& p : a) {
    max_z = std::max(max_z, p.z - w.table_height());
    max_x = std::max(max_x, std::abs(p.x));
    near += (p.Translation() - b.Translation()).norm() < 0.08;
    EXPECT_GE(p.z, b.z - 0.05 - 1e-12);
  }
  EXPECT_GT(max_z, 0.65);                    // reaches the 70 cm start height
  EXPECT_GT(max_x, 0.8 * w.table_half_x());  // and the table's edge
  EXPECT_GT(near, 700);                      // denser near the bottleneck
}

TEST(Collection, FarPosesKeepTheBottleneckViewInSight) {
  // Every far pose sees the point the camera looks at from b^W (within the field of view); the
  // protocol's start pose would be one of them. (Near poses, Gaussian around b^W, may lose it in
  // their tails: only far ones are drawn here.)
  const Catalog c = Catalog::Procedural(0);
  World w(c.Get("box_train_0"));
  w.Reset(2);
  const Pose4 b = BottleneckInWorld(w);
  const Vec3 o = w.config().wrist_camera_offset;
  const Vec3 cam_b = EndEffectorToSE3(b) * o;
  const Vec3 target(cam_b.x(), cam_b.y(), w.table_height() + 0.05);
  const double half_fov = w.config().wrist_camera.fovy_deg / 2;
  PoseSampler only_far;
  only_far.near_fraction = 0;
  int far = 0;
  for (const Pose4& p : SamplePoses(w, b, 2000, 7, only_far)) {
    far += (p.Translation() - b.Translation()).norm() > 0.15;
    // The camera's optical axis is +z_E (straight down); off-axis angle of the target.
    const Vec3 in_e = EndEffectorToSE3(p).inverse() * target - o;
    const double deg = std::atan2(std::hypot(in_e.x(), in_e.y()), in_e.z()) * 180 / M_PI;
    EXPECT_LT(deg, half_fov) << p.x << " " << p.y << " " << p.z;
  }
  EXPECT_GT(far, 1000);  // most of them well away from b^W
  PoseSampler bad;
  bad.far_view_fraction = 0;
  EXPECT_THROW(SamplePoses(w, b, 1, 0, bad), std::invalid_argument);
}

TEST(Collection, CollectsLabelledObservationsAndWritesTheBuffer) {
  const Catalog c = Catalog::Procedural(0);
  CollectionConfig cfg;
  cfg.observations = 6;
  cfg.seed = 3;
  cfg.demo_settle = 0.1;
  const CollectionResult r = CollectObject(c.Get("can_train_0"), cfg);
  const Demonstration& d = r.demo;
  ASSERT_EQ(d.num_observations(), 6u);
  EXPECT_TRUE(r.status.success) << r.status.detail;
  for (std::size_t i = 0; i < d.num_observations(); ++i) {
    const Pose4 back = ApplyDisplacement(d.obs_pose[i], d.obs_label[i]);
    EXPECT_NEAR(back.x, d.bottleneck_pose.x, 1e-9);
    EXPECT_NEAR(back.z, d.bottleneck_pose.z, 1e-9);
  }
  EXPECT_GT(d.num_steps(), 20u);
  EXPECT_DOUBLE_EQ(d.dt, 0.05);
  // Different poses give different pictures.
  const std::size_t n = static_cast<std::size_t>(d.height()) * d.width() * 3;
  EXPECT_FALSE(std::equal(d.obs_rgb.begin(), d.obs_rgb.begin() + n, d.obs_rgb.begin() + n));

  // Same seed, same first observation bytes.
  const CollectionResult r2 = CollectObject(c.Get("can_train_0"), cfg);
  EXPECT_TRUE(std::equal(d.obs_rgb.begin(), d.obs_rgb.begin() + n, r2.demo.obs_rgb.begin()));
  EXPECT_EQ(d.obs_pose, r2.demo.obs_pose);

  rarbot::testing::TempDir dir;
  MemoryBuffer buffer = MemoryBuffer::Create(dir.path() / "buf");
  const std::string name = buffer.Append(d);
  const Demonstration loaded = MemoryBuffer::Open(dir.path() / "buf").Load(name);
  EXPECT_EQ(loaded.object_id, "can_train_0");
  EXPECT_EQ(loaded.obs_rgb, d.obs_rgb);
  // What alignment training needs to label a symmetric object's observations.
  const auto attrs = nlohmann::json::parse(loaded.attributes_json);
  EXPECT_EQ(attrs.at("rotational_symmetry").get<int>(), 0);  // a can
  EXPECT_EQ(attrs.at("placement").size(), 3u);
  const auto cam = attrs.at("wrist_camera_in_yaw_frame").get<std::vector<double>>();
  ASSERT_EQ(cam.size(), 3u);
  EXPECT_NEAR(std::hypot(cam[0], cam[1]), 0.07, 1e-9);  // WorldConfig::wrist_camera_offset
  EXPECT_EQ(loaded.num_steps(), d.num_steps());
}

// The frames of the demonstration (the baselines' training data): one wrist observation per
// trajectory step, the first the bottleneck view (the demonstration starts at b^W), the last
// after the task motion; recording them changes nothing else of the collection.
TEST(Collection, RecordsOneFramePerStepAndChangesNothingElse) {
  const Catalog c = Catalog::Procedural(0);
  CollectionConfig cfg;
  cfg.observations = 4;
  cfg.seed = 5;
  cfg.demo_settle = 0.1;
  const CollectionResult with = CollectObject(c.Get("can_train_0"), cfg);  // and the approach
  cfg.record_approach = false;
  const CollectionResult no_approach = CollectObject(c.Get("can_train_0"), cfg);
  cfg.record_frames = false;
  cfg.record_approach = true;  // ignored without frames
  const CollectionResult without = CollectObject(c.Get("can_train_0"), cfg);
  const Demonstration& d = with.demo;
  ASSERT_TRUE(d.has_frames());
  ASSERT_TRUE(d.has_approach());
  EXPECT_FALSE(without.demo.has_frames());
  EXPECT_FALSE(without.demo.has_approach());
  EXPECT_FALSE(no_approach.demo.has_approach());
  // The approach's rehearsal is rewound: bottleneck image and trajectory frames are the same
  // bytes as without it (and everything below is compared with the run without frames).
  EXPECT_EQ(d.bottleneck.rgb, no_approach.demo.bottleneck.rgb);
  EXPECT_EQ(d.bottleneck.depth, no_approach.demo.bottleneck.depth);
  EXPECT_EQ(d.traj_rgb, no_approach.demo.traj_rgb);
  EXPECT_EQ(d.traj_depth, no_approach.demo.traj_depth);
  EXPECT_EQ(d.obs_rgb, no_approach.demo.obs_rgb);
  const std::size_t px = static_cast<std::size_t>(d.height()) * d.width();
  ASSERT_EQ(d.traj_rgb.size(), d.num_steps() * px * 3);
  ASSERT_EQ(d.traj_depth.size(), d.num_steps() * px);
  d.Validate("<test>");
  // Same poses, observations, trajectory and outcome with or without the frames.
  EXPECT_EQ(d.obs_pose, without.demo.obs_pose);
  EXPECT_EQ(d.obs_rgb, without.demo.obs_rgb);
  EXPECT_EQ(d.obs_depth, without.demo.obs_depth);
  ASSERT_EQ(d.num_steps(), without.demo.num_steps());
  for (std::size_t k = 0; k < d.num_steps(); ++k)
    EXPECT_EQ(d.traj_twist[k].ToVector(), without.demo.traj_twist[k].ToVector()) << k;
  EXPECT_EQ(d.traj_gripper, without.demo.traj_gripper);
  EXPECT_EQ(with.status.success, without.status.success);
  EXPECT_EQ(with.status.detail, without.status.detail);
  // Frame 0 is taken at b^W, where the bottleneck image was: nearly the same picture (the
  // gripper has settled a little since); the last frame, after the lift, is not.
  auto mean_abs_depth_diff = [&](std::size_t frame) {
    double sum = 0;
    for (std::size_t i = 0; i < px; ++i)
      sum += std::abs(d.traj_depth[frame * px + i] - d.bottleneck.depth[i]);
    return sum / static_cast<double>(px);
  };
  EXPECT_LT(mean_abs_depth_diff(0), 0.005);
  EXPECT_GT(mean_abs_depth_diff(d.num_steps() - 1), 5 * mean_abs_depth_diff(0));
  rarbot::testing::TempDir dir;
  MemoryBuffer buffer = MemoryBuffer::Create(dir.path() / "buf");
  const Demonstration loaded = buffer.Load(buffer.Append(d));
  EXPECT_EQ(loaded.traj_rgb, d.traj_rgb);
  EXPECT_EQ(loaded.traj_depth, d.traj_depth);
  EXPECT_EQ(loaded.approach_rgb, d.approach_rgb);
  EXPECT_EQ(loaded.approach_gripper, d.approach_gripper);
  ASSERT_EQ(loaded.num_approach_steps(), d.num_approach_steps());
  for (std::size_t k = 0; k < d.num_approach_steps(); ++k)
    EXPECT_EQ(loaded.approach_twist[k].ToVector(), d.approach_twist[k].ToVector()) << k;
}

TEST(Collection, RecordsTheApproachFromTheEpisodeStartPose) {
  const Catalog c = Catalog::Procedural(0);
  CollectionConfig cfg;
  cfg.observations = 2;
  cfg.seed = 5;
  cfg.demo_settle = 0.1;
  const ObjectSpec& spec = c.Get("can_train_0");
  const Demonstration d = CollectObject(spec, cfg).demo;
  ASSERT_TRUE(d.has_approach());
  d.Validate("<test>");
  const std::size_t a = d.num_approach_steps(),
                    px = static_cast<std::size_t>(d.height()) * d.width();
  ASSERT_EQ(d.approach_depth.size(), a * px);
  // From the scene's start pose (where the protocol's episodes begin), integrated at the
  // demo's dt, the twists end at b^W, within the simulator's speed limits, from rest to rest.
  World w(spec);
  w.Reset(cfg.seed);
  SE3 T = EndEffectorToSE3(w.StartPose());
  double peak = 0;
  for (std::size_t k = 0; k < a; ++k) {
    T = IntegrateTwist(T, d.approach_twist[k], d.dt);
    peak = std::max(peak, d.approach_twist[k].v.norm());
    EXPECT_LT(d.approach_twist[k].w.norm(), 1.5);
    EXPECT_EQ(d.approach_gripper[k], 0.0);  // a grasp object: open all the way
  }
  EXPECT_LT((T.translation() - EndEffectorToSE3(d.bottleneck_pose).translation()).norm(), 1e-9);
  EXPECT_GT(peak, 0.1);
  EXPECT_LT(peak, 0.25);
  EXPECT_LT(d.approach_twist.front().v.norm(), 0.02);
  EXPECT_LT(d.approach_twist.back().v.norm(), 0.02);
  // Frame 0 is the start pose's view (the whole table, far below): not the bottleneck image;
  // the last frame, one small step before b^W, nearly is.
  auto mean_depth_diff = [&](std::size_t frame) {
    double sum = 0;
    for (std::size_t i = 0; i < px; ++i)
      sum += std::abs(d.approach_depth[frame * px + i] - d.bottleneck.depth[i]);
    return sum / static_cast<double>(px);
  };
  EXPECT_GT(mean_depth_diff(0), 0.2);
  EXPECT_LT(mean_depth_diff(a - 1), 0.01);
  const auto attrs = nlohmann::json::parse(d.attributes_json);
  EXPECT_EQ(attrs["approach_steps"], a);
  EXPECT_LT(attrs["approach_final_gap_m"].get<double>(), 0.005);
}

TEST(Collection, DemosPerObjectCollectsOnePlacementEach) {
  EXPECT_EQ(PlacementSeed(7, 0), 7u);
  EXPECT_NE(PlacementSeed(7, 1), PlacementSeed(8, 0));
  EXPECT_NE(PlacementSeed(7, 1), PlacementSeed(7, 2));
  EXPECT_THROW(PlacementSeed(7, -1), std::invalid_argument);
  const Catalog c = Catalog::Procedural(0);
  CollectionConfig cfg;
  cfg.observations = 2;
  cfg.seed = 3;
  cfg.demo_settle = 0.1;
  cfg.record_frames = false;
  cfg.demos_per_object = 2;
  rarbot::testing::TempDir dir;
  const auto names = CollectToBuffer({c.Get("can_train_0")}, dir.path() / "buf", cfg);
  ASSERT_EQ(names.size(), 2u);
  const MemoryBuffer buffer = MemoryBuffer::Open(dir.path() / "buf");
  const Demonstration d0 = buffer.Load(names[0]), d1 = buffer.Load(names[1]);
  EXPECT_EQ(d0.object_id, d1.object_id);
  const auto a0 = nlohmann::json::parse(d0.attributes_json),
             a1 = nlohmann::json::parse(d1.attributes_json);
  EXPECT_EQ(a0["placement_index"], 0);
  EXPECT_EQ(a1["placement_index"], 1);
  EXPECT_EQ(a0["seed"], 3u);
  EXPECT_EQ(a1["seed"], PlacementSeed(3, 1));
  EXPECT_NE(a0["placement"], a1["placement"]);
  EXPECT_GT((d0.bottleneck_pose.Translation() - d1.bottleneck_pose.Translation()).norm(), 1e-3);
  // Placement 0 is exactly the one-per-object collection of the same seed.
  cfg.demos_per_object = 1;
  EXPECT_EQ(CollectObject(c.Get("can_train_0"), cfg).demo.obs_rgb, d0.obs_rgb);
  cfg.demos_per_object = 0;
  EXPECT_THROW(CollectToBuffer({c.Get("can_train_0")}, dir.path() / "buf", cfg),
               std::invalid_argument);
}

TEST(Collection, HeldObjectsTravelWithTheGripper) {
  const Catalog c = Catalog::Procedural(0);
  CollectionConfig cfg;
  cfg.observations = 3;
  cfg.demo_settle = 0.1;
  const CollectionResult r = CollectObject(c.Get("toaster_train_0"), cfg);
  EXPECT_TRUE(r.status.success) << r.status.detail;  // the slice was still held after collection
}

}  // namespace
}  // namespace rarbot::sim
