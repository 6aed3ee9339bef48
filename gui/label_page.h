// The Label and validate page: open a session, pick a take, scrub its frames frame-exactly,
// accept or reject frames from the keyboard (A, R; arrows to step; Ctrl+Z / Ctrl+Shift+Z),
// filter to flagged frames, choose an item's representative frame. Every decision is
// written to the session database at once, so it survives a crash.
#pragma once

#include <QImage>
#include <QWidget>

#include <memory>
#include <vector>

#include "calib/camera.h"
#include "session/store.h"

class QCheckBox;
class QLabel;
class QLineEdit;
class QListWidget;
class QSlider;

namespace artiface::capture {
class RecordingReader;
}

namespace artiface::gui {

/// Shows one frame scaled to fit, with the view regions outlined.
class FrameView : public QWidget {
  Q_OBJECT

 public:
  explicit FrameView(QWidget* parent = nullptr);
  void SetFrame(QImage image);
  void SetRegions(std::vector<calib::ViewRegion> regions) { regions_ = std::move(regions); }
  QSize sizeHint() const override { return {640, 360}; }

 protected:
  void paintEvent(QPaintEvent* event) override;

 private:
  QImage image_;
  std::vector<calib::ViewRegion> regions_;
};

class LabelPage : public QWidget {
  Q_OBJECT

 public:
  explicit LabelPage(QWidget* parent = nullptr);
  ~LabelPage() override;

  /// Opens a session database; returns an error message or empty.
  QString OpenSession(const QString& path);
  /// Selects the k-th take of the session and shows its first frame; error or empty.
  QString SelectTake(int k);
  /// Shows frame `index` (clamped); returns the time it took in milliseconds.
  double GoToFrame(int index);
  void Step(int delta);

  void Accept();
  /// Rejects the current frame with the reason typed in the reason box (or `reason`).
  QString Reject(const QString& reason = {});
  bool Undo();
  bool Redo();
  void SetFlaggedOnly(bool on);
  /// Makes the current frame its item's representative frame (overriding any proposal).
  void ChooseRepresentative();

  int frame_index() const { return frame_; }
  int frame_count() const;
  int num_takes() const { return static_cast<int>(takes_.size()); }
  session::Validation current_validation();
  QString status() const;
  session::SessionStore* store() { return store_.get(); }
  std::int64_t take_id() const { return take_ >= 0 ? takes_[static_cast<size_t>(take_)].id : 0; }

 protected:
  void keyPressEvent(QKeyEvent* event) override;

 private:
  struct Decision {
    std::int64_t take_id;
    int frame;
    session::Validation before, after;
    std::string before_reason, after_reason;
  };
  void Apply(const Decision& d, bool forward);
  void UpdateInfo();

  std::unique_ptr<session::SessionStore> store_;
  std::vector<session::Take> takes_;
  int take_ = -1;
  int frame_ = 0;
  std::unique_ptr<capture::RecordingReader> reader_;
  std::vector<int> flagged_;
  bool flagged_only_ = false;
  std::vector<Decision> undo_, redo_;

  QLineEdit* db_path_;
  QListWidget* take_list_;
  FrameView* view_;
  QSlider* scrub_;
  QLabel* info_;
  QLineEdit* reason_;
  QCheckBox* flagged_box_;
};

}  // namespace artiface::gui
