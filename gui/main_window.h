// Artiface Studio's main window: one page per step of a session.
#pragma once

#include <QMainWindow>

class QTabWidget;

namespace artiface::gui {

class LabelPage;
class ModelPage;

class MainWindow : public QMainWindow {
  Q_OBJECT

 public:
  explicit MainWindow(QWidget* parent = nullptr);
  ModelPage* model_page() const { return model_page_; }
  LabelPage* label_page() const { return label_page_; }
  QTabWidget* tabs() const { return tabs_; }

 protected:
  void closeEvent(QCloseEvent* event) override;

 private:
  QTabWidget* tabs_;
  ModelPage* model_page_;
  LabelPage* label_page_;
};

}  // namespace artiface::gui
