#pragma once
// The arguments of batch() (simulation.cpp), read from numpy arrays and scalars.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "piezotune/error.hpp"
#include "piezotune/sim/measurement.hpp"

namespace piezotune::python {

namespace py = pybind11;

// The arguments of batch(): each a 1-D array of the batch's length or a scalar for every
// run. The first array sets the length; an empty one is refused (a batch has a run).
class BatchArguments {
 public:
  std::vector<double> Numbers(const py::handle& value, const std::string& what) {
    py::array a = Array(value, what);
    const char kind = a.dtype().kind();
    if (kind != 'f' && kind != 'i' && kind != 'u' && kind != 'b')
      throw InputError(what + ": expected numbers, got an array of dtype " +
                       std::string(py::str(a.dtype())));
    return Values<double>(a, what);
  }
  // Sensor-noise seeds: integers 0 .. 2^64 - 1.
  std::vector<std::uint64_t> Seeds(const py::handle& value) {
    py::array a = Integers(value, "seeds");
    if (a.dtype().kind() == 'u') return Values<std::uint64_t>(a, "seeds");
    std::vector<std::uint64_t> out;
    std::size_t i = 0;
    for (const std::int64_t v : Values<std::int64_t>(a, "seeds")) {
      if (v < 0)
        throw InputError("seeds[" + std::to_string(i) + "] = " + std::to_string(v) +
                         ": expected >= 0");
      out.push_back(static_cast<std::uint64_t>(v));
      ++i;
    }
    return out;
  }
  // Measurement delays [samples], checked before they are narrowed to int.
  std::vector<std::int64_t> Delays(const py::handle& value) {
    py::array a = Integers(value, "delays");
    std::vector<std::int64_t> out;
    if (a.dtype().kind() == 'u') {
      for (const std::uint64_t v : Values<std::uint64_t>(a, "delays"))
        out.push_back(v > static_cast<std::uint64_t>(kMaxMeasurementDelay)
                          ? kMaxMeasurementDelay + 1
                          : static_cast<std::int64_t>(v));
    } else {
      out = Values<std::int64_t>(a, "delays");
    }
    for (std::size_t i = 0; i < out.size(); ++i)
      if (out[i] < 0 || out[i] > kMaxMeasurementDelay)
        throw InputError("delays[" + std::to_string(i) + "]: expected 0.." +
                         std::to_string(kMaxMeasurementDelay) + " samples");
    return out;
  }
  std::size_t length() const { return n_.value_or(1); }

 private:
  py::array Array(const py::handle& value, const std::string& what) {
    py::array a = py::array::ensure(value);
    if (!a) {
      PyErr_Clear();
      throw InputError(what + ": expected an array or a scalar");
    }
    if (a.ndim() > 1)
      throw InputError(what + ": expected a 1-D array or a scalar, got " +
                       std::to_string(a.ndim()) + " dimensions");
    if (a.ndim() == 1) {
      const auto size = static_cast<std::size_t>(a.shape(0));
      if (size == 0) throw InputError(what + ": an empty array (a batch has at least one run)");
      if (n_ && size != *n_)
        throw InputError(what + ": " + std::to_string(size) + " values, the batch has " +
                         std::to_string(*n_));
      n_ = size;
    }
    return a;
  }
  py::array Integers(const py::handle& value, const std::string& what) {
    py::array a = Array(value, what);
    const char kind = a.dtype().kind();
    if (kind != 'i' && kind != 'u' && kind != 'b')
      throw InputError(what + ": expected integers, got an array of dtype " +
                       std::string(py::str(a.dtype())));
    return a;
  }
  template <typename T>
  std::vector<T> Values(const py::array& a, const std::string& what) {
    const auto typed = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(a);
    if (!typed) {
      PyErr_Clear();
      throw InputError(what + ": cannot be read as " +
                       (std::is_floating_point_v<T> ? "numbers" : "integers"));
    }
    return std::vector<T>(typed.data(), typed.data() + typed.size());
  }
  std::optional<std::size_t> n_;
};

}  // namespace piezotune::python
