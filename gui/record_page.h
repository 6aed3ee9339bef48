// The Record page: pick a source (the synthetic camera, a file, the camera devices there
// are), see its format and controls, a live preview with the view regions drawn, the
// measured frame rate and the drop counters (camera, recorder, preview); the current corpus
// item shown large for the speaker; record, next, previous, retake. Nothing modal while
// recording: capture runs on its own thread, frames go to capture::AsyncRecorder, and each
// recording becomes a take in the session database when it stops. The live bead and lip
// overlay is computed on a thread of its own from the newest frame it can take (it skips
// frames when it is slower than the camera), so it never delays capture or recording.
#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include <QWidget>
#include <opencv2/core.hpp>

#include "calib/view_camera.h"
#include "capture/frame_source.h"
#include "capture/live_camera.h"
#include "gui/frame_overlay.h"
#include "session/store.h"

class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QLineEdit;
class QPushButton;
class QSpinBox;
class QTimer;

namespace artiface::capture {
class AsyncRecorder;
}
namespace artiface::tracking {
class Tracker;
struct LipResult;
}  // namespace artiface::tracking

namespace artiface::gui {

class FrameView;

class RecordPage : public QWidget {
  Q_OBJECT

 public:
  explicit RecordPage(QWidget* parent = nullptr);
  ~RecordPage() override;

  /// Opens (or creates) the session database; error or empty.
  QString OpenSession(const QString& path);
  /// Stores `path` as the open session's incisor predictor (station file
  /// "incisor_predictor", pipeline::SetStationFiles: checked against the session's bead layout,
  /// nothing stored on error); `session process` then predicts the incisor where the splint is
  /// not seen. Error or empty.
  QString SetIncisorPredictor(const QString& path);
  QString session_path() const;
  /// Opens a source by spec (gui/sources.h) and starts the preview; error or empty. For a
  /// camera, the format and controls of the page's fields are applied (SetCameraControls).
  QString StartSource(const QString& spec);
  /// Sets the page's camera fields (what the next StartSource of a camera applies).
  void SetCameraControls(const capture::CameraControls& controls);
  capture::CameraControls camera_controls() const;
  void StopSource();
  bool previewing() const { return running_.load(); }

  /// Starts recording the current item (a new attempt); error or empty.
  QString StartRecording();
  /// Stops and adds the take to the session; error or empty.
  QString StopRecording();
  bool recording() const;
  /// Records the current item again (the next attempt); error or empty.
  QString Retake();
  void NextItem();
  void PreviousItem();
  int item_index() const { return item_; }
  QString item_code() const;

  std::int64_t frames_captured() const { return captured_.load(); }
  std::int64_t frames_recorded() const;
  std::int64_t camera_drops() const { return camera_drops_.load(); }
  std::int64_t preview_frames() const { return previewed_; }
  /// Frames the live overlay tracked (beads, and the lips where the head frame was found).
  std::int64_t overlay_frames() const { return overlay_frames_.load(); }
  std::int64_t overlay_lip_frames() const { return overlay_lip_frames_.load(); }
  double measured_fps() const { return fps_; }
  /// True when the session has cameras, view regions and a bead layout: the preview then
  /// tracks the beads live and draws them.
  bool live_overlay() const { return tracker_ != nullptr; }
  /// The overlay points shown now (beads and lip points, with their names).
  std::vector<OverlayPoint> live_points() const;
  QString overlay_state() const { return QString::fromStdString(overlay_state_); }
  FrameView* view() const { return view_; }
  QString status() const;
  session::SessionStore* store() { return store_.get(); }

 Q_SIGNALS:
  void TakeAdded(qint64 take_id);

 private:
  void CaptureLoop();
  void OverlayLoop();
  void ShowLatest();
  void UpdateItem();
  void UpdateCounters();
  void SetUpTracker();

  std::unique_ptr<session::SessionStore> store_;
  std::string db_path_;
  std::vector<session::CorpusItem> items_;
  int item_ = 0;

  std::unique_ptr<capture::FrameSource> source_;
  std::thread thread_;
  std::atomic<bool> running_{false}, stop_{false}, preview_pending_{false}, overlay_on_{true},
      has_tracker_{false};
  std::atomic<std::int64_t> captured_{0}, camera_drops_{0};
  mutable std::mutex mutex_;  // guards latest_, recorder_, error_, live_points_
  capture::Frame latest_;
  std::unique_ptr<capture::AsyncRecorder> recorder_;
  std::string error_;
  std::vector<OverlayPoint> live_points_;
  std::mutex tracker_mutex_;  // guards tracker_, lip state (used by the overlay thread)
  std::unique_ptr<tracking::Tracker> tracker_;
  std::unique_ptr<tracking::LipResult> last_lips_;
  std::array<calib::ViewCamera, 2> overlay_cameras_;
  std::array<cv::Rect, 2> overlay_regions_;
  // The overlay thread's input: the newest frame handed over by the capture thread.
  std::thread overlay_thread_;
  std::mutex overlay_mutex_;
  std::condition_variable overlay_cv_;
  cv::Mat overlay_image_;
  std::int64_t overlay_seq_ = 0;
  bool overlay_pending_ = false, overlay_stop_ = false;
  std::atomic<std::int64_t> overlay_frames_{0}, overlay_lip_frames_{0};
  std::vector<std::string> marker_names_;
  std::string overlay_state_;
  std::int64_t record_first_seq_ = 0;
  std::string record_path_;
  int record_attempt_ = 0;
  std::int64_t previewed_ = 0;
  double fps_ = 0;
  std::int64_t fps_count_ = 0;
  std::int64_t fps_since_ns_ = 0;

  QLineEdit* db_edit_;
  QLineEdit* predictor_edit_;
  QComboBox* source_box_;
  QLineEdit* file_edit_;
  QDoubleSpinBox* fps_box_;
  QSpinBox* drop_box_;
  QLineEdit* pixel_format_edit_;
  QSpinBox *width_box_, *height_box_;
  QDoubleSpinBox *exposure_box_, *gain_box_;
  QPushButton* preview_button_;
  QLabel* format_;
  QCheckBox* overlay_box_;
  FrameView* view_;
  QLabel* counters_;
  QLabel* item_label_;
  QLabel* item_detail_;
  QPushButton* record_button_;
  QLabel* status_;
  QTimer* counter_timer_;
};

}  // namespace artiface::gui
