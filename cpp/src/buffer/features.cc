#include "features.h"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <regex>

#include "file_ops.h"
#include "hdf5_handle.h"
#include "rarbot/buffer_schema.h"

namespace rarbot {

using Kind = BufferError::Kind;
namespace fs = std::filesystem;

void FeatureSet::Add(const std::string& demo, const std::vector<float>& demo_obs,
                     const std::vector<float>& demo_bottleneck) {
  if (dim == 0) dim = static_cast<int>(demo_bottleneck.size());
  const size_t d = static_cast<size_t>(dim);
  if (d == 0 || demo_bottleneck.size() != d)
    throw BufferError(Kind::kShape, "<features>", demo + "/" + std::string(schema::kFeatBottleneck),
                      std::to_string(d) + " values (D)", std::to_string(demo_bottleneck.size()));
  if (demo_obs.size() % d != 0)
    throw BufferError(Kind::kShape, "<features>", demo + "/" + std::string(schema::kFeatObs),
                      "I x " + std::to_string(d) + " values", std::to_string(demo_obs.size()));
  if (std::find(demo_names.begin(), demo_names.end(), demo) != demo_names.end())
    throw BufferError(Kind::kInvalid, "<features>", demo, "each demo once", "a second time");
  const auto index = static_cast<std::int32_t>(demo_names.size());
  demo_names.push_back(demo);
  obs.insert(obs.end(), demo_obs.begin(), demo_obs.end());
  for (size_t i = 0; i < demo_obs.size() / d; ++i) {
    row_demo.push_back(index);
    row_obs.push_back(static_cast<std::int32_t>(i));
  }
  bottleneck.insert(bottleneck.end(), demo_bottleneck.begin(), demo_bottleneck.end());
}

void FrameFeatureSet::Add(const std::string& demo, const std::vector<float>& demo_frames,
                          int demo_dim, const std::vector<float>& demo_approach) {
  if (dim == 0) dim = demo_dim;
  const size_t d = static_cast<size_t>(dim);
  if (demo_dim != dim || d == 0)
    throw BufferError(Kind::kShape, "<frame features>", demo + "/dim",
                      std::to_string(dim) + " (D of the first demo, >= 1)",
                      std::to_string(demo_dim));
  if (demo_frames.size() % d != 0)
    throw BufferError(Kind::kShape, "<frame features>",
                      demo + "/" + std::string(schema::kFeatFrames),
                      "T x " + std::to_string(d) + " values", std::to_string(demo_frames.size()));
  if (demo_approach.size() % d != 0)
    throw BufferError(Kind::kShape, "<frame features>",
                      demo + "/" + std::string(schema::kFeatApproach),
                      "A x " + std::to_string(d) + " values", std::to_string(demo_approach.size()));
  if (std::find(demo_names.begin(), demo_names.end(), demo) != demo_names.end())
    throw BufferError(Kind::kInvalid, "<frame features>", demo, "each demo once", "a second time");
  const auto index = static_cast<std::int32_t>(demo_names.size());
  demo_names.push_back(demo);
  row_approach.resize(row_demo.size(), 0);  // rows added before by hand are trajectory rows
  auto add = [&](const std::vector<float>& rows, std::uint8_t approach) {
    frames.insert(frames.end(), rows.begin(), rows.end());
    for (size_t t = 0; t < rows.size() / d; ++t) {
      row_demo.push_back(index);
      row_step.push_back(static_cast<std::int32_t>(t));
      row_approach.push_back(approach);
    }
  };
  add(demo_approach, 1);  // time order: the approach, then the trajectory
  add(demo_frames, 0);
}

std::string FeatureKey(const std::string& encoder, const std::string& weights_hash) {
  features::CheckKey(encoder, weights_hash);
  return encoder + std::string(schema::kFeatKeySeparator) +
         weights_hash.substr(0, schema::kFeatHashPrefixLen);
}

namespace features {

namespace {
std::string K(std::string_view s) { return std::string(s); }

// Corrupt dims must not turn into a giant allocation or wrap rows x dim (demo files check the
// same): both writers store features uncompressed, so every row of the file fits in its bytes,
// and a row's index is an int32 (FeatureSet::row_demo / row_obs, the retrieval index).
class RowBudget {
 public:
  RowBudget(const h5::File& f, std::int64_t dim)
      : f_(f), row_bytes_(sizeof(float) * static_cast<std::uint64_t>(dim)) {
    std::error_code ec;
    file_bytes_ = fs::file_size(f.path, ec);
    if (ec)
      throw BufferError(Kind::kIo, f.path, "file", "a file whose size can be read", ec.message());
    rows_left_ = file_bytes_ / row_bytes_;
  }

