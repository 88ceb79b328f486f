// The simulated tabletop world (MuJoCo 2.2.2): a textured table, a floor, lights, a floating
// parallel-jaw gripper with a rigid wrist RGB-D camera, a third-person camera, one catalog
// object (ObjectSpec) and an optional object held in the gripper.
//
// Frames (see rarbot/geometry.h): world z up, the table top is the plane z = table_height(),
// the table is centred on the world origin. The gripper body "gripper" IS the end-effector
// frame E (its +z points down towards the fingertips, T_WE = T_WY * GripperDown()); its origin
// is at the finger base, the fingertips are `finger_length` further along +z_E. The wrist
// camera "wrist" sits at `wrist_camera_offset` in E (beside the palm, off the finger line, so
// that a held cup or bread slice does not fill its view) looking along +z_E (MuJoCo cameras
// look along -z, so the camera is E rotated by pi about x). At episode start the camera is
// start_height above the table centre (ee_pose() = StartPose()), from where it sees the
// whole table.
//
// Physics: a free gripper body welded to a mocap target "gripper_target" (a body that IS a
// mocap body never lifts anything), elliptic cones, impratio 10, multiccd, noslip 10, finger
// slide joints driven by position actuators (kp 300, +/-20 N). Motion = moving the mocap
// target; grasps are physical (friction only, never welded). Dense constraint Jacobian (faster
// than 2.2.2's sparse one on the 80-dof pour scenes); nconmax 300 / njmax 1000, and a step
// that would exceed them throws. Collision bits: default geoms contype 1 / conaffinity 3,
// finger pads 1 / 1; a geom with contype = conaffinity = 2 collides with all but the pads.
//
// Thread safety: a World is not thread-safe; use one per thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "rarbot/geometry.h"
#include "rarbot/image.h"
#include "rarbot/sim/object_spec.h"

struct mjModel_;
struct mjData_;
typedef struct mjModel_ mjModel;
typedef struct mjData_ mjData;

namespace rarbot::sim {

// Names of things in the MJCF the world builds (task predicates and tests use them).
inline constexpr const char* kObjectBody = "object";
inline constexpr const char* kObjectJoint = "object_free";
inline constexpr const char* kHeldBody = "held";
inline constexpr const char* kHeldJoint = "held_free";
inline constexpr const char* kTableBody = "table";
inline constexpr const char* kTableTopGeom = "table_top";
inline constexpr const char* kFloorGeom = "floor";
inline constexpr const char* kGripperBody = "gripper";
inline constexpr const char* kGripperTargetBody = "gripper_target";
inline constexpr const char* kLeftFingerBody = "gripper_finger_left";
inline constexpr const char* kRightFingerBody = "gripper_finger_right";
inline constexpr const char* kLeftFingerJoint = "gripper_finger_left";
inline constexpr const char* kRightFingerJoint = "gripper_finger_right";
inline constexpr const char* kTcpSite = "gripper_tcp";  // between the fingertips
inline constexpr const char* kWristCamera = "wrist";
inline constexpr const char* kThirdPersonCamera = "third_person";

struct GripperConfig {
  double finger_length = 0.05;   // finger base (E origin) to fingertip along +z_E (m)
  double max_opening = 0.085;    // distance between the finger pads when fully open (m)
  double finger_kp = 300.0;      // position actuator gain (N/m)
  double finger_force = 20.0;    // actuator force limit (N)
  double palm_mass = 0.5;        // kg
  double finger_mass = 0.05;     // kg, each
  double weld_timeconst = 0.01;  // weld solref time constant (s)
};

struct WorldConfig {
  double table_height = 0.0;   // z of the table top (m)
  double start_height = 0.70;  // wrist camera / E origin above the table at episode start (m)
  // Table half extents; <= 0 means "fit the wrist camera's view from the start pose" (the
  // whole table visible, a thin floor border around it).
  double table_half_x = 0.0;
  double table_half_y = 0.0;
  double table_fill = 0.9;  // fraction of the half-view the fitted table covers

  CameraIntrinsics wrist_camera{128, 128, 42.0};
  Vec3 wrist_camera_offset{0.0, 0.07, 0.0};  // camera origin in E (m)
  CameraIntrinsics third_person_camera{240, 320, 45.0};

  double physics_dt = 0.002;  // s
  GripperConfig gripper;

  // reset(seed): object base centre uniform in [-range, range] around the table centre in x
  // and y, yaw uniform in [-yaw_range, yaw_range] (radians; default +/-90 deg).
  double object_x_range = 0.10;
  double object_y_range = 0.10;
  double object_yaw_range = 1.5707963267948966;
  double settle_time = 0.3;  // physics time after placing the object (s)

  // Rendering defaults (renderer.h reads them; the notes measure shadows as the main cost).
  bool shadows = false;
  int offsamples = 0;      // MSAA samples of the offscreen buffer
  int shadow_size = 1024;  // shadow map size when shadows are on
};

// Where the wrist camera is in the world with the end-effector at `ee`: the offset o of
// `config` taken through E (yaw `ee.theta`, gripper pointing down). The one place the offset's
// rotation is written; catalog bottlenecks, collection poses, the start pose and the
// wrist_camera_in_yaw_frame attribute all ask here.
Vec3 WristCameraPosition(const Pose4& ee, const WorldConfig& config = {});

// The end-effector pose at height z and yaw `yaw` whose wrist camera is straight above (x, y).
Pose4 EndEffectorWithCameraAbove(double x, double y, double z, double yaw,
                                 const WorldConfig& config = {});

// A 4-DoF object placement on the table: object frame origin (x, y, table_height), yaw theta.
struct ObjectPlacement {
  double x = 0, y = 0, theta = 0;
};

class World {
 public:
  // Builds and compiles the MJCF for `object` (an ObjectSpec with an empty mjcf_body gives the
  // empty scene: table, floor, gripper, no object). Throws std::runtime_error carrying
  // MuJoCo's compiler message and the object name when the MJCF does not compile.
  explicit World(ObjectSpec object, WorldConfig config = {});
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // The full MJCF text of the scene (for debugging and `rarbot sim episode --dump-mjcf`).
  static std::string BuildMjcf(const ObjectSpec& object, const WorldConfig& config);

