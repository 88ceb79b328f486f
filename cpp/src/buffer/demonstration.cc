// BufferError and Demonstration::Validate: the checks every demonstration passes before it is
// written and after it is read (the same checks as rarbot.buffer.Demonstration.validate).
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "rarbot/buffer.h"
#include "rarbot/buffer_schema.h"

namespace rarbot {

using Kind = BufferError::Kind;

BufferError::BufferError(Kind kind, std::string file, std::string field, std::string expected,
                         std::string got)
    : std::runtime_error(file + ": " + field + ": expected " + expected + ", got " + got),
      kind_(kind),
      file_(std::move(file)),
      field_(std::move(field)),
      expected_(std::move(expected)),
      got_(std::move(got)) {}

namespace {
std::string Str(std::string_view s) { return std::string(s); }

void CheckSize(const std::string& src, std::string_view field, size_t got, size_t want,
               const std::string& shape) {
  if (got != want)
    throw BufferError(Kind::kShape, src, Str(field),
                      shape + " = " + std::to_string(want) + " elements", std::to_string(got));
}

template <typename T>
void CheckFinite(const std::string& src, std::string_view field, const T* data, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(static_cast<double>(data[i]))) {
      std::ostringstream got;
      got << data[i] << " at flat index " << i;
      throw BufferError(Kind::kInvalid, src, Str(field), "finite values", got.str());
    }
  }
}

void CheckPoses(const std::string& src, std::string_view field, const std::vector<Pose4>& poses) {
  for (size_t i = 0; i < poses.size(); ++i) {
    const Pose4& p = poses[i];
    for (double v : {p.x, p.y, p.z, p.theta}) {
      if (!std::isfinite(v))
        throw BufferError(Kind::kInvalid, src, Str(field), "finite values",
                          std::to_string(v) + " in row " + std::to_string(i));
    }
  }
}
}  // namespace

