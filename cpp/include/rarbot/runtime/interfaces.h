// The runtime's narrow interfaces to the networks, so the servo loop and replay do not depend on
// how a model is loaded (TorchScript through LibTorch in deployment, an analytic model in tests).
#pragma once

#include <span>
#include <string>

#include "rarbot/geometry.h"
#include "rarbot/image.h"

namespace rarbot::runtime {

// f_theta of Algorithm 2: the yaw-frame displacement d^E that aligns the live view with the
// goal (bottleneck) view. Metres and radians.
class AlignmentPredictor {
 public:
  virtual ~AlignmentPredictor() = default;
  // A non-goal-conditioned aligner (GoalConditioned() false, BC-GUAPO's) is given an empty
  // goal (RgbdImage{}) and predicts the displacement to the bottleneck from the live view alone.
  virtual Pose4 Predict(const RgbdImage& live, const RgbdImage& goal) = 0;
  // Whether Predict needs the goal (the retrieved bottleneck): false for an aligner trained on
  // one task's observations without a goal (the manifest's goal_conditioned).
  virtual bool GoalConditioned() const { return true; }
  virtual int ImageHeight() const = 0;
  virtual int ImageWidth() const = 0;
  virtual std::string Name() const = 0;
};

// The retrieval encoder: an observation to a feature vector of Dim() floats (L2-normalised).
class Encoder {
 public:
  virtual ~Encoder() = default;
  virtual int Dim() const = 0;
  virtual void Encode(const RgbdImage& image, std::span<float> out) = 0;
  virtual int ImageHeight() const = 0;
  virtual int ImageWidth() const = 0;
  virtual std::string EncoderName() const = 0;
  virtual std::string WeightsHash() const = 0;
};

}  // namespace rarbot::runtime
