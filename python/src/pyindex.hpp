// The Python-side kNN index: the library's KnnIndex plus the numpy array it was built over,
// which the index may point into (nanoflann) and must therefore keep alive.
#pragma once

#include <pybind11/numpy.h>

#include <vector>

#include "quadmotion/index.hpp"
#include "quadmotion/recognition.hpp"

namespace quadmotion::python {

struct PyIndex {
  pybind11::array_t<float, pybind11::array::c_style> data;
  index::KnnIndex index;
};

// A recognition result held for Python (RecognitionResult in bind_recognition.cpp).
struct PyRecognitionResult {
  recognition::RecognitionResult result;
};

pybind11::tuple neighbour_arrays(std::vector<index::Neighbour>&& v);
pybind11::tuple batch_arrays(const std::vector<std::vector<index::Neighbour>>& res);

}  // namespace quadmotion::python
