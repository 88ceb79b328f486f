#include "deploy/episodes.h"

#include <chrono>
#include <cstdio>
#include <exception>

#include "rarbot/runtime/judged_episode.h"
#include "rarbot/runtime/safety.h"

namespace rarbot::deploy {

using namespace rarbot::runtime;

EpisodeLoop::EpisodeLoop(const DeployOptions& options)
    : options_(options),
      records_(options.records_path.empty()
                   ? nullptr
                   : std::make_unique<EpisodeRecordWriter>(options.records_path)),
      video_(options.video_dir) {}

std::string EpisodeLoop::Run(const std::vector<std::function<OpenedRobot()>>& openers,
                             Runner& runner) {
  std::string lost;
  int index = 0;  // over the whole run: the scene seeds' index
  const int total = options_.episodes * static_cast<int>(openers.size());
  for (const auto& open : openers) {
    if (InterruptRequested() || !lost.empty()) break;
    OpenedRobot opened = open();
    Robot& robot = *opened.robot;
    runner.ConfigureFor(robot.info(), opened.label, options_);
    robot.connect();
    for (int e = 0; e < options_.episodes && !InterruptRequested(); ++e, ++index) {
      JudgedEpisodeOptions episode_options;
      episode_options.settle_s = options_.settle_s;
      EpisodeVideo video;
      video_.Start(opened, e, episode_options, video);
      const auto t0 = std::chrono::steady_clock::now();
      EpisodeRecord record =
          runner.RunEpisode(robot, index, EpisodeSeed(options_.seed, index), episode_options);
      const double secs =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      video.Close();
      if (record.object.empty()) record.object = opened.label;
      const bool success = EpisodeSucceeded(record);  // the simulator's predicate when judged
      results_.Add(record, success, secs);
      if (records_) records_->Write(record);
      PrintEpisodeLine(index, total, record, success, secs);
      if (lost = ConnectionError(robot); !lost.empty()) {
        std::fprintf(stderr, "rarbot-deploy: robot %s lost, run stopped: %s\n",
                     opened.label.c_str(), lost.c_str());
        break;
      }
    }
    robot.stop();
    try {
      robot.disconnect();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "rarbot-deploy: disconnect from %s: %s\n", opened.label.c_str(),
                   e.what());
    }
  }
  return lost;
}

void EpisodeLoop::PrintSummary() {
  results_.PrintSummary();
  video_.Finish();
}

}  // namespace rarbot::deploy
