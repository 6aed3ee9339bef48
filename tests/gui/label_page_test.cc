// Drives the Label and validate page on a real synthetic recording whose results are the
// scene's truth: open the session, scrub frames (each step timed, not asserted), see the
// points drawn where the truth puts them, drag a bead and a lip point with the mouse,
// swap and relabel, accept and reject from the keyboard, undo and redo, choose a
// representative frame. After every edit a second connection reads the database: each
// edit is stored at once (as it must be to survive a crash).
#include "gui/label_page.h"

#include <cmath>
#include <filesystem>
#include <map>

#include <Eigen/Geometry>
#include <QApplication>
#include <QMouseEvent>
#include <QTest>

#include "calib/rig_io.h"
#include "gui/main_window.h"
#include "pipeline/assemble.h"
#include "screenshot_check.h"
#include "session/store.h"
#include "synth/ground_truth.h"
#include "synth/session_writer.h"
#include "util/atomic_file.h"
#include "util/file_hash.h"

namespace artiface::gui {

namespace fs = std::filesystem;

namespace {

Eigen::Vector3d PointOf(const session::FrameResult& r, int k) {
  const size_t i = 3 * static_cast<size_t>(k);
  return {r.points[i], r.points[i + 1], r.points[i + 2]};
}

void Drag(QWidget* w, QPointF from, QPointF to) {
  QTest::mousePress(w, Qt::LeftButton, Qt::NoModifier, from.toPoint());
  const QPointF mid = (from + to) / 2;
  QMouseEvent move(QEvent::MouseMove, mid, w->mapToGlobal(mid), Qt::NoButton, Qt::LeftButton,
                   Qt::NoModifier);
  QApplication::sendEvent(w, &move);
  QTest::mouseRelease(w, Qt::LeftButton, Qt::NoModifier, to.toPoint());
}

}  // namespace

class LabelPageTest : public QObject {
  Q_OBJECT

 private:
  fs::path dir_ =
      fs::path(ARTIFACE_BINARY_DIR) / "test-scratch" / ("gui-label" + testing::ScaleSuffix());
  fs::path shots_ = fs::path(ARTIFACE_BINARY_DIR) / "screenshots";
  std::string db_;
  std::vector<std::string> names_;
  std::map<std::pair<int64_t, std::string>, synth::TruthPointRow> truth_;

  // A second connection: what a crash right now would leave.
  session::FrameResult Stored(std::int64_t take, int frame) {
    session::SessionStore other(db_);
    return *other.Result(take, frame);
  }
  int Index(const std::string& name) {
    return static_cast<int>(std::find(names_.begin(), names_.end(), name) - names_.begin());
  }

 private Q_SLOTS:
  void initTestCase() {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    fs::create_directories(shots_);
    synth::SessionSpec spec;
    spec.out_dir = dir_ / "synth";
    spec.items = {"a"};
    spec.frames_per_item = 20;
    const synth::SessionSummary sum = synth::WriteSyntheticSession(spec);
    db_ = (dir_ / "s.db").string();
    session::SessionStore s(db_);
    s.EnsureReferenceCorpus();
    // The synthetic session's rig.json is synth's truth format: the station keeps calib's.
    s.PutStationFile(
        "rig",
        calib::RigToJson({synth::RigFromJson(ReadFile(spec.out_dir / "rig.json"), "rig.json"), true,
                          "synthetic"}));
    std::vector<session::FrameInfo> frames;
    for (int f = 0; f < sum.frames; ++f) frames.push_back({f, f, f * 16666667LL, 0});
    session::Take t{0,
                    s.FindItem("a")->id,
                    1,
                    sum.video.string(),
                    FileContentHash(sum.video),
                    static_cast<int>(sum.frames),
                    "",
                    ""};
    const auto id = s.AddTake(t, frames);
    // Results: the truth's head-frame points and head pose, as tracking would store them.
    const auto rows = synth::ReadTruthPoints(spec.out_dir / "truth_points.csv");
    for (const auto& r : rows) {
      if (r.frame == 0) names_.push_back(r.name);
      truth_[{r.frame, r.name}] = r;
    }
    pipeline::PutResultLayout(s, {names_, {}});
    std::vector<session::FrameResult> results;
    for (int f = 0; f < sum.frames; ++f) {
      session::FrameResult fr;
      fr.frame_index = f;
      Eigen::Matrix3Xd head(3, names_.size()), world(3, names_.size());
      for (size_t k = 0; k < names_.size(); ++k) {
        const auto& tr = truth_.at({f, names_[k]});
        head.col(static_cast<Eigen::Index>(k)) = tr.head_mm;
        world.col(static_cast<Eigen::Index>(k)) = tr.world_mm;
        for (int c = 0; c < 3; ++c) fr.points.push_back(tr.head_mm(c));
      }
      const Eigen::Matrix4d m = Eigen::umeyama(head, world, false);
      calib::Rigid3 pose;
      pose.rotation = m.topLeftCorner<3, 3>();
      pose.translation = m.topRightCorner<3, 1>();
      fr.quality_json = QualityWithPose(pose);
      fr.flags = (f == 7 || f == 19) ? (f == 7 ? 1 : 2) : 0;
      results.push_back(fr);
    }
    s.PutResults(id, results);
  }

