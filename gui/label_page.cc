#include "gui/label_page.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <map>

#include <QCheckBox>
#include <QComboBox>
#include <QElapsedTimer>
#include <QFileDialog>
#include <QHBoxLayout>
#include <QKeyEvent>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QMessageBox>
#include <QMouseEvent>
#include <QPainter>
#include <QPainterPath>
#include <QPushButton>
#include <QSlider>
#include <QVBoxLayout>

#include "capture/recording.h"
#include "gui/image_convert.h"
#include "pipeline/labelling.h"
#include "util/error.h"

namespace artiface::gui {

// ---------------------------------------------------------------------------------------
// FrameView

FrameView::FrameView(QWidget* parent) : QWidget(parent) {
  setMinimumSize(320, 180);
  setMouseTracking(false);
}

void FrameView::SetFrame(QImage image) {
  image_ = std::move(image);
  update();
}

QRectF FrameView::Target() const {
  if (image_.isNull()) return {};
  const double s = std::min(width() / static_cast<double>(image_.width()),
                            height() / static_cast<double>(image_.height()));
  return {(width() - image_.width() * s) / 2, (height() - image_.height() * s) / 2,
          image_.width() * s, image_.height() * s};
}

QPointF FrameView::ToWidget(const Eigen::Vector2d& px) const {
  const QRectF t = Target();
  if (t.isEmpty()) return {};
  const double s = t.width() / image_.width();
  // Pixel centres are at integer coordinates: pixel (0, 0) covers [-0.5, 0.5).
  return {t.x() + (px.x() + 0.5) * s, t.y() + (px.y() + 0.5) * s};
}

Eigen::Vector2d FrameView::ToImage(QPointF w) const {
  const QRectF t = Target();
  if (t.isEmpty()) return Eigen::Vector2d::Zero();
  const double s = t.width() / image_.width();
  return {(w.x() - t.x()) / s - 0.5, (w.y() - t.y()) / s - 0.5};
}

std::optional<calib::View> FrameView::ViewAt(const Eigen::Vector2d& px) const {
  for (size_t v = 0; v < regions_.size() && v < 2; ++v)
    if (regions_[v].Contains(px)) return static_cast<calib::View>(v);
  return std::nullopt;
}

void FrameView::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.fillRect(rect(), QColor(40, 40, 40));
  if (image_.isNull()) {
    p.setPen(Qt::lightGray);
    p.drawText(rect(), Qt::AlignCenter, tr("no frame"));
    return;
  }
  const QRectF target = Target();
  const double s = target.width() / image_.width();
  p.drawImage(target, image_);
  p.setRenderHint(QPainter::Antialiasing);
  p.setPen(QPen(QColor(255, 200, 0), 1, Qt::DashLine));
  for (const calib::ViewRegion& r : regions_)
    p.drawRect(QRectF(target.x() + r.x * s, target.y() + r.y * s, r.width * s, r.height * s));
  // Sizes in device-independent pixels (Qt scales them on a high-DPI screen).
  const double radius = 5;
  QFont small = font();
  small.setPointSizeF(std::max(6.0, small.pointSizeF() * 0.75));
  p.setFont(small);
  for (int v = 0; v < 2; ++v) {
    // The lip contour, joined in the order of the points.
    QPainterPath lips;
    bool started = false;
    for (const OverlayPoint& pt : points_) {
      if (!pt.lip || !pt.px[static_cast<size_t>(v)]) continue;
      const QPointF w = ToWidget(*pt.px[static_cast<size_t>(v)]);
      if (!started)
        lips.moveTo(w), started = true;
      else
        lips.lineTo(w);
    }
    if (started) {
      lips.closeSubpath();
      p.setPen(QPen(QColor(90, 200, 255), 1.5));
      p.setBrush(Qt::NoBrush);
      p.drawPath(lips);
    }
  }
  for (size_t k = 0; k < points_.size(); ++k) {
    const OverlayPoint& pt = points_[k];
    for (int v = 0; v < 2; ++v) {
      if (!pt.px[static_cast<size_t>(v)]) continue;
      QPointF w = ToWidget(*pt.px[static_cast<size_t>(v)]);
      if (dragging_ && drag_point_ == static_cast<int>(k) && drag_view_ == v) w = drag_at_;
      const bool sel = static_cast<int>(k) == selected_;
      p.setPen(
          QPen(sel ? QColor(255, 60, 60) : (pt.lip ? QColor(90, 200, 255) : QColor(60, 255, 120)),
               sel ? 2.5 : 1.5));
      p.setBrush(Qt::NoBrush);
      p.drawEllipse(w, pt.lip ? radius * 0.6 : radius, pt.lip ? radius * 0.6 : radius);
      if (!pt.lip || sel) {
        p.setPen(sel ? QColor(255, 120, 120) : QColor(230, 255, 230));
        p.drawText(w + QPointF(radius + 1, -radius), QString::fromStdString(pt.name));
      }
    }
  }
  for (const Arrow& a : arrows_) {
    p.setPen(QPen(a.colour, 1.5));
    const QPointF from = ToWidget({a.from.x(), a.from.y()}), to = ToWidget({a.to.x(), a.to.y()});
    p.drawLine(from, to);
    p.drawEllipse(from, 1.5, 1.5);
  }
  for (const Mark& m : marks_) {
    const QPointF w = ToWidget({m.at.x(), m.at.y()});
    p.setPen(QPen(m.colour, m.cross ? 2 : 1.5));
    p.setBrush(Qt::NoBrush);
    if (m.cross) {
      p.drawLine(w + QPointF(-4, -4), w + QPointF(4, 4));
      p.drawLine(w + QPointF(-4, 4), w + QPointF(4, -4));
    } else {
      p.drawEllipse(w, 3, 3);
    }
    if (!m.text.isEmpty()) p.drawText(w + QPointF(6, -4), m.text);
  }
}

