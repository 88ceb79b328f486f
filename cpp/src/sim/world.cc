// The MuJoCo tabletop world: MJCF assembly, loading through the VFS (2.2.2 loads files only),
// reset / placement, the physical grasp of a held object, and state queries.
#include "rarbot/sim/world.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>

namespace rarbot::sim {

Vec3 WristCameraPosition(const Pose4& ee, const WorldConfig& config) {
  return EndEffectorToSE3(ee) * config.wrist_camera_offset;
}

Pose4 EndEffectorWithCameraAbove(double x, double y, double z, double yaw,
                                 const WorldConfig& config) {
  const Vec3 v = WristCameraPosition({0, 0, 0, yaw}, config);
  return {x - v.x(), y - v.y(), z, yaw};
}

namespace {

// Start pose: yaw 0, the wrist camera start_height above the table centre.
Pose4 StartPoseFor(const WorldConfig& c) {
  Pose4 p = EndEffectorWithCameraAbove(0, 0, 0, 0, c);
  p.z = c.table_height + c.start_height - WristCameraPosition({0, 0, 0, 0}, c).z();
  return p;
}

constexpr double kPi = 3.14159265358979323846;

std::string Num(double v) {
  std::ostringstream s;
  s.precision(9);
  s << v;
  return s.str();
}
std::string Vec(double a, double b, double c) { return Num(a) + " " + Num(b) + " " + Num(c); }

// MuJoCo quaternion (w x y z) of an Eigen rotation.
void ToMjQuat(const Eigen::Matrix3d& R, mjtNum* q) {
  Eigen::Quaterniond e(R);
  e.normalize();
  q[0] = e.w();
  q[1] = e.x();
  q[2] = e.y();
  q[3] = e.z();
}
Eigen::Matrix3d FromMjQuat(const mjtNum* q) {
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
}
SE3 FromMjPose(const mjtNum* pos, const mjtNum* xmat) {
  SE3 T = SE3::Identity();
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = xmat[3 * r + c];
  T.linear() = R;
  T.translation() = Vec3(pos[0], pos[1], pos[2]);
  return T;
}

// Loads MJCF text through a heap-allocated VFS (an mjVFS is ~2 MB: never on the stack).
mjModel* LoadFromString(const std::string& xml, const std::string& what) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* kName = "rarbot_scene.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), kName, static_cast<int>(xml.size())) != 0) {
    mj_deleteVFS(vfs.get());
    throw std::runtime_error("sim::World: cannot allocate the MuJoCo VFS file for " + what);
  }
  const int index = mj_findFileVFS(vfs.get(), kName);
  std::copy(xml.begin(), xml.end(), static_cast<char*>(vfs->filedata[index]));
  char error[1024] = {0};
  mjModel* model = mj_loadXML(kName, vfs.get(), error, sizeof(error));
  mj_deleteVFS(vfs.get());
  if (!model) {
    throw std::runtime_error("sim::World: the MJCF of " + what +
                             " does not compile (MuJoCo: " + std::string(error) +
                             "); check ObjectSpec.mjcf_body / mjcf_assets / held_body");
  }
  return model;
}

// xyaxes of a camera at `pos` looking at `target` with world z up in the image.
std::string LookAtXyAxes(const Vec3& pos, const Vec3& target) {
  const Vec3 forward = (target - pos).normalized();
  const Vec3 z = -forward;
  Vec3 y = Vec3::UnitZ() - Vec3::UnitZ().dot(forward) * forward;
  y.normalize();
  const Vec3 x = y.cross(z);
  return Vec(x.x(), x.y(), x.z()) + " " + Vec(y.x(), y.y(), y.z());
}

}  // namespace

double FittedTableHalfExtent(const CameraIntrinsics& camera, double height, double fill) {
  const double tan_half_v = std::tan(camera.fovy_deg * kPi / 360.0);
  const double tan_half_h = tan_half_v * camera.width / std::max(1, camera.height);
  return fill * height * std::min(tan_half_v, tan_half_h);
}

