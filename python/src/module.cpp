// The Python module piezotune._piezotune (docs/python.md): the library's own readers,
// simulator, batch runner, identification, tuner and verify, with numpy arrays in and
// out. Nothing here re-implements an equation: every call goes to the C++ function the
// command line uses. Long calls release the GIL; the batch runs on TBB's threads and in
// SIMD lanes. InputError (bad input, exit code 2 on the command line) becomes
// piezotune.InputError, a ValueError with the same one-line message. Each area is bound
// in its own file: files.cpp, simulation.cpp, identification.cpp, tuning.cpp.
#include <pybind11/pybind11.h>

#include "bindings.hpp"
#include "piezotune/error.hpp"

PYBIND11_MODULE(_piezotune, m) {
  m.doc() = "piezotune: identify, simulate, tune and verify a piezo actuator's closed loop";
  pybind11::register_exception<piezotune::InputError>(m, "InputError", PyExc_ValueError);
  m.attr("__version__") = PIEZOTUNE_VERSION;
  piezotune::python::DefineFiles(m);
  piezotune::python::DefineSimulation(m);
  piezotune::python::DefineIdentification(m);
  piezotune::python::DefineTuning(m);
}
