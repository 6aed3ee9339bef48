// A recorder for the live loop: Write() copies the frame into a bounded queue and returns at
// once (a memcpy, about 0.2-0.4 ms at 1280x720), a worker thread encodes and writes. When the
// queue is full the frame is either dropped (counted, and visible as a gap in the frame log's
// sequence numbers) or Write() waits, by choice. Errors of the worker (full disk) are
// reported by the next Write() or by Close().
#pragma once

#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>

#include "capture/recording.h"

namespace artiface::capture {

struct AsyncRecorderOptions {
  RecorderOptions recorder;
  int queue_frames = 16;
  bool drop_when_full = true;  // false: Write() blocks until there is room
};

class AsyncRecorder {
 public:
  AsyncRecorder(std::filesystem::path path, int width, int height, PixelFormat format,
                AsyncRecorderOptions options = {});
  ~AsyncRecorder();
  AsyncRecorder(const AsyncRecorder&) = delete;
  AsyncRecorder& operator=(const AsyncRecorder&) = delete;

  /// Queues a copy of the frame. Returns false if it was dropped (queue full). Throws the
  /// worker's CaptureError if writing failed.
  bool Write(const Frame& frame);
  /// Writes everything queued, then closes the files. Throws the worker's error if any.
  void Close();

  int64_t frames_dropped_by_recorder() const;
  int64_t frames_written() const;

 private:
  void Run();
  void RethrowIfFailed();

  Recorder recorder_;
  AsyncRecorderOptions options_;
  mutable std::mutex mutex_;
  std::condition_variable not_empty_, not_full_;
  std::deque<Frame> queue_;
  bool closing_ = false, closed_ = false;
  std::exception_ptr error_;
  int64_t dropped_ = 0, written_ = 0;
  std::thread worker_;
};

}  // namespace artiface::capture
