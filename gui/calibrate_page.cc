#include "gui/calibrate_page.h"

#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>

#include <QFileDialog>
#include <QFormLayout>
#include <QGridLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QPlainTextEdit>
#include <QPointer>
#include <QProgressBar>
#include <QPushButton>
#include <QSlider>
#include <QSpinBox>
#include <QVBoxLayout>
#include <QtConcurrent>

#include "calib/calib_io.h"
#include "calib/report.h"
#include "capture/image_sequence_source.h"
#include "capture/video_file_source.h"
#include "gui/image_convert.h"
#include "gui/label_page.h"
#include "session/store.h"
#include "util/error.h"

namespace artiface::gui {

namespace fs = std::filesystem;

namespace {

std::unique_ptr<capture::SeekableFrameSource> OpenSequence(const fs::path& path) {
  std::unique_ptr<capture::SeekableFrameSource> src;
  if (fs::is_directory(path)) {
    src = std::make_unique<capture::ImageSequenceSource>(
        capture::ImageSequenceSource::FromFolder(path, ".png", 1));
  } else if (fs::exists(path)) {
    src = std::make_unique<capture::VideoFileSource>(path);
  } else {
    throw InputError(path.string() + ": no such folder or video file");
  }
  src->Open();
  if (src->FrameCount() == 0) throw InputError(path.string() + ": no frames");
  return src;
}

QLineEdit* PathEdit(const QString& placeholder) {
  auto* e = new QLineEdit;
  e->setPlaceholderText(placeholder);
  return e;
}

}  // namespace

CalibratePage::CalibratePage(QWidget* parent) : QWidget(parent) {
  auto* top = new QHBoxLayout(this);
  auto* side = new QVBoxLayout;
  auto* form = new QFormLayout;
  rig_path_ = PathEdit(tr("rig.json"));
  object_path_ = PathEdit(tr("object.txt"));
  seeds_path_ = PathEdit(tr("seeds.txt (plain dots; optional)"));
  sequence_path_ = PathEdit(tr("image folder or video"));
  out_path_ = PathEdit(tr("calib.json to write"));
  session_path_ = PathEdit(tr("session database (optional)"));
  form->addRow(tr("Rig"), rig_path_);
  form->addRow(tr("Object"), object_path_);
  form->addRow(tr("Seeds"), seeds_path_);
  form->addRow(tr("Sequence"), sequence_path_);
  form->addRow(tr("Output"), out_path_);
  form->addRow(tr("Session"), session_path_);
  side->addLayout(form);
  auto* buttons = new QGridLayout;
  load_ = new QPushButton(tr("Load"));
  run_ = new QPushButton(tr("Detect and calibrate"));
  cancel_ = new QPushButton(tr("Cancel"));
  cancel_->setEnabled(false);
  accept_ = new QPushButton(tr("Accept"));
  accept_->setEnabled(false);
  buttons->addWidget(load_, 0, 0);
  buttons->addWidget(run_, 0, 1);
  buttons->addWidget(cancel_, 1, 0);
  buttons->addWidget(accept_, 1, 1);
  side->addLayout(buttons);
  progress_ = new QProgressBar;
  progress_->setRange(0, 1);
  progress_->setValue(0);
  side->addWidget(progress_);
  status_ = new QLabel(tr("Give the rig, the object and the sequence, then Load."));
  status_->setWordWrap(true);
  side->addWidget(status_);
  auto* seed_row = new QHBoxLayout;
  seed_row->addWidget(new QLabel(tr("Seed point id")));
  seed_id_ = new QSpinBox;
  seed_id_->setRange(0, 1000000);
  seed_row->addWidget(seed_id_);
  seed_row->addStretch(1);
  side->addLayout(seed_row);
  seed_list_ = new QListWidget;
  seed_list_->setToolTip(tr(
      "Seeds clicked on the image (plain-dot objects): click a dot to seed the point id above."));
  side->addWidget(seed_list_, 1);
  summary_ = new QPlainTextEdit;
  summary_->setReadOnly(true);
  summary_->setPlaceholderText(tr("calibration summary"));
  side->addWidget(summary_, 2);
  auto* side_box = new QWidget;
  side_box->setLayout(side);
  side_box->setMaximumWidth(fontMetrics().horizontalAdvance(QLatin1Char('M')) * 30);
  top->addWidget(side_box);

  auto* centre = new QVBoxLayout;
  view_ = new FrameView;
  centre->addWidget(view_, 1);
  scrub_ = new QSlider(Qt::Horizontal);
  scrub_->setRange(0, 0);
  centre->addWidget(scrub_);
  frame_info_ = new QLabel;
  frame_info_->setWordWrap(true);
  centre->addWidget(frame_info_);
  top->addLayout(centre, 1);

  connect(load_, &QPushButton::clicked, this, [this] {
    const QString err = Load();
    status_->setText(err.isEmpty() ? tr("Loaded %1 frames.").arg(frame_count()) : err);
  });
  connect(run_, &QPushButton::clicked, this, &CalibratePage::Run);
  connect(cancel_, &QPushButton::clicked, this, &CalibratePage::Cancel);
  connect(accept_, &QPushButton::clicked, this, [this] {
    const QString err = AcceptCalibration();
    if (!err.isEmpty()) status_->setText(err);
  });
  connect(scrub_, &QSlider::valueChanged, this, &CalibratePage::ShowFrame);
  connect(&watcher_, &QFutureWatcher<Output>::finished, this, &CalibratePage::OnFinished);
  connect(view_, &FrameView::ImageClicked, this, [this](double x, double y) {
    const QString err = AddSeed(seed_id_->value(), {x, y});
    status_->setText(err.isEmpty() ? tr("seed added") : err);
    if (err.isEmpty()) seed_id_->setValue(seed_id_->value() + 1);
  });
}

CalibratePage::~CalibratePage() {
  if (cancel_token_) cancel_token_->Cancel();
  watcher_.waitForFinished();
}

void CalibratePage::SetRig(const QString& p) { rig_path_->setText(p); }
void CalibratePage::SetObject(const QString& p) { object_path_->setText(p); }
void CalibratePage::SetSeeds(const QString& p) { seeds_path_->setText(p); }
void CalibratePage::SetSequence(const QString& p) { sequence_path_->setText(p); }
void CalibratePage::SetOutput(const QString& p) { out_path_->setText(p); }
void CalibratePage::SetSession(const QString& p) { session_path_->setText(p); }
bool CalibratePage::running() const { return watcher_.isRunning(); }
int CalibratePage::frame_count() const {
  return frames_ ? static_cast<int>(frames_->FrameCount()) : 0;
}
QString CalibratePage::status() const { return status_->text(); }

QString CalibratePage::Load() {
  try {
    rig_ = calib::LoadRig(rig_path_->text().toStdString());
    object_ = calib::LoadCalibObject(object_path_->text().toStdString());
    frames_ = OpenSequence(sequence_path_->text().toStdString());
  } catch (const std::exception& e) {
    return QString::fromStdString(e.what());
  }
  if (frames_->width() != rig_->rig.camera.width_px ||
      frames_->height() != rig_->rig.camera.height_px)
    return tr("%1: frames are %2x%3, the rig's sensor is %4x%5")
        .arg(sequence_path_->text())
        .arg(frames_->width())
        .arg(frames_->height())
        .arg(rig_->rig.camera.width_px)
        .arg(rig_->rig.camera.height_px);
  view_->SetRegions({rig_->rig.front, rig_->rig.profile});
  result_.reset();
  accept_->setEnabled(false);
  scrub_->blockSignals(true);
  scrub_->setRange(0, frame_count() - 1);
  scrub_->setValue(0);
  scrub_->blockSignals(false);
  ShowFrame(0);
  return {};
}

QString CalibratePage::AddSeed(int point_id, const Eigen::Vector2d& px) {
  if (!object_ || !rig_) return tr("load the object and the rig first");
  if (object_->detection != calib::DetectionKind::kDots)
    return tr("this object is coded: it needs no seeds");
  if (!object_->points_mm.count(point_id)) return tr("the object has no point %1").arg(point_id);
  const auto view = view_->ViewAt(px);
  if (!view) return tr("(%1, %2) is in neither view").arg(px.x(), 0, 'f', 1).arg(px.y(), 0, 'f', 1);
  clicked_.push_back({frame_, *view, point_id, px});
  seed_list_->addItem(QString("frame %1 %2 point %3 (%4, %5)")
                          .arg(frame_)
                          .arg(calib::ViewName(*view))
                          .arg(point_id)
                          .arg(px.x(), 0, 'f', 1)
                          .arg(px.y(), 0, 'f', 1));
  ShowFrame(frame_);
  return {};
}

void CalibratePage::Run() {
  if (running()) return;
  const QString err = Load();
  if (!err.isEmpty()) {
    status_->setText(err);
    Q_EMIT Finished(false, err);
    return;
  }
  std::vector<calib::Seed> seeds = clicked_;
  if (!seeds_path_->text().isEmpty()) {
    try {
      const auto file_seeds = calib::LoadSeeds(seeds_path_->text().toStdString(), *object_);
      seeds.insert(seeds.end(), file_seeds.begin(), file_seeds.end());
    } catch (const std::exception& e) {
      status_->setText(QString::fromStdString(e.what()));
      Q_EMIT Finished(false, status_->text());
      return;
    }
  }
  if (object_->detection == calib::DetectionKind::kDots && seeds.empty()) {
    status_->setText(
        tr("a plain-dot object needs seeds: load a seeds file or click at least 6 dots per view"));
    Q_EMIT Finished(false, status_->text());
    return;
  }
  cancel_token_ = std::make_shared<pipeline::CancelToken>();
  const auto token = cancel_token_;
  const calib::RigFile rig = *rig_;
  const calib::CalibObject object = *object_;
  const std::string sequence = sequence_path_->text().toStdString();
  QPointer<CalibratePage> self(this);
  pipeline::JobContext ctx(
      [self](const pipeline::Progress& p) {
        QMetaObject::invokeMethod(
            self,
            [self, p] {
              if (self) self->OnProgress(p);
            },
            Qt::QueuedConnection);
      },
      token.get());
  run_->setEnabled(false);
  load_->setEnabled(false);
  cancel_->setEnabled(true);
  accept_->setEnabled(false);
  status_->setText(tr("detecting..."));
  watcher_.setFuture(QtConcurrent::run([rig, object, seeds, sequence, ctx, token]() {
    Output out;
    try {
      auto src = OpenSequence(sequence);  // a source of its own: the GUI keeps browsing
      calib::SequenceDetector detector(rig.rig, object, seeds);
      const int n = static_cast<int>(src->FrameCount());
      for (int i = 0; i < n; ++i) {
        ctx.CheckCancelled();
        detector.Add(src->ReadAt(i).image, i);
        ++out.frames_read;
        ctx.Report("detect", i + 1, n, "frame " + std::to_string(i));
      }
      calib::CalibrationResult r = calib::CalibrateSequence(
          detector, object, rig.rig.camera, {}, &out.frames, [&](const std::string& what) {
            ctx.CheckCancelled();
            ctx.Report("calibrate", 0, 1, what == "calibrate" ? "fitting both models" : what);
          });
      out.rejected = detector.rejected();
      for (int v = 0; v < 2; ++v)
        out.never_found[static_cast<size_t>(v)] =
            detector.MarkersNeverFound(static_cast<calib::View>(v));
      out.result = std::move(r);
      ctx.Report("calibrate", 1, 1, "done");
    } catch (const pipeline::Cancelled&) {
      out.cancelled = true;
    } catch (const std::exception& e) {
      out.error = e.what();
    }
    return out;
  }));
}

void CalibratePage::Cancel() {
  if (cancel_token_) cancel_token_->Cancel();
}

void CalibratePage::OnProgress(const pipeline::Progress& p) {
  progress_->setRange(0, std::max(1, p.total));
  progress_->setValue(p.done);
  progress_->setFormat(QString::fromStdString(p.stage) + " %v/%m");
  status_->setText(QString::fromStdString(p.stage + ": " + p.message));
}

void CalibratePage::OnFinished() {
  out_ = watcher_.result();
  run_->setEnabled(true);
  load_->setEnabled(true);
  cancel_->setEnabled(false);
  if (out_.cancelled) {
    status_->setText(tr("cancelled after %1 frames; nothing written").arg(out_.frames_read));
    Q_EMIT Finished(false, status_->text());
    return;
  }
  if (!out_.error.empty()) {
    status_->setText(QString::fromStdString(out_.error));
    Q_EMIT Finished(false, status_->text());
    return;
  }
  result_ = out_.result;
  accept_->setEnabled(true);
  QString text = QString::fromStdString(calib::SummaryText(*result_));
  for (int v = 0; v < 2; ++v)
    if (!out_.never_found[static_cast<size_t>(v)].empty()) {
      text +=
          tr("\n%1 view: markers never found:").arg(calib::ViewName(static_cast<calib::View>(v)));
      for (int id : out_.never_found[static_cast<size_t>(v)]) text += QString(" %1").arg(id);
    }
  text += tr("\n%1 points rejected by the detector").arg(out_.rejected.size());
  summary_->setPlainText(text);
  status_->setText(
      tr("calibrated from %1 frames: %2 model, RMS front %3 px, profile %4 px. Accept to keep it.")
          .arg(out_.frames_read)
          .arg(QString::fromStdString(result_->used))
          .arg(result_->Used().rms_px[0], 0, 'f', 4)
          .arg(result_->Used().rms_px[1], 0, 'f', 4));
  ShowFrame(frame_);
  Q_EMIT Finished(true, status_->text());
}

void CalibratePage::ShowFrame(int index) {
  if (!frames_) return;
  frame_ = std::clamp(index, 0, frame_count() - 1);
  try {
    view_->SetFrame(ToQImage(frames_->ReadAt(frame_).image));
  } catch (const std::exception& e) {
    view_->SetFrame({});
    frame_info_->setText(QString::fromStdString(e.what()));
    return;
  }
  std::vector<FrameView::Mark> marks;
  std::vector<FrameView::Arrow> arrows;
  found_ = {0, 0};
  rejected_count_ = {0, 0};
  for (const calib::Seed& s : clicked_)
    if (s.frame_index == frame_)
      marks.push_back({QPointF(s.pixel_px.x(), s.pixel_px.y()), QColor(255, 200, 0),
                       QString::number(s.point_id), true});
  for (const calib::FrameObservations& f : out_.frames) {
    if (f.frame_index != frame_) continue;
    for (int v = 0; v < 2; ++v)
      for (const calib::PointObservation& o : f.views[static_cast<size_t>(v)]) {
        marks.push_back({QPointF(o.pixel_px.x(), o.pixel_px.y()), QColor(60, 230, 90), {}, false});
        ++found_[static_cast<size_t>(v)];
      }
  }
  // Rejected points are drawn where the fitted model says they are (if this frame was used).
  const calib::ModelFit* fit = result_ ? &result_->Used() : nullptr;
  std::optional<calib::Rigid3> pose;
  if (fit)
    for (size_t i = 0; i < fit->frame_indices.size(); ++i)
      if (fit->frame_indices[i] == frame_) pose = fit->cam_from_object[i];
  QStringList why;
  for (const calib::RejectedPoint& r : out_.rejected) {
    if (r.frame_index != frame_) continue;
    ++rejected_count_[static_cast<size_t>(r.view)];
    if (why.size() < 6)
      why << QString("%1 %2: %3")
                 .arg(calib::ViewName(r.view))
                 .arg(r.point_id)
                 .arg(QString::fromStdString(r.reason));
    if (!pose || !object_) continue;
    const auto pt = object_->points_mm.find(r.point_id);
    if (pt == object_->points_mm.end()) continue;
    if (const auto px = fit->cameras[static_cast<size_t>(r.view)].Project(*pose * pt->second))
      marks.push_back(
          {QPointF(px->x(), px->y()), QColor(255, 60, 60), QString::number(r.point_id), true});
  }
  arrows_ = 0;
  if (fit) {
    // Residuals magnified so that the view's RMS is drawn about 20 image pixels long.
    for (const calib::ObservationResidual& res : fit->residuals) {
      if (res.frame_index != frame_) continue;
      const double rms = std::max(1e-6, fit->rms_px[static_cast<size_t>(res.view)]);
      const double gain = 20.0 / rms;
      Eigen::Vector2d d = gain * res.residual_px;
      if (d.norm() > 60) d *= 60 / d.norm();  // outliers: the direction, not the length
      const Eigen::Vector2d to = res.pixel_px + d;
      arrows.push_back({QPointF(res.pixel_px.x(), res.pixel_px.y()), QPointF(to.x(), to.y()),
                        res.outlier ? QColor(255, 60, 60) : QColor(80, 170, 255)});
      ++arrows_;
    }
  }
  view_->SetMarks(std::move(marks));
  view_->SetArrows(std::move(arrows));
  QString text = tr("frame %1 / %2").arg(frame_ + 1).arg(frame_count());
  for (int v = 0; v < 2; ++v)
    text += tr("; %1: %2 found, %3 rejected")
                .arg(calib::ViewName(static_cast<calib::View>(v)))
                .arg(found_[static_cast<size_t>(v)])
                .arg(rejected_count_[static_cast<size_t>(v)]);
  if (fit)
    text += pose ? tr("; residual arrows x%1 (RMS = 20 px)")
                       .arg(20.0 / std::max(1e-6, fit->rms_px[0]), 0, 'f', 0)
                 : tr("; frame not used by the fit");
  if (!why.isEmpty()) text += "\n" + why.join("; ");
  frame_info_->setText(text);
}

QString CalibratePage::AcceptCalibration() {
  if (!result_ || !rig_) return tr("nothing to accept: calibrate first");
  const QString out = out_path_->text().trimmed();
  const QString db = session_path_->text().trimmed();
  if (out.isEmpty() && db.isEmpty())
    return tr("give a calibration file to write or a session database");
  try {
    if (!out.isEmpty()) {
      const fs::path p = out.toStdString();
      cv::Mat background;
      if (frames_) background = frames_->ReadAt(0).image;
      calib::WriteCalibrationReport(p.parent_path() / (p.stem().string() + "_report"), *result_, {},
                                    out_.rejected, rig_->rig, background);
      calib::SaveCalibration(p, *result_);  // last: only a complete calibration is written
    }
    if (!db.isEmpty()) {
      session::SessionStore store(db.toStdString());
      store.PutStationFile("rig", calib::RigToJson(*rig_));
      store.PutStationFile("calibration_object", calib::CalibObjectToText(*object_));
      store.AddCalibration(calib::CalibrationToJson(*result_), calib::SummaryText(*result_));
    }
  } catch (const std::exception& e) {
    return QString::fromStdString(e.what());
  }
  status_->setText(tr("accepted: %1%2")
                       .arg(out.isEmpty() ? QString() : out,
                            db.isEmpty() ? QString() : tr(" and session %1").arg(db)));
  return {};
}

}  // namespace artiface::gui
