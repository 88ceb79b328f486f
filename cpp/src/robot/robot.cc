// Helpers shared by every Robot driver: result formatting and input checks, so that each
// driver (simulator, real arm, Python trampoline) rejects bad commands the same way.
#include "rarbot/robot.h"

#include <algorithm>
#include <cmath>
#include <numbers>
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

double CameraModel::FovyDeg() const {
  return fy > 0 ? 2.0 * std::atan(0.5 * height / fy) * 180.0 / std::numbers::pi : 0.0;
}

CameraModel CameraModel::FromFovy(int height, int width, double fovy_deg, double offset_x_m,
                                  double offset_y_m) {
  CameraModel c;
  c.height = height;
  c.width = width;
  c.fy = 0.5 * height / std::tan(0.5 * fovy_deg * std::numbers::pi / 180.0);
  c.fx = c.fy;
  c.cx = 0.5 * width;
  c.cy = 0.5 * height;
  c.offset_x_m = offset_x_m;
  c.offset_y_m = offset_y_m;
  return c;
}

void ValidateCameraModel(const CameraModel& c, std::string_view source) {
  auto fail = [&](const char* field, const std::string& got, const char* expected) {
    throw std::invalid_argument(std::string(source) + ": camera." + field + " = " + got +
                                " (expected " + expected + ")");
  };
  if (c.height <= 0) fail("height", std::to_string(c.height), "> 0 pixels");
  if (c.width <= 0) fail("width", std::to_string(c.width), "> 0 pixels");
  if (!(std::isfinite(c.fx) && c.fx > 0)) fail("fx", std::to_string(c.fx), "> 0 pixels");
  if (!(std::isfinite(c.fy) && c.fy > 0)) fail("fy", std::to_string(c.fy), "> 0 pixels");
  if (!std::isfinite(c.cx)) fail("cx", std::to_string(c.cx), "a finite pixel coordinate");
  if (!std::isfinite(c.cy)) fail("cy", std::to_string(c.cy), "a finite pixel coordinate");
  if (!std::isfinite(c.offset_x_m) || !std::isfinite(c.offset_y_m))
    fail("offset", std::to_string(c.offset_x_m) + ", " + std::to_string(c.offset_y_m),
         "finite metres");
}

bool RobotInfo::Has(std::string_view capability) const {
  return std::find(capabilities.begin(), capabilities.end(), capability) != capabilities.end();
}

}  // namespace rarbot
