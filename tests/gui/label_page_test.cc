// Drives the Label and validate page on a real recording: open a session, scrub frames
// (each step timed), accept and reject from the keyboard, undo and redo, choose a
// representative frame; every decision is in the database at once.
#include <QApplication>
#include <QTest>

#include <filesystem>

#include "gui/label_page.h"
#include "gui/main_window.h"
#include "session/store.h"
#include "synth/session_writer.h"
#include "util/file_hash.h"

namespace artiface::gui {

namespace fs = std::filesystem;

class LabelPageTest : public QObject {
  Q_OBJECT

 private:
  fs::path dir_ = fs::path(ARTIFACE_BINARY_DIR) / "test-scratch" / "gui-label";
  fs::path shots_ = fs::path(ARTIFACE_BINARY_DIR) / "screenshots";
  std::string db_;

 private Q_SLOTS:
  void initTestCase() {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    fs::create_directories(shots_);
    synth::SessionSpec spec;
    spec.out_dir = dir_ / "synth";
    spec.items = {"a"};
    spec.frames_per_item = 30;
    const synth::SessionSummary sum = synth::WriteSyntheticSession(spec);
    db_ = (dir_ / "s.db").string();
    session::SessionStore s(db_);
    s.EnsureReferenceCorpus();
    std::vector<session::FrameInfo> frames;
    for (int f = 0; f < sum.frames; ++f) frames.push_back({f, f, f * 16666667LL, 0});
    session::Take t{0, s.FindItem("a")->id, 1, sum.video.string(), FileContentHash(sum.video),
                    static_cast<int>(sum.frames), "", ""};
    const auto id = s.AddTake(t, frames);
    // Two frames carry a flag (as tracking would leave them).
    s.PutResults(id, {{7, {1, 2, 3}, {}, 1, ""}, {19, {1, 2, 3}, {}, 2, ""}});
  }

  void ScrubValidateUndo() {
    MainWindow w;
    w.resize(1280, 800);
    w.show();
    QVERIFY(QTest::qWaitForWindowExposed(&w));
    LabelPage* page = w.label_page();
    w.tabs()->setCurrentWidget(page);
    QCOMPARE(page->OpenSession(QString::fromStdString(db_)), QString("1 takes"));
    QCOMPARE(page->frame_count(), 30);
    // Frame-exact scrubbing lands on the asked frame. (Its speed is measured by
    // bench/gui, never asserted here: tests do not gate on time.)
    double worst = 0;
    for (int f : {5, 6, 29, 0, 17, 16, 3}) {
      worst = std::max(worst, page->GoToFrame(f));
      QCOMPARE(page->frame_index(), f);
    }
    qInfo("slowest scrub step here: %.2f ms", worst);

    page->GoToFrame(4);
    page->setFocus();
    QTest::keyClick(page, Qt::Key_A);  // accept 4, move to 5
    QCOMPARE(page->frame_index(), 5);
    QCOMPARE(page->store()->GetValidation(page->take_id(), 4), session::Validation::kAccepted);
    QVERIFY(page->Reject("eyes closed").isEmpty());  // reject 5, move to 6
    // Written at once: another connection sees both decisions.
    {
      session::SessionStore other(db_);
      QCOMPARE(other.GetValidation(page->take_id(), 4), session::Validation::kAccepted);
      QCOMPARE(QString::fromStdString(*other.RejectionReason(page->take_id(), 5)), QString("eyes closed"));
    }
    QTest::keyClick(page, Qt::Key_Z, Qt::ControlModifier);  // undo the rejection
    QCOMPARE(page->store()->GetValidation(page->take_id(), 5), session::Validation::kUnreviewed);
    QVERIFY(page->Redo());
    QCOMPARE(page->store()->GetValidation(page->take_id(), 5), session::Validation::kRejected);

    page->SetFlaggedOnly(true);
    page->GoToFrame(0);
    page->Step(1);
    QCOMPARE(page->frame_index(), 7);
    page->Step(1);
    QCOMPARE(page->frame_index(), 19);
    page->ChooseRepresentative();
    const auto rep = page->store()->GetRepresentative(page->store()->FindItem("a")->id);
    QVERIFY(rep && rep->overridden && rep->frame_index == 19);

    const QImage shot = w.grab().toImage();
    QSet<QRgb> colours;
    for (int y = 0; y < shot.height(); y += 3)
      for (int x = 0; x < shot.width(); x += 3) colours.insert(shot.pixel(x, y));
    QVERIFY2(colours.size() > 50, "screenshot looks blank");
    QVERIFY(shot.save(QString::fromStdString((shots_ / "label-page.png").string())));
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
