#include "rarbot/runtime/registration.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <stdexcept>
#include <vector>

#include "rarbot/robot.h"
#include "rarbot/runtime/object_height.h"

namespace rarbot::runtime {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr float kAboveTableM = 5e-3f;   // a pixel nearer than the table by this is the object's
constexpr float kObjectDepthM = 1e-2f;  // pixels this far above the table give the object's depth
constexpr float kHeightScaleM = 0.05f;  // height above the table mapped to 1 in the fused image
constexpr int kMinObjectPixels = 20;
constexpr int kMinPyramidSide = 16;

// The depth that converts the warp's pixels into metres: the median over the object's pixels
// (the registration aligns the object), the table's when the object shows too few.
float ObjectDepth(const std::vector<float>& depth, float table) {
  std::vector<float> object;
  for (float d : depth)
    if (d < table - kObjectDepthM) object.push_back(d);
  if (static_cast<int>(object.size()) < kMinObjectPixels) return table;
  auto mid = object.begin() + static_cast<std::ptrdiff_t>(object.size() / 2);
  std::nth_element(object.begin(), mid, object.end());
  return *mid;
}

// One channel for ECC: the height above the table (clipped below it, so the floor beyond the
// table's edge is table) plus, on the object's pixels only, the grey level.
cv::Mat Fused(const RgbdImage& im, float table, double grey_weight) {
  const cv::Mat rgb(im.height, im.width, CV_8UC3, const_cast<std::uint8_t*>(im.rgb.data()));
  cv::Mat grey;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  cv::Mat out(im.height, im.width, CV_32F);
  for (int r = 0; r < im.height; ++r) {
    const std::uint8_t* g = grey.ptr<std::uint8_t>(r);
    float* o = out.ptr<float>(r);
    for (int c = 0; c < im.width; ++c) {
      const float d =
          std::min(im.depth[static_cast<std::size_t>(r) * im.width + c], table + kAboveTableM);
      const float height = std::clamp((table - d) / kHeightScaleM, -0.1f, 1.0f);
      const bool object = d < table - kAboveTableM;
      o[c] = height + (object ? static_cast<float>(grey_weight) * g[c] / 255.0f : 0.0f);
    }
  }
  return out;
}

// A warp fitted at 1/s of the resolution, in full-resolution pixels (and back): pixel centres
// map as x_full = s x_small + (s - 1) / 2 under INTER_AREA.
cv::Mat ScaleWarp(const cv::Mat& w, double s) {
  cv::Mat out = w.clone();
  for (int i = 0; i < 2; ++i) {
    const double ones = w.at<float>(i, 0) + w.at<float>(i, 1);  // (A 1)_i
    out.at<float>(i, 2) = static_cast<float>(s * w.at<float>(i, 2) + (s - 1) / 2 * (1 - ones));
  }
  return out;
}

Registration Fail(std::string reason, double correlation = 0.0) {
  Registration r;
  r.reason = std::move(reason);
  r.correlation = correlation;
  return r;
}

}  // namespace

void ValidateRegistrationConfig(const RegistrationConfig& c) {
  auto check = [](bool ok, const char* field, double v, const char* expected) {
    if (!ok)
      throw std::invalid_argument(std::string("RegistrationConfig.") + field + " = " +
                                  std::to_string(v) + " (expected " + expected + ")");
  };
  check(c.fovy_deg > 0 && c.fovy_deg < 180, "fovy_deg", c.fovy_deg, "in (0, 180)");
  check(std::isfinite(c.camera_x_m), "camera_x_m", c.camera_x_m, "finite");
  check(std::isfinite(c.camera_y_m), "camera_y_m", c.camera_y_m, "finite");
  check(c.max_iterations >= 1, "max_iterations", c.max_iterations, ">= 1");
  check(c.gain > 0 && c.gain <= 1.0, "gain", c.gain, "in (0, 1]");
  check(c.stop_translation_m > 0, "stop_translation_m", c.stop_translation_m, "> 0");
  check(c.stop_rotation_rad > 0, "stop_rotation_rad", c.stop_rotation_rad, "> 0");
  check(c.min_correlation >= -1 && c.min_correlation < 1, "min_correlation", c.min_correlation,
        "in [-1, 1)");
  check(c.max_translation_m > 0, "max_translation_m", c.max_translation_m, "> 0");
  check(c.max_rotation_rad > 0, "max_rotation_rad", c.max_rotation_rad, "> 0");
  check(c.pyramid_levels >= 1 && c.pyramid_levels <= 4, "pyramid_levels", c.pyramid_levels,
        "in [1, 4]");
  check(c.ecc_iterations >= 1, "ecc_iterations", c.ecc_iterations, ">= 1");
  check(c.ecc_epsilon > 0, "ecc_epsilon", c.ecc_epsilon, "> 0");
  check(c.gaussian_filter_size >= 1 && c.gaussian_filter_size % 2 == 1, "gaussian_filter_size",
        c.gaussian_filter_size, "odd and >= 1");
  check(c.grey_weight >= 0 && std::isfinite(c.grey_weight), "grey_weight", c.grey_weight,
        ">= 0 and finite");
}

