// What every long pipeline step takes: a progress callback and a cancellation token.
// No Qt here: the GUI moves the callbacks onto its own thread.
#pragma once

#include <atomic>
#include <functional>
#include <stdexcept>
#include <string>

namespace artiface::pipeline {

struct Progress {
  std::string stage;    ///< e.g. "track", "build-models"
  int done = 0;         ///< units of work finished in this stage
  int total = 0;        ///< units of work in this stage (0 if unknown)
  std::string message;  ///< what is being done, for a person
};

/// Called from the thread doing the work; keep it short. \context any thread
using ProgressFn = std::function<void(const Progress&)>;

/// Set from any thread to ask the work to stop at its next check point.
class CancelToken {
 public:
  void Cancel() { cancelled_.store(true, std::memory_order_relaxed); }
  bool cancelled() const { return cancelled_.load(std::memory_order_relaxed); }

 private:
  std::atomic<bool> cancelled_{false};
};

/// Thrown at a check point once cancellation was asked for; what was committed stays.
class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("cancelled") {}
};

/// Progress reporting and cancellation checks in one place.
class JobContext {
 public:
  JobContext(ProgressFn progress = {}, const CancelToken* cancel = nullptr)
      : progress_(std::move(progress)), cancel_(cancel) {}
  void Report(const std::string& stage, int done, int total,
              const std::string& message = "") const {
    if (progress_) progress_({stage, done, total, message});
  }
  /// Throws Cancelled if cancellation was asked for.
  void CheckCancelled() const {
    if (cancel_ && cancel_->cancelled()) throw Cancelled();
  }

 private:
  ProgressFn progress_;
  const CancelToken* cancel_;
};

}  // namespace artiface::pipeline
