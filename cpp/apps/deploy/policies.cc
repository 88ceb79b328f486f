#include "deploy/policies.h"

#include <stdexcept>

namespace rarbot::deploy {

void AddMethodOptions(CLI::App& app, MethodOptions& o) {
  app.add_option("--method", o.method,
                 "rar: retrieval, alignment and replay (the paper's method); vinn: the VINN "
                 "baseline (k nearest demonstration frames, needs the buffer's frame features); "
                 "bc: a trained policy (--policy-model, rarbot train-bc)")
      ->check(CLI::IsMember({"rar", "vinn", "bc"}));
  app.add_option("--policy-model", o.policy_model,
                 "bc: policy model directory (manifest.json kind \"policy\" + model.ts)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--k", o.vinn.k, "vinn: nearest frames averaged")->check(CLI::PositiveNumber);
  app.add_option("--temperature", o.vinn.temperature,
                 "vinn: softmax temperature over -distance (1: the paper's)")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-steps", o.policy.max_steps,
                 "policies (vinn): control steps per episode at the demonstrations' rate")
      ->check(CLI::PositiveNumber);
}

void CheckMethodPaths(const MethodOptions& o, const runtime::RuntimePaths& paths) {
  if (o.method == "rar" && paths.alignment_model.empty())
    throw std::invalid_argument("--method rar needs --align-model (the alignment network)");
  if (o.method != "bc" && paths.encoder_model.empty())
    throw std::invalid_argument("--method " + o.method +
                                " needs --encoder-model (the retrieval encoder)");
  if (o.method == "bc" && !paths.encoder_model.empty())
    throw std::invalid_argument("--encoder-model " + paths.encoder_model.string() +
                                ": --method bc retrieves nothing (expected no --encoder-model)");
  if (o.method == "bc" && o.policy_model.empty())
    throw std::invalid_argument("--method bc needs --policy-model (rarbot train-bc's export)");
  if (o.method != "bc" && !o.policy_model.empty())
    throw std::invalid_argument("--policy-model " + o.policy_model.string() + ": --method " +
                                o.method + " runs no trained policy (expected --method bc)");
  if (o.method != "rar" && !paths.alignment_model.empty())
    throw std::invalid_argument("--align-model " + paths.alignment_model.string() + ": --method " +
                                o.method + " has no alignment phase (expected no --align-model)");
}

std::unique_ptr<runtime::PolicyRunner> LoadPolicyRunner(const MethodOptions& o,
                                                        const runtime::RuntimePaths& paths,
                                                        const runtime::RuntimeConfig& config) {
  runtime::PolicyRunConfig run = o.policy;
  run.handle_sigint = config.handle_sigint;
  run.guard_calls = config.guard_calls;
  run.deadlines = config.deadlines;
  if (o.method == "vinn") {
    auto policy = runtime::LoadVinnPolicy(paths.buffer, paths.encoder_model, o.vinn, config.index,
                                          config.intra_op_threads);
    return std::make_unique<runtime::PolicyRunner>(std::move(policy), run, config.safety);
  }
  if (o.method == "bc") {
    auto policy = runtime::LoadTorchPolicy(o.policy_model, config.intra_op_threads);
    if (policy->Method() != "bc")
      throw std::invalid_argument(o.policy_model.string() +
                                  "/manifest.json: field 'policy.method': "
                                  "expected \"bc\", got \"" +
                                  policy->Method() + "\"");
    return std::make_unique<runtime::PolicyRunner>(std::move(policy), run, config.safety);
  }
  throw std::invalid_argument("--method " + o.method + ": not a policy (expected vinn or bc)");
}

}  // namespace rarbot::deploy
