// Shared helpers of the Python bindings: numpy views of C++-owned buffers (no copy; the
// array's base keeps the owner alive), float32 input checks that name the argument, and the
// row-range conversion used by every search that excludes rows.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "quadmotion/error.hpp"
#include "quadmotion/index.hpp"

namespace quadmotion::python {

namespace py = pybind11;
using GilRelease = py::call_guard<py::gil_scoped_release>;

// A C-contiguous numpy view of `n` x dims of T at `data`, owned by `owner` (a Python object
// that holds the C++ buffer). Writable when `writable`.
template <class T>
py::array view(const T* data, std::vector<py::ssize_t> shape, py::handle owner, bool writable = false) {
  std::vector<py::ssize_t> strides(shape.size());
  py::ssize_t s = sizeof(T);
  for (size_t i = shape.size(); i-- > 0;) {
    strides[i] = s;
    s *= shape[i];
  }
  py::array a(py::dtype::of<T>(), shape, strides, data, owner);
  if (!writable) py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

// A numpy array that owns a moved-in std::vector (no copy of the elements).
template <class T>
py::array own(std::vector<T>&& v, std::vector<py::ssize_t> shape) {
  auto* heap = new std::vector<T>(std::move(v));
  py::capsule cap(heap, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return view<T>(heap->data(), std::move(shape), cap, true);
}

// A float32 array of the expected number of dimensions, C-contiguous (copied only when the
// caller's array is strided). Any other dtype is refused rather than converted silently.
inline py::array_t<float, py::array::c_style> float32_array(const py::handle& obj, const std::string& what,
                                                            int ndim = -1) {
  py::array a = py::array::ensure(obj);
  if (!a)
    throw InvalidArgument(what + ": expected a numpy array, found " + std::string(py::str(obj.get_type())));
  if (!a.dtype().is(py::dtype::of<float>()))
    throw InvalidArgument(what + ": expected dtype float32, found " + std::string(py::str(a.dtype())) +
                          " (convert with .astype(numpy.float32))");
  if (ndim >= 0 && a.ndim() != ndim)
    throw InvalidArgument(what + ": expected " + std::to_string(ndim) + " dimensions, found " +
                          std::to_string(a.ndim()));
  return py::array_t<float, py::array::c_style>::ensure(a);
}

// Row ranges from None, a list of (first, last) pairs (half-open) or a RowRanges.
inline index::RowRanges row_ranges(const py::object& obj) {
  index::RowRanges r;
  if (obj.is_none()) return r;
  if (py::isinstance<index::RowRanges>(obj)) return obj.cast<index::RowRanges>();
  for (const auto& item : obj) {
    auto pair = item.cast<std::pair<int64_t, int64_t>>();
    if (pair.second < pair.first)
      throw InvalidArgument("excluded: range [" + std::to_string(pair.first) + ", " +
                            std::to_string(pair.second) + ") ends before it starts");
    r.add(pair.first, pair.second);
  }
  return r;
}

// json text from the library -> Python dict (through the json module: exact doubles).
inline py::object json_loads(const std::string& text) {
  return py::module_::import("json").attr("loads")(text);
}

void bind_io(py::module_& m);
void bind_db(py::module_& m);
void bind_index(py::module_& m);
void bind_recognition(py::module_& m);
void bind_reconstruction(py::module_& m);
void bind_video(py::module_& m);

}  // namespace quadmotion::python
