// Runtime::Load and the adapters to the TorchScript loaders (rarbot_models) and the memory buffer
// (rarbot_buffer), which every configuration of the build has: the robot-only build leaves out
// the simulator and Python, not these.
#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

#include "buffer_demos.h"
#include "rarbot/buffer.h"
#include "rarbot/buffer_schema.h"
#include "rarbot/models/alignment_model.h"
#include "rarbot/models/encoder_model.h"
#include "rarbot/runtime/adapters.h"
#include "rarbot/runtime/runtime.h"
// Header only (the order a spec may declare): the runtime does not link the simulator.
#include "rarbot/sim/object_spec.h"

namespace rarbot::runtime {

namespace {

class TorchAlignment final : public AlignmentPredictor {
 public:
  explicit TorchAlignment(AlignmentModel model) : model_(std::move(model)) {}
  Pose4 Predict(const RgbdImage& live, const RgbdImage& goal) override {
    return model_.Predict(live, goal);
  }
  int ImageHeight() const override { return model_.manifest().image_height; }
  int ImageWidth() const override { return model_.manifest().image_width; }
  std::string Name() const override { return model_.manifest().name; }
  bool GoalConditioned() const override { return model_.GoalConditioned(); }

 private:
  AlignmentModel model_;
};

class TorchEncoder final : public Encoder {
 public:
  explicit TorchEncoder(EncoderModel model) : model_(std::move(model)) {}
  int Dim() const override { return model_.Dim(); }
  void Encode(const RgbdImage& image, std::span<float> out) override { model_.Encode(image, out); }
  int ImageHeight() const override { return model_.manifest().image_height; }
  int ImageWidth() const override { return model_.manifest().image_width; }
  std::string EncoderName() const override { return model_.EncoderName(); }
  std::string WeightsHash() const override { return model_.WeightsHash(); }

