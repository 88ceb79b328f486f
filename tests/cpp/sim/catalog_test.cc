// The procedural catalog: 45 objects in the paper's splits, deterministic MJCF, every object
// compiles in the World and rests stably on the table; lookup and user-object errors.
#include "rarbot/sim/catalog.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <regex>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "../../../cpp/src/buffer/file_ops.h"  // private header of the buffer component
#include "rarbot/sim/demonstrator.h"
#include "rarbot/sim/renderer.h"
#include "rarbot/sim/world.h"
#include "test_support.h"

namespace rarbot::sim {
namespace {

TEST(Catalog, PaperSplits) {
  const Catalog c = Catalog::Procedural(0);
  EXPECT_EQ(c.objects().size(), 45u);
  EXPECT_EQ(c.Split("train").size(), 10u);
  EXPECT_EQ(c.Split("intra").size(), 25u);
  EXPECT_EQ(c.Split("inter").size(), 10u);
  std::set<std::string> train_classes, tasks;
  for (const auto& o : c.Split("train")) {
    train_classes.insert(o.object_class);
    tasks.insert(o.task);
  }
  EXPECT_EQ(tasks,
            (std::set<std::string>{"grasp", "pour", "close_bottle", "insert_bread", "unscrew"}));
  for (const auto& o : c.Split("intra")) EXPECT_TRUE(train_classes.count(o.object_class)) << o.name;
  for (const auto& o : c.Split("inter")) {
    EXPECT_FALSE(train_classes.count(o.object_class)) << o.name;
    EXPECT_TRUE(o.task == "grasp" || o.task == "pour") << o.name;
  }
  EXPECT_EQ(c.Get("mug_train_0").object_class, "mug");
}

TEST(Catalog, DeterministicFromSeed) {
  const Catalog a = Catalog::Procedural(7), b = Catalog::Procedural(7), d = Catalog::Procedural(8);
  for (size_t i = 0; i < a.objects().size(); ++i) {
    EXPECT_EQ(a.objects()[i].mjcf_body, b.objects()[i].mjcf_body);
    EXPECT_EQ(a.objects()[i].mjcf_assets, b.objects()[i].mjcf_assets);
    EXPECT_EQ(a.objects()[i].held_body, b.objects()[i].held_body);
  }
  int differ = 0;
  for (size_t i = 0; i < a.objects().size(); ++i)
    differ += a.objects()[i].mjcf_body != d.objects()[i].mjcf_body;
  EXPECT_EQ(differ, 45);
  // Objects of one class vary in shape (different MJCF) within a catalog.
  EXPECT_NE(a.Get("can_intra_0").mjcf_body, a.Get("can_intra_1").mjcf_body);
}

TEST(Catalog, UnknownNamesSuggestCloseOnes) {
  const Catalog c = Catalog::Procedural(0);
  try {
    c.Get("mug_trian_0");
    FAIL() << "expected std::out_of_range";
  } catch (const std::out_of_range& e) {
    EXPECT_NE(std::string(e.what()).find("mug_train_0"), std::string::npos) << e.what();
  }
  EXPECT_THROW(MakeObject("spaceship", "train", 0), std::invalid_argument);
  EXPECT_THROW(MakeObject("mug", "validation", 0), std::invalid_argument);
  EXPECT_THROW(CheckTask("juggle"), std::invalid_argument);
}

// Every object compiles in the world; after a reset it rests where it was put (no toppling, no
// sinking), the held object (if any) is still between the fingers and pour particles are in the
// cup.
TEST(Catalog, EveryObjectCompilesAndRestsStably) {
  const Catalog c = Catalog::Procedural(0);
  // The training objects and the unseen classes: one object of each of the 20 classes.
  std::vector<ObjectSpec> objects = c.Split("train");
  for (const auto& o : c.Split("inter")) objects.push_back(o);
  for (const auto& o : objects) {
    SCOPED_TRACE(o.name);
    WorldConfig cfg;
    cfg.settle_time = 0.5;
    World w(o, cfg);
    const ObjectPlacement p = w.Reset(3);
    const Pose4 q = w.ObjectPose4();
    EXPECT_NEAR(q.x, p.x, 0.003);
    EXPECT_NEAR(q.y, p.y, 0.003);
    EXPECT_NEAR(q.z, 0.0, 0.003);
    EXPECT_NEAR(WrapAngle(q.theta - p.theta), 0.0, 0.02);
    const SE3 T = w.ObjectPose();
    EXPECT_GT(T.linear()(2, 2), 0.999) << "object tilted";
    if (w.has_held()) {
      const SE3 Y = YawFrameToSE3(w.EePose());
      const Vec3 rel = Y.inverse() * w.BodyPose(kHeldBody).translation();
      EXPECT_NEAR(rel.z(), o.held_in_gripper.z, 0.005) << "held object slipped";
      EXPECT_NEAR(rel.x(), o.held_in_gripper.x, 0.004);
      EXPECT_NEAR(rel.y(), o.held_in_gripper.y, 0.004) << "held object slid along the pads";
    }
    if (o.task == "pour") {
      const SE3 H = w.BodyPose(kHeldBody);
      for (int i = 0; i < 20; ++i) {
        const Vec3 pl = H.inverse() * w.BodyPose("particle_" + std::to_string(i)).translation();
        EXPECT_LT(pl.head<2>().norm(), o.params.at("cup_inner_radius")) << "particle " << i;
        EXPECT_GT(pl.z(), 0.0) << "particle " << i;
      }
    }
  }
}

// Fraction of object pixels whose depth differs by more than 1 cm between the wrist views from
// b^W and from b^W turned by `angle` about the object's vertical axis.
double DepthChangeUnderTurn(const ObjectSpec& o, double angle) {
  WorldConfig cfg;
  cfg.settle_time = 0.02;  // geometry only
  World w(o, cfg);
  w.Reset(9);
  Renderer r(w);
  const Pose4 obj = w.ObjectPose4();
  const Pose4 b_obj = DisplacementInEndEffector(obj, BottleneckInWorld(w));
  const double c = std::cos(angle), s = std::sin(angle);
  const Pose4 turned = ApplyDisplacement(
      obj, {c * b_obj.x - s * b_obj.y, s * b_obj.x + c * b_obj.y, b_obj.z, b_obj.theta + angle});
  w.TeleportGripper(EndEffectorToSE3(BottleneckInWorld(w)));
  const RgbdImage a = r.RenderWrist(w);
  w.TeleportGripper(EndEffectorToSE3(turned));
  const RgbdImage b = r.RenderWrist(w);
  // The camera looks straight down from the same height in both views: pixels at the table's
  // depth or deeper (the table, the floor beyond its edge) are not the object.
  const float table_depth = static_cast<float>(w.CameraPose("wrist").translation().z()) - 0.005f;
  // A pixel counts when it and its four neighbours all changed: the thin lines along which a
  // 20-gon's walls move under a turn do not count, a handle's area does.
  const int h = a.height, wd = a.width;
  auto changed = [&](int y, int x) {
    const size_t i = static_cast<size_t>(y) * wd + x;
    return std::min(a.depth[i], b.depth[i]) < table_depth &&
           std::abs(a.depth[i] - b.depth[i]) > 0.01f;
  };
  size_t n = 0;
  for (int y = 1; y + 1 < h; ++y)
    for (int x = 1; x + 1 < wd; ++x)
      n += changed(y, x) && changed(y - 1, x) && changed(y + 1, x) && changed(y, x - 1) &&
           changed(y, x + 1);
  return static_cast<double>(n) / (static_cast<double>(h) * wd);
}

TEST(Catalog, DeclaredSymmetryIsWhatTheWristCameraSees) {
  // Every object of a class declares its class's symmetry, and the declaration holds in the
  // images alignment trains on: turning the bottleneck by a symmetry angle leaves the depth
  // view unchanged (up to the wall polygons), while a half turn visibly changes the view of
  // an object declared without symmetry (its handle, spout or lever moves).
  const Catalog c = Catalog::Procedural(0);
  std::map<std::string, int> declared;
  for (const auto& o : c.objects()) {
    auto [it, fresh] = declared.emplace(o.object_class, o.rotational_symmetry);
    EXPECT_EQ(it->second, o.rotational_symmetry) << o.name;
  }
  EXPECT_EQ(declared.at("can"), 0);
  EXPECT_EQ(declared.at("box"), 2);
  EXPECT_EQ(declared.at("mug"), 1);
  constexpr double kPi = std::numbers::pi;
  for (const auto& o : c.objects()) {
    const int n = o.rotational_symmetry;
    if (n == 1) {
      const double half = DepthChangeUnderTurn(o, kPi);
      std::printf("  %-19s none       half turn changes %.4f of the pixels\n", o.name.c_str(),
                  half);
      EXPECT_GT(half, 0.004) << o.name << " looks symmetric: declare its rotational_symmetry";
    } else {
      const double angle = n == 0 ? 1.1 : 2 * kPi / n;  // 1.1 rad: no wall polygon's symmetry
      const double same = DepthChangeUnderTurn(o, angle);
      std::printf("  %-19s order %d    turn by %.2f rad changes %.4f\n", o.name.c_str(), n, angle,
                  same);
      EXPECT_LT(same, 0.0025) << o.name << " is not symmetric under a turn of " << angle;
    }
  }
}

// A held object moves with the camera, so whatever of the object it hides at the bottleneck
// is hidden in every observation near it: it must stay out of the wrist view there. Measured by
// rendering the bottleneck view with the held object in the gripper and with it moved away.
TEST(Catalog, HeldObjectIsOutOfTheWristViewAtTheBottleneck) {
  const Catalog c = Catalog::Procedural(0);
  int checked = 0;
  for (const auto& o : c.objects()) {
    if (o.held_body.empty()) continue;
    SCOPED_TRACE(o.name);
    WorldConfig cfg;
    cfg.settle_time = 0.02;  // geometry only
    World w(o, cfg);
    w.Reset(9);
    Renderer r(w);
    // Carried rigidly to b^W, as collection carries it (the pads hold it after the reset).
    const int held_body = w.BodyId(kHeldBody);
    const SE3 held_in_gripper = w.GripperPose().inverse() * w.BodyPose(kHeldBody);
    const SE3 T_WB = EndEffectorToSE3(BottleneckInWorld(w));
    w.TeleportGripper(T_WB);
    w.SetFloatingBodyPose(held_body, T_WB * held_in_gripper);  // runs mj_kinematics
    const RgbdImage held = r.RenderWrist(w);
    SE3 away = SE3::Identity();
    away.translation() = Vec3(5.0, 5.0, 0.5);  // far outside the camera's view
    w.SetFloatingBodyPose(held_body, away);
    const RgbdImage gone = r.RenderWrist(w);
    size_t hidden = 0;
    for (size_t i = 0; i < held.depth.size(); ++i)
      hidden += std::abs(held.depth[i] - gone.depth[i]) > 0.005f;
    EXPECT_EQ(hidden, 0u) << o.name << ": the held object covers " << hidden << " of "
                          << held.depth.size() << " wrist pixels at the bottleneck";
    ++checked;
  }
  EXPECT_GE(checked, 10);  // every pour target, bottle and toaster of the catalog
}

// ---------------- user objects (docs/objects.md) ----------------

// A box mesh written as OBJ: half extents (hx, hy, hz), base at z0, every length times `unit`
// (1000: a mesh in millimetres); `flip`: one face wound the other way (MuJoCo refuses it).
void WriteBoxObj(const std::filesystem::path& p, double hx, double hy, double hz, double z0 = 0,
                 bool flip = false, double unit = 1.0) {
  std::ofstream f(p);
  for (int k = 0; k < 8; ++k)
    f << "v " << unit * (k & 1 ? hx : -hx) << " " << unit * (k & 2 ? hy : -hy) << " "
      << unit * (z0 + (k & 4 ? 2 * hz : 0)) << "\n";
  const int faces[6][4] = {{1, 3, 4, 2}, {5, 6, 8, 7}, {1, 2, 6, 5},
                           {3, 7, 8, 4}, {1, 5, 7, 3}, {2, 4, 8, 6}};
  for (int i = 0; i < 6; ++i) {
    f << "f";
    for (int j = 0; j < 4; ++j) f << " " << faces[i][flip && i == 0 ? 3 - j : j];
    f << "\n";
  }
}

// A binary STL tetrahedron, 4 cm, base on z = 0 (MuJoCo 2.2.2 reads binary STL only).
void WriteTetStl(const std::filesystem::path& p) {
  std::ofstream f(p, std::ios::binary);
  const float v[4][3] = {{-0.02f, -0.02f, 0}, {0.02f, -0.02f, 0}, {0, 0.02f, 0}, {0, 0, 0.04f}};
  const int t[4][3] = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {2, 0, 3}};
  const char header[80] = {};
  f.write(header, 80);
  const std::uint32_t n = 4;
  f.write(reinterpret_cast<const char*>(&n), 4);
  for (auto& tri : t) {
    const float normal[3] = {0, 0, 0};
    f.write(reinterpret_cast<const char*>(normal), 12);
    for (int k : tri) f.write(reinterpret_cast<const char*>(v[k]), 12);
    const std::uint16_t attr = 0;
    f.write(reinterpret_cast<const char*>(&attr), 2);
  }
}

// Writes `json` to dir/name and returns the load's error ("" when it loads).
std::string LoadError(const std::filesystem::path& dir, const std::string& json,
                      const std::string& name = "bad.json") {
  std::ofstream(dir / name) << json;
  try {
    LoadUserObject(dir / name);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

double MaxZ(const ObjectSpec& s) {
  double z = -1;
  for (const auto& pts : ObjectSurfacePoints(s))
    for (const Vec3& p : pts) z = std::max(z, p.z());
  return z;
}

constexpr const char* kBox =
    R"("name": "ubox", "class": "box", "mesh": "box.obj", "params": {"grasp_z": 0.04})";

TEST(Catalog, UserMeshLoadsWithTheCatalogsGraspConvention) {
  rarbot::testing::TempDir dir;
  WriteBoxObj(dir.path() / "box.obj", 0.025, 0.03, 0.04);
  std::ofstream(dir.path() / "box.json") << "{" << kBox << "}";
  const ObjectSpec s = LoadUserObject(dir.path() / "box.json");
  EXPECT_EQ(s.task, "grasp");  // the class's task
  EXPECT_EQ(s.split, "train");
  EXPECT_EQ(s.rotational_symmetry, 1);       // the default: no symmetry assumed
  EXPECT_FALSE(s.catalog_seed.has_value());  // not from the procedural catalog
  EXPECT_DOUBLE_EQ(s.params.at("lift_height"), 0.10);
  EXPECT_DOUBLE_EQ(s.params.at("grasp_x"), 0.0);
  // Only a grasp point given: the bottleneck is the catalog's, the wrist camera straight above
  // the grasp point (not the fingers: the view is centred on the object).
  const Pose4 b = s.bottleneck_in_object;
  const Vec3 camera = WristCameraPosition(b);
  EXPECT_NEAR(camera.x(), 0.0, 1e-9);
  EXPECT_NEAR(camera.y(), 0.0, 1e-9);
  EXPECT_GT(std::hypot(b.x, b.y), 0.05);  // the end-effector is beside it
  EXPECT_NEAR(b.z, 0.04 + 0.05 + 0.15, 1e-9);
  EXPECT_EQ(Catalog::Procedural(5).Get("can_train_0").catalog_seed,
            std::optional<std::uint64_t>(5));
  World w(s);
  w.Reset(1);
  EXPECT_NEAR(w.ObjectPose4().z, 0.0, 0.003);

  // Only a bottleneck given: the grasp point is under its camera (7 cm beside its fingers),
  // which is what the catalog's bottleneck of the same grasp point gives back.
  std::ofstream(dir.path() / "bn.json")
      << R"({"name": "ubox", "class": "box", "mesh": "box.obj", "bottleneck": [)" << b.x << ", "
      << b.y << ", " << b.z << ", " << b.theta << "]}";
  const ObjectSpec t = LoadUserObject(dir.path() / "bn.json");
  EXPECT_NEAR(t.params.at("grasp_x"), 0.0, 1e-9);
  EXPECT_NEAR(t.params.at("grasp_y"), 0.0, 1e-9);
  EXPECT_NEAR(t.params.at("grasp_z"), 0.04, 1e-9);
  // The old default (grasp under the end-effector) put it 7 cm off this box: now a message.
  const std::string off = LoadError(
      dir.path(),
      R"({"name": "x", "class": "box", "mesh": "box.obj", "bottleneck": [0, 0, 0.24, 0]})");
  EXPECT_NE(off.find("nothing of the object is between the open fingers"), std::string::npos)
      << off;
  EXPECT_NE(off.find("wrist camera"), std::string::npos) << off;
}

TEST(Catalog, UserSpecErrorsNameTheFileAndTheField) {
  rarbot::testing::TempDir dir;
  WriteBoxObj(dir.path() / "box.obj", 0.025, 0.03, 0.04);
  std::ofstream(dir.path() / "frag.xml")
      << R"(<geom name="body" type="box" size="0.02 0.02 0.04" pos="0 0 0.04"/>)";
  const std::string frag =
      R"("name": "x", "class": "box", "mjcf": "frag.xml", "params": {"grasp_z": 0.04})";
  const std::string box = kBox;
  const std::string no_params = R"("name": "x", "class": "box", "mesh": "box.obj")";
  for (const auto& [json, needle] : std::vector<std::pair<std::string, std::string>>{
           {"{" + box + R"(, "rotatonal_symmetry": 2})",
            "unknown field rotatonal_symmetry (did you mean rotational_symmetry?)"},
           {"{" + box + R"(, "colour": [1, 0, 0, 1]})",
            "unknown field colour (did you mean rgba?)"},
           {"{" + no_params + R"(, "params": {"grasp_z": 0.04, "lift_hieght": 0.2}})",
            "field params.lift_hieght: unknown parameter (did you mean lift_height?)"},
           {"{" + no_params + R"(, "params": {"grasp_z": 0.04, "rim_z": 0.1}})",
            "field params.rim_z: a parameter of task pour, not of grasp"},
           {"{" + no_params + R"(, "params": {"grasp_z": "0.04"}})",
            "field params.grasp_z: expected a number, got a string (\"0.04\")"},
           {"{" + box + R"(, "mass": "0.3"})",
            "field mass: expected a number, got a string (\"0.3\")"},
           {"{" + box + R"(, "mass": -1})", "field mass: expected a number > 0, got -1"},
           {"{" + box + R"(, "scale": 0})", "field scale: expected a number > 0"},
           {"{" + box + R"(, "free": "yes"})", "field free: expected true or false, got a string"},
           {"{" + box + R"(, "rgba": ["red", 0, 0, 1]})", "field rgba[0]: expected a number"},
           {"{" + box + R"(, "rgba": [2, 0, 0, 1]})", "field rgba: expected [r, g, b, a]"},
           {"{" + box + R"(, "rgba": [1, 0, 0]})", "field rgba: expected [r, g, b, a]"},
           {"{" + box + R"(, "pos": [0, 0]})", "field pos: expected [x, y, z]"},
           {"{" + box + R"(, "quat": [0, 0, 0, 0]})", "field quat: expected a non-zero quaternion"},
           {"{" + box + R"(, "units": "inch"})", "field units: expected one of m, cm, mm"},
           {"{" + box + R"(, "up_axis": "w"})", "field up_axis: expected one of x, y, z"},
           // 2^32 + 2 read into an int is 2: it must not pass as a 2-fold symmetry
           {"{" + box + R"(, "rotational_symmetry": 4294967298})", "field rotational_symmetry"},
           {"{" + box + R"(, "rotational_symmetry": 25})", "field rotational_symmetry"},
           {"{" + box + R"(, "rotational_symmetry": 2.5})", "field rotational_symmetry"},
           {"{" + box + R"(, "rotational_symmetry": "round"})", "field rotational_symmetry"},
           {R"({"name": "x", "class": "mugg", "mesh": "box.obj", "params": {"grasp_z": 0.04}})",
            "field class: unknown class \"mugg\" (did you mean mug?)"},
           {R"({"name": "x", "class": "apple", "mesh": "box.obj", "params": {"grasp_z": 0.04}})",
            "field task: missing: class \"apple\" is not a catalog class"},
           {"{" + box + R"(, "task": "grsap"})",
            "field task: unknown task \"grsap\" (did you mean grasp?)"},
           {"{" + box + R"(, "split": "test"})", "field split: unknown split \"test\""},
           {"{" + box + R"(, "task": "pour"})",
            "field held: missing: task pour starts with an object in the gripper (the cup with "
            "its particles)"},
           {"{" + box + R"(, "held": "mug_train_0"})",
            "field held: task grasp starts with an empty gripper"},
           {R"({"name": "x", "class": "box", "mesh": "nope.obj", "params": {"grasp_z": 0.04}})",
            "field mesh: file not found"},
           {R"({"name": "x", "class": "box", "mesh": "box.ply", "params": {"grasp_z": 0.04}})",
            "field mesh: expected an .obj or .stl file"},
           {"{" + no_params + "}", "missing the grasp point or the bottleneck"},
           {"{" + no_params + R"(, "bottleneck": [0, 0, 0.2]})",
            "field bottleneck: expected [x, y, z, theta]"},
           {R"({"class": "box", "mesh": "box.obj"})", "missing field name"},
           {R"({"name": "x", "class": "box", "params": {"grasp_z": 0.04}})", "give exactly one of"},
           // The mjcf route sets its own sizes, masses and colours: the mesh fields are refused.
           {"{" + frag + R"(, "scale": 2})", "field scale: used with mesh only"},
           {"{" + frag + R"(, "mass": 0.3})", "field mass: used with mesh only"},
           {"{" + frag + R"(, "rgba": [1, 0, 0, 1]})", "field rgba: used with mesh only"},
           {"{" + box + R"(, "mjcf_assets": "a.xml"})", "field mjcf_assets: used with mjcf only"},
           {"{not json", "invalid JSON"},
       }) {
    const std::string e = LoadError(dir.path(), json);
    EXPECT_NE(e.find(needle), std::string::npos) << json << "\n  -> " << e;
    EXPECT_NE(e.find("bad.json"), std::string::npos) << e;
  }
  // A new class with its task loads (grouped as its own class in the tables).
  EXPECT_EQ(
      LoadError(
          dir.path(),
          R"({"name": "x", "class": "apple", "task": "grasp", "mesh": "box.obj", "params": {"grasp_z": 0.04}, "comment": "a new class"})"),
      "");
  EXPECT_EQ(LoadError(dir.path(), "{" + frag + "}"), "");
}

TEST(Catalog, UserMeshesMuJoCoRefusesAreCaughtAtLoad) {
  rarbot::testing::TempDir dir;
  WriteBoxObj(dir.path() / "flip.obj", 0.025, 0.03, 0.04, 0, /*flip=*/true);
  const std::string e = LoadError(
      dir.path(),
      R"({"name": "x", "class": "box", "mesh": "flip.obj", "params": {"grasp_z": 0.04}})");
  EXPECT_NE(e.find("bad.json: field mesh: MuJoCo refuses"), std::string::npos) << e;
  EXPECT_NE(e.find("inconsistent orientation"), std::string::npos) << e;
  std::ofstream(dir.path() / "broken.xml") << R"(<geom name="a" type="box" size="0.02"/>)";
  const std::string f = LoadError(
      dir.path(),
      R"({"name": "x", "class": "box", "mjcf": "broken.xml", "params": {"grasp_z": 0.04}})");
  EXPECT_NE(f.find("field mjcf: MuJoCo refuses"), std::string::npos) << f;
}

// MuJoCo collides a mesh as its convex hull: a concave or an open mesh loads with a note
// (grasping a bowl from outside works with its hull), a closed convex one without.
TEST(Catalog, ConcaveAndOpenMeshesAreNotedAtLoad) {
  rarbot::testing::TempDir dir;
  {
    // A U (a 6 x 6 cm block with a 4 x 5 cm notch from the top) extruded 4 cm along y.
    const double outline[8][2] = {{-0.03, 0},   {0.03, 0},     {0.03, 0.06},  {0.02, 0.06},
                                  {0.02, 0.01}, {-0.02, 0.01}, {-0.02, 0.06}, {-0.03, 0.06}};
    std::ofstream f(dir.path() / "u.obj");
    for (double y : {-0.02, 0.02})
      for (const auto& p : outline) f << "v " << p[0] << " " << y << " " << p[1] << "\n";
    for (int i = 0; i < 8; ++i) {
      const int j = (i + 1) % 8;
      f << "f " << i + 1 << " " << j + 1 << " " << j + 9 << "\nf " << i + 1 << " " << j + 9 << " "
        << i + 9 << "\n";
    }
    for (const auto& q : {std::array<int, 4>{0, 1, 4, 5}, {0, 5, 6, 7}, {1, 2, 3, 4}}) {
      f << "f " << q[0] + 1 << " " << q[2] + 1 << " " << q[1] + 1 << "\nf " << q[0] + 1 << " "
        << q[3] + 1 << " " << q[2] + 1 << "\n";
      f << "f " << q[0] + 9 << " " << q[1] + 9 << " " << q[2] + 9 << "\nf " << q[0] + 9 << " "
        << q[2] + 9 << " " << q[3] + 9 << "\n";
    }
  }
  WriteBoxObj(dir.path() / "box.obj", 0.025, 0.03, 0.04);
  {
    std::ifstream in(dir.path() / "box.obj");
    std::ofstream out(dir.path() / "open.obj");
    for (std::string line; std::getline(in, line);)
      if (line != "f 5 6 8 7") out << line << "\n";  // no lid
  }
  auto note = [&](const std::string& mesh) {
    ::testing::internal::CaptureStderr();
    const std::string e = LoadError(dir.path(), R"({"name": "x", "class": "box", "mesh": ")" +
                                                    mesh + R"(", "params": {"grasp_z": 0.03}})");
    EXPECT_EQ(e, "") << mesh;
    return ::testing::internal::GetCapturedStderr();
  };
  const std::string u = note("u.obj");
  EXPECT_NE(u.find("bad.json: field mesh: note: the mesh is concave (its volume is 44% of its "
                   "convex hull's)"),
            std::string::npos)
      << u;
  EXPECT_NE(note("open.obj").find("not closed (4 edges"), std::string::npos);
  EXPECT_EQ(note("box.obj"), "");
}

// ---------------- collision_parts: a convex decomposition of a concave mesh ----------------

// An axis-aligned box from corner `lo` to corner `hi`, as OBJ with outward faces.
void WriteAabbObj(const std::filesystem::path& p, const Vec3& lo, const Vec3& hi) {
  std::ofstream f(p);
  for (int k = 0; k < 8; ++k)
    f << "v " << (k & 1 ? hi : lo).x() << " " << (k & 2 ? hi : lo).y() << " "
      << (k & 4 ? hi : lo).z() << "\n";
  f << "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
}

// An open-top container (a tray): outer half width kTrayA, inner half width kTrayB, kTrayH tall,
// its inner floor at kTrayT; one closed triangle mesh (16 vertices, 28 faces), concave.
constexpr double kTrayA = 0.03, kTrayB = 0.025, kTrayH = 0.05, kTrayT = 0.005;
void WriteTrayObj(const std::filesystem::path& p) {
  std::ofstream f(p);
  // Four squares, corners counter-clockwise from above: outer bottom, outer top, inner top
  // (the rim's inner edge), inner bottom (the floor of the cavity).
  const double square[4][3] = {
      {kTrayA, 0, 0}, {kTrayA, kTrayH, 0}, {kTrayB, kTrayH, 0}, {kTrayB, kTrayT, 0}};
  for (const auto& sq : square)
    for (const auto& c : {std::array<int, 2>{-1, -1}, {1, -1}, {1, 1}, {-1, 1}})
      f << "v " << c[0] * sq[0] << " " << c[1] * sq[0] << " " << sq[1] << "\n";
  auto quad = [&](int a, int b, int c, int d) {
    f << "f " << a + 1 << " " << b + 1 << " " << c + 1 << "\nf " << a + 1 << " " << c + 1 << " "
      << d + 1 << "\n";
  };
  quad(0, 3, 2, 1);      // outer bottom, facing down
  quad(12, 13, 14, 15);  // the cavity's floor, facing up
  for (int i = 0; i < 4; ++i) {
    const int j = (i + 1) % 4;
    quad(i, j, 4 + j, 4 + i);            // outer wall
    quad(4 + i, 4 + j, 8 + j, 8 + i);    // rim
    quad(8 + i, 8 + j, 12 + j, 12 + i);  // inner wall, facing the cavity
  }
}

// The tray's exact convex decomposition: its floor and four walls as boxes, in dir/tray.parts
// with a parts.json made from `mesh` (as `rarbot sim decompose` writes it). Returns the part
// volumes.
std::vector<double> WriteTrayParts(const std::filesystem::path& dir,
                                   const std::filesystem::path& mesh) {
  const double a = kTrayA, b = kTrayB, h = kTrayH, t = kTrayT;
  const std::vector<std::pair<Vec3, Vec3>> boxes = {{{-a, -a, 0}, {a, a, t}},
                                                    {{-a, -a, t}, {-b, a, h}},
                                                    {{b, -a, t}, {a, a, h}},
                                                    {{-b, -a, t}, {b, -b, h}},
                                                    {{-b, b, t}, {b, a, h}}};
  const std::filesystem::path parts = dir / "tray.parts";
  std::filesystem::create_directories(parts);
  nlohmann::json j = {{"schema", "rarbot.collision_parts"},
                      {"source", mesh.filename().string()},
                      {"source_sha256", fileops::Sha256File(mesh)},
                      {"threshold", 0.05},
                      {"parts", nlohmann::json::array()}};
  std::vector<double> volumes;
  for (size_t i = 0; i < boxes.size(); ++i) {
    const std::string file = "part_00" + std::to_string(i) + ".obj";
    WriteAabbObj(parts / file, boxes[i].first, boxes[i].second);
    const Vec3 d = boxes[i].second - boxes[i].first;
    volumes.push_back(d.x() * d.y() * d.z());
    j["parts"].push_back({{"file", file}, {"volume", volumes.back()}});
  }
  std::ofstream(parts / "parts.json") << j.dump(2);
  return volumes;
}

constexpr const char* kTraySpec =
    R"("name": "tray", "class": "box", "mesh": "tray.obj", "free": false, "mass": 0.3, "params": {"grasp_z": 0.03})";

// Where a 8 mm ball dropped onto the object's centre from 12 cm comes to rest (its centre's
// height above the table), the object welded to the table.
double BallRestHeight(ObjectSpec s) {
  const WorldConfig config;
  s.mjcf_world = "<body name=\"probe\" pos=\"0 0 " + std::to_string(config.table_height + 0.12) +
                 "\"><freejoint/><geom type=\"sphere\" size=\"0.008\" mass=\"0.01\"/></body>";
  World w(s, config);
  w.Step(500);  // 1 s
  const int probe = mj_name2id(w.model(), mjOBJ_BODY, "probe");
  return w.data()->xpos[3 * probe + 2] - config.table_height;
}

// With collision_parts the mesh renders and its convex parts collide: a ball falls into the
// tray; without, MuJoCo collides the mesh as its hull and the ball rests on the hull's top.
TEST(Catalog, CollisionPartsMakeAConcaveMeshCollideAsItLooks) {
  rarbot::testing::TempDir dir;
  WriteTrayObj(dir.path() / "tray.obj");
  const std::vector<double> volumes = WriteTrayParts(dir.path(), dir.path() / "tray.obj");
  std::ofstream(dir.path() / "tray.json")
      << "{" << kTraySpec << R"(, "collision_parts": "tray.parts"})";
  std::ofstream(dir.path() / "hull.json") << "{" << kTraySpec << "}";

  ::testing::internal::CaptureStderr();
  const ObjectSpec parts = LoadUserObject(dir.path() / "tray.json");
  const std::string parts_note = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(parts_note, "");  // no concave note: the parts collide
  ::testing::internal::CaptureStderr();
  const ObjectSpec hull = LoadUserObject(dir.path() / "hull.json");
  const std::string hull_note = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(hull_note.find("note: the mesh is concave"), std::string::npos) << hull_note;
  EXPECT_NE(hull_note.find("; run `rarbot sim decompose " + (dir.path() / "hull.json").string() +
                           "` for a convex decomposition\n"),
            std::string::npos)
      << hull_note;

  // The compiled object: the visual mesh (no contacts, no mass) and the 5 parts (group 3, not
  // drawn), whose masses are the spec's mass apportioned by volume.
  World w(parts);
  const mjModel* m = w.model();
  const int object = mj_name2id(m, mjOBJ_BODY, kObjectBody);
  std::vector<int> geoms;
  for (int g = 0; g < m->ngeom; ++g)
    if (m->geom_bodyid[g] == object) geoms.push_back(g);
  ASSERT_EQ(geoms.size(), 1u + 5u);
  const int visual = mj_name2id(m, mjOBJ_GEOM, "object_user");
  ASSERT_GE(visual, 0);
  EXPECT_EQ(m->geom_contype[visual], 0);
  EXPECT_EQ(m->geom_conaffinity[visual], 0);
  EXPECT_EQ(m->geom_group[visual], 0);
  for (int g : geoms)
    if (g != visual) {
      EXPECT_EQ(m->geom_type[g], mjGEOM_MESH);
      EXPECT_EQ(m->geom_group[g], 3);  // the renderer draws groups 0-2 (mjv_defaultOption)
      EXPECT_NE(m->geom_contype[g], 0);
    }
  EXPECT_NEAR(m->body_mass[object], 0.3, 1e-9);
  double sum = 0, total = 0;
  for (double v : volumes) total += v;
  const std::regex part_mass("name=\"object_user_part(\\d)\"[^>]* mass=\"([^\"]+)\"");
  int n = 0;
  for (auto it = std::sregex_iterator(parts.mjcf_body.begin(), parts.mjcf_body.end(), part_mass);
       it != std::sregex_iterator(); ++it, ++n) {
    const double mass = std::stod((*it)[2].str());
    EXPECT_NEAR(mass, 0.3 * volumes.at(std::stoi((*it)[1].str())) / total, 1e-6);
    sum += mass;
  }
  EXPECT_EQ(n, 5) << parts.mjcf_body;
  EXPECT_NEAR(sum, 0.3, 1e-6);

  // Physics: the ball lands on the inner floor (its centre kTrayT + 8 mm up), or on the hull's
  // top (kTrayH + 8 mm).
  const double in_parts = BallRestHeight(parts), on_hull = BallRestHeight(hull);
  EXPECT_NEAR(in_parts, kTrayT + 0.008, 0.003);
  EXPECT_NEAR(on_hull, kTrayH + 0.008, 0.003);
}

// A decomposition of another version of the mesh, a missing directory or part, and
// collision_parts on an mjcf spec are refused naming the field.
TEST(Catalog, CollisionPartsErrorsNameTheField) {
  rarbot::testing::TempDir dir;
  WriteTrayObj(dir.path() / "tray.obj");
  WriteTrayParts(dir.path(), dir.path() / "tray.obj");
  const std::string spec = "{" + std::string(kTraySpec) + R"(, "collision_parts": "tray.parts"})";
  EXPECT_EQ(LoadError(dir.path(), spec), "");
  std::ofstream(dir.path() / "tray.obj", std::ios::app) << "# edited\n";
  const std::string stale = LoadError(dir.path(), spec);
  EXPECT_NE(stale.find("bad.json: field collision_parts: "), std::string::npos) << stale;
  EXPECT_NE(stale.find("made from another version of " + (dir.path() / "tray.obj").string() +
                       "; rerun `rarbot sim decompose " + (dir.path() / "bad.json").string() + "`"),
            std::string::npos)
      << stale;
  WriteTrayParts(dir.path(), dir.path() / "tray.obj");  // decomposed again: loads
  EXPECT_EQ(LoadError(dir.path(), spec), "");
  std::filesystem::remove(dir.path() / "tray.parts" / "part_003.obj");
  const std::string gone = LoadError(dir.path(), spec);
  EXPECT_NE(gone.find("field collision_parts: "), std::string::npos) << gone;
  EXPECT_NE(gone.find("parts[3]: file not found"), std::string::npos) << gone;
  const std::string no_dir =
      LoadError(dir.path(), "{" + std::string(kTraySpec) + R"(, "collision_parts": "nope.parts"})");
  EXPECT_NE(no_dir.find("field collision_parts: directory not found"), std::string::npos) << no_dir;
  std::ofstream(dir.path() / "frag.xml")
      << R"(<geom type="box" size="0.02 0.02 0.02" pos="0 0 0.02"/>)";
  const std::string mjcf = LoadError(
      dir.path(),
      R"({"name": "x", "class": "box", "mjcf": "frag.xml", "collision_parts": "tray.parts", "params": {"grasp_z": 0.02}})");
  EXPECT_NE(mjcf.find("field collision_parts: used with mesh only"), std::string::npos) << mjcf;
}

TEST(Catalog, UserMeshPoseUnitsAndUpAxis) {
  rarbot::testing::TempDir dir;
  // Centred on its bounding box: half of it would start inside the table. The message gives the
  // pos that puts it on the table, and that pos loads and rests there.
  WriteBoxObj(dir.path() / "centred.obj", 0.025, 0.03, 0.04, -0.04);
  const std::string e = LoadError(
      dir.path(),
      R"({"name": "x", "class": "box", "mesh": "centred.obj", "params": {"grasp_z": 0.04}})");
  EXPECT_NE(e.find("field pos: the mesh starts 4 cm below the table"), std::string::npos) << e;
  EXPECT_NE(e.find("\"pos\": [0, 0, 0.04]"), std::string::npos) << e;
  std::ofstream(dir.path() / "placed.json")
      << R"({"name": "x", "class": "box", "mesh": "centred.obj", "pos": [0, 0, 0.04], "params": {"grasp_z": 0.04}})";
  const ObjectSpec placed = LoadUserObject(dir.path() / "placed.json");
  EXPECT_NEAR(MaxZ(placed), 0.08, 0.001);
  World w(placed);
  w.Reset(3);
  EXPECT_NEAR(w.ObjectPose4().z, 0.0, 0.003);

  // A box exported in millimetres with y up: 5 cm along x, 6 cm tall along the mesh's y, 8 cm
  // along its z (centred).
  {
    std::ofstream f(dir.path() / "yup.obj");
    for (int k = 0; k < 8; ++k)
      f << "v " << (k & 1 ? 25 : -25) << " " << (k & 4 ? 60 : 0) << " " << (k & 2 ? -40 : 40)
        << "\n";
    f << "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
  }
  // Read as z up, it lies 4 cm into the table.
  const std::string lying = LoadError(
      dir.path(),
      R"({"name": "x", "class": "box", "mesh": "yup.obj", "units": "mm", "params": {"grasp_z": 0.03}})");
  EXPECT_NE(lying.find("field pos: the mesh starts 4 cm below the table"), std::string::npos)
      << lying;
  std::ofstream(dir.path() / "yup.json")
      << R"({"name": "x", "class": "box", "mesh": "yup.obj", "units": "mm", "up_axis": "y", "params": {"grasp_z": 0.03}})";
  const ObjectSpec yup = LoadUserObject(dir.path() / "yup.json");
  EXPECT_NEAR(MaxZ(yup), 0.06, 0.001);  // the mesh's y, in metres
  World wy(yup);
  wy.Reset(2);
  EXPECT_NEAR(wy.ObjectPose4().z, 0.0, 0.003);

  WriteBoxObj(dir.path() / "placed_box.obj", 0.02, 0.045, 0.04);
  // 9 cm along y: fine across the closing axis x; turned a quarter, 9 cm along x: refused.
  EXPECT_EQ(
      LoadError(
          dir.path(),
          R"({"name": "x", "class": "box", "mesh": "placed_box.obj", "params": {"grasp_z": 0.04}})"),
      "");
  const std::string turned = LoadError(
      dir.path(),
      R"({"name": "x", "class": "box", "mesh": "placed_box.obj", "quat": [0.7071068, 0, 0, 0.7071068], "params": {"grasp_z": 0.04}})");
  EXPECT_NE(turned.find("land on the object"), std::string::npos) << turned;
  EXPECT_NE(turned.find("9 cm wide"), std::string::npos) << turned;
  // ... and a grasp turned with it clears it again.
  EXPECT_EQ(
      LoadError(
          dir.path(),
          R"({"name": "x", "class": "box", "mesh": "placed_box.obj", "quat": [0.7071068, 0, 0, 0.7071068], "params": {"grasp_z": 0.04, "grasp_yaw": 1.5707963}})"),
      "");
}

TEST(Catalog, UserObjectsTooWideForTheGripperAreRefused) {
  rarbot::testing::TempDir dir;
  WriteBoxObj(dir.path() / "wide.obj", 0.06, 0.03, 0.04);
  const std::string e = LoadError(
      dir.path(),
      R"({"name": "x", "class": "box", "mesh": "wide.obj", "params": {"grasp_z": 0.04}})");
  EXPECT_NE(
      e.find("field mesh / params.grasp_*: the open fingers (8.5 cm apart) land on the object"),
      std::string::npos)
      << e;
  EXPECT_NE(e.find("12 cm wide"), std::string::npos) << e;
  WriteBoxObj(dir.path() / "box.obj", 0.025, 0.03, 0.04);
  const std::string miss = LoadError(
      dir.path(),
      R"({"name": "x", "class": "box", "mesh": "box.obj", "params": {"grasp_z": 0.04, "grasp_x": 0.2}})");
  EXPECT_NE(miss.find("nothing of the object is between the open fingers"), std::string::npos)
      << miss;
}

// The check must not refuse what the catalog's own expert grasps.
TEST(Catalog, EveryCatalogGraspFitsTheGripper) {
  int checked = 0;
  const Catalog catalog = Catalog::Procedural(0);
  for (const auto& o : catalog.objects()) {
    if (o.task != "grasp" && o.task != "unscrew") continue;
    EXPECT_EQ(GraspFitProblem(o, ObjectSurfacePoints(o)), "") << o.name;
    ++checked;
  }
  EXPECT_GE(checked, 20);
}

TEST(Catalog, UserPathsResolveAgainstTheSpecFile) {
  rarbot::testing::TempDir dir;
  const std::filesystem::path sub = dir.path() / "specs" / "cap";
  std::filesystem::create_directories(sub / "meshes");
  WriteTetStl(sub / "meshes" / "tet.stl");
  // An unscrew target as an MJCF fragment: a bottle welded to the table, a cap on a hinge, the
  // cap a mesh the assets file names relative to itself.
  std::ofstream(sub / "assets.xml") << R"(<mesh name="tet" file="meshes/tet.stl"/>)";
  std::ofstream(sub / "bottle.xml") << R"(
<geom name="body" type="cylinder" size="0.03 0.05" pos="0 0 0.05"/>
<body name="cap" pos="0 0 0.1">
  <joint name="cap_hinge" type="hinge" axis="0 0 1" frictionloss="0.03" damping="0.002"/>
  <geom name="cap" type="cylinder" size="0.017 0.011" pos="0 0 0.011"/>
  <geom name="mark" type="mesh" mesh="tet" contype="0" conaffinity="0" pos="0 0 0.022"/>
</body>)";
  const std::string unscrew =
      R"({"name": "my_bottle", "class": "screwbottle", "mjcf": "cap/bottle.xml", "mjcf_assets": "cap/assets.xml", "free": false, "rotational_symmetry": 0, "params": {"grasp_z": 0.104, "cap_z": 0.1}})";
  std::ofstream(dir.path() / "specs" / "bottle.json") << unscrew;
  // From another working directory: the paths are the spec's, not the process's.
  const std::filesystem::path cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir.path());
  ObjectSpec s;
  EXPECT_NO_THROW(s = LoadUserObject("specs/bottle.json"));
  std::filesystem::current_path(cwd);
  EXPECT_EQ(s.task, "unscrew");
  EXPECT_NE(s.mjcf_assets.find((sub / "meshes/tet.stl").string()), std::string::npos)
      << s.mjcf_assets;
  World w(s);
  w.Reset(1);
  // A missing asset file names the field and the file that refers to it.
  std::ofstream(sub / "assets.xml") << R"(<mesh name="tet" file="meshes/gone.stl"/>)";
  const std::string e = LoadError(dir.path() / "specs", unscrew);
  EXPECT_NE(e.find("field mjcf_assets:"), std::string::npos) << e;
  EXPECT_NE(e.find("meshes/gone.stl"), std::string::npos) << e;
  // Unscrew turns the hinge named cap_hinge: a fragment without it is refused.
  std::ofstream(sub / "assets.xml") << R"(<mesh name="tet" file="meshes/tet.stl"/>)";
  std::ofstream(sub / "bottle.xml")
      << R"(<geom name="body" type="cylinder" size="0.03 0.05" pos="0 0 0.05"/><geom name="cap" type="cylinder" size="0.017 0.011" pos="0 0 0.111"/>)";
  const std::string h = LoadError(dir.path() / "specs", unscrew);
  EXPECT_NE(h.find("hinge joint named cap_hinge"), std::string::npos) << h;
}

