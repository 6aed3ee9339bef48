// The Calibrate page: load a rig, a calibration object (and, for plain dots, seeds from a
// file or clicked on the image), and a calibration sequence (an image folder or a video);
// detect the object in every frame and calibrate off the GUI thread (progress bar, cancel);
// browse the frames with the found points, the rejected ones and the residual arrows of the
// fit per view; accept: write the calibration file (and its report) and store it in the
// session database.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <QFutureWatcher>
#include <QWidget>

#include "calib/calib_object.h"
#include "calib/calibrate.h"
#include "calib/detect.h"
#include "calib/rig_io.h"
#include "pipeline/job.h"

class QLabel;
class QLineEdit;
class QListWidget;
class QProgressBar;
class QPushButton;
class QSlider;
class QSpinBox;
class QPlainTextEdit;

namespace artiface::capture {
class SeekableFrameSource;
}

namespace artiface::gui {

class FrameView;

class CalibratePage : public QWidget {
  Q_OBJECT

 public:
  explicit CalibratePage(QWidget* parent = nullptr);
  ~CalibratePage() override;

  void SetRig(const QString& path);
  void SetObject(const QString& path);
  void SetSeeds(const QString& path);
  /// A folder of images or a video file.
  void SetSequence(const QString& path);
  void SetOutput(const QString& calib_json);
  void SetSession(const QString& db);

  /// Loads the files and shows the first frame; error or empty.
  QString Load();
  /// Starts detection and calibration in the background; Finished follows.
  void Run();
  void Cancel();
  bool running() const;
  /// Writes the calibration (file, report, session); error or empty.
  QString AcceptCalibration();
  /// Adds a seed for the current frame (as a click does): the view is the region `px` is in.
  QString AddSeed(int point_id, const Eigen::Vector2d& px);

  void ShowFrame(int index);
  int frame_count() const;
  const calib::CalibrationResult* result() const { return result_ ? &*result_ : nullptr; }
  const std::vector<calib::Seed>& clicked_seeds() const { return clicked_; }
  QString status() const;
  FrameView* view() const { return view_; }
  /// Found and rejected points of the shown frame, per view.
  std::array<int, 2> found_in_frame() const { return found_; }
  std::array<int, 2> rejected_in_frame() const { return rejected_count_; }
  int arrows_in_frame() const { return arrows_; }

 Q_SIGNALS:
  void Finished(bool ok, const QString& message);

 private:
  struct Output {
    std::string error;
    bool cancelled = false;
    int frames_read = 0;
    std::vector<calib::FrameObservations> frames;
    std::vector<calib::RejectedPoint> rejected;
    std::array<std::vector<int>, 2> never_found;
    std::optional<calib::CalibrationResult> result;
  };
  void OnFinished();
  void OnProgress(const pipeline::Progress& p);

  QLineEdit *rig_path_, *object_path_, *seeds_path_, *sequence_path_, *out_path_, *session_path_;
  QPushButton *load_, *run_, *cancel_, *accept_;
  QProgressBar* progress_;
  QLabel* status_;
  QLabel* frame_info_;
  FrameView* view_;
  QSlider* scrub_;
  QSpinBox* seed_id_;
  QListWidget* seed_list_;
  QPlainTextEdit* summary_;

  std::optional<calib::RigFile> rig_;
  std::optional<calib::CalibObject> object_;
  std::unique_ptr<capture::SeekableFrameSource> frames_;
  std::vector<calib::Seed> clicked_;
  std::shared_ptr<pipeline::CancelToken> cancel_token_;
  QFutureWatcher<Output> watcher_;
  Output out_;
  std::optional<calib::CalibrationResult> result_;
  int frame_ = 0;
  std::array<int, 2> found_{}, rejected_count_{};
  int arrows_ = 0;
};

}  // namespace artiface::gui
