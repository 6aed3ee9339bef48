// Drives the Record page with the synthetic camera: preview with the view regions, the
// counters, record a take, next item, retake; each recording is a take of the session with
// every frame readable. Also the window's remembered state.
#include "gui/record_page.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <QApplication>
#include <QLineEdit>
#include <QPushButton>
#include <QSettings>
#include <QSignalSpy>
#include <QTabWidget>
#include <QTest>

#include "calib/rig_io.h"
#include "capture/recording.h"
#include "gui/label_page.h"
#include "gui/main_window.h"
#include "gui/sources.h"
#include "screenshot_check.h"
#include "session/store.h"
#include "synth/articulation.h"
#include "synth/scene.h"

namespace artiface::gui {

namespace fs = std::filesystem;

class RecordPageTest : public QObject {
  Q_OBJECT

 private:
  fs::path dir_ =
      fs::path(ARTIFACE_BINARY_DIR) / "test-scratch" / ("gui-record" + testing::ScaleSuffix());
  fs::path shots_ = fs::path(ARTIFACE_BINARY_DIR) / "screenshots";

 private Q_SLOTS:
  void initTestCase() {
    QSettings("Artiface", "Studio").clear();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    fs::create_directories(shots_);
  }

  void RecordsTakesFromTheSyntheticCamera() {
    MainWindow w;
    w.resize(1280, 800);
    w.show();
    QVERIFY(QTest::qWaitForWindowExposed(&w));
    RecordPage* page = w.record_page();
    w.tabs()->setCurrentWidget(page);
    const QString db = QString::fromStdString((dir_ / "s.db").string());
    {
      // The synthetic station's rig and bead layout: the preview tracks the beads live.
      session::SessionStore s(db.toStdString());
      s.PutStationFile("rig", calib::RigToJson({synth::DefaultRig(), true, "synthetic"}));
      s.PutStationFile("bead_layout", synth::BeadLayoutToJson(synth::DefaultBeadLayout()));
    }
    QVERIFY(w.OpenSession(db).isEmpty());
    QVERIFY2(page->live_overlay(), qPrintable(page->overlay_state()));
    QCOMPARE(page->item_code(), QString("i"));
    QVERIFY2(page->StartSource("synthetic").isEmpty(), qPrintable(page->status()));
    QVERIFY(testing::WaitFor([&] { return page->preview_frames() >= 3; }, 30000));
    // Beads found in both views and drawn (the layout has 38 markers).
    auto both = [&] {
      int n = 0;
      for (const OverlayPoint& p : page->view()->points()) n += p.px[0] && p.px[1];
      return n;
    };
    QVERIFY2(testing::WaitFor([&] { return both() >= 15; }, 30000),
             qPrintable(QString::number(both())));
    // And the lips: their 30 points, measured once the head frame is found, drawn in the
    // front view (most of them in the profile view too).
    auto lips = [&](int v) {
      int n = 0;
      for (const OverlayPoint& p : page->view()->points())
        n += p.lip && p.px[static_cast<size_t>(v)];
      return n;
    };
    QVERIFY2(testing::WaitFor([&] { return lips(0) >= 25 && lips(1) >= 10; }, 30000),
             qPrintable(QString("lip points drawn: front %1, profile %2 (%3 lip frames of %4)")
                            .arg(lips(0))
                            .arg(lips(1))
                            .arg(page->overlay_lip_frames())
                            .arg(page->overlay_frames())));
    QVERIFY(page->StartRecording().isEmpty());
    QVERIFY(page->recording());
    QVERIFY(testing::WaitFor([&] { return page->frames_recorded() >= 5; }, 30000));
    QSignalSpy added(page, &RecordPage::TakeAdded);
    QVERIFY2(page->StopRecording().isEmpty(), qPrintable(page->status()));
    QCOMPARE(added.size(), 1);
    page->NextItem();
    QCOMPARE(page->item_code(), QString("e"));
    QVERIFY(page->StartRecording().isEmpty());
    QVERIFY(testing::WaitFor([&] { return page->frames_recorded() >= 3; }, 30000));
    QVERIFY(page->Retake().isEmpty());  // stops take 1 of "e", starts take 2
    QVERIFY(testing::WaitFor([&] { return page->frames_recorded() >= 3; }, 30000));
    QVERIFY(page->StopRecording().isEmpty());
    QApplication::processEvents();
    const QImage shot = w.grab().toImage();
    const QString problem = testing::CheckScreenshot(shot, &w);
    QVERIFY2(problem.isEmpty(), qPrintable(problem));
    QVERIFY(
        shot.save(QString::fromStdString((shots_ / testing::ShotName("record-page")).string())));
    page->StopSource();

    session::SessionStore other(db.toStdString());
    const auto takes = other.Takes();
    QCOMPARE(static_cast<int>(takes.size()), 3);
    QCOMPARE(takes[2].attempt, 2);
    QCOMPARE(takes[2].item_id, other.FindItem("e")->id);
    for (const session::Take& t : takes) {
      capture::RecordingReader r(t.video_path);
      r.Open();
      QCOMPARE(static_cast<int>(r.FrameCount()), t.frame_count);
      QCOMPARE(static_cast<int>(other.Frames(t.id).size()), t.frame_count);
      QVERIFY(!r.ReadAt(t.frame_count - 1).image.empty());
    }
    QVERIFY(takes[0].frame_count >= 5);
    // The Label page lists the new takes.
    QCOMPARE(w.label_page()->num_takes(), 3);
    w.tabs()->setCurrentIndex(2);
    w.SaveState();
  }

