#include "piezotune/internal/tuning/lockstep.hpp"

#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>

namespace piezotune::internal {

namespace {

enum class State { kRunning, kWaiting, kAnswered, kDone };

struct Slot {
  State state = State::kRunning;
  std::vector<double> point;
  Evaluation answer;
  bool aborted = false;
  std::exception_ptr error;
};

}  // namespace

void RunInLockstep(std::size_t count,
                   const std::function<void(std::size_t k, const PointEvaluator& evaluate)>& search,
                   const BatchEvaluator& evaluate_batch) {
  if (count == 0) return;
  std::mutex mutex;
  std::condition_variable changed;  // a slot changed state
  std::vector<Slot> slots(count);
  std::vector<std::thread> threads;
  threads.reserve(count);
  for (std::size_t k = 0; k < count; ++k) {
    threads.emplace_back([&, k] {
      const PointEvaluator evaluate = [&, k](const std::vector<double>& x) {
        std::unique_lock<std::mutex> lock(mutex);
        Slot& slot = slots[k];
        slot.point = x;
        slot.state = State::kWaiting;
        changed.notify_all();
        changed.wait(lock, [&] { return slot.state == State::kAnswered; });
        slot.state = State::kRunning;
        if (slot.aborted) throw LockstepAborted();
        return slot.answer;
      };
      std::exception_ptr error;
      try {
        search(k, evaluate);
      } catch (...) {
        error = std::current_exception();
      }
      std::lock_guard<std::mutex> lock(mutex);
      slots[k].error = error;
      slots[k].state = State::kDone;
      changed.notify_all();
    });
  }
  std::exception_ptr batch_error;
  std::unique_lock<std::mutex> lock(mutex);
  for (;;) {
    changed.wait(lock, [&] {
      for (const Slot& s : slots)
        if (s.state != State::kWaiting && s.state != State::kDone) return false;
      return true;
    });
    std::vector<std::size_t> waiting;
    std::vector<std::vector<double>> points;
    for (std::size_t k = 0; k < count; ++k)
      if (slots[k].state == State::kWaiting) {
        waiting.push_back(k);
        points.push_back(slots[k].point);
      }
    if (waiting.empty()) break;
    std::vector<Evaluation> answers;
    if (!batch_error) {
      lock.unlock();
      try {
        answers = evaluate_batch(points);
        if (answers.size() != points.size())
          throw std::logic_error("RunInLockstep: the batch evaluator's answer count");
      } catch (...) {
        batch_error = std::current_exception();
      }
      lock.lock();
    }
    for (std::size_t i = 0; i < waiting.size(); ++i) {
      Slot& slot = slots[waiting[i]];
      slot.aborted = static_cast<bool>(batch_error);
      if (!batch_error) slot.answer = std::move(answers[i]);
      slot.state = State::kAnswered;
    }
    changed.notify_all();
  }
  lock.unlock();
  for (std::thread& t : threads) t.join();
  if (batch_error) std::rethrow_exception(batch_error);
  for (const Slot& s : slots)
    if (s.error) std::rethrow_exception(s.error);
}

}  // namespace piezotune::internal