std::string World::BuildMjcf(const ObjectSpec& object, const WorldConfig& c) {
  const GripperConfig& g = c.gripper;
  const double fitted = FittedTableHalfExtent(c.wrist_camera, c.start_height, c.table_fill);
  const double hx = c.table_half_x > 0 ? c.table_half_x : fitted;
  const double hy = c.table_half_y > 0 ? c.table_half_y : fitted;
  const double th = c.table_height;
  const double table_thick = 0.03;
  const double floor_z = th - 0.75;
  const double leg_h = (th - table_thick) - floor_z;
  const int offw = std::max(c.wrist_camera.width, c.third_person_camera.width);
  const int offh = std::max(c.wrist_camera.height, c.third_person_camera.height);
  const double half_open = g.max_opening / 2;
  const double pad_half_thick = 0.006;
  const Pose4 start = StartPoseFor(c);
  const Vec3& o = c.wrist_camera_offset;  // in E, the gripper body's frame (camera and mount)
  const Vec3 third_pos(0.75, -0.75, th + 0.65);
  const Vec3 third_target(0, 0, th + 0.08);

  std::ostringstream x;
  x << "<mujoco model=\"rarbot_tabletop\">\n"
    << "  <compiler angle=\"radian\" inertiafromgeom=\"true\"/>\n"
    << "  <option timestep=\""
    << Num(c.physics_dt)
    // jacobian="dense": MuJoCo's "auto" picks the sparse Jacobian from nv >= 60 (a pour scene
    // has nv 80), and 2.2.2's sparse path was 1.7x (frictionless particles) to 4x (before)
    // slower per step than the dense one on these scenes; small scenes are dense either way.
    << "\" cone=\"elliptic\" impratio=\"10\" noslip_iterations=\"10\" jacobian=\"dense\">\n"
    << "    <flag multiccd=\"enable\"/>\n  </option>\n"
    // 2.2.2 defaults to 100 contacts: a pour's 20 particles in a cup overflow that and the
    // dropped contacts include the fingers'. The scenes peak near 100 contacts / 300 rows;
    // 2.2.2 sizes its stack ~5 njmax^2 numbers and zeroes it in mj_makeData, so njmax 4000
    // would cost 0.55 s and 645 MB per World, 1000 costs 0.05 s and 45 MB. Overflowing either
    // limit throws (CheckCapacity), never drops contacts silently.
    << "  <size nconmax=\"300\" njmax=\"1000\"/>\n"
    // Fixed extent: depth near/far planes (znear * extent, zfar * extent) do not depend on
    // the object, so metric depth is the same formula for every scene.
    << "  <statistic extent=\"2\" center=\"0 0 " << Num(th) << "\"/>\n"
    << "  <visual>\n"
    << "    <global offwidth=\"" << offw << "\" offheight=\"" << offh << "\"/>\n"
    << "    <quality shadowsize=\"" << c.shadow_size << "\" offsamples=\"" << c.offsamples
    << "\"/>\n"
    << "    <map znear=\"0.01\" zfar=\"5\"/>\n"
    << "    <headlight ambient=\"0.35 0.35 0.35\" diffuse=\"0.45 0.45 0.45\" specular=\"0.1 0.1 "
       "0.1\"/>\n"
    << "  </visual>\n"
    << "  <asset>\n"
    << "    <texture name=\"table_wood\" type=\"2d\" builtin=\"checker\" rgb1=\"0.62 0.47 0.33\""
       " rgb2=\"0.58 0.43 0.30\" mark=\"random\" markrgb=\"0.45 0.33 0.22\" random=\"0.04\""
       " width=\"256\" height=\"256\"/>\n"
    << "    <material name=\"table_wood\" texture=\"table_wood\" texrepeat=\"6 6\" "
       "texuniform=\"true\""
       " specular=\"0.1\" shininess=\"0.2\"/>\n"
    << "    <texture name=\"floor_tiles\" type=\"2d\" builtin=\"checker\" rgb1=\"0.32 0.34 0.37\""
       " rgb2=\"0.26 0.28 0.30\" width=\"256\" height=\"256\"/>\n"
    << "    <material name=\"floor_tiles\" texture=\"floor_tiles\" texrepeat=\"8 8\" "
       "texuniform=\"true\"/>\n"
    << "    <material name=\"gripper_metal\" rgba=\"0.55 0.57 0.6 1\" specular=\"0.4\"/>\n"
    << "    <material name=\"gripper_pad\" rgba=\"0.12 0.12 0.13 1\"/>\n"
    << object.mjcf_assets << "\n"
    << "  </asset>\n"
    << "  <default>\n"
    // Collision bits: every default geom has contype 1 and conaffinity 3, the finger pads 1 and
    // 1, so a geom with contype = conaffinity = 2 (the held cup's walls away from the fingers)
    // collides with everything but the pads; geoms not using bit 2 collide as with MuJoCo's
    // defaults.
    << "    <geom friction=\"1 0.005 0.0001\" condim=\"3\" contype=\"1\" conaffinity=\"3\"/>\n"
    << "  </default>\n"
    << "  <worldbody>\n"
    << "    <light name=\"key\" directional=\"true\" pos=\"0.5 -0.5 3\" dir=\"-0.2 0.2 -1\""
       " diffuse=\"0.5 0.5 0.5\" specular=\"0.2 0.2 0.2\" castshadow=\""
    << (c.shadows ? "true" : "false") << "\"/>\n"
    << "    <light name=\"fill\" directional=\"true\" pos=\"-0.5 0.5 3\" dir=\"0.3 -0.3 -1\""
       " diffuse=\"0.2 0.2 0.2\" specular=\"0 0 0\" castshadow=\"false\"/>\n"
    << "    <geom name=\"floor\" type=\"plane\" size=\"3 3 0.1\" pos=\"0 0 " << Num(floor_z)
    << "\" material=\"floor_tiles\"/>\n"
    << "    <camera name=\"third_person\" pos=\""
    << Vec(third_pos.x(), third_pos.y(), third_pos.z()) << "\" xyaxes=\""
    << LookAtXyAxes(third_pos, third_target) << "\" fovy=\"" << Num(c.third_person_camera.fovy_deg)
    << "\"/>\n"
    << "    <body name=\"table\" pos=\"0 0 " << Num(th) << "\">\n"
    << "      <geom name=\"table_top\" type=\"box\" size=\"" << Vec(hx, hy, table_thick / 2)
    << "\" pos=\"0 0 " << Num(-table_thick / 2) << "\" material=\"table_wood\"/>\n";
  for (int i = 0; i < 4; ++i) {
    const double sx = (i & 1) ? 1 : -1, sy = (i & 2) ? 1 : -1;
    x << "      <geom name=\"table_leg" << i << "\" type=\"box\" size=\"0.025 0.025 "
      << Num(leg_h / 2) << "\" pos=\""
      << Vec(sx * (hx - 0.04), sy * (hy - 0.04), -table_thick - leg_h / 2)
      << "\" rgba=\"0.35 0.26 0.18 1\" contype=\"0\" conaffinity=\"0\"/>\n";
  }
  x << "    </body>\n";

  // Mocap target and the free gripper welded to it (same initial pose, so the weld's
  // reference relative pose is the identity).
  const std::string start_pos = Vec(start.x, start.y, start.z);
  const std::string down_quat = "0 1 0 0";  // rotation by pi about x: gripper points down
  x << "    <body name=\"gripper_target\" mocap=\"true\" pos=\"" << start_pos << "\" quat=\""
    << down_quat << "\"/>\n"
    << "    <body name=\"gripper\" pos=\"" << start_pos << "\" quat=\"" << down_quat << "\">\n"
    << "      <freejoint name=\"gripper_free\"/>\n"
    // Palm above the E origin (negative z_E is up), wrist camera at the origin looking along +z_E.
    << "      <geom name=\"gripper_palm\" type=\"box\" size=\""
    << Vec(half_open + 2 * pad_half_thick + 0.005, 0.025, 0.02) << "\" pos=\"0 0 -0.02\" mass=\""
    << Num(g.palm_mass) << "\" material=\"gripper_metal\"/>\n"
    << "      <geom name=\"gripper_mount\" type=\"cylinder\" size=\"0.03 0.04\" pos=\"0 0 -0.08\" "
       "mass=\"0.01\""
       " material=\"gripper_metal\" contype=\"0\" conaffinity=\"0\"/>\n"
    << "      <geom name=\"gripper_camera_mount\" type=\"box\" size=\"0.015 "
    << Num(std::max(0.0, std::abs(o.y()) - 0.025) / 2 + 0.012) << " 0.012\" pos=\""
    << Vec(o.x(), o.y() / 2 + (o.y() >= 0 ? 0.006 : -0.006), o.z() - 0.012)
    << "\" mass=\"0.01\" material=\"gripper_metal\" contype=\"0\" conaffinity=\"0\"/>\n"
    << "      <camera name=\"wrist\" pos=\"" << Vec(o.x(), o.y(), o.z())
    << "\" quat=\"0 1 0 0\" fovy=\"" << Num(c.wrist_camera.fovy_deg) << "\"/>\n"
    << "      <site name=\"gripper_tcp\" pos=\"0 0 " << Num(g.finger_length * 0.7)
    << "\" size=\"0.004\" rgba=\"1 0 0 0\"/>\n";
  for (int side = 0; side < 2; ++side) {
    const char* name = side == 0 ? "gripper_finger_left" : "gripper_finger_right";
    const double s = side == 0 ? -1.0 : 1.0;  // left finger on -x_E
    // Joint q = distance of the pad's inner face from the gripper axis.
    // Damping 40: at 5 the closing pads reach ~4 m/s (8 mm per step) and tunnel through the
    // 3-5 mm walls of held caps and cups.
    x << "      <body name=\"" << name << "\" pos=\"0 0 0\">\n"
      << "        <joint name=\"" << name << "\" type=\"slide\" axis=\"" << Vec(s, 0, 0)
      << "\" range=\"0 " << Num(half_open)
      << "\" limited=\"true\" damping=\"40\" armature=\"0.01\"/>\n"
      << "        <geom name=\"" << name << "_pad\" type=\"box\" size=\""
      << Vec(pad_half_thick, 0.012, g.finger_length / 2) << "\" pos=\""
      << Vec(s * pad_half_thick, 0, g.finger_length / 2) << "\" mass=\"" << Num(g.finger_mass)
      << "\" material=\"gripper_pad\" friction=\"1.2 0.01 0.0002\" contype=\"1\" "
         "conaffinity=\"1\"/>\n"
      << "      </body>\n";
  }
  x << "    </body>\n";

  if (!object.mjcf_body.empty()) {
    x << "    <body name=\"object\" pos=\"0 0 " << Num(th) << "\">\n";
    if (object.free_joint) x << "      <freejoint name=\"object_free\"/>\n";
    x << object.mjcf_body << "\n    </body>\n";
  }
  if (!object.mjcf_world.empty()) x << object.mjcf_world << "\n";
  if (!object.held_body.empty()) {
    // Placed between the open fingers at reset (World::GraspHeldObject).
    x << "    <body name=\"held\" pos=\"0.3 0.3 " << Num(th + 0.3) << "\">\n"
      << "      <freejoint name=\"held_free\"/>\n"
      << object.held_body << "\n    </body>\n";
  }
  x << "  </worldbody>\n"
    << "  <contact>\n"
    << "    <exclude body1=\"gripper_finger_left\" body2=\"gripper_finger_right\"/>\n"
    << "  </contact>\n"
    << "  <equality>\n"
    << "    <weld name=\"gripper_weld\" body1=\"gripper\" body2=\"gripper_target\" solref=\""
    << Num(g.weld_timeconst) << " 1\"/>\n"
    << "  </equality>\n"
    << "  <actuator>\n";
  for (const char* name : {"gripper_finger_left", "gripper_finger_right"}) {
    // Closed command targets past the axis so the fingers keep squeezing thin objects.
    x << "    <position name=\"" << name << "\" joint=\"" << name << "\" kp=\"" << Num(g.finger_kp)
      << "\" ctrllimited=\"true\" ctrlrange=\"" << Num(-0.02) << " " << Num(half_open)
      << "\" forcelimited=\"true\" forcerange=\"" << Num(-g.finger_force) << " "
      << Num(g.finger_force) << "\"/>\n";
  }
  x << "  </actuator>\n</mujoco>\n";
  return x.str();
}

