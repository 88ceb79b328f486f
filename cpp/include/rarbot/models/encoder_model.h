// A retrieval encoder (paper Sec. III-B): TorchScript forward(rgb u8[B,H,W,3], depth f32[B,H,W])
// -> f32[B,D], L2-normalised, exported by python/rarbot/retrieval. Loaded through its manifest;
// when that names an AOTInductor `backend` (rarbot export-encoder --aoti), Encode runs it.
#pragma once

#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "rarbot/image.h"
#include "rarbot/models/manifest.h"
#include "rarbot/models/model_options.h"

namespace rarbot {

class EncoderModel {
 public:
  static EncoderModel Load(const std::filesystem::path& dir, const ModelOptions& options = {});

  std::vector<float> Encode(const RgbdImage& image) const;
  // Writes Dim() floats into `out` (no allocation of the result). Throws if out.size() != Dim().
  void Encode(const RgbdImage& image, std::span<float> out) const;

  int Dim() const;
  const std::string& EncoderName() const;
  const std::string& WeightsHash() const;
  const ModelManifest& manifest() const;
  // What Encode runs: "aoti" (the manifest's backend) or "torchscript".
  const char* BackendName() const;

 private:
  struct Impl;
  explicit EncoderModel(std::shared_ptr<Impl> impl);
  std::shared_ptr<Impl> impl_;
};

}  // namespace rarbot
