#include "rarbot/models/alignment_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

#include "python_fixtures.h"
#include "rarbot/geometry.h"

namespace rarbot {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

constexpr int kSize = 32;  // python/rarbot/testing/parity_fixtures.py SIZE

// Image i of a batch stored as raw u8 [B,H,W,3] + f32 [B,H,W].
RgbdImage FixtureImage(const std::string& prefix, const std::string& which, int i) {
  const auto dir = testing::ModelFixtures();
  const auto rgb = testing::ReadRaw<std::uint8_t>(dir / (prefix + "_rgb_" + which + ".u8"));
  const auto depth = testing::ReadRaw<float>(dir / (prefix + "_depth_" + which + ".f32"));
  RgbdImage img(kSize, kSize);
  const size_t n = static_cast<size_t>(kSize) * kSize;
  std::copy_n(rgb.begin() + static_cast<std::ptrdiff_t>(i * n * 3), n * 3, img.rgb.begin());
  std::copy_n(depth.begin() + static_cast<std::ptrdiff_t>(i * n), n, img.depth.begin());
  return img;
}

void ExpectParity(const std::string& prefix) {
  const auto dir = testing::ModelFixtures();
  auto model = AlignmentModel::Load(dir / prefix);
  const auto eager = testing::ReadRaw<float>(dir / (prefix + "_eager.f32"));
  const auto ts = testing::ReadRaw<float>(dir / (prefix + "_ts.f32"));
  ASSERT_EQ(eager.size(), 12u);
  std::vector<RgbdImage> live, goal;
  for (int i = 0; i < 3; ++i) {
    live.push_back(FixtureImage(prefix, "live", i));
    goal.push_back(FixtureImage(prefix, "goal", i));
    const Eigen::Vector4d d = model.Predict(live.back(), goal.back()).ToVector();
    for (int k = 0; k < 4; ++k) {
      EXPECT_NEAR(d[k], eager[4 * i + k], 1e-5) << prefix << " sample " << i << " output " << k;
      EXPECT_NEAR(d[k], ts[4 * i + k], 1e-5) << prefix << " sample " << i << " output " << k;
    }
  }
  const auto batch = model.PredictBatch(live, goal);
  ASSERT_EQ(batch.size(), 3u);
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(batch[i].ToVector()[k], eager[4 * i + k], 1e-5);
}

TEST(AlignmentModel, ParityWithPythonEagerAndTorchScript) { ExpectParity("alignment"); }

TEST(AlignmentModel, TrainedExportedModelLoadsAndAgrees) {
  // trained 2 epochs by rarbot.align.train on a synthetic buffer, exported, loaded here
  ExpectParity("trained");
  auto model = AlignmentModel::Load(testing::ModelFixtures() / "trained");
  EXPECT_EQ(model.manifest().kind, "alignment");
  EXPECT_EQ(model.manifest().backbone, "compact-cnn");
  EXPECT_FALSE(model.manifest().weights_random);
}

TEST(AlignmentModel, ReverseAveragedModelAgreesAndIsAntisymmetric) {
  // model.reverse_average (every pair run both ways) and model.camera_frame (the camera offset
  // conjugated in), both inside TorchScript
  ExpectParity("reversed");
  auto model = AlignmentModel::Load(testing::ModelFixtures() / "reversed");
  const RgbdImage live = FixtureImage("reversed", "live", 0);
  const RgbdImage goal = FixtureImage("reversed", "goal", 0);
  const Pose4 d = model.Predict(live, goal);
  ASSERT_GT(d.Translation().norm(), 1e-3);  // a displacement worth inverting
  // f(goal, live) = f(live, goal)^-1: the live pose seen from the goal's
  const Pose4 back = model.Predict(goal, live);
  const Pose4 inverse = DisplacementInEndEffector(d, Pose4{});
  EXPECT_NEAR(back.x, inverse.x, 1e-5);
  EXPECT_NEAR(back.y, inverse.y, 1e-5);
  EXPECT_NEAR(back.z, inverse.z, 1e-5);
  EXPECT_NEAR(back.theta, inverse.theta, 1e-5);
  // two identical views: exactly no displacement, whatever the weights
  EXPECT_LT(model.Predict(live, live).ToVector().cwiseAbs().maxCoeff(), 1e-6);
}

TEST(AlignmentModel, RejectsBadInput) {
  auto model =
      AlignmentModel::Load(testing::ModelFixtures() / "alignment", {.intra_op_threads = 1});
  const RgbdImage good = FixtureImage("alignment", "live", 0);
  EXPECT_NO_THROW(model.Predict(good, good));
  auto expect_error = [&](const RgbdImage& live, const std::string& what) {
    try {
      model.Predict(live, good);
      ADD_FAILURE() << "no error for " << what;
    } catch (const ModelError& e) {
      EXPECT_THAT(e.what(), HasSubstr(what));
      EXPECT_THAT(e.what(), HasSubstr("manifest.json"));
    }
  };
  expect_error(RgbdImage(64, 64), "expected 32x32");
  RgbdImage short_rgb = good;
  short_rgb.rgb.resize(10);
  expect_error(short_rgb, "rgb has 10 bytes");
  RgbdImage short_depth = good;
  short_depth.depth.pop_back();
  expect_error(short_depth, "expected H*W");
  RgbdImage nan = good;
  nan.depth[5] = std::numeric_limits<float>::quiet_NaN();
  expect_error(nan, "depth[5] is not finite");
  RgbdImage inf = good;
  inf.depth[7] = std::numeric_limits<float>::infinity();
  expect_error(inf, "depth[7] is not finite");
  EXPECT_THROW(model.PredictBatch({good}, {}), ModelError);
}

TEST(AlignmentModel, RejectsArtefactThatDoesNotMatchManifest) {
  testing::TempDir tmp;
  const auto src = testing::ModelFixtures() / "alignment";
  fs::copy(src / "manifest.json", tmp.path() / "manifest.json");
  fs::copy(src / "model.ts", tmp.path() / "model.ts");
  EXPECT_NO_THROW(AlignmentModel::Load(tmp.path()));
  { std::ofstream(tmp.path() / "model.ts", std::ios::app) << "x"; }
  try {
    AlignmentModel::Load(tmp.path());
    ADD_FAILURE();
  } catch (const ModelError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'sha256'"));
  }
  // without the hash check the damaged file still fails, as TorchScript or not at all
  fs::copy(testing::ModelFixtures() / "encoder" / "model.ts", tmp.path() / "model.ts",
           fs::copy_options::overwrite_existing);
  auto m = AlignmentModel::Load(tmp.path(), {.verify_sha256 = false});
  EXPECT_THROW(
      m.Predict(FixtureImage("alignment", "live", 0), FixtureImage("alignment", "goal", 0)),
      ModelError);
}

TEST(AlignmentModel, RejectsEncoderManifest) {
  try {
    AlignmentModel::Load(testing::ModelFixtures() / "encoder");
    ADD_FAILURE();
  } catch (const ModelError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'kind': expected \"alignment\""));
  }
}

}  // namespace
}  // namespace rarbot
