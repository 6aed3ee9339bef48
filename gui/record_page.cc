#include "gui/record_page.h"

#include <chrono>
#include <exception>
#include <filesystem>

#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QElapsedTimer>
#include <QFileDialog>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QPointer>
#include <QPushButton>
#include <QSpinBox>
#include <QStandardItemModel>
#include <QTimer>
#include <QVBoxLayout>

#include "calib/rig_io.h"
#include "capture/async_recorder.h"
#include "capture/recording.h"
#include "gui/image_convert.h"
#include "gui/label_page.h"
#include "gui/sources.h"
#include "pipeline/station.h"
#include "synth/scene.h"
#include "tracking/geometry.h"
#include "tracking/layout.h"
#include "tracking/lips.h"
#include "tracking/tracker.h"
#include "util/file_hash.h"

namespace artiface::gui {

namespace fs = std::filesystem;

namespace {
std::int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
}  // namespace

RecordPage::RecordPage(QWidget* parent) : QWidget(parent) {
  auto* top = new QHBoxLayout(this);
  auto* side = new QVBoxLayout;
  auto* form = new QFormLayout;
  db_edit_ = new QLineEdit;
  db_edit_->setPlaceholderText(tr("session database"));
  auto* open_db = new QPushButton(tr("Open session"));
  form->addRow(tr("Session"), db_edit_);
  form->addRow(QString(), open_db);
  // The incisor predictor of sessions recorded without the splint (station file).
  predictor_edit_ = new QLineEdit;
  predictor_edit_->setPlaceholderText(tr("predictor.json (no splint)"));
  predictor_edit_->setToolTip(
      tr("Group predictor skin -> incisor (artiface model predict-group --from skin --to "
         "incisor), fitted on a session recorded with the splint: processing predicts the "
         "incisor, JawHei and JawAdv where the splint is not seen"));
  auto* set_predictor = new QPushButton(tr("Set incisor predictor"));
  form->addRow(tr("Predictor"), predictor_edit_);
  form->addRow(QString(), set_predictor);
  source_box_ = new QComboBox;
  auto* model = new QStandardItemModel(source_box_);
  for (const SourceEntry& e : ListSources()) {
    auto* it = new QStandardItem(QString::fromStdString(e.label));
    it->setData(QString::fromStdString(e.spec), Qt::UserRole);
    if (!e.available) {
      it->setEnabled(false);
      it->setToolTip(QString::fromStdString(e.why_not));
    }
    model->appendRow(it);
  }
  source_box_->setModel(model);
  form->addRow(tr("Source"), source_box_);
  file_edit_ = new QLineEdit;
  file_edit_->setPlaceholderText(tr("file or image folder (for File)"));
  form->addRow(tr("File"), file_edit_);
  fps_box_ = new QDoubleSpinBox;
  fps_box_->setRange(1, 240);
  fps_box_->setValue(60);
  fps_box_->setSuffix(tr(" frames/s"));
  form->addRow(tr("Frame rate"), fps_box_);
  drop_box_ = new QSpinBox;
  drop_box_->setRange(0, 1000);
  drop_box_->setToolTip(tr("synthetic camera: drop one frame after every N (0: never)"));
  form->addRow(tr("Drop every"), drop_box_);
  // A camera's format and controls, applied when it is opened (empty / "camera's": keep the
  // camera's own setting). The frame rate above applies to cameras too.
  pixel_format_edit_ = new QLineEdit;
  pixel_format_edit_->setPlaceholderText(tr("camera's (e.g. Mono8, YUYV)"));
  form->addRow(tr("Pixel format"), pixel_format_edit_);
  width_box_ = new QSpinBox;
  height_box_ = new QSpinBox;
  for (QSpinBox* b : {width_box_, height_box_}) {
    b->setRange(0, 16384);
    b->setSpecialValueText(tr("camera's"));
  }
  form->addRow(tr("Width"), width_box_);
  form->addRow(tr("Height"), height_box_);
  exposure_box_ = new QDoubleSpinBox;
  exposure_box_->setRange(0, 1e6);
  exposure_box_->setDecimals(0);
  exposure_box_->setSuffix(tr(" us"));
  exposure_box_->setSpecialValueText(tr("camera's"));
  form->addRow(tr("Exposure"), exposure_box_);
  gain_box_ = new QDoubleSpinBox;
  gain_box_->setRange(-1, 100);
  gain_box_->setValue(-1);
  gain_box_->setSpecialValueText(tr("camera's"));
  form->addRow(tr("Gain"), gain_box_);
  preview_button_ = new QPushButton(tr("Start preview"));
  form->addRow(QString(), preview_button_);
  side->addLayout(form);
  format_ = new QLabel(tr("no source"));
  format_->setWordWrap(true);
  side->addWidget(format_);
  overlay_box_ = new QCheckBox(tr("live bead overlay"));
  overlay_box_->setChecked(true);
  overlay_box_->setEnabled(false);
  side->addWidget(overlay_box_);
  counters_ = new QLabel;
  counters_->setWordWrap(true);
  side->addWidget(counters_);
  status_ = new QLabel(tr("Open a session, pick a source, start the preview."));
  status_->setWordWrap(true);
  side->addWidget(status_);
  side->addStretch(1);
  auto* side_box = new QWidget;
  side_box->setLayout(side);
  side_box->setMaximumWidth(fontMetrics().horizontalAdvance(QLatin1Char('M')) * 26);
  top->addWidget(side_box);

  auto* centre = new QVBoxLayout;
  item_label_ = new QLabel(QStringLiteral("-"));
  QFont big = item_label_->font();
  big.setPointSizeF(big.pointSizeF() * 3.5);
  big.setBold(true);
  item_label_->setFont(big);
  item_label_->setAlignment(Qt::AlignCenter);
  centre->addWidget(item_label_);
  item_detail_ = new QLabel;
  item_detail_->setAlignment(Qt::AlignCenter);
  centre->addWidget(item_detail_);
  view_ = new FrameView;
  centre->addWidget(view_, 1);
  auto* buttons = new QHBoxLayout;
  auto* prev = new QPushButton(tr("Previous"));
  record_button_ = new QPushButton(tr("Record"));
  auto* retake = new QPushButton(tr("Retake"));
  auto* next = new QPushButton(tr("Next"));
  for (QPushButton* b : {prev, record_button_, retake, next}) buttons->addWidget(b);
  centre->addLayout(buttons);
  top->addLayout(centre, 1);

  counter_timer_ = new QTimer(this);
  counter_timer_->setInterval(250);
  connect(counter_timer_, &QTimer::timeout, this, &RecordPage::UpdateCounters);
  connect(open_db, &QPushButton::clicked, this, [this] {
    const QString err = OpenSession(db_edit_->text());
    status_->setText(err.isEmpty() ? tr("session open") : err);
  });
  connect(set_predictor, &QPushButton::clicked, this, [this] {
    const QString err = SetIncisorPredictor(predictor_edit_->text());
    status_->setText(err.isEmpty() ? tr("incisor predictor stored in the session") : err);
  });
  connect(preview_button_, &QPushButton::clicked, this, [this] {
    if (previewing()) {
      StopSource();
      return;
    }
    QString spec = source_box_->currentData(Qt::UserRole).toString();
    if (spec == "file:") spec += file_edit_->text();
    const QString err = StartSource(spec);
    if (!err.isEmpty()) status_->setText(err);
  });
  connect(record_button_, &QPushButton::clicked, this, [this] {
    const QString err = recording() ? StopRecording() : StartRecording();
    if (!err.isEmpty()) status_->setText(err);
  });
  connect(retake, &QPushButton::clicked, this, [this] {
    const QString err = Retake();
    if (!err.isEmpty()) status_->setText(err);
  });
  connect(overlay_box_, &QCheckBox::toggled, this, [this](bool on) { overlay_on_ = on; });
  connect(next, &QPushButton::clicked, this, &RecordPage::NextItem);
  connect(prev, &QPushButton::clicked, this, &RecordPage::PreviousItem);
  UpdateItem();
  UpdateCounters();
}

RecordPage::~RecordPage() {
  if (recording()) StopRecording();
  StopSource();
}

QString RecordPage::SetIncisorPredictor(const QString& path) {
  if (!store_) return tr("open a session first");
  if (path.isEmpty()) return tr("give the incisor predictor file");
  try {
    pipeline::StationFileUpdate u;
    u.incisor_predictor = path.toStdString();
    pipeline::SetStationFiles(*store_, db_path_, u);
  } catch (const std::exception& e) {
    return QString::fromStdString(e.what());
  }
  predictor_edit_->setText(path);
  predictor_edit_->setPlaceholderText(tr("the session has a predictor"));
  return {};
}

QString RecordPage::OpenSession(const QString& path) {
  if (recording()) return tr("stop recording first");
  try {
    auto s = std::make_unique<session::SessionStore>(path.toStdString());
    s->EnsureReferenceCorpus();
    store_ = std::move(s);
  } catch (const std::exception& e) {
    return QString::fromStdString(e.what());
  }
  db_path_ = path.toStdString();
  db_edit_->setText(path);
  items_ = store_->Corpus();
  predictor_edit_->clear();
  predictor_edit_->setPlaceholderText(store_->StationFile("incisor_predictor")
                                          ? tr("the session has a predictor")
                                          : tr("predictor.json (no splint)"));
  item_ = 0;
  if (const auto rig = store_->StationFile("rig")) {
    try {
      const calib::RigFile rf = calib::ParseRig(*rig, "session rig");
      view_->SetRegions({rf.rig.front, rf.rig.profile});
    } catch (const std::exception& e) {
      status_->setText(QString::fromStdString(e.what()));
    }
  }
  SetUpTracker();
  UpdateItem();
  return {};
}

void RecordPage::SetUpTracker() {
  std::unique_ptr<tracking::Tracker> tracker;
  marker_names_.clear();
  const SessionGeometry g = LoadSessionGeometry(*store_);
  const auto layout_text = store_->StationFile("bead_layout");
  if (!g.cameras || g.regions.size() != 2) {
    overlay_state_ = "no live overlay: " +
                     (g.problem.empty() ? std::string("the session has no rig") : g.problem);
  } else if (!layout_text) {
    overlay_state_ = "no live overlay: the session has no bead layout";
  } else {
    try {
      const tracking::TrackingLayout layout =
          tracking::TrackingLayoutFromJson(*layout_text, "session bead_layout");
      for (const auto& m : layout.markers) marker_names_.push_back(m.name);
      std::array<cv::Rect, 2> regions;
      for (size_t v = 0; v < 2; ++v)
        regions[v] =
            cv::Rect(g.regions[v].x, g.regions[v].y, g.regions[v].width, g.regions[v].height);
      // The start: the session's most recent initial labelling (the clicks on a take's first
      // frame, from the Label page), whose references give the head pose; the speaker sits
      // where they sat then, near enough for the tracker to find the beads again. Without
      // one, the layout projected at the synthetic scene's rest pose (right for the synthetic
      // camera only).
      std::vector<tracking::MarkerImages> clicks;
      std::string start_from;
      const auto takes = store_->Takes();
      for (auto t = takes.rbegin(); t != takes.rend() && clicks.empty(); ++t) {
        const std::vector<session::MarkerLabel> labels = store_->TakeLabels(t->id);
        if (labels.empty()) continue;
        std::vector<tracking::MarkerImages> c(layout.markers.size());
        for (const session::MarkerLabel& l : labels) {
          const int i = layout.IndexOf(l.marker);
          if (i >= 0 && (l.view == 0 || l.view == 1))
            c[static_cast<size_t>(i)].image_px[static_cast<size_t>(l.view)] =
                Eigen::Vector2d(l.x, l.y);
        }
        if (!tracking::ComputeFrameGeometry(*g.cameras, layout, c).head_valid) continue;
        clicks = std::move(c);
        start_from = "the labelling of take " + std::to_string(t->id);
      }
      calib::Rigid3 start = synth::DefaultWorldFromHead();
      if (!clicks.empty())
        start = tracking::ComputeFrameGeometry(*g.cameras, layout, clicks).world_from_head;
      tracker = std::make_unique<tracking::Tracker>(*g.cameras, regions, layout, start);
      if (!clicks.empty()) {
        tracker->SetInitialImages(clicks);
      } else {
        start_from = "the synthetic scene's rest pose (no labelled take in the session)";
      }
      std::lock_guard<std::mutex> lock(tracker_mutex_);
      overlay_cameras_ = *g.cameras;
      overlay_regions_ = regions;
      overlay_state_ =
          "live overlay: cameras from the " + g.cameras_from + ", started from " + start_from;
    } catch (const std::exception& e) {
      overlay_state_ = std::string("no live overlay: ") + e.what();
    }
  }
  std::lock_guard<std::mutex> lock(tracker_mutex_);
  tracker_ = std::move(tracker);
  has_tracker_ = tracker_ != nullptr;
  last_lips_.reset();
  overlay_box_->setEnabled(tracker_ != nullptr);
  overlay_box_->setToolTip(QString::fromStdString(overlay_state_));
  overlay_box_->setText(tr(tracker_ ? "live bead and lip overlay"
                                    : "live bead and lip overlay (needs calibration and layout)"));
}

void RecordPage::SetCameraControls(const capture::CameraControls& c) {
  pixel_format_edit_->setText(QString::fromStdString(c.pixel_format.value_or("")));
  width_box_->setValue(c.width.value_or(0));
  height_box_->setValue(c.height.value_or(0));
  exposure_box_->setValue(c.exposure_us.value_or(0));
  gain_box_->setValue(c.gain.value_or(-1));
  if (c.fps) fps_box_->setValue(*c.fps);
}

capture::CameraControls RecordPage::camera_controls() const {
  capture::CameraControls c;
  const std::string pf = pixel_format_edit_->text().trimmed().toStdString();
  if (!pf.empty()) c.pixel_format = pf;
  if (width_box_->value() > 0) c.width = width_box_->value();
  if (height_box_->value() > 0) c.height = height_box_->value();
  if (exposure_box_->value() > 0) c.exposure_us = exposure_box_->value();
  if (gain_box_->value() >= 0) c.gain = gain_box_->value();
  c.fps = fps_box_->value();
  return c;
}

QString RecordPage::session_path() const { return QString::fromStdString(db_path_); }

QString RecordPage::StartSource(const QString& spec) {
  StopSource();
  SourceOptions o;
  o.fps = fps_box_->value();
  o.drop_every = drop_box_->value();
  o.controls = camera_controls();
  try {
    source_ = OpenSource(spec.toStdString(), o);
    source_->Start();
  } catch (const std::exception& e) {
    source_.reset();
    return QString::fromStdString(e.what());
  }
  format_->setText(tr("%1\n%2 x %3, %4, %5 frames/s nominal")
                       .arg(QString::fromStdString(source_->Describe()))
                       .arg(source_->width())
                       .arg(source_->height())
                       .arg(capture::PixelFormatName(source_->format()))
                       .arg(source_->nominal_fps()));
  if (!store_ || !store_->StationFile("rig")) {
    // No rig in the session: the station's layout, front left half, profile right half.
    const int w = source_->width(), h = source_->height();
    view_->SetRegions({{0, 0, w / 2, h}, {w / 2, 0, w - w / 2, h}});
  }
  captured_ = 0;
  camera_drops_ = 0;
  previewed_ = 0;
  fps_ = 0;
  fps_count_ = 0;
  fps_since_ns_ = NowNs();
  stop_ = false;
  running_ = true;
  {
    std::lock_guard<std::mutex> lock(overlay_mutex_);
    overlay_stop_ = false;
    overlay_pending_ = false;
  }
  overlay_frames_ = 0;
  overlay_lip_frames_ = 0;
  overlay_thread_ = std::thread([this] { OverlayLoop(); });
  thread_ = std::thread([this] { CaptureLoop(); });
  preview_button_->setText(tr("Stop preview"));
  counter_timer_->start();
  return {};
}

void RecordPage::StopSource() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  {
    std::lock_guard<std::mutex> lock(overlay_mutex_);
    overlay_stop_ = true;
  }
  overlay_cv_.notify_all();
  if (overlay_thread_.joinable()) overlay_thread_.join();
  running_ = false;
  if (source_) {
    try {
      source_->Stop();
    } catch (const std::exception&) {
      // The source is being closed anyway.
    }
  }
  source_.reset();
  preview_button_->setText(tr("Start preview"));
  counter_timer_->stop();
  UpdateCounters();
}

