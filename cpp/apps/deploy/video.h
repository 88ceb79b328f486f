// rarbot-deploy --video: the simulator's episodes recorded as MP4 ([wrist RGB | wrist depth |
// third-person] at 30 fps of simulated time). PATH.mp4 (or .avi) gets every episode in sequence;
// any other PATH is a directory with one <label>_<episode>.mp4 per episode. Only a simulator in
// process can be recorded; a build without the simulator refuses --video.
#pragma once

#include <memory>
#include <string>

#include "deploy/robots.h"
#include "rarbot/runtime/judged_episode.h"

#if defined(RARBOT_HAS_sim)
#include "rarbot/sim/video.h"
#endif

namespace rarbot::deploy {

// The recording of one episode: hooked into the simulator's physics from the scene's reset on,
// unhooked (and its own file closed) by Close() or the destructor.
class EpisodeVideo {
 public:
  EpisodeVideo() = default;
  EpisodeVideo(EpisodeVideo&&) = delete;  // the step callback refers to this episode's recorder
  ~EpisodeVideo() {
    try {
      Close();
    } catch (...) {  // the file's end is lost; the run goes on
    }
  }
  void Close();

 private:
  friend class RunVideo;
#if defined(RARBOT_HAS_sim)
  std::unique_ptr<sim::VideoRecorder> own_;  // the directory form: this episode's file
  sim::SimRobot* sim_ = nullptr;             // hooked robot, or nullptr
#endif
};

class RunVideo {
 public:
  // `path`: --video (empty: no recording). Creates the directory or opens the one video.
  explicit RunVideo(const std::string& path);
  // Hooks this episode's recording into `options.after_reset` (nothing for a robot that is not
  // a simulator in process). `episode`: the episode's number on this robot, for its file name.
  void Start(const OpenedRobot& robot, int episode, runtime::JudgedEpisodeOptions& options,
             EpisodeVideo& video);
  // After the run: closes the one video and says where the recordings are.
  void Finish();

 private:
  std::string path_;
#if defined(RARBOT_HAS_sim)
  bool one_video_ = false;
  std::unique_ptr<sim::VideoRecorder> run_;  // PATH.mp4: the whole run
#endif
};

}  // namespace rarbot::deploy