void FrameView::mousePressEvent(QMouseEvent* e) {
  if (e->button() != Qt::LeftButton || image_.isNull()) return QWidget::mousePressEvent(e);
  const QPointF at = e->position();
  int best = -1, best_view = 0;
  double best_d = 10;  // pick radius, device-independent pixels
  for (size_t k = 0; k < points_.size(); ++k)
    for (int v = 0; v < 2; ++v)
      if (points_[k].px[static_cast<size_t>(v)]) {
        const QPointF d = ToWidget(*points_[k].px[static_cast<size_t>(v)]) - at;
        const double dist = std::hypot(d.x(), d.y());
        if (dist < best_d) best_d = dist, best = static_cast<int>(k), best_view = v;
      }
  if (best < 0) {
    const Eigen::Vector2d px = ToImage(at);
    Q_EMIT ImageClicked(px.x(), px.y());
    return;
  }
  selected_ = best;
  drag_point_ = best;
  drag_view_ = best_view;
  drag_at_ = at;
  dragging_ = false;
  Q_EMIT PointSelected(best);
  update();
}

void FrameView::mouseMoveEvent(QMouseEvent* e) {
  if (drag_point_ < 0) return QWidget::mouseMoveEvent(e);
  drag_at_ = e->position();
  dragging_ = true;
  update();
}

void FrameView::mouseReleaseEvent(QMouseEvent* e) {
  if (drag_point_ < 0) return QWidget::mouseReleaseEvent(e);
  const int k = drag_point_, v = drag_view_;
  const bool moved = dragging_;
  drag_point_ = -1;
  dragging_ = false;
  if (moved) {
    const Eigen::Vector2d px = ToImage(e->position());
    Q_EMIT PointDragged(k, v, px.x(), px.y());
  }
  update();
}

// ---------------------------------------------------------------------------------------
// LabelPage

