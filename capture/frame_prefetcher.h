// Reading ahead: a thread of its own reads a source's next frames into a small bounded queue
// while the caller works on the current one (tracking a recorded take), so that a frame costs
// about the larger of its decoding and the caller's work instead of their sum.
//
// The frames come out in the source's order, exactly as source.Read() gives them, moved
// through the queue (never copied). A failure of the source (a corrupt frame, a file cut
// short under the reader) comes out of Read() where it happened, after every frame before
// it, as the very exception the source threw (its message names the file and the frame).
// Destroying the prefetcher early (cancellation, an exception in the caller's work) stops
// the thread and joins it; that waits at most for the frame being read.
#pragma once

#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>

#include "capture/frame_source.h"

namespace artiface::capture {

class FramePrefetcher {
 public:
  /// Starts reading `source` (opened and started) from its current position, at most
  /// `queue_frames` (at least 1) frames ahead of the caller: the prefetcher never holds more
  /// than that many frames, queued or being read. The source belongs to the reading thread until
  /// the prefetcher is destroyed; nobody else may use it meanwhile. Each frame must own its pixels,
  /// i.e. not be overwritten by the next Read() (true of every source in capture/). For a
  /// RecordingReader read once from start to end, set_cache_frames(0) first: its cache of revisited
  /// frames would cost a copy of every frame for nothing.
  explicit FramePrefetcher(FrameSource& source, int queue_frames = 3);
  ~FramePrefetcher();
  FramePrefetcher(const FramePrefetcher&) = delete;
  FramePrefetcher& operator=(const FramePrefetcher&) = delete;

  /// The next frame, as source.Read() would have given it; false at the end. Rethrows the
  /// source's exception once the frames before it have been delivered, and again on every
  /// later call (as a source whose position stays on the failing frame would).
  bool Read(Frame& frame);

  /// Seconds Read() has waited for the reading thread, summed: the reading that the caller's
  /// work between two Read() calls did not hide.
  double seconds_waiting() const;
  /// Seconds the reading thread has spent in source.Read(), summed (wall clock, so it grows
  /// when the cores are busy with the caller's work).
  double seconds_reading() const;

 private:
  void Run();

  FrameSource& source_;
  const size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable not_empty_, not_full_;
  std::deque<Frame> queue_;
  bool stop_ = false;  // the destructor asks the thread to end
  bool done_ = false;  // the thread read the last frame or failed
  std::exception_ptr error_;
  double waiting_ = 0, reading_ = 0;
  std::thread thread_;
};

}  // namespace artiface::capture
