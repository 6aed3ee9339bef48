#include "capture/frame_prefetcher.h"

#include <algorithm>
#include <chrono>

namespace artiface::capture {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

FramePrefetcher::FramePrefetcher(FrameSource& source, int queue_frames)
    : source_(source), capacity_(static_cast<size_t>(std::max(1, queue_frames))) {
  thread_ = std::thread([this] { Run(); });
}

FramePrefetcher::~FramePrefetcher() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  not_full_.notify_all();
  thread_.join();
}

void FramePrefetcher::Run() {
  for (;;) {
    {
      // A slot is taken before reading, so that queued frames plus the one being read never
      // exceed the capacity.
      std::unique_lock lock(mutex_);
      not_full_.wait(lock, [&] { return stop_ || queue_.size() < capacity_; });
      if (stop_) return;
    }
    Frame frame;  // fresh each time: a source may reuse the buffer of the frame it is given
    bool more = false;
    std::exception_ptr error;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      more = source_.Read(frame);
    } catch (...) {
      error = std::current_exception();
    }
    const double seconds = SecondsSince(t0);
    std::lock_guard lock(mutex_);
    reading_ += seconds;
    if (error || !more) {
      error_ = error;
      done_ = true;
      not_empty_.notify_one();
      return;
    }
    try {
      queue_.push_back(std::move(frame));
    } catch (...) {  // out of memory: the consumer gets it at this frame
      error_ = std::current_exception();
      done_ = true;
      not_empty_.notify_one();
      return;
    }
    not_empty_.notify_one();
  }
}

bool FramePrefetcher::Read(Frame& frame) {
  std::unique_lock lock(mutex_);
  if (queue_.empty() && !done_) {
    const auto t0 = std::chrono::steady_clock::now();
    not_empty_.wait(lock, [&] { return !queue_.empty() || done_; });
    waiting_ += SecondsSince(t0);
  }
  if (!queue_.empty()) {
    frame = std::move(queue_.front());
    queue_.pop_front();
    not_full_.notify_one();
    return true;
  }
  if (error_) std::rethrow_exception(error_);
  return false;
}

double FramePrefetcher::seconds_waiting() const {
  std::lock_guard lock(mutex_);
  return waiting_;
}

double FramePrefetcher::seconds_reading() const {
  std::lock_guard lock(mutex_);
  return reading_;
}

}  // namespace artiface::capture
