// rarbot._core.MemoryBuffer: the C++ memory buffer, numpy in and out. Demonstrations cross as
// rarbot.buffer.Demonstration objects (same field names), so tests can cross-check the C++ and
// h5py implementations in one process. rarbot::BufferError becomes the matching
// rarbot.buffer.errors class (ShapeError/InvalidValueError are ValueErrors, BufferIOError an
// OSError), carrying path, field, expected and got.
#include "rarbot/buffer.h"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <memory>

#include "bindings.h"
#include "rarbot/buffer_schema.h"

namespace py = pybind11;

namespace rarbot::bindings {
namespace {

using Kind = BufferError::Kind;
constexpr const char* kSource = "<python>";

const char* ErrorClassName(Kind kind) {
  switch (kind) {
    case Kind::kInvalid:
      return "InvalidValueError";
    case Kind::kShape:
      return "ShapeError";
    case Kind::kCorrupt:
      return "CorruptFileError";
    case Kind::kSchemaVersion:
      return "SchemaVersionError";
    case Kind::kIo:
      return "BufferIOError";
    case Kind::kNotFound:
      return "BufferNotFoundError";
  }
  return "BufferError";
}

// Messages may quote damaged bytes: decode with replacement so the error itself cannot fail.
py::str Text(const std::string& s) {
  return py::reinterpret_steal<py::str>(
      PyUnicode_DecodeUTF8(s.data(), static_cast<Py_ssize_t>(s.size()), "replace"));
}

void TranslateBufferError(const BufferError& e) {
  try {
    py::object cls = py::module_::import("rarbot.buffer.errors").attr(ErrorClassName(e.kind()));
    py::object exc = cls(Text(e.file()), Text(e.field()), Text(e.expected()), Text(e.got()));
    PyErr_SetObject(cls.ptr(), exc.ptr());
  } catch (py::error_already_set&) {  // rarbot.buffer not importable: still a clear error
    PyErr_SetObject(e.kind() == Kind::kIo ? PyExc_OSError : PyExc_ValueError, Text(e.what()).ptr());
  }
}

// Moves a vector into a numpy array without copying.
template <typename T>
py::array_t<T> ToArray(std::vector<T>&& v, std::vector<py::ssize_t> shape) {
  auto* heap = new std::vector<T>(std::move(v));
  py::capsule owner(heap, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(shape, heap->data(), owner);
}

// The rows (values: R x dim, row-major) of each of the num_demos demos of a feature set as one
// f32[n, dim] array per demo, rows in their order; keep(r) leaves row r out when false. One
// converter for the observation features and the frame features.
template <typename Keep>
std::vector<py::array_t<float>> RowsPerDemo(const std::vector<float>& values,
                                            const std::vector<std::int32_t>& row_demo,
                                            size_t num_demos, int dim, Keep keep) {
  const size_t d = static_cast<size_t>(dim);
  std::vector<std::vector<float>> rows(num_demos);
  for (size_t r = 0; r < row_demo.size(); ++r) {
    if (!keep(r)) continue;
    auto& v = rows[static_cast<size_t>(row_demo[r])];
    v.insert(v.end(), values.begin() + static_cast<long>(r * d),
             values.begin() + static_cast<long>((r + 1) * d));
  }
  std::vector<py::array_t<float>> out;
  out.reserve(num_demos);
  for (std::vector<float>& v : rows) {
    const auto n = static_cast<py::ssize_t>(d ? v.size() / d : 0);
    out.push_back(ToArray(std::move(v), {n, dim}));
  }
  return out;
}

std::string ShapeText(const std::vector<py::ssize_t>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i)
    s += (i ? ", " : "") + (shape[i] < 0 ? std::string("*") : std::to_string(shape[i]));
  return s + (shape.size() == 1 ? ",)" : ")");
}

// Checks kind/size/shape (-1: any length) and copies into a vector; `dims` receives the shape.
template <typename T>
std::vector<T> FromArray(py::handle obj, const std::string& field, std::vector<py::ssize_t> shape,
                         std::vector<py::ssize_t>* dims = nullptr) {
  const char want_kind = std::is_floating_point_v<T> ? 'f' : 'u';
  const std::string dtype_name = std::is_same_v<T, float>    ? "float32"
                                 : std::is_same_v<T, double> ? "float64"
                                                             : "uint8";
  if (!py::isinstance<py::array>(obj))
    throw BufferError(Kind::kShape, kSource, field, "a numpy array of " + dtype_name,
                      py::str(py::type::of(obj)).cast<std::string>());
  auto a = py::reinterpret_borrow<py::array>(obj);
  if (a.dtype().kind() != want_kind || a.dtype().itemsize() != static_cast<py::ssize_t>(sizeof(T)))
    throw BufferError(Kind::kShape, kSource, field, "dtype " + dtype_name,
                      py::str(a.dtype()).cast<std::string>());
  bool ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
  for (size_t i = 0; ok && i < shape.size(); ++i)
    ok = shape[i] < 0 || a.shape(static_cast<py::ssize_t>(i)) == shape[i];
  if (!ok) {
    std::vector<py::ssize_t> got(a.shape(), a.shape() + a.ndim());
    throw BufferError(Kind::kShape, kSource, field, "shape " + ShapeText(shape), ShapeText(got));
  }
  if (dims) dims->assign(a.shape(), a.shape() + a.ndim());
  auto c = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(a);
  return std::vector<T>(c.data(), c.data() + c.size());
}

std::vector<Pose4> PosesFrom(const std::vector<double>& rows) {
  std::vector<Pose4> out(rows.size() / 4);
  for (size_t i = 0; i < out.size(); ++i)
    out[i] = {rows[4 * i], rows[4 * i + 1], rows[4 * i + 2], rows[4 * i + 3]};
  return out;
}

py::array_t<double> PosesTo(const std::vector<Pose4>& poses) {
  std::vector<double> rows;
  rows.reserve(poses.size() * 4);
  for (const Pose4& p : poses) rows.insert(rows.end(), {p.x, p.y, p.z, p.theta});
  return ToArray(std::move(rows), {static_cast<py::ssize_t>(poses.size()), 4});
}

// A rarbot.buffer.Demonstration (or any object with its fields) -> rarbot::Demonstration.
Demonstration DemoFromPython(py::handle obj) {
  Demonstration d;
  auto text = [&](const char* name) {
    py::object v = obj.attr(name);
    if (!py::isinstance<py::str>(v))
      throw BufferError(Kind::kInvalid, kSource, name, "a str", py::repr(v).cast<std::string>());
    return v.cast<std::string>();
  };
  d.object_id = text("object_id");
  d.object_class = text("object_class");
  d.task = text("task");
  d.split = text("split");
  const auto bpose =
      FromArray<double>(obj.attr("bottleneck_pose"), std::string(schema::kBottleneckPose), {4});
  d.bottleneck_pose = {bpose[0], bpose[1], bpose[2], bpose[3]};
  std::vector<py::ssize_t> dims;
  d.bottleneck.rgb = FromArray<std::uint8_t>(
      obj.attr("bottleneck_rgb"), std::string(schema::kBottleneckRgb), {-1, -1, 3}, &dims);
  const py::ssize_t h = dims[0], w = dims[1];
  d.bottleneck.height = static_cast<int>(h);
  d.bottleneck.width = static_cast<int>(w);
  d.bottleneck.depth =
      FromArray<float>(obj.attr("bottleneck_depth"), std::string(schema::kBottleneckDepth), {h, w});
  const auto pose_rows =
      FromArray<double>(obj.attr("obs_pose"), std::string(schema::kObsPose), {-1, 4}, &dims);
  const py::ssize_t n = dims[0];
  d.obs_pose = PosesFrom(pose_rows);
  d.obs_label =
      PosesFrom(FromArray<double>(obj.attr("obs_label"), std::string(schema::kObsLabel), {n, 4}));
  d.obs_rgb =
      FromArray<std::uint8_t>(obj.attr("obs_rgb"), std::string(schema::kObsRgb), {n, h, w, 3});
  d.obs_depth = FromArray<float>(obj.attr("obs_depth"), std::string(schema::kObsDepth), {n, h, w});
  const auto twist_rows =
      FromArray<double>(obj.attr("traj_twist"), std::string(schema::kTrajTwist), {-1, 6}, &dims);
  const py::ssize_t t = dims[0];
  d.traj_twist.resize(static_cast<size_t>(t));
  for (size_t k = 0; k < d.traj_twist.size(); ++k) {
    const double* r = &twist_rows[6 * k];
    d.traj_twist[k].v = Vec3(r[0], r[1], r[2]);
    d.traj_twist[k].w = Vec3(r[3], r[4], r[5]);
  }
  d.traj_gripper =
      FromArray<double>(obj.attr("traj_gripper"), std::string(schema::kTrajGripper), {t});
  // The frames are optional: None (or no such attribute) is a demonstration without them.
  py::object frame_rgb = py::getattr(obj, "traj_rgb", py::none()),
             frame_depth = py::getattr(obj, "traj_depth", py::none());
  if (!frame_rgb.is_none() || !frame_depth.is_none()) {
    d.traj_rgb = FromArray<std::uint8_t>(frame_rgb, std::string(schema::kTrajRgb), {t, h, w, 3});
    d.traj_depth = FromArray<float>(frame_depth, std::string(schema::kTrajDepth), {t, h, w});
  }
  // The approach is optional too: None twists = none (its frames may be None alone, loaded
  // without observations).
  py::object a_twist = py::getattr(obj, "approach_twist", py::none());
  if (!a_twist.is_none()) {
    const auto rows =
        FromArray<double>(a_twist, std::string(schema::kApproachTwist), {-1, 6}, &dims);
    const py::ssize_t a = dims[0];
    d.approach_twist.resize(static_cast<size_t>(a));
    for (size_t k = 0; k < d.approach_twist.size(); ++k) {
      d.approach_twist[k].v = Vec3(rows[6 * k], rows[6 * k + 1], rows[6 * k + 2]);
      d.approach_twist[k].w = Vec3(rows[6 * k + 3], rows[6 * k + 4], rows[6 * k + 5]);
    }
    d.approach_gripper = FromArray<double>(py::getattr(obj, "approach_gripper", py::none()),
                                           std::string(schema::kApproachGripper), {a});
    py::object a_rgb = py::getattr(obj, "approach_rgb", py::none()),
               a_depth = py::getattr(obj, "approach_depth", py::none());
    if (!a_rgb.is_none() || !a_depth.is_none()) {
      d.approach_rgb =
          FromArray<std::uint8_t>(a_rgb, std::string(schema::kApproachRgb), {a, h, w, 3});
      d.approach_depth = FromArray<float>(a_depth, std::string(schema::kApproachDepth), {a, h, w});
    }
  }
  d.dt = obj.attr("dt").cast<double>();
  d.attributes_json = py::module_::import("json")
                          .attr("dumps")(obj.attr("attributes"), py::arg("sort_keys") = true)
                          .cast<std::string>();
  return d;
}

py::object DemoToPython(Demonstration&& d) {
  py::object cls = py::module_::import("rarbot.buffer.demonstration").attr("Demonstration");
  const py::ssize_t h = d.height(), w = d.width(),
                    n = static_cast<py::ssize_t>(d.num_observations());
  const py::ssize_t t = static_cast<py::ssize_t>(d.num_steps());
  std::vector<double> twist_rows;
  twist_rows.reserve(d.traj_twist.size() * 6);
  for (const Twist& tw : d.traj_twist)
    twist_rows.insert(twist_rows.end(),
                      {tw.v.x(), tw.v.y(), tw.v.z(), tw.w.x(), tw.w.y(), tw.w.z()});
  const Pose4& b = d.bottleneck_pose;
  py::object frame_rgb = py::none(), frame_depth = py::none();
  if (d.has_frames()) {
    frame_rgb = ToArray(std::move(d.traj_rgb), {t, h, w, 3});
    frame_depth = ToArray(std::move(d.traj_depth), {t, h, w});
  }
  py::object a_twist = py::none(), a_gripper = py::none(), a_rgb = py::none(), a_depth = py::none();
  if (d.has_approach()) {
    const py::ssize_t a = static_cast<py::ssize_t>(d.num_approach_steps());
    std::vector<double> rows;
    rows.reserve(d.approach_twist.size() * 6);
    for (const Twist& tw : d.approach_twist)
      rows.insert(rows.end(), {tw.v.x(), tw.v.y(), tw.v.z(), tw.w.x(), tw.w.y(), tw.w.z()});
    a_twist = ToArray(std::move(rows), {a, 6});
    a_gripper = ToArray(std::move(d.approach_gripper), {a});
    if (!d.approach_rgb.empty()) {
      a_rgb = ToArray(std::move(d.approach_rgb), {a, h, w, 3});
      a_depth = ToArray(std::move(d.approach_depth), {a, h, w});
    }
  }
  return cls(py::arg("object_id") = d.object_id, py::arg("object_class") = d.object_class,
             py::arg("task") = d.task, py::arg("split") = d.split,
             py::arg("bottleneck_pose") = ToArray(std::vector<double>{b.x, b.y, b.z, b.theta}, {4}),
             py::arg("bottleneck_rgb") = ToArray(std::move(d.bottleneck.rgb), {h, w, 3}),
             py::arg("bottleneck_depth") = ToArray(std::move(d.bottleneck.depth), {h, w}),
             py::arg("obs_rgb") = ToArray(std::move(d.obs_rgb), {n, h, w, 3}),
             py::arg("obs_depth") = ToArray(std::move(d.obs_depth), {n, h, w}),
             py::arg("obs_pose") = PosesTo(d.obs_pose), py::arg("obs_label") = PosesTo(d.obs_label),
             py::arg("traj_twist") = ToArray(std::move(twist_rows), {t, 6}),
             py::arg("traj_gripper") = ToArray(std::move(d.traj_gripper), {t}),
             py::arg("dt") = d.dt, py::arg("traj_rgb") = frame_rgb,
             py::arg("traj_depth") = frame_depth, py::arg("approach_twist") = a_twist,
             py::arg("approach_gripper") = a_gripper, py::arg("approach_rgb") = a_rgb,
             py::arg("approach_depth") = a_depth,
             py::arg("attributes") = py::module_::import("json").attr("loads")(d.attributes_json));
}

py::dict EntryToDict(const DemoEntry& e) {
  py::dict out;
  out[std::string(schema::kEntryName).c_str()] = e.name;
  out[std::string(schema::kEntryFile).c_str()] = e.file;
  out[std::string(schema::kEntryObjectId).c_str()] = e.object_id;
  out[std::string(schema::kEntryObjectClass).c_str()] = e.object_class;
  out[std::string(schema::kEntryTask).c_str()] = e.task;
  out[std::string(schema::kEntrySplit).c_str()] = e.split;
  out[std::string(schema::kEntryNumObservations).c_str()] = e.num_observations;
  out[std::string(schema::kEntryImageHeight).c_str()] = e.image_height;
  out[std::string(schema::kEntryImageWidth).c_str()] = e.image_width;
  out[std::string(schema::kEntrySha256).c_str()] = e.sha256;
  return out;
}

}  // namespace

void BindBuffer(py::module_& m) {
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const BufferError& e) {
      TranslateBufferError(e);
    }
  });

  py::class_<MemoryBuffer>(
      m, "MemoryBuffer",
      "The C++ memory buffer (rarbot::MemoryBuffer); same files as rarbot.buffer.MemoryBuffer.")
      .def_static(
          "create", [](const std::filesystem::path& p) { return MemoryBuffer::Create(p); },
          py::arg("path"),
          "Creates an empty buffer directory (an empty dir or empty buffer is fine).")
      .def_static(
          "open",
          [](const std::filesystem::path& p, bool skip_invalid, bool verify_checksums) {
            py::gil_scoped_release release;
            return MemoryBuffer::Open(p, OpenOptions{skip_invalid, verify_checksums});
          },
          py::arg("path"), py::arg("skip_invalid") = false, py::arg("verify_checksums") = false)
      .def(
          "append",
          [](MemoryBuffer& b, py::handle demo, int gzip_level, bool checksum) {
            Demonstration d = DemoFromPython(demo);
            py::gil_scoped_release release;
            return b.Append(d, WriteOptions{gzip_level, checksum});
          },
          py::arg("demo"), py::arg("gzip_level") = 0, py::arg("checksum") = true,
          "Appends a rarbot.buffer.Demonstration; returns its name.")
      .def(
          "replace",
          [](MemoryBuffer& b, const std::string& name, py::handle demo, int gzip_level,
             bool checksum) {
            Demonstration d = DemoFromPython(demo);
            py::gil_scoped_release release;
            return b.Replace(name, d, WriteOptions{gzip_level, checksum});
          },
          py::arg("name"), py::arg("demo"), py::arg("gzip_level") = 0, py::arg("checksum") = true,
          "Replaces demonstration `name` (its manifest place kept, its features dropped) by a "
          "rarbot.buffer.Demonstration in one manifest write; returns the new name.")
      .def("names", &MemoryBuffer::Names)
      .def_property_readonly("entries",
                             [](const MemoryBuffer& b) {
                               py::list out;
                               for (const DemoEntry& e : b.Entries()) out.append(EntryToDict(e));
                               return out;
                             })
      .def_property_readonly("invalid",
                             [](const MemoryBuffer& b) {
                               py::list out;
                               for (const InvalidDemo& d : b.Invalid())
                                 out.append(py::make_tuple(d.file, d.reason));
                               return out;
                             })
      .def_property_readonly("ignored", &MemoryBuffer::Ignored)
      .def_property_readonly("path", &MemoryBuffer::path)
      .def("__len__", &MemoryBuffer::size)
      .def(
          "load",
          [](const MemoryBuffer& b, const std::string& name, bool observations) {
            Demonstration d;
            {
              py::gil_scoped_release release;
              d = b.Load(name, observations);
            }
            return DemoToPython(std::move(d));
          },
          py::arg("name"), py::arg("observations") = true)
      .def(
          "write_features",
          [](MemoryBuffer& b, const std::string& encoder, const std::string& weights_hash,
             const py::dict& feats) {
            FeatureSet set;
            for (auto item : feats) {
              const std::string name = py::cast<std::string>(item.first);
              auto pair = py::reinterpret_borrow<py::tuple>(item.second);
              if (pair.size() != 2)
                throw BufferError(Kind::kShape, kSource, name, "a pair (obs, bottleneck)",
                                  "another length");
              std::vector<py::ssize_t> dims;
              auto bott = FromArray<float>(pair[1], name + "/bottleneck", {-1}, &dims);
              auto obs = FromArray<float>(pair[0], name + "/obs", {-1, dims[0]});
              set.Add(name, obs, bott);
            }
            py::gil_scoped_release release;
            b.WriteFeatures(encoder, weights_hash, set);
          },
          py::arg("encoder"), py::arg("weights_hash"), py::arg("feats"))
      .def(
          "read_features",
          [](const MemoryBuffer& b, const std::string& encoder, const std::string& weights_hash) {
            FeatureSet set = b.ReadFeatures(encoder, weights_hash);
            std::vector<py::array_t<float>> obs = RowsPerDemo(
                set.obs, set.row_demo, set.num_demos(), set.dim, [](size_t) { return true; });
            const size_t d = static_cast<size_t>(set.dim);
            py::dict out;
            for (size_t k = 0; k < set.num_demos(); ++k) {
              std::vector<float> bott(set.bottleneck.begin() + static_cast<long>(k * d),
                                      set.bottleneck.begin() + static_cast<long>((k + 1) * d));
              out[py::str(set.demo_names[k])] =
                  py::make_tuple(obs[k], ToArray(std::move(bott), {set.dim}));
            }
            return out;
          },
          py::arg("encoder"), py::arg("weights_hash"),
          "dict demo name -> (obs f32[I, D], bottleneck f32[D]).")
      .def(
          "read_feature_matrix",
          [](const MemoryBuffer& b, const std::string& encoder, const std::string& weights_hash) {
            FeatureSet set = b.ReadFeatures(encoder, weights_hash);
            const auto rows = static_cast<py::ssize_t>(set.rows()),
                       demos = static_cast<py::ssize_t>(set.num_demos());
            py::dict out;
            out["demo_names"] = set.demo_names;
            out["obs"] = ToArray(std::move(set.obs), {rows, set.dim});
            out["row_demo"] = ToArray(std::move(set.row_demo), {rows});
            out["row_obs"] = ToArray(std::move(set.row_obs), {rows});
            out["bottleneck"] = ToArray(std::move(set.bottleneck), {demos, set.dim});
            return out;
          },
          py::arg("encoder"), py::arg("weights_hash"),
          "The runtime's layout: demo_names, obs f32[R, D], row_demo i32[R], row_obs i32[R], "
          "bottleneck f32[N, D].")
      .def("feature_keys", &MemoryBuffer::FeatureKeys)
      .def(
          "write_frame_features",
          [](MemoryBuffer& b, const std::string& encoder, const std::string& weights_hash,
             const py::dict& feats, const py::object& approach) {
            FrameFeatureSet set;
            py::dict app = approach.is_none() ? py::dict() : py::dict(approach);
            for (auto item : app)
              if (!feats.contains(item.first))
                throw BufferError(
                    Kind::kInvalid, kSource,
                    py::cast<std::string>(item.first) + "/" + std::string(schema::kFeatApproach),
                    "the frames' features of the same demo beside it", "none");
            for (auto item : feats) {
              const std::string name = py::cast<std::string>(item.first);
              std::vector<py::ssize_t> dims;
              auto frames = FromArray<float>(
                  item.second, name + "/" + std::string(schema::kFeatFrames), {-1, -1}, &dims);
              std::vector<float> rows;
              if (app.contains(item.first))
                rows = FromArray<float>(app[item.first],
                                        name + "/" + std::string(schema::kFeatApproach),
                                        {-1, dims[1]});
              set.Add(name, frames, static_cast<int>(dims[1]), rows);
            }
            py::gil_scoped_release release;
            b.WriteFrameFeatures(encoder, weights_hash, set);
          },
          py::arg("encoder"), py::arg("weights_hash"), py::arg("feats"),
          py::arg("approach") = py::none(),
          "Adds (or replaces) demos' frame features: dict demo name -> f32[T, D]; approach: "
          "dict demo name -> f32[A, D] of its approach frames (a demo in feats only).")
      .def(
          "read_frame_features",
          [](const MemoryBuffer& b, const std::string& encoder, const std::string& weights_hash,
             const std::string& segment) {
            if (segment != "trajectory" && segment != "approach" && segment != "all")
              throw py::value_error(
                  "segment: expected \"trajectory\", \"approach\" or \"all\", got \"" + segment +
                  "\"");
            FrameFeatureSet set = b.ReadFrameFeatures(encoder, weights_hash);
            std::vector<py::array_t<float>> rows =
                RowsPerDemo(set.frames, set.row_demo, set.num_demos(), set.dim, [&](size_t r) {
                  const bool a = set.IsApproach(r);
                  return segment == "all" || a == (segment == "approach");
                });
            py::dict out;
            for (size_t k = 0; k < set.num_demos(); ++k) {
              if (segment == "approach" && rows[k].shape(0) == 0) continue;  // demos with one
              out[py::str(set.demo_names[k])] = rows[k];
            }
            return out;
          },
          py::arg("encoder"), py::arg("weights_hash"), py::arg("segment") = "trajectory",
          "dict demo name -> frame features: segment \"trajectory\" f32[T, D] (every demo), "
          "\"approach\" f32[A, D] (demos with approach features), \"all\" f32[A + T, D] "
          "(the approach's rows first).")
      .def("frame_feature_keys", &MemoryBuffer::FrameFeatureKeys)
      .def("__repr__", [](const MemoryBuffer& b) {
        return "<rarbot._core.MemoryBuffer " + b.path().string() + " with " +
               std::to_string(b.size()) + " demonstrations>";
      });
}

}  // namespace rarbot::bindings