TEST(Catalog, ResolveObjectsMixesNamesSplitsFilesAndDirectories) {
  rarbot::testing::TempDir dir;
  const std::filesystem::path mine = dir.path() / "mine";
  std::filesystem::create_directories(mine);
  WriteBoxObj(mine / "box.obj", 0.025, 0.03, 0.04);
  std::ofstream(mine / "b.json")
      << R"({"name": "b_box", "class": "box", "mesh": "box.obj", "params": {"grasp_z": 0.04}})";
  std::ofstream(mine / "a.json")
      << R"({"name": "a_box", "class": "box", "mesh": "box.obj", "params": {"grasp_z": 0.03}})";
  const auto specs = ResolveObjects({"can_train_0", mine.string(), "split:inter"}, 0);
  ASSERT_EQ(specs.size(), 1u + 2u + 10u);
  EXPECT_EQ(specs[0].name, "can_train_0");
  EXPECT_EQ(specs[1].name, "a_box");  // a directory's specs in file-name order
  EXPECT_EQ(specs[2].name, "b_box");
  EXPECT_EQ(specs[3].split, "inter");
  EXPECT_EQ(SplitObjectList("can_train_0,,mine/a.json"),
            (std::vector<std::string>{"can_train_0", "mine/a.json"}));
  auto error = [](const std::vector<std::string>& items) -> std::string {
    try {
      ResolveObjects(items, 0);
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error({"can_trian_0"}).find("closest: can_train_0"), std::string::npos);
  EXPECT_NE(error({(mine / "a.json").string(), mine.string()}).find("two objects named 'a_box'"),
            std::string::npos);
  EXPECT_NE(error({(dir.path() / "none.json").string()}).find("no such spec file"),
            std::string::npos);
  std::filesystem::create_directories(dir.path() / "empty");
  EXPECT_NE(error({(dir.path() / "empty").string()}).find("holds no .json spec"),
            std::string::npos);
}

// The mesh path goes into the MJCF as an attribute: characters of XML in a directory name are
// escaped, and MuJoCo still finds the file.
TEST(Catalog, UserMeshPathIsEscapedInTheMjcf) {
  rarbot::testing::TempDir dir;
  const std::filesystem::path odd = dir.path() / "a&b\"c<d>'e";
  std::filesystem::create_directories(odd);
  WriteTetStl(odd / "tet.stl");
  std::ofstream(odd / "tet.json")
      << R"({"name": "tet", "class": "box", "mesh": "tet.stl", "params": {"grasp_z": 0.02}})";
  const ObjectSpec s = LoadUserObject(odd / "tet.json");
  EXPECT_NE(s.mjcf_assets.find("a&amp;b&quot;c&lt;d&gt;&apos;e/tet.stl"), std::string::npos)
      << s.mjcf_assets;
  World w(s);  // MuJoCo parses the MJCF and reads the mesh at the unescaped path
  w.Reset(1);
}

}  // namespace
}  // namespace rarbot::sim
