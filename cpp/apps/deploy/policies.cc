#include "deploy/policies.h"

#include <stdexcept>

namespace rarbot::deploy {

void AddMethodOptions(CLI::App& app, MethodOptions& o) {
  app.add_option("--method", o.method,
                 "rar: retrieval, alignment and replay (the paper's method); vinn: the VINN "
                 "baseline (k nearest demonstration frames, needs the buffer's frame features); "
                 "bc: a trained policy (--policy-model, rarbot train-bc); bc-guapo: a "
                 "non-goal-conditioned aligner (--align-model) then the last-inch policy "
                 "(--policy-model), rarbot train-guapo's exports")
      ->check(CLI::IsMember({"rar", "vinn", "bc", "bc-guapo"}));
  app.add_option("--policy-model", o.policy_model,
                 "bc, bc-guapo: policy model directory (manifest.json kind \"policy\" + model.ts)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--k", o.vinn.k, "vinn: nearest frames averaged")->check(CLI::PositiveNumber);
  app.add_option("--temperature", o.vinn.temperature,
                 "vinn: softmax temperature over -distance (1: the paper's)")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-steps", o.policy.max_steps,
                 "policies (vinn, bc; bc-guapo after its alignment): control steps per episode "
                 "at the demonstrations' rate")
      ->check(CLI::PositiveNumber);
}

void CheckMethodPaths(const MethodOptions& o, const runtime::RuntimePaths& paths) {
  const bool aligns = o.method == "rar" || o.method == "bc-guapo";
  const bool policy = o.method == "bc" || o.method == "bc-guapo";
  if (aligns && paths.alignment_model.empty())
    throw std::invalid_argument("--method " + o.method +
                                " needs --align-model (the alignment network)");
  if ((o.method == "rar" || o.method == "vinn") && paths.encoder_model.empty())
    throw std::invalid_argument("--method " + o.method +
                                " needs --encoder-model (the retrieval encoder)");
  if (o.method == "bc" && !paths.encoder_model.empty())
    throw std::invalid_argument("--encoder-model " + paths.encoder_model.string() +
                                ": --method bc retrieves nothing (expected no --encoder-model)");
  if (policy && o.policy_model.empty())
    throw std::invalid_argument("--method " + o.method + " needs --policy-model (rarbot " +
                                (o.method == "bc" ? "train-bc" : "train-guapo") + "'s export)");
  if (!policy && !o.policy_model.empty())
    throw std::invalid_argument("--policy-model " + o.policy_model.string() + ": --method " +
                                o.method +
                                " runs no trained policy (expected --method bc or bc-guapo)");
  if (!aligns && !paths.alignment_model.empty())
    throw std::invalid_argument("--align-model " + paths.alignment_model.string() + ": --method " +
                                o.method + " has no alignment phase (expected no --align-model)");
}

bool UsesRuntime(const MethodOptions& o) { return o.method == "rar" || o.method == "bc-guapo"; }

std::unique_ptr<runtime::Runtime> LoadMethodRuntime(const MethodOptions& o,
                                                    const runtime::RuntimePaths& paths,
                                                    const runtime::RuntimeConfig& config) {
  if (!UsesRuntime(o))
    throw std::invalid_argument("--method " + o.method + ": not run by the runtime");
  auto runtime = runtime::Runtime::Load(paths, config);
  const std::string manifest = (paths.alignment_model / "manifest.json").string();
  const bool goal = runtime->aligner().GoalConditioned();
  if (o.method == "rar" && !goal)
    throw std::invalid_argument(
        manifest +
        ": field 'goal_conditioned': false, but --method rar aligns to the retrieved "
        "bottleneck (expected true: an aligner trained with goals; a non-goal aligner is "
        "--method bc-guapo's)");
  if (o.method == "bc-guapo") {
    if (goal)
      throw std::invalid_argument(
          manifest +
          ": field 'goal_conditioned': true (or absent), but --method bc-guapo aligns without "
          "a goal (expected false: rarbot train-guapo's align/ export)");
    auto policy = runtime::LoadTorchPolicy(o.policy_model, config.intra_op_threads);
    if (policy->Method() != "bc-guapo")
      throw std::invalid_argument((o.policy_model / "manifest.json").string() +
                                  ": field 'policy.method': expected \"bc-guapo\" (rarbot "
                                  "train-guapo's policy/ export), got \"" +
                                  policy->Method() + "\"");
    runtime::PolicyRunConfig run = o.policy;  // max_steps; the runtime guards its own calls
    runtime->SetInteractionPolicy(std::move(policy), run);
  }
  return runtime;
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
                                          config.intra_op_threads, config.demos_per_object);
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
  throw std::invalid_argument("--method " + o.method +
                              ": not a policy runner's (expected vinn or bc)");
}

}  // namespace rarbot::deploy