 private:
  EncoderModel model_;
};

}  // namespace

std::set<std::string> DemosInMemory(const MemoryBuffer& buffer, int demos_per_object) {
  std::vector<std::string> object_ids;
  for (const DemoEntry& e : buffer.Entries()) object_ids.push_back(e.object_id);
  const std::vector<bool> keep = FirstDemosPerObject(object_ids, demos_per_object);
  std::set<std::string> selected;
  for (std::size_t i = 0; i < keep.size(); ++i)
    if (keep[i]) selected.insert(buffer.Entries()[i].name);
  return selected;
}

Demo DemoFromBuffer(const std::filesystem::path& buffer_dir, const std::string& name,
                    const Demonstration& d) {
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
  // attributes_json was validated as a JSON object when the demonstration was read
  const auto attrs = nlohmann::json::parse(d.attributes_json);
  const auto sym = attrs.find(std::string(schema::kAttrsRotationalSymmetry));
  if (sym != attrs.end()) {
    // Compared as a 64-bit integer: read into an int, a large value would wrap into range.
    if (!sym->is_number_integer() || sym->get<std::int64_t>() < 0 ||
        sym->get<std::int64_t>() > sim::kMaxRotationalSymmetry)
      throw std::invalid_argument(buffer_dir.string() + "/" + name + ": attribute " +
                                  std::string(schema::kAttrsRotationalSymmetry) + " is " +
                                  sym->dump() + " (expected an integer in 0.." +
                                  std::to_string(sim::kMaxRotationalSymmetry) + ")");
    demo.rotational_symmetry = static_cast<int>(sym->get<std::int64_t>());
  }
  const auto seed = attrs.find(std::string(schema::kAttrsCatalogSeed));
  if (seed != attrs.end()) {
    if (!seed->is_number_unsigned())
      throw std::invalid_argument(buffer_dir.string() + "/" + name + ": attribute " +
                                  std::string(schema::kAttrsCatalogSeed) + " is " + seed->dump() +
                                  " (expected an integer >= 0)");
    demo.catalog_seed = seed->get<std::uint64_t>();
  }
  const auto holding = attrs.find(std::string(schema::kAttrsStartHolding));
  if (holding != attrs.end()) {
    if (!holding->is_boolean())
      throw std::invalid_argument(buffer_dir.string() + "/" + name + ": attribute " +
                                  std::string(schema::kAttrsStartHolding) + " is " +
                                  holding->dump() + " (expected true or false)");
    demo.start_holding = holding->get<bool>();
    demo.start_state_recorded = true;
  } else {
    demo.start_holding = !d.traj_gripper.empty() && d.traj_gripper.front() >= 0.5;
  }
  const auto width = attrs.find(std::string(schema::kAttrsStartGripperWidth));
  if (width != attrs.end() && !width->is_null()) {
    if (!width->is_number() || !std::isfinite(width->get<double>()) || width->get<double>() < 0)
      throw std::invalid_argument(buffer_dir.string() + "/" + name + ": attribute " +
                                  std::string(schema::kAttrsStartGripperWidth) + " is " +
                                  width->dump() + " (expected a width >= 0 in metres, or null)");
    demo.start_width_m = width->get<double>();
  }
  return demo;
}

std::shared_ptr<AlignmentPredictor> LoadAlignmentPredictor(const std::filesystem::path& dir,
                                                           int threads) {
  ModelOptions o;
  o.intra_op_threads = threads;
  return std::make_shared<TorchAlignment>(AlignmentModel::Load(dir, o));
}

std::shared_ptr<Encoder> LoadEncoder(const std::filesystem::path& dir, int threads) {
  ModelOptions o;
  o.intra_op_threads = threads;
  return std::make_shared<TorchEncoder>(EncoderModel::Load(dir, o));
}

Memory LoadMemory(const std::filesystem::path& buffer_dir, const std::string& encoder_name,
                  const std::string& weights_hash, const IndexConfig& index, int demos_per_object) {
  const MemoryBuffer buffer = MemoryBuffer::Open(buffer_dir);
  FeatureSet fs = buffer.ReadFeatures(encoder_name, weights_hash);
  // Demos beyond demos_per_object are neither retrieved nor counted as lacking features.
  const std::set<std::string> selected = DemosInMemory(buffer, demos_per_object);
  if (selected.size() < buffer.size()) {
    FeatureSet kept;
    kept.encoder = fs.encoder;
    kept.weights_hash = fs.weights_hash;
    kept.dim = fs.dim;
    const std::size_t d = static_cast<std::size_t>(fs.dim);
    std::vector<std::vector<float>> obs(fs.num_demos());
    for (std::size_t r = 0; r < fs.rows(); ++r) {
      const auto k = static_cast<std::size_t>(fs.row_demo[r]);
      if (selected.contains(fs.demo_names[k]))
        obs[k].insert(obs[k].end(), fs.obs.begin() + static_cast<long>(r * d),
                      fs.obs.begin() + static_cast<long>((r + 1) * d));
    }
    for (std::size_t k = 0; k < fs.num_demos(); ++k) {
      if (!selected.contains(fs.demo_names[k])) continue;
      kept.Add(fs.demo_names[k], obs[k],
               std::vector<float>(fs.bottleneck.begin() + static_cast<long>(k * d),
                                  fs.bottleneck.begin() + static_cast<long>((k + 1) * d)));
    }
    fs = std::move(kept);
  }
  Memory m;
  m.source = buffer_dir.string();
  m.encoder_name = fs.encoder;
  m.weights_hash = fs.weights_hash;
  if (fs.rows() == 0)
    throw std::invalid_argument(
        buffer_dir.string() + ": features " + FeatureKey(encoder_name, weights_hash) +
        " have no observation rows (expected features of every demo's observations)");
  const std::set<std::string> featured(fs.demo_names.begin(), fs.demo_names.end());
  for (const std::string& name : buffer.Names())
    if (selected.contains(name) && !featured.contains(name))
      m.demos_without_features.push_back(name);
  if (!m.demos_without_features.empty() && !index.allow_demos_without_features) {
    const auto& missing = m.demos_without_features;
    std::string names;
    for (std::size_t i = 0; i < missing.size() && i < 10; ++i)
      names += (i ? ", " : "") + missing[i];
    if (missing.size() > 10) names += ", and " + std::to_string(missing.size() - 10) + " more";
    throw std::invalid_argument(
        buffer_dir.string() + ": features " + FeatureKey(encoder_name, weights_hash) + " lack " +
        std::to_string(missing.size()) + " of the " +
        std::to_string(missing.size() + fs.num_demos()) +
        " demonstrations, which retrieval could never pick (" + names +
        "); expected features of every demo: extract them with this encoder, or leave those "
        "demos out with IndexConfig.allow_demos_without_features (rarbot-deploy "
        "--allow-demos-without-features)");
  }
  // Demos in the feature set's row order; the index's row_demo points into m.demos.
  for (const std::string& name : fs.demo_names) {
    Demonstration d = buffer.Load(name, /*observations=*/false);
    if (m.demos.empty()) {
      m.image_height = d.height();
      m.image_width = d.width();
    }
    Demo demo = DemoFromBuffer(buffer_dir, name, d);
    demo.bottleneck = std::move(d.bottleneck);  // o_b, the goal of the alignment
    m.demos.push_back(std::move(demo));
  }
  RowMajorMatrixXf features = Eigen::Map<const RowMajorMatrixXf>(
      fs.obs.data(), static_cast<Eigen::Index>(fs.rows()), fs.dim);
  std::vector<int> row_demo(fs.row_demo.begin(), fs.row_demo.end());
  m.index = MakeFeatureIndex(std::move(features), std::move(row_demo), index);
  return m;
}

std::unique_ptr<Runtime> Runtime::Load(const RuntimePaths& paths, RuntimeConfig config) {
  if (paths.encoder_model.empty()) {  // no retrieval: a non-goal-conditioned aligner, no memory
    auto aligner = LoadAlignmentPredictor(paths.alignment_model, config.intra_op_threads);
    if (aligner->GoalConditioned())
      throw std::invalid_argument(
          (paths.alignment_model / "manifest.json").string() +
          ": field 'goal_conditioned': true (absent), and no encoder model was given: an aligner "
          "that needs the retrieved goal needs the retrieval encoder (expected an encoder model, "
          "or an aligner with \"goal_conditioned\": false)");
    Memory memory;
    memory.source = paths.buffer.string();
    return std::make_unique<Runtime>(nullptr, std::move(aligner), std::move(memory), config);
  }
  auto encoder = LoadEncoder(paths.encoder_model, config.intra_op_threads);
  auto aligner = LoadAlignmentPredictor(paths.alignment_model, config.intra_op_threads);
  ValidateIndexConfig(config.index);  // before the (possibly long) index build
  Memory memory = LoadMemory(paths.buffer, encoder->EncoderName(), encoder->WeightsHash(),
                             config.index, config.demos_per_object);
  return std::make_unique<Runtime>(std::move(encoder), std::move(aligner), std::move(memory),
                                   config);
}

}  // namespace rarbot::runtime