  // Counts the `rows` rows of dataset `name`; throws kCorrupt when the file cannot hold them.
  void Take(const std::string& name, hsize_t rows) {
    if (rows > rows_left_)
      throw BufferError(Kind::kCorrupt, f_.path, name,
                        "a row count consistent with the file size (" +
                            std::to_string(file_bytes_) + " bytes, " + std::to_string(row_bytes_) +
                            " per row)",
                        std::to_string(rows) + " rows");
    rows_left_ -= rows;
    total_ += rows;
    if (total_ > static_cast<std::uint64_t>(std::numeric_limits<std::int32_t>::max()))
      throw BufferError(Kind::kCorrupt, f_.path, name, "at most 2^31 - 1 rows in the file",
                        std::to_string(total_) + " rows up to this dataset");
  }

 private:
  const h5::File& f_;
  std::uint64_t row_bytes_;
  std::uintmax_t file_bytes_ = 0;
  std::uint64_t rows_left_ = 0;  // rows that the bytes not yet counted can hold
  std::uint64_t total_ = 0;
};
}  // namespace

void CheckKey(const std::string& encoder, const std::string& weights_hash) {
  static const std::regex enc("^[A-Za-z0-9][A-Za-z0-9._+-]*$");
  static const std::regex hash("^[0-9A-Za-z]{" + std::to_string(schema::kFeatHashPrefixLen) +
                               ",}$");
  if (!std::regex_match(encoder, enc))
    throw BufferError(Kind::kInvalid, "<features>", "encoder", "a name of letters, digits, '._+-'",
                      "\"" + encoder + "\"");
  if (!std::regex_match(weights_hash, hash))
    throw BufferError(Kind::kInvalid, "<features>", "weights_hash",
                      "at least " + std::to_string(schema::kFeatHashPrefixLen) + " letters/digits",
                      "\"" + weights_hash + "\"");
}

fs::path DirFor(const fs::path& dir, bool frames) {
  return frames ? dir / schema::kFeaturesDir / schema::kFrameFeaturesDir
                : dir / schema::kFeaturesDir;
}

fs::path PathFor(const fs::path& dir, const std::string& encoder, const std::string& weights_hash,
                 bool frames) {
  return DirFor(dir, frames) / (FeatureKey(encoder, weights_hash) + K(schema::kDemoSuffix));
}

std::vector<std::string> ListKeys(const fs::path& dir, bool frames) {
  std::vector<std::string> keys;
  std::error_code ec;
  const fs::path fdir = DirFor(dir, frames);
  if (!fs::is_directory(fdir, ec)) return keys;
  for (const auto& e : fs::directory_iterator(fdir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.starts_with(schema::kBufferTmpPrefix) || !name.ends_with(schema::kDemoSuffix))
      continue;
    keys.push_back(e.path().stem().string());
  }
  std::sort(keys.begin(), keys.end());
  return keys;
}

File Read(const fs::path& path, bool frames) {
  std::lock_guard lock(h5::Mutex());
  h5::File f = h5::OpenFileReadOnly(path);
  const hid_t root = f.handle;
  File out;
  const std::string fmt = h5::ReadStringAttribute(f, root, "", K(schema::kAttrFormat));
  if (fmt != schema::kFeatFormat)
    throw BufferError(Kind::kCorrupt, f.path, "@" + K(schema::kAttrFormat),
                      "\"" + K(schema::kFeatFormat) + "\"", "\"" + fmt + "\"");
  const auto version = h5::ReadInt64Attribute(f, root, "", K(schema::kAttrSchemaVersion));
  if (version != schema::kBufferSchemaVersion)
    throw BufferError(Kind::kSchemaVersion, f.path, "@" + K(schema::kAttrSchemaVersion),
                      std::to_string(schema::kBufferSchemaVersion), std::to_string(version));
  out.encoder = h5::ReadStringAttribute(f, root, "", K(schema::kFeatAttrEncoder));
  out.weights_hash = h5::ReadStringAttribute(f, root, "", K(schema::kFeatAttrWeightsHash));
  const auto dim = h5::ReadInt64Attribute(f, root, "", K(schema::kFeatAttrDim));
  if (dim < 1 || dim > (1 << 20))
    throw BufferError(Kind::kCorrupt, f.path, "@" + K(schema::kFeatAttrDim),
                      "a dimension in 1..2^20", std::to_string(dim));
  out.dim = static_cast<int>(dim);
  out.frames = frames;
  RowBudget budget(f, dim);
  for (const std::string& name : h5::ListGroup(f, "/")) {
    if (frames) {
      const std::string frames_name = name + "/" + K(schema::kFeatFrames);
      const auto fd = h5::DatasetDims(f, frames_name, h5::Dtype::kF32);
      if (fd.size() != 2 || fd[1] != static_cast<hsize_t>(dim))
        throw BufferError(Kind::kShape, f.path, frames_name,
                          "shape (T, " + std::to_string(dim) + ")", "another shape");
      budget.Take(frames_name, fd[0]);
      DemoFeatures df;
      df.obs.resize(fd[0] * fd[1]);
      if (!df.obs.empty()) h5::ReadDataset(f, frames_name, h5::Dtype::kF32, df.obs.data());
      const std::string approach_name = name + "/" + K(schema::kFeatApproach);
      if (h5::HasObject(f, approach_name)) {
        const auto ad = h5::DatasetDims(f, approach_name, h5::Dtype::kF32);
        if (ad.size() != 2 || ad[1] != static_cast<hsize_t>(dim))
          throw BufferError(Kind::kShape, f.path, approach_name,
                            "shape (A, " + std::to_string(dim) + ")", "another shape");
        budget.Take(approach_name, ad[0]);
        df.approach.resize(ad[0] * ad[1]);
        if (!df.approach.empty())
          h5::ReadDataset(f, approach_name, h5::Dtype::kF32, df.approach.data());
      }
      out.demos.emplace(name, std::move(df));
      continue;
    }
    const std::string obs_name = name + "/" + K(schema::kFeatObs),
                      bott_name = name + "/" + K(schema::kFeatBottleneck);
    const auto od = h5::DatasetDims(f, obs_name, h5::Dtype::kF32);
    const auto bd = h5::DatasetDims(f, bott_name, h5::Dtype::kF32);
    if (od.size() != 2 || od[1] != static_cast<hsize_t>(dim) || bd.size() != 1 ||
        bd[0] != static_cast<hsize_t>(dim))
      throw BufferError(
          Kind::kShape, f.path, name,
          "obs (I, " + std::to_string(dim) + ") and bottleneck (" + std::to_string(dim) + ",)",
          "other shapes");
    budget.Take(obs_name, od[0]);
    budget.Take(bott_name, 1);
    DemoFeatures df;
    df.obs.resize(od[0] * od[1]);
    df.bottleneck.resize(bd[0]);
    if (!df.obs.empty()) h5::ReadDataset(f, obs_name, h5::Dtype::kF32, df.obs.data());
    h5::ReadDataset(f, bott_name, h5::Dtype::kF32, df.bottleneck.data());
    out.demos.emplace(name, std::move(df));
  }
  return out;
}

void Write(const fs::path& path, const File& file) {
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  if (ec)
    throw BufferError(Kind::kIo, path.parent_path().string(), "features",
                      "a directory that can be created", ec.message());
  const fs::path tmp = fileops::TempPathFor(path);
  fileops::TempFileGuard guard(tmp);
  {
    std::lock_guard lock(h5::Mutex());
    h5::File f = h5::CreateFile(tmp);
    const hid_t root = f.handle;
    h5::WriteStringAttribute(f, root, K(schema::kAttrFormat), K(schema::kFeatFormat));
    h5::WriteInt64Attribute(f, root, K(schema::kAttrSchemaVersion), schema::kBufferSchemaVersion);
    h5::WriteStringAttribute(f, root, K(schema::kFeatAttrEncoder), file.encoder);
    h5::WriteStringAttribute(f, root, K(schema::kFeatAttrWeightsHash), file.weights_hash);
    h5::WriteInt64Attribute(f, root, K(schema::kFeatAttrDim), file.dim);
    const hsize_t d = static_cast<hsize_t>(file.dim);
    for (const auto& [name, df] : file.demos) {
      h5::CreateGroup(f, name);
      if (file.frames) {
        h5::WriteDataset(f, name + "/" + K(schema::kFeatFrames), h5::Dtype::kF32,
                         {df.obs.size() / d, d}, df.obs.data());
        if (!df.approach.empty())
          h5::WriteDataset(f, name + "/" + K(schema::kFeatApproach), h5::Dtype::kF32,
                           {df.approach.size() / d, d}, df.approach.data());
        continue;
      }
      h5::WriteDataset(f, name + "/" + K(schema::kFeatObs), h5::Dtype::kF32, {df.obs.size() / d, d},
                       df.obs.data());
      h5::WriteDataset(f, name + "/" + K(schema::kFeatBottleneck), h5::Dtype::kF32, {d},
                       df.bottleneck.data());
    }
    h5::CheckStatus(H5Fflush(f.handle, H5F_SCOPE_GLOBAL), f.path, "file", "flushed data",
                    Kind::kIo);
    f.handle.Close(f.path, "file");
  }
  fileops::CommitReplace(tmp, path);
  guard.Release();
}

}  // namespace features
}  // namespace rarbot
