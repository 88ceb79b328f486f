// models/<name>/manifest.json: what an exported TorchScript artefact is, and its contract with
// the C++ runtime (see docs/architecture.md). Parsing validates every field and names the file
// and the field in its errors; VerifyArtifact() checks the artefact's sha256.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace rarbot {

// Any problem with a model directory, manifest, artefact or model input.
class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr const char* kModelFormat = "rarbot.model";
inline constexpr const char* kModelManifestName = "manifest.json";
inline constexpr const char* kModelKindAlignment = "alignment";
inline constexpr const char* kModelKindEncoder = "encoder";
inline constexpr const char* kModelKindPolicy = "policy";  // a closed-loop baseline (BC)
// The compiled backends a manifest's optional `backend` may name (the TorchScript artefact,
// `artifact`, is always there: it serves batches and Python).
inline constexpr const char* kModelBackendAoti = "aoti";  // AOTInductor package (.pt2)

// One input or output tensor. Symbolic dimensions ("B", or -1 in the JSON) are stored as -1.
struct TensorSpec {
  std::string name;
  std::string dtype;  // "uint8", "float32"
  std::vector<std::int64_t> shape;
};

struct EncoderInfo {
  std::string name;
  std::string weights_hash;
  int dim = 0;
};

// A policy's control: the method it implements and the period it learnt (its demonstrations').
struct PolicyInfo {
  std::string method;  // "bc", ...
  double dt = 0.0;     // seconds per control step
};

// `backend`: a compiled form of the same network beside the TorchScript artefact, written by the
// exporters' --aoti (python/rarbot/retrieval/export_aoti.py). Compiled for one batch size and
// a number of threads (AOTInductor fixes both at compile time).
struct BackendInfo {
  std::string format;    // "aoti"
  std::string artifact;  // relative to the manifest's directory, e.g. "model.pt2"
  std::string sha256;
  int batch = 1;    // the batch size it was compiled for; other batches run the TorchScript
  int threads = 0;  // OpenMP threads of its fused kernels (0: not recorded)
};

struct ModelManifest {
  std::filesystem::path file;  // the manifest.json this was read from
  std::string format;
  std::string kind;
  std::string name;
  std::string artifact;  // relative to the manifest's directory
  std::string sha256;    // 64 lowercase hex digits
  std::string config_hash;
  int image_height = 0;
  int image_width = 0;
  std::vector<TensorSpec> inputs;
  std::vector<TensorSpec> outputs;
  std::optional<EncoderInfo> encoder;  // required when kind == "encoder"
  std::optional<PolicyInfo> policy;    // required when kind == "policy"
  std::string backbone;                // optional, informational
  bool weights_random = false;         // optional: a frozen backbone with random weights
  // kind "alignment" only (optional, default true): false for an aligner that predicts the
  // displacement to the bottleneck from the live observation alone (BC-GUAPO's, paper Sec.
  // IV-A); its forward keeps the four inputs and ignores the goal's.
  bool goal_conditioned = true;
  std::optional<BackendInfo> backend;  // optional: a compiled form, used by default when present

  // Reads <dir>/manifest.json (or the file itself when given a .json path) and validates it.
  static ModelManifest Load(const std::filesystem::path& dir_or_file);
  // Parses manifest JSON text; `file` is used in error messages and to resolve the artefact.
  static ModelManifest Parse(const std::string& json_text, const std::filesystem::path& file);

  std::filesystem::path ArtifactPath() const;
  // backend->artifact's path (requires backend).
  std::filesystem::path BackendPath() const;
  // Throws ModelError unless the artefact exists and its sha256 equals `sha256`.
  void VerifyArtifact() const;
  // The same for backend's artefact (requires backend).
  void VerifyBackend() const;
  // Throws ModelError unless kind == expected_kind.
  void RequireKind(const std::string& expected_kind) const;
};

// Lowercase hex sha256 of a file's bytes (OpenSSL libcrypto). Throws ModelError on I/O errors.
std::string Sha256File(const std::filesystem::path& path);

}  // namespace rarbot
