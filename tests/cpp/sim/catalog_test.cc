// The procedural catalog: 45 objects in the paper's splits, deterministic MJCF, every object
// compiles in the World and rests stably on the table; lookup and user-object errors.
#include "rarbot/sim/catalog.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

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

TEST(Catalog, LoadsUserObjects) {
  rarbot::testing::TempDir dir;
  {
    // A binary STL cube (MuJoCo 2.2.2 reads binary STL only), 5 cm, base on z = 0.
    std::ofstream f(dir.path() / "cube.stl", std::ios::binary);
    const float v[8][3] = {
        {0, 0, 0},     {0.05f, 0, 0},     {0.05f, 0.05f, 0},     {0, 0.05f, 0},
        {0, 0, 0.05f}, {0.05f, 0, 0.05f}, {0.05f, 0.05f, 0.05f}, {0, 0.05f, 0.05f}};
    const int t[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                          {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
    const char header[80] = {};
    f.write(header, 80);
    const std::uint32_t n = 12;
    f.write(reinterpret_cast<const char*>(&n), 4);
    for (auto& tri : t) {
      const float normal[3] = {0, 0, 0};
      f.write(reinterpret_cast<const char*>(normal), 12);
      for (int k : tri) {
        const float p[3] = {v[k][0] - 0.025f, v[k][1] - 0.025f, v[k][2]};
        f.write(reinterpret_cast<const char*>(p), 12);
      }
      const std::uint16_t attr = 0;
      f.write(reinterpret_cast<const char*>(&attr), 2);
    }
  }
  {
    std::ofstream f(dir.path() / "cube.json");
    f << R"({"name": "my_cube", "class": "box", "task": "grasp", "split": "train",
             "bottleneck": [0, 0, 0.23, 0], "mesh": "cube.stl", "rgba": [0.9, 0.2, 0.2, 1]})";
  }
  const ObjectSpec s = LoadUserObject(dir.path() / "cube.json");
  EXPECT_EQ(s.name, "my_cube");
  EXPECT_EQ(s.rotational_symmetry, 1);       // the default: no symmetry assumed
  EXPECT_FALSE(s.catalog_seed.has_value());  // not from the procedural catalog
  EXPECT_EQ(Catalog::Procedural(5).Get("can_train_0").catalog_seed,
            std::optional<std::uint64_t>(5));
  EXPECT_DOUBLE_EQ(s.params.at("lift_height"), 0.10);
  World w(s);
  w.Reset(1);
  EXPECT_NEAR(w.ObjectPose4().z, 0.0, 0.003);

  // An MJCF fragment with plain names gets the "object_" prefix.
  {
    std::ofstream f(dir.path() / "frag.xml");
    f << R"(<geom name="body" type="cylinder" size="0.03 0.05" pos="0 0 0.05"/>)";
    std::ofstream g(dir.path() / "frag.json");
    g << R"({"name": "my_can", "class": "can", "task": "grasp", "bottleneck": [0, 0, 0.26, 0], "mjcf": "frag.xml", "rotational_symmetry": 0})";
  }
  const ObjectSpec f = LoadUserObject(dir.path() / "frag.json");
  EXPECT_EQ(f.rotational_symmetry, 0);
  EXPECT_NE(f.mjcf_body.find("name=\"object_body\""), std::string::npos) << f.mjcf_body;
  World w2(f);
  w2.Reset(2);

  auto expect_error = [&](const std::string& json, const std::string& needle) {
    std::ofstream(dir.path() / "bad.json") << json;
    try {
      LoadUserObject(dir.path() / "bad.json");
      ADD_FAILURE() << "expected an error for " << json;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos) << e.what();
    }
  };
  expect_error(R"({"name": "x", "class": "box", "task": "grasp", "mesh": "cube.stl"})",
               "bottleneck");
  expect_error(
      R"({"name": "x", "class": "box", "task": "juggle", "bottleneck": [0,0,0.2,0], "mesh": "cube.stl"})",
      "juggle");
  expect_error(
      R"({"name": "x", "class": "box", "task": "grasp", "bottleneck": [0,0,0.2], "mesh": "cube.stl"})",
      "bottleneck");
  expect_error(
      R"({"name": "x", "class": "box", "task": "grasp", "bottleneck": [0,0,0.2,0], "mesh": "nope.obj"})",
      "nope.obj");
  expect_error(R"({"name": "x", "class": "box", "task": "grasp", "bottleneck": [0,0,0.2,0]})",
               "mesh");
  expect_error(
      R"({"name": "x", "class": "box", "task": "pour", "bottleneck": [0,0,0.2,0], "mesh": "cube.stl"})",
      "rim_z");
  expect_error(
      R"({"name": "x", "class": "box", "task": "grasp", "bottleneck": [0,0,0.2,0], "mesh": "cube.stl", "rotational_symmetry": "round"})",
      "rotational_symmetry");
  expect_error(
      R"({"name": "x", "class": "box", "task": "grasp", "bottleneck": [0,0,0.2,0], "mesh": "cube.stl", "rotational_symmetry": -1})",
      "rotational_symmetry");
  expect_error("{not json", "invalid JSON");
  // Type errors of the optional fields name the field (not a bare nlohmann type_error), and
  // values out of range are refused, not truncated or clamped.
  const std::string cube =
      R"("name": "x", "class": "box", "task": "grasp", "bottleneck": [0,0,0.2,0], "mesh": "cube.stl")";
  for (const auto& [extra, needle] : std::vector<std::pair<std::string, std::string>>{
           {R"("scale": "big")", "field \"scale\" must be a finite number > 0, got \"big\""},
           {R"("scale": 0)", "field \"scale\""},
           {R"("mass": "heavy")", "field \"mass\" must be a finite number > 0"},
           {R"("mass": -1)", "field \"mass\""},
           {R"("free": "yes")", "field \"free\" must be true or false, got \"yes\""},
           {R"("rgba": ["red", 0, 0, 1])", "field \"rgba\" must be [r, g, b, a]"},
           {R"("rgba": [2, 0, 0, 1])", "field \"rgba\""},
           {R"("rgba": [1, 0, 0])", "field \"rgba\""},
           // 2^32 + 2 read into an int is 2: it must not pass as a 2-fold symmetry
           {R"("rotational_symmetry": 4294967298)", "rotational_symmetry"},
           {R"("rotational_symmetry": 25)", "rotational_symmetry"},
           {R"("rotational_symmetry": 2.5)", "rotational_symmetry"},
       })
    expect_error("{" + cube + ", " + extra + "}", needle);
  std::ofstream(dir.path() / "ok.json") << "{" + cube + R"(, "free": false, "mass": 0.3})";
  EXPECT_FALSE(LoadUserObject(dir.path() / "ok.json").free_joint);
}

// The mesh path goes into the MJCF as an attribute: characters of XML in a directory name are
// escaped, and MuJoCo still finds the file.
TEST(Catalog, UserMeshPathIsEscapedInTheMjcf) {
  rarbot::testing::TempDir dir;
  const std::filesystem::path odd = dir.path() / "a&b\"c<d>'e";
  std::filesystem::create_directories(odd);
  {
    // One binary STL tetrahedron, 4 cm, base on z = 0.
    std::ofstream f(odd / "tet.stl", std::ios::binary);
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
    std::ofstream(odd / "tet.json")
        << R"({"name": "tet", "class": "box", "task": "grasp", "bottleneck": [0, 0, 0.22, 0], "mesh": "tet.stl"})";
  }
  const ObjectSpec s = LoadUserObject(odd / "tet.json");
  EXPECT_NE(s.mjcf_assets.find("a&amp;b&quot;c&lt;d&gt;&apos;e/tet.stl"), std::string::npos)
      << s.mjcf_assets;
  World w(s);  // MuJoCo parses the MJCF and reads the mesh at the unescaped path
  w.Reset(1);
}

}  // namespace
}  // namespace rarbot::sim
