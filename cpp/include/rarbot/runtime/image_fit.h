// A real camera is not 128x128: FitObservation turns a driver's RGB-D image into the model's
// size, centre-cropping to the target aspect ratio then resizing, and carries the pinhole model
// along (the crop moves the principal point, the resize scales focal lengths and principal
// point), so the registration refinement still sees the camera it measures with.
#pragma once

#include <optional>

#include "rarbot/image.h"
#include "rarbot/robot.h"

namespace rarbot::runtime {

struct FittedObservation {
  RgbdImage image;
  std::optional<CameraModel> camera;  // the input's model at the output size, when given
};

// RGB resized with area averaging (INTER_AREA; linear when enlarging), depth with nearest
// neighbour so that no depth is invented between an object's edge and the table behind it.
// An image already of the target size is returned as is. Throws std::invalid_argument naming
// the field for a target size <= 0, an inconsistent image, or a camera of another size.
FittedObservation FitObservation(const RgbdImage& image, const std::optional<CameraModel>& camera,
                                 int height, int width);

}  // namespace rarbot::runtime