void RecordPage::CaptureLoop() {
  std::int64_t last_seq = -1;
  QPointer<RecordPage> self(this);
  while (!stop_) {
    capture::Frame f;
    try {
      if (!source_->Read(f)) break;  // the end of a file
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = e.what();
      break;
    }
    if (last_seq >= 0 && f.sequence > last_seq + 1) camera_drops_ += f.sequence - last_seq - 1;
    last_seq = f.sequence;
    ++captured_;
    // The overlay takes the newest frame when it is free (a copy: the frame goes on to the
    // recorder); the capture thread never waits for it.
    if (overlay_on_ && has_tracker_ && f.image.type() == CV_8UC3) {
      std::lock_guard<std::mutex> lock(overlay_mutex_);
      if (!overlay_pending_) {
        f.image.copyTo(overlay_image_);
        overlay_seq_ = f.sequence;
        overlay_pending_ = true;
        overlay_cv_.notify_one();
      }
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (recorder_) {
        try {
          recorder_->Write(f);
        } catch (const std::exception& e) {
          error_ = e.what();
        }
      }
      latest_ = std::move(f);
    }
    // One preview at a time: while the GUI draws, newer frames replace the waiting one.
    if (!preview_pending_.exchange(true))
      QMetaObject::invokeMethod(
          this,
          [self] {
            if (self) self->ShowLatest();
          },
          Qt::QueuedConnection);
  }
  running_ = false;
}

