#include "gui/main_window.h"

#include <QCloseEvent>
#include <QLabel>
#include <QSettings>
#include <QStatusBar>
#include <QTabWidget>

#include "gui/label_page.h"
#include "gui/model_page.h"

namespace artiface::gui {
namespace {

// A page whose work is not built yet says so plainly, and what to use meanwhile.
QWidget* NotYet(const QString& what, const QString& meanwhile) {
  auto* l = new QLabel(QStringLiteral("<h3>%1</h3><p>%2</p>").arg(what, meanwhile));
  l->setWordWrap(true);
  l->setAlignment(Qt::AlignTop | Qt::AlignLeft);
  l->setMargin(24);
  return l;
}

}  // namespace

MainWindow::MainWindow(QWidget* parent) : QMainWindow(parent) {
  setWindowTitle(tr("Artiface Studio"));
  tabs_ = new QTabWidget;
  tabs_->addTab(NotYet(tr("Record: not available yet"),
                       tr("Live capture and recording from the Studio come with the capture issue. Meanwhile "
                          "<code>artiface synth session</code> renders a synthetic session.")),
                tr("Record"));
  tabs_->addTab(NotYet(tr("Calibrate: not available yet"),
                       tr("Use <code>artiface calibrate</code> on the command line meanwhile.")),
                tr("Calibrate"));
  label_page_ = new LabelPage;
  tabs_->addTab(label_page_, tr("Label and validate"));
  model_page_ = new ModelPage;
  tabs_->addTab(model_page_, tr("Model"));
  setCentralWidget(tabs_);
  statusBar()->showMessage(tr("Ready"));
  QSettings settings("Artiface", "Studio");
  if (!restoreGeometry(settings.value("window/geometry").toByteArray())) resize(1280, 800);
  tabs_->setCurrentIndex(settings.value("window/page", 3).toInt());
}

void MainWindow::closeEvent(QCloseEvent* event) {
  QSettings settings("Artiface", "Studio");
  settings.setValue("window/geometry", saveGeometry());
  settings.setValue("window/page", tabs_->currentIndex());
  QMainWindow::closeEvent(event);
}

}  // namespace artiface::gui
