// VideoRecorder: mp4 (read back with OpenCV) and PNG frame directories.
#include "rarbot/sim/video.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "sim_test_objects.h"
#include "test_support.h"

namespace rarbot::sim {
namespace {

TEST(Video, WritesAnMp4ThatReadsBack) {
  rarbot::testing::TempDir dir;
  World world(testing::TestBox());
  world.Reset(0);
  Renderer renderer(world, GlBackend::kEgl);
  const auto path = dir.path() / "episode.mp4";
  {
    VideoRecorder video(path);
    for (int i = 0; i < 5; ++i) {
      world.Step(20);
      video.Capture(world, renderer);
    }
    EXPECT_EQ(video.frames(), 5);
  }
  cv::VideoCapture cap(path.string());
  ASSERT_TRUE(cap.isOpened());
  int frames = 0;
  cv::Mat frame;
  while (cap.read(frame)) {
    ++frames;
    EXPECT_EQ(frame.rows, 240);
    EXPECT_EQ(frame.cols, 240 + 240 + 320);  // wrist RGB | wrist depth | third person
  }
  EXPECT_EQ(frames, 5);
}

TEST(Video, WritesPngFrames) {
  rarbot::testing::TempDir dir;
  World world(testing::TestBox());
  world.Reset(1);
  Renderer renderer(world, GlBackend::kEgl);
  VideoRecorder video(dir.path() / "frames");
  video.Capture(world, renderer);
  video.Capture(world, renderer);
  const cv::Mat png = cv::imread((dir.path() / "frames" / "frame_00001.png").string());
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.rows, 240);
  if (const char* keep = std::getenv("RARBOT_KEEP_PICTURES")) {
    cv::imwrite(std::string(keep) + "/sim_views.png", png);
  }
}

}  // namespace
}  // namespace rarbot::sim
