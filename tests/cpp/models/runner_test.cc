// The models' compiled backend (runner.cc): a manifest naming an AOTInductor package runs it
// for batch-1 forwards, with the TorchScript's outputs; a bad backend is refused naming the
// manifest and the field.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "python_fixtures.h"
#include "rarbot/models/encoder_model.h"

namespace rarbot {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// Compiling even the tiny encoder's package takes 30-45 s on two shared cores (g++ over the
// generated kernels): the one test in `make test` that costs that much, because a backend the
// runtime offers must be loaded for real somewhere. Left out of the sanitizer run (Makefile).

RgbdImage Input(const fs::path& dir) {
  RgbdImage img(32, 32);
  img.rgb = testing::ReadRaw<std::uint8_t>(dir / "encoder_rgb.u8");
  img.depth = testing::ReadRaw<float>(dir / "encoder_depth.f32");
  return img;
}

TEST(AotiBackend, EncoderRunsThePackageWithTheTorchScriptsOutputs) {
  const fs::path dir = testing::PythonFixtures("rarbot.testing.aoti_fixtures", "aoti");
  const auto aoti = EncoderModel::Load(dir / "encoder");
  const auto ts = EncoderModel::Load(dir / "encoder", {.use_backend = false});
  EXPECT_STREQ(aoti.BackendName(), "aoti");
  EXPECT_STREQ(ts.BackendName(), "torchscript");
  const auto python_ts = testing::ReadRaw<float>(dir / "encoder_ts.f32");
  const auto a = aoti.Encode(Input(dir));
  const auto t = ts.Encode(Input(dir));
  ASSERT_EQ(a.size(), 16u);
  ASSERT_EQ(python_ts.size(), 16u);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(a[i], t[i], 1e-5) << i;  // the export's tolerance (AOTI_PARITY_TOL 1e-4)
    EXPECT_NEAR(t[i], python_ts[i], 1e-6) << i;
  }
  // the reused input tensors hold the new image, not the first one
  RgbdImage other = Input(dir);
  for (auto& v : other.depth) v += 0.1f;
  EXPECT_NE(aoti.Encode(other), a);
  EXPECT_EQ(aoti.Encode(Input(dir)), a);
}

class BadBackend : public ::testing::Test {
 protected:
  // The parity fixture's TorchScript encoder, its manifest naming `backend`.
  fs::path Write(const nlohmann::json& backend) {
    const fs::path src = testing::ModelFixtures() / "encoder";
    fs::copy(src / "model.ts", tmp_.path() / "model.ts", fs::copy_options::overwrite_existing);
    nlohmann::json man = nlohmann::json::parse(std::ifstream(src / "manifest.json"));
    man["backend"] = backend;
    std::ofstream(tmp_.path() / "manifest.json") << man.dump();
    return tmp_.path();
  }
  std::string ErrorOf(const fs::path& dir, ModelOptions options = {}) {
    try {
      EncoderModel::Load(dir, options);
    } catch (const ModelError& e) {
      return e.what();
    }
    return "";
  }
  testing::TempDir tmp_;
};

TEST_F(BadBackend, UnknownFormatIsRefusedNamingTheManifestAndField) {
  const fs::path dir =
      Write({{"format", "onnx"}, {"artifact", "model.onnx"}, {"sha256", std::string(64, 'a')}});
  const std::string err = ErrorOf(dir);
  EXPECT_THAT(err, HasSubstr((dir / "manifest.json").string()));
  EXPECT_THAT(err, HasSubstr("'backend.format'"));
  EXPECT_THAT(err, HasSubstr("got \"onnx\""));
  // refused even when the backend would not be used: the manifest itself is wrong
  EXPECT_THAT(ErrorOf(dir, {.use_backend = false}), HasSubstr("'backend.format'"));
}

TEST_F(BadBackend, MissingOrDamagedPackageIsRefused) {
  const fs::path dir =
      Write({{"format", "aoti"}, {"artifact", "model.pt2"}, {"sha256", std::string(64, 'a')}});
  EXPECT_THAT(ErrorOf(dir), HasSubstr("'backend.artifact'"));  // no model.pt2
  std::ofstream(dir / "model.pt2") << "not a zip";
  EXPECT_THAT(ErrorOf(dir), HasSubstr("'backend.sha256'"));
  EXPECT_THAT(ErrorOf(dir, {.verify_sha256 = false}),
              HasSubstr("cannot load as an AOTInductor package"));
  // TorchScript only: the package is neither checked nor loaded
  EXPECT_STREQ(EncoderModel::Load(dir, {.use_backend = false}).BackendName(), "torchscript");
}

}  // namespace
}  // namespace rarbot
