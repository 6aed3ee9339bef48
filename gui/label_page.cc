#include "gui/label_page.h"

#include <QCheckBox>
#include <QElapsedTimer>
#include <QFileDialog>
#include <QHBoxLayout>
#include <QKeyEvent>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QPainter>
#include <QPushButton>
#include <QSlider>
#include <QVBoxLayout>

#include <algorithm>
#include <exception>
#include <map>

#include "calib/rig_io.h"
#include "capture/recording.h"

namespace artiface::gui {

FrameView::FrameView(QWidget* parent) : QWidget(parent) { setMinimumSize(320, 180); }

void FrameView::SetFrame(QImage image) {
  image_ = std::move(image);
  update();
}

void FrameView::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.fillRect(rect(), QColor(40, 40, 40));
  if (image_.isNull()) {
    p.setPen(Qt::lightGray);
    p.drawText(rect(), Qt::AlignCenter, tr("no frame"));
    return;
  }
  const double s = std::min(width() / static_cast<double>(image_.width()), height() / static_cast<double>(image_.height()));
  const QRectF target((width() - image_.width() * s) / 2, (height() - image_.height() * s) / 2, image_.width() * s,
                      image_.height() * s);
  p.drawImage(target, image_);
  p.setPen(QPen(QColor(255, 200, 0), 1, Qt::DashLine));
  for (const calib::ViewRegion& r : regions_)
    p.drawRect(QRectF(target.x() + r.x * s, target.y() + r.y * s, r.width * s, r.height * s));
}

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
  take_list_->setMaximumWidth(220);
  body->addWidget(take_list_);
  auto* centre = new QVBoxLayout;
  view_ = new FrameView;
  centre->addWidget(view_, 1);
  scrub_ = new QSlider(Qt::Horizontal);
  scrub_->setRange(0, 0);
  centre->addWidget(scrub_);
  info_ = new QLabel(tr("Open a session to browse its takes."));
  centre->addWidget(info_);
  auto* actions = new QHBoxLayout;
  auto* accept = new QPushButton(tr("Accept (A)"));
  reason_ = new QLineEdit;
  reason_->setPlaceholderText(tr("reason for a rejection"));
  auto* reject = new QPushButton(tr("Reject (R)"));
  auto* undo = new QPushButton(tr("Undo"));
  auto* redo = new QPushButton(tr("Redo"));
  auto* rep = new QPushButton(tr("Representative"));
  flagged_box_ = new QCheckBox(tr("flagged frames only"));
  for (QWidget* w : std::initializer_list<QWidget*>{accept, reason_, reject, undo, redo, rep, flagged_box_}) actions->addWidget(w);
  centre->addLayout(actions);
  body->addLayout(centre, 1);
  top->addLayout(body, 1);

  connect(browse, &QPushButton::clicked, this, [this] {
    const QString f = QFileDialog::getOpenFileName(this, tr("Session database"), {}, tr("Session (*.db *.sqlite)"));
    if (!f.isEmpty()) db_path_->setText(f);
  });
  connect(open, &QPushButton::clicked, this, [this] { info_->setText(OpenSession(db_path_->text())); });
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
  std::vector<calib::ViewRegion> regions;
  if (const auto rig = store_->StationFile("rig")) {
    try {
      const calib::RigFile rf = calib::ParseRig(*rig, "session rig");
      regions = {rf.rig.front, rf.rig.profile};
    } catch (const std::exception&) {
      // A damaged rig file only loses the region outlines here.
    }
  }
  view_->SetRegions(regions);
  take_list_->blockSignals(true);
  take_list_->clear();
  std::map<std::int64_t, std::string> codes;
  for (const auto& item : store_->Corpus()) codes[item.id] = item.code;
  for (const auto& t : takes_)
    take_list_->addItem(QString("%1 #%2 (%3 frames)").arg(QString::fromStdString(codes[t.item_id])).arg(t.attempt).arg(t.frame_count));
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
  frame_ = std::clamp(index, 0, frame_count() - 1);
  try {
    const capture::Frame f = reader_->ReadAt(frame_);
    QImage img;
    if (f.image.channels() == 3)
      img = QImage(f.image.data, f.image.cols, f.image.rows, static_cast<int>(f.image.step), QImage::Format_BGR888).copy();
    else if (f.image.channels() == 1)
      img = QImage(f.image.data, f.image.cols, f.image.rows, static_cast<int>(f.image.step), QImage::Format_Grayscale8).copy();
    else
      img = QImage(f.image.data, f.image.cols, f.image.rows, static_cast<int>(f.image.step), QImage::Format_ARGB32).copy();
    view_->SetFrame(std::move(img));
  } catch (const std::exception& e) {
    view_->SetFrame({});
    info_->setText(QString::fromStdString(e.what()));
    return static_cast<double>(timer.nsecsElapsed()) / 1e6;
  }
  scrub_->blockSignals(true);
  scrub_->setValue(frame_);
  scrub_->blockSignals(false);
  UpdateInfo();
  return static_cast<double>(timer.nsecsElapsed()) / 1e6;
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

