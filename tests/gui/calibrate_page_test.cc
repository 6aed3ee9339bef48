// Drives the Calibrate page on the synthetic calibration sequence: load, detect and
// calibrate off the GUI thread (progress, cancel), see found points and residual arrows per
// view, accept into a file and the session database; a plain-dot object seeded by clicking.
#include "gui/calibrate_page.h"

#include <filesystem>

#include <QApplication>
#include <QProgressBar>
#include <QSignalSpy>
#include <QSpinBox>
#include <QTest>

#include "calib/calib_io.h"
#include "gui/frame_overlay.h"
#include "gui/label_page.h"
#include "gui/main_window.h"
#include "screenshot_check.h"
#include "session/store.h"
#include "synth/calibration/calibration_scene.h"

namespace artiface::gui {

namespace fs = std::filesystem;

class CalibratePageTest : public QObject {
  Q_OBJECT

 private:
  fs::path dir_ =
      fs::path(ARTIFACE_BINARY_DIR) / "test-scratch" / ("gui-calibrate" + testing::ScaleSuffix());
  fs::path shots_ = fs::path(ARTIFACE_BINARY_DIR) / "screenshots";

 private Q_SLOTS:
  void initTestCase() {
    fs::remove_all(dir_);
    fs::create_directories(shots_);
    synth::CalibrationSceneOptions o;
    o.kind = calib::DetectionKind::kAruco;
    o.num_frames = 6;
    synth::WriteCalibrationSequence(dir_ / "coded", synth::MakeCalibrationScene(o), o);
  }

  void CalibratesTheSyntheticSequence() {
    MainWindow w;
    w.resize(1280, 800);
    w.show();
    QVERIFY(QTest::qWaitForWindowExposed(&w));
    CalibratePage* page = w.calibrate_page();
    w.tabs()->setCurrentWidget(page);
    page->SetRig(QString::fromStdString((dir_ / "coded" / "rig.json").string()));
    page->SetObject(QString::fromStdString((dir_ / "coded" / "object.txt").string()));
    page->SetSequence(QString::fromStdString((dir_ / "coded").string()));
    page->SetOutput(QString::fromStdString((dir_ / "calib.json").string()));
    const std::string db = (dir_ / "s.db").string();
    page->SetSession(QString::fromStdString(db));
    QVERIFY2(page->Load().isEmpty(), qPrintable(page->status()));
    QCOMPARE(page->frame_count(), 6);

    // Cancel at once: nothing is written.
    QSignalSpy finished(page, &CalibratePage::Finished);
    page->Run();
    QVERIFY(page->running());
    page->Cancel();
    QVERIFY(finished.wait(60000));
    QCOMPARE(finished.last().at(0).toBool(), false);
    QVERIFY2(page->status().contains("cancelled"), qPrintable(page->status()));
    QVERIFY(!fs::exists(dir_ / "calib.json"));

    page->Run();
    QVERIFY(finished.wait(120000));
    QVERIFY2(finished.last().at(0).toBool(), qPrintable(finished.last().at(1).toString()));
    const calib::CalibrationResult* r = page->result();
    QVERIFY(r != nullptr);
    QCOMPARE(QString::fromStdString(r->used), QString("mirror"));
    // Same sequence and tolerance as the command line's job test (tests/calib/images_test.cc).
    QVERIFY2(r->mirror.rms_px[0] < 0.05 && r->mirror.rms_px[1] < 0.05,
             qPrintable(QString("RMS %1 %2").arg(r->mirror.rms_px[0]).arg(r->mirror.rms_px[1])));
    page->ShowFrame(2);
    QVERIFY(page->found_in_frame()[0] >= 6 && page->found_in_frame()[1] >= 6);
    QCOMPARE(page->arrows_in_frame(), page->found_in_frame()[0] + page->found_in_frame()[1]);

    QVERIFY(page->AcceptCalibration().isEmpty());
    QVERIFY(fs::exists(dir_ / "calib.json"));
    QVERIFY(fs::exists(dir_ / "calib_report" / "report.md"));
    QCOMPARE(calib::LoadCalibration(dir_ / "calib.json").used, std::string("mirror"));
    session::SessionStore store(db);
    QVERIFY(store.CurrentCalibration().has_value());
    QCOMPARE(LoadSessionGeometry(store).cameras_from, std::string("calibration"));

    QApplication::processEvents();
    const QImage shot = w.grab().toImage();
    const QString problem = testing::CheckScreenshot(shot, &w);
    QVERIFY2(problem.isEmpty(), qPrintable(problem));
    QVERIFY(
        shot.save(QString::fromStdString((shots_ / testing::ShotName("calibrate-page")).string())));
  }

  void PlainDotsAreSeededByClicking() {
    synth::CalibrationSceneOptions o;
    o.kind = calib::DetectionKind::kDots;
    o.num_frames = 3;
    const synth::CalibrationScene scene = synth::MakeCalibrationScene(o);
    synth::WriteCalibrationSequence(dir_ / "dots", scene, o);
    CalibratePage page;
    page.resize(1280, 800);
    page.show();
    QVERIFY(QTest::qWaitForWindowExposed(&page));
    page.SetRig(QString::fromStdString((dir_ / "dots" / "rig.json").string()));
    page.SetObject(QString::fromStdString((dir_ / "dots" / "object.txt").string()));
    page.SetSequence(QString::fromStdString((dir_ / "dots").string()));
    QVERIFY(page.Load().isEmpty());
    QSignalSpy finished(&page, &CalibratePage::Finished);
    page.Run();  // no seeds: refused with a message
    QVERIFY(!finished.isEmpty() && !finished.last().at(0).toBool());
    QVERIFY(page.status().contains("seeds"));
    // Click the seeds of frame 0 (as a person would, off by up to 1 px) on the image.
    int clicked = 0;
    for (const calib::Seed& s : synth::SimulatedSeeds(scene, o)) {
      if (s.frame_index != 0) continue;
      QSpinBox* id = page.findChild<QSpinBox*>();
      id->setValue(s.point_id);
      const QPointF at = page.view()->ToWidget(s.pixel_px);
      QTest::mouseClick(page.view(), Qt::LeftButton, Qt::NoModifier, at.toPoint());
      ++clicked;
    }
    QCOMPARE(static_cast<int>(page.clicked_seeds().size()), clicked);
    QVERIFY(clicked >= 12);
    // Clicks land on whole widget pixels: within one image pixel of the seed at this scale.
    page.Run();
    QVERIFY(finished.wait(120000));
    QVERIFY2(finished.last().at(0).toBool(), qPrintable(finished.last().at(1).toString()));
    QVERIFY(page.result()->Used().rms_px[0] < 0.1);
  }
};

}  // namespace artiface::gui

QTEST_MAIN(artiface::gui::CalibratePageTest)
#include "calibrate_page_test.moc"
