#include "rarbot/runtime/object_height.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>

#include "rarbot/robot.h"

namespace rarbot::runtime {
namespace {
constexpr float kBinM = 1e-3f;
}  // namespace

float TableDepth(const std::vector<float>& depth) {
  const auto [lo_it, hi_it] = std::minmax_element(depth.begin(), depth.end());
  const float lo = *lo_it, hi = *hi_it;
  const std::size_t bins =
      std::min<std::size_t>(static_cast<std::size_t>((hi - lo) / kBinM) + 1, std::size_t{1} << 20);
  std::vector<int> count(bins, 0);
  for (float d : depth) ++count[std::min(bins - 1, static_cast<std::size_t>((d - lo) / kBinM))];
  const auto best = std::max_element(count.begin(), count.end()) - count.begin();
  return lo + (static_cast<float>(best) + 0.5f) * kBinM;
}

std::optional<ObjectTop> FindObjectTop(const RgbdImage& image, const ObjectTopConfig& config) {
  auto field = [](bool ok, const char* name, double v, const char* expected) {
    if (!ok)
      throw std::invalid_argument(std::string("ObjectTopConfig.") + name + " = " +
                                  std::to_string(v) + " (expected " + expected + ")");
  };
  field(config.min_above_table_m > 0 && std::isfinite(config.min_above_table_m),
        "min_above_table_m", config.min_above_table_m, "> 0, finite");
  field(config.percentile >= 0 && config.percentile <= 1, "percentile", config.percentile,
        "in [0, 1]");
  field(config.min_pixels >= 1, "min_pixels", config.min_pixels, ">= 1");
  CheckObservation(image, "FindObjectTop");
  ObjectTop top;
  top.table_depth_m = TableDepth(image.depth);
  // Depth 0 is "no return" on a real sensor (CheckObservation admits it): never the object.
  const float nearer = top.table_depth_m - static_cast<float>(config.min_above_table_m);
  std::vector<float> object;
  for (float d : image.depth)
    if (d > 0 && d < nearer) object.push_back(d);
  top.pixels = static_cast<int>(object.size());
  if (top.pixels < config.min_pixels) return std::nullopt;
  const auto k = static_cast<std::ptrdiff_t>(
      std::min<double>(std::floor(config.percentile * static_cast<double>(object.size())),
                       static_cast<double>(object.size() - 1)));
  std::nth_element(object.begin(), object.begin() + k, object.end());
  top.top_depth_m = object[static_cast<std::size_t>(k)];
  return top;
}

}  // namespace rarbot::runtime
