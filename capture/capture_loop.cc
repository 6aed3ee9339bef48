#include "capture/capture_loop.h"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace artiface::capture {

namespace {

int64_t RealtimeNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string Quote(const std::string& s) {
  std::string q = "\"";
  for (char c : s) {
    if (c == '"')
      q += "\"\"";
    else if (c == '\n' || c == '\r')
      q += ' ';
    else
      q += c;
  }
  return q + "\"";
}

constexpr const char* kEventsHeader = "wall_time_ns,frame_index,sequence,event,detail";

}  // namespace

std::filesystem::path TakeEventsPath(const std::filesystem::path& take) {
  std::filesystem::path p = take;
  p += ".events.csv";
  return p;
}

std::vector<TakeEvent> ReadTakeEvents(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CaptureError("event log '" + path.string() + "': cannot open");
  std::stringstream all;
  all << in.rdbuf();
  const std::string text = all.str();
  std::vector<TakeEvent> out;
  size_t pos = 0;
  int line_no = 0;
  while (pos < text.size()) {
    const size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) break;  // a partial last line: a killed process
    const std::string line = text.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    if (line_no == 1) {
      if (line != kEventsHeader) {
        throw CaptureError("event log '" + path.string() + "', line 1: not an event log header");
      }
      continue;
    }
    auto bad = [&](const std::string& why) {
      return CaptureError("event log '" + path.string() + "', line " + std::to_string(line_no) +
                          ": " + why);
    };
    TakeEvent e;
    size_t p = 0;
    auto field = [&]() {
      const size_t c = line.find(',', p);
      if (c == std::string::npos) throw bad("too few fields");
      std::string f = line.substr(p, c - p);
      p = c + 1;
      return f;
    };
    try {
      e.wall_time_ns = std::stoll(field());
      e.frame_index = std::stoll(field());
      e.sequence = std::stoll(field());
    } catch (const std::logic_error&) {
      throw bad("a number does not parse");
    }
    e.kind = field();
    std::string d = line.substr(p);
    if (d.size() < 2 || d.front() != '"' || d.back() != '"') throw bad("detail not quoted");
    d = d.substr(1, d.size() - 2);
    for (size_t i = 0; i < d.size(); ++i) {
      if (d[i] == '"' && i + 1 < d.size() && d[i + 1] == '"') ++i;
      e.detail += d[i];
    }
    out.push_back(std::move(e));
  }
  return out;
}

CaptureLoop::CaptureLoop(FrameSource& source, std::filesystem::path take,
                         CaptureLoopOptions options)
    : source_(source), take_(std::move(take)), options_(std::move(options)) {}

CaptureLoop::~CaptureLoop() {
  if (thread_.joinable()) {
    RequestStop();
    Wait();
  }
  if (events_) std::fclose(events_);
}

void CaptureLoop::Event(const std::string& kind, int64_t sequence, const std::string& detail) {
  if (!events_) return;
  const int64_t recorded = recorder_ ? recorder_->frames_written() : 0;
  std::fprintf(events_, "%lld,%lld,%lld,%s,%s\n", static_cast<long long>(RealtimeNs()),
               static_cast<long long>(recorded), static_cast<long long>(sequence), kind.c_str(),
               Quote(detail).c_str());
  std::fflush(events_);
}

void CaptureLoop::Start() {
  if (thread_.joinable())
    throw CaptureError("capture of " + source_.Describe() + ": started twice");
  if (!take_.empty()) {
    AsyncRecorderOptions ro = options_.recorder;
    if (source_.nominal_fps() > 0) ro.recorder.nominal_fps = source_.nominal_fps();
    recorder_ = std::make_unique<AsyncRecorder>(take_, source_.width(), source_.height(),
                                                source_.format(), ro);
    const auto ev = TakeEventsPath(take_);
    if (std::filesystem::exists(ev)) {
      throw CaptureError("event log '" + ev.string() + "': exists already (never overwritten)");
    }
    events_ = std::fopen(ev.c_str(), "wx");
    if (!events_) throw CaptureError("event log '" + ev.string() + "': cannot create");
    std::fprintf(events_, "%s\n", kEventsHeader);
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s, %dx%d %s, %.3f frames/s", source_.Describe().c_str(),
                  source_.width(), source_.height(), PixelFormatName(source_.format()),
                  source_.nominal_fps());
    Event("start", -1, buf);
  }
  source_.Start();
  running_.store(true);
  thread_ = std::thread([this] { Run(); });
}

