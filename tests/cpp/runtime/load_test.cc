// The runtime on the real components: TorchScript models loaded by LibTorch (written by the
// venv's python, tests/cpp/runtime/make_test_models.py) and a real HDF5 memory buffer.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <optional>

#include "rarbot/buffer.h"
#include "rarbot/runtime/adapters.h"
#include "rarbot/runtime/runtime.h"
#include "test_robot.h"
#include "test_support.h"

namespace rarbot::runtime {
namespace {

constexpr int kObjects = 3;

class RuntimeLoad : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new rarbot::testing::TempDir();
    const std::string cmd =
        rarbot::testing::PythonExecutable() + " " +
        (rarbot::testing::SourceDir() / "tests/cpp/runtime/make_test_models.py").string() + " " +
        dir_->path().string() + " " + std::to_string(testing::kSize) + " " +
        std::to_string(kObjects) + " 2>/dev/null";
    ASSERT_EQ(rarbot::testing::RunCommand(cmd), 0) << cmd;
    // A real buffer: the test memory's demos, 2 observations each, features from the encoder.
    const Memory src = testing::MakeMemory(kObjects, 6);
    MemoryBuffer buffer = MemoryBuffer::Create(dir_->path() / "buffer");
    auto encoder = LoadEncoder(dir_->path() / "encoder");
    FeatureSet fs;
    for (const Demo& d : src.demos) {
      Demonstration demo;
      demo.object_id = d.object_id;
      demo.object_class = "thing";
      demo.task = "grasp";
      demo.split = "train";
      demo.bottleneck_pose = d.bottleneck_pose;
      demo.bottleneck = d.bottleneck;
      // the collection's rotational_symmetry attribute: 2, 0, then absent (read as 1); the
      // first demo also records the catalog seed 7 (a user object's or an old one's: none)
      // and that it started holding something 6 cm wide
      const int k = static_cast<int>(&d - src.demos.data());
      if (k < 2)
        demo.attributes_json = "{\"rotational_symmetry\": " + std::to_string(2 - 2 * k) +
                               (k == 0 ? ", \"catalog_seed\": 7, \"start_holding\": true, "
                                         "\"start_gripper_width_m\": 0.06}"
                                       : "}");
      std::vector<float> obs_features;
      for (int i = 0; i < 2; ++i) {
        const Pose4 p{d.bottleneck_pose.x + 0.05 * (i + 1), d.bottleneck_pose.y,
                      d.bottleneck_pose.z + 0.05, 0.1 * i};
        const RgbdImage view = testing::EncodeView(p, testing::DecodeObject(d.bottleneck));
        demo.obs_rgb.insert(demo.obs_rgb.end(), view.rgb.begin(), view.rgb.end());
        demo.obs_depth.insert(demo.obs_depth.end(), view.depth.begin(), view.depth.end());
        demo.obs_pose.push_back(p);
        demo.obs_label.push_back(DisplacementInEndEffector(p, d.bottleneck_pose));
        std::vector<float> f(size_t(encoder->Dim()));
        encoder->Encode(view, f);
        obs_features.insert(obs_features.end(), f.begin(), f.end());
      }
      demo.traj_twist = d.trajectory.twist;
      demo.traj_gripper = d.trajectory.gripper;
      demo.dt = d.trajectory.dt;
      const std::string name = buffer.Append(demo);
      std::vector<float> fb(size_t(encoder->Dim()));
      encoder->Encode(d.bottleneck, fb);
      fs.Add(name, obs_features, fb);
    }
    buffer.WriteFeatures(encoder->EncoderName(), encoder->WeightsHash(), fs);
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static RuntimePaths Paths() {
    return {dir_->path() / "buffer", dir_->path() / "align", dir_->path() / "encoder"};
  }
  static rarbot::testing::TempDir* dir_;
};
rarbot::testing::TempDir* RuntimeLoad::dir_ = nullptr;

TEST_F(RuntimeLoad, TorchScriptModelsMatchTheAnalyticOnes) {
  auto aligner = LoadAlignmentPredictor(Paths().alignment_model);
  testing::AnalyticAligner reference;
  const RgbdImage live = testing::EncodeView({0.3, 0.1, 0.3, 0.5}, 1);
  const RgbdImage goal = testing::EncodeView({0.35, -0.02, 0.2, -0.4}, 1);
  const Pose4 got = aligner->Predict(live, goal), want = reference.Predict(live, goal);
  EXPECT_NEAR(got.x, want.x, 1e-5);
  EXPECT_NEAR(got.y, want.y, 1e-5);
  EXPECT_NEAR(got.z, want.z, 1e-5);
  EXPECT_NEAR(got.theta, want.theta, 1e-5);
}

TEST_F(RuntimeLoad, EndToEndOnTheKinematicRobot) {
  auto rt = Runtime::Load(Paths(), {});
  EXPECT_EQ(rt->memory().demos.size(), 3u);
  EXPECT_EQ(rt->memory().index->Size(), 6);
  for (int object = 0; object < kObjects; ++object) {
    testing::KinematicRobot robot;
    robot.object = object;
    const EpisodeRecord r = rt->RunEpisode(robot, object);
    ASSERT_EQ(r.outcome, Outcome::kSuccess) << r.detail;
    EXPECT_EQ(r.demo_object, "object_" + std::to_string(object));
    EXPECT_EQ(r.replay_steps, 6);
    EXPECT_LT((robot.pose.Translation() -
               rt->memory().demos[size_t(r.demo)].bottleneck_pose.Translation())
                  .norm(),
              0.05);
  }
}

// A TorchScript aligner exported with "goal_conditioned": false (make_test_models.py's
// align_nogoal: d^E to a fixed pose) is given no goal, and loads without an encoder (BC-GUAPO).
TEST_F(RuntimeLoad, ANonGoalConditionedAlignerNeedsNoGoalAndNoEncoder) {
  EXPECT_TRUE(LoadAlignmentPredictor(Paths().alignment_model)->GoalConditioned());
  auto aligner = LoadAlignmentPredictor(dir_->path() / "align_nogoal");
  EXPECT_FALSE(aligner->GoalConditioned());
  const Pose4 target{0.41, -0.05, 0.2, -0.3};  // make_test_models.py NOGOAL_TARGET
  const RgbdImage live = testing::EncodeView({0.3, 0.1, 0.3, 0.5}, 1);
  const Pose4 got = aligner->Predict(live, RgbdImage{});
  const Pose4 want = DisplacementInEndEffector({0.3, 0.1, 0.3, 0.5}, target);
  EXPECT_NEAR(got.x, want.x, 1e-5);
  EXPECT_NEAR(got.theta, want.theta, 1e-5);
  RuntimeConfig config;
  config.replay = false;
  auto rt = Runtime::Load({Paths().buffer, dir_->path() / "align_nogoal", {}}, config);
  EXPECT_FALSE(rt->has_encoder());
  EXPECT_TRUE(rt->memory().demos.empty());
  testing::KinematicRobot robot;
  const EpisodeRecord r = rt->RunEpisode(robot);
  ASSERT_EQ(r.outcome, Outcome::kSuccess) << r.detail;
  EXPECT_LT((robot.pose.Translation() - target.Translation()).norm(), 5e-3);
  try {
    Runtime::Load({Paths().buffer, Paths().alignment_model, {}}, config);
    FAIL() << "a goal-conditioned aligner without an encoder";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find((Paths().alignment_model / "manifest.json").string() +
                        ": field 'goal_conditioned'"),
              std::string::npos)
        << what;
  }
}

