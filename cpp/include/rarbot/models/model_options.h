// Options shared by the LibTorch-backed models (TorchScript, optionally an AOTInductor package).
#pragma once

namespace rarbot {

struct ModelOptions {
  // Intra-op threads for LibTorch; 0 leaves LibTorch's default. LibTorch's setting is
  // process-wide, so the last model loaded with a non-zero value wins.
  int intra_op_threads = 0;
  // Check the artefact's sha256 against the manifest before loading (recommended).
  bool verify_sha256 = true;
  // Run the manifest's compiled `backend` (an AOTInductor package) for the batch it was
  // compiled for, when the manifest names one; false: TorchScript only.
  bool use_backend = true;
};

}  // namespace rarbot