LabelPage::LabelPage(QWidget* parent) : QWidget(parent) {
  setFocusPolicy(Qt::StrongFocus);
  auto* top = new QVBoxLayout(this);
  auto* open_row = new QHBoxLayout;
  db_path_ = new QLineEdit;
  db_path_->setPlaceholderText(tr("session database"));
  auto* browse = new QPushButton(tr("Session..."));
  auto* open = new QPushButton(tr("Open"));
  open_row->addWidget(new QLabel(tr("Session")));
  open_row->addWidget(db_path_, 1);
  open_row->addWidget(browse);
  open_row->addWidget(open);
  top->addLayout(open_row);

  auto* body = new QHBoxLayout;
  take_list_ = new QListWidget;
  take_list_->setMaximumWidth(fontMetrics().horizontalAdvance(QLatin1Char('M')) * 16);
  body->addWidget(take_list_);
  auto* centre = new QVBoxLayout;
  view_ = new FrameView;
  centre->addWidget(view_, 1);
  scrub_ = new QSlider(Qt::Horizontal);
  scrub_->setRange(0, 0);
  centre->addWidget(scrub_);
  info_ = new QLabel(tr("Open a session to browse its takes."));
  info_->setWordWrap(true);
  centre->addWidget(info_);
  auto* point_row = new QHBoxLayout;
  point_info_ = new QLabel(tr("Click a point to select it; drag it to correct it."));
  other_point_ = new QComboBox;
  other_point_->setMinimumContentsLength(8);
  auto* relabel = new QPushButton(tr("Relabel as"));
  auto* swap = new QPushButton(tr("Swap with"));
  point_row->addWidget(point_info_, 1);
  point_row->addWidget(relabel);
  point_row->addWidget(swap);
  point_row->addWidget(other_point_);
  centre->addLayout(point_row);
  auto* actions = new QHBoxLayout;
  auto* accept = new QPushButton(tr("Accept (A)"));
  reason_ = new QLineEdit;
  reason_->setPlaceholderText(tr("reason for a rejection"));
  auto* reject = new QPushButton(tr("Reject (R)"));
  auto* undo = new QPushButton(tr("Undo"));
  auto* redo = new QPushButton(tr("Redo"));
  auto* rep = new QPushButton(tr("Representative"));
  flagged_box_ = new QCheckBox(tr("flagged frames only"));
  for (QWidget* w :
       std::initializer_list<QWidget*>{accept, reason_, reject, undo, redo, rep, flagged_box_})
    actions->addWidget(w);
  centre->addLayout(actions);
  validation_widgets_ = {scrub_, relabel, swap, other_point_, accept,      reason_,
                         reject, undo,    redo, rep,          flagged_box_};
  // The initial labelling: clicks on the markers of the take's first frame.
  auto* labelling_row = new QHBoxLayout;
  labelling_button_ = new QPushButton(tr("Initial labelling"));
  labelling_button_->setCheckable(true);
  labelling_button_->setToolTip(
      tr("Click the markers of the take's first frame: ref1, ref2, ref3 in both views (six "
         "clicks) label a take; more markers may be clicked"));
  labelling_panel_ = new QWidget;
  auto* panel = new QHBoxLayout(labelling_panel_);
  panel->setContentsMargins(0, 0, 0, 0);
  marker_choice_ = new QComboBox;
  marker_choice_->setMinimumContentsLength(8);
  auto* remove_click = new QPushButton(tr("Remove click"));
  auto* save_labels = new QPushButton(tr("Save labelling"));
  panel->addWidget(new QLabel(tr("Marker")));
  panel->addWidget(marker_choice_);
  panel->addWidget(remove_click);
  panel->addWidget(save_labels);
  labelling_info_ = new QLabel;
  labelling_info_->setWordWrap(true);
  labelling_row->addWidget(labelling_button_);
  labelling_row->addWidget(labelling_panel_);
  labelling_row->addWidget(labelling_info_, 1);
  labelling_panel_->setVisible(false);
  centre->addLayout(labelling_row);
  body->addLayout(centre, 1);
  top->addLayout(body, 1);

  connect(browse, &QPushButton::clicked, this, [this] {
    const QString f = QFileDialog::getOpenFileName(this, tr("Session database"), {},
                                                   tr("Session (*.db *.sqlite)"));
    if (!f.isEmpty()) db_path_->setText(f);
  });
  connect(open, &QPushButton::clicked, this,
          [this] { info_->setText(OpenSession(db_path_->text())); });
  connect(take_list_, &QListWidget::currentRowChanged, this, [this](int row) {
    if (row >= 0 && row != take_) {
      const QString err = SelectTake(row);
      if (!err.isEmpty()) info_->setText(err);
    }
  });
  connect(scrub_, &QSlider::valueChanged, this, [this](int v) {
    if (v != frame_) GoToFrame(v);
  });
  connect(accept, &QPushButton::clicked, this, &LabelPage::Accept);
  connect(reject, &QPushButton::clicked, this, [this] { Reject(); });
  connect(undo, &QPushButton::clicked, this, &LabelPage::Undo);
  connect(redo, &QPushButton::clicked, this, &LabelPage::Redo);
  connect(rep, &QPushButton::clicked, this, &LabelPage::ChooseRepresentative);
  connect(flagged_box_, &QCheckBox::toggled, this, &LabelPage::SetFlaggedOnly);
  connect(view_, &FrameView::PointSelected, this, [this](int k) {
    if (labelling_) {
      selected_click_ = k;
      UpdateLabellingInfo();
    } else {
      SelectPoint(k);
    }
  });
  connect(view_, &FrameView::PointDragged, this, [this](int k, int v, double x, double y) {
    if (labelling_) {
      MoveClick(k, {x, y});
      return;
    }
    const QString err = MovePoint(k, static_cast<calib::View>(v), {x, y});
    if (!err.isEmpty()) point_info_->setText(err);
  });
  connect(view_, &FrameView::ImageClicked, this, [this](double x, double y) {
    if (labelling_) ClickAt({x, y});
  });
  connect(labelling_button_, &QPushButton::toggled, this, [this](bool on) {
    if (on != labelling_) {
      const QString err = SetLabellingMode(on);
      if (!err.isEmpty()) info_->setText(err);
    }
  });
  connect(remove_click, &QPushButton::clicked, this, [this] { RemoveClick(selected_click_); });
  connect(save_labels, &QPushButton::clicked, this, [this] { SaveLabelling(); });
  connect(relabel, &QPushButton::clicked, this, [this] {
    const QString err = Relabel(selected_, other_point_->currentIndex());
    if (!err.isEmpty()) point_info_->setText(err);
  });
  connect(swap, &QPushButton::clicked, this, [this] {
    const QString err = Swap(selected_, other_point_->currentIndex());
    if (!err.isEmpty()) point_info_->setText(err);
  });
}

