// The object catalog: procedurally generated everyday objects (deterministic from a seed) plus
// objects users describe in a small JSON spec file, all as ObjectSpec (object_spec.h).
//
// Splits follow the paper (Di Palo & Johns 2024, Sec. IV): 10 training objects (one
// demonstration each, tasks across grasp / pour / close_bottle / insert_bread / unscrew),
// 25 unseen objects of the training classes ("intra"; the paper tests on 35 objects: 25 novel
// objects of the training classes) and 10 objects of classes never
// demonstrated ("inter", grasp and pour only). Names are "<class>_<split>_<index>".
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "rarbot/sim/object_spec.h"

namespace rarbot::sim {

// Gripper dimensions the catalog sizes its objects for (graspable widths, clearances). They
// mirror the world's parallel-jaw gripper (world.h); kept here so the catalog has no MuJoCo
// dependency.
struct GripperFit {
  double max_grasp_width = 0.085;  // widest object part the open fingers clear (m)
  double finger_length = 0.05;     // fingertip length below the end-effector origin (m)
};

// Classes demonstrated in training, and classes used only at test time ("inter").
const std::vector<std::string>& TrainingClasses();
const std::vector<std::string>& UnseenClasses();
// The task every object of a class performs (throws std::invalid_argument for unknown class).
const std::string& TaskOfClass(const std::string& object_class);
// Validators used by the catalog and the user spec loader (throw std::invalid_argument).
void CheckTask(const std::string& task);
void CheckSplit(const std::string& split);

// One procedural object: class, split, index within (class, split), catalog seed. The same
// arguments always give the same MJCF text.
ObjectSpec MakeObject(const std::string& object_class, const std::string& split, int index,
                      std::uint64_t seed = 0);

// A user object from a JSON spec file; the format, field by field, is docs/objects.md:
//   {"name": "my_can", "class": "can", "mesh": "my_can.obj", "units": "mm",
//    "params": {"grasp_z": 0.06}}
// Paths are relative to the spec file. Strict: unknown fields and parameters (with the closest
// known one), wrong types, missing files, a mesh MuJoCo refuses, an object below the table or
// too wide for the open gripper at its grasp point are errors (std::runtime_error) naming the
// file and the field. A spec gives the grasp point (params.grasp_*) or the bottleneck and gets
// the other by the catalog's convention (the wrist camera straight above the grasp point).
ObjectSpec LoadUserObject(const std::filesystem::path& spec_path);

// Catalog names, "split:NAME" / "split:all", user spec .json files and directories of them (each
// *.json in it, sorted), in that order, as ObjectSpecs; the one resolver of every command's
// --objects. Throws std::invalid_argument for an unknown name, a missing path, an empty
// directory or two objects of one name; std::runtime_error for a bad spec.
std::vector<ObjectSpec> ResolveObjects(const std::vector<std::string>& items,
                                       std::uint64_t catalog_seed = 0);
// "a,b,,c" -> {"a", "b", "c"} (rarbot-deploy's comma-separated --objects).
std::vector<std::string> SplitObjectList(const std::string& comma_separated);

// The colliding surface of `spec`'s object compiled in a World, sampled about every 2 mm, in the
// object frame: one point set per geom (MuJoCo collides each as its convex hull).
std::vector<std::vector<Vec3>> ObjectSurfacePoints(const ObjectSpec& spec);
// Empty when the open fingers, descending onto the grasp point (params grasp_x/y/z/yaw), clear
// the object and close on it; else what is wrong (an object part under a pad: too wide; nothing
// between the pads: the grasp point misses the object).
std::string GraspFitProblem(const ObjectSpec& spec, const std::vector<std::vector<Vec3>>& surface,
                            const GripperFit& gripper = {});

class Catalog {
 public:
  Catalog() = default;
  // The 45-object paper catalog generated from `seed`.
  static Catalog Procedural(std::uint64_t seed = 0);

  const std::vector<ObjectSpec>& objects() const { return objects_; }
  std::vector<ObjectSpec> Split(const std::string& split) const;
  std::vector<std::string> Names() const;
  bool Contains(const std::string& name) const;
  // Lookup by name; an unknown name throws std::out_of_range listing the closest names.
  const ObjectSpec& Get(const std::string& name) const;
  // Adds an object (validated: class, task, split, unique name, "object_"/"held_" prefixes).
  void Add(ObjectSpec spec);

 private:
  std::vector<ObjectSpec> objects_;
};

// Checks an ObjectSpec for the world's conventions; throws std::invalid_argument naming the
// object and the offending field.
void ValidateObjectSpec(const ObjectSpec& spec);

}  // namespace rarbot::sim