void CaptureLoop::Run() {
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<int64_t> last_seq, last_ts;
  const double fps = source_.nominal_fps();
  const double period_ns = fps > 0 ? 1e9 / fps : 0;
  auto* live = dynamic_cast<LiveCamera*>(&source_);
  try {
    while (!stop_.load()) {
      if (options_.max_frames > 0 && report_.frames_read >= options_.max_frames) break;
      if (options_.max_seconds > 0 &&
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >=
              options_.max_seconds)
        break;
      Frame f;
      if (!source_.Read(f)) {
        if (live && live->disconnected()) {
          report_.disconnected = true;
          report_.disconnect_reason = live->disconnect_reason();
          Event("disconnected", last_seq.value_or(-1), report_.disconnect_reason);
        }
        break;
      }
      ++report_.frames_read;
      if (last_seq && f.sequence > *last_seq + 1) {
        const int64_t gap = f.sequence - *last_seq - 1;
        report_.camera_gaps += gap;
        Event("camera_gap", f.sequence, std::to_string(gap) + " frame(s) missing before this one");
      } else if (last_seq && last_ts && period_ns > 0 && f.sequence == *last_seq + 1 &&
                 static_cast<double>(f.timestamp_ns - *last_ts) >
                     options_.timestamp_gap_periods * period_ns) {
        ++report_.timestamp_gaps;
        Event("timestamp_gap", f.sequence,
              std::to_string((f.timestamp_ns - *last_ts) / 1000) +
                  " us since the previous frame with consecutive sequence numbers");
      }
      last_seq = f.sequence;
      last_ts = f.timestamp_ns;
      {
        // The preview first (it shares the pixels), then the recorder's copy.
        std::lock_guard lock(preview_mutex_);
        preview_ = f;
        has_preview_ = true;
        preview_count_ = report_.frames_read;
        preview_ns_ = RealtimeNs();
        if (options_.measure_latency) report_.latency_ns.push_back(preview_ns_ - f.timestamp_ns);
      }
      if (recorder_ && !recorder_->Write(f)) {
        ++report_.dropped_by_station;
        Event("station_drop", f.sequence, "the recorder's queue was full");
      }
    }
  } catch (const std::exception& e) {
    report_.error = e.what();
    Event("error", last_seq.value_or(-1), e.what());
  }
  report_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  running_.store(false);
}

CaptureReport CaptureLoop::Wait() {
  if (thread_.joinable()) thread_.join();
  try {
    source_.Stop();
  } catch (const std::exception& e) {
    if (report_.error.empty()) report_.error = e.what();
  }
  if (auto* live = dynamic_cast<LiveCamera*>(&source_)) report_.camera = live->stats();
  if (recorder_) {
    try {
      recorder_->Close();
    } catch (const std::exception& e) {
      if (report_.error.empty()) report_.error = e.what();
      Event("error", -1, e.what());
    }
    report_.frames_recorded = recorder_->frames_written();
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%lld frames read, %lld recorded, %lld dropped by the station, %lld missing "
                  "in the camera's sequence (%lld incomplete frames discarded, %lld lost for "
                  "want of a buffer), %lld timestamp gaps, %.3f s%s",
                  static_cast<long long>(report_.frames_read),
                  static_cast<long long>(report_.frames_recorded),
                  static_cast<long long>(report_.dropped_by_station),
                  static_cast<long long>(report_.camera_gaps),
                  static_cast<long long>(report_.camera.frames_incomplete),
                  static_cast<long long>(report_.camera.frames_lost_by_station),
                  static_cast<long long>(report_.timestamp_gaps), report_.seconds,
                  report_.disconnected ? ", ended by the camera going away" : "");
    Event("stop", -1, buf);
    recorder_.reset();
  }
  if (events_) {
    std::fclose(events_);
    events_ = nullptr;
  }
  return report_;
}

bool CaptureLoop::LatestFrame(Frame* frame, int64_t* frames_read, int64_t* published_ns) const {
  std::lock_guard lock(preview_mutex_);
  if (!has_preview_) return false;
  if (frame) *frame = preview_;
  if (frames_read) *frames_read = preview_count_;
  if (published_ns) *published_ns = preview_ns_;
  return true;
}

}  // namespace artiface::capture