  // Resets the episode reproducibly: mj_resetData, gripper at the start pose with open
  // fingers, the object at a random placement drawn from `seed`, the held object (if any)
  // grasped physically, physics settled. Returns the placement used.
  ObjectPlacement Reset(std::uint64_t seed);
  // Same, with an explicit placement.
  void ResetTo(const ObjectPlacement& placement);

  // Physics.
  void Step(int n = 1);
  void Forward();     // mj_forward (positions, contacts, forces)
  void Kinematics();  // positions only (what rendering needs)
  double time() const;
  double dt() const;

  // Gripper. The mocap target is what motion commands move; the gripper body follows it
  // through the weld.
  SE3 GripperPose() const;  // T_WE of the gripper body
  Pose4 EePose() const;     // EndEffectorFromSE3(GripperPose())
  SE3 MocapPose() const;
  void SetMocapPose(const SE3& T_WE);
  // Teleports gripper body and mocap target to T_WE with zero velocity (reset, tests).
  void TeleportGripper(const SE3& T_WE);
  void SetGripperCommand(double command);  // [0, 1]: 0 open, 1 closed (clamped)
  double GripperCommand() const;
  double GripperOpening() const;  // current distance between the pads (m)
  double FingerSpeed() const;     // max |finger joint velocity| (m/s)
  Pose4 StartPose() const;        // ee pose at episode start (camera over the table centre)
  SE3 CameraPose(const std::string& camera) const;  // MuJoCo camera frame (looks along -z)

  // Object state.
  bool has_object() const { return has_object_; }
  bool has_held() const { return has_held_; }
  SE3 ObjectPose() const;     // body "object" in world
  Pose4 ObjectPose4() const;  // (x, y, z, yaw) of the object frame
  ObjectPlacement placement() const { return placement_; }

  // Generic state queries (throw std::out_of_range naming the unknown name).
  int BodyId(const std::string& name) const;
  int GeomId(const std::string& name) const;
  int SiteId(const std::string& name) const;
  int JointId(const std::string& name) const;
  int CameraId(const std::string& name) const;
  SE3 BodyPose(const std::string& name) const;
  Vec3 BodyLinearVelocity(const std::string& name) const;  // world frame, of the body origin
  SE3 SitePose(const std::string& name) const;
  Vec3 SitePosition(const std::string& name) const;
  double JointPosition(const std::string& name) const;  // first qpos of the joint
  double JointVelocity(const std::string& name) const;
  // True when any geom of body `a` (or of its descendants when subtree) touches any geom of
  // body `b` (or descendants) in the current contacts. Empty `b` = anything else.
  bool InContact(const std::string& a, const std::string& b, bool subtree = true) const;
  // Total normal contact force between the two bodies' subtrees (N).
  double ContactForce(const std::string& a, const std::string& b) const;

  // Teleports a floating body (a top-level body with a free joint, or with three slide joints
  // along world x, y, z such as the pour particles) to T with zero velocity; a translation-only
  // body takes T's translation. For resets and kinematic collection, never during a task.
  void SetFloatingBodyPose(int body, const SE3& T);

  // Workspace: the box the end-effector origin may be commanded in (table footprint
  // enlarged by `margin`, from the table top to start_height + 0.1).
  Eigen::AlignedBox3d Workspace(double margin = 0.05) const;

  double table_height() const { return config_.table_height; }
  double table_half_x() const { return table_half_x_; }
  double table_half_y() const { return table_half_y_; }
  const WorldConfig& config() const { return config_; }
  const ObjectSpec& object() const { return object_; }
  const std::string& mjcf() const { return mjcf_; }

  const mjModel* model() const { return model_; }
  mjModel* model() { return model_; }
  const mjData* data() const { return data_; }
  mjData* data() { return data_; }

 private:
  void PlaceObject(const ObjectPlacement& placement);
  void GraspHeldObject();
  void Settle(double seconds);
  void PlaceParticles(const SE3& T_WH);
  void StepOnce();  // mj_step + the contact-capacity check
  enum class Floating { kNone, kFree, kTranslation };
  Floating FloatingKind(int body) const;

  ObjectSpec object_;
  WorldConfig config_;
  std::string mjcf_;
  double table_half_x_ = 0, table_half_y_ = 0;
  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  bool has_object_ = false;
  bool has_held_ = false;
  double gripper_command_ = 0;
  ObjectPlacement placement_;
  // Cached ids.
  int gripper_body_ = -1, mocap_id_ = -1, gripper_qpos_ = -1, gripper_qvel_ = -1;
  int left_joint_ = -1, right_joint_ = -1, left_act_ = -1, right_act_ = -1;
  int object_body_ = -1, object_qpos_ = -1, object_qvel_ = -1;
  int held_body_ = -1, held_qpos_ = -1, held_qvel_ = -1;
  std::vector<int> particle_bodies_;  // ObjectSpec::mjcf_world "particle_<i>" bodies
};

// Half extent of the table that the wrist camera sees entirely from `height` above it.
double FittedTableHalfExtent(const CameraIntrinsics& camera, double height, double fill);

}  // namespace rarbot::sim
