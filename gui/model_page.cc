#include "gui/model_page.h"

#include <exception>

#include <QComboBox>
#include <QFileDialog>
#include <QGridLayout>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QSlider>
#include <QSplitter>
#include <QTableWidget>
#include <QVBoxLayout>
#include <QtConcurrent/QtConcurrent>

#include "formats/model_inputs.h"
#include "formats/model_io.h"
#include "gui/face_view.h"
#include "model/nomogram.h"
#include "model/transform.h"
#include "report/plots.h"

namespace artiface::gui {

ModelPage::ModelPage(QWidget* parent) : QWidget(parent) {
  auto* top = new QVBoxLayout(this);
  auto* inputs = new QHBoxLayout;
  data_path_ = new QLineEdit;
  data_path_->setPlaceholderText(tr("observation table (CSV)"));
  auto* browse = new QPushButton(tr("Table..."));
  recipe_ = new QComboBox;
  recipe_->addItems({"av", "ms", tr("recipe file")});
  recipe_file_ = new QLineEdit;
  recipe_file_->setPlaceholderText(tr("recipe file (JSON)"));
  recipe_file_->setEnabled(false);
  build_ = new QPushButton(tr("Build"));
  inputs->addWidget(new QLabel(tr("Data")));
  inputs->addWidget(data_path_, 3);
  inputs->addWidget(browse);
  inputs->addWidget(new QLabel(tr("Recipe")));
  inputs->addWidget(recipe_);
  inputs->addWidget(recipe_file_, 2);
  inputs->addWidget(build_);
  cancel_ = new QPushButton(tr("Cancel"));
  cancel_->setEnabled(false);
  inputs->addWidget(cancel_);
  top->addLayout(inputs);

  progress_ = new QProgressBar;
  progress_->setRange(0, 1);
  progress_->setValue(0);
  progress_->setTextVisible(false);
  progress_->setMaximumHeight(8);
  status_ = new QLabel(tr("Choose a table and a recipe, then Build."));
  status_->setWordWrap(true);
  top->addWidget(progress_);
  top->addWidget(status_);

  auto* split = new QSplitter(Qt::Horizontal);
  auto* left = new QWidget;
  auto* left_layout = new QVBoxLayout(left);
  table_ = new QTableWidget(0, 5);
  table_->setHorizontalHeaderLabels(
      {tr("step"), tr("variance %"), tr("cumulative %"), tr("RMS"), tr("point dist")});
  table_->verticalHeader()->setVisible(false);
  table_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  table_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  table_->horizontalHeader()->setStretchLastSection(true);
  corr_ = new QTableWidget(0, 0);
  corr_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  corr_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  left_layout->addWidget(new QLabel(tr("Variance explained and RMS (Table 1)")));
  left_layout->addWidget(table_, 2);
  left_layout->addWidget(new QLabel(tr("Correlations between parameters")));
  left_layout->addWidget(corr_, 1);
  cross_corr_ = new QTableWidget(0, 0);
  cross_corr_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  cross_corr_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  cross_label_ = new QLabel(tr("AV and MS correlation"));
  cross_label_->setWordWrap(true);
  left_layout->addWidget(cross_label_);
  left_layout->addWidget(cross_corr_, 1);
  auto* exports = new QHBoxLayout;
  auto* save_model = new QPushButton(tr("Save model..."));
  auto* save_plots = new QPushButton(tr("Save plots..."));
  exports->addWidget(save_model);
  exports->addWidget(save_plots);
  left_layout->addLayout(exports);
  split->addWidget(left);

  auto* right = new QWidget;
  auto* right_layout = new QVBoxLayout(right);
  views_box_ = new QWidget;
  auto* views_layout = new QHBoxLayout(views_box_);
  for (int k = 0; k < 2; ++k) {
    auto* v = new FaceView;
    views_.push_back(v);
    views_layout->addWidget(v);
  }
  right_layout->addWidget(views_box_, 3);
  slider_box_ = new QWidget;
  slider_grid_ = new QGridLayout(slider_box_);
  right_layout->addWidget(new QLabel(tr("Parameters (standard deviations)")));
  right_layout->addWidget(slider_box_, 1);
  split->addWidget(right);
  split->setStretchFactor(0, 2);
  split->setStretchFactor(1, 3);
  split->setSizes({500, 780});
  top->addWidget(split, 1);

  connect(browse, &QPushButton::clicked, this, [this] {
    const QString f =
        QFileDialog::getOpenFileName(this, tr("Observation table"), {}, tr("CSV (*.csv)"));
    if (!f.isEmpty()) data_path_->setText(f);
  });
  connect(recipe_, &QComboBox::currentIndexChanged, this,
          [this](int i) { recipe_file_->setEnabled(i == 2); });
  connect(build_, &QPushButton::clicked, this, &ModelPage::Build);
  connect(cancel_, &QPushButton::clicked, this, &ModelPage::Cancel);
  connect(&watcher_, &QFutureWatcher<BuildResult>::finished, this, &ModelPage::OnBuilt);
  connect(save_model, &QPushButton::clicked, this, [this] {
    const QString f =
        QFileDialog::getSaveFileName(this, tr("Save model"), {}, tr("Model (*.json)"));
    if (!f.isEmpty()) {
      const QString err = SaveModel(f);
      status_->setText(err.isEmpty() ? tr("Saved %1").arg(f) : err);
    }
  });
  connect(save_plots, &QPushButton::clicked, this, [this] {
    const QString d = QFileDialog::getExistingDirectory(this, tr("Folder for the plots"));
    if (!d.isEmpty()) {
      const QString err = SavePlots(d);
      status_->setText(err.isEmpty() ? tr("Plots written to %1").arg(d) : err);
    }
  });
}

ModelPage::~ModelPage() { watcher_.waitForFinished(); }

void ModelPage::SetDataPath(const QString& path) { data_path_->setText(path); }

void ModelPage::SetRecipe(const QString& recipe) {
  const int i = recipe_->findText(recipe);
  if (i >= 0 && i < 2) {
    recipe_->setCurrentIndex(i);
  } else {
    recipe_->setCurrentIndex(2);
    recipe_file_->setText(recipe);
  }
}

bool ModelPage::building() const { return building_; }
QString ModelPage::cross_status() const { return cross_label_->text(); }

QString ModelPage::status() const { return status_->text(); }

void ModelPage::Build() {
  if (building()) return;
  const std::string table_path = data_path_->text().toStdString();
  const std::string recipe = recipe_->currentIndex() == 2 ? recipe_file_->text().toStdString()
                                                          : recipe_->currentText().toStdString();
  build_->setEnabled(false);
  cancel_->setEnabled(true);
  cancelled_ = false;
  building_ = true;
  progress_->setRange(0, 0);  // busy
  status_->setText(tr("Building..."));
  // The work runs on a pool thread; nothing it throws reaches the event loop.
  watcher_.setFuture(QtConcurrent::run([table_path, recipe]() -> BuildResult {
    BuildResult r;
    try {
      const formats::ModelInputs in = formats::LoadModelInputs(table_path, recipe);
      r.model = std::make_shared<model::LinearModel>(model::BuildModel(in.obs, in.recipe.recipe));
      // 3D tables of the station are in mm unless a file says otherwise.
      r.model->unit = in.unit.empty() ? (in.obs.dim == 3 ? "mm" : "") : in.unit;
      // The AV and MS models of the same table, and how their parameters correlate.
      if (recipe == "av" || recipe == "ms") {
        try {
          const formats::ModelInputs other =
              formats::LoadModelInputs(table_path, recipe == "av" ? "ms" : "av");
          r.other = std::make_shared<model::LinearModel>(
              model::BuildModel(other.obs, other.recipe.recipe));
          r.cross = model::FitTransform(*r.model, *r.other, in.obs).correlations;
        } catch (const std::exception& e) {
          r.other.reset();
          r.other_error = e.what();
        }
      }
    } catch (const std::exception& e) {
      r.error = e.what();
    }
    return r;
  }));
}

void ModelPage::Cancel() {
  if (!building()) return;
  cancelled_ = true;
  cancel_->setEnabled(false);
  status_->setText(tr("Cancelling..."));
}

void ModelPage::OnBuilt() {
  BuildResult r = watcher_.result();
  building_ = false;
  build_->setEnabled(true);
  cancel_->setEnabled(false);
  progress_->setRange(0, 1);
  progress_->setValue(1);
  if (cancelled_) {
    cancelled_ = false;
    status_->setText(tr("Build cancelled; the model shown is unchanged"));
    Q_EMIT BuildFailed(QStringLiteral("cancelled"));
    return;
  }
  if (!r.model) {
    status_->setText(tr("Could not build the model: %1").arg(QString::fromStdString(r.error)));
    Q_EMIT BuildFailed(QString::fromStdString(r.error));
    return;
  }
  model_ = std::move(r.model);
  ShowModel();
  cross_corr_->clear();
  if (r.other && r.cross.rows() == model_->num_params() &&
      r.cross.cols() == r.other->num_params()) {
    QStringList rows, cols;
    for (const auto& p : model_->params) rows << QString::fromStdString(p.name);
    for (const auto& p : r.other->params) cols << QString::fromStdString(p.name);
    cross_corr_->setRowCount(static_cast<int>(r.cross.rows()));
    cross_corr_->setColumnCount(static_cast<int>(r.cross.cols()));
    cross_corr_->setVerticalHeaderLabels(rows);
    cross_corr_->setHorizontalHeaderLabels(cols);
    for (int a = 0; a < r.cross.rows(); ++a)
      for (int b = 0; b < r.cross.cols(); ++b)
        cross_corr_->setItem(a, b, new QTableWidgetItem(QString::number(r.cross(a, b), 'f', 2)));
    cross_label_->setText(tr("AV and MS correlation: this model's parameters (rows) against the "
                             "'%1' model's (columns), same table")
                              .arg(QString::fromStdString(r.other->recipe_name)));
  } else {
    cross_corr_->setRowCount(0);
    cross_corr_->setColumnCount(0);
    cross_label_->setText(r.other_error.empty()
                              ? tr("AV and MS correlation: with the built-in recipes only")
                              : tr("AV and MS correlation: the other model does not build: %1")
                                    .arg(QString::fromStdString(r.other_error)));
  }
  const auto& last = model_->figures.back();
  status_->setText(tr("Model '%1': %2 observations, %3 parameters, %4 % of the variance, RMS %5 %6")
                       .arg(QString::fromStdString(model_->recipe_name))
                       .arg(model_->train_ids.size())
                       .arg(model_->num_params())
                       .arg(last.cumulative_pct, 0, 'f', 1)
                       .arg(last.cumulative_rms, 0, 'f', 3)
                       .arg(QString::fromStdString(model_->unit)));
  Q_EMIT ModelBuilt();
}

void ModelPage::ShowModel() {
  const model::LinearModel& m = *model_;
  table_->setRowCount(m.num_params());
  for (int q = 0; q < m.num_params(); ++q) {
    const auto& f = m.figures[static_cast<size_t>(q)];
    const QString cells[5] = {
        QString::fromStdString(f.param), QString::number(f.variance_pct, 'f', 2),
        QString::number(f.cumulative_pct, 'f', 2), QString::number(f.cumulative_rms, 'f', 4),
        QString::number(f.cumulative_rms_point, 'f', 4)};
    for (int c = 0; c < 5; ++c) {
      auto* item = new QTableWidgetItem(cells[c]);
      if (c > 0) item->setTextAlignment(Qt::AlignRight | Qt::AlignVCenter);
      table_->setItem(q, c, item);
    }
  }
  const Eigen::MatrixXd corr = model::Correlations(m.train_params, m.train_params);
  QStringList names;
  for (const auto& p : m.params) names << QString::fromStdString(p.name);
  corr_->setRowCount(m.num_params());
  corr_->setColumnCount(m.num_params());
  corr_->setHorizontalHeaderLabels(names);
  corr_->setVerticalHeaderLabels(names);
  for (int a = 0; a < m.num_params(); ++a)
    for (int b = 0; b < m.num_params(); ++b)
      corr_->setItem(a, b, new QTableWidgetItem(QString::number(corr(a, b), 'f', 2)));

  // Sliders, one per parameter.
  for (QSlider* s : sliders_) delete s;
  for (QLabel* l : slider_labels_) delete l;
  sliders_.clear();
  slider_labels_.clear();
  for (int q = 0; q < m.num_params(); ++q) {
    auto* label = new QLabel(names[q] + " 0.0");
    auto* s = new QSlider(Qt::Horizontal);
    s->setRange(-300, 300);  // hundredths of a standard deviation
    s->setValue(0);
    connect(s, &QSlider::valueChanged, this, &ModelPage::OnSlider);
    slider_grid_->addWidget(label, q, 0);
    slider_grid_->addWidget(s, q, 1);
    sliders_.push_back(s);
    slider_labels_.push_back(label);
  }
  const auto projections = model::ProjectionsFor(m.dim);
  for (size_t k = 0; k < views_.size(); ++k) {
    views_[k]->setVisible(k < projections.size());
    if (k < projections.size()) views_[k]->SetModel(model_.get(), projections[k]);
  }
}

void ModelPage::OnSlider() {
  if (!model_) return;
  Eigen::VectorXd p(model_->num_params());
  for (int q = 0; q < model_->num_params(); ++q) {
    const double v = sliders_[static_cast<size_t>(q)]->value() / 100.0;
    p(q) = v * model_->params[static_cast<size_t>(q)].sd;
    slider_labels_[static_cast<size_t>(q)]->setText(
        QString::fromStdString(model_->params[static_cast<size_t>(q)].name) +
        QString(" %1").arg(v, 0, 'f', 2));
  }
  const Eigen::VectorXd x = model_->Synthesize(p);
  for (FaceView* v : views_) v->SetConfiguration(x);
}

QString ModelPage::SaveModel(const QString& path) {
  if (!model_) return tr("No model to save: build one first.");
  try {
    formats::SaveModel(*model_, path.toStdString());
  } catch (const std::exception& e) {
    return QString::fromStdString(e.what());
  }
  return {};
}

QString ModelPage::SavePlots(const QString& dir) {
  if (!model_) return tr("No model to plot: build one first.");
  try {
    report::WriteModelPlots(*model_, dir.toStdString(), true, true);
  } catch (const std::exception& e) {
    return QString::fromStdString(e.what());
  }
  return {};
}

}  // namespace artiface::gui