void LabelPage::Apply(const Decision& d, bool forward) {
  const session::Validation v = forward ? d.after : d.before;
  const std::string& reason = forward ? d.after_reason : d.before_reason;
  store_->SetValidation(d.take_id, d.frame, v, reason);
}

void LabelPage::Accept() {
  if (!store_ || take_ < 0) return;
  Decision d{take_id(), frame_, current_validation(), session::Validation::kAccepted,
             store_->RejectionReason(take_id(), frame_).value_or(""), ""};
  Apply(d, true);
  undo_.push_back(d);
  redo_.clear();
  Step(1);
}

QString LabelPage::Reject(const QString& reason) {
  if (!store_ || take_ < 0) return tr("no frame");
  const QString why = reason.isEmpty() ? reason_->text().trimmed() : reason;
  if (why.isEmpty()) {
    info_->setText(tr("Type a reason for the rejection first."));
    reason_->setFocus();
    return info_->text();
  }
  Decision d{take_id(), frame_, current_validation(), session::Validation::kRejected,
             store_->RejectionReason(take_id(), frame_).value_or(""), why.toStdString()};
  Apply(d, true);
  undo_.push_back(d);
  redo_.clear();
  Step(1);
  return {};
}

bool LabelPage::Undo() {
  if (undo_.empty()) return false;
  const Decision d = undo_.back();
  undo_.pop_back();
  Apply(d, false);
  redo_.push_back(d);
  if (take_ >= 0 && d.take_id == take_id()) GoToFrame(d.frame);
  return true;
}

bool LabelPage::Redo() {
  if (redo_.empty()) return false;
  const Decision d = redo_.back();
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
  if (on && !flagged_.empty() && !std::binary_search(flagged_.begin(), flagged_.end(), frame_)) GoToFrame(flagged_.front());
  UpdateInfo();
}

void LabelPage::ChooseRepresentative() {
  if (!store_ || take_ < 0) return;
  store_->OverrideRepresentative(takes_[static_cast<size_t>(take_)].item_id, take_id(), frame_);
  UpdateInfo();
}

void LabelPage::UpdateInfo() {
  if (!store_ || take_ < 0) return;
  const session::Validation v = current_validation();
  QString text = tr("frame %1 / %2: %3").arg(frame_ + 1).arg(frame_count()).arg(session::ValidationName(v));
  if (v == session::Validation::kRejected)
    text += " (" + QString::fromStdString(store_->RejectionReason(take_id(), frame_).value_or("")) + ")";
  const auto rep = store_->GetRepresentative(takes_[static_cast<size_t>(take_)].item_id);
  if (rep && rep->take_id == take_id() && rep->frame_index == frame_) text += tr(", representative frame");
  if (flagged_only_) text += tr(", %1 flagged frames").arg(flagged_.size());
  const auto r = store_->Result(take_id(), frame_);
  text += r ? tr(", tracked (flags %1)").arg(r->flags) : tr(", not tracked");
  info_->setText(text);
}

QString LabelPage::status() const { return info_->text(); }

void LabelPage::keyPressEvent(QKeyEvent* e) {
  if (e->matches(QKeySequence::Undo)) {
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
