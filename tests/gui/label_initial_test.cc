// The Label page's initial labelling on a real synthetic take: the references clicked with
// the mouse at their true image positions in the first frame (six clicks, the next reference
// chosen after each) store six labels with the right views and coordinates; a click outside
// both view regions stores nothing; a click is dragged and removed; saving on a tracked take
// sets it back to be tracked again, and asks first (a refusal writing nothing) when that
// replaces corrections or validations. A second connection reads what is stored.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>

#include <QApplication>
#include <QMouseEvent>
#include <QTest>

#include "calib/rig_io.h"
#include "gui/label_page.h"
#include "pipeline/labelling.h"
#include "screenshot_check.h"
#include "session/store.h"
#include "synth/ground_truth.h"
#include "synth/session_writer.h"
#include "util/atomic_file.h"
#include "util/file_hash.h"

namespace artiface::gui {

namespace fs = std::filesystem;

namespace {

void Drag(QWidget* w, QPointF from, QPointF to) {
  QTest::mousePress(w, Qt::LeftButton, Qt::NoModifier, from.toPoint());
  const QPointF mid = (from + to) / 2;
  QMouseEvent move(QEvent::MouseMove, mid, w->mapToGlobal(mid), Qt::NoButton, Qt::LeftButton,
                   Qt::NoModifier);
  QApplication::sendEvent(w, &move);
  QTest::mouseRelease(w, Qt::LeftButton, Qt::NoModifier, to.toPoint());
}

const session::MarkerLabel* Find(const std::vector<session::MarkerLabel>& ls,
                                 const std::string& marker, int view) {
  for (const auto& l : ls)
    if (l.marker == marker && l.view == view) return &l;
  return nullptr;
}

}  // namespace

class LabelInitialTest : public QObject {
  Q_OBJECT

 private:
  fs::path dir_ = fs::path(ARTIFACE_BINARY_DIR) / "test-scratch" /
                  ("gui-label-initial" + testing::ScaleSuffix());  // one per run
  std::string db_;
  std::int64_t take_ = 0;
  // The references' true image positions in frame 0, by (marker, view).
  std::map<std::pair<std::string, int>, Eigen::Vector2d> truth_;

  std::vector<session::MarkerLabel> StoredLabels() {
    session::SessionStore other(db_);
    return other.TakeLabels(take_);
  }
  std::string StoredStatus() {
    session::SessionStore other(db_);
    return other.GetTake(take_)->status;
  }
  // Clicks at an image position as the mouse does (the widget pixel nearest to it).
  static void ClickImage(LabelPage& page, const Eigen::Vector2d& px) {
    QTest::mouseClick(page.view(), Qt::LeftButton, Qt::NoModifier,
                      page.view()->ToWidget(px).toPoint());
  }
  // Image pixels per widget pixel (half a widget pixel is the rounding of a mouse click).
  static double ImagePerWidget(LabelPage& page) {
    return (page.view()->ToImage({100, 0}) - page.view()->ToImage({0, 0})).x() / 100;
  }

 private Q_SLOTS:
  void initTestCase() {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    synth::SessionSpec spec;
    spec.out_dir = dir_ / "synth";
    spec.items = {"a"};
    spec.frames_per_item = 3;
    const synth::SessionSummary sum = synth::WriteSyntheticSession(spec);
    db_ = (dir_ / "s.db").string();
    session::SessionStore s(db_);
    s.EnsureReferenceCorpus();
    s.PutStationFile(
        "rig",
        calib::RigToJson({synth::RigFromJson(ReadFile(spec.out_dir / "rig.json"), "rig.json"), true,
                          "synthetic"}));
    s.PutStationFile("bead_layout", ReadFile(spec.out_dir / "beads.json"));
    std::vector<session::FrameInfo> frames;
    for (int f = 0; f < sum.frames; ++f) frames.push_back({f, f, f * 16666667LL, 0});
    take_ = s.AddTake({0, s.FindItem("a")->id, 1, sum.video.string(), FileContentHash(sum.video),
                       static_cast<int>(sum.frames), "", ""},
                      frames);
    for (const auto& r : synth::ReadTruthPoints(spec.out_dir / "truth_points.csv"))
      if (r.frame == 0 && r.name.rfind("ref", 0) == 0)
        for (int v = 0; v < 2; ++v)
          if (r.visible[static_cast<size_t>(v)])
            truth_[{r.name, v}] = r.image_px[static_cast<size_t>(v)];
    QCOMPARE(truth_.size(), size_t{6});  // the default layout's references: seen in both views
  }