void RecordPage::OverlayLoop() {
  cv::Mat image;
  for (;;) {
    std::int64_t seq = 0;
    {
      std::unique_lock<std::mutex> lock(overlay_mutex_);
      overlay_cv_.wait(lock, [this] { return overlay_stop_ || overlay_pending_; });
      if (overlay_stop_) return;
      cv::swap(image, overlay_image_);
      seq = overlay_seq_;
    }
    std::vector<OverlayPoint> points;
    bool tracked = false, lips = false;
    {
      std::lock_guard<std::mutex> lock(tracker_mutex_);
      if (tracker_) {
        try {
          const tracking::TrackedFrame t = tracker_->Track(seq, image);
          for (size_t k = 0; k < t.beads.size(); ++k) {
            OverlayPoint p;
            p.name = k < marker_names_.size() ? marker_names_[k] : std::to_string(k);
            for (size_t v = 0; v < 2; ++v)
              if (t.beads[k][v].found()) p.px[v] = t.beads[k][v].centre_px;
            points.push_back(std::move(p));
          }
          tracked = true;
          // The lips need this frame's head pose.
          if (t.geometry.head_valid) {
            tracking::LipResult l = tracking::MeasureLips(image, overlay_cameras_, overlay_regions_,
                                                          t.geometry.world_from_head,
                                                          tracking::LipOptions{}, last_lips_.get());
            if (l.status == tracking::LipStatus::kOk) {
              for (size_t k = 0; k < l.points_head.size(); ++k) {
                OverlayPoint p;
                p.name = "lip" + std::string(k < 9 ? "0" : "") + std::to_string(k + 1);
                p.lip = true;
                p.head_mm = l.points_head[k];
                const Eigen::Vector3d w = t.geometry.world_from_head * l.points_head[k];
                for (size_t v = 0; v < 2; ++v) {
                  const auto px = overlay_cameras_[v].Project(w);
                  if (px && overlay_regions_[v].contains(
                                cv::Point(static_cast<int>(px->x()), static_cast<int>(px->y()))))
                    p.px[v] = *px;
                }
                points.push_back(std::move(p));
              }
              lips = true;
              last_lips_ = std::make_unique<tracking::LipResult>(std::move(l));
            } else {
              last_lips_.reset();
            }
          }
        } catch (const std::exception&) {
          // A frame the tracker refuses (size, type) shows without points.
        }
      }
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (tracked) live_points_ = std::move(points);
    }
    if (tracked) ++overlay_frames_;
    if (lips) ++overlay_lip_frames_;
    {
      std::lock_guard<std::mutex> lock(overlay_mutex_);
      overlay_pending_ = false;
    }
  }
}

