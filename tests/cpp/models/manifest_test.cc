#include "rarbot/models/manifest.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "test_support.h"

namespace rarbot {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

json ValidManifest() {
  return json{
      {"format", "rarbot.model"},
      {"kind", "alignment"},
      {"name", "m"},
      {"artifact", "model.ts"},
      {"sha256", std::string(64, 'a')},
      {"config_hash", "abc"},
      {"image_size", {128, 128}},
      {"inputs", {{{"name", "rgb_live"}, {"dtype", "uint8"}, {"shape", {"B", 128, 128, 3}}}}},
      {"outputs", {{{"name", "d"}, {"dtype", "float32"}, {"shape", {-1, 4}}}}},
      {"backbone", "compact-cnn"},
      {"weights_random", true}};
}

std::string ErrorOf(const json& j) {
  try {
    ModelManifest::Parse(j.dump(), "/x/manifest.json");
  } catch (const ModelError& e) {
    return e.what();
  }
  return "";
}

TEST(ModelManifest, ParsesValid) {
  auto m = ModelManifest::Parse(ValidManifest().dump(), "/x/manifest.json");
  EXPECT_EQ(m.kind, "alignment");
  EXPECT_EQ(m.image_height, 128);
  EXPECT_EQ(m.inputs.at(0).shape, (std::vector<std::int64_t>{-1, 128, 128, 3}));
  EXPECT_EQ(m.outputs.at(0).shape, (std::vector<std::int64_t>{-1, 4}));
  EXPECT_TRUE(m.weights_random);
  EXPECT_EQ(m.backbone, "compact-cnn");
  EXPECT_EQ(m.ArtifactPath(), std::filesystem::path("/x/model.ts"));
}

TEST(ModelManifest, ErrorsNameFileAndField) {
  for (const char* field : {"format", "kind", "name", "artifact", "sha256", "config_hash",
                            "image_size", "inputs", "outputs"}) {
    json j = ValidManifest();
    j.erase(field);
    const std::string err = ErrorOf(j);
    EXPECT_THAT(err, HasSubstr("/x/manifest.json")) << field;
    EXPECT_THAT(err, HasSubstr(std::string("'") + field + "'")) << field;
    EXPECT_THAT(err, HasSubstr("missing")) << field;
  }
}

TEST(ModelManifest, RejectsBadValues) {
  auto with = [](const char* key, json v) {
    json j = ValidManifest();
    j[key] = std::move(v);
    return ErrorOf(j);
  };
  EXPECT_THAT(with("format", "other"), HasSubstr("expected \"rarbot.model\""));
  EXPECT_THAT(with("kind", "detector"), HasSubstr("'kind'"));
  // "policy" is a kind (the baselines), which needs its policy section.
  EXPECT_THAT(with("kind", "policy"), HasSubstr("field 'policy': missing"));
  EXPECT_THAT(with("sha256", "ABC"), HasSubstr("64 lowercase hex"));
  EXPECT_THAT(with("image_size", json::array({128})), HasSubstr("'image_size'"));
  EXPECT_THAT(with("image_size", json::array({0, 128})), HasSubstr("positive"));
  EXPECT_THAT(with("artifact", "../model.ts"), HasSubstr("relative"));
  EXPECT_THAT(with("inputs", json::array({{{"name", "x"}, {"dtype", "float64"}, {"shape", {1}}}})),
              HasSubstr("'inputs[0].dtype'"));
  EXPECT_THAT(with("inputs", json::array({{{"name", "x"}, {"dtype", "uint8"}, {"shape", {0}}}})),
              HasSubstr("'inputs[0].shape'"));
  EXPECT_THAT(with("weights_random", "yes"), HasSubstr("'weights_random'"));
  EXPECT_THAT(ErrorOf(json::array()), HasSubstr("JSON object"));
  try {
    ModelManifest::Parse("{not json", "/x/manifest.json");
    ADD_FAILURE();
  } catch (const ModelError& e) {
    EXPECT_THAT(e.what(), HasSubstr("not valid JSON"));
  }
}

// BC-GUAPO's aligner sees no goal: "goal_conditioned": false; absent means true (every aligner
// exported before the field existed is goal-conditioned).
TEST(ModelManifest, GoalConditionedIsABoolOfAlignersOnly) {
  EXPECT_TRUE(ModelManifest::Parse(ValidManifest().dump(), "/x/manifest.json").goal_conditioned);
  json j = ValidManifest();
  j["goal_conditioned"] = false;
  EXPECT_FALSE(ModelManifest::Parse(j.dump(), "/x/manifest.json").goal_conditioned);
  j["goal_conditioned"] = "false";
  EXPECT_THAT(ErrorOf(j), HasSubstr("/x/manifest.json: field 'goal_conditioned': expected true "
                                    "or false, got \"false\""));
  j["goal_conditioned"] = false;
  j["kind"] = "encoder";
  j["encoder"] = {{"name", "dino"}, {"weights_hash", "h"}, {"dim", 4}};
  EXPECT_THAT(ErrorOf(j), HasSubstr("field 'goal_conditioned': only an alignment model"));
}

TEST(ModelManifest, EncoderNeedsEncoderSection) {
  json j = ValidManifest();
  j["kind"] = "encoder";
  EXPECT_THAT(ErrorOf(j), HasSubstr("'encoder'"));
  j["encoder"] = {{"name", "dino"}, {"weights_hash", "h"}, {"dim", 0}};
  EXPECT_THAT(ErrorOf(j), HasSubstr("'encoder.dim'"));
  j["encoder"]["dim"] = 384;
  auto m = ModelManifest::Parse(j.dump(), "/x/manifest.json");
  ASSERT_TRUE(m.encoder.has_value());
  EXPECT_EQ(m.encoder->dim, 384);
  EXPECT_THROW(m.RequireKind("alignment"), ModelError);
}

TEST(ModelManifest, LoadFromDirectoryAndVerifySha256) {
  testing::TempDir dir;
  { std::ofstream(dir.path() / "model.ts") << "abc"; }
  json j = ValidManifest();
  j["sha256"] =
      "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";  // sha256("abc")
  { std::ofstream(dir.path() / "manifest.json") << j.dump(); }
  auto m = ModelManifest::Load(dir.path());
  EXPECT_EQ(Sha256File(dir.path() / "model.ts"), j["sha256"].get<std::string>());
  EXPECT_NO_THROW(m.VerifyArtifact());
  { std::ofstream(dir.path() / "model.ts") << "abd"; }
  try {
    m.VerifyArtifact();
    ADD_FAILURE();
  } catch (const ModelError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'sha256'"));
    EXPECT_THAT(e.what(), HasSubstr("does not match"));
  }
  std::filesystem::remove(dir.path() / "model.ts");
  EXPECT_THROW(m.VerifyArtifact(), ModelError);
}

TEST(ModelManifest, BackendNamesAnAotiPackage) {
  json j = ValidManifest();
  EXPECT_FALSE(ModelManifest::Parse(j.dump(), "/x/manifest.json").backend);
  j["backend"] = {{"format", "aoti"},
                  {"artifact", "model.pt2"},
                  {"sha256", std::string(64, 'b')},
                  {"threads", 2}};
  const auto m = ModelManifest::Parse(j.dump(), "/x/manifest.json");
  ASSERT_TRUE(m.backend);
  EXPECT_EQ(m.backend->format, "aoti");
  EXPECT_EQ(m.backend->batch, 1);  // absent: the servo step's
  EXPECT_EQ(m.backend->threads, 2);
  EXPECT_EQ(m.BackendPath(), std::filesystem::path("/x/model.pt2"));
  EXPECT_EQ(m.ArtifactPath(), std::filesystem::path("/x/model.ts"));  // TorchScript stays
}

TEST(ModelManifest, RejectsABadBackendNamingTheField) {
  auto with = [](const std::string& key, const json& value) {
    json j = ValidManifest();
    j["backend"] = {
        {"format", "aoti"}, {"artifact", "model.pt2"}, {"sha256", std::string(64, 'b')}};
    j["backend"][key] = value;
    return ErrorOf(j);
  };
  const std::string onnx = with("format", "onnx");
  EXPECT_THAT(onnx, HasSubstr("/x/manifest.json"));
  EXPECT_THAT(onnx, HasSubstr("'backend.format'"));
  EXPECT_THAT(onnx, HasSubstr("expected \"aoti\""));
  EXPECT_THAT(onnx, HasSubstr("got \"onnx\""));
  EXPECT_THAT(with("format", "torchscript"), HasSubstr("'backend.format'"));
  EXPECT_THAT(with("artifact", "../model.pt2"), HasSubstr("'backend.artifact'"));
  EXPECT_THAT(with("sha256", "abc"), HasSubstr("'backend.sha256'"));
  EXPECT_THAT(with("batch", 0), HasSubstr("'backend.batch'"));
  EXPECT_THAT(with("threads", "two"), HasSubstr("'backend.threads'"));
  json j = ValidManifest();
  j["backend"] = {{"artifact", "model.pt2"}, {"sha256", std::string(64, 'b')}};
  EXPECT_THAT(ErrorOf(j), HasSubstr("'backend.format': missing"));
  j["backend"] = "aoti";
  EXPECT_THAT(ErrorOf(j), HasSubstr("'backend'"));
}

TEST(ModelManifest, VerifyBackendChecksThePackagesHash) {
  testing::TempDir dir;
  { std::ofstream(dir.path() / "model.pt2") << "abc"; }
  json j = ValidManifest();
  j["backend"] = {{"format", "aoti"},
                  {"artifact", "model.pt2"},
                  {"sha256", "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"}};
  { std::ofstream(dir.path() / "manifest.json") << j.dump(); }
  const auto m = ModelManifest::Load(dir.path());
  EXPECT_NO_THROW(m.VerifyBackend());
  { std::ofstream(dir.path() / "model.pt2") << "abd"; }
  try {
    m.VerifyBackend();
    ADD_FAILURE();
  } catch (const ModelError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'backend.sha256'"));
  }
}

TEST(ModelManifest, MissingDirectory) {
  try {
    ModelManifest::Load("/nonexistent/rarbot-model");
    ADD_FAILURE();
  } catch (const ModelError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/rarbot-model"));
  }
}

TEST(Sha256File, KnownVectors) {
  testing::TempDir dir;
  { std::ofstream(dir.path() / "empty"); }
  EXPECT_EQ(Sha256File(dir.path() / "empty"),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_THROW(Sha256File(dir.path() / "missing"), ModelError);
}

}  // namespace
}  // namespace rarbot