World::World(ObjectSpec object, WorldConfig config) : object_(std::move(object)), config_(config) {
  if (config_.physics_dt <= 0) throw std::invalid_argument("sim::World: physics_dt must be > 0");
  if (config_.wrist_camera.height <= 0 || config_.wrist_camera.width <= 0)
    throw std::invalid_argument("sim::World: wrist_camera height/width must be > 0");
  const double fitted =
      FittedTableHalfExtent(config_.wrist_camera, config_.start_height, config_.table_fill);
  table_half_x_ = config_.table_half_x > 0 ? config_.table_half_x : fitted;
  table_half_y_ = config_.table_half_y > 0 ? config_.table_half_y : fitted;
  mjcf_ = BuildMjcf(object_, config_);
  model_ = LoadFromString(mjcf_, "object '" + object_.name + "'");
  data_ = mj_makeData(model_);
  has_object_ = !object_.mjcf_body.empty();
  has_held_ = !object_.held_body.empty();

  gripper_body_ = BodyId(kGripperBody);
  mocap_id_ = model_->body_mocapid[BodyId(kGripperTargetBody)];
  const int gj = JointId("gripper_free");
  gripper_qpos_ = model_->jnt_qposadr[gj];
  gripper_qvel_ = model_->jnt_dofadr[gj];
  left_joint_ = JointId(kLeftFingerJoint);
  right_joint_ = JointId(kRightFingerJoint);
  left_act_ = mj_name2id(model_, mjOBJ_ACTUATOR, kLeftFingerJoint);
  right_act_ = mj_name2id(model_, mjOBJ_ACTUATOR, kRightFingerJoint);
  if (has_object_) {
    object_body_ = BodyId(kObjectBody);
    if (object_.free_joint) {
      const int j = JointId(kObjectJoint);
      object_qpos_ = model_->jnt_qposadr[j];
      object_qvel_ = model_->jnt_dofadr[j];
    }
  }
  if (has_held_) {
    held_body_ = BodyId(kHeldBody);
    const int j = JointId(kHeldJoint);
    held_qpos_ = model_->jnt_qposadr[j];
    held_qvel_ = model_->jnt_dofadr[j];
  }
  for (int b = 1; b < model_->nbody; ++b) {
    const char* name = mj_id2name(model_, mjOBJ_BODY, b);
    if (!name || std::string(name).rfind("particle_", 0) != 0) continue;
    if (model_->body_parentid[b] != 0 || FloatingKind(b) == Floating::kNone)
      throw std::runtime_error(
          "sim::World: object '" + object_.name + "': ObjectSpec.mjcf_world body '" + name +
          "' must be a top-level body with exactly one <freejoint/> or three slide joints along "
          "the world x, y and z axes (in that order)");
    particle_bodies_.push_back(b);
  }
  mj_resetData(model_, data_);
  SetGripperCommand(0.0);
  mj_forward(model_, data_);
}

