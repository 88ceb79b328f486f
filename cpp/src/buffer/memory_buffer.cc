// MemoryBuffer: the directory, its manifest and its demonstration and feature files.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "demo_file.h"
#include "features.h"
#include "file_ops.h"
#include "manifest.h"
#include "rarbot/buffer.h"
#include "rarbot/buffer_schema.h"

namespace rarbot {

using Kind = BufferError::Kind;
namespace fs = std::filesystem;

namespace {
std::string K(std::string_view s) { return std::string(s); }

// Checks what the manifest says against the file's header.
void CheckEntry(const fs::path& file, const DemoEntry& e, const demofile::Header& hd) {
  auto same = [&](std::string_view field, const std::string& want, const std::string& got) {
    if (want != got)
      throw BufferError(Kind::kCorrupt, file.string(), K(field), want + " (manifest)", got);
  };
  same(schema::kEntryObjectId, e.object_id, hd.object_id);
  same(schema::kEntryObjectClass, e.object_class, hd.object_class);
  same(schema::kEntryTask, e.task, hd.task);
  same(schema::kEntrySplit, e.split, hd.split);
  same(schema::kEntryNumObservations, std::to_string(e.num_observations),
       std::to_string(hd.num_observations));
  same(schema::kEntryImageHeight, std::to_string(e.image_height), std::to_string(hd.image_height));
  same(schema::kEntryImageWidth, std::to_string(e.image_width), std::to_string(hd.image_width));
}

bool IsOwnName(const std::string& name) {
  return name == schema::kManifestName || name == schema::kBufferLockName ||
         name == schema::kFeaturesDir || name == schema::kStagingDir;
}
}  // namespace

MemoryBuffer MemoryBuffer::Create(const fs::path& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw BufferError(Kind::kIo, dir.string(), "path", "a directory or nothing", "a file");
  if (fs::is_directory(dir, ec) && !fs::is_empty(dir, ec)) {
    if (!fs::exists(dir / schema::kManifestName, ec))
      throw BufferError(Kind::kIo, dir.string(), "path", "an empty directory or a buffer",
                        "a non-buffer, non-empty directory");
    MemoryBuffer existing = Open(dir);
    if (existing.size() != 0)
      throw BufferError(Kind::kIo, dir.string(), "path", "an empty buffer",
                        "a buffer with " + std::to_string(existing.size()) + " demonstrations");
    return existing;
  }
  fs::create_directories(dir, ec);
  if (ec)
    throw BufferError(Kind::kIo, dir.string(), "path", "a directory that can be created",
                      ec.message());
  {
    fileops::FileLock lock(dir / schema::kBufferLockName);
    if (!fs::exists(dir / schema::kManifestName, ec)) manifest::Write(dir, {});
  }
  return Open(dir);
}

MemoryBuffer MemoryBuffer::Open(const fs::path& dir, OpenOptions options) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw BufferError(Kind::kNotFound, dir.string(), "path", "a buffer directory",
                      fs::exists(dir, ec) ? "not a directory" : "missing");
  MemoryBuffer buffer(dir);
  buffer.Reload(options);
  return buffer;
}

void MemoryBuffer::Reload(const OpenOptions& options) {
  const std::vector<DemoEntry> listed = manifest::Read(dir_);
  entries_.clear();
  invalid_.clear();
  ignored_.clear();
  for (const DemoEntry& e : listed) {
    const fs::path file = dir_ / e.file;
    try {
      CheckEntry(file, e, demofile::ReadHeader(file));
      if (options.verify_checksums) {
        const std::string digest = fileops::Sha256File(file);
        if (digest != e.sha256)
          throw BufferError(Kind::kCorrupt, file.string(), K(schema::kEntrySha256),
                            e.sha256 + " (manifest)", digest);
      }
      entries_.push_back(e);
    } catch (const BufferError& err) {
      if (!options.skip_invalid) throw;
      invalid_.push_back({e.file, err.what()});
    }
  }
  std::set<std::string> files;
  for (const DemoEntry& e : listed) files.insert(e.file);
  std::error_code ec;
  for (const auto& item : fs::directory_iterator(dir_, ec)) {
    const std::string name = item.path().filename().string();
    if (!IsOwnName(name) && !files.count(name)) ignored_.push_back(name);
  }
  std::sort(ignored_.begin(), ignored_.end());
}

