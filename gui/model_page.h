// The Model page: choose a table and a recipe, build the model off the GUI thread, read its
// Table 1 and correlations, move each parameter with a slider and see the face in both
// projections, export the model and its plots.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <QFutureWatcher>
#include <QWidget>

#include "model/linear_model.h"

class QComboBox;
class QLabel;
class QLineEdit;
class QProgressBar;
class QPushButton;
class QSlider;
class QTableWidget;
class QGridLayout;

namespace artiface::gui {

class FaceView;

class ModelPage : public QWidget {
  Q_OBJECT

 public:
  explicit ModelPage(QWidget* parent = nullptr);
  ~ModelPage() override;

  void SetDataPath(const QString& path);
  /// "av", "ms" or the path of a recipe file.
  void SetRecipe(const QString& recipe);
  /// Starts building in the background; ModelBuilt or BuildFailed follows.
  void Build();
  /// From Build() until its result has been handled (ModelBuilt or BuildFailed emitted).
  bool building() const;
  /// Abandons the build under way: its result is discarded when it arrives (the model core
  /// has no cancellation point; a build takes about a second), BuildFailed("cancelled").
  void Cancel();

  const model::LinearModel* model() const { return model_.get(); }
  QTableWidget* table() const { return table_; }
  QTableWidget* correlations() const { return corr_; }
  /// With the built-in recipes: the correlations between this model's parameters (rows) and
  /// the other built-in model's (AV and MS, columns), built on the same table.
  QTableWidget* cross_correlations() const { return cross_corr_; }
  QString cross_status() const;
  int num_sliders() const { return static_cast<int>(sliders_.size()); }
  QSlider* slider(int k) const { return sliders_.at(static_cast<size_t>(k)); }
  FaceView* view(int k) const { return views_.at(static_cast<size_t>(k)); }
  QString status() const;

  /// Writes the model file; returns an error message or empty. \context GUI thread
  QString SaveModel(const QString& path);
  /// Writes nomograms and ellipses (PNG, SVG, CSV) into a folder; error message or empty.
  QString SavePlots(const QString& dir);

 Q_SIGNALS:
  void ModelBuilt();
  void BuildFailed(const QString& message);

 private:
  struct BuildResult {
    std::shared_ptr<model::LinearModel> model;
    std::string error;
    // The other built-in recipe ("ms" for "av" and back) on the same table, if it builds.
    std::shared_ptr<model::LinearModel> other;
    Eigen::MatrixXd cross;  // this model's parameters x the other's (Pearson)
    std::string other_error;
  };
  void OnBuilt();
  void ShowModel();
  void OnSlider();

  QLineEdit* data_path_;
  QComboBox* recipe_;
  QLineEdit* recipe_file_;
  QPushButton* build_;
  QPushButton* cancel_;
  bool cancelled_ = false;
  bool building_ = false;  // from Build() until its result is handled (OnBuilt)
  QProgressBar* progress_;
  QLabel* status_;
  QTableWidget* table_;
  QTableWidget* corr_;
  QTableWidget* cross_corr_;
  QLabel* cross_label_;
  QGridLayout* slider_grid_;
  QWidget* slider_box_;
  std::vector<QSlider*> sliders_;
  std::vector<QLabel*> slider_labels_;
  std::vector<FaceView*> views_;
  QWidget* views_box_;
  QFutureWatcher<BuildResult> watcher_;
  std::shared_ptr<model::LinearModel> model_;
};

}  // namespace artiface::gui
