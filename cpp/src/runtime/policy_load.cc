// The policies' loaders: a TorchScript policy export, the buffer's frame features into a
// FrameMemory (its demonstrations chosen and read as LoadMemory's: buffer_demos.h), VINN from a
// buffer and an encoder export.
#include <set>
#include <stdexcept>

#include "buffer_demos.h"
#include "rarbot/buffer.h"
#include "rarbot/models/policy_model.h"
#include "rarbot/runtime/adapters.h"
#include "rarbot/runtime/policy.h"

namespace rarbot::runtime {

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
                            const IndexConfig& index, int demos_per_object) {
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
  const std::set<std::string> selected = DemosInMemory(buffer, demos_per_object);
  FrameMemory m;
  m.source = buffer_dir.string();
  m.encoder_name = fs.encoder;
  m.weights_hash = fs.weights_hash;
  std::vector<int> demo_of(fs.num_demos(), -1);  // the feature set's demo -> m.demos
  std::vector<Demonstration> loaded;
  for (std::size_t k = 0; k < fs.num_demos(); ++k) {
    const std::string& name = fs.demo_names[k];
    if (!selected.contains(name)) continue;
    Demonstration d = buffer.Load(name, /*observations=*/false);  // twists of both segments
    Demo demo = DemoFromBuffer(buffer_dir, name, d);
    if (m.demos.empty()) {
      m.image_height = d.height();
      m.image_width = d.width();
    } else if (d.height() != m.image_height || d.width() != m.image_width) {
      throw std::invalid_argument(buffer_dir.string() + "/" + name + ": image size " +
                                  std::to_string(d.height()) + "x" + std::to_string(d.width()) +
                                  " (expected " + std::to_string(m.image_height) + "x" +
                                  std::to_string(m.image_width) + ", the first demo's)");
    }
    demo_of[k] = static_cast<int>(m.demos.size());
    m.demos.push_back(std::move(demo));
    loaded.push_back(std::move(d));
  }
  const std::size_t dim = static_cast<std::size_t>(fs.dim);
  std::vector<float> rows;
  std::vector<int> row_demo;
  for (std::size_t r = 0; r < fs.rows(); ++r) {
    const int k = demo_of[static_cast<std::size_t>(fs.row_demo[r])];
    if (k < 0) continue;  // beyond demos_per_object
    const Demonstration& d = loaded[static_cast<std::size_t>(k)];
    const bool approach = fs.IsApproach(r);
    const std::size_t step = static_cast<std::size_t>(fs.row_step[r]);
    const std::size_t steps = approach ? d.approach_twist.size() : d.traj_twist.size();
    if (step >= steps)
      throw std::invalid_argument(
          buffer_dir.string() + ": frame features " + FeatureKey(encoder_name, weights_hash) +
          " of " + m.demos[static_cast<std::size_t>(k)].name + " have " +
          (approach ? "approach " : "") + "step " + std::to_string(step) + " (expected < " +
          std::to_string(steps) + " " + (approach ? "approach " : "") + "steps)");
    // Steps relative to b^W: the approach's are -A .. -1.
    m.row_step.push_back(approach ? static_cast<int>(step) - static_cast<int>(steps)
                                  : static_cast<int>(step));
    m.row_twist.push_back(approach ? d.approach_twist[step] : d.traj_twist[step]);
    m.row_gripper.push_back(approach ? d.approach_gripper[step] : d.traj_gripper[step]);
    rows.insert(rows.end(), fs.frames.begin() + static_cast<long>(r * dim),
                fs.frames.begin() + static_cast<long>((r + 1) * dim));
    row_demo.push_back(k);
  }
  if (row_demo.empty())
    throw std::invalid_argument(buffer_dir.string() + ": frame features " +
                                FeatureKey(encoder_name, weights_hash) +
                                " have no rows (expected one per demonstration frame)");
  RowMajorMatrixXf features = Eigen::Map<const RowMajorMatrixXf>(
      rows.data(), static_cast<Eigen::Index>(row_demo.size()), fs.dim);
  m.index = MakeFeatureIndex(std::move(features), std::move(row_demo), index);
  return m;
}

std::shared_ptr<VinnPolicy> LoadVinnPolicy(const std::filesystem::path& buffer_dir,
                                           const std::filesystem::path& encoder_dir,
                                           const VinnConfig& config, const IndexConfig& index,
                                           int intra_op_threads, int demos_per_object) {
  ValidateVinnConfig(config);
  auto encoder = LoadEncoder(encoder_dir, intra_op_threads);
  FrameMemory memory = LoadFrameMemory(buffer_dir, encoder->EncoderName(), encoder->WeightsHash(),
                                       index, demos_per_object);
  return std::make_shared<VinnPolicy>(std::move(encoder), std::move(memory), config);
}

}  // namespace rarbot::runtime
