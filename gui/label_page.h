// The Label and validate page: open a session, pick a take, scrub its frames frame-exactly,
// see the tracked points (beads and the lip contour) drawn in both views, drag a point to
// correct it, relabel or swap two points, accept or reject frames from the keyboard (A, R;
// arrows to step; Ctrl+Z / Ctrl+Shift+Z), filter to flagged frames, choose an item's
// representative frame. Every edit is written to the session database at once, so it
// survives a crash; undo and redo go through the database too.
// The initial labelling mode shows a take's first frame and its clicks (session take_labels):
// click the chosen marker in a view (the references ref1..ref3 in both views, six clicks,
// label a take), drag or remove a click, and save (pipeline/labelling.h), which sets a
// tracked take back to be tracked again, asking first if that replaces corrections or
// validations.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include <QImage>
#include <QStringList>
#include <QWidget>

#include "calib/camera.h"
#include "gui/frame_overlay.h"
#include "session/store.h"

class QCheckBox;
class QComboBox;
class QLabel;
class QLineEdit;
class QListWidget;
class QPushButton;
class QSlider;

namespace artiface::capture {
class RecordingReader;
}

namespace artiface::gui {

/// Shows one frame scaled to fit, with the view regions outlined and, optionally, points
/// drawn over it that can be picked and dragged with the mouse.
class FrameView : public QWidget {
  Q_OBJECT

 public:
  explicit FrameView(QWidget* parent = nullptr);
  void SetFrame(QImage image);
  void SetRegions(std::vector<calib::ViewRegion> regions) {
    regions_ = std::move(regions);
    update();
  }
  void SetPoints(std::vector<OverlayPoint> points) {
    points_ = std::move(points);
    update();
  }
  void SetSelected(int point) {
    selected_ = point;
    update();
  }
  /// Arrows from an image position (px) to another (e.g. calibration residuals, magnified).
  struct Arrow {
    QPointF from, to;
    QColor colour;
  };
  void SetArrows(std::vector<Arrow> arrows) {
    arrows_ = std::move(arrows);
    update();
  }
  /// Marks (a cross) at image positions, e.g. points not found.
  struct Mark {
    QPointF at;
    QColor colour;
    QString text;
    bool cross = true;  // else a small circle
  };
  void SetMarks(std::vector<Mark> marks) {
    marks_ = std::move(marks);
    update();
  }
  const QImage& image() const { return image_; }
  const std::vector<OverlayPoint>& points() const { return points_; }
  /// Widget position of an image pixel, and back.
  QPointF ToWidget(const Eigen::Vector2d& px) const;
  Eigen::Vector2d ToImage(QPointF w) const;
  /// The view region an image position lies in, if any.
  std::optional<calib::View> ViewAt(const Eigen::Vector2d& px) const;
  QSize sizeHint() const override { return {640, 360}; }

 Q_SIGNALS:
  /// A point was picked (index into points(), -1 for none).
  void PointSelected(int point);
  /// A point's image in `view` was dragged to `px`.
  void PointDragged(int point, int view, double x_px, double y_px);
  /// A click on the image away from any point (for seeding).
  void ImageClicked(double x_px, double y_px);

 protected:
  void paintEvent(QPaintEvent* event) override;
  void mousePressEvent(QMouseEvent* event) override;
  void mouseMoveEvent(QMouseEvent* event) override;
  void mouseReleaseEvent(QMouseEvent* event) override;

 private:
  QRectF Target() const;
  QImage image_;
  std::vector<calib::ViewRegion> regions_;
  std::vector<OverlayPoint> points_;
  std::vector<Arrow> arrows_;
  std::vector<Mark> marks_;
  int selected_ = -1;
  int drag_point_ = -1, drag_view_ = 0;
  QPointF drag_at_;
  bool dragging_ = false;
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

  /// Moves point `point`'s image in `view` to `px` (as a drag does); error or empty.
  QString MovePoint(int point, calib::View view, const Eigen::Vector2d& px);
  /// Gives point `from`'s position to `to` and leaves `from` missing (a bead given the
  /// wrong name); error or empty.
  QString Relabel(int from, int to);
  /// Exchanges the positions of two points; error or empty.
  QString Swap(int a, int b);