  void SixClicksLabelATake() {
    LabelPage page;
    page.resize(1280, 800);
    page.show();
    QVERIFY(QTest::qWaitForWindowExposed(&page));
    int asked = 0;
    page.SetConfirm([&](const QString&) { return ++asked, false; });
    QCOMPARE(page.OpenSession(QString::fromStdString(db_)), QString("1 takes"));
    QVERIFY(page.SetLabellingMode(false).isEmpty());
    page.GoToFrame(2);
    QCOMPARE(page.SetLabellingMode(true), QString());
    QVERIFY(page.labelling());
    QCOMPARE(page.frame_index(), 0);
    page.GoToFrame(2);  // the labelling stays on the first frame
    QCOMPARE(page.frame_index(), 0);
    const QStringList markers = page.labelling_markers();
    QVERIFY(markers.size() > 3);
    QCOMPARE(markers.mid(0, 3), (QStringList{"ref1", "ref2", "ref3"}));
    QVERIFY(markers.contains("skin05"));
    QCOMPARE(page.chosen_marker(), QString("ref1"));
    QVERIFY(page.clicks().empty());

    // A click outside both view regions: refused in the status line, nothing placed.
    std::optional<QPointF> outside;
    for (int y = 1; y < page.view()->height() && !outside; y += 3)
      for (int x = 1; x < page.view()->width() && !outside; x += 3)
        if (!page.view()->ViewAt(page.view()->ToImage(QPointF(x, y)))) outside = QPointF(x, y);
    QVERIFY(outside);
    QTest::mouseClick(page.view(), Qt::LeftButton, Qt::NoModifier, outside->toPoint());
    QVERIFY(page.clicks().empty());
    QVERIFY2(page.status().contains("outside both view regions: no click stored"),
             qPrintable(page.status()));
    QCOMPARE(page.chosen_marker(), QString("ref1"));

    // Six clicks: each reference at its true position, the next one chosen by the page.
    const double tol = 0.5 * ImagePerWidget(page) + 1e-9;
    for (int v = 0; v < 2; ++v) {
      for (const char* ref : pipeline::kReferenceMarkers) {
        QCOMPARE(page.chosen_marker(), QString(ref));
        ClickImage(page, truth_.at({ref, v}));
      }
      if (v == 0)
        QVERIFY2(page.labelling_summary().contains(
                     "front 3/3, profile 0/3; warning: fewer than three references in the "
                     "profile view"),
                 qPrintable(page.labelling_summary()));
    }
    QCOMPARE(page.clicks().size(), size_t{6});
    QVERIFY(page.clicks_unsaved());
    QVERIFY2(page.labelling_summary().startsWith("ref1 ref2 ref3: front 3/3, profile 3/3; 6 "
                                                 "clicks, not saved"),
             qPrintable(page.labelling_summary()));
    QVERIFY(!page.labelling_summary().contains("warning"));
    QVERIFY(StoredLabels().empty());  // nothing stored before "Save labelling"

    // Drag ref2's front click; the click follows the mouse.
    const session::MarkerLabel* r2 = Find(page.clicks(), "ref2", 0);
    QVERIFY(r2);
    const QPointF from = page.view()->ToWidget({r2->x, r2->y}), to = from + QPointF(7, 4);
    Drag(page.view(), from, to);
    r2 = Find(page.clicks(), "ref2", 0);
    const Eigen::Vector2d dropped = page.view()->ToImage(to);
    QVERIFY2((Eigen::Vector2d(r2->x, r2->y) - dropped).norm() < 1e-9, qPrintable(page.status()));
    // Dragged into the other view's region: refused, the click stays.
    const session::MarkerLabel kept = *r2;
    const QPointF into_profile =
        page.view()->ToWidget(truth_.at({"ref2", 1}) + Eigen::Vector2d(0, 25));
    Drag(page.view(), page.view()->ToWidget({kept.x, kept.y}), into_profile);
    r2 = Find(page.clicks(), "ref2", 0);
    QCOMPARE(r2->x, kept.x);
    QVERIFY2(page.status().contains("stays in its view's region"), qPrintable(page.status()));
    // Remove it (selected by the drag): ref2 is chosen again; click it where it is.
    QCOMPARE(page.clicks()[static_cast<size_t>(page.selected_click())].marker, std::string("ref2"));
    QTest::keyClick(&page, Qt::Key_Delete);  // the Delete key removes the selected click
    QCOMPARE(page.clicks().size(), size_t{5});
    QVERIFY(!Find(page.clicks(), "ref2", 0));
    QVERIFY(page.labelling_summary().contains("front 2/3, profile 3/3; warning"));
    QCOMPARE(page.chosen_marker(), QString("ref2"));
    ClickImage(page, truth_.at({"ref2", 0}));

    // Save: six labels with their views and coordinates, the take still to be tracked.
    QCOMPARE(page.SaveLabelling(), QString());
    QCOMPARE(asked, 0);  // the take has no results: nothing to confirm
    QVERIFY(!page.clicks_unsaved());
    const auto stored = StoredLabels();
    QCOMPARE(stored.size(), size_t{6});
    double worst = 0;
    for (const auto& [key, px] : truth_) {
      const session::MarkerLabel* l = Find(stored, key.first, key.second);
      QVERIFY2(l, key.first.c_str());
      worst = std::max({worst, std::abs(l->x - px.x()), std::abs(l->y - px.y())});
    }
    qInfo("clicks stored within %.3f px of the truth (tolerance %.3f px)", worst, tol);
    QVERIFY2(worst <= tol, qPrintable(QString("worst %1 px, tolerance %2").arg(worst).arg(tol)));
    QCOMPARE(StoredStatus(), std::string("recorded"));
    // Leaving and entering again shows the stored clicks; nothing left to choose in front.
    QVERIFY(page.SetLabellingMode(false).isEmpty());
    QVERIFY(page.SetLabellingMode(true).isEmpty());
    QCOMPARE(page.clicks().size(), size_t{6});
    QCOMPARE(page.view()->points().size(), size_t{6});
    QCOMPARE(page.view()->points()[0].name, std::string("ref1"));
    // The page in the labelling mode: not blank, nothing clipped.
    QApplication::processEvents();
    const QImage shot = page.grab().toImage();
    const QString problem = testing::CheckScreenshot(shot, &page);
    QVERIFY2(problem.isEmpty(), qPrintable(problem));
    const fs::path shots = fs::path(ARTIFACE_BINARY_DIR) / "screenshots";
    fs::create_directories(shots);
    QVERIFY(
        shot.save(QString::fromStdString((shots / testing::ShotName("label-initial")).string())));
  }

