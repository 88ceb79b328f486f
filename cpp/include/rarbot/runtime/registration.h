// Fine alignment by image registration, after the alignment network has converged (not in the
// paper). Near the bottleneck the network's turn is its weakest output: it reads 0.3-0.6 of a
// small true turn, so Algorithm 2's loop stops 2-5 degrees off (README, "Alignment quality").
// There the live and the bottleneck views differ by a small camera motion, which an
// intensity-based registration measures to a fraction of a pixel: ECC (OpenCV's
// findTransformECC) fits a rigid 2-D warp between the two views, on an image that fuses the
// depth (the object's shape) with the grey level on the object's pixels (its paint; the table's
// texture is left out because the table does not move with the object), and the camera model
// turns that warp into the end-effector displacement d^E. The depth gives d_z directly.
//
// The camera model is the one the simulator and the buffer's wrist_camera_in_yaw_frame describe:
// a pinhole camera looking straight down, image right = E's x, image down = -E's y, its optical
// centre at (camera_x_m, camera_y_m) in E's yaw frame.
#pragma once

#include <string>

#include "rarbot/geometry.h"
#include "rarbot/image.h"

namespace rarbot::runtime {

struct RegistrationConfig {
  bool enabled = false;  // the servo loop refines only when asked to
  // The wrist camera (defaults: the simulator's, sim::WorldConfig; registration_test checks them).
  double fovy_deg = 42.0;
  double camera_x_m = 0.0;
  double camera_y_m = -0.07;
  // Refinement steps after the network's stop, each executed at `gain`; it ends when the
  // registration's displacement is within both stop thresholds.
  int max_iterations = 8;
  double gain = 1.0;
  double stop_translation_m = 1e-3;
  double stop_rotation_rad = 0.0044;  // 0.25 degrees
  // A registration outside these is not trusted: the step is not executed and the pose the
  // network reached is kept. The servo loop's refinement as a whole stays within them of where
  // the network stopped. With 3 pyramid levels ECC converges from ~3 cm and ~25 degrees off
  // (the trained networks stop the mug 12-17 mm and 9-15 degrees off); beyond, it can lock the
  // mug's body with its handle elsewhere.
  double min_correlation = 0.5;
  double max_translation_m = 0.04;
  double max_rotation_rad = 0.45;  // 26 degrees
  // ECC: coarse-to-fine over this many pyramid levels (halving), each up to ecc_iterations.
  int pyramid_levels = 3;
  int ecc_iterations = 100;
  double ecc_epsilon = 1e-6;
  int gaussian_filter_size = 5;  // odd, pixels (findTransformECC's gaussFiltSize)
  // Weight of the object's grey level against its height above the table (1 = 5 cm of height).
  double grey_weight = 1.0;
};

// Throws std::invalid_argument naming the field.
void ValidateRegistrationConfig(const RegistrationConfig& config);

struct Registration {
  bool ok = false;
  Pose4 displacement;        // d^E from the live view to the goal view (yaw frame of the live pose)
  double correlation = 0.0;  // ECC's enhanced correlation coefficient at the solution, in [-1, 1]
  std::string reason;        // why not ok
};

// Registers `live` to `goal` (same size, HWC uint8 RGB + metric depth). `rotate` false fits a
// translation only: for an object that looks the same turned by any angle (rotational symmetry 0),
// whose turn no image can show. ok is false, with the reason, when ECC does not converge, the
// correlation is under min_correlation, or the displacement is outside max_translation_m /
// max_rotation_rad. Throws std::invalid_argument for images of different sizes, and for images
// that are not observations (CheckObservation: buffer sizes, finite depths >= 0).
Registration RegisterToGoal(const RgbdImage& live, const RgbdImage& goal,
                            const RegistrationConfig& config, bool rotate = true);

}  // namespace rarbot::runtime
