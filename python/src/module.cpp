// The extension module quadmotion._quadmotion: the core library's front end for Python.
// C++ errors become Python exceptions with the library's one-line message unchanged:
// quadmotion.Error (a RuntimeError) and its subclasses FormatError, InvalidArgument (also a
// ValueError) and DatabaseError.
#include "common.hpp"

namespace qp = quadmotion::python;

namespace {
PyObject* make_exception(pybind11::module_& m, const char* name, PyObject* bases, const char* doc) {
  PyObject* e = PyErr_NewExceptionWithDoc((std::string("quadmotion.") + name).c_str(), doc, bases, nullptr);
  if (!e) throw pybind11::error_already_set();
  m.add_object(name, pybind11::handle(e));
  return e;
}
}  // namespace

PYBIND11_MODULE(_quadmotion, m) {
  m.doc() =
      "quadmotion: retrieval, recognition and reconstruction of quadruped motions (the C++ library's "
      "Python front end). Arrays are numpy float32, millimetres, Z up, NaN = missing.";
  static PyObject* error = make_exception(m, "Error", PyExc_RuntimeError,
                                          "Base class of every error quadmotion raises on purpose.");
  static PyObject* format_error = make_exception(
      m, "FormatError", error,
      "An input file is malformed (the message names the file, the place and what was expected).");
  PyObject* bases = PyTuple_Pack(2, error, PyExc_ValueError);
  static PyObject* invalid = make_exception(m, "InvalidArgument", bases, "An invalid option or argument.");
  Py_DECREF(bases);
  static PyObject* db_error = make_exception(m, "DatabaseError", error, "A database operation failed.");
  pybind11::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const quadmotion::FormatError& e) {
      PyErr_SetString(format_error, e.what());
    } catch (const quadmotion::InvalidArgument& e) {
      PyErr_SetString(invalid, e.what());
    } catch (const quadmotion::DatabaseError& e) {
      PyErr_SetString(db_error, e.what());
    } catch (const quadmotion::Error& e) {
      PyErr_SetString(error, e.what());
    }
  });
  qp::bind_io(m);
  qp::bind_db(m);
  qp::bind_index(m);
  qp::bind_recognition(m);
  qp::bind_reconstruction(m);
  qp::bind_video(m);
}
