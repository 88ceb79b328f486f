// Python bindings for cpp/src/geometry: Pose4, Twist, angle wrapping, the paper's 4-DoF
// displacement (single and batched) and the exact SE(3) maps. SE(3) poses cross the boundary
// as (4, 4) float64 numpy arrays, Pose4 as (4,) and twists as (6,) = (v, w).
#include "rarbot/geometry.h"

#include <pybind11/numpy.h>
#include <pybind11/operators.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "bindings.h"
#include "numpy_checks.h"
#include "rarbot/collection_poses.h"

namespace py = pybind11;

namespace rarbot::bindings {
namespace {

// Tolerance for accepting a (4, 4) array as a rigid transform: float32 round trips and
// products of a few transforms stay far below it; a scaled or sheared matrix does not.
constexpr double kRigidTolerance = 1e-6;

py::array_t<double> ToNumpy(const Eigen::Vector4d& v) {
  py::array_t<double> out(4);
  std::copy(v.data(), v.data() + 4, out.mutable_data());
  return out;
}

py::array_t<double> ToNumpy(const Vec3& v) {
  py::array_t<double> out(3);
  std::copy(v.data(), v.data() + 3, out.mutable_data());
  return out;
}

py::array_t<double> ToNumpy(const Vec6& v) {
  py::array_t<double> out(6);
  std::copy(v.data(), v.data() + 6, out.mutable_data());
  return out;
}

py::array_t<double> ToNumpy(const SE3& T) {
  py::array_t<double> out({4, 4});
  double* dst = out.mutable_data();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) dst[4 * r + c] = T.matrix()(r, c);
  return out;
}

Pose4 Pose4FromNumpy(const py::handle& obj, const std::string& where) {
  const auto a = Float64WithShape(obj, where, {4}, "(4,) = (x, y, z, theta)");
  const double* d = a.data();
  return {d[0], d[1], d[2], d[3]};
}

Vec3 Vec3FromNumpy(const py::handle& obj, const std::string& where) {
  const auto a = Float64WithShape(obj, where, {3}, "(3,)");
  return {a.data()[0], a.data()[1], a.data()[2]};
}

Vec6 Vec6FromNumpy(const py::handle& obj, const std::string& where) {
  const auto a = Float64WithShape(obj, where, {6}, "(6,) = (vx, vy, vz, wx, wy, wz)");
  Vec6 xi;
  std::copy(a.data(), a.data() + 6, xi.data());
  return xi;
}

// A (4, 4) rigid transform, checked: finite, orthonormal rotation with det +1, last row 0 0 0 1.
SE3 SE3FromNumpy(const py::handle& obj, const std::string& where) {
  const auto a = Float64WithShape(obj, where, {4, 4}, "(4, 4) (a homogeneous rigid transform)");
  Eigen::Matrix4d M;
  const double* d = a.data();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = d[4 * r + c];
  if (!M.allFinite()) throw py::value_error(where + ": expected finite values, got NaN or inf");
  const double row_error = (M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff();
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  const double ortho_error =
      (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (row_error > kRigidTolerance || ortho_error > kRigidTolerance || R.determinant() < 0) {
    throw py::value_error(where +
                          ": expected a rigid transform (orthonormal rotation with det +1, last "
                          "row [0, 0, 0, 1]); got |R^T R - I| = " +
                          std::to_string(ortho_error) +
                          ", det R = " + std::to_string(R.determinant()) + ", last-row error " +
                          std::to_string(row_error));
  }
  SE3 T;
  T.matrix() = M;
  return T;
}

// A (4,) pose or an (N, 4) batch, as a float64 array; N is 0 for a single pose.
struct PoseBatch {
  py::array_t<double, py::array::c_style> data;
  py::ssize_t rows;  // 0 for a single (4,) pose
  const double* Row(py::ssize_t i) const { return data.data() + (rows ? 4 * i : 0); }
};

PoseBatch PoseBatchFromNumpy(const py::handle& obj, const std::string& where) {
  py::array a = AsArray(obj, where);
  if (!HasShape(a, {4}) && !HasShape(a, {kAnySize, 4})) ThrowShape(a, where, "(4,) or (N, 4)");
  return {AsFloat64(a, where), a.ndim() == 2 ? a.shape(0) : 0};
}

// Applies `op` row by row to two pose arrays that broadcast like numpy: (4,) with (N, 4), or
// equal N. The loop runs without the GIL.
template <typename Op>
py::array_t<double> BatchPoses(const char* fn, const char* name_a, const py::handle& a_obj,
                               const char* name_b, const py::handle& b_obj, Op op) {
  const PoseBatch a = PoseBatchFromNumpy(a_obj, std::string(fn) + ": " + name_a);
  const PoseBatch b = PoseBatchFromNumpy(b_obj, std::string(fn) + ": " + name_b);
  if (a.rows && b.rows && a.rows != b.rows) {
    throw py::value_error(std::string(fn) + ": " + name_a + " has " + std::to_string(a.rows) +
                          " rows but " + name_b + " has " + std::to_string(b.rows) +
                          "; expected equal N, or one of them of shape (4,)");
  }
  const py::ssize_t rows = std::max(a.rows, b.rows);
  py::array_t<double> out =
      rows ? py::array_t<double>({rows, py::ssize_t{4}}) : py::array_t<double>(4);
  double* dst = out.mutable_data();
  {
    py::gil_scoped_release release;
    const py::ssize_t n = std::max<py::ssize_t>(rows, 1);
    for (py::ssize_t i = 0; i < n; ++i) {
      const double* pa = a.Row(i);
      const double* pb = b.Row(i);
      const Pose4 r = op(Pose4{pa[0], pa[1], pa[2], pa[3]}, Pose4{pb[0], pb[1], pb[2], pb[3]});
      dst[4 * i + 0] = r.x;
      dst[4 * i + 1] = r.y;
      dst[4 * i + 2] = r.z;
      dst[4 * i + 3] = r.theta;
    }
  }
  return out;
}

void BindPose4(py::module_& m) {
  py::class_<Pose4>(m, "Pose4",
                    "The paper's 4-DoF pose (x, y, z, theta) in the world frame, or a 4-DoF "
                    "displacement in an end-effector yaw frame (metres, radians).")
      .def(py::init([](double x, double y, double z, double theta) {
             return Pose4{x, y, z, theta};
           }),
           py::arg("x") = 0.0, py::arg("y") = 0.0, py::arg("z") = 0.0, py::arg("theta") = 0.0)
      .def_readwrite("x", &Pose4::x)
      .def_readwrite("y", &Pose4::y)
      .def_readwrite("z", &Pose4::z)
      .def_readwrite("theta", &Pose4::theta)
      .def(
          "to_numpy", [](const Pose4& p) { return ToNumpy(p.ToVector()); },
          "(4,) float64 array (x, y, z, theta).")
      .def_static(
          "from_numpy",
          [](const py::object& a) { return Pose4FromNumpy(a, "Pose4.from_numpy: a"); },
          py::arg("a"), "Pose4 from a (4,) array (x, y, z, theta).")
      .def(
          "translation", [](const Pose4& p) { return ToNumpy(p.Translation()); },
          "(3,) array (x, y, z).")
      .def("is_finite", [](const Pose4& p) { return IsFinite(p); })
      .def(
          "__array__",
          [](const Pose4& p, const py::object& dtype, const py::object& /*copy*/) {
            py::array a = ToNumpy(p.ToVector());
            return dtype.is_none() ? a : py::array(a.attr("astype")(dtype));
          },
          py::arg("dtype") = py::none(), py::arg("copy") = py::none())
      .def("__repr__", [](const Pose4& p) { return ToString(p); })
      .def(py::self == py::self)
      .def(py::self != py::self)
      .def(py::pickle([](const Pose4& p) { return py::make_tuple(p.x, p.y, p.z, p.theta); },
                      [](const py::tuple& t) {
                        if (t.size() != 4)
                          throw py::value_error("Pose4.__setstate__: expected 4 values");
                        return Pose4{t[0].cast<double>(), t[1].cast<double>(), t[2].cast<double>(),
                                     t[3].cast<double>()};
                      }));
}

void BindTwist(py::module_& m) {
  py::class_<Twist>(m, "Twist",
                    "End-effector-frame twist: linear velocity v (m/s, (3,)) and angular velocity "
                    "w (rad/s, (3,)).")
      .def(py::init([](const py::object& v, const py::object& w) {
             Twist t;
             if (!v.is_none()) t.v = Vec3FromNumpy(v, "Twist: v");
             if (!w.is_none()) t.w = Vec3FromNumpy(w, "Twist: w");
             return t;
           }),
           py::arg("v") = py::none(), py::arg("w") = py::none())
      .def_property(
          "v", [](const Twist& t) { return ToNumpy(t.v); },
          [](Twist& t, const py::object& v) { t.v = Vec3FromNumpy(v, "Twist.v"); })
      .def_property(
          "w", [](const Twist& t) { return ToNumpy(t.w); },
          [](Twist& t, const py::object& w) { t.w = Vec3FromNumpy(w, "Twist.w"); })
      .def(
          "to_numpy", [](const Twist& t) { return ToNumpy(t.ToVector()); }, "(6,) array (v, w).")
      .def_static(
          "from_numpy",
          [](const py::object& a) {
            return Twist::FromVector(Vec6FromNumpy(a, "Twist.from_numpy: a"));
          },
          py::arg("a"))
      .def("__eq__", [](const Twist& a, const Twist& b) { return a.v == b.v && a.w == b.w; })
      .def("__repr__",
           [](const Twist& t) {
             const auto list = [](const Vec3& u) {
               return "[" + std::string(py::repr(py::float_(u.x()))) + ", " +
                      std::string(py::repr(py::float_(u.y()))) + ", " +
                      std::string(py::repr(py::float_(u.z()))) + "]";
             };
             return "Twist(v=" + list(t.v) + ", w=" + list(t.w) + ")";
           })
      .def(py::pickle([](const Twist& t) { return py::make_tuple(ToNumpy(t.v), ToNumpy(t.w)); },
                      [](const py::tuple& s) {
                        if (s.size() != 2)
                          throw py::value_error("Twist.__setstate__: expected (v, w)");
                        return Twist{Vec3FromNumpy(s[0], "Twist.__setstate__: v"),
                                     Vec3FromNumpy(s[1], "Twist.__setstate__: w")};
                      }));
}

}  // namespace

py::array_t<double> Se3ToNumpy(const SE3& T) { return ToNumpy(T); }
SE3 Se3FromNumpy(const py::handle& obj, const std::string& where) {
  return SE3FromNumpy(obj, where);
}

void BindGeometry(py::module_& m) {
  BindPose4(m);
  BindTwist(m);

  m.def("wrap_angle", py::vectorize(&WrapAngle), py::arg("angle"),
        "Wraps angles (scalar or array) to [-pi, pi); +pi maps to -pi.");
  m.def(
      "gripper_down", [] { return ToNumpy(GripperDown()); },
      "(4, 4) rotation by pi about x: the gripper relative to its yaw frame.");
  m.def(
      "yaw_frame_to_se3", [](const Pose4& p) { return ToNumpy(YawFrameToSE3(p)); }, py::arg("pose"),
      "4-DoF world pose -> (4, 4) pose of the yaw frame (z up).");
  m.def(
      "end_effector_to_se3", [](const Pose4& p) { return ToNumpy(EndEffectorToSE3(p)); },
      py::arg("pose"), "4-DoF world pose -> (4, 4) pose T_WE of the (downward) end-effector.");
  m.def(
      "yaw_frame_from_se3",
      [](const py::object& T) { return YawFrameFromSE3(SE3FromNumpy(T, "yaw_frame_from_se3: T")); },
      py::arg("T"), "(4, 4) yaw-frame pose -> Pose4 (roll/pitch dropped).");
  m.def(
      "end_effector_from_se3",
      [](const py::object& T) {
        return EndEffectorFromSE3(SE3FromNumpy(T, "end_effector_from_se3: T"));
      },
      py::arg("T"),
      "(4, 4) end-effector pose T_WE -> Pose4 (yaw of the projected gripper x axis).");
  m.def("displacement_in_end_effector", &DisplacementInEndEffector, py::arg("p"), py::arg("b"),
        "Algorithm 1: d^E, the displacement in p's yaw frame that brings p to b.");
  m.def("apply_displacement", &ApplyDisplacement, py::arg("p"), py::arg("d"),
        "The world pose reached by applying displacement d (p's yaw frame) to p.");
  m.def(
      "displacements_in_end_effector",
      [](const py::object& p, const py::object& b) {
        return BatchPoses("displacements_in_end_effector", "p", p, "b", b,
                          &DisplacementInEndEffector);
      },
      py::arg("p"), py::arg("b"),
      "Batched displacement_in_end_effector: p (N, 4) or (4,), b (N, 4) or (4,) -> (N, 4).");
  m.def(
      "apply_displacements",
      [](const py::object& p, const py::object& d) {
        return BatchPoses("apply_displacements", "p", p, "d", d, &ApplyDisplacement);
      },
      py::arg("p"), py::arg("d"),
      "Batched apply_displacement: p (N, 4) or (4,), d (N, 4) or (4,) -> (N, 4).");
  m.def(
      "exp_se3",
      [](const py::object& xi) { return ToNumpy(ExpSE3(Vec6FromNumpy(xi, "exp_se3: xi"))); },
      py::arg("xi"), "Exact SE(3) exponential of xi = (v, w), (6,) -> (4, 4).");
  m.def(
      "log_se3", [](const py::object& T) { return ToNumpy(LogSE3(SE3FromNumpy(T, "log_se3: T"))); },
      py::arg("T"), "Exact SE(3) logarithm, (4, 4) -> (6,) = (v, w) with |w| <= pi.");
  m.def(
      "integrate_twist",
      [](const py::object& T, const Twist& twist, double dt) {
        return ToNumpy(IntegrateTwist(SE3FromNumpy(T, "integrate_twist: T_WE"), twist, dt));
      },
      py::arg("T_WE"), py::arg("twist"), py::arg("dt"),
      "T_WE(t + dt) = T_WE(t) @ exp_se3(dt * twist) for a constant end-effector-frame twist.");
  m.def(
      "twist_between",
      [](const py::object& from, const py::object& to, double dt) {
        if (!(dt > 0))
          throw py::value_error("twist_between: dt: expected > 0, got " + std::to_string(dt));
        return TwistBetween(SE3FromNumpy(from, "twist_between: from_T"),
                            SE3FromNumpy(to, "twist_between: to_T"), dt);
      },
      py::arg("from_T"), py::arg("to_T"), py::arg("dt"),
      "The constant end-effector-frame twist that moves from_T to to_T in dt seconds.");

  py::class_<PoseSampler>(m, "PoseSampler",
                          "Algorithm 1's pose distribution around a bottleneck (metres, radians).")
      .def(py::init<>())
      .def_readwrite("near_fraction", &PoseSampler::near_fraction)
      .def_readwrite("near_sigma_xy", &PoseSampler::near_sigma_xy)
      .def_readwrite("near_sigma_z", &PoseSampler::near_sigma_z)
      .def_readwrite("near_sigma_theta", &PoseSampler::near_sigma_theta)
      .def_readwrite("far_yaw_range", &PoseSampler::far_yaw_range)
      .def_readwrite("max_yaw_turn", &PoseSampler::max_yaw_turn,
                     "rad: no pose's yaw further than this from the bottleneck's (0: no bound)")
      .def_readwrite("min_height_above_bottleneck", &PoseSampler::min_height_above_bottleneck)
      .def_readwrite("max_height", &PoseSampler::max_height)
      .def_readwrite("table_margin", &PoseSampler::table_margin)
      .def_readwrite("far_view_fraction", &PoseSampler::far_view_fraction);
  py::class_<SamplingRegion>(m, "SamplingRegion",
                             "Where collection poses may go: the end-effector box and the camera "
                             "geometry that keeps the bottleneck in view.")
      .def(py::init<>())
      .def_readwrite("x_min", &SamplingRegion::x_min)
      .def_readwrite("x_max", &SamplingRegion::x_max)
      .def_readwrite("y_min", &SamplingRegion::y_min)
      .def_readwrite("y_max", &SamplingRegion::y_max)
      .def_readwrite("z_max", &SamplingRegion::z_max)
      .def_property(
          "camera_in_yaw_frame",
          [](const SamplingRegion& r) { return ToNumpy(r.camera_in_yaw_frame); },
          [](SamplingRegion& r, const py::object& v) {
            r.camera_in_yaw_frame = Vec3FromNumpy(v, "SamplingRegion.camera_in_yaw_frame");
          })
      .def_readwrite("tan_half_fovy", &SamplingRegion::tan_half_fovy)
      .def_readwrite("view_surface_z", &SamplingRegion::view_surface_z);
  m.def(
      "sample_collection_poses",
      [](const SamplingRegion& region, const Pose4& bottleneck, int count, std::uint64_t seed,
         const PoseSampler& sampler) {
        try {
          return SampleCollectionPoses(region, bottleneck, count, seed, sampler);
        } catch (const std::invalid_argument& e) {
          throw py::value_error(e.what());
        }
      },
      py::arg("region"), py::arg("bottleneck"), py::arg("count"), py::arg("seed") = 0,
      py::arg("sampler") = PoseSampler{},
      "Algorithm 1's visited poses around `bottleneck` (list of Pose4, deterministic from seed).");
}

}  // namespace rarbot::bindings