std::vector<OverlayPoint> RecordPage::live_points() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return live_points_;
}

void RecordPage::ShowLatest() {
  QImage img;
  std::vector<OverlayPoint> points;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    img = ToQImage(latest_.image);
    points = live_points_;
  }
  preview_pending_ = false;
  view_->SetFrame(std::move(img));
  view_->SetPoints(std::move(points));
  ++previewed_;
  ++fps_count_;
  const std::int64_t now = NowNs();
  if (now - fps_since_ns_ > 500000000) {
    fps_ = static_cast<double>(fps_count_) * 1e9 / static_cast<double>(now - fps_since_ns_);
    fps_count_ = 0;
    fps_since_ns_ = now;
  }
}

bool RecordPage::recording() const { return recorder_ != nullptr; }

std::int64_t RecordPage::frames_recorded() const {
  return recorder_ ? recorder_->frames_written() : 0;
}

QString RecordPage::item_code() const {
  return item_ >= 0 && item_ < static_cast<int>(items_.size())
             ? QString::fromStdString(items_[static_cast<size_t>(item_)].code)
             : QString();
}

QString RecordPage::StartRecording() {
  if (recording()) return tr("already recording");
  if (!store_) return tr("open a session first");
  if (!source_ || !previewing()) return tr("start a source first");
  if (items_.empty()) return tr("the session has no corpus items");
  const session::CorpusItem& item = items_[static_cast<size_t>(item_)];
  int attempt = 1;
  for (const session::Take& t : store_->Takes())
    if (t.item_id == item.id) attempt = std::max(attempt, t.attempt + 1);
  const fs::path dir = fs::path(db_path_).parent_path() / "takes";
  std::error_code ec;
  fs::create_directories(dir, ec);
  const fs::path path = dir / (item.code + "_" + std::to_string(attempt) + ".afv");
  try {
    capture::AsyncRecorderOptions ro;
    ro.recorder.nominal_fps = source_->nominal_fps() > 0 ? source_->nominal_fps() : 60;
    auto rec = std::make_unique<capture::AsyncRecorder>(path, source_->width(), source_->height(),
                                                        source_->format(), ro);
    std::lock_guard<std::mutex> lock(mutex_);
    recorder_ = std::move(rec);
  } catch (const std::exception& e) {
    return QString::fromStdString(e.what());
  }
  record_path_ = path.string();
  record_attempt_ = attempt;
  record_button_->setText(tr("Stop"));
  status_->setText(tr("recording %1 take %2").arg(QString::fromStdString(item.code)).arg(attempt));
  UpdateItem();
  return {};
}