void Demonstration::Validate(const std::string& src, bool observations) const {
  for (auto [name, value] :
       {std::pair{"object_id", &object_id}, {"object_class", &object_class}, {"task", &task}}) {
    if (value->empty()) throw BufferError(Kind::kInvalid, src, name, "a non-empty string", "\"\"");
  }
  if (std::find(std::begin(schema::kSplits), std::end(schema::kSplits), split) ==
      std::end(schema::kSplits))
    throw BufferError(Kind::kInvalid, src, "split", "one of train, intra, inter",
                      "\"" + split + "\"");
  CheckPoses(src, schema::kBottleneckPose, {bottleneck_pose});
  const int h = bottleneck.height, w = bottleneck.width;
  if (h < 1 || w < 1)
    throw BufferError(Kind::kShape, src, Str(schema::kBottleneckRgb), "an image of at least 1x1",
                      std::to_string(h) + "x" + std::to_string(w));
  const size_t pixels = static_cast<size_t>(h) * static_cast<size_t>(w);
  const std::string hw = std::to_string(h) + "x" + std::to_string(w);
  CheckSize(src, schema::kBottleneckRgb, bottleneck.rgb.size(), pixels * 3, hw + "x3");
  CheckSize(src, schema::kBottleneckDepth, bottleneck.depth.size(), pixels, hw);
  CheckFinite(src, schema::kBottleneckDepth, bottleneck.depth.data(), bottleneck.depth.size());

  const size_t n = obs_pose.size();
  if (observations && n < 1)
    throw BufferError(Kind::kShape, src, Str(schema::kObsPose), "I >= 1 observations", "0");
  if (!observations && (n != 0 || !obs_rgb.empty() || !obs_depth.empty() || !obs_label.empty()))
    throw BufferError(Kind::kShape, src, Str(schema::kObs), "no observations (loaded without them)",
                      std::to_string(n));
  const std::string i = "I=" + std::to_string(n);
  CheckSize(src, schema::kObsLabel, obs_label.size(), n, i);
  CheckSize(src, schema::kObsRgb, obs_rgb.size(), n * pixels * 3, i + "x" + hw + "x3");
  CheckSize(src, schema::kObsDepth, obs_depth.size(), n * pixels, i + "x" + hw);
  CheckFinite(src, schema::kObsDepth, obs_depth.data(), obs_depth.size());
  CheckPoses(src, schema::kObsPose, obs_pose);
  CheckPoses(src, schema::kObsLabel, obs_label);

  const size_t t = traj_twist.size();
  if (t < 1)
    throw BufferError(Kind::kShape, src, Str(schema::kTrajTwist), "T >= 1 replay steps", "0");
  CheckSize(src, schema::kTrajGripper, traj_gripper.size(), t, "T=" + std::to_string(t));
  for (size_t k = 0; k < t; ++k) {
    const Twist& tw = traj_twist[k];
    if (!tw.v.allFinite() || !tw.w.allFinite())
      throw BufferError(Kind::kInvalid, src, Str(schema::kTrajTwist), "finite values",
                        "non-finite in row " + std::to_string(k));
    const double g = traj_gripper[k];
    if (!std::isfinite(g) || g < 0.0 || g > 1.0)
      throw BufferError(Kind::kInvalid, src, Str(schema::kTrajGripper), "values in [0, 1]",
                        std::to_string(g) + " in row " + std::to_string(k));
  }
  if (has_frames()) {
    if (!observations)
      throw BufferError(Kind::kShape, src, Str(schema::kTrajRgb),
                        "no frames (loaded without observations)",
                        std::to_string(traj_rgb.size()) + " values");
    const std::string thw = "T=" + std::to_string(t) + "x" + hw;
    CheckSize(src, schema::kTrajRgb, traj_rgb.size(), t * pixels * 3, thw + "x3");
    CheckSize(src, schema::kTrajDepth, traj_depth.size(), t * pixels, thw);
    CheckFinite(src, schema::kTrajDepth, traj_depth.data(), traj_depth.size());
  }
  if (has_approach()) {
    const size_t a = approach_twist.size();
    if (a < 1)
      throw BufferError(Kind::kShape, src, Str(schema::kApproachTwist),
                        "A >= 1 approach steps (or no approach)", "0");
    const std::string as = "A=" + std::to_string(a);
    CheckSize(src, schema::kApproachGripper, approach_gripper.size(), a, as);
    for (size_t k = 0; k < a; ++k) {
      const Twist& tw = approach_twist[k];
      if (!tw.v.allFinite() || !tw.w.allFinite())
        throw BufferError(Kind::kInvalid, src, Str(schema::kApproachTwist), "finite values",
                          "non-finite in row " + std::to_string(k));
      const double g = approach_gripper[k];
      if (!std::isfinite(g) || g < 0.0 || g > 1.0)
        throw BufferError(Kind::kInvalid, src, Str(schema::kApproachGripper), "values in [0, 1]",
                          std::to_string(g) + " in row " + std::to_string(k));
    }
    if (observations) {
      // The approach is frame data: it comes with the trajectory's frames (a file with an
      // approach and no trajectory frames could not train the policy past b^W).
      if (!has_frames())
        throw BufferError(Kind::kShape, src, Str(schema::kTrajRgb),
                          "the trajectory's frames beside " + Str(schema::kApproach),
                          "an approach without them");
      const std::string ahw = as + "x" + hw;
      CheckSize(src, schema::kApproachRgb, approach_rgb.size(), a * pixels * 3, ahw + "x3");
      CheckSize(src, schema::kApproachDepth, approach_depth.size(), a * pixels, ahw);
      CheckFinite(src, schema::kApproachDepth, approach_depth.data(), approach_depth.size());
    } else if (!approach_rgb.empty() || !approach_depth.empty()) {
      throw BufferError(Kind::kShape, src, Str(schema::kApproachRgb),
                        "no approach frames (loaded without observations)",
                        std::to_string(approach_rgb.size()) + " values");
    }
  }
  if (!std::isfinite(dt) || dt <= 0.0)
    throw BufferError(Kind::kInvalid, src, Str(schema::kTraj) + "@" + Str(schema::kAttrTrajDt),
                      "a finite dt > 0 seconds", std::to_string(dt));
  nlohmann::json attrs =
      nlohmann::json::parse(attributes_json, nullptr, /*allow_exceptions=*/false);
  if (!attrs.is_object())
    throw BufferError(Kind::kInvalid, src, Str(schema::kAttrAttributesJson), "a JSON object",
                      attributes_json.substr(0, 80));
}

}  // namespace rarbot
