#include "rarbot/runtime/image_fit.h"

#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

namespace rarbot::runtime {

FittedObservation FitObservation(const RgbdImage& image, const std::optional<CameraModel>& camera,
                                 int height, int width) {
  if (height <= 0 || width <= 0)
    throw std::invalid_argument("FitObservation: target size " + std::to_string(height) + "x" +
                                std::to_string(width) + " (expected > 0)");
  CheckObservation(image, "FitObservation: image");
  if (camera) {
    ValidateCameraModel(*camera, "FitObservation");
    if (camera->height != image.height || camera->width != image.width)
      throw std::invalid_argument("FitObservation: camera model is for " +
                                  std::to_string(camera->height) + "x" +
                                  std::to_string(camera->width) + " images, the image is " +
                                  std::to_string(image.height) + "x" + std::to_string(image.width));
  }
  if (image.height == height && image.width == width) return {image, camera};

  // The largest centred window of the target aspect ratio.
  const double target_aspect = static_cast<double>(width) / height;
  int crop_w = image.width, crop_h = image.height;
  if (static_cast<double>(image.width) / image.height > target_aspect) {
    crop_w = static_cast<int>(std::lround(image.height * target_aspect));
  } else {
    crop_h = static_cast<int>(std::lround(image.width / target_aspect));
  }
  const int x0 = (image.width - crop_w) / 2, y0 = (image.height - crop_h) / 2;
  const cv::Rect window(x0, y0, crop_w, crop_h);

  const cv::Mat rgb(image.height, image.width, CV_8UC3,
                    const_cast<std::uint8_t*>(image.rgb.data()));
  const cv::Mat depth(image.height, image.width, CV_32FC1, const_cast<float*>(image.depth.data()));
  FittedObservation out{RgbdImage(height, width), std::nullopt};
  cv::Mat rgb_out(height, width, CV_8UC3, out.image.rgb.data());
  cv::Mat depth_out(height, width, CV_32FC1, out.image.depth.data());
  const bool shrinking = crop_w >= width && crop_h >= height;
  cv::resize(rgb(window), rgb_out, rgb_out.size(), 0, 0,
             shrinking ? cv::INTER_AREA : cv::INTER_LINEAR);
  cv::resize(depth(window), depth_out, depth_out.size(), 0, 0, cv::INTER_NEAREST);

  if (camera) {
    // Continuous pixel coordinates (0 at the first pixel's outer edge, as FromFovy's cx = w/2):
    // x in the input is (x - x0) * s in the output.
    const double sx = static_cast<double>(width) / crop_w,
                 sy = static_cast<double>(height) / crop_h;
    CameraModel c = *camera;
    c.height = height;
    c.width = width;
    c.fx = camera->fx * sx;
    c.fy = camera->fy * sy;
    c.cx = (camera->cx - x0) * sx;
    c.cy = (camera->cy - y0) * sy;
    out.camera = c;
  }
  return out;
}

}  // namespace rarbot::runtime
