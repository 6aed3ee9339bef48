#include "gui/main_window.h"

#include <QCloseEvent>
#include <QFileInfo>
#include <QSettings>
#include <QStatusBar>
#include <QTabWidget>

#include "gui/calibrate_page.h"
#include "gui/label_page.h"
#include "gui/model_page.h"
#include "gui/record_page.h"

namespace artiface::gui {

MainWindow::MainWindow(QWidget* parent) : QMainWindow(parent) {
  setWindowTitle(tr("Artiface Studio"));
  tabs_ = new QTabWidget;
  record_page_ = new RecordPage;
  tabs_->addTab(record_page_, tr("Record"));
  calibrate_page_ = new CalibratePage;
  tabs_->addTab(calibrate_page_, tr("Calibrate"));
  label_page_ = new LabelPage;
  tabs_->addTab(label_page_, tr("Label and validate"));
  model_page_ = new ModelPage;
  tabs_->addTab(model_page_, tr("Model"));
  setCentralWidget(tabs_);
  statusBar()->showMessage(tr("Ready"));
  QSettings settings("Artiface", "Studio");
  if (!restoreGeometry(settings.value("window/geometry").toByteArray())) resize(1280, 800);
  tabs_->setCurrentIndex(
      std::clamp(settings.value("window/page", 0).toInt(), 0, tabs_->count() - 1));
  const QString last = settings.value("session/path").toString();
  if (!last.isEmpty() && QFileInfo::exists(last)) {
    const QString err = OpenSession(last);
    statusBar()->showMessage(err.isEmpty() ? tr("Reopened %1").arg(last) : err);
  }
  connect(record_page_, &RecordPage::TakeAdded, this, [this] {
    // A new take: the Label page lists it too.
    if (!session_.isEmpty())
      statusBar()->showMessage(
          tr("Session %1: %2").arg(session_, label_page_->OpenSession(session_)));
  });
}

QString MainWindow::OpenSession(const QString& path) {
  QString err = record_page_->OpenSession(path);
  if (!err.isEmpty()) return err;
  const QString msg = label_page_->OpenSession(path);
  calibrate_page_->SetSession(path);
  session_ = path;
  statusBar()->showMessage(tr("Session %1: %2").arg(path, msg));
  return {};
}

void MainWindow::SaveState() {
  QSettings settings("Artiface", "Studio");
  settings.setValue("window/geometry", saveGeometry());
  settings.setValue("window/page", tabs_->currentIndex());
  if (!session_.isEmpty()) settings.setValue("session/path", session_);
}

void MainWindow::closeEvent(QCloseEvent* event) {
  SaveState();
  QMainWindow::closeEvent(event);
}

}  // namespace artiface::gui
