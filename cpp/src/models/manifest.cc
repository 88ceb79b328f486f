#include "rarbot/models/manifest.h"

#include <openssl/evp.h>

#include <array>
#include <cctype>
#include <cmath>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

namespace rarbot {
namespace {

using nlohmann::json;

[[noreturn]] void Fail(const std::filesystem::path& file, const std::string& field,
                       const std::string& what) {
  throw ModelError(file.string() + ": field '" + field + "': " + what);
}

const json& Require(const json& j, const std::string& key, const std::filesystem::path& file,
                    const std::string& prefix = "") {
  if (!j.contains(key)) Fail(file, prefix + key, "missing");
  return j.at(key);
}

std::string RequireString(const json& j, const std::string& key, const std::filesystem::path& file,
                          const std::string& prefix = "") {
  const json& v = Require(j, key, file, prefix);
  if (!v.is_string()) Fail(file, prefix + key, "expected a string, got " + v.dump());
  std::string s = v.get<std::string>();
  if (s.empty()) Fail(file, prefix + key, "expected a non-empty string");
  return s;
}

TensorSpec ParseTensorSpec(const json& j, const std::filesystem::path& file,
                           const std::string& field) {
  if (!j.is_object()) Fail(file, field, "expected an object {name, dtype, shape}, got " + j.dump());
  TensorSpec spec;
  spec.name = RequireString(j, "name", file, field + ".");
  spec.dtype = RequireString(j, "dtype", file, field + ".");
  if (spec.dtype != "uint8" && spec.dtype != "float32")
    Fail(file, field + ".dtype", "expected \"uint8\" or \"float32\", got \"" + spec.dtype + "\"");
  const json& shape = Require(j, "shape", file, field + ".");
  if (!shape.is_array() || shape.empty())
    Fail(file, field + ".shape", "expected a non-empty array");
  for (const json& d : shape) {
    if (d.is_string()) {
      spec.shape.push_back(-1);  // symbolic, e.g. "B"
    } else if (d.is_number_integer() &&
               (d.get<std::int64_t>() > 0 || d.get<std::int64_t>() == -1)) {
      spec.shape.push_back(d.get<std::int64_t>());
    } else {
      Fail(file, field + ".shape",
           "expected positive integers, -1 or a symbolic name, got " + d.dump());
    }
  }
  return spec;
}

std::vector<TensorSpec> ParseSpecs(const json& j, const std::string& key,
                                   const std::filesystem::path& file) {
  const json& arr = Require(j, key, file);
  if (!arr.is_array() || arr.empty()) Fail(file, key, "expected a non-empty array of tensor specs");
  std::vector<TensorSpec> specs;
  for (size_t i = 0; i < arr.size(); ++i)
    specs.push_back(ParseTensorSpec(arr[i], file, key + "[" + std::to_string(i) + "]"));
  return specs;
}

bool IsLowerHex64(const std::string& s) {
  if (s.size() != 64) return false;
  for (char c : s)
    if (!std::isxdigit(static_cast<unsigned char>(c)) ||
        std::isupper(static_cast<unsigned char>(c)))
      return false;
  return true;
}

}  // namespace

ModelManifest ModelManifest::Load(const std::filesystem::path& dir_or_file) {
  std::filesystem::path file = dir_or_file;
  if (std::filesystem::is_directory(dir_or_file)) file = dir_or_file / kModelManifestName;
  std::ifstream in(file);
  if (!in) {
    throw ModelError(file.string() +
                     ": cannot open the model manifest (expected a directory "
                     "models/<name>/ holding manifest.json, or the manifest file itself)");
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return Parse(ss.str(), file);
}

ModelManifest ModelManifest::Parse(const std::string& json_text,
                                   const std::filesystem::path& file) {
  json j;
  try {
    j = json::parse(json_text);
  } catch (const json::parse_error& e) {
    throw ModelError(file.string() + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw ModelError(file.string() + ": expected a JSON object at the top level");
  ModelManifest m;
  m.file = file;
  m.format = RequireString(j, "format", file);
  if (m.format != kModelFormat)
    Fail(file, "format",
         std::string("expected \"") + kModelFormat + "\", got \"" + m.format + "\"");
  m.kind = RequireString(j, "kind", file);
  if (m.kind != kModelKindAlignment && m.kind != kModelKindEncoder && m.kind != kModelKindPolicy)
    Fail(file, "kind", "expected \"alignment\", \"encoder\" or \"policy\", got \"" + m.kind + "\"");
  m.name = RequireString(j, "name", file);
  m.artifact = RequireString(j, "artifact", file);
  if (std::filesystem::path(m.artifact).is_absolute() || m.artifact.find("..") != std::string::npos)
    Fail(file, "artifact",
         "expected a file name relative to the manifest's directory, got \"" + m.artifact + "\"");
  m.sha256 = RequireString(j, "sha256", file);
  if (!IsLowerHex64(m.sha256))
    Fail(file, "sha256", "expected 64 lowercase hex digits, got \"" + m.sha256 + "\"");
  m.config_hash = RequireString(j, "config_hash", file);
  const json& size = Require(j, "image_size", file);
  if (!size.is_array() || size.size() != 2 || !size[0].is_number_integer() ||
      !size[1].is_number_integer() || size[0].get<int>() <= 0 || size[1].get<int>() <= 0)
    Fail(file, "image_size", "expected [H, W] with positive integers, got " + size.dump());
  m.image_height = size[0].get<int>();
  m.image_width = size[1].get<int>();
  m.inputs = ParseSpecs(j, "inputs", file);
  m.outputs = ParseSpecs(j, "outputs", file);
  if (j.contains("backbone")) {
    if (!j["backbone"].is_string()) Fail(file, "backbone", "expected a string");
    m.backbone = j["backbone"].get<std::string>();
  }
  if (j.contains("weights_random")) {
    if (!j["weights_random"].is_boolean()) Fail(file, "weights_random", "expected true or false");
    m.weights_random = j["weights_random"].get<bool>();
  }
  if (j.contains("goal_conditioned")) {
    if (m.kind != kModelKindAlignment)
      Fail(file, "goal_conditioned",
           "only an alignment model has one (expected no such field for kind \"" + m.kind + "\")");
    if (!j["goal_conditioned"].is_boolean())
      Fail(file, "goal_conditioned", "expected true or false, got " + j["goal_conditioned"].dump());
    m.goal_conditioned = j["goal_conditioned"].get<bool>();
  }
  if (j.contains("backend")) {
    const json& b = j["backend"];
    if (!b.is_object())
      Fail(file, "backend",
           "expected an object {format, artifact, sha256[, batch, threads]}, got " + b.dump());
    BackendInfo info;
    info.format = RequireString(b, "format", file, "backend.");
    if (info.format != kModelBackendAoti)
      Fail(file, "backend.format",
           std::string("expected \"") + kModelBackendAoti +
               "\" (an AOTInductor package; the TorchScript artefact is 'artifact'), got \"" +
               info.format + "\"");
    info.artifact = RequireString(b, "artifact", file, "backend.");
    if (std::filesystem::path(info.artifact).is_absolute() ||
        info.artifact.find("..") != std::string::npos || info.artifact.empty())
      Fail(file, "backend.artifact",
           "expected a file name relative to the manifest's directory, got \"" + info.artifact +
               "\"");
    info.sha256 = RequireString(b, "sha256", file, "backend.");
    if (!IsLowerHex64(info.sha256))
      Fail(file, "backend.sha256", "expected 64 lowercase hex digits, got \"" + info.sha256 + "\"");
    auto count = [&](const char* key, int min, int& dst) {
      if (!b.contains(key)) return;
      const json& v = b[key];
      if (!v.is_number_integer() || v.get<std::int64_t>() < min || v.get<std::int64_t>() > 65536)
        Fail(file, std::string("backend.") + key,
             "expected an integer in " + std::to_string(min) + "..65536, got " + v.dump());
      dst = v.get<int>();
    };
    count("batch", 1, info.batch);
    count("threads", 0, info.threads);
    m.backend = info;
  }
  if (m.kind == kModelKindEncoder) {
    const json& e = Require(j, "encoder", file);
    if (!e.is_object()) Fail(file, "encoder", "expected an object {name, weights_hash, dim}");
    EncoderInfo info;
    info.name = RequireString(e, "name", file, "encoder.");
    info.weights_hash = RequireString(e, "weights_hash", file, "encoder.");
    const json& dim = Require(e, "dim", file, "encoder.");
    if (!dim.is_number_integer() || dim.get<int>() <= 0)
      Fail(file, "encoder.dim", "expected a positive integer, got " + dim.dump());
    info.dim = dim.get<int>();
    m.encoder = info;
  }
  if (m.kind == kModelKindPolicy) {
    const json& p = Require(j, "policy", file);
    if (!p.is_object()) Fail(file, "policy", "expected an object {method, dt}");
    PolicyInfo info;
    info.method = RequireString(p, "method", file, "policy.");
    const json& dt = Require(p, "dt", file, "policy.");
    if (!dt.is_number() || !(dt.get<double>() > 0) || !std::isfinite(dt.get<double>()))
      Fail(file, "policy.dt", "expected a finite number of seconds > 0, got " + dt.dump());
    info.dt = dt.get<double>();
    m.policy = info;
  }
  return m;
}

std::filesystem::path ModelManifest::ArtifactPath() const { return file.parent_path() / artifact; }

std::filesystem::path ModelManifest::BackendPath() const {
  if (!backend) throw ModelError(file.string() + ": field 'backend': missing");
  return file.parent_path() / backend->artifact;
}

namespace {
void VerifyFile(const std::filesystem::path& file, const std::filesystem::path& path,
                const std::string& expected, const std::string& artifact_field,
                const std::string& sha_field) {
  if (!std::filesystem::is_regular_file(path))
    Fail(file, artifact_field, "file " + path.string() + " does not exist");
  const std::string actual = Sha256File(path);
  if (actual != expected)
    Fail(file, sha_field,
         "expected " + expected + " (manifest), but " + path.string() + " hashes to " + actual +
             "; the artefact does not match its manifest (re-export the model)");
}
}  // namespace

void ModelManifest::VerifyArtifact() const {
  VerifyFile(file, ArtifactPath(), sha256, "artifact", "sha256");
}

void ModelManifest::VerifyBackend() const {
  VerifyFile(file, BackendPath(), backend->sha256, "backend.artifact", "backend.sha256");
}

void ModelManifest::RequireKind(const std::string& expected_kind) const {
  if (kind != expected_kind)
    Fail(file, "kind", "expected \"" + expected_kind + "\", got \"" + kind + "\"");
}

std::string Sha256File(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelError(path.string() + ": cannot open for hashing");
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), &EVP_MD_CTX_free);
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1)
    throw ModelError("sha256: cannot initialise OpenSSL's digest");
  std::array<char, 1 << 16> buf{};
  while (in) {
    in.read(buf.data(), buf.size());
    const auto n = in.gcount();
    if (n > 0 && EVP_DigestUpdate(ctx.get(), buf.data(), static_cast<size_t>(n)) != 1)
      throw ModelError("sha256: digest update failed for " + path.string());
  }
  if (in.bad()) throw ModelError(path.string() + ": read error while hashing");
  std::array<unsigned char, EVP_MAX_MD_SIZE> md{};
  unsigned int len = 0;
  if (EVP_DigestFinal_ex(ctx.get(), md.data(), &len) != 1)
    throw ModelError("sha256: digest final failed");
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  hex.reserve(len * 2);
  for (unsigned int i = 0; i < len; ++i) {
    hex.push_back(kHex[md[i] >> 4]);
    hex.push_back(kHex[md[i] & 0xF]);
  }
  return hex;
}

}  // namespace rarbot
