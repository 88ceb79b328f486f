// The object's top in a wrist view, from the depth image alone (no camera model): the camera
// looks straight down at the bottleneck, so the table is the view's most common depth and the
// object is what stands above it. Alignment's height step (AlignConfig::height) compares the
// live view's top with the bottleneck view's: an unseen object shorter or taller than the
// retrieved demonstration's is then approached from the same distance above its own top.
#pragma once

#include <optional>
#include <vector>

#include "rarbot/image.h"

namespace rarbot::runtime {

// The table's depth: the most common one, in 1 mm bins (the table fills most of the view and is
// perpendicular to the optical axis, so its depth is one value). `depth` finite and non-empty.
float TableDepth(const std::vector<float>& depth);

struct ObjectTop {
  float table_depth_m = 0;  // TableDepth of the view
  float top_depth_m = 0;    // the nearest object surface (a low percentile of the object's depths)
  int pixels = 0;           // pixels above the table by more than min_above_table_m
};

struct ObjectTopConfig {
  double min_above_table_m = 0.005;  // a pixel nearer than the table by this is the object's
  // The top is this percentile of the object's depths: the nearest surface, robust to a few
  // pixels of rim or edge noise.
  double percentile = 0.1;
  int min_pixels = 20;  // fewer object pixels: no object in view
};

// The object's top in `image` (an observation: CheckObservation), or nullopt when fewer than
// config.min_pixels stand above the table. Throws std::invalid_argument for an image that is not
// an observation and for a config outside its ranges (naming the field).
std::optional<ObjectTop> FindObjectTop(const RgbdImage& image, const ObjectTopConfig& config = {});

}  // namespace rarbot::runtime