World::~World() {
  if (data_) mj_deleteData(data_);
  if (model_) mj_deleteModel(model_);
}

ObjectPlacement World::Reset(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(-config_.object_x_range, config_.object_x_range);
  std::uniform_real_distribution<double> uy(-config_.object_y_range, config_.object_y_range);
  std::uniform_real_distribution<double> ut(-config_.object_yaw_range, config_.object_yaw_range);
  ObjectPlacement p;
  p.x = ux(rng);
  p.y = uy(rng);
  p.theta = ut(rng);
  ResetTo(p);
  return p;
}

void World::ResetTo(const ObjectPlacement& placement) {
  mj_resetData(model_, data_);
  TeleportGripper(EndEffectorToSE3(StartPose()));
  SetGripperCommand(0.0);
  // Fingers start open.
  data_->qpos[model_->jnt_qposadr[left_joint_]] = config_.gripper.max_opening / 2;
  data_->qpos[model_->jnt_qposadr[right_joint_]] = config_.gripper.max_opening / 2;
  placement_ = placement;
  if (has_object_) PlaceObject(placement);
  mj_forward(model_, data_);
  if (has_held_) {
    GraspHeldObject();
  } else if (!particle_bodies_.empty()) {
    PlaceParticles(SE3::Identity());
    mj_forward(model_, data_);
  }
  Settle(config_.settle_time);
}

