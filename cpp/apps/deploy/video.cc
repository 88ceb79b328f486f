#include "deploy/video.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

namespace rarbot::deploy {

#if defined(RARBOT_HAS_sim)

void EpisodeVideo::Close() {
  if (sim_) sim_->SetStepCallback({}, 1);  // the callback refers to this episode's recorder
  sim_ = nullptr;
  if (own_) own_->Close();
}

RunVideo::RunVideo(const std::string& path) : path_(path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  one_video_ = ext == ".mp4" || ext == ".avi";
  if (one_video_)
    run_ = std::make_unique<sim::VideoRecorder>(path);
  else if (!path.empty())
    std::filesystem::create_directories(path);
}

void RunVideo::Start(const OpenedRobot& robot, int episode, runtime::JudgedEpisodeOptions& options,
                     EpisodeVideo& video) {
  if (path_.empty() || !robot.sim) return;
  if (!one_video_)
    video.own_ = std::make_unique<sim::VideoRecorder>(
        std::filesystem::path(path_) / (robot.label + "_" + std::to_string(episode) + ".mp4"));
  sim::VideoRecorder* recorder = one_video_ ? run_.get() : video.own_.get();
  video.sim_ = robot.sim;
  // Right after the episode's reset: its first frame, then one per video period.
  options.after_reset = [recorder, &s = *robot.sim] {
    const int period =
        std::max(1, static_cast<int>(std::lround(1.0 / (sim::VideoConfig{}.fps * s.world().dt()))));
    recorder->Capture(s.world(), s.renderer());
    s.SetStepCallback([recorder, &s] { recorder->Capture(s.world(), s.renderer()); }, period);
  };
}

void RunVideo::Finish() {
  if (run_) {
    run_->Close();
    std::printf("video: %s (%d frames)\n", path_.c_str(), run_->frames());
  } else if (!path_.empty()) {
    std::printf("videos: %s/\n", path_.c_str());
  }
}

#else

void EpisodeVideo::Close() {}

RunVideo::RunVideo(const std::string& path) : path_(path) {
  if (!path.empty())
    throw std::invalid_argument("--video: this rarbot-deploy was built without the simulator");
}

void RunVideo::Start(const OpenedRobot&, int, runtime::JudgedEpisodeOptions&, EpisodeVideo&) {}

void RunVideo::Finish() {}

#endif

}  // namespace rarbot::deploy