TEST_F(RuntimeLoad, EachDemoCarriesItsRotationalSymmetry) {
  const auto encoder = LoadEncoder(Paths().encoder_model);
  const Memory m = LoadMemory(Paths().buffer, encoder->EncoderName(), encoder->WeightsHash());
  ASSERT_EQ(m.demos.size(), 3u);
  EXPECT_EQ(m.demos[0].rotational_symmetry, 2);
  EXPECT_EQ(m.demos[1].rotational_symmetry, 0);  // the refinement then translates only
  EXPECT_EQ(m.demos[2].rotational_symmetry, 1);
}

// The gripper at the bottleneck: as recorded, else inferred from the trajectory's first command
// (a demonstration that starts closed starts holding something); a bad value is refused.
TEST_F(RuntimeLoad, EachDemoCarriesItsStartState) {
  const auto encoder = LoadEncoder(Paths().encoder_model);
  const Memory m = LoadMemory(Paths().buffer, encoder->EncoderName(), encoder->WeightsHash());
  ASSERT_EQ(m.demos.size(), 3u);
  EXPECT_TRUE(m.demos[0].start_holding);
  EXPECT_TRUE(m.demos[0].start_state_recorded);
  EXPECT_DOUBLE_EQ(m.demos[0].start_width_m, 0.06);
  EXPECT_FALSE(m.demos[1].start_holding);  // its trajectory starts open
  EXPECT_FALSE(m.demos[1].start_state_recorded);
  EXPECT_TRUE(std::isnan(m.demos[1].start_width_m));

  // demo_00001 again, starting closed (and then with a bad attribute), its features moved over.
  for (const std::string& attrs :
       {std::string("{}"), std::string("{\"start_holding\": \"yes\"}")}) {
    rarbot::testing::TempDir copy;
    std::filesystem::copy(Paths().buffer, copy.path() / "buffer",
                          std::filesystem::copy_options::recursive);
    MemoryBuffer buffer = MemoryBuffer::Open(copy.path() / "buffer");
    Demonstration closed = buffer.Load("demo_00001");
    std::fill(closed.traj_gripper.begin(), closed.traj_gripper.end(), 1.0);
    closed.attributes_json = attrs;
    const std::string name = buffer.Append(closed);
    FeatureSet fs = buffer.ReadFeatures(encoder->EncoderName(), encoder->WeightsHash());
    for (auto& n : fs.demo_names)
      if (n == "demo_00001") n = name;
    buffer.WriteFeatures(encoder->EncoderName(), encoder->WeightsHash(), fs);
    IndexConfig allow;
    allow.allow_demos_without_features = true;
    if (attrs == "{}") {
      const Memory c =
          LoadMemory(copy.path() / "buffer", encoder->EncoderName(), encoder->WeightsHash(), allow);
      const auto d = std::find_if(c.demos.begin(), c.demos.end(),
                                  [&](const Demo& x) { return x.name == name; });
      ASSERT_NE(d, c.demos.end());
      EXPECT_TRUE(d->start_holding);
      EXPECT_FALSE(d->start_state_recorded);
    } else {
      try {
        LoadMemory(copy.path() / "buffer", encoder->EncoderName(), encoder->WeightsHash(), allow);
        FAIL() << "start_holding \"yes\" loaded";
      } catch (const std::invalid_argument& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find(name + ": attribute start_holding is \"yes\" (expected true or false)"),
                  std::string::npos)
            << what;
      }
    }
  }
}

