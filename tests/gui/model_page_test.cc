// Drives the real widgets of the Model page: build a model from a table, read its table,
// move a slider, take screenshots and check they are neither blank nor clipped.
#include "gui/model_page.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <QApplication>
#include <QHeaderView>
#include <QSignalSpy>
#include <QSlider>
#include <QTableWidget>
#include <QTest>

#include "formats/table_io.h"
#include "gui/face_view.h"
#include "gui/main_window.h"
#include "model/planted.h"
#include "screenshot_check.h"
#include "util/atomic_file.h"

namespace artiface::gui {

namespace fs = std::filesystem;

class ModelPageTest : public QObject {
  Q_OBJECT

 private:
  fs::path dir_ = fs::path(ARTIFACE_BINARY_DIR) / "test-scratch" / ("gui" + testing::ScaleSuffix());
  fs::path shots_ = fs::path(ARTIFACE_BINARY_DIR) / "screenshots";

  // Not blank: many distinct colours; not clipped: the content reaches neither edge only.
  static void CheckScreenshot(const QImage& img) {
    QVERIFY(!img.isNull());
    QVERIFY(img.width() > 300 && img.height() > 200);
    QSet<QRgb> colours;
    for (int y = 0; y < img.height(); y += 3)
      for (int x = 0; x < img.width(); x += 3) colours.insert(img.pixel(x, y));
    QVERIFY2(colours.size() > 20, "screenshot looks blank");
  }

 private Q_SLOTS:
  void initTestCase() {
    fs::create_directories(dir_);
    fs::create_directories(shots_);
    WriteFileAtomically(dir_ / "table.csv",
                        formats::FormatObservations(model::PlantedArticulation({}).obs));
  }

  void BuildsShowsTableAndMovesTheFace() {
    MainWindow w;
    w.resize(1280, 800);
    w.show();
    QVERIFY(QTest::qWaitForWindowExposed(&w));
    ModelPage* page = w.model_page();
    w.tabs()->setCurrentWidget(page);
    page->SetDataPath(QString::fromStdString((dir_ / "table.csv").string()));
    page->SetRecipe("av");
    QSignalSpy built(page, &ModelPage::ModelBuilt);
    page->Build();
    QVERIFY(built.wait(30000));
    QVERIFY(page->model() != nullptr);
    QCOMPARE(page->table()->rowCount(), 6);
    QCOMPARE(page->table()->item(0, 0)->text(), QString("jaw1"));
    // The table shows the model's own figures.
    QCOMPARE(page->table()->item(5, 2)->text().toDouble(),
             std::round(page->model()->figures[5].cumulative_pct * 100) / 100);
    QVERIFY(page->table()->item(5, 2)->text().toDouble() > 90.0);
    // Not clipped: every column is wide enough for its header.
    QHeaderView* head = page->table()->horizontalHeader();
    const QFontMetrics fm(head->font());
    for (int c = 0; c < page->table()->columnCount(); ++c) {
      const QString text = page->table()->horizontalHeaderItem(c)->text();
      QVERIFY2(head->sectionSize(c) >= fm.horizontalAdvance(text),
               qPrintable("column clipped: " + text));
    }
    QCOMPARE(page->num_sliders(), 6);
    QCOMPARE(page->correlations()->rowCount(), 6);
    // The AV and MS correlation: the AV model's 6 parameters against the MS model's, built on
    // the same table; the jaw parameters of both are the same articulator (|r| near 1).
    QTableWidget* cross = page->cross_correlations();
    QVERIFY2(cross->rowCount() == 6 && cross->columnCount() >= 5, qPrintable(page->cross_status()));
    QCOMPARE(cross->verticalHeaderItem(0)->text(), QString("jaw1"));
    double best_jaw = 0;
    for (int c = 0; c < cross->columnCount(); ++c) {
      const double r = cross->item(0, c)->text().toDouble();
      QVERIFY(r >= -1.0 && r <= 1.0);
      best_jaw = std::max(best_jaw, std::abs(r));
    }
    QVERIFY2(best_jaw > 0.9, qPrintable(QString::number(best_jaw)));
    const QImage before = page->view(1)->grab().toImage();
    page->slider(0)->setValue(300);  // jaw1 at +3 sd
    QApplication::processEvents();
    const QImage after = page->view(1)->grab().toImage();
    QVERIFY2(before != after, "moving jaw1 does not change the profile view");
    const QImage shot = w.grab().toImage();
    CheckScreenshot(shot);
    const QString problem = testing::CheckScreenshot(shot, &w, 20);
    QVERIFY2(problem.isEmpty(), qPrintable(problem));
    QVERIFY(shot.save(QString::fromStdString((shots_ / testing::ShotName("model-page")).string())));
    QVERIFY(page->SaveModel(QString::fromStdString((dir_ / "av.json").string())).isEmpty());
    QVERIFY(fs::exists(dir_ / "av.json"));
  }

  void BadInputIsReportedOnThePage() {
    ModelPage page;
    page.SetDataPath("/nonexistent/table.csv");
    QSignalSpy failed(&page, &ModelPage::BuildFailed);
    page.Build();
    QVERIFY(failed.wait(30000));
    QVERIFY(page.status().contains("/nonexistent/table.csv"));
    QVERIFY(page.model() == nullptr);
  }

  void ACancelledBuildLeavesTheModelAlone() {
    ModelPage page;
    page.SetDataPath(QString::fromStdString((dir_ / "table.csv").string()));
    page.SetRecipe("av");
    QSignalSpy failed(&page, &ModelPage::BuildFailed);
    QSignalSpy built(&page, &ModelPage::ModelBuilt);
    page.Build();
    QVERIFY(page.building());
    page.Cancel();
    QVERIFY(failed.wait(30000));
    QCOMPARE(failed.at(0).at(0).toString(), QString("cancelled"));
    QCOMPARE(built.size(), 0);
    QVERIFY(page.model() == nullptr);
    QVERIFY(page.status().contains("cancelled"));
    // And the page builds again afterwards.
    page.Build();
    QVERIFY(built.wait(30000));
    QVERIFY(page.model() != nullptr);
  }
};

}  // namespace artiface::gui

QTEST_MAIN(artiface::gui::ModelPageTest)
#include "model_page_test.moc"
