// Artiface Studio's main window: one page per step of a session. It remembers its geometry,
// its page and the last session (QSettings "Artiface"/"Studio") and opens that session again.
#pragma once

#include <QMainWindow>

class QTabWidget;

namespace artiface::gui {

class CalibratePage;
class LabelPage;
class ModelPage;
class RecordPage;

class MainWindow : public QMainWindow {
  Q_OBJECT

 public:
  explicit MainWindow(QWidget* parent = nullptr);
  RecordPage* record_page() const { return record_page_; }
  CalibratePage* calibrate_page() const { return calibrate_page_; }
  ModelPage* model_page() const { return model_page_; }
  LabelPage* label_page() const { return label_page_; }
  QTabWidget* tabs() const { return tabs_; }
  /// Opens a session on every page that uses one; error or empty.
  QString OpenSession(const QString& path);
  /// Writes the window's state to QSettings (also done on close).
  void SaveState();

 protected:
  void closeEvent(QCloseEvent* event) override;

 private:
  QTabWidget* tabs_;
  RecordPage* record_page_;
  CalibratePage* calibrate_page_;
  LabelPage* label_page_;
  ModelPage* model_page_;
  QString session_;
};

}  // namespace artiface::gui