QString RecordPage::StopRecording() {
  std::unique_ptr<capture::AsyncRecorder> rec;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    rec = std::move(recorder_);
  }
  if (!rec) return tr("not recording");
  record_button_->setText(tr("Record"));
  try {
    rec->Close();
    const std::int64_t dropped = rec->frames_dropped_by_recorder();
    rec.reset();
    std::vector<session::FrameInfo> frames;
    for (const capture::FrameLogRow& r :
         capture::ReadFrameLog(capture::Recorder::FrameLogPath(record_path_)))
      frames.push_back({static_cast<int>(r.index), r.sequence, r.timestamp_ns,
                        static_cast<int>(r.dropped_before)});
    session::Take t;
    t.item_id = items_[static_cast<size_t>(item_)].id;
    t.attempt = record_attempt_;
    t.video_path = record_path_;
    t.content_hash = FileContentHash(record_path_);
    t.frame_count = static_cast<int>(frames.size());
    t.status = "recorded";
    t.notes = dropped > 0 ? std::to_string(dropped) + " frames dropped by the recorder" : "";
    const std::int64_t id = store_->AddTake(t, frames);
    status_->setText(tr("take %1 of %2 saved: %3 frames")
                         .arg(record_attempt_)
                         .arg(item_code())
                         .arg(frames.size()));
    UpdateItem();
    Q_EMIT TakeAdded(id);
  } catch (const std::exception& e) {
    UpdateItem();
    return QString::fromStdString(e.what());
  }
  return {};
}

