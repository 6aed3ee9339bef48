// Recording while previewing. A capture thread reads the source as fast as it delivers and
// hands each frame to (1) the asynchronous recorder's bounded queue (a copy, never a wait:
// a full queue drops the frame and counts it as the station's) and (2) a one-frame preview
// slot that the display reads when it likes (a pointer swap under a mutex). The capture thread
// therefore never waits on encoding or on the display.
//
// The take notes what happened in `<take>.afv.events.csv` (appended and flushed line by line,
// like the frame log): start, gaps in the camera's sequence numbers (camera drops), frames
// the station dropped, timestamp jumps with consecutive sequence numbers, the camera going
// away, errors, and a closing summary.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "capture/async_recorder.h"
#include "capture/live_camera.h"

namespace artiface::capture {

struct TakeEvent {
  int64_t wall_time_ns = 0;  // CLOCK_REALTIME
  int64_t frame_index = 0;   // frames recorded before the event
  int64_t sequence = -1;     // the frame concerned, -1 if none
  std::string kind;  // start, camera_gap, station_drop, timestamp_gap, disconnected, error, stop
  std::string detail;
};

/// `<take>.afv.events.csv`.
std::filesystem::path TakeEventsPath(const std::filesystem::path& take);
/// Reads an event log; a partial last line is ignored. Throws CaptureError naming file and
/// line on a malformed line.
std::vector<TakeEvent> ReadTakeEvents(const std::filesystem::path& path);

struct CaptureLoopOptions {
  AsyncRecorderOptions recorder;
  int64_t max_frames = 0;  // stop after this many frames read (0: until RequestStop())
  double max_seconds = 0;  // stop after this long (0: no limit)
  /// A timestamp step above this many nominal periods with consecutive sequence numbers is
  /// noted as a timestamp_gap (a camera that drops without counting).
  double timestamp_gap_periods = 1.5;
  /// Keep, for every frame, the time from its capture timestamp to its publication in the
  /// preview slot (valid for sources stamping on CLOCK_REALTIME, as GigE Vision cameras
  /// synchronised to the host and the fake camera do).
  bool measure_latency = false;
};

struct CaptureReport {
  int64_t frames_read = 0;
  int64_t frames_recorded = 0;
  int64_t dropped_by_station = 0;  // the recorder's queue was full
  int64_t camera_gaps = 0;         // frames missing in the source's sequence numbers
  int64_t timestamp_gaps = 0;
  LiveStats camera;  // the backend's own counts (live cameras)
  bool disconnected = false;
  std::string disconnect_reason;
  std::string error;  // a source or recorder failure that ended the take
  double seconds = 0;
  /// With measure_latency: publication time minus capture timestamp, ns, one per frame.
  std::vector<int64_t> latency_ns;
};

class CaptureLoop {
 public:
  /// `take`: the recording to write (empty: preview only). The source must be open.
  CaptureLoop(FrameSource& source, std::filesystem::path take, CaptureLoopOptions options = {});
  ~CaptureLoop();
  CaptureLoop(const CaptureLoop&) = delete;
  CaptureLoop& operator=(const CaptureLoop&) = delete;

  /// Starts the source and the capture thread. Throws CaptureError if the recording cannot
  /// be created.
  void Start();
  /// Asks the capture thread to finish after the frame it is reading.
  void RequestStop() { stop_.store(true); }
  bool running() const { return running_.load(); }
  /// Waits for the capture thread to end (RequestStop(), a limit, the end of the source, the
  /// camera going away, an error), stops the source, drains and closes the recording, writes
  /// the summary event. Errors are in the report, not thrown.
  CaptureReport Wait();

  /// Preview: the newest frame (its pixels are shared, not copied), the number of frames read
  /// so far, and the CLOCK_REALTIME time at which it was published. False before the first.
  bool LatestFrame(Frame* frame, int64_t* frames_read = nullptr,
                   int64_t* published_ns = nullptr) const;

 private:
  void Run();
  void Event(const std::string& kind, int64_t sequence, const std::string& detail);

  FrameSource& source_;
  std::filesystem::path take_;
  CaptureLoopOptions options_;
  std::unique_ptr<AsyncRecorder> recorder_;
  std::FILE* events_ = nullptr;
  std::thread thread_;
  std::atomic<bool> stop_{false}, running_{false};
  mutable std::mutex preview_mutex_;
  Frame preview_;
  bool has_preview_ = false;
  int64_t preview_count_ = 0, preview_ns_ = 0;
  CaptureReport report_;
  int64_t recorded_at_event_ = 0;
};

}  // namespace artiface::capture
