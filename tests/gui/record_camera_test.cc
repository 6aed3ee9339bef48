// The Record page with a real GigE Vision implementation: Aravis's fake camera, served in this
// process on a private loopback (a network namespace entered before Qt starts any thread).
// The picker lists it, the page's format and control fields are applied when it is opened
// (and a bad one refused, naming it), the preview runs, and a recorded take holds exactly the
// frames the camera served. Skips, saying why, where a network namespace cannot be created.
#include <filesystem>
#include <string>

#include <QApplication>
#include <QComboBox>
#include <QElapsedTimer>
#include <QTest>

#include "capture/recording.h"
#include "gui/record_page.h"
#include "gui/sources.h"
#include "screenshot_check.h"
#include "session/store.h"
#include "tests/capture/gige_scene_camera.h"

namespace artiface::gui {

namespace fs = std::filesystem;
namespace ct = artiface::capture::testing;

class RecordCameraTest : public QObject {
  Q_OBJECT

 public:
  RecordCameraTest(bool network_ok, std::string why)
      : network_ok_(network_ok), why_(std::move(why)) {}

 private:
  bool network_ok_;
  std::string why_;
  fs::path dir_ = fs::path(ARTIFACE_BINARY_DIR) / "test-scratch" /
                  ("gui-record-camera" + testing::ScaleSuffix());

 private Q_SLOTS:
  void RecordsFromTheGigeCameraWithItsControls() {
    if (!network_ok_) QSKIP(why_.c_str());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    ct::SceneGigeCamera camera(ct::SceneFrames(1280, 720, 4));
    // The picker lists the camera among the sources.
    bool listed = false;
    for (const SourceEntry& e : ListSources()) listed = listed || e.spec == "gige:127.0.0.1";
    QVERIFY(listed);

    RecordPage page;
    page.resize(1280, 800);
    page.show();
    QVERIFY(page.OpenSession(QString::fromStdString((dir_ / "s.db").string())).isEmpty());
    // A pixel format the camera does not have: refused, naming it; nothing runs.
    capture::CameraControls bad;
    bad.pixel_format = "Nonsense8";
    page.SetCameraControls(bad);
    const QString err = page.StartSource("gige:127.0.0.1");
    QVERIFY2(err.contains("Nonsense8"), qPrintable(err));
    QVERIFY(!page.previewing());

    capture::CameraControls c;
    c.pixel_format = "Mono8";
    c.width = 640;
    c.height = 360;
    c.fps = 30;
    c.exposure_us = 5000;
    c.gain = 2;
    page.SetCameraControls(c);
    const capture::CameraControls back = page.camera_controls();
    QCOMPARE(back.pixel_format.value_or(""), std::string("Mono8"));
    QCOMPARE(back.width.value_or(0), 640);
    QCOMPARE(back.gain.value_or(-1), 2.0);
    QVERIFY2(page.StartSource("gige:127.0.0.1").isEmpty(), qPrintable(page.status()));
    QVERIFY(testing::WaitFor([&] { return page.preview_frames() >= 5; }, 30000));
    QVERIFY(testing::WaitFor([&] { return page.measured_fps() > 0; }, 5000));
    QVERIFY2(page.StartRecording().isEmpty(), qPrintable(page.status()));
    QVERIFY(testing::WaitFor([&] { return page.frames_recorded() >= 20; }, 30000));
    QVERIFY2(page.StopRecording().isEmpty(), qPrintable(page.status()));
    const std::int64_t drops = page.camera_drops();
    page.StopSource();
    QCOMPARE(drops, std::int64_t{0});

    session::SessionStore s((dir_ / "s.db").string());
    const auto takes = s.Takes();
    QCOMPARE(static_cast<int>(takes.size()), 1);
    capture::RecordingReader r(takes[0].video_path);
    r.Open();
    QCOMPARE(r.width(), 640);
    QCOMPARE(r.height(), 360);
    QVERIFY(r.FrameCount() >= 20);
    for (int64_t i = 0; i < r.FrameCount(); ++i) {
      const capture::Frame f = r.ReadAt(i);
      QCOMPARE(f.image.channels(), 1);  // Mono8 kept as grey
      const uint32_t counter = ct::CounterOf(f.image);
      QCOMPARE(ct::PixelsDiffering(f.image,
                                   camera.Served(counter, 0, 0, 640, 360, ARV_PIXEL_FORMAT_MONO_8)),
               int64_t{0});
    }
  }
};

}  // namespace artiface::gui

int main(int argc, char** argv) {
  // Before Qt (or anything else) starts a thread: unshare() needs a single-threaded process.
  std::string why;
  const bool ok = artiface::capture::testing::EnterPrivateNetwork(&why);
  QApplication app(argc, argv);
  artiface::gui::RecordCameraTest t(ok, why);
  return QTest::qExec(&t, argc, argv);
}

#include "record_camera_test.moc"