namespace {

// Writes `demo` as the next demo file of the buffer at `dir` (under the caller's lock) and
// returns its manifest entry; `listed` is the manifest as read under that lock.
DemoEntry WriteNextDemoFile(const fs::path& dir, const Demonstration& demo,
                            const WriteOptions& options, const std::vector<DemoEntry>& listed) {
  long next = 0;
  for (const DemoEntry& e : listed) next = std::max(next, *manifest::DemoIndex(e.name) + 1);
  std::error_code ec;
  for (const auto& item : fs::directory_iterator(dir, ec)) {  // orphans of a killed writer too
    if (item.path().extension() != schema::kDemoSuffix) continue;
    if (auto i = manifest::DemoIndex(item.path().stem().string())) next = std::max(next, *i + 1);
  }
  DemoEntry entry;
  entry.name = manifest::DemoName(next);
  entry.file = entry.name + K(schema::kDemoSuffix);
  const fs::path final = dir / entry.file;
  const fs::path tmp = fileops::TempPathFor(final);
  {
    fileops::TempFileGuard guard(tmp);
    demofile::Write(tmp, demo, options);
    entry.sha256 = fileops::Sha256File(tmp);
    fileops::CommitReplace(tmp, final);
    guard.Release();
  }
  entry.object_id = demo.object_id;
  entry.object_class = demo.object_class;
  entry.task = demo.task;
  entry.split = demo.split;
  entry.num_observations = static_cast<std::int64_t>(demo.num_observations());
  entry.image_height = demo.height();
  entry.image_width = demo.width();
  return entry;
}

void CheckWriteOptions(const WriteOptions& options) {
  if (options.gzip_level < 0 || options.gzip_level > 9)
    throw BufferError(Kind::kInvalid, "<memory>", "gzip_level", "0 (off) to 9",
                      std::to_string(options.gzip_level));
}

}  // namespace

void MemoryBuffer::AdoptListed(const std::vector<DemoEntry>& listed, const std::string& written) {
  // Entries other processes appended are taken from the manifest (checked on the next Open).
  std::set<std::string> bad;
  for (const InvalidDemo& d : invalid_) bad.insert(d.file);
  entries_.clear();
  for (const DemoEntry& e : listed)
    if (!bad.count(e.file)) entries_.push_back(e);
  std::erase(ignored_, written);
}

std::string MemoryBuffer::Append(const Demonstration& demo, const WriteOptions& options) {
  demo.Validate("<memory>");
  CheckWriteOptions(options);
  fileops::FileLock lock(dir_ / schema::kBufferLockName);
  std::vector<DemoEntry> listed = manifest::Read(dir_);  // other processes may have appended
  const DemoEntry entry = WriteNextDemoFile(dir_, demo, options, listed);
  listed.push_back(entry);
  manifest::Write(dir_, listed);
  AdoptListed(listed, entry.file);
  return entry.name;
}

