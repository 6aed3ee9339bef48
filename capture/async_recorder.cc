#include "capture/async_recorder.h"

namespace artiface::capture {

AsyncRecorder::AsyncRecorder(std::filesystem::path path, int width, int height, PixelFormat format,
                             AsyncRecorderOptions options)
    : recorder_(std::move(path), width, height, format, options.recorder), options_(options) {
  if (options_.queue_frames < 1) options_.queue_frames = 1;
  worker_ = std::thread([this] { Run(); });
}

AsyncRecorder::~AsyncRecorder() {
  try {
    Close();
  } catch (const CaptureError&) {
    // The frames written before the failure are on disk; nothing more to do here.
  }
}

void AsyncRecorder::RethrowIfFailed() {
  if (error_) {
    std::exception_ptr e = error_;
    error_ = nullptr;
    std::rethrow_exception(e);
  }
}

bool AsyncRecorder::Write(const Frame& frame) {
  Frame copy;
  copy.image = frame.image.clone();
  copy.sequence = frame.sequence;
  copy.timestamp_ns = frame.timestamp_ns;
  copy.format = frame.format;
  std::unique_lock lock(mutex_);
  RethrowIfFailed();
  if (closing_) throw CaptureError("recording '" + recorder_.path().string() + "': closed");
  if (static_cast<int>(queue_.size()) >= options_.queue_frames) {
    if (options_.drop_when_full) {
      ++dropped_;
      return false;
    }
    not_full_.wait(lock, [&] {
      return static_cast<int>(queue_.size()) < options_.queue_frames || error_ != nullptr;
    });
    RethrowIfFailed();
  }
  queue_.push_back(std::move(copy));
  not_empty_.notify_one();
  return true;
}

void AsyncRecorder::Run() {
  while (true) {
    Frame f;
    {
      std::unique_lock lock(mutex_);
      not_empty_.wait(lock, [&] { return !queue_.empty() || closing_; });
      if (queue_.empty()) return;  // closing and drained
      f = std::move(queue_.front());
      queue_.pop_front();
    }
    not_full_.notify_one();
    try {
      recorder_.Write(f);
      std::lock_guard lock(mutex_);
      ++written_;
    } catch (...) {
      std::lock_guard lock(mutex_);
      error_ = std::current_exception();
      queue_.clear();
      not_full_.notify_all();
      // Keep draining nothing: wait for Close().
    }
  }
}

void AsyncRecorder::Close() {
  {
    std::lock_guard lock(mutex_);
    if (closed_) return;
    closing_ = true;
  }
  not_empty_.notify_all();
  if (worker_.joinable()) worker_.join();
  std::lock_guard lock(mutex_);
  closed_ = true;
  recorder_.Close();
  RethrowIfFailed();
}

int64_t AsyncRecorder::frames_dropped_by_recorder() const {
  std::lock_guard lock(mutex_);
  return dropped_;
}

int64_t AsyncRecorder::frames_written() const {
  std::lock_guard lock(mutex_);
  return written_;
}

}  // namespace artiface::capture