  void DrawsTheStoredPointsWhereTheTruthIs() {
    LabelPage page;
    page.resize(1280, 800);
    QCOMPARE(page.OpenSession(QString::fromStdString(db_)), QString("1 takes"));
    QVERIFY2(page.geometry().cameras_from == "rig nominal geometry",
             page.geometry().problem.c_str());
    page.GoToFrame(11);
    const auto& pts = page.view()->points();
    QCOMPARE(pts.size(), names_.size());
    int compared = 0;
    double worst = 0;
    for (const OverlayPoint& p : pts) {
      const auto& tr = truth_.at({11, p.name});
      for (int v = 0; v < 2; ++v) {
        if (!tr.visible[static_cast<size_t>(v)] || !p.px[static_cast<size_t>(v)]) continue;
        worst = std::max(
            worst, (*p.px[static_cast<size_t>(v)] - tr.image_px[static_cast<size_t>(v)]).norm());
        ++compared;
      }
    }
    QVERIFY2(compared > 60, qPrintable(QString::number(compared)));
    // Projection through the rig's nominal cameras of the fitted head pose: 0.05 px.
    QVERIFY2(worst < 0.05, qPrintable(QString("worst %1 px").arg(worst)));
  }

  void ScrubCorrectValidateUndo() {
    MainWindow w;
    w.resize(1280, 800);
    w.show();
    QVERIFY(QTest::qWaitForWindowExposed(&w));
    LabelPage* page = w.label_page();
    w.tabs()->setCurrentWidget(page);
    QCOMPARE(page->OpenSession(QString::fromStdString(db_)), QString("1 takes"));
    QCOMPARE(page->frame_count(), 20);
    // Frame-exact scrubbing lands on the asked frame. (Its speed is measured by
    // bench/gui, never asserted here: tests do not gate on time.)
    double worst = 0;
    for (int f : {5, 6, 19, 0, 17, 16, 3}) {
      worst = std::max(worst, page->GoToFrame(f));
      QCOMPARE(page->frame_index(), f);
    }
    qInfo("slowest scrub step here: %.2f ms", worst);

    // Drag a skin bead in the front view with the mouse.
    page->GoToFrame(4);
    QApplication::processEvents();
    const int bead = Index("skin05");
    const int take = static_cast<int>(page->take_id());
    QVERIFY(bead < static_cast<int>(names_.size()));
    const OverlayPoint before = page->view()->points()[static_cast<size_t>(bead)];
    QVERIFY(before.px[0] && before.px[1]);
    const QPointF from = page->view()->ToWidget(*before.px[0]);
    const QPointF to = from + QPointF(6, 4);
    const Eigen::Vector2d target = page->view()->ToImage(to);
    Drag(page->view(), from, to);
    QCOMPARE(page->selected_point(), bead);
    {
      const session::FrameResult r = Stored(take, 4);
      QVERIFY((PointOf(r, bead) - truth_.at({4, "skin05"}).head_mm).norm() > 0.2);
      const Eigen::Vector2d now = *page->view()->points()[static_cast<size_t>(bead)].px[0];
      QVERIFY2(
          (now - target).norm() < 0.5 * (*before.px[0] - target).norm(),
          qPrintable(
              QString("front image now %1 px from the drop point").arg((now - target).norm())));
    }
    // Undo from the keyboard restores it exactly, in the database; redo moves it again.
    page->setFocus();
    QTest::keyClick(page, Qt::Key_Z, Qt::ControlModifier);
    QVERIFY((PointOf(Stored(take, 4), bead) - truth_.at({4, "skin05"}).head_mm).norm() < 1e-9);
    QVERIFY(page->Redo());
    QVERIFY((PointOf(Stored(take, 4), bead) - truth_.at({4, "skin05"}).head_mm).norm() > 0.2);

    // A lip contour point, dragged in the profile view.
    int lip = -1;
    for (size_t k = 0; k < page->view()->points().size(); ++k)
      if (page->view()->points()[k].lip && page->view()->points()[k].px[1] &&
          page->view()->points()[k].px[0]) {
        lip = static_cast<int>(k);
        break;
      }
    QVERIFY(lip >= 0);
    const QPointF lip_at =
        page->view()->ToWidget(*page->view()->points()[static_cast<size_t>(lip)].px[1]);
    Drag(page->view(), lip_at, lip_at + QPointF(0, 5));
    QCOMPARE(page->selected_point(), lip);
    QVERIFY(
        (PointOf(Stored(take, 4), lip) - truth_.at({4, names_[static_cast<size_t>(lip)]}).head_mm)
            .norm() > 0.1);

    // Swap two beads, then undo the swap (both points back).
    const int a = Index("skin01"), b = Index("skin02");
    QVERIFY(page->Swap(a, b).isEmpty());
    {
      const session::FrameResult r = Stored(take, 4);
      QVERIFY((PointOf(r, a) - truth_.at({4, "skin02"}).head_mm).norm() < 1e-9);
      QVERIFY((PointOf(r, b) - truth_.at({4, "skin01"}).head_mm).norm() < 1e-9);
    }
    QVERIFY(page->Undo());
    {
      const session::FrameResult r = Stored(take, 4);
      QVERIFY((PointOf(r, a) - truth_.at({4, "skin01"}).head_mm).norm() < 1e-9);
      QVERIFY((PointOf(r, b) - truth_.at({4, "skin02"}).head_mm).norm() < 1e-9);
    }
    // Relabel: skin03's bead was skin04; skin03 is left missing.
    const int c = Index("skin03"), d = Index("skin04");
    QVERIFY(page->Relabel(c, d).isEmpty());
    {
      const session::FrameResult r = Stored(take, 4);
      QVERIFY((PointOf(r, d) - truth_.at({4, "skin03"}).head_mm).norm() < 1e-9);
      QVERIFY(!PointOf(r, c).allFinite());
    }

    page->GoToFrame(4);
    page->setFocus();
    QTest::keyClick(page, Qt::Key_A);  // accept 4, move to 5
    QCOMPARE(page->frame_index(), 5);
    QCOMPARE(page->store()->GetValidation(page->take_id(), 4), session::Validation::kAccepted);
    QVERIFY(page->Reject("eyes closed").isEmpty());  // reject 5, move to 6
    {
      session::SessionStore other(db_);
      QCOMPARE(other.GetValidation(page->take_id(), 4), session::Validation::kAccepted);
      QCOMPARE(QString::fromStdString(*other.RejectionReason(page->take_id(), 5)),
               QString("eyes closed"));
    }
    QTest::keyClick(page, Qt::Key_Z, Qt::ControlModifier);  // undo the rejection
    QCOMPARE(session::SessionStore(db_).GetValidation(page->take_id(), 5),
             session::Validation::kUnreviewed);
    QVERIFY(page->Redo());
    QCOMPARE(session::SessionStore(db_).GetValidation(page->take_id(), 5),
             session::Validation::kRejected);

    page->SetFlaggedOnly(true);
    page->GoToFrame(0);
    page->Step(1);
    QCOMPARE(page->frame_index(), 7);
    page->Step(1);
    QCOMPARE(page->frame_index(), 19);
    page->ChooseRepresentative();
    const auto rep = session::SessionStore(db_).GetRepresentative(page->store()->FindItem("a")->id);
    QVERIFY(rep && rep->overridden && rep->frame_index == 19);

    page->SetFlaggedOnly(false);
    page->GoToFrame(12);
    page->SelectPoint(Index("skin10"));
    QApplication::processEvents();
    const QImage shot = w.grab().toImage();
    const QString problem = testing::CheckScreenshot(shot, &w);
    QVERIFY2(problem.isEmpty(), qPrintable(problem));
    QVERIFY(shot.save(QString::fromStdString((shots_ / testing::ShotName("label-page")).string())));
  }

  void AMissingVideoIsReported() {
    LabelPage page;
    const std::string db = (dir_ / "missing.db").string();
    {
      session::SessionStore s(db);
      s.EnsureReferenceCorpus();
      s.AddTake({0, s.FindItem("i")->id, 1, (dir_ / "gone.afv").string(), "0", 10, "", ""}, {});
    }
    const QString msg = page.OpenSession(QString::fromStdString(db));
    QVERIFY2(msg.contains("gone.afv"), qPrintable(msg));
    QCOMPARE(page.frame_count(), 0);
  }
};

}  // namespace artiface::gui

QTEST_MAIN(artiface::gui::LabelPageTest)
#include "label_page_test.moc"
