#include "stop_on_signal.hpp"

#include <csignal>

#include "piezotune/sim/cluster.hpp"

namespace piezotune::app {

namespace {

std::atomic<bool> g_stop_requested{false}, g_stop_agreed{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the SIGINT flag must be signal safe");

extern "C" void OnInterrupt(int signal_number) {
  g_stop_requested.store(true);
  std::signal(signal_number, SIG_DFL);  // a second signal ends the program at once
}

}  // namespace

StopOnSignal::StopOnSignal() {
  g_stop_requested = false;
  g_stop_agreed = false;
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGUSR1, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  if (cluster::Size() > 1) cluster::ShareStop(&g_stop_requested, &g_stop_agreed);
}

StopOnSignal::~StopOnSignal() {
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGUSR1, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  cluster::ShareStop(nullptr, nullptr);
}

std::atomic<bool>& StopOnSignal::flag() {
  return cluster::Size() > 1 ? g_stop_agreed : g_stop_requested;
}

}  // namespace piezotune::app