Registration RegisterToGoal(const RgbdImage& live, const RgbdImage& goal,
                            const RegistrationConfig& config, bool rotate) {
  ValidateRegistrationConfig(config);
  CheckObservation(live, "RegisterToGoal: live image");  // finite depths >= 0 from here on
  CheckObservation(goal, "RegisterToGoal: goal image");
  if (live.height != goal.height || live.width != goal.width)
    throw std::invalid_argument("RegisterToGoal: live image " + std::to_string(live.height) + "x" +
                                std::to_string(live.width) + " and goal image " +
                                std::to_string(goal.height) + "x" + std::to_string(goal.width) +
                                " differ (expected the same size)");
  const int h = goal.height;
  const int w = goal.width;
  if (std::min(h, w) >> (config.pyramid_levels - 1) < kMinPyramidSide)
    throw std::invalid_argument(
        "RegisterToGoal: " + std::to_string(h) + "x" + std::to_string(w) +
        " images are too small for pyramid_levels = " + std::to_string(config.pyramid_levels) +
        " (expected >= " + std::to_string(kMinPyramidSide) + " px at the coarsest)");
  const float table = TableDepth(goal.depth);
  const cv::Mat live_f = Fused(live, table, config.grey_weight);
  const cv::Mat goal_f = Fused(goal, table, config.grey_weight);

  // x_live = W x_goal (findTransformECC's convention: the input warped by W matches the template)
  cv::Mat warp = cv::Mat::eye(2, 3, CV_32F);
  double cc = 0.0;
  const int motion = rotate ? cv::MOTION_EUCLIDEAN : cv::MOTION_TRANSLATION;
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                  config.ecc_iterations, config.ecc_epsilon);
  for (int level = config.pyramid_levels - 1; level >= 0; --level) {
    const double s = static_cast<double>(1 << level);
    cv::Mat l = live_f, g = goal_f;
    if (level > 0) {
      cv::resize(live_f, l, cv::Size(w >> level, h >> level), 0, 0, cv::INTER_AREA);
      cv::resize(goal_f, g, cv::Size(w >> level, h >> level), 0, 0, cv::INTER_AREA);
    }
    cv::Mat wl = ScaleWarp(warp, 1.0 / s);
    try {
      cc = cv::findTransformECC(g, l, wl, motion, criteria, cv::noArray(),
                                config.gaussian_filter_size);
    } catch (const cv::Exception& e) {
      return Fail("ECC did not converge at pyramid level " + std::to_string(level) + ": " + e.msg);
    }
    warp = ScaleWarp(wl, s);
  }
  if (!std::isfinite(cc) || cc < config.min_correlation)
    return Fail("correlation " + std::to_string(cc) + " < min_correlation " +
                    std::to_string(config.min_correlation),
                cc);

  // Centred pixel coordinates m = x - c: m_live = A m_goal + tc, so m_goal = A^T m_live + t_goal.
  const Eigen::Matrix2d A{{warp.at<float>(0, 0), warp.at<float>(0, 1)},
                          {warp.at<float>(1, 0), warp.at<float>(1, 1)}};
  const Eigen::Vector2d t{warp.at<float>(0, 2), warp.at<float>(1, 2)};
  const Eigen::Vector2d c{(w - 1) / 2.0, (h - 1) / 2.0};
  const Eigen::Vector2d tc = A * c + t - c;
  const Eigen::Vector2d t_goal = -A.transpose() * tc;
  // A^T is the image rotation from live to goal: with image down = -E's y, the pixel rotation
  // by phi is the camera's turn about its axis by phi in E (S R(phi) S = R(-phi), twice).
  const double phi = std::atan2(A(0, 1), A(0, 0));
  const Eigen::Rotation2Dd R(phi);
  // A point seen at m from a camera at height Z above it sits at S m Z / f in the camera's
  // yaw-aligned frame, S = diag(1, -1). The goal camera is at (d_xy + R o) in the live yaw frame,
  // the live one at o; equating the point's position gives d_xy = o - R o - R S t_goal Z / f.
  const double f = (h / 2.0) / std::tan(config.fovy_deg * kPi / 360.0);
  const double Z = ObjectDepth(goal.depth, table);
  const Eigen::Vector2d o{config.camera_x_m, config.camera_y_m};
  const Eigen::Vector2d St{t_goal.x(), -t_goal.y()};
  const Eigen::Vector2d d_xy = o - R * o - R * St * (Z / f);

  // d_z: the goal's depth minus the live depth resampled at the goal's pixels (a vertical camera
  // motion shifts every depth by it), the median over the pixels both see (NaN: outside the live
  // view).
  const cv::Mat live_depth(h, w, CV_32F, const_cast<float*>(live.depth.data()));
  cv::Mat resampled;
  cv::warpAffine(live_depth, resampled, warp, live_depth.size(),
                 cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT,
                 cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  std::vector<float> dz;
  dz.reserve(goal.depth.size());
  for (int r = 0; r < h; ++r) {
    const float* l = resampled.ptr<float>(r);
    for (int col = 0; col < w; ++col) {
      if (std::isfinite(l[col]))
        dz.push_back(goal.depth[static_cast<std::size_t>(r) * w + col] - l[col]);
    }
  }
  if (dz.empty()) return Fail("the registered views share no pixel", cc);
  auto mid = dz.begin() + static_cast<std::ptrdiff_t>(dz.size() / 2);
  std::nth_element(dz.begin(), mid, dz.end());

  Registration out;
  out.correlation = cc;
  out.displacement = {d_xy.x(), d_xy.y(), static_cast<double>(*mid), phi};
  const double n = out.displacement.Translation().norm();
  if (!IsFinite(out.displacement)) return Fail("the displacement is not finite", cc);
  if (n > config.max_translation_m || std::abs(phi) > config.max_rotation_rad)
    return Fail("displacement " + ToString(out.displacement) +
                    " is outside max_translation_m / max_rotation_rad (" +
                    std::to_string(config.max_translation_m) + " m, " +
                    std::to_string(config.max_rotation_rad) + " rad): outside ECC's basin",
                cc);
  out.ok = true;
  return out;
}

}  // namespace rarbot::runtime
