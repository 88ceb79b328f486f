// An RGB-D observation from the wrist camera: uint8 RGB, HWC, row 0 at the top, and metric
// depth (float32 metres along the optical axis), both height x width.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace rarbot {

struct RgbdImage {
  int height = 0;
  int width = 0;
  std::vector<std::uint8_t> rgb;  // height * width * 3
  std::vector<float> depth;       // height * width

  RgbdImage() = default;
  RgbdImage(int h, int w)
      : height(h),
        width(w),
        rgb(static_cast<size_t>(h) * w * 3),
        depth(static_cast<size_t>(h) * w) {}
  bool empty() const { return height == 0 || width == 0; }
};

// Pinhole intrinsics in pixels.
struct CameraIntrinsics {
  int height = 128;
  int width = 128;
  double fovy_deg = 42.0;  // vertical field of view, near a RealSense D435's colour camera
};

}  // namespace rarbot