LabelPage::~LabelPage() = default;

QString LabelPage::OpenSession(const QString& path) {
  try {
    auto store = std::make_unique<session::SessionStore>(path.toStdString());
    store_ = std::move(store);
  } catch (const std::exception& e) {
    return QString::fromStdString(e.what());
  }
  db_path_->setText(path);
  takes_ = store_->Takes();
  geometry_ = LoadSessionGeometry(*store_);
  view_->SetRegions(geometry_.regions);
  other_point_->clear();
  for (const std::string& n : geometry_.point_names)
    other_point_->addItem(QString::fromStdString(n));
  marker_choice_->clear();
  QString layout_problem;
  std::vector<std::string> markers;
  try {
    if (const auto layout = store_->StationFile("bead_layout"))
      markers =
          pipeline::LabellingMarkers(*layout, path.toStdString() + ": station file 'bead_layout'");
    else
      layout_problem =
          tr("the session has no bead layout (station file bead_layout): only the "
             "references can be clicked");
  } catch (const std::exception& e) {
    layout_problem = QString::fromStdString(e.what());
  }
  if (markers.empty())
    markers.assign(pipeline::kReferenceMarkers.begin(), pipeline::kReferenceMarkers.end());
  for (const std::string& n : markers) marker_choice_->addItem(QString::fromStdString(n));
  marker_choice_->setToolTip(layout_problem);
  clicks_.clear();
  clicks_unsaved_ = false;
  take_list_->blockSignals(true);
  take_list_->clear();
  std::map<std::int64_t, std::string> codes;
  for (const auto& item : store_->Corpus()) codes[item.id] = item.code;
  for (const auto& t : takes_)
    take_list_->addItem(QString("%1 #%2 (%3 frames)")
                            .arg(QString::fromStdString(codes[t.item_id]))
                            .arg(t.attempt)
                            .arg(t.frame_count));
  take_list_->blockSignals(false);
  take_ = -1;
  undo_.clear();
  redo_.clear();
  if (!takes_.empty()) {
    const QString err = SelectTake(0);
    if (!err.isEmpty()) return err;
  }
  return tr("%1 takes").arg(takes_.size());
}

QString LabelPage::SelectTake(int k) {
  if (!store_ || k < 0 || k >= num_takes()) return tr("no such take");
  if (labelling_ && clicks_unsaved_ && k != take_ &&
      !Confirm(tr("The clicks of this take are not saved. Discard them?"))) {
    take_list_->blockSignals(true);
    take_list_->setCurrentRow(take_);
    take_list_->blockSignals(false);
    return tr("the clicks are not saved: stayed on this take");
  }
  const session::Take& t = takes_[static_cast<size_t>(k)];
  try {
    auto reader = std::make_unique<capture::RecordingReader>(t.video_path);
    reader->Open();
    reader_ = std::move(reader);
  } catch (const std::exception& e) {
    reader_.reset();
    take_ = k;
    return QString::fromStdString(e.what());
  }
  take_ = k;
  take_list_->blockSignals(true);
  take_list_->setCurrentRow(k);
  take_list_->blockSignals(false);
  flagged_ = store_->FlaggedFrames(t.id);
  LoadClicks();
  scrub_->blockSignals(true);
  scrub_->setRange(0, std::max(0, frame_count() - 1));
  scrub_->blockSignals(false);
  GoToFrame(0);
  return {};
}

int LabelPage::frame_count() const { return reader_ ? static_cast<int>(reader_->FrameCount()) : 0; }

double LabelPage::GoToFrame(int index) {
  QElapsedTimer timer;
  timer.start();
  if (!reader_ || frame_count() == 0) return 0;
  if (labelling_) index = 0;  // the labelling is made on the first frame
  frame_ = std::clamp(index, 0, frame_count() - 1);
  try {
    view_->SetFrame(ToQImage(reader_->ReadAt(frame_).image));
  } catch (const std::exception& e) {
    view_->SetFrame({});
    info_->setText(QString::fromStdString(e.what()));
    return static_cast<double>(timer.nsecsElapsed()) / 1e6;
  }
  scrub_->blockSignals(true);
  scrub_->setValue(frame_);
  scrub_->blockSignals(false);
  result_ = store_->Result(take_id(), frame_);
  UpdateOverlay();
  UpdateInfo();
  return static_cast<double>(timer.nsecsElapsed()) / 1e6;
}

void LabelPage::UpdateOverlay() {
  if (labelling_) {
    ShowClicks();
    return;
  }
  pose_.reset();
  if (result_) pose_ = PoseFromQuality(result_->quality_json);
  if (result_ && pose_)
    view_->SetPoints(ProjectResult(geometry_, *result_, *pose_));
  else
    view_->SetPoints({});
  view_->SetSelected(selected_);
}