std::string MemoryBuffer::Replace(const std::string& name, const Demonstration& demo,
                                  const WriteOptions& options) {
  demo.Validate("<memory>");
  CheckWriteOptions(options);
  fileops::FileLock lock(dir_ / schema::kBufferLockName);
  std::vector<DemoEntry> listed = manifest::Read(dir_);
  auto it = std::find_if(listed.begin(), listed.end(),
                         [&](const DemoEntry& e) { return e.name == name; });
  if (it == listed.end())
    throw BufferError(Kind::kNotFound, (dir_ / schema::kManifestName).string(), "demos",
                      "a demonstration named \"" + name + "\"", "none");
  const std::string old_file = it->file;
  const DemoEntry entry = WriteNextDemoFile(dir_, demo, options, listed);
  *it = entry;                    // the same place in the manifest: retrieval's order is kept
  manifest::Write(dir_, listed);  // the switch: a reader sees the old demo or the new one
  // The old demo's features describe observations it no longer has: drop them. A crash before
  // this leaves rows for a name the manifest does not list, which readers ignore.
  for (const bool frames : {false, true}) {
    for (const std::string& key : features::ListKeys(dir_, frames)) {
      const fs::path path = features::DirFor(dir_, frames) / (key + K(schema::kDemoSuffix));
      features::File file = features::Read(path, frames);
      if (file.demos.erase(name)) features::Write(path, file);
    }
  }
  std::error_code ec;
  fs::remove(dir_ / old_file, ec);  // an orphan left by a crash is ignored and reported
  AdoptListed(listed, entry.file);
  return entry.name;
}

std::vector<std::string> MemoryBuffer::Names() const {
  std::vector<std::string> names;
  for (const DemoEntry& e : entries_) names.push_back(e.name);
  return names;
}

const DemoEntry& MemoryBuffer::Entry(const std::string& name) const {
  for (const DemoEntry& e : entries_)
    if (e.name == name) return e;
  throw BufferError(Kind::kNotFound, (dir_ / schema::kManifestName).string(), "name",
                    "one of the " + std::to_string(entries_.size()) + " demonstrations",
                    "\"" + name + "\"");
}

Demonstration MemoryBuffer::Load(const std::string& name, bool observations) const {
  return demofile::Read(dir_ / Entry(name).file, observations);
}

namespace {

using DemoFeatureMap = std::map<std::string, features::DemoFeatures>;

void CheckDim(const std::string& src, int dim) {
  if (dim < 1) throw BufferError(Kind::kShape, src, "dim", "D >= 1", std::to_string(dim));
}

void CheckFinite(const std::string& src, std::string_view field, const std::vector<float>& values) {
  for (float v : values)
    if (!std::isfinite(v))
      throw BufferError(Kind::kInvalid, src, K(field), "finite values", "NaN or inf");
}

// The D-value rows of a feature set grouped by demo (row_demo checked against demo_names):
// every named demo gets an entry; `into(row, demo's features)` says which of its vectors the
// row goes to.
template <typename Into>
DemoFeatureMap GroupRows(const std::string& src, size_t d,
                         const std::vector<std::string>& demo_names,
                         const std::vector<std::int32_t>& row_demo,
                         const std::vector<float>& values, Into into) {
  DemoFeatureMap grouped;
  for (const std::string& name : demo_names) grouped[name];
  for (size_t r = 0; r < row_demo.size(); ++r) {
    const auto k = row_demo[r];
    if (k < 0 || static_cast<size_t>(k) >= demo_names.size())
      throw BufferError(Kind::kShape, src, "row_demo", "indices into demo_names",
                        std::to_string(k));
    std::vector<float>& out = into(r, grouped[demo_names[static_cast<size_t>(k)]]);
    out.insert(out.end(), values.begin() + static_cast<long>(r * d),
               values.begin() + static_cast<long>((r + 1) * d));
  }
  return grouped;
}

void CheckWeightsHash(const fs::path& path, const features::File& file,
                      const std::string& weights_hash) {
  if (file.weights_hash != weights_hash)
    throw BufferError(Kind::kInvalid, path.string(), "@" + K(schema::kFeatAttrWeightsHash),
                      weights_hash, file.weights_hash);
}

// Adds (or replaces) the demos of `incoming` in the feature file of either kind under the
// buffer's lock, keeping the file's other demos; a file of another hash or dimension is refused.
void MergeIntoFile(const fs::path& dir, const std::string& encoder, const std::string& weights_hash,
                   int dim, bool frames, DemoFeatureMap&& incoming) {
  const fs::path path = features::PathFor(dir, encoder, weights_hash, frames);
  fileops::FileLock lock(dir / schema::kBufferLockName);
  features::File file{encoder, weights_hash, dim, {}, frames};
  std::error_code ec;
  if (fs::exists(path, ec)) {
    file = features::Read(path, frames);
    CheckWeightsHash(path, file, weights_hash);
    if (file.dim != dim)
      throw BufferError(Kind::kShape, path.string(), "@" + K(schema::kFeatAttrDim),
                        std::to_string(file.dim), std::to_string(dim));
  }
  for (auto& [name, df] : incoming) file.demos[name] = std::move(df);
  features::Write(path, file);
}

// The feature file of either kind, checked against the key; kNotFound naming the key and
// listing those of the kind there are when absent.
features::File ReadFile(const fs::path& dir, const std::string& encoder,
                        const std::string& weights_hash, bool frames) {
  const fs::path path = features::PathFor(dir, encoder, weights_hash, frames);
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    std::string keys;
    for (const std::string& k : features::ListKeys(dir, frames))
      keys += (keys.empty() ? "" : ", ") + k;
    throw BufferError(Kind::kNotFound, path.string(), frames ? "frame features" : "features",
                      (frames ? "one of the frame feature keys [" : "one of the feature keys [") +
                          keys +
                          (frames ? "] (extract-features writes them for demonstrations with "
                                    "frames)"
                                  : "]"),
                      "\"" + FeatureKey(encoder, weights_hash) + "\"");
  }
  features::File file = features::Read(path, frames);
  CheckWeightsHash(path, file, weights_hash);
  return file;
}

}  // namespace