void World::PlaceObject(const ObjectPlacement& p) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(p.theta, Vec3::UnitZ()).toRotationMatrix();
  if (object_.free_joint) {
    mjtNum* q = data_->qpos + object_qpos_;
    q[0] = p.x;
    q[1] = p.y;
    q[2] = config_.table_height + 1e-4;  // a hair above the table: no initial penetration
    ToMjQuat(R, q + 3);
    for (int i = 0; i < 6; ++i) data_->qvel[object_qvel_ + i] = 0;
  } else {
    // A welded object: its body pose is model data (allowed to change between steps).
    model_->body_pos[3 * object_body_ + 0] = p.x;
    model_->body_pos[3 * object_body_ + 1] = p.y;
    model_->body_pos[3 * object_body_ + 2] = config_.table_height;
    ToMjQuat(R, model_->body_quat + 4 * object_body_);
  }
}

void World::GraspHeldObject() {
  // Put the held body between the open fingers and close them while the held body is kept in
  // place (pose reset, velocity zeroed every step); then let go: from here only friction
  // holds it.
  const SE3 T_WY = YawFrameToSE3(EePose());
  const SE3 T_WH = T_WY * YawFrameToSE3(object_.held_in_gripper);
  mjtNum pose[7];
  pose[0] = T_WH.translation().x();
  pose[1] = T_WH.translation().y();
  pose[2] = T_WH.translation().z();
  ToMjQuat(T_WH.linear(), pose + 3);
  auto pin = [&] {
    for (int i = 0; i < 7; ++i) data_->qpos[held_qpos_ + i] = pose[i];
    for (int i = 0; i < 6; ++i) data_->qvel[held_qvel_ + i] = 0;
    PlaceParticles(T_WH);
  };
  pin();
  mj_forward(model_, data_);
  SetGripperCommand(1.0);
  const int max_steps = static_cast<int>(1.0 / dt());
  int still = 0;
  for (int i = 0; i < max_steps && still < 25; ++i) {
    pin();
    StepOnce();
    still = FingerSpeed() < 1e-3 && i > 10 ? still + 1 : 0;
  }
  mj_forward(model_, data_);
}

