#include "demo_file.h"

#include <array>

#include "hdf5_handle.h"
#include "rarbot/buffer_schema.h"

namespace rarbot::demofile {

using Kind = BufferError::Kind;
using h5::Dtype;
namespace fs = std::filesystem;

namespace {
std::string K(std::string_view s) { return std::string(s); }

std::vector<double> PosesToRows(const std::vector<Pose4>& poses) {
  std::vector<double> rows;
  rows.reserve(poses.size() * 4);
  for (const Pose4& p : poses) rows.insert(rows.end(), {p.x, p.y, p.z, p.theta});
  return rows;
}

std::vector<Pose4> RowsToPoses(const std::vector<double>& rows) {
  std::vector<Pose4> poses(rows.size() / 4);
  for (size_t i = 0; i < poses.size(); ++i)
    poses[i] = {rows[4 * i], rows[4 * i + 1], rows[4 * i + 2], rows[4 * i + 3]};
  return poses;
}

std::string Dims(const std::vector<hsize_t>& d) {
  std::string s = "(";
  for (size_t i = 0; i < d.size(); ++i) s += (i ? ", " : "") + std::to_string(d[i]);
  return s + (d.size() == 1 ? ",)" : ")");
}

// Dims of `name` after checking dtype and that they match `want` (-1 = any length).
std::vector<hsize_t> Expect(const h5::File& f, std::string_view name, Dtype type,
                            const std::vector<long long>& want) {
  std::vector<hsize_t> got = h5::DatasetDims(f, K(name), type);
  bool ok = got.size() == want.size();
  for (size_t i = 0; ok && i < want.size(); ++i)
    ok = want[i] < 0 || static_cast<long long>(got[i]) == want[i];
  if (!ok) {
    std::string w = "(";
    for (size_t i = 0; i < want.size(); ++i)
      w += (i ? ", " : "") + (want[i] < 0 ? std::string("*") : std::to_string(want[i]));
    throw BufferError(Kind::kShape, f.path, K(name), "shape " + w + (want.size() == 1 ? ",)" : ")"),
                      Dims(got));
  }
  return got;
}

Header ReadHeaderFrom(const h5::File& f) {
  const hid_t root = f.handle;
  const std::string fmt = h5::ReadStringAttribute(f, root, "", K(schema::kAttrFormat));
  if (fmt != schema::kDemoFormat)
    throw BufferError(Kind::kCorrupt, f.path, "@" + K(schema::kAttrFormat),
                      "\"" + K(schema::kDemoFormat) + "\"", "\"" + fmt + "\"");
  const std::int64_t version = h5::ReadInt64Attribute(f, root, "", K(schema::kAttrSchemaVersion));
  if (version != schema::kBufferSchemaVersion)
    throw BufferError(Kind::kSchemaVersion, f.path, "@" + K(schema::kAttrSchemaVersion),
                      std::to_string(schema::kBufferSchemaVersion), std::to_string(version));
  Header hd;
  const std::int64_t h = h5::ReadInt64Attribute(f, root, "", K(schema::kAttrImageHeight));
  const std::int64_t w = h5::ReadInt64Attribute(f, root, "", K(schema::kAttrImageWidth));
  if (h < 1 || w < 1 || h > (1 << 16) || w > (1 << 16))
    throw BufferError(Kind::kShape, f.path, "@" + K(schema::kAttrImageHeight),
                      "an image size in 1..65536", std::to_string(h) + "x" + std::to_string(w));
  hd.image_height = static_cast<int>(h);
  hd.image_width = static_cast<int>(w);
  Expect(f, schema::kBottleneckPose, Dtype::kF64, {4});
  Expect(f, schema::kBottleneckRgb, Dtype::kU8, {h, w, 3});
  Expect(f, schema::kBottleneckDepth, Dtype::kF32, {h, w});
  const long long n = static_cast<long long>(Expect(f, schema::kObsPose, Dtype::kF64, {-1, 4})[0]);
  Expect(f, schema::kObsLabel, Dtype::kF64, {n, 4});
  Expect(f, schema::kObsRgb, Dtype::kU8, {n, h, w, 3});
  Expect(f, schema::kObsDepth, Dtype::kF32, {n, h, w});
  const long long t =
      static_cast<long long>(Expect(f, schema::kTrajTwist, Dtype::kF64, {-1, 6})[0]);
  Expect(f, schema::kTrajGripper, Dtype::kF64, {t});
  // The frames are optional (older files, a robot that recorded none), but never half there.
  const bool has_rgb = h5::HasObject(f, K(schema::kTrajRgb)),
             has_depth = h5::HasObject(f, K(schema::kTrajDepth));
  if (has_rgb != has_depth)
    throw BufferError(Kind::kCorrupt, f.path, K(has_rgb ? schema::kTrajDepth : schema::kTrajRgb),
                      "a dataset beside " + K(has_rgb ? schema::kTrajRgb : schema::kTrajDepth) +
                          " (the frames are both or neither)",
                      "missing");
  if (has_rgb) {
    Expect(f, schema::kTrajRgb, Dtype::kU8, {t, h, w, 3});
    Expect(f, schema::kTrajDepth, Dtype::kF32, {t, h, w});
  }
  hd.has_frames = has_rgb;
  // The approach: all four datasets or none, and only beside the trajectory's frames.
  long long a = 0;
  if (h5::HasObject(f, K(schema::kApproach))) {
    for (std::string_view key : {schema::kApproachTwist, schema::kApproachGripper,
                                 schema::kApproachRgb, schema::kApproachDepth})
      if (!h5::HasObject(f, K(key)))
        throw BufferError(Kind::kCorrupt, f.path, K(key),
                          "a dataset of the " + K(schema::kApproach) +
                              " group (twist, gripper, rgb and depth: all or none)",
                          "missing");
    if (!hd.has_frames)
      throw BufferError(Kind::kCorrupt, f.path, K(schema::kTrajRgb),
                        "the trajectory's frames beside " + K(schema::kApproach), "missing");
    a = static_cast<long long>(Expect(f, schema::kApproachTwist, Dtype::kF64, {-1, 6})[0]);
    if (a < 1)
      throw BufferError(Kind::kShape, f.path, K(schema::kApproachTwist), "A >= 1 approach steps",
                        "0");
    Expect(f, schema::kApproachGripper, Dtype::kF64, {a});
    Expect(f, schema::kApproachRgb, Dtype::kU8, {a, h, w, 3});
    Expect(f, schema::kApproachDepth, Dtype::kF32, {a, h, w});
  }
  hd.num_approach_steps = a;
  // Corrupt dims must not turn into a giant allocation: even gzip does not shrink data 1000x.
  std::error_code ec;
  const double file_bytes = static_cast<double>(fs::file_size(f.path, ec));
  const double data_bytes =
      static_cast<double>(n + (hd.has_frames ? t : 0) + a) * static_cast<double>(h * w) * 7.0 +
      static_cast<double>(t + a) * 56.0;
  if (ec || data_bytes > 1000.0 * file_bytes + static_cast<double>(1 << 20))
    throw BufferError(Kind::kCorrupt, f.path, K(schema::kObsPose),
                      "dataset sizes consistent with the file size",
                      std::to_string(n) + " observations and " + std::to_string(t) + " steps in " +
                          std::to_string(static_cast<long long>(file_bytes)) + " bytes");
  hd.num_observations = n;
  hd.num_steps = t;
  hd.object_id = h5::ReadStringAttribute(f, root, "", K(schema::kAttrObjectId));
  hd.object_class = h5::ReadStringAttribute(f, root, "", K(schema::kAttrObjectClass));
  hd.task = h5::ReadStringAttribute(f, root, "", K(schema::kAttrTask));
  hd.split = h5::ReadStringAttribute(f, root, "", K(schema::kAttrSplit));
  return hd;
}

template <typename T>
std::vector<T> ReadAll(const h5::File& f, std::string_view name, Dtype type, size_t count) {
  std::vector<T> out(count);
  if (count) h5::ReadDataset(f, K(name), type, out.data());
  return out;
}
}  // namespace

void Write(const fs::path& path, const Demonstration& demo, const WriteOptions& options) {
  std::lock_guard lock(h5::Mutex());
  const hsize_t h = static_cast<hsize_t>(demo.height()), w = static_cast<hsize_t>(demo.width());
  const hsize_t n = demo.num_observations(), t = demo.num_steps();
  h5::File f = h5::CreateFile(path);
  const hid_t root = f.handle;
  h5::WriteStringAttribute(f, root, K(schema::kAttrFormat), K(schema::kDemoFormat));
  h5::WriteInt64Attribute(f, root, K(schema::kAttrSchemaVersion), schema::kBufferSchemaVersion);
  h5::WriteStringAttribute(f, root, K(schema::kAttrObjectId), demo.object_id);
  h5::WriteStringAttribute(f, root, K(schema::kAttrObjectClass), demo.object_class);
  h5::WriteStringAttribute(f, root, K(schema::kAttrTask), demo.task);
  h5::WriteStringAttribute(f, root, K(schema::kAttrSplit), demo.split);
  h5::WriteInt64Attribute(f, root, K(schema::kAttrImageHeight), static_cast<std::int64_t>(h));
  h5::WriteInt64Attribute(f, root, K(schema::kAttrImageWidth), static_cast<std::int64_t>(w));
  h5::WriteStringAttribute(f, root, K(schema::kAttrAttributesJson), demo.attributes_json);

  auto opts = [&](std::vector<hsize_t> chunk, bool image) {
    return h5::DatasetOptions{std::move(chunk), image ? options.gzip_level : 0, options.checksum};
  };
  h5::CreateGroup(f, K(schema::kBottleneck));
  const auto bpose = demo.bottleneck_pose.ToVector();
  h5::WriteDataset(f, K(schema::kBottleneckPose), Dtype::kF64, {4}, bpose.data(), opts({4}, false));
  h5::WriteDataset(f, K(schema::kBottleneckRgb), Dtype::kU8, {h, w, 3}, demo.bottleneck.rgb.data(),
                   opts({h, w, 3}, true));
  h5::WriteDataset(f, K(schema::kBottleneckDepth), Dtype::kF32, {h, w},
                   demo.bottleneck.depth.data(), opts({h, w}, true));

  h5::CreateGroup(f, K(schema::kObs));
  h5::WriteDataset(f, K(schema::kObsRgb), Dtype::kU8, {n, h, w, 3}, demo.obs_rgb.data(),
                   opts({1, h, w, 3}, true));
  h5::WriteDataset(f, K(schema::kObsDepth), Dtype::kF32, {n, h, w}, demo.obs_depth.data(),
                   opts({1, h, w}, true));
  const auto pose_rows = PosesToRows(demo.obs_pose), label_rows = PosesToRows(demo.obs_label);
  h5::WriteDataset(f, K(schema::kObsPose), Dtype::kF64, {n, 4}, pose_rows.data(),
                   opts({n, 4}, false));
  h5::WriteDataset(f, K(schema::kObsLabel), Dtype::kF64, {n, 4}, label_rows.data(),
                   opts({n, 4}, false));

  h5::Handle traj = h5::CreateGroup(f, K(schema::kTraj));
  std::vector<double> twist_rows;
  twist_rows.reserve(t * 6);
  for (const Twist& tw : demo.traj_twist)
    twist_rows.insert(twist_rows.end(),
                      {tw.v.x(), tw.v.y(), tw.v.z(), tw.w.x(), tw.w.y(), tw.w.z()});
  h5::WriteDataset(f, K(schema::kTrajTwist), Dtype::kF64, {t, 6}, twist_rows.data(),
                   opts({t, 6}, false));
  h5::WriteDataset(f, K(schema::kTrajGripper), Dtype::kF64, {t}, demo.traj_gripper.data(),
                   opts({t}, false));
  h5::WriteDoubleAttribute(f, traj, K(schema::kAttrTrajDt), demo.dt);
  if (demo.has_frames()) {
    h5::WriteDataset(f, K(schema::kTrajRgb), Dtype::kU8, {t, h, w, 3}, demo.traj_rgb.data(),
                     opts({1, h, w, 3}, true));
    h5::WriteDataset(f, K(schema::kTrajDepth), Dtype::kF32, {t, h, w}, demo.traj_depth.data(),
                     opts({1, h, w}, true));
  }
  traj.Reset();
  if (demo.has_approach()) {
    const hsize_t a = demo.num_approach_steps();
    h5::CreateGroup(f, K(schema::kApproach));
    std::vector<double> rows;
    rows.reserve(a * 6);
    for (const Twist& tw : demo.approach_twist)
      rows.insert(rows.end(), {tw.v.x(), tw.v.y(), tw.v.z(), tw.w.x(), tw.w.y(), tw.w.z()});
    h5::WriteDataset(f, K(schema::kApproachTwist), Dtype::kF64, {a, 6}, rows.data(),
                     opts({a, 6}, false));
    h5::WriteDataset(f, K(schema::kApproachGripper), Dtype::kF64, {a}, demo.approach_gripper.data(),
                     opts({a}, false));
    h5::WriteDataset(f, K(schema::kApproachRgb), Dtype::kU8, {a, h, w, 3}, demo.approach_rgb.data(),
                     opts({1, h, w, 3}, true));
    h5::WriteDataset(f, K(schema::kApproachDepth), Dtype::kF32, {a, h, w},
                     demo.approach_depth.data(), opts({1, h, w}, true));
  }
  h5::CheckStatus(H5Fflush(f.handle, H5F_SCOPE_GLOBAL), f.path, "file", "flushed data", Kind::kIo);
  f.handle.Close(f.path, "file");
}

Header ReadHeader(const fs::path& path) {
  std::lock_guard lock(h5::Mutex());
  h5::File f = h5::OpenFileReadOnly(path);
  return ReadHeaderFrom(f);
}

Demonstration Read(const fs::path& path, bool observations) {
  std::lock_guard lock(h5::Mutex());
  h5::File f = h5::OpenFileReadOnly(path);
  const Header hd = ReadHeaderFrom(f);
  Demonstration d;
  d.object_id = hd.object_id;
  d.object_class = hd.object_class;
  d.task = hd.task;
  d.split = hd.split;
  d.attributes_json = h5::ReadStringAttribute(f, f.handle, "", K(schema::kAttrAttributesJson));
  const size_t h = static_cast<size_t>(hd.image_height), w = static_cast<size_t>(hd.image_width);
  const size_t n = static_cast<size_t>(hd.num_observations), t = static_cast<size_t>(hd.num_steps);
  const auto bpose = ReadAll<double>(f, schema::kBottleneckPose, Dtype::kF64, 4);
  d.bottleneck_pose = {bpose[0], bpose[1], bpose[2], bpose[3]};
  d.bottleneck.height = hd.image_height;
  d.bottleneck.width = hd.image_width;
  d.bottleneck.rgb = ReadAll<std::uint8_t>(f, schema::kBottleneckRgb, Dtype::kU8, h * w * 3);
  d.bottleneck.depth = ReadAll<float>(f, schema::kBottleneckDepth, Dtype::kF32, h * w);
  if (observations) {
    d.obs_rgb = ReadAll<std::uint8_t>(f, schema::kObsRgb, Dtype::kU8, n * h * w * 3);
    d.obs_depth = ReadAll<float>(f, schema::kObsDepth, Dtype::kF32, n * h * w);
    d.obs_pose = RowsToPoses(ReadAll<double>(f, schema::kObsPose, Dtype::kF64, n * 4));
    d.obs_label = RowsToPoses(ReadAll<double>(f, schema::kObsLabel, Dtype::kF64, n * 4));
  }
  const auto twist_rows = ReadAll<double>(f, schema::kTrajTwist, Dtype::kF64, t * 6);
  d.traj_twist.resize(t);
  for (size_t k = 0; k < t; ++k) {
    const double* r = &twist_rows[6 * k];
    d.traj_twist[k].v = Vec3(r[0], r[1], r[2]);
    d.traj_twist[k].w = Vec3(r[3], r[4], r[5]);
  }
  d.traj_gripper = ReadAll<double>(f, schema::kTrajGripper, Dtype::kF64, t);
  if (observations && hd.has_frames) {
    d.traj_rgb = ReadAll<std::uint8_t>(f, schema::kTrajRgb, Dtype::kU8, t * h * w * 3);
    d.traj_depth = ReadAll<float>(f, schema::kTrajDepth, Dtype::kF32, t * h * w);
  }
  if (hd.num_approach_steps > 0) {
    const size_t a = static_cast<size_t>(hd.num_approach_steps);
    const auto rows = ReadAll<double>(f, schema::kApproachTwist, Dtype::kF64, a * 6);
    d.approach_twist.resize(a);
    for (size_t k = 0; k < a; ++k) {
      d.approach_twist[k].v = Vec3(rows[6 * k], rows[6 * k + 1], rows[6 * k + 2]);
      d.approach_twist[k].w = Vec3(rows[6 * k + 3], rows[6 * k + 4], rows[6 * k + 5]);
    }
    d.approach_gripper = ReadAll<double>(f, schema::kApproachGripper, Dtype::kF64, a);
    if (observations) {
      d.approach_rgb = ReadAll<std::uint8_t>(f, schema::kApproachRgb, Dtype::kU8, a * h * w * 3);
      d.approach_depth = ReadAll<float>(f, schema::kApproachDepth, Dtype::kF32, a * h * w);
    }
  }
  h5::Handle traj = h5::OpenObject(f, K(schema::kTraj));
  d.dt = h5::ReadDoubleAttribute(f, traj, K(schema::kTraj), K(schema::kAttrTrajDt));
  d.Validate(f.path, observations);
  return d;
}

}  // namespace rarbot::demofile
