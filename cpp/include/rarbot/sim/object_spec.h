// What the simulated world needs to know about one catalog object. Produced by the catalog
// (cpp/include/rarbot/sim/catalog.h, procedural or user-defined), consumed by the world
// (cpp/include/rarbot/sim/world.h). Frames: the object frame O has its origin on the table
// surface under the object's base centre, z up; fragments are written in that frame.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "rarbot/geometry.h"

namespace rarbot::sim {

// Highest n-fold symmetry an object spec may declare (beyond it, declare 0: continuous).
inline constexpr int kMaxRotationalSymmetry = 24;

struct ObjectSpec {
  std::string name;          // unique id, e.g. "mug_03"
  std::string object_class;  // e.g. "mug"
  std::string task;          // one of grasp, pour, close_bottle, insert_bread, unscrew
  std::string split;         // train, intra, inter

  // MJCF children of the <body name="object"> the world creates at the object pose (geoms,
  // sites, child bodies with joints such as a hinged cap). Names must be prefixed "object_".
  std::string mjcf_body;
  // MJCF children of <asset> (meshes, textures, materials) used by the fragments.
  std::string mjcf_assets;
  // true: the world gives the object a free joint (it can be lifted); false: welded to the table.
  bool free_joint = true;

  // Optional object held in the gripper at episode start (bread slice, cup, cap): MJCF children
  // of <body name="held"> (names prefixed "held_"), placed at held_in_gripper (pose of the held
  // body's frame in the yaw frame of the end-effector) and grasped physically at reset.
  std::string held_body;
  Pose4 held_in_gripper;
  // Optional loose top-level bodies (MuJoCo allows free joints only at the top level), e.g. the
  // ~20 spheres a pour starts with inside the held cup. Bodies named "particle_<i>" with a
  // <freejoint/>, or with three slide joints along world x, y, z (translation only: what the
  // catalog's frictionless spheres use, whose rotation is dynamically inert); their pos is
  // given in the held body's frame: World::Reset moves them there (held pose * pos, zero
  // velocity) after grasping the held object, then settles.
  std::string mjcf_world;

  // b^O: the bottleneck pose of the end-effector in the object frame (object visible from it).
  Pose4 bottleneck_in_object;

  // Order n of the object's rotational symmetry about its z axis, as the wrist camera sees it
  // and as the task allows: 1 none (a mug's handle), n >= 2 n-fold (2: a box, a toaster
  // without its lever...), 0 continuous (a can, a bowl). b^O turned by 2 pi k / n (any angle
  // for 0) about the object's axis is then an equally good bottleneck: its image is the same,
  // and the demonstration replayed from it does the task. Alignment training labels each
  // observation with the nearest such bottleneck (otherwise one image has many labels), and
  // alignment error is measured to it. Recorded in every demonstration's attributes.
  int rotational_symmetry = 1;

  // The seed of the procedural catalog the object was generated from (MakeObject); none for a
  // user object. Under another seed the same name is another object, so collection records it
  // in each demonstration's attributes and deployment on the catalog refuses a different one.
  std::optional<std::uint64_t> catalog_seed;

  // Task parameters (e.g. "lift_height", "slot_depth", "neck_radius") and their values.
  std::map<std::string, double> params;
};

}  // namespace rarbot::sim