void World::PlaceParticles(const SE3& T_WH) {
  // ObjectSpec::mjcf_world bodies "particle_<i>": their MJCF pos is in the held body's frame.
  for (const int b : particle_bodies_) {
    const Vec3 local(model_->body_pos[3 * b], model_->body_pos[3 * b + 1],
                     model_->body_pos[3 * b + 2]);
    SE3 T = SE3::Identity();
    T.translation() = T_WH * local;
    SetFloatingBodyPose(b, T);
  }
}

World::Floating World::FloatingKind(int body) const {
  if (body <= 0 || body >= model_->nbody) return Floating::kNone;
  const int j = model_->body_jntadr[body], n = model_->body_jntnum[body];
  if (n == 1 && model_->jnt_type[j] == mjJNT_FREE) return Floating::kFree;
  if (n != 3) return Floating::kNone;
  for (int k = 0; k < 3; ++k) {
    if (model_->jnt_type[j + k] != mjJNT_SLIDE) return Floating::kNone;
    const mjtNum* axis = model_->jnt_axis + 3 * (j + k);
    for (int c = 0; c < 3; ++c)
      if (std::abs(axis[c] - (c == k ? 1.0 : 0.0)) > 1e-9) return Floating::kNone;
  }
  // Slide joints move the body relative to its parent: only at the top level are they world axes.
  return model_->body_parentid[body] == 0 ? Floating::kTranslation : Floating::kNone;
}

void World::SetFloatingBodyPose(int body, const SE3& T) {
  const int j = model_->body_jntadr[body];
  const Floating kind = FloatingKind(body);
  if (kind == Floating::kNone) {
    const char* name =
        body >= 0 && body < model_->nbody ? mj_id2name(model_, mjOBJ_BODY, body) : nullptr;
    throw std::invalid_argument("sim::World::SetFloatingBodyPose: body " + std::to_string(body) +
                                " ('" + (name ? name : "?") +
                                "') has neither a free joint nor x/y/z slide joints");
  }
  mjtNum* q = data_->qpos + model_->jnt_qposadr[j];
  mjtNum* v = data_->qvel + model_->jnt_dofadr[j];
  if (kind == Floating::kFree) {
    q[0] = T.translation().x();
    q[1] = T.translation().y();
    q[2] = T.translation().z();
    ToMjQuat(T.linear(), q + 3);
    for (int i = 0; i < 6; ++i) v[i] = 0;
  } else {
    // Slide joint positions are offsets from the body's MJCF pos (along world x, y, z).
    for (int i = 0; i < 3; ++i) {
      q[i] = T.translation()[i] - model_->body_pos[3 * body + i];
      v[i] = 0;
    }
  }
}