  void StartsTheOverlayFromALabelledTake() {
    // After the first test: label the first take's first frame (as the Label page does) with
    // the synthetic camera's truth, rounded to the pixel; the overlay starts from it.
    const QString db = QString::fromStdString((dir_ / "s.db").string());
    {
      session::SessionStore s(db.toStdString());
      const synth::SceneRenderer scene(synth::DefaultRig(), synth::DefaultBeadLayout(),
                                       synth::SceneOptions{});
      std::vector<std::string> items;
      for (const auto& it : synth::ReferenceCorpus()) items.push_back(it.id);
      const auto session = synth::GenerateSession(items, 60, 1);
      const synth::FrameTruth first = scene.Truth(0, session[0]);
      std::vector<session::MarkerLabel> labels;
      for (const auto& p : first.points) {
        if (!p.drawn) continue;
        for (int v = 0; v < 2; ++v)
          if (p.visible[v])
            labels.push_back(
                {p.name, v, std::round(p.image_px[v].x()), std::round(p.image_px[v].y())});
      }
      s.SetTakeLabels(s.Takes().front().id, labels);
    }
    RecordPage page;
    QVERIFY(page.OpenSession(db).isEmpty());
    QVERIFY2(page.live_overlay(), qPrintable(page.overlay_state()));
    QVERIFY2(page.overlay_state().contains("the labelling of take"),
             qPrintable(page.overlay_state()));
    QVERIFY2(page.StartSource("synthetic").isEmpty(), qPrintable(page.status()));
    auto both = [&] {
      int n = 0;
      for (const OverlayPoint& p : page.live_points()) n += p.px[0] && p.px[1];
      return n;
    };
    QVERIFY2(testing::WaitFor([&] { return both() >= 15; }, 30000),
             qPrintable(QString::number(both())));
    page.StopSource();
  }

