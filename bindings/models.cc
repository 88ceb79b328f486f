// Python bindings for the LibTorch model loaders (cpp/include/rarbot/models/): the exact C++
// code path the runtime and rarbot-deploy run, reachable from Python for parity checks
// (Python eager vs TorchScript in Python vs LibTorch in C++) and for research scripts.
// Images cross as rarbot._core.RgbdImage (numpy in, numpy out); ModelError becomes the Python
// exception rarbot._core.ModelError (a ValueError: every one names the file, field or input).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <string>
#include <vector>

#include "bindings.h"
#include "rarbot/models/alignment_model.h"
#include "rarbot/models/encoder_model.h"
#include "rarbot/models/manifest.h"

namespace py = pybind11;

namespace rarbot::bindings {
namespace {

ModelOptions Options(int threads, bool verify_sha256, bool use_backend) {
  if (threads < 0) throw py::value_error("threads: expected >= 0 (0 = LibTorch's default)");
  ModelOptions o;
  o.intra_op_threads = threads;
  o.verify_sha256 = verify_sha256;
  o.use_backend = use_backend;
  return o;
}

py::dict ManifestDict(const ModelManifest& m) {
  py::dict d;
  d["file"] = m.file.string();
  d["format"] = m.format;
  d["kind"] = m.kind;
  d["name"] = m.name;
  d["artifact"] = m.artifact;
  d["config_hash"] = m.config_hash;
  d["backbone"] = m.backbone;
  if (m.encoder) {
    d["encoder"] = py::dict(py::arg("name") = m.encoder->name,
                            py::arg("weights_hash") = m.encoder->weights_hash,
                            py::arg("dim") = m.encoder->dim);
  }
  return d;
}

}  // namespace

void BindModels(py::module_& m) {
  py::register_exception<ModelError>(m, "ModelError", PyExc_ValueError);

  py::class_<AlignmentModel>(m, "AlignmentModel",
                             "TorchScript alignment network f(o_live, o_goal) -> d^E, run by "
                             "LibTorch (models/<name>/ with manifest.json).")
      .def_static(
          "load",
          [](const std::filesystem::path& dir, int threads, bool verify_sha256, bool use_backend) {
            return AlignmentModel::Load(dir, Options(threads, verify_sha256, use_backend));
          },
          py::arg("dir"), py::arg("threads") = 0, py::arg("verify_sha256") = true,
          py::arg("use_backend") = true,
          "Loads and checks the manifest (kind, sha256, input spec); ModelError names the file "
          "and field.")
      .def(
          "predict",
          [](const AlignmentModel& self, const RgbdImage& live, const RgbdImage& goal) {
            py::gil_scoped_release release;  // LibTorch forward: no Python objects touched
            return self.Predict(live, goal);
          },
          py::arg("live"), py::arg("goal"),
          "Displacement d^E (x, y, z in metres, theta in radians) from the live to the goal view.")
      .def(
          "predict_batch",
          [](const AlignmentModel& self, const std::vector<RgbdImage>& live,
             const std::vector<RgbdImage>& goal) {
            if (live.size() != goal.size())
              throw py::value_error(
                  "predict_batch: live and goal: expected lists of equal "
                  "length, got " +
                  std::to_string(live.size()) + " and " + std::to_string(goal.size()));
            py::gil_scoped_release release;
            return self.PredictBatch(live, goal);
          },
          py::arg("live"), py::arg("goal"))
      .def_property_readonly("backend", &AlignmentModel::BackendName,
                             "What predict runs: \"aoti\" (the manifest's backend) or "
                             "\"torchscript\".")
      .def_property_readonly(
          "manifest", [](const AlignmentModel& self) { return ManifestDict(self.manifest()); });

  py::class_<EncoderModel>(m, "EncoderModel",
                           "TorchScript retrieval encoder (L2-normalised features), run by "
                           "LibTorch (models/<name>/ with manifest.json).")
      .def_static(
          "load",
          [](const std::filesystem::path& dir, int threads, bool verify_sha256, bool use_backend) {
            return EncoderModel::Load(dir, Options(threads, verify_sha256, use_backend));
          },
          py::arg("dir"), py::arg("threads") = 0, py::arg("verify_sha256") = true,
          py::arg("use_backend") = true)
      .def(
          "encode",
          [](const EncoderModel& self, const RgbdImage& image) {
            py::array_t<float> out(py::ssize_t{self.Dim()});
            {
              py::gil_scoped_release release;
              self.Encode(image, std::span<float>(out.mutable_data(), out.size()));
            }
            return out;
          },
          py::arg("image"), "float32 (D,) feature of one observation.")
      .def_property_readonly("dim", &EncoderModel::Dim)
      .def_property_readonly("encoder_name", &EncoderModel::EncoderName)
      .def_property_readonly("weights_hash", &EncoderModel::WeightsHash)
      .def_property_readonly("backend", &EncoderModel::BackendName,
                             "What encode runs: \"aoti\" (the manifest's backend) or "
                             "\"torchscript\".")
      .def_property_readonly(
          "manifest", [](const EncoderModel& self) { return ManifestDict(self.manifest()); });
}

}  // namespace rarbot::bindings
