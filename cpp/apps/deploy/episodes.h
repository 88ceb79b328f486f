// rarbot-deploy's run: the robots opened one at a time, --episodes judged episodes on each
// (scene seeds runtime::EpisodeSeed(--seed, k) over the whole run), a progress line per episode,
// the tallies, the JSON-lines records and the videos. A SIGINT / SIGTERM ends the run after the
// current episode; a robot that can no longer be reached ends it at once.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "deploy/options.h"
#include "deploy/results.h"
#include "deploy/robots.h"
#include "deploy/runner.h"
#include "deploy/video.h"
#include "rarbot/runtime/episode_record.h"

namespace rarbot::deploy {

class EpisodeLoop {
 public:
  // Opens the records file and the video output of `options` (throws naming them).
  explicit EpisodeLoop(const DeployOptions& options);

  // Runs the episodes of every robot in turn. Returns why the run stopped early (a robot lost),
  // or an empty string.
  std::string Run(const std::vector<std::function<OpenedRobot()>>& openers, Runner& runner);

  // The summary by split and task, and where the videos are.
  void PrintSummary();
  const Results& results() const { return results_; }

 private:
  const DeployOptions& options_;
  std::unique_ptr<runtime::EpisodeRecordWriter> records_;
  RunVideo video_;
  Results results_;
};

}  // namespace rarbot::deploy
