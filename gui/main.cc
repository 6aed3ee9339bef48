#include <QApplication>

#include "gui/main_window.h"

int main(int argc, char** argv) {
  QApplication app(argc, argv);
  QApplication::setApplicationName("Artiface Studio");
  QApplication::setOrganizationName("Artiface");
  artiface::gui::MainWindow w;
  w.show();
  return QApplication::exec();
}