void World::Settle(double seconds) {
  const int n = static_cast<int>(std::lround(seconds / dt()));
  for (int i = 0; i < n; ++i) {
    // The mocap target holds the start pose; nothing else is commanded.
    StepOnce();
  }
  mj_forward(model_, data_);
}

void World::Step(int n) {
  for (int i = 0; i < n; ++i) StepOnce();
}

void World::StepOnce() {
  mj_step(model_, data_);
  // MuJoCo drops contacts / constraints past nconmax / njmax with only a warning counter:
  // a scene that needs more must fail loudly, not lose (say) the fingers' contacts.
  if (data_->warning[mjWARN_CONTACTFULL].number > 0 || data_->warning[mjWARN_CNSTRFULL].number > 0)
    throw std::runtime_error(
        "sim::World: object '" + object_.name + "': more than " + std::to_string(model_->nconmax) +
        " contacts or " + std::to_string(model_->njmax) +
        " constraint rows at t = " + std::to_string(data_->time) +
        " s (MuJoCo would drop some); raise <size nconmax/njmax> in World::BuildMjcf");
}
void World::Forward() { mj_forward(model_, data_); }
void World::Kinematics() {
  mj_kinematics(model_, data_);
  mj_comPos(model_, data_);
  mj_camlight(model_, data_);
}
double World::time() const { return data_->time; }
double World::dt() const { return model_->opt.timestep; }

SE3 World::GripperPose() const {
  return FromMjPose(data_->xpos + 3 * gripper_body_, data_->xmat + 9 * gripper_body_);
}
Pose4 World::EePose() const { return EndEffectorFromSE3(GripperPose()); }

SE3 World::MocapPose() const {
  SE3 T = SE3::Identity();
  T.linear() = FromMjQuat(data_->mocap_quat + 4 * mocap_id_);
  const mjtNum* p = data_->mocap_pos + 3 * mocap_id_;
  T.translation() = Vec3(p[0], p[1], p[2]);
  return T;
}

void World::SetMocapPose(const SE3& T) {
  mjtNum* p = data_->mocap_pos + 3 * mocap_id_;
  p[0] = T.translation().x();
  p[1] = T.translation().y();
  p[2] = T.translation().z();
  ToMjQuat(T.linear(), data_->mocap_quat + 4 * mocap_id_);
}

void World::TeleportGripper(const SE3& T) {
  SetMocapPose(T);
  mjtNum* q = data_->qpos + gripper_qpos_;
  q[0] = T.translation().x();
  q[1] = T.translation().y();
  q[2] = T.translation().z();
  ToMjQuat(T.linear(), q + 3);
  for (int i = 0; i < 6; ++i) data_->qvel[gripper_qvel_ + i] = 0;
  mj_kinematics(model_, data_);
}

void World::SetGripperCommand(double command) {
  gripper_command_ = std::clamp(command, 0.0, 1.0);
  const double open = config_.gripper.max_opening / 2, closed = -0.02;
  const double target = open + gripper_command_ * (closed - open);
  data_->ctrl[left_act_] = target;
  data_->ctrl[right_act_] = target;
}
double World::GripperCommand() const { return gripper_command_; }
double World::GripperOpening() const {
  return data_->qpos[model_->jnt_qposadr[left_joint_]] +
         data_->qpos[model_->jnt_qposadr[right_joint_]];
}
double World::FingerSpeed() const {
  return std::max(std::abs(data_->qvel[model_->jnt_dofadr[left_joint_]]),
                  std::abs(data_->qvel[model_->jnt_dofadr[right_joint_]]));
}
Pose4 World::StartPose() const { return StartPoseFor(config_); }

SE3 World::CameraPose(const std::string& camera) const {
  const int c = CameraId(camera);
  return FromMjPose(data_->cam_xpos + 3 * c, data_->cam_xmat + 9 * c);
}

SE3 World::ObjectPose() const {
  if (!has_object_) throw std::logic_error("sim::World: the scene has no object");
  return BodyPose(kObjectBody);
}
Pose4 World::ObjectPose4() const {
  const SE3 T = ObjectPose();
  const Vec3 xa = T.linear().col(0);
  return {T.translation().x(), T.translation().y(), T.translation().z(),
          std::atan2(xa.y(), xa.x())};
}

