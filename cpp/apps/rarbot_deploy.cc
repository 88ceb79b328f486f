// rarbot-deploy: Algorithm 2 (Retrieve -> Align -> Replay) on a robot, C++ only (LibTorch runs
// the TorchScript exports; no Python at run time). The robot is the simulator in process
// (--robot sim: the paper's evaluation protocol on the simulated catalog, N episodes per
// object), an arm served by `rarbot robot serve` (--robot grpc://HOST:PORT) or a driver plugin
// (--robot plugin:PATH.so). A progress line per episode, a summary by split and task, a results
// JSON and the per-episode JSON-lines records.
//
// Exit status: 0 done, 2 an error (named on stderr), 3 a robot lost mid-run, 130 interrupted
// (SIGINT / SIGTERM); a CLI11 refusal of the flags is CLI11's own.
#include <cstdio>
#include <exception>
#include <string>

#include "deploy/episodes.h"
#include "deploy/options.h"
#include "deploy/results.h"
#include "deploy/robots.h"
#include "deploy/runner.h"
#include "rarbot/runtime/safety.h"

int main(int argc, char** argv) {
  using namespace rarbot;
  deploy::DeployOptions options;
  if (const auto status = deploy::ParseOptions(argc, argv, options)) return *status;
  try {
    const auto openers = deploy::RobotOpeners(options.robot);
    deploy::Runner runner = deploy::Runner::Load(options);
    deploy::EpisodeLoop loop(options);
    // SIGINT and SIGTERM: the arm stops at once, the run ends after the episode.
    runtime::InstallSigintHandler();
    const std::string lost = loop.Run(openers, runner);
    loop.PrintSummary();
    if (!options.out_path.empty()) deploy::WriteResults(options, loop.results(), lost);
    runtime::RestoreSigintHandler();
    if (!lost.empty()) return 3;
    return runtime::InterruptRequested() ? 130 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rarbot-deploy: error: %s\n", e.what());
    return 2;
  }
}
