// Episode videos: [wrist RGB | wrist depth | third-person RGB] per frame, via OpenCV.
#include "rarbot/sim/video.h"

#include <algorithm>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <stdexcept>
#include <vector>

namespace rarbot::sim {
namespace {

bool IsVideoPath(const std::filesystem::path& p) {
  const auto ext = p.extension().string();
  return ext == ".mp4" || ext == ".avi" || ext == ".MP4";
}

cv::Mat ToBgr(const RgbdImage& im) {
  cv::Mat rgb(im.height, im.width, CV_8UC3, const_cast<std::uint8_t*>(im.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

// Depth colour-mapped over the range that occurs on the tabletop (0.05 m to 1.0 m).
cv::Mat DepthToBgr(const RgbdImage& im) {
  cv::Mat depth(im.height, im.width, CV_32FC1, const_cast<float*>(im.depth.data()));
  cv::Mat scaled;
  depth.convertTo(scaled, CV_8UC1, -255.0 / 0.95, 255.0 * 1.0 / 0.95);
  cv::Mat bgr;
  cv::applyColorMap(scaled, bgr, cv::COLORMAP_VIRIDIS);
  return bgr;
}

cv::Mat Resized(const cv::Mat& m, int height) {
  if (m.rows == height) return m;
  cv::Mat out;
  const int width =
      std::max(1, static_cast<int>(std::lround(m.cols * static_cast<double>(height) / m.rows)));
  cv::resize(m, out, cv::Size(width, height), 0, 0,
             m.rows < height ? cv::INTER_NEAREST : cv::INTER_AREA);
  return out;
}

}  // namespace

struct VideoRecorder::Impl {
  cv::VideoWriter writer;
  bool video = false;
  cv::Size size;
};

VideoRecorder::VideoRecorder(const std::filesystem::path& path, VideoConfig config)
    : impl_(std::make_unique<Impl>()), path_(path), config_(config) {
  impl_->video = IsVideoPath(path);
  if (config_.fps <= 0 || config_.panel_height <= 0)
    throw std::invalid_argument("sim::VideoRecorder: fps and panel_height must be > 0");
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  if (!impl_->video) std::filesystem::create_directories(path);
}

VideoRecorder::~VideoRecorder() {
  try {
    Close();
  } catch (...) {
  }
}

void VideoRecorder::Capture(World& world, Renderer& renderer) {
  const RgbdImage wrist = renderer.RenderWrist(world);
  const RgbdImage third = renderer.RenderThirdPerson(world);
  AddFrame(wrist, third);
}

void VideoRecorder::AddFrame(const RgbdImage& wrist, const RgbdImage& third_person) {
  std::vector<cv::Mat> panels{Resized(ToBgr(wrist), config_.panel_height),
                              Resized(DepthToBgr(wrist), config_.panel_height)};
  if (!third_person.empty()) panels.push_back(Resized(ToBgr(third_person), config_.panel_height));
  cv::Mat frame;
  cv::hconcat(panels, frame);
  if (impl_->video) {
    if (!impl_->writer.isOpened()) {
      impl_->size = frame.size();
      impl_->writer.open(path_.string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), config_.fps,
                         impl_->size);
      if (!impl_->writer.isOpened())
        throw std::runtime_error(
            "sim::VideoRecorder: OpenCV cannot open '" + path_.string() +
            "' for writing with the mp4v codec; use a directory path for PNG frames");
    }
    if (frame.size() != impl_->size) cv::resize(frame, frame, impl_->size);
    impl_->writer.write(frame);
  } else {
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%05d.png", frames_);
    const auto file = path_ / name;
    if (!cv::imwrite(file.string(), frame))
      throw std::runtime_error("sim::VideoRecorder: cannot write '" + file.string() + "'");
  }
  ++frames_;
}

void VideoRecorder::Close() {
  if (impl_ && impl_->writer.isOpened()) impl_->writer.release();
}

}  // namespace rarbot::sim
