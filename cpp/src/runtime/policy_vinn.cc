// VINN: the k nearest demonstration frames by feature distance, their actions averaged with
// softmax(-distance / temperature) weights.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "rarbot/runtime/policy.h"

namespace rarbot::runtime {

void ValidateVinnConfig(const VinnConfig& c) {
  if (c.k < 1)
    throw std::invalid_argument("VinnConfig.k = " + std::to_string(c.k) + " (expected >= 1)");
  if (!(c.temperature > 0) || !std::isfinite(c.temperature))
    throw std::invalid_argument("VinnConfig.temperature = " + std::to_string(c.temperature) +
                                " (expected a finite value > 0)");
}

VinnPolicy::VinnPolicy(std::shared_ptr<Encoder> encoder, FrameMemory memory, VinnConfig config)
    : encoder_(std::move(encoder)), memory_(std::move(memory)), config_(config) {
  ValidateVinnConfig(config_);
  if (!encoder_) throw std::invalid_argument("VinnPolicy: encoder is null");
  if (!memory_.index || memory_.index->Size() == 0)
    throw std::invalid_argument("VinnPolicy: the frame memory of " + memory_.source +
                                " has no rows (expected a feature per demonstration frame)");
  std::string errors;
  auto size = [](int h, int w) { return std::to_string(h) + "x" + std::to_string(w); };
  if (encoder_->ImageHeight() != memory_.image_height ||
      encoder_->ImageWidth() != memory_.image_width)
    errors += "\n  encoder image_size " + size(encoder_->ImageHeight(), encoder_->ImageWidth()) +
              " != buffer image size " + size(memory_.image_height, memory_.image_width);
  if (encoder_->EncoderName() != memory_.encoder_name)
    errors += "\n  encoder name '" + encoder_->EncoderName() +
              "' != buffer frame features encoder '" + memory_.encoder_name + "'";
  if (encoder_->WeightsHash() != memory_.weights_hash)
    errors += "\n  encoder weights_hash '" + encoder_->WeightsHash() +
              "' != buffer frame features weights_hash '" + memory_.weights_hash + "'";
  if (encoder_->Dim() != memory_.index->Dim())
    errors += "\n  encoder dim " + std::to_string(encoder_->Dim()) +
              " != buffer frame features dim " + std::to_string(memory_.index->Dim());
  if (static_cast<int>(memory_.row_step.size()) != memory_.index->Size())
    errors += "\n  row_step has " + std::to_string(memory_.row_step.size()) + " rows, the index " +
              std::to_string(memory_.index->Size());
  if (!memory_.row_twist.empty() &&
      (static_cast<int>(memory_.row_twist.size()) != memory_.index->Size() ||
       memory_.row_gripper.size() != memory_.row_twist.size()))
    errors += "\n  row_twist / row_gripper have " + std::to_string(memory_.row_twist.size()) +
              " / " + std::to_string(memory_.row_gripper.size()) + " rows, the index " +
              std::to_string(memory_.index->Size());
  if (!errors.empty())
    throw std::invalid_argument("VINN components disagree (buffer " + memory_.source +
                                ", encoder " + encoder_->EncoderName() + "):" + errors);
  if (memory_.demos.empty())
    throw std::invalid_argument("VinnPolicy: " + memory_.source + " has no demonstrations");
  dt_ = memory_.demos.front().trajectory.dt;
  for (const Demo& d : memory_.demos) {
    // One control rate: the averaged actions are velocities held for the same dt.
    if (std::abs(d.trajectory.dt - dt_) > 1e-9) {
      std::ostringstream s;
      s << memory_.source << "/" << d.name << ": trajectory dt " << d.trajectory.dt
        << " s (expected " << dt_ << " s, the first demonstration's: VINN averages velocities)";
      throw std::invalid_argument(s.str());
    }
  }
  query_.resize(static_cast<std::size_t>(encoder_->Dim()));
  hits_.resize(static_cast<std::size_t>(config_.k));
  weights_.resize(static_cast<std::size_t>(config_.k));
}

PolicyAction VinnPolicy::Act(const RgbdImage& observation) {
  encoder_->Encode(observation, query_);
  const int n = memory_.index->Search(query_, config_.k, hits_);
  if (n < 1) throw std::runtime_error("VINN: the index returned no neighbours");
  // Distances of L2-normalised features from their cosine; softmax(-d / T), stabilised by the
  // smallest distance (the weights are unchanged by the shift).
  double* w = weights_.data();  // sized k: no allocation per step
  double d_min = 0, sum = 0;
  for (int i = 0; i < n; ++i) {
    const double cos =
        std::clamp(static_cast<double>(hits_[static_cast<std::size_t>(i)].score), -1.0, 1.0);
    w[i] = std::sqrt(std::max(0.0, 2.0 - 2.0 * cos));
    if (i == 0 || w[i] < d_min) d_min = w[i];
  }
  for (int i = 0; i < n; ++i) {
    w[i] = std::exp(-(w[i] - d_min) / config_.temperature);
    sum += w[i];
  }
  PolicyAction a;
  Vec6 xi = Vec6::Zero();
  for (int i = 0; i < n; ++i) {
    const SearchHit& h = hits_[static_cast<std::size_t>(i)];
    const Demo& demo = memory_.demos.at(static_cast<std::size_t>(h.demo));
    const int step = memory_.row_step.at(static_cast<std::size_t>(h.row));
    const double wi = w[i] / sum;
    if (!memory_.row_twist.empty()) {  // the row's own action (approach rows have no step >= 0)
      xi += wi * memory_.row_twist[static_cast<std::size_t>(h.row)].ToVector();
      a.gripper += wi * memory_.row_gripper[static_cast<std::size_t>(h.row)];
      continue;
    }
    xi += wi * demo.trajectory.twist.at(static_cast<std::size_t>(step)).ToVector();
    a.gripper += wi * demo.trajectory.gripper.at(static_cast<std::size_t>(step));
  }
  a.twist = Twist::FromVector(xi);
  a.gripper = std::clamp(a.gripper, 0.0, 1.0);  // rounding of a convex combination of [0, 1]
  a.demo = hits_[0].demo;
  a.step = memory_.row_step[static_cast<std::size_t>(hits_[0].row)];
  a.similarity = hits_[0].score;
  return a;
}

std::string VinnPolicy::Name() const {
  std::ostringstream s;
  s << "vinn(k=" << config_.k << ", T=" << config_.temperature << ", " << memory_.encoder_name
    << "@" << memory_.weights_hash.substr(0, 12) << ", " << memory_.index->Size() << " frames)";
  return s.str();
}

}  // namespace rarbot::runtime
