// Helpers shared by every Robot driver: result formatting and input checks, so that each
// driver (simulator, real arm, Python trampoline) rejects bad commands the same way.
#include "rarbot/robot.h"

#include <cmath>
#include <stdexcept>

namespace rarbot {

std::string ToString(const MoveResult& result) {
  return result.ok ? std::string("ok") : "failed: " + result.reason;
}

MoveResult ValidatePose4(const Pose4& pose, std::string_view what) {
  if (IsFinite(pose)) return MoveResult::Ok();
  return MoveResult::Fail(std::string(what) + ": expected finite x, y, z, theta, got " +
                          ToString(pose));
}

void CheckObservation(const RgbdImage& image, std::string_view source) {
  const std::string where(source);
  if (image.height <= 0 || image.width <= 0) {
    throw std::invalid_argument(
        where + ": expected a non-empty RGB-D image, got height=" + std::to_string(image.height) +
        " width=" + std::to_string(image.width));
  }
  const size_t pixels = static_cast<size_t>(image.height) * static_cast<size_t>(image.width);
  if (image.rgb.size() != pixels * 3) {
    throw std::invalid_argument(where + ": rgb holds " + std::to_string(image.rgb.size()) +
                                " bytes, expected height*width*3 = " + std::to_string(pixels * 3));
  }
  if (image.depth.size() != pixels) {
    throw std::invalid_argument(where + ": depth holds " + std::to_string(image.depth.size()) +
                                " values, expected height*width = " + std::to_string(pixels));
  }
  for (size_t i = 0; i < pixels; ++i) {
    const float d = image.depth[i];
    if (!std::isfinite(d) || d < 0.0f) {
      throw std::invalid_argument(where + ": depth[" + std::to_string(i / image.width) + ", " +
                                  std::to_string(i % image.width) + "] = " + std::to_string(d) +
                                  ", expected a finite distance >= 0 (metres; 0 = no return)");
    }
  }
}

}  // namespace rarbot