void MemoryBuffer::WriteFeatures(const std::string& encoder, const std::string& weights_hash,
                                 const FeatureSet& fs_in) {
  const std::string src = "<features " + FeatureKey(encoder, weights_hash) + ">";
  CheckDim(src, fs_in.dim);
  const size_t d = static_cast<size_t>(fs_in.dim);
  if (fs_in.obs.size() != fs_in.rows() * d || fs_in.row_obs.size() != fs_in.rows() ||
      fs_in.bottleneck.size() != fs_in.num_demos() * d)
    throw BufferError(Kind::kShape, src, "obs/bottleneck", "rows x D and demos x D values",
                      "inconsistent sizes");
  CheckFinite(src, schema::kFeatObs, fs_in.obs);
  CheckFinite(src, schema::kFeatBottleneck, fs_in.bottleneck);
  DemoFeatureMap incoming =
      GroupRows(src, d, fs_in.demo_names, fs_in.row_demo, fs_in.obs,
                [](size_t, features::DemoFeatures& df) -> std::vector<float>& { return df.obs; });
  for (size_t k = 0; k < fs_in.num_demos(); ++k)
    incoming[fs_in.demo_names[k]].bottleneck.assign(
        fs_in.bottleneck.begin() + static_cast<long>(k * d),
        fs_in.bottleneck.begin() + static_cast<long>((k + 1) * d));
  for (const auto& [name, df] : incoming) {
    const DemoEntry& e = Entry(name);
    if (df.obs.size() != static_cast<size_t>(e.num_observations) * d)
      throw BufferError(Kind::kShape, src, name + "/" + K(schema::kFeatObs),
                        std::to_string(e.num_observations) + " rows (one per observation)",
                        std::to_string(df.obs.size() / d));
  }
  MergeIntoFile(dir_, encoder, weights_hash, fs_in.dim, /*frames=*/false, std::move(incoming));
}

