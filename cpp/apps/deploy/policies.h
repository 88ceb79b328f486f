// rarbot-deploy's methods: --method rar (retrieval, alignment and replay, the default), vinn and
// bc (a closed-loop Policy run by the runtime's PolicyRunner under the same safety limits, call
// guard and task verdict), and bc-guapo (the Runtime with a non-goal-conditioned aligner whose
// interaction phase is a policy instead of the replay: Runtime::SetInteractionPolicy).
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <memory>
#include <string>

#include "rarbot/runtime/policy.h"
#include "rarbot/runtime/runtime.h"

namespace rarbot::deploy {

struct MethodOptions {
  std::string method = "rar";          // rar | vinn | bc | bc-guapo
  std::filesystem::path policy_model;  // bc, bc-guapo: models/<name>/ (kind "policy")
  runtime::VinnConfig vinn;
  runtime::PolicyRunConfig policy;
};

// --method, --policy-model, --k, --temperature, --max-steps.
void AddMethodOptions(CLI::App& app, MethodOptions& options);

// After parsing: the paths each method needs (rar: --align-model and --encoder-model; vinn:
// --encoder-model; bc: --policy-model; bc-guapo: --align-model and --policy-model, the encoder
// optional), refusing those a method would silently leave unused. Throws std::invalid_argument
// naming the flag.
void CheckMethodPaths(const MethodOptions& options, const runtime::RuntimePaths& paths);

// Whether the method runs in a Runtime (rar, bc-guapo) rather than a PolicyRunner.
bool UsesRuntime(const MethodOptions& options);

// The Runtime of rar or bc-guapo. Refused naming the manifest and field: an aligner whose
// goal_conditioned does not suit the method (rar aligns to the retrieved bottleneck, bc-guapo
// without a goal), a bc-guapo policy whose policy.method is not "bc-guapo".
std::unique_ptr<runtime::Runtime> LoadMethodRuntime(const MethodOptions& options,
                                                    const runtime::RuntimePaths& paths,
                                                    const runtime::RuntimeConfig& config);

// The policy of a method other than rar, loaded from the buffer and the encoder export, in a
// runner with the runtime config's safety limits, deadlines and signal handling.
std::unique_ptr<runtime::PolicyRunner> LoadPolicyRunner(const MethodOptions& options,
                                                        const runtime::RuntimePaths& paths,
                                                        const runtime::RuntimeConfig& config);

}  // namespace rarbot::deploy
