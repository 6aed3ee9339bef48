#include "gui/face_view.h"

#include <QPainter>

#include <algorithm>
#include <cmath>

namespace artiface::gui {

FaceView::FaceView(QWidget* parent) : QWidget(parent) {
  setMinimumSize(200, 200);
  setAutoFillBackground(true);
  QPalette pal = palette();
  pal.setColor(QPalette::Window, Qt::white);
  setPalette(pal);
}

void FaceView::SetModel(const model::LinearModel* m, model::Projection projection) {
  model_ = m;
  projection_ = std::move(projection);
  config_ = m ? m->mean : Eigen::VectorXd();
  UpdateBounds();
  update();
}

void FaceView::SetConfiguration(const Eigen::VectorXd& config) {
  config_ = config;
  update();
}

void FaceView::UpdateBounds() {
  if (!model_) return;
  // Bounds of the mean +- 3 sd of every parameter, so that sliding never leaves the view.
  lo_x_ = lo_y_ = std::numeric_limits<double>::infinity();
  hi_x_ = hi_y_ = -lo_x_;
  for (const auto& nm : model::Nomograms(*model_, -3, 3, 3))
    for (const Eigen::VectorXd& c : nm.configurations)
      for (int p = 0; p < model_->num_points(); ++p) {
        const double x = c(p * model_->dim + projection_.horizontal), y = c(p * model_->dim + projection_.vertical);
        if (!std::isfinite(x) || !std::isfinite(y)) continue;
        lo_x_ = std::min(lo_x_, x), hi_x_ = std::max(hi_x_, x);
        lo_y_ = std::min(lo_y_, y), hi_y_ = std::max(hi_y_, y);
      }
  if (!std::isfinite(lo_x_)) lo_x_ = lo_y_ = 0, hi_x_ = hi_y_ = 1;
}

void FaceView::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.setRenderHint(QPainter::Antialiasing);
  p.setPen(QColor(120, 120, 120));
  p.drawText(QRect(6, 4, width() - 12, 20), Qt::AlignLeft, QString::fromStdString(projection_.name));
  if (!model_ || config_.size() != model_->num_coords()) {
    p.drawText(rect(), Qt::AlignCenter, tr("no model"));
    return;
  }
  const double span = std::max({hi_x_ - lo_x_, hi_y_ - lo_y_, 1e-9});
  const double scale = (std::min(width(), height()) - 40) / span;
  const double cx = (lo_x_ + hi_x_) / 2, cy = (lo_y_ + hi_y_) / 2;
  auto map = [&](double x, double y) { return QPointF(width() / 2.0 + (x - cx) * scale, height() / 2.0 + 10 - (y - cy) * scale); };
  const double r = std::max(1.5, 0.006 * std::min(width(), height()));
  for (int pass = 0; pass < 2; ++pass) {
    const Eigen::VectorXd& c = pass == 0 ? model_->mean : config_;
    p.setPen(Qt::NoPen);
    p.setBrush(pass == 0 ? QColor(200, 200, 200) : QColor(30, 80, 200));
    for (int k = 0; k < model_->num_points(); ++k) {
      const double x = c(k * model_->dim + projection_.horizontal), y = c(k * model_->dim + projection_.vertical);
      if (std::isfinite(x) && std::isfinite(y)) p.drawEllipse(map(x, y), r, r);
    }
  }
}

}  // namespace artiface::gui