void LabelPage::Step(int delta) {
  if (!flagged_only_) {
    GoToFrame(frame_ + delta);
    return;
  }
  if (flagged_.empty()) return;
  if (delta > 0) {
    auto it = std::upper_bound(flagged_.begin(), flagged_.end(), frame_);
    if (it != flagged_.end()) GoToFrame(*it);
  } else {
    auto it = std::lower_bound(flagged_.begin(), flagged_.end(), frame_);
    if (it != flagged_.begin()) GoToFrame(*(it - 1));
  }
}

session::Validation LabelPage::current_validation() {
  if (!store_ || take_ < 0) return session::Validation::kUnreviewed;
  return store_->GetValidation(take_id(), frame_);
}

void LabelPage::Apply(const Edit& d, bool forward) {
  if (d.validation) {
    store_->SetValidation(d.take_id, d.frame, forward ? d.after : d.before,
                          forward ? d.after_reason : d.before_reason);
    return;
  }
  for (int k = 0; k < d.corrections; ++k) {
    if (forward)
      store_->RedoCorrection(d.take_id, d.frame);
    else
      store_->UndoLastCorrection(d.take_id, d.frame);
  }
}

void LabelPage::Push(const Edit& d) {
  undo_.push_back(d);
  redo_.clear();
}

void LabelPage::Accept() {
  if (!store_ || take_ < 0 || labelling_) return;
  Edit d{take_id(),
         frame_,
         true,
         current_validation(),
         session::Validation::kAccepted,
         store_->RejectionReason(take_id(), frame_).value_or(""),
         "",
         0};
  Apply(d, true);
  Push(d);
  Step(1);
}

QString LabelPage::Reject(const QString& reason) {
  if (!store_ || take_ < 0) return tr("no frame");
  if (labelling_) return tr("leave the initial labelling to validate frames");
  const QString why = reason.isEmpty() ? reason_->text().trimmed() : reason;
  if (why.isEmpty()) {
    info_->setText(tr("Type a reason for the rejection first."));
    reason_->setFocus();
    return info_->text();
  }
  Edit d{take_id(),
         frame_,
         true,
         current_validation(),
         session::Validation::kRejected,
         store_->RejectionReason(take_id(), frame_).value_or(""),
         why.toStdString(),
         0};
  Apply(d, true);
  Push(d);
  Step(1);
  return {};
}

bool LabelPage::Undo() {
  if (undo_.empty() || labelling_) return false;
  const Edit d = undo_.back();
  undo_.pop_back();
  Apply(d, false);
  redo_.push_back(d);
  if (take_ >= 0 && d.take_id == take_id()) GoToFrame(d.frame);
  return true;
}

bool LabelPage::Redo() {
  if (redo_.empty() || labelling_) return false;
  const Edit d = redo_.back();
  redo_.pop_back();
  Apply(d, true);
  undo_.push_back(d);
  if (take_ >= 0 && d.take_id == take_id()) GoToFrame(d.frame);
  return true;
}

void LabelPage::SetFlaggedOnly(bool on) {
  flagged_only_ = on;
  flagged_box_->blockSignals(true);
  flagged_box_->setChecked(on);
  flagged_box_->blockSignals(false);
  if (on && !flagged_.empty() && !std::binary_search(flagged_.begin(), flagged_.end(), frame_))
    GoToFrame(flagged_.front());
  UpdateInfo();
}

void LabelPage::ChooseRepresentative() {
  if (!store_ || take_ < 0) return;
  store_->OverrideRepresentative(takes_[static_cast<size_t>(take_)].item_id, take_id(), frame_);
  UpdateInfo();
}

void LabelPage::SelectPoint(int point) {
  const auto& pts = view_->points();
  selected_ = point >= 0 && point < static_cast<int>(pts.size()) ? point : -1;
  view_->SetSelected(selected_);
  if (selected_ < 0) {
    point_info_->setText(tr("no point selected"));
    return;
  }
  const OverlayPoint& p = pts[static_cast<size_t>(selected_)];
  QString text = QString::fromStdString(p.name);
  for (int v = 0; v < 2; ++v) {
    text += QString(", %1 ").arg(calib::ViewName(static_cast<calib::View>(v)));
    text += p.px[static_cast<size_t>(v)] ? QString("(%1, %2)")
                                               .arg(p.px[static_cast<size_t>(v)]->x(), 0, 'f', 1)
                                               .arg(p.px[static_cast<size_t>(v)]->y(), 0, 'f', 1)
                                         : tr("not seen");
  }
  point_info_->setText(text);
}