QString RecordPage::Retake() {
  if (recording()) {
    const QString err = StopRecording();
    if (!err.isEmpty()) return err;
  }
  return StartRecording();
}

void RecordPage::NextItem() {
  if (recording() || items_.empty()) return;
  item_ = std::min(item_ + 1, static_cast<int>(items_.size()) - 1);
  UpdateItem();
}

void RecordPage::PreviousItem() {
  if (recording() || items_.empty()) return;
  item_ = std::max(item_ - 1, 0);
  UpdateItem();
}

void RecordPage::UpdateItem() {
  if (items_.empty()) {
    item_label_->setText(QStringLiteral("-"));
    item_detail_->setText(tr("open a session to see its corpus"));
    return;
  }
  const session::CorpusItem& it = items_[static_cast<size_t>(item_)];
  item_label_->setText(QString::fromStdString(it.code));
  int takes = 0;
  if (store_)
    for (const session::Take& t : store_->Takes()) takes += t.item_id == it.id;
  item_detail_->setText(tr("%1 (item %2 of %3, %4 takes so far)%5")
                            .arg(QString::fromStdString(it.description))
                            .arg(item_ + 1)
                            .arg(items_.size())
                            .arg(takes)
                            .arg(recording() ? tr(" - RECORDING") : QString()));
}

void RecordPage::UpdateCounters() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!error_.empty()) {
      status_->setText(QString::fromStdString(error_));
      error_.clear();
    }
  }
  counters_->setText(tr("%1 frames/s shown, %6 overlaid\n%2 frames captured, %3 dropped by the "
                        "camera\n%4 recorded, %5 dropped by the recorder")
                         .arg(fps_, 0, 'f', 1)
                         .arg(captured_.load())
                         .arg(camera_drops_.load())
                         .arg(frames_recorded())
                         .arg(recorder_ ? recorder_->frames_dropped_by_recorder() : 0)
                         .arg(overlay_frames_.load()));
}

QString RecordPage::status() const { return status_->text(); }

}  // namespace artiface::gui
