#pragma once
// Long calls of the Python module: run with the GIL released, interruptible by Ctrl-C,
// and reporting to a Python progress callback.
#include <pybind11/pybind11.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>

namespace piezotune::python {

namespace py = pybind11;

// Calls a Python progress callback from the worker thread that reports, with the GIL.
// The first exception it raises is kept (rethrown when the call returns) and stops the
// work; so does a return value of False.
class Callback {
 public:
  explicit Callback(py::object f) : f_(std::move(f)) {}
  void operator()(double fraction, const std::string& detail) {
    if (f_.is_none() || stop_.load()) return;
    py::gil_scoped_acquire gil;
    try {
      const py::object r = f_(fraction, detail);
      if (!r.is_none() && !PyObject_IsTrue(r.ptr())) stop_ = true;  // False, numpy.False_, 0
    } catch (py::error_already_set& e) {
      error_ = std::make_unique<py::error_already_set>(std::move(e));
      stop_ = true;
    }
  }
  std::atomic<bool>* stop() { return &stop_; }
  bool stopped() const { return stop_.load(); }
  void Rethrow() {  // with the GIL held
    if (error_) {
      py::error_already_set e = std::move(*error_);
      error_.reset();
      throw e;
    }
  }

 private:
  py::object f_;
  std::atomic<bool> stop_{false};
  std::unique_ptr<py::error_already_set> error_;
};

// Runs `work` with the GIL released on a thread of its own while this thread waits,
// checking for Python signals every 50 ms. Ctrl-C sets *stop (if given: the tuner's stop
// flag) and its KeyboardInterrupt is raised once the work has returned; without a stop
// flag the work runs to its end first. Returns the work's result, or rethrows its error.
template <typename F>
auto RunInterruptibly(F work, std::atomic<bool>* stop = nullptr) {
  using Result = decltype(work());
  std::optional<Result> result;
  std::exception_ptr failure;
  std::mutex mutex;
  std::condition_variable finished;
  bool done = false, interrupted = false;
  {
    py::gil_scoped_release release;
    std::thread worker([&] {
      try {
        result.emplace(work());
      } catch (...) {
        failure = std::current_exception();
      }
      const std::lock_guard lock(mutex);
      done = true;
      finished.notify_one();
    });
    std::unique_lock lock(mutex);
    while (!finished.wait_for(lock, std::chrono::milliseconds(50), [&] { return done; })) {
      if (interrupted) continue;
      lock.unlock();
      {
        py::gil_scoped_acquire gil;
        if (PyErr_CheckSignals() != 0) {  // the error (KeyboardInterrupt) stays set
          interrupted = true;
          if (stop) stop->store(true);
        }
      }
      lock.lock();
    }
    lock.unlock();
    worker.join();
  }
  if (interrupted) throw py::error_already_set();
  if (failure) std::rethrow_exception(failure);
  return std::move(*result);
}

}  // namespace piezotune::python