QString LabelPage::Correct(const std::vector<std::pair<int, Eigen::Vector3d>>& moves) {
  if (!store_ || take_ < 0 || !result_) return tr("this frame has no tracked points");
  const int n = static_cast<int>(result_->points.size() / 3);
  for (const auto& [k, xyz] : moves)
    if (k < 0 || k >= n) return tr("no point %1 in this frame").arg(k);
  Edit d{take_id(), frame_, false, {}, {}, "", "", 0};
  for (const auto& [k, xyz] : moves) {
    const double v[3] = {xyz.x(), xyz.y(), xyz.z()};
    store_->CorrectPoint(take_id(), frame_, k, v);
    ++d.corrections;
  }
  Push(d);
  GoToFrame(frame_);
  SelectPoint(selected_);
  return {};
}

QString LabelPage::MovePoint(int point, calib::View view, const Eigen::Vector2d& px) {
  const auto& pts = view_->points();
  if (point < 0 || point >= static_cast<int>(pts.size())) return tr("no such point");
  if (!pose_) return tr("this frame has no head pose: its points cannot be moved in the image");
  const auto head = MovedPoint(geometry_, *pose_, pts[static_cast<size_t>(point)], view, px);
  if (!head)
    return tr("cannot place the point there (%1)").arg(QString::fromStdString(geometry_.problem));
  return Correct({{point, *head}});
}

QString LabelPage::Relabel(int from, int to) {
  if (!result_) return tr("this frame has no tracked points");
  const int n = static_cast<int>(result_->points.size() / 3);
  if (from < 0 || from >= n || to < 0 || to >= n || from == to)
    return tr("choose two different points");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Eigen::Vector3d a(result_->points[3 * static_cast<size_t>(from)],
                          result_->points[3 * static_cast<size_t>(from) + 1],
                          result_->points[3 * static_cast<size_t>(from) + 2]);
  return Correct({{to, a}, {from, Eigen::Vector3d(nan, nan, nan)}});
}

QString LabelPage::Swap(int a, int b) {
  if (!result_) return tr("this frame has no tracked points");
  const int n = static_cast<int>(result_->points.size() / 3);
  if (a < 0 || a >= n || b < 0 || b >= n || a == b) return tr("choose two different points");
  auto at = [&](int k) {
    const size_t i = 3 * static_cast<size_t>(k);
    return Eigen::Vector3d(result_->points[i], result_->points[i + 1], result_->points[i + 2]);
  };
  const Eigen::Vector3d pa = at(a), pb = at(b);
  return Correct({{a, pb}, {b, pa}});
}

void LabelPage::UpdateInfo() {
  if (!store_ || take_ < 0) return;
  if (labelling_) {
    info_->setText(
        tr("initial labelling of frame 1: click the chosen marker in its view; drag "
           "a click to move it"));
    UpdateLabellingInfo();
    return;
  }
  const session::Validation v = current_validation();
  QString text =
      tr("frame %1 / %2: %3").arg(frame_ + 1).arg(frame_count()).arg(session::ValidationName(v));
  if (v == session::Validation::kRejected)
    text += " (" + QString::fromStdString(store_->RejectionReason(take_id(), frame_).value_or("")) +
            ")";
  const auto rep = store_->GetRepresentative(takes_[static_cast<size_t>(take_)].item_id);
  if (rep && rep->take_id == take_id() && rep->frame_index == frame_)
    text += tr(", representative frame");
  if (flagged_only_) text += tr(", %1 flagged frames").arg(flagged_.size());
  text += result_ ? tr(", tracked (flags %1)").arg(result_->flags) : tr(", not tracked");
  if (result_ && !pose_) text += tr(", no head pose stored (points not drawn)");
  if (result_ && pose_ && !geometry_.cameras)
    text += ", " + QString::fromStdString(geometry_.problem);
  info_->setText(text);
}

QString LabelPage::status() const { return info_->text(); }

// ---------------------------------------------------------------------------------------
// Initial labelling

bool LabelPage::Confirm(const QString& question) {
  if (confirm_) return confirm_(question);
  return QMessageBox::question(this, tr("Initial labelling"), question,
                               QMessageBox::Yes | QMessageBox::No,
                               QMessageBox::No) == QMessageBox::Yes;
}

void LabelPage::LoadClicks() {
  clicks_ =
      store_ && take_ >= 0 ? store_->TakeLabels(take_id()) : std::vector<session::MarkerLabel>{};
  clicks_unsaved_ = false;
  selected_click_ = -1;
  // The first reference not clicked in the front view, else in the profile view.
  for (int v = 0; v < 2; ++v)
    for (const char* ref : pipeline::kReferenceMarkers)
      if (std::none_of(clicks_.begin(), clicks_.end(), [&](const session::MarkerLabel& l) {
            return l.marker == ref && l.view == v;
          })) {
        ChooseMarker(QString::fromLatin1(ref));
        return;
      }
  ChooseMarker(QStringLiteral("ref1"));
}