  void SetsTheIncisorPredictor() {
    // After the first test: the session has the synthetic station's bead layout. A group
    // predictor file (docs/formats.md) with one input point: lip01 (not a marker of the
    // layout, refused) or skin10.
    const fs::path db = dir_ / "s.db";
    auto predictor = [](int input) {
      const int c = 3 * input;
      return "{\"format\": \"artiface-group-predictor\", \"version\": 1, \"from\": \"skin\", "
             "\"to\": \"incisor\", \"dim\": 3, \"points\": [\"incisor\", \"skin10\", \"lip01\"], "
             "\"input_coords\": [" +
             std::to_string(c) + ", " + std::to_string(c + 1) + ", " + std::to_string(c + 2) +
             "], \"output_coords\": [0, 1, 2], \"input_mean\": [0, 0, 0], \"output_mean\": [1, "
             "2, 3], \"weights\": [[0, 0, 0], [0, 0, 0], [0, 0, 0]], \"lambda\": 1, \"loo_rms\": "
             "0, "
             "\"nested_loo_rms\": 0, \"baseline_rms\": 0, \"observations\": 10}";
    };
    const fs::path bad = dir_ / "bad-predictor.json", good = dir_ / "good-predictor.json";
    { std::ofstream(bad) << predictor(2); }
    { std::ofstream(good) << predictor(1); }
    RecordPage page;
    QVERIFY(!page.SetIncisorPredictor(QString::fromStdString(good.string())).isEmpty());
    QVERIFY(page.OpenSession(QString::fromStdString(db.string())).isEmpty());
    const QString err = page.SetIncisorPredictor(QString::fromStdString(bad.string()));
    QVERIFY2(err.contains("bad-predictor.json") &&
                 err.contains("'lip01' is not a marker of the bead layout"),
             qPrintable(err));
    QVERIFY(!session::SessionStore(db.string()).StationFile("incisor_predictor"));
    // Through the page's field and button, as the researcher does.
    QLineEdit* edit = nullptr;
    for (QLineEdit* e : page.findChildren<QLineEdit*>())
      if (e->placeholderText().contains("predictor")) edit = e;
    QPushButton* button = nullptr;
    for (QPushButton* b : page.findChildren<QPushButton*>())
      if (b->text() == "Set incisor predictor") button = b;
    QVERIFY(edit && button);
    edit->setText(QString::fromStdString(good.string()));
    QTest::mouseClick(button, Qt::LeftButton);
    QVERIFY2(page.status().contains("incisor predictor stored"), qPrintable(page.status()));
    const auto stored = session::SessionStore(db.string()).StationFile("incisor_predictor");
    QVERIFY(stored);
    QCOMPARE(QString::fromStdString(*stored), QString::fromStdString(predictor(1)));
  }

  void TheWindowRemembersItsState() {
    // After the test above: page 2 and the session are restored.
    MainWindow w;
    QCOMPARE(w.tabs()->currentIndex(), 2);
    QCOMPARE(w.label_page()->num_takes(), 3);
    QCOMPARE(w.record_page()->session_path(), QString::fromStdString((dir_ / "s.db").string()));
  }

  void BadSourcesAreRefusedWithAMessage() {
    RecordPage page;
    QString err = page.StartSource("file:/nonexistent/take.afv");
    QVERIFY2(err.contains("/nonexistent/take.afv"), qPrintable(err));
    // A camera that is not there: the V4L2 backend names the device and why.
    err = page.StartSource("v4l2:/dev/video9");
    QVERIFY2(err.contains("/dev/video9") && err.contains("cannot open"), qPrintable(err));
    err = page.StartSource("nonsense");
    QVERIFY2(err.contains("unknown"), qPrintable(err));
    QVERIFY(page.StartRecording().contains("session"));
  }

  void PlaysAFile() {
    // A recording made above, as a source: it ends, and the preview stops by itself.
    session::SessionStore s((dir_ / "s.db").string());
    const auto takes = s.Takes();
    RecordPage page;
    QVERIFY(page.StartSource(QString::fromStdString("file:" + takes[0].video_path)).isEmpty());
    QVERIFY(testing::WaitFor([&] { return !page.previewing(); }, 30000));
    QCOMPARE(page.frames_captured(), static_cast<std::int64_t>(takes[0].frame_count));
  }
};

}  // namespace artiface::gui

QTEST_MAIN(artiface::gui::RecordPageTest)
#include "record_page_test.moc"