// A demo appended after the features were extracted has none: retrieval could never pick it, so
// loading refuses and names it, unless asked to leave it out (then Memory names it).
TEST_F(RuntimeLoad, DemosWithoutFeaturesAreRefusedUnlessAllowed) {
  rarbot::testing::TempDir copy;
  std::filesystem::copy(Paths().buffer, copy.path() / "buffer",
                        std::filesystem::copy_options::recursive);
  MemoryBuffer buffer = MemoryBuffer::Open(copy.path() / "buffer");
  const std::string extra = buffer.Append(buffer.Load("demo_00001"));
  const auto encoder = LoadEncoder(Paths().encoder_model);
  try {
    LoadMemory(copy.path() / "buffer", encoder->EncoderName(), encoder->WeightsHash());
    FAIL() << "a buffer with a demo without features loaded";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("lack 1 of the 4 demonstrations"), std::string::npos) << what;
    EXPECT_NE(what.find("(" + extra + ")"), std::string::npos) << what;
    EXPECT_NE(what.find("--allow-demos-without-features"), std::string::npos) << what;
  }
  IndexConfig allow;
  allow.allow_demos_without_features = true;
  const Memory m =
      LoadMemory(copy.path() / "buffer", encoder->EncoderName(), encoder->WeightsHash(), allow);
  EXPECT_EQ(m.demos.size(), 3u);
  EXPECT_EQ(m.index->Size(), 6);
  EXPECT_EQ(m.demos_without_features, std::vector<std::string>{extra});
  // The fixture's buffer, every demo with features, names none.
  EXPECT_TRUE(LoadMemory(Paths().buffer, encoder->EncoderName(), encoder->WeightsHash())
                  .demos_without_features.empty());
}

