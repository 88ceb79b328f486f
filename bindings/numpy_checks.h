// Shape and dtype checks for numpy arguments, shared by the bindings/<component>.cc files.
// Every failure is a ValueError that names the function, the argument, the expected shape or
// dtype and what was passed, e.g.
//   "displacements_in_end_effector: p: expected shape (N, 4), got (3, 5)".
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <initializer_list>
#include <string>
#include <vector>

namespace rarbot::bindings {

// Dimension wildcard in an expected shape: any size (printed as its name, e.g. N).
inline constexpr pybind11::ssize_t kAnySize = -1;

inline std::string ShapeString(const pybind11::array& a) {
  std::string out = "(";
  for (pybind11::ssize_t i = 0; i < a.ndim(); ++i) {
    if (i) out += ", ";
    out += std::to_string(a.shape(i));
  }
  return out + (a.ndim() == 1 ? ",)" : ")");
}

// The argument as a numpy array (lists and scalars are converted), or ValueError.
inline pybind11::array AsArray(const pybind11::handle& obj, const std::string& where) {
  pybind11::array a = pybind11::array::ensure(obj);
  if (!a) {
    PyErr_Clear();
    throw pybind11::value_error(
        where + ": expected a numpy array, got " +
        std::string(pybind11::str(pybind11::type::handle_of(obj).attr("__name__"))));
  }
  return a;
}

// True when `a` has shape `expected` (kAnySize matches any size).
inline bool HasShape(const pybind11::array& a, std::initializer_list<pybind11::ssize_t> expected) {
  if (a.ndim() != static_cast<pybind11::ssize_t>(expected.size())) return false;
  pybind11::ssize_t i = 0;
  for (pybind11::ssize_t e : expected) {
    if (e != kAnySize && a.shape(i) != e) return false;
    ++i;
  }
  return true;
}

[[noreturn]] inline void ThrowShape(const pybind11::array& a, const std::string& where,
                                    const std::string& expected) {
  throw pybind11::value_error(where + ": expected shape " + expected + ", got " + ShapeString(a));
}

// A C-contiguous float64 copy/view of a real-valued (float, int or uint) array; ValueError for
// bool, complex, object or string dtypes.
inline pybind11::array_t<double, pybind11::array::c_style> AsFloat64(const pybind11::array& a,
                                                                     const std::string& where) {
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u') {
    throw pybind11::value_error(where + ": expected a real floating-point array, got dtype " +
                                std::string(pybind11::str(a.dtype())));
  }
  return pybind11::array_t<double, pybind11::array::c_style | pybind11::array::forcecast>::ensure(
      a);
}

// Checks shape then dtype; returns the float64 C-contiguous array.
inline pybind11::array_t<double, pybind11::array::c_style> Float64WithShape(
    const pybind11::handle& obj, const std::string& where,
    std::initializer_list<pybind11::ssize_t> shape, const std::string& expected) {
  pybind11::array a = AsArray(obj, where);
  if (!HasShape(a, shape)) ThrowShape(a, where, expected);
  return AsFloat64(a, where);
}

}  // namespace rarbot::bindings
