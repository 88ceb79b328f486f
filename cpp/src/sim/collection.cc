#include "rarbot/sim/collection.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "mjcf_builder.h"
#include "rarbot/buffer_schema.h"
#include "rarbot/sim/sim_robot.h"

namespace rarbot::sim {
namespace {

// The gripper carries the held object and the particles rigidly while poses are visited.
struct Carried {
  int body = -1;  // a floating body (free joint, or x/y/z slides for the particles)
  SE3 in_gripper;
};

}  // namespace

SamplingRegion CollectionRegion(const World& world, const PoseSampler& s) {
  SamplingRegion r;
  const double hx = world.table_half_x() - s.table_margin,
               hy = world.table_half_y() - s.table_margin;
  r.x_min = -hx;
  r.x_max = hx;
  r.y_min = -hy;
  r.y_max = hy;
  r.z_max = world.table_height() + s.max_height;
  r.camera_in_yaw_frame = WristCameraPosition({0, 0, 0, 0}, world.config());
  r.tan_half_fovy = std::tan(world.config().wrist_camera.fovy_deg * M_PI / 360.0);
  r.view_surface_z = world.table_height() + 0.05;  // the objects' mid-height (~5 cm)
  return r;
}

std::vector<Pose4> SamplePoses(const World& world, const Pose4& b, int count, std::uint64_t seed,
                               const PoseSampler& s) {
  return SampleCollectionPoses(CollectionRegion(world, s), b, count, seed, s);
}

std::uint64_t PlacementSeed(std::uint64_t seed, int placement) {
  if (placement < 0)
    throw std::invalid_argument("collection: placement must be >= 0, got " +
                                std::to_string(placement));
  if (placement == 0) return seed;
  // SplitMix64 of the pair: placement k of seed s is not placement k - 1 of seed s + 1.
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * static_cast<std::uint64_t>(placement);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

CollectionResult CollectObject(const ObjectSpec& object, const CollectionConfig& config,
                               const CollectionProgress& progress) {
  if (config.observations < 1)
    throw std::invalid_argument("collection: observations must be >= 1, got " +
                                std::to_string(config.observations));
  const std::string who = "collection of '" + object.name + "'";
  const std::uint64_t seed = PlacementSeed(config.seed, config.placement);
  auto world = std::make_shared<World>(object);
  const ObjectPlacement placement = world->Reset(seed);
  auto renderer = std::make_shared<Renderer>(*world);
  SimRobotConfig rc;
  rc.gripper_timeout = 0;  // streamed gripper commands: the recorded demo replays identically
  SimRobot robot(world, renderer, rc);
  CollectionResult result;
  Demonstration& demo = result.demo;

  // The approach, rehearsed from the reset's state, which is then restored: what follows runs
  // from exactly the state it always has (the approach's physics would otherwise leave the
  // object, a held one above all, micro-differently settled and change every image).
  RecordedApproach approach;
  if (config.record_frames && config.record_approach) {
    mjData* start = mj_makeData(world->model());
    mj_copyData(start, world->model(), world->data());
    const auto ta = std::chrono::steady_clock::now();
    approach = RecordApproach(robot, /*record_frames=*/true);
    result.approach_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - ta).count();
    mj_copyData(world->data(), world->model(), start);
    mj_deleteData(start);
    mj_forward(world->model(), world->data());
    if (!approach.motion.ok)
      throw std::runtime_error(
          who + ": recording the approach from the start pose failed: " + approach.motion.reason);
  }

  const Pose4 b = BottleneckInWorld(*world);
  const MoveResult to_b = robot.move_to(b);
  if (!to_b.ok)
    throw std::runtime_error(who + ": moving to the bottleneck " + std::to_string(b.x) + ", " +
                             std::to_string(b.y) + ", " + std::to_string(b.z) +
                             " failed: " + to_b.reason);
  demo.object_id = object.name;
  demo.object_class = object.object_class;
  demo.task = object.task;
  demo.split = object.split;
  demo.bottleneck_pose = b;
  demo.bottleneck = renderer->RenderWrist(*world);
  const SE3 object_before = world->ObjectPose();

  // Save the full physics state; visit the poses kinematically; restore.
  mjModel* m = world->model();
  mjData* d = world->data();
  mjData* saved = mj_makeData(m);
  mj_copyData(saved, m, d);
  const SE3 T_WE0 = world->GripperPose();
  std::vector<Carried> carried;
  for (int bid = 1; bid < m->nbody; ++bid) {
    const char* name = mj_id2name(m, mjOBJ_BODY, bid);
    if (!name) continue;
    const std::string n(name);
    if (n != kHeldBody && n.rfind("particle_", 0) != 0) continue;
    carried.push_back({bid, T_WE0.inverse() * world->BodyPose(n)});
  }

  // Within what the arm states it reaches, as on a real arm (the simulated hand turns freely and
  // states no yaw bound: the sampler is unchanged).
  const std::vector<Pose4> poses = SamplePoses(*world, b, config.observations, config.seed,
                                               LimitToRobot(config.sampler, robot.info()));
  const int H = demo.bottleneck.height, W = demo.bottleneck.width;
  const std::size_t npix = static_cast<std::size_t>(H) * W;
  demo.obs_rgb.resize(poses.size() * npix * 3);
  demo.obs_depth.resize(poses.size() * npix);
  demo.obs_pose = poses;
  demo.obs_label.resize(poses.size());
  RgbdImage img(H, W);
  const int wrist = world->CameraId(kWristCamera);
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const SE3 T = EndEffectorToSE3(poses[i]);
    world->TeleportGripper(T);
    for (const Carried& c : carried) world->SetFloatingBodyPose(c.body, T * c.in_gripper);
    renderer->RenderInto(*world, wrist, img);
    std::copy(img.rgb.begin(), img.rgb.end(), demo.obs_rgb.begin() + i * npix * 3);
    std::copy(img.depth.begin(), img.depth.end(), demo.obs_depth.begin() + i * npix);
    demo.obs_label[i] = DisplacementInEndEffector(poses[i], b);
    if (progress && (i % 50 == 49 || i + 1 == poses.size()))
      progress(static_cast<int>(i + 1), static_cast<int>(poses.size()));
  }
  result.collect_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  mj_copyData(d, m, saved);
  mj_deleteData(saved);
  mj_forward(m, d);