  int frame_index() const { return frame_; }
  int frame_count() const;
  int num_takes() const { return static_cast<int>(takes_.size()); }
  session::Validation current_validation();
  QString status() const;
  session::SessionStore* store() { return store_.get(); }
  std::int64_t take_id() const { return take_ >= 0 ? takes_[static_cast<size_t>(take_)].id : 0; }
  FrameView* view() const { return view_; }
  const SessionGeometry& geometry() const { return geometry_; }
  int selected_point() const { return selected_; }
  void SelectPoint(int point);

  // Initial labelling ----------------------------------------------------------------------
  /// Enters (shows frame 0 and the take's stored clicks) or leaves the initial labelling mode
  /// of the selected take; leaving with unsaved clicks asks first. Error or empty.
  QString SetLabellingMode(bool on);
  bool labelling() const { return labelling_; }
  /// The marker the next click places (the layout's markers, the references first).
  QString chosen_marker() const;
  QStringList labelling_markers() const;
  void ChooseMarker(const QString& name);
  /// Places the chosen marker's click at image position `px` in the view whose region holds
  /// it (replacing its click in that view) and chooses the next reference not clicked in
  /// that view. Outside both regions nothing is placed: the message, also in the status line.
  QString ClickAt(const Eigen::Vector2d& px);
  /// Moves click `index` (of clicks()) to `px`, which must stay in its view's region.
  QString MoveClick(int index, const Eigen::Vector2d& px);
  QString RemoveClick(int index);
  /// The clicks shown (saved or not), and whether some are not saved.
  const std::vector<session::MarkerLabel>& clicks() const { return clicks_; }
  bool clicks_unsaved() const { return clicks_unsaved_; }
  int selected_click() const { return selected_click_; }
  /// "ref1 ref2 ref3: front 3/3, profile 2/3" and what saving will do.
  QString labelling_summary() const;
  /// Writes the clicks (SetTakeLabels in one transaction); a tracked take is set back to be
  /// tracked again; if that replaces corrections or validations, asks first and, refused,
  /// writes nothing. Error (or the refusal) or empty.
  QString SaveLabelling();
  /// The yes/no question asked before an edit is lost (a dialog; tests set their own).
  void SetConfirm(std::function<bool(const QString&)> confirm) { confirm_ = std::move(confirm); }

 protected:
  void keyPressEvent(QKeyEvent* event) override;

 private:
  struct Edit {
    std::int64_t take_id;
    int frame;
    bool validation;  // else point corrections
    session::Validation before, after;
    std::string before_reason, after_reason;
    int corrections = 0;  // how many store corrections this edit made
  };
  void Apply(const Edit& d, bool forward);
  void Push(const Edit& d);
  void UpdateInfo();
  void UpdateOverlay();
  QString Correct(const std::vector<std::pair<int, Eigen::Vector3d>>& moves);
  void ShowClicks();
  void UpdateLabellingInfo();
  void LoadClicks();
  bool Confirm(const QString& question);

  std::unique_ptr<session::SessionStore> store_;
  std::vector<session::Take> takes_;
  int take_ = -1;
  int frame_ = 0;
  std::unique_ptr<capture::RecordingReader> reader_;
  std::vector<int> flagged_;
  bool flagged_only_ = false;
  std::vector<Edit> undo_, redo_;
  SessionGeometry geometry_;
  std::optional<session::FrameResult> result_;
  std::optional<calib::Rigid3> pose_;
  int selected_ = -1;
  QString last_error_;
  bool labelling_ = false;
  std::vector<session::MarkerLabel> clicks_;
  bool clicks_unsaved_ = false;
  int selected_click_ = -1;
  std::function<bool(const QString&)> confirm_;

  QLineEdit* db_path_;
  QListWidget* take_list_;
  FrameView* view_;
  QSlider* scrub_;
  QLabel* info_;
  QLabel* point_info_;
  QLineEdit* reason_;
  QCheckBox* flagged_box_;
  QComboBox* other_point_;
  QPushButton* labelling_button_;
  QWidget* labelling_panel_;
  QComboBox* marker_choice_;
  QLabel* labelling_info_;
  std::vector<QWidget*> validation_widgets_;
};

}  // namespace artiface::gui