// demos_per_object keeps the first N demos of each object (buffer order): a second demo of an
// object, here one with features and one without, is not in the memory at N = 1.
TEST_F(RuntimeLoad, DemosPerObjectKeepsTheFirstOfEachObject) {
  rarbot::testing::TempDir copy;
  std::filesystem::copy(Paths().buffer, copy.path() / "buffer",
                        std::filesystem::copy_options::recursive);
  MemoryBuffer buffer = MemoryBuffer::Open(copy.path() / "buffer");
  const std::string extra = buffer.Append(buffer.Load("demo_00001"));  // no features
  const auto encoder = LoadEncoder(Paths().encoder_model);
  const Memory one =
      LoadMemory(copy.path() / "buffer", encoder->EncoderName(), encoder->WeightsHash(), {}, 1);
  EXPECT_EQ(one.demos.size(), 3u);
  EXPECT_TRUE(one.demos_without_features.empty());
  // Move demo_00001's features to the copy: at N = 1 the first of the object wins.
  FeatureSet fs = buffer.ReadFeatures(encoder->EncoderName(), encoder->WeightsHash());
  FeatureSet moved;
  for (std::size_t k = 0; k < fs.num_demos(); ++k) {
    std::vector<float> obs;
    const std::size_t d = static_cast<std::size_t>(fs.dim);
    for (std::size_t r = 0; r < fs.rows(); ++r)
      if (fs.row_demo[r] == static_cast<std::int32_t>(k))
        obs.insert(obs.end(), fs.obs.begin() + static_cast<long>(r * d),
                   fs.obs.begin() + static_cast<long>((r + 1) * d));
    const std::vector<float> b(fs.bottleneck.begin() + static_cast<long>(k * d),
                               fs.bottleneck.begin() + static_cast<long>((k + 1) * d));
    moved.Add(fs.demo_names[k] == "demo_00001" ? extra : fs.demo_names[k], obs, b);
  }
  buffer.WriteFeatures(encoder->EncoderName(), encoder->WeightsHash(), moved);
  const Memory all =
      LoadMemory(copy.path() / "buffer", encoder->EncoderName(), encoder->WeightsHash(), {}, 0);
  EXPECT_EQ(all.demos.size(), 4u);
  const Memory first =
      LoadMemory(copy.path() / "buffer", encoder->EncoderName(), encoder->WeightsHash(), {}, 1);
  ASSERT_EQ(first.demos.size(), 3u);
  for (const Demo& d : first.demos) EXPECT_NE(d.name, extra);
  EXPECT_EQ(first.index->Size(), one.index->Size());
}

// Deployment on the catalog of another seed is refused, naming the demo and both seeds; demos
// that recorded no seed are not checked.
TEST_F(RuntimeLoad, CatalogSeedOfTheDemosIsCheckedAgainstTheDeployment) {
  const auto encoder = LoadEncoder(Paths().encoder_model);
  const Memory m = LoadMemory(Paths().buffer, encoder->EncoderName(), encoder->WeightsHash());
  ASSERT_EQ(m.demos.size(), 3u);
  EXPECT_EQ(m.demos[0].catalog_seed, std::optional<std::uint64_t>(7));
  EXPECT_FALSE(m.demos[1].catalog_seed.has_value());
  EXPECT_NO_THROW(CheckCatalogSeed(m, 7));
  try {
    CheckCatalogSeed(m, 0);
    FAIL() << "a buffer of catalog seed 7 passed --catalog-seed 0";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "demo_00000 (object_0): collected on catalog seed 7, deployed with "
                  "--catalog-seed 0"),
              std::string::npos)
        << e.what();
  }
}

TEST_F(RuntimeLoad, MissingFeaturesForTheEncoderAreAnError) {
  try {
    LoadMemory(Paths().buffer, "clip", "ffffffffffff");
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("clip"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace rarbot::runtime