  const double drift = (world->ObjectPose().translation() - object_before.translation()).norm();
  if (drift > config.max_object_drift) {
    std::ostringstream s;
    s << who << ": the object moved " << drift << " m during collection (limit "
      << config.max_object_drift << " m)";
    throw std::runtime_error(s.str());
  }

  // Back at b^W: the expert demonstrates; its trajectory is what replay will stream.
  // The gripper as the robot senses it where the replay will start (retrieval by robot state).
  const GripperState start_gripper = robot.gripper_state();
  const auto t1 = std::chrono::steady_clock::now();
  const RecordedDemo rec = RecordDemonstration(robot, {}, config.demo_settle, config.record_frames);
  result.demo_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  if (!rec.result.motion.ok)
    throw std::runtime_error(who + ": demonstration motion failed: " + rec.result.motion.reason);
  result.status = rec.result.status;
  demo.traj_twist = rec.trajectory.twist;
  demo.traj_gripper = rec.trajectory.gripper;
  demo.dt = rec.trajectory.dt;
  if (config.record_frames) {
    demo.traj_rgb.reserve(rec.frames.size() * npix * 3);
    demo.traj_depth.reserve(rec.frames.size() * npix);
    for (const RgbdImage& f : rec.frames) {
      demo.traj_rgb.insert(demo.traj_rgb.end(), f.rgb.begin(), f.rgb.end());
      demo.traj_depth.insert(demo.traj_depth.end(), f.depth.begin(), f.depth.end());
    }
  }
  if (!approach.frames.empty()) {
    demo.approach_twist = approach.trajectory.twist;
    demo.approach_gripper = approach.trajectory.gripper;
    demo.approach_rgb.reserve(approach.frames.size() * npix * 3);
    demo.approach_depth.reserve(approach.frames.size() * npix);
    for (const RgbdImage& f : approach.frames) {
      demo.approach_rgb.insert(demo.approach_rgb.end(), f.rgb.begin(), f.rgb.end());
      demo.approach_depth.insert(demo.approach_depth.end(), f.depth.begin(), f.depth.end());
    }
  }
  // Where the camera is relative to the yaw frame: training turns live images about the optical
  // axis (rarbot.align.augment), which moves the end-effector around the camera.
  const Vec3 camera = WristCameraPosition({0, 0, 0, 0}, world->config());
  nlohmann::json attrs = {
      {std::string(schema::kAttrsPlacement), {placement.x, placement.y, placement.theta}},
      {std::string(schema::kAttrsRotationalSymmetry), object.rotational_symmetry},
      {std::string(schema::kAttrsWristCameraInYawFrame), {camera.x(), camera.y(), camera.z()}},
      {"seed", seed},
      {std::string(schema::kAttrsPlacementIndex), config.placement},
      {"observations", config.observations},
      {"pose_reaching", "kinematic (gripper pose set directly, no physics step)"},
      {"demo_success", rec.result.status.success},
      {"demo_detail", rec.result.status.detail},
      {"collect_seconds", result.collect_seconds},
  };
  if (!approach.frames.empty()) {
    attrs["approach_steps"] = approach.trajectory.size();
    // The end-effector's lag behind the last approach step before the final move_to(b^W).
    attrs["approach_final_gap_m"] = approach.final_gap;
    attrs["approach_seconds"] = result.approach_seconds;
  }
  if (object.catalog_seed) attrs[std::string(schema::kAttrsCatalogSeed)] = *object.catalog_seed;
  if (start_gripper.known) {
    attrs[std::string(schema::kAttrsStartHolding)] = start_gripper.holding;
    if (std::isfinite(start_gripper.width_m))
      attrs[std::string(schema::kAttrsStartGripperWidth)] = start_gripper.width_m;
  }
  demo.attributes_json = attrs.dump();
  return result;
}

std::vector<std::string> CollectToBuffer(
    const std::vector<ObjectSpec>& objects, const std::filesystem::path& dir,
    const CollectionConfig& config,
    const std::function<void(const std::string&, int, int)>& progress) {
  MemoryBuffer buffer = std::filesystem::exists(dir / std::string(schema::kManifestName))
                            ? MemoryBuffer::Open(dir)
                            : MemoryBuffer::Create(dir);
  std::vector<std::string> names;
  if (config.demos_per_object < 1)
    throw std::invalid_argument("collection: demos_per_object must be >= 1, got " +
                                std::to_string(config.demos_per_object));
  for (const ObjectSpec& o : objects) {
    for (int k = 0; k < config.demos_per_object; ++k) {
      CollectionConfig c = config;
      c.placement = k;
      const CollectionResult r = CollectObject(o, c, [&](int done, int total) {
        if (progress) progress(o.name, done, total);
      });
      names.push_back(buffer.Append(r.demo));
    }
  }
  return names;
}

}  // namespace rarbot::sim