QString LabelPage::SetLabellingMode(bool on) {
  if (on && (!store_ || take_ < 0 || !reader_)) {
    labelling_button_->blockSignals(true);
    labelling_button_->setChecked(false);
    labelling_button_->blockSignals(false);
    return tr("open a session and select a take first");
  }
  if (!on && labelling_ && clicks_unsaved_ &&
      !Confirm(tr("The clicks of this take are not saved. Discard them?"))) {
    labelling_button_->blockSignals(true);
    labelling_button_->setChecked(true);
    labelling_button_->blockSignals(false);
    return tr("the clicks are not saved: still labelling");
  }
  labelling_ = on;
  labelling_button_->blockSignals(true);
  labelling_button_->setChecked(on);
  labelling_button_->blockSignals(false);
  labelling_panel_->setVisible(on);
  for (QWidget* w : validation_widgets_) w->setEnabled(!on);
  LoadClicks();
  selected_ = -1;
  if (!on) labelling_info_->clear();
  GoToFrame(on ? 0 : frame_);
  return {};
}

QString LabelPage::chosen_marker() const { return marker_choice_->currentText(); }

QStringList LabelPage::labelling_markers() const {
  QStringList out;
  for (int i = 0; i < marker_choice_->count(); ++i) out << marker_choice_->itemText(i);
  return out;
}

void LabelPage::ChooseMarker(const QString& name) {
  const int i = marker_choice_->findText(name);
  if (i >= 0) marker_choice_->setCurrentIndex(i);
}

void LabelPage::ShowClicks() {
  std::vector<OverlayPoint> pts;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const session::MarkerLabel& l : clicks_) {
    OverlayPoint p;
    p.name = l.marker;
    p.head_mm = Eigen::Vector3d(nan, nan, nan);
    p.px[static_cast<size_t>(l.view)] = Eigen::Vector2d(l.x, l.y);
    pts.push_back(p);
  }
  view_->SetPoints(std::move(pts));
  view_->SetSelected(selected_click_);
  UpdateLabellingInfo();
}

QString LabelPage::labelling_summary() const { return labelling_info_->text(); }

void LabelPage::UpdateLabellingInfo() {
  if (!labelling_ || !store_ || take_ < 0) return;
  QString text = QString::fromStdString(pipeline::ReferenceSummary(clicks_));
  text += tr("; %1 clicks").arg(clicks_.size());
  if (clicks_unsaved_) text += tr(", not saved");
  if (selected_click_ >= 0 && selected_click_ < static_cast<int>(clicks_.size())) {
    const session::MarkerLabel& l = clicks_[static_cast<size_t>(selected_click_)];
    text += tr("; selected %1 (%2, %3, %4)")
                .arg(QString::fromStdString(l.marker))
                .arg(calib::ViewName(static_cast<calib::View>(l.view)))
                .arg(l.x, 0, 'f', 1)
                .arg(l.y, 0, 'f', 1);
  }
  const std::optional<session::Take> t = store_->GetTake(take_id());
  if (t && (t->status == "tracked" || store_->ResultCount(take_id()) > 0))
    text +=
        tr(". This take has tracked results: saving a labelling sets it to be tracked "
           "again, and the next processing replaces its results");
  labelling_info_->setText(text);
}

QString LabelPage::ClickAt(const Eigen::Vector2d& px) {
  if (!labelling_) return tr("not in the initial labelling");
  const std::optional<calib::View> view = view_->ViewAt(px);
  if (!view) {
    info_->setText(geometry_.regions.empty()
                       ? tr("the session has no view regions (station file rig): no click stored")
                       : tr("(%1, %2) is outside both view regions: no click stored")
                             .arg(px.x(), 0, 'f', 1)
                             .arg(px.y(), 0, 'f', 1));
    return info_->text();
  }
  const QString marker = chosen_marker();
  if (marker.isEmpty()) return tr("no marker chosen");
  const int v = static_cast<int>(*view);
  const std::string name = marker.toStdString();
  auto same = [&](const session::MarkerLabel& l) { return l.marker == name && l.view == v; };
  auto it = std::find_if(clicks_.begin(), clicks_.end(), same);
  if (it != clicks_.end()) {
    it->x = px.x();
    it->y = px.y();
  } else {
    clicks_.push_back({name, v, px.x(), px.y()});
    it = clicks_.end() - 1;
  }
  selected_click_ = static_cast<int>(it - clicks_.begin());
  clicks_unsaved_ = true;
  info_->setText(tr("%1 clicked in the %2 view at (%3, %4)")
                     .arg(marker)
                     .arg(calib::ViewName(*view))
                     .arg(px.x(), 0, 'f', 1)
                     .arg(px.y(), 0, 'f', 1));
  // The next reference not clicked in this view, else in the other one.
  bool chosen = false;
  for (int w : {v, 1 - v}) {
    for (const char* ref : pipeline::kReferenceMarkers)
      if (std::none_of(clicks_.begin(), clicks_.end(), [&](const session::MarkerLabel& l) {
            return l.marker == ref && l.view == w;
          })) {
        ChooseMarker(QString::fromLatin1(ref));
        chosen = true;
        break;
      }
    if (chosen) break;
  }
  ShowClicks();
  return {};
}

