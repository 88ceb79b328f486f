// rarbot-deploy's methods other than the paper's own: --method vinn (and later bc, bc-guapo), a
// closed-loop Policy run by the runtime's PolicyRunner under the same safety limits, call guard
// and task verdict as retrieval, alignment and replay (--method rar, the default).
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <memory>
#include <string>

#include "rarbot/runtime/policy.h"
#include "rarbot/runtime/runtime.h"

namespace rarbot::deploy {

struct MethodOptions {
  std::string method = "rar";          // rar | vinn | bc
  std::filesystem::path policy_model;  // bc: models/<name>/ (kind "policy")
  runtime::VinnConfig vinn;
  runtime::PolicyRunConfig policy;
};

// --method, --policy-model, --k, --temperature, --max-steps.
void AddMethodOptions(CLI::App& app, MethodOptions& options);

// After parsing: the paths each method needs (rar: --align-model and --encoder-model; vinn:
// --encoder-model; bc: --policy-model), refusing those a method would silently leave unused.
// Throws std::invalid_argument naming the flag.
void CheckMethodPaths(const MethodOptions& options, const runtime::RuntimePaths& paths);

// The policy of a method other than rar, loaded from the buffer and the encoder export, in a
// runner with the runtime config's safety limits, deadlines and signal handling.
std::unique_ptr<runtime::PolicyRunner> LoadPolicyRunner(const MethodOptions& options,
                                                        const runtime::RuntimePaths& paths,
                                                        const runtime::RuntimeConfig& config);

}  // namespace rarbot::deploy
