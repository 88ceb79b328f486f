// Recording simulated episodes: wrist and third-person frames side by side into an mp4
// (OpenCV VideoWriter, mp4v) or a directory of PNG frames.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "rarbot/image.h"
#include "rarbot/sim/renderer.h"
#include "rarbot/sim/world.h"

namespace rarbot::sim {

struct VideoConfig {
  double fps = 30.0;
  int panel_height = 240;  // each camera panel is resized to this height
};

// Writes frames made of [wrist RGB | wrist depth (colour-mapped) | third-person RGB]. A path
// ending in ".mp4" / ".avi" gives a video, anything else a directory of frame_%05d.png.
class VideoRecorder {
 public:
  VideoRecorder(const std::filesystem::path& path, VideoConfig config = {});
  ~VideoRecorder();
  VideoRecorder(const VideoRecorder&) = delete;
  VideoRecorder& operator=(const VideoRecorder&) = delete;

  // Renders both cameras of `world` and appends one frame.
  void Capture(World& world, Renderer& renderer);
  // Appends one frame from images already rendered (third may be empty).
  void AddFrame(const RgbdImage& wrist, const RgbdImage& third_person);
  void Close();
  int frames() const { return frames_; }
  const std::filesystem::path& path() const { return path_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::filesystem::path path_;
  VideoConfig config_;
  int frames_ = 0;
};

}  // namespace rarbot::sim