  void SavingOnATrackedTakeTracksItAgain() {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    {
      session::SessionStore s(db_);
      std::vector<session::FrameResult> rs;
      for (int f = 0; f < 3; ++f) rs.push_back({f, {1, 2, 3, nan, nan, nan}, {}, 0, "{}"});
      s.PutResults(take_, rs, "tracked");
    }
    LabelPage page;
    page.resize(1280, 800);
    page.show();
    QVERIFY(QTest::qWaitForWindowExposed(&page));
    QStringList questions;
    bool answer = false;
    page.SetConfirm([&](const QString& q) {
      questions << q;
      return answer;
    });
    QCOMPARE(page.OpenSession(QString::fromStdString(db_)), QString("1 takes"));
    QVERIFY(page.SetLabellingMode(true).isEmpty());
    QVERIFY2(page.labelling_summary().contains("the next processing replaces its results"),
             qPrintable(page.labelling_summary()));
    // Tracked, no corrections or validations: saved at once, set back to "recorded" (the
    // status `session process` tracks; pipeline/process.cc tracks every take not "tracked").
    // (A click near an existing click picks it: a click is moved by dragging it.)
    const QPointF at_truth = page.view()->ToWidget(truth_.at({"ref1", 0}));
    Drag(page.view(), at_truth, at_truth + QPointF(5, 0));
    QVERIFY(page.clicks_unsaved());
    QCOMPARE(page.SaveLabelling(), QString());
    QVERIFY(questions.empty());
    QCOMPARE(StoredStatus(), std::string("recorded"));
    QVERIFY(page.status().contains("tracked again by the next processing"));

    // Tracked again, then a correction and a validation: saving asks; refused, nothing written.
    {
      session::SessionStore s(db_);
      s.SetTakeStatus(take_, "tracked");
      const double xyz[3] = {4, 5, 6};
      s.CorrectPoint(take_, 1, 0, xyz);
      s.SetValidation(take_, 2, session::Validation::kAccepted);
    }
    const auto before = StoredLabels();
    Drag(page.view(), at_truth + QPointF(5, 0), at_truth);
    QVERIFY(page.SaveLabelling().contains("not saved"));
    QCOMPARE(questions.size(), 1);
    QVERIFY2(questions[0].contains("1 correction(s) and 1 accepted or rejected frame(s)"),
             qPrintable(questions[0]));
    QVERIFY(page.clicks_unsaved());
    {
      session::SessionStore s(db_);
      QCOMPARE(s.GetTake(take_)->status, std::string("tracked"));
      QCOMPARE(s.EditsOf(take_).corrections, 1);
      QCOMPARE(s.GetValidation(take_, 2), session::Validation::kAccepted);
      const auto now = s.TakeLabels(take_);
      QCOMPARE(now.size(), before.size());
      QCOMPARE(Find(now, "ref1", 0)->x, Find(before, "ref1", 0)->x);
    }
    // Leaving the mode with the clicks unsaved asks too; refused, the page stays.
    QVERIFY(!page.SetLabellingMode(false).isEmpty());
    QCOMPARE(questions.size(), 2);
    QVERIFY(questions[1].contains("not saved"));
    QVERIFY(page.labelling());
    QVERIFY(page.clicks_unsaved());
    // Confirmed: stored, set back, the edits deleted with it.
    answer = true;
    QCOMPARE(page.SaveLabelling(), QString());
    QCOMPARE(questions.size(), 3);
    {
      session::SessionStore s(db_);
      QCOMPARE(s.GetTake(take_)->status, std::string("recorded"));
      QCOMPARE(s.EditsOf(take_).corrections, 0);
      QCOMPARE(s.EditsOf(take_).validations, 0);
      const session::MarkerLabel* r1 = Find(s.TakeLabels(take_), "ref1", 0);
      QVERIFY(r1);
      // Dragged back to the truth; the labelling before had it 5 widget px to the right.
      QVERIFY(std::abs(r1->x - truth_.at({"ref1", 0}).x()) <= 0.5 * ImagePerWidget(page) + 1e-9);
      QVERIFY(std::abs(Find(before, "ref1", 0)->x - r1->x) > 2);
    }
  }
};

}  // namespace artiface::gui

QTEST_MAIN(artiface::gui::LabelInitialTest)
#include "label_initial_test.moc"