FeatureSet MemoryBuffer::ReadFeatures(const std::string& encoder,
                                      const std::string& weights_hash) const {
  const features::File file = ReadFile(dir_, encoder, weights_hash, /*frames=*/false);
  FeatureSet out;
  out.encoder = file.encoder;
  out.weights_hash = file.weights_hash;
  out.dim = file.dim;
  for (const DemoEntry& e : entries_) {  // the buffer's order; demos without features are left out
    auto it = file.demos.find(e.name);
    if (it != file.demos.end()) out.Add(e.name, it->second.obs, it->second.bottleneck);
  }
  return out;
}

std::vector<std::string> MemoryBuffer::FeatureKeys() const { return features::ListKeys(dir_); }

void MemoryBuffer::WriteFrameFeatures(const std::string& encoder, const std::string& weights_hash,
                                      const FrameFeatureSet& fs_in) {
  const std::string src = "<frame features " + FeatureKey(encoder, weights_hash) + ">";
  CheckDim(src, fs_in.dim);
  const size_t d = static_cast<size_t>(fs_in.dim);
  if (fs_in.frames.size() != fs_in.rows() * d || fs_in.row_step.size() != fs_in.rows() ||
      (!fs_in.row_approach.empty() && fs_in.row_approach.size() != fs_in.rows()))
    throw BufferError(Kind::kShape, src, K(schema::kFeatFrames), "rows x D values",
                      "inconsistent sizes");
  CheckFinite(src, schema::kFeatFrames, fs_in.frames);
  DemoFeatureMap incoming =
      GroupRows(src, d, fs_in.demo_names, fs_in.row_demo, fs_in.frames,
                [&fs_in](size_t r, features::DemoFeatures& df) -> std::vector<float>& {
                  return fs_in.IsApproach(r) ? df.approach : df.obs;  // A x D, T x D
                });
  for (const auto& [name, df] : incoming) {
    const DemoEntry& e = Entry(name);
    const demofile::Header hd = demofile::ReadHeader(dir_ / e.file);
    if (!hd.has_frames)
      throw BufferError(Kind::kInvalid, (dir_ / e.file).string(), K(schema::kTrajRgb),
                        "recorded frames to describe (a demonstration recorded with them)", "none");
    if (df.obs.size() != static_cast<size_t>(hd.num_steps) * d)
      throw BufferError(Kind::kShape, src, name + "/" + K(schema::kFeatFrames),
                        std::to_string(hd.num_steps) + " rows (one per trajectory step)",
                        std::to_string(df.obs.size() / d));
    if (!df.approach.empty() && hd.num_approach_steps == 0)
      throw BufferError(Kind::kInvalid, (dir_ / e.file).string(), K(schema::kApproachRgb),
                        "an approach to describe (a demonstration recorded with one)", "none");
    if (!df.approach.empty() &&
        df.approach.size() != static_cast<size_t>(hd.num_approach_steps) * d)
      throw BufferError(Kind::kShape, src, name + "/" + K(schema::kFeatApproach),
                        std::to_string(hd.num_approach_steps) + " rows (one per approach step)",
                        std::to_string(df.approach.size() / d));
  }
  MergeIntoFile(dir_, encoder, weights_hash, fs_in.dim, /*frames=*/true, std::move(incoming));
}

FrameFeatureSet MemoryBuffer::ReadFrameFeatures(const std::string& encoder,
                                                const std::string& weights_hash) const {
  const features::File file = ReadFile(dir_, encoder, weights_hash, /*frames=*/true);
  FrameFeatureSet out;
  out.encoder = file.encoder;
  out.weights_hash = file.weights_hash;
  out.dim = file.dim;
  for (const DemoEntry& e : entries_) {  // the buffer's order; demos without frames left out
    auto it = file.demos.find(e.name);
    if (it != file.demos.end()) out.Add(e.name, it->second.obs, file.dim, it->second.approach);
  }
  return out;
}

std::vector<std::string> MemoryBuffer::FrameFeatureKeys() const {
  return features::ListKeys(dir_, /*frames=*/true);
}

}  // namespace rarbot
