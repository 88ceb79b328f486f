// The policies' loaders: the buffer's frame features into a FrameMemory, VINN from a buffer and
// an encoder export. Compiled against the real components when they are part of the build.
#include <stdexcept>

#include "rarbot/runtime/adapters.h"
#include "rarbot/runtime/policy.h"

#if defined(RARBOT_HAS_models) && defined(RARBOT_HAS_buffer)
#include "rarbot/buffer.h"
#include "rarbot/models/policy_model.h"
#define RARBOT_POLICY_HAS_LOADERS 1
#endif

namespace rarbot::runtime {

#if defined(RARBOT_POLICY_HAS_LOADERS)

namespace {
class TorchPolicy final : public Policy {
 public:
  explicit TorchPolicy(PolicyModel model) : model_(std::move(model)) {}
  PolicyAction Act(const RgbdImage& observation) override {
    const PolicyModel::Action a = model_.Act(observation);
    PolicyAction out;
    out.twist = a.twist;
    out.gripper = a.gripper;
    return out;
  }
  int ImageHeight() const override { return model_.manifest().image_height; }
  int ImageWidth() const override { return model_.manifest().image_width; }
  double Dt() const override { return model_.manifest().policy->dt; }
  std::string Name() const override {
    return model_.manifest().policy->method + "(" + model_.manifest().name + ")";
  }
  std::string Method() const override { return model_.manifest().policy->method; }

 private:
  PolicyModel model_;
};
}  // namespace

std::shared_ptr<Policy> LoadTorchPolicy(const std::filesystem::path& dir, int threads) {
  ModelOptions o;
  o.intra_op_threads = threads;
  return std::make_shared<TorchPolicy>(PolicyModel::Load(dir, o));
}

FrameMemory LoadFrameMemory(const std::filesystem::path& buffer_dir,
                            const std::string& encoder_name, const std::string& weights_hash,
                            const IndexConfig& index) {
  ValidateIndexConfig(index);
  const MemoryBuffer buffer = MemoryBuffer::Open(buffer_dir);
  FrameFeatureSet fs;
  try {
    fs = buffer.ReadFrameFeatures(encoder_name, weights_hash);
  } catch (const BufferError& e) {
    if (e.kind() != BufferError::Kind::kNotFound) throw;
    throw std::invalid_argument(
        std::string(e.what()) +
        "; VINN needs the features of every demonstration frame: collect with frames "
        "(rarbot collect stores them) and run rarbot extract-features with this encoder");
  }
  if (fs.rows() == 0)
    throw std::invalid_argument(buffer_dir.string() + ": frame features " +
                                FeatureKey(encoder_name, weights_hash) +
                                " have no rows (expected one per demonstration frame)");
  FrameMemory m;
  m.source = buffer_dir.string();
  m.encoder_name = fs.encoder;
  m.weights_hash = fs.weights_hash;
  for (const std::string& name : fs.demo_names) {
    const Demonstration d = buffer.Load(name, /*observations=*/false);
    Demo demo;
    demo.name = name;
    demo.object_id = d.object_id;
    demo.object_class = d.object_class;
    demo.task = d.task;
    demo.split = d.split;
    demo.bottleneck_pose = d.bottleneck_pose;
    demo.trajectory.dt = d.dt;
    demo.trajectory.twist = d.traj_twist;
    demo.trajectory.gripper = d.traj_gripper;
    if (m.demos.empty()) {
      m.image_height = d.height();
      m.image_width = d.width();
    } else if (d.height() != m.image_height || d.width() != m.image_width) {
      throw std::invalid_argument(buffer_dir.string() + "/" + name + ": image size " +
                                  std::to_string(d.height()) + "x" + std::to_string(d.width()) +
                                  " (expected " + std::to_string(m.image_height) + "x" +
                                  std::to_string(m.image_width) + ", the first demo's)");
    }
    m.demos.push_back(std::move(demo));
  }
  for (std::size_t r = 0; r < fs.rows(); ++r) {
    const Demo& demo = m.demos[static_cast<std::size_t>(fs.row_demo[r])];
    if (static_cast<std::size_t>(fs.row_step[r]) >= demo.trajectory.twist.size())
      throw std::invalid_argument(buffer_dir.string() + ": frame features " +
                                  FeatureKey(encoder_name, weights_hash) + " of " + demo.name +
                                  " have step " + std::to_string(fs.row_step[r]) + " (expected < " +
                                  std::to_string(demo.trajectory.twist.size()) + " steps)");
  }
  m.row_step.assign(fs.row_step.begin(), fs.row_step.end());
  RowMajorMatrixXf features = Eigen::Map<const RowMajorMatrixXf>(
      fs.frames.data(), static_cast<Eigen::Index>(fs.rows()), fs.dim);
  m.index = MakeFeatureIndex(std::move(features),
                             std::vector<int>(fs.row_demo.begin(), fs.row_demo.end()), index);
  return m;
}

std::shared_ptr<VinnPolicy> LoadVinnPolicy(const std::filesystem::path& buffer_dir,
                                           const std::filesystem::path& encoder_dir,
                                           const VinnConfig& config, const IndexConfig& index,
                                           int intra_op_threads) {
  ValidateVinnConfig(config);
  auto encoder = LoadEncoder(encoder_dir, intra_op_threads);
  FrameMemory memory =
      LoadFrameMemory(buffer_dir, encoder->EncoderName(), encoder->WeightsHash(), index);
  return std::make_shared<VinnPolicy>(std::move(encoder), std::move(memory), config);
}

#else

std::shared_ptr<Policy> LoadTorchPolicy(const std::filesystem::path& dir, int) {
  throw std::runtime_error(dir.string() + ": this build has no models component (rarbot_models)");
}
FrameMemory LoadFrameMemory(const std::filesystem::path& dir, const std::string&,
                            const std::string&, const IndexConfig&) {
  throw std::runtime_error(dir.string() +
                           ": this build has no models/buffer components (rarbot_models, "
                           "rarbot_buffer)");
}
std::shared_ptr<VinnPolicy> LoadVinnPolicy(const std::filesystem::path& dir,
                                           const std::filesystem::path&, const VinnConfig&,
                                           const IndexConfig&, int) {
  throw std::runtime_error(dir.string() +
                           ": this build has no models/buffer components (rarbot_models, "
                           "rarbot_buffer)");
}

#endif

}  // namespace rarbot::runtime
