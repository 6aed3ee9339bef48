// Draws one configuration of a model's points in one projection (front or profile), with
// the model's mean shape faint behind it.
#pragma once

#include <Eigen/Core>
#include <QWidget>

#include "model/linear_model.h"
#include "model/nomogram.h"

namespace artiface::gui {

class FaceView : public QWidget {
  Q_OBJECT

 public:
  explicit FaceView(QWidget* parent = nullptr);

  /// Shows `config` (the model's coordinates) in `projection`; the model is borrowed and
  /// must outlive the view or be replaced with SetModel.
  void SetModel(const model::LinearModel* m, model::Projection projection);
  void SetConfiguration(const Eigen::VectorXd& config);

  QSize sizeHint() const override { return {320, 320}; }

 protected:
  void paintEvent(QPaintEvent* event) override;

 private:
  void UpdateBounds();

  const model::LinearModel* model_ = nullptr;
  model::Projection projection_;
  Eigen::VectorXd config_;
  double lo_x_ = 0, hi_x_ = 1, lo_y_ = 0, hi_y_ = 1;
};

}  // namespace artiface::gui