namespace {
int Lookup(const mjModel* m, mjtObj type, const std::string& name, const char* kind) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0)
    throw std::out_of_range(std::string("sim::World: no ") + kind + " named '" + name +
                            "' in the scene");
  return id;
}
}  // namespace

int World::BodyId(const std::string& n) const { return Lookup(model_, mjOBJ_BODY, n, "body"); }
int World::GeomId(const std::string& n) const { return Lookup(model_, mjOBJ_GEOM, n, "geom"); }
int World::SiteId(const std::string& n) const { return Lookup(model_, mjOBJ_SITE, n, "site"); }
int World::JointId(const std::string& n) const { return Lookup(model_, mjOBJ_JOINT, n, "joint"); }
int World::CameraId(const std::string& n) const {
  return Lookup(model_, mjOBJ_CAMERA, n, "camera");
}

SE3 World::BodyPose(const std::string& name) const {
  const int b = BodyId(name);
  return FromMjPose(data_->xpos + 3 * b, data_->xmat + 9 * b);
}
Vec3 World::BodyLinearVelocity(const std::string& name) const {
  const int b = BodyId(name);
  mjtNum vel[6];
  mj_objectVelocity(model_, data_, mjOBJ_BODY, b, vel, 0);  // world-oriented: (rot, lin)
  return {vel[3], vel[4], vel[5]};
}
SE3 World::SitePose(const std::string& name) const {
  const int s = SiteId(name);
  return FromMjPose(data_->site_xpos + 3 * s, data_->site_xmat + 9 * s);
}
Vec3 World::SitePosition(const std::string& name) const { return SitePose(name).translation(); }
double World::JointPosition(const std::string& name) const {
  return data_->qpos[model_->jnt_qposadr[JointId(name)]];
}
double World::JointVelocity(const std::string& name) const {
  return data_->qvel[model_->jnt_dofadr[JointId(name)]];
}

namespace {
bool InBody(const mjModel* m, int body, int root, bool subtree) {
  if (body == root) return true;
  if (!subtree) return false;
  while (body > 0) {
    body = m->body_parentid[body];
    if (body == root) return true;
  }
  return false;
}
}  // namespace

bool World::InContact(const std::string& a, const std::string& b, bool subtree) const {
  const int ba = BodyId(a);
  const int bb = b.empty() ? -1 : BodyId(b);
  for (int i = 0; i < data_->ncon; ++i) {
    const mjContact& c = data_->contact[i];
    const int b1 = model_->geom_bodyid[c.geom1], b2 = model_->geom_bodyid[c.geom2];
    const bool a1 = InBody(model_, b1, ba, subtree), a2 = InBody(model_, b2, ba, subtree);
    if (!a1 && !a2) continue;
    if (bb < 0) {
      if (a1 != a2) return true;
      continue;
    }
    if ((a1 && InBody(model_, b2, bb, subtree)) || (a2 && InBody(model_, b1, bb, subtree)))
      return true;
  }
  return false;
}

double World::ContactForce(const std::string& a, const std::string& b) const {
  const int ba = BodyId(a), bb = BodyId(b);
  double total = 0;
  for (int i = 0; i < data_->ncon; ++i) {
    const mjContact& c = data_->contact[i];
    const int b1 = model_->geom_bodyid[c.geom1], b2 = model_->geom_bodyid[c.geom2];
    if ((InBody(model_, b1, ba, true) && InBody(model_, b2, bb, true)) ||
        (InBody(model_, b2, ba, true) && InBody(model_, b1, bb, true))) {
      mjtNum f[6];
      mj_contactForce(model_, data_, i, f);
      total += std::abs(f[0]);
    }
  }
  return total;
}

Eigen::AlignedBox3d World::Workspace(double margin) const {
  const double th = config_.table_height;
  return Eigen::AlignedBox3d(
      Vec3(-table_half_x_ - margin, -table_half_y_ - margin, th),
      Vec3(table_half_x_ + margin, table_half_y_ + margin, th + config_.start_height + 0.1));
}

}  // namespace rarbot::sim