QString LabelPage::MoveClick(int index, const Eigen::Vector2d& px) {
  if (!labelling_ || index < 0 || index >= static_cast<int>(clicks_.size()))
    return tr("no such click");
  session::MarkerLabel& l = clicks_[static_cast<size_t>(index)];
  const std::optional<calib::View> view = view_->ViewAt(px);
  if (!view || static_cast<int>(*view) != l.view) {
    info_->setText(tr("a click stays in its view's region (%1): not moved")
                       .arg(calib::ViewName(static_cast<calib::View>(l.view))));
    ShowClicks();
    return info_->text();
  }
  l.x = px.x();
  l.y = px.y();
  selected_click_ = index;
  clicks_unsaved_ = true;
  info_->setText(tr("%1 moved to (%2, %3)")
                     .arg(QString::fromStdString(l.marker))
                     .arg(px.x(), 0, 'f', 1)
                     .arg(px.y(), 0, 'f', 1));
  ShowClicks();
  return {};
}

QString LabelPage::RemoveClick(int index) {
  if (!labelling_ || index < 0 || index >= static_cast<int>(clicks_.size())) {
    info_->setText(tr("select a click to remove first"));
    return info_->text();
  }
  const session::MarkerLabel l = clicks_[static_cast<size_t>(index)];
  clicks_.erase(clicks_.begin() + index);
  selected_click_ = -1;
  clicks_unsaved_ = true;
  ChooseMarker(QString::fromStdString(l.marker));
  info_->setText(tr("%1's click in the %2 view removed")
                     .arg(QString::fromStdString(l.marker))
                     .arg(calib::ViewName(static_cast<calib::View>(l.view))));
  ShowClicks();
  return {};
}

QString LabelPage::SaveLabelling() {
  if (!labelling_ || !store_ || take_ < 0) return tr("not in the initial labelling");
  const session::Take& t = takes_[static_cast<size_t>(take_)];
  const std::string db = db_path_->text().toStdString();
  bool discard = false;
  const session::SessionStore::TakeEdits e = store_->EditsOf(t.id);
  const std::optional<session::Take> now = store_->GetTake(t.id);
  const bool tracked = e.results > 0 || (now && now->status == "tracked");
  if (tracked && (e.corrections > 0 || e.validations > 0)) {
    if (!Confirm(tr("This take has %1 correction(s) and %2 accepted or rejected frame(s), made "
                    "on its tracked results. Saving the labelling sets it to be tracked again: "
                    "the next processing replaces its results, and the corrections and "
                    "validations are deleted. Save?")
                     .arg(e.corrections)
                     .arg(e.validations))) {
      info_->setText(tr("not saved: the corrections and validations are kept"));
      return info_->text();
    }
    discard = true;
  }
  pipeline::RelabelResult r;
  try {
    r = pipeline::SetTakeLabelling(*store_, db, t.id, clicks_, discard);
  } catch (const std::exception& ex) {
    info_->setText(tr("not saved: %1").arg(QString::fromStdString(ex.what())));
    return info_->text();
  }
  takes_ = store_->Takes();
  clicks_unsaved_ = false;
  // The corrections, if any were deleted, have no undo any more.
  if (discard) {
    auto gone = [&](const Edit& d) { return d.take_id == t.id; };
    undo_.erase(std::remove_if(undo_.begin(), undo_.end(), gone), undo_.end());
    redo_.erase(std::remove_if(redo_.begin(), redo_.end(), gone), redo_.end());
  }
  QString text = tr("labelling saved: %1 clicks").arg(clicks_.size());
  if (r.retrack) text += tr("; the take will be tracked again by the next processing");
  if (discard)
    text += tr(" (%1 correction(s) and %2 validation(s) deleted)")
                .arg(r.discarded_corrections)
                .arg(r.discarded_validations);
  info_->setText(text);
  UpdateLabellingInfo();
  return {};
}

void LabelPage::keyPressEvent(QKeyEvent* e) {
  if (labelling_ && (e->key() == Qt::Key_Delete || e->key() == Qt::Key_Backspace)) {
    RemoveClick(selected_click_);
  } else if (e->matches(QKeySequence::Undo)) {
    Undo();
  } else if (e->matches(QKeySequence::Redo)) {
    Redo();
  } else if (e->key() == Qt::Key_A) {
    Accept();
  } else if (e->key() == Qt::Key_R) {
    Reject();
  } else if (e->key() == Qt::Key_Right) {
    Step(1);
  } else if (e->key() == Qt::Key_Left) {
    Step(-1);
  } else {
    QWidget::keyPressEvent(e);
  }
}

}  // namespace artiface::gui
