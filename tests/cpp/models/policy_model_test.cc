// PolicyModel: the BC export of rarbot train-bc (rarbot.baselines.bc.export_bc), loaded by
// LibTorch, gives Python's outputs for the same observation; other kinds are refused.
#include "rarbot/models/policy_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "test_support.h"

namespace rarbot {
namespace {

namespace fs = std::filesystem;

// The observation both languages feed: rgb (y * 7 + x * 3 + c) % 256, depth 0.3 + 0.01 x.
RgbdImage Observation() {
  RgbdImage img(16, 16);
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) {
      for (int c = 0; c < 3; ++c)
        img.rgb[static_cast<size_t>((y * 16 + x) * 3 + c)] =
            static_cast<std::uint8_t>((y * 7 + x * 3 + c) % 256);
      img.depth[static_cast<size_t>(y * 16 + x)] = 0.3f + 0.01f * static_cast<float>(x);
    }
  return img;
}

class PolicyModelTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    const std::string script = R"PY(
import json, sys, numpy as np, torch
from rarbot.baselines.bc import BCConfig, BCPolicyNet, export_bc
torch.manual_seed(0)
cfg = BCConfig(image_size=16, input_size=8, channels=[8], hidden=8)
stats = {"depth_mean": np.float32(0.4), "depth_std": np.float32(0.1),
         "twist_mean": np.array([0.01, 0, 0.02, 0, 0, 0.1], np.float32),
         "twist_std": np.array([0.1] * 6, np.float32)}
net = BCPolicyNet(cfg, stats).eval()
export_bc(net, cfg, {"dt": 0.05}, sys.argv[1])
y, x, c = np.meshgrid(np.arange(16), np.arange(16), np.arange(3), indexing="ij")
rgb = torch.from_numpy(((y * 7 + x * 3 + c) % 256).astype(np.uint8))[None]
depth = torch.from_numpy((np.float32(0.3) + np.float32(0.01) * np.arange(16, dtype=np.float32))[None].repeat(16, 0))[None]
with torch.no_grad():
    t, g = net(rgb, depth)
json.dump({"twist": t[0].tolist(), "gripper": float(g[0, 0])}, open(sys.argv[1] + "/expected.json", "w"))
)PY";
    const fs::path py = dir_->path() / "make.py";
    std::ofstream(py) << script;
    const std::string cmd = "PYTHONPATH='" + (testing::SourceDir() / "python").string() + "' '" +
                            testing::PythonExecutable() + "' '" + py.string() + "' '" +
                            (dir_->path() / "bc").string() + "' >'" +
                            (dir_->path() / "make.log").string() + "' 2>&1";
    ASSERT_EQ(testing::RunCommand(cmd), 0) << cmd;
  }
  static void TearDownTestSuite() { delete dir_; }
  static fs::path Dir() { return dir_->path() / "bc"; }
  static testing::TempDir* dir_;
};
testing::TempDir* PolicyModelTest::dir_ = nullptr;

TEST_F(PolicyModelTest, ActsLikeThePythonModule) {
  const PolicyModel model = PolicyModel::Load(Dir());
  EXPECT_EQ(model.manifest().kind, "policy");
  ASSERT_TRUE(model.manifest().policy);
  EXPECT_EQ(model.manifest().policy->method, "bc");
  EXPECT_DOUBLE_EQ(model.manifest().policy->dt, 0.05);
  const PolicyModel::Action a = model.Act(Observation());
  std::ifstream in(Dir() / "expected.json");
  const auto want = nlohmann::json::parse(in);
  const Vec6 got = a.twist.ToVector();
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(got[i], want["twist"][i].get<double>(), 1e-5) << i;
  EXPECT_NEAR(a.gripper, want["gripper"].get<double>(), 1e-5);
  EXPECT_THROW(model.Act(RgbdImage(8, 8)), ModelError);  // another image size
}

TEST_F(PolicyModelTest, OtherKindsAndMissingFieldsAreRefusedNamingTheField) {
  std::ifstream in(Dir() / "manifest.json");
  const auto manifest = nlohmann::json::parse(in);
  auto write = [&](const std::string& sub, const nlohmann::json& j) {
    const fs::path d = dir_->path() / sub;
    fs::create_directories(d);
    fs::copy_file(Dir() / "model.ts", d / "model.ts", fs::copy_options::overwrite_existing);
    std::ofstream(d / "manifest.json") << j.dump();
    return d;
  };
  auto message = [](const fs::path& d) {
    try {
      PolicyModel::Load(d);
    } catch (const ModelError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  nlohmann::json aligner = manifest;
  aligner["kind"] = "alignment";  // an aligner given where a policy is expected
  EXPECT_NE(message(write("aligner", aligner)).find("'kind': expected \"policy\""),
            std::string::npos)
      << message(write("aligner", aligner));
  nlohmann::json no_dt = manifest;
  no_dt["policy"].erase("dt");
  EXPECT_NE(message(write("no_dt", no_dt)).find("policy.dt"), std::string::npos)
      << message(write("no_dt", no_dt));
  nlohmann::json one_output = manifest;
  one_output["outputs"].erase(1);
  EXPECT_NE(message(write("one_output", one_output)).find("'outputs'"), std::string::npos)
      << message(write("one_output", one_output));
}

}  // namespace
}  // namespace rarbot
