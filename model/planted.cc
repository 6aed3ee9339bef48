#include "model/planted.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include <Eigen/Geometry>

namespace artiface::model {
namespace {

constexpr int kLips = 30, kSkin = 32;

struct Geometry {
  std::vector<std::string> names;
  std::vector<Eigen::Vector3d> points;
};

// Mean face: incisor, 16 outer and 14 inner lip points, 32 skin beads.
Geometry MeanGeometry() {
  Geometry g;
  g.names.push_back("incisor");
  g.points.emplace_back(-2.0, 0.0, -9.0);
  const double pi = std::numbers::pi;
  for (int k = 0; k < kLips; ++k) {
    const bool outer = k < 16;
    const int idx = outer ? k : k - 16;
    const int count = outer ? 16 : 14;
    const double t = 2 * pi * idx / count;  // 0 = left corner, pi/2 = upper middle
    const double w = outer ? 25.0 : 20.0, h = outer ? 11.0 : 4.0;
    const double y = w * std::cos(t), z = -5.0 + h * std::sin(t);
    const double x = (outer ? 12.0 : 9.0) - 6.0 * (y / 25.0) * (y / 25.0);
    char name[8];
    std::snprintf(name, sizeof name, "lip%02d", k + 1);
    g.names.push_back(name);
    g.points.emplace_back(x, y, z);
  }
  for (int k = 0; k < kSkin; ++k) {
    const int row = k / 8, col = k % 8;
    const double y = -52.0 + col * (104.0 / 7.0);
    const double z = 30.0 - row * 28.0 - (row == 1 ? 0.0 : 0.0);
    const double x = 8.0 - 0.012 * y * y - (row == 3 ? 15.0 : 0.0);
    char name[8];
    std::snprintf(name, sizeof name, "skin%02d", k + 1);
    g.names.push_back(name);
    g.points.emplace_back(x, y, z);
  }
  return g;
}

}  // namespace

std::vector<std::string> ReferenceCorpusItems() {
  std::vector<std::string> items{"i", "e", "E", "a", "O", "o", "u", "y", "2", "9"};
  for (const char* c : {"p", "t", "k", "f", "s", "S", "R", "l"})
    for (const char* v : {"a", "i", "u"}) items.push_back(std::string(v) + c + v);
  return items;
}

PlantedTable PlantedArticulation(const PlantedOptions& options) {
  const Geometry g = MeanGeometry();
  const int np = static_cast<int>(g.points.size());
  const int m = 3 * np;
  PlantedTable t;
  t.factor_names = {"jaw1", "lip1", "lip2", "lip3", "jaw2", "skin1"};
  const int f = static_cast<int>(t.factor_names.size());
  t.mean.resize(m);
  for (int p = 0; p < np; ++p) t.mean.segment<3>(3 * p) = g.points[static_cast<size_t>(p)];
  t.basis = Eigen::MatrixXd::Zero(m, f);
  const Eigen::Vector3d condyle(-85, 0, 15);
  for (int p = 0; p < np; ++p) {
    const Eigen::Vector3d x = g.points[static_cast<size_t>(p)];
    const std::string& name = g.names[static_cast<size_t>(p)];
    const bool incisor = name == "incisor", lip = name.starts_with("lip"), skin = name.starts_with("skin");
    const bool lower = x.z() < -5.0;
    // Weight of the jaw on this point: the incisor, the lower lip and the chin follow it.
    double w_jaw = incisor ? 1.0 : (lip ? (lower ? 0.9 : 0.15) : std::clamp((-x.z() + 10) / 60.0, 0.0, 1.0));
    if (skin && x.z() > 20) w_jaw = 0.0;
    // jaw1: rotation about the condyle axis (y): 1 unit = 0.1 rad.
    const Eigen::Vector3d rot = Eigen::Vector3d::UnitY().cross(x - condyle) * 0.1;
    t.basis.block<3, 1>(3 * p, 0) = w_jaw * rot;
    // jaw2: advance along x, 1 unit = 1.2 mm.
    t.basis.block<3, 1>(3 * p, 4) = w_jaw * Eigen::Vector3d(1.2, 0, 0.3);
    if (lip) {
      const double rel = x.y() / 25.0;
      // lip1: protrusion and rounding: forward, narrower.
      t.basis.block<3, 1>(3 * p, 1) = Eigen::Vector3d(3.0 * (1 - 0.5 * rel * rel), -2.5 * rel, 0.0);
      // lip2: opening: upper up, lower down.
      t.basis.block<3, 1>(3 * p, 2) = Eigen::Vector3d(0.3, 0, (x.z() > -5.0 ? 1.0 : -1.0) * 2.0 * (1 - 0.6 * rel * rel));
      // lip3: vertical motion of both lips.
      t.basis.block<3, 1>(3 * p, 3) = Eigen::Vector3d(-0.4, 0, 1.5);
    }
    if (skin) {
      const double near_mouth = std::exp(-(x.y() * x.y() + (x.z() + 5) * (x.z() + 5)) / (2 * 30.0 * 30.0));
      t.basis.block<3, 1>(3 * p, 1) = near_mouth * Eigen::Vector3d(1.2, -0.6 * x.y() / 40.0, 0);
      t.basis.block<3, 1>(3 * p, 2) = near_mouth * Eigen::Vector3d(0, 0, x.z() < -5 ? -0.5 : 0.3);
      // skin1: larynx and lower-face skin, strongest low on the face.
      t.basis.block<3, 1>(3 * p, 5) = std::clamp((-x.z() + 20) / 70.0, 0.0, 1.0) * Eigen::Vector3d(0.4, 0, 1.6);
    }
  }
  // Factor standard deviations give a variance structure like the reference study's.
  const Eigen::VectorXd sd = (Eigen::VectorXd(f) << 1.0, 1.0, 0.8, 0.55, 0.8, 0.7).finished();
  const std::vector<std::string> items = ReferenceCorpusItems();
  const int n = static_cast<int>(items.size()) * options.frames_per_item;
  std::mt19937 rng(options.seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  t.factors.resize(n, f);
  Observations& obs = t.obs;
  obs.source_name = "planted table (seed " + std::to_string(options.seed) + ")";
  obs.dim = 3;
  obs.point_names = g.names;
  obs.text_columns.push_back({"label", {}});
  obs.measure_names = {"JawHei", "JawAdv", "ProTop", "LipHei", "LipTop"};
  obs.coords.resize(n, m);
  obs.measures.resize(n, 5);
  int row = 0;
  for (size_t item = 0; item < items.size(); ++item) {
    Eigen::VectorXd base(f);
    for (int k = 0; k < f; ++k) base(k) = sd(k) * unit(rng);
    for (int fr = 0; fr < options.frames_per_item; ++fr, ++row) {
      Eigen::VectorXd fac = base;
      if (options.frames_per_item > 1)
        for (int k = 0; k < f; ++k) fac(k) += 0.05 * sd(k) * unit(rng);
      t.factors.row(row) = fac.transpose();
      Eigen::VectorXd x = t.mean + t.basis * fac;
      for (int c = 0; c < m; ++c) x(c) += options.noise_mm * unit(rng);
      obs.coords.row(row) = x.transpose();
      obs.ids.push_back(options.frames_per_item > 1 ? items[item] + "#" + std::to_string(fr + 1) : items[item]);
      obs.text_columns[0].second.push_back(items[item]);
      const int inc = 0, upper_outer = 1 + 4, upper_inner = 1 + 16 + 3, lower_inner = 1 + 16 + 10;
      obs.measures(row, 0) = x(3 * inc + 2);
      obs.measures(row, 1) = x(3 * inc + 0);
      obs.measures(row, 2) = x(3 * upper_outer + 0);
      obs.measures(row, 3) = x(3 * upper_inner + 2) - x(3 * lower_inner + 2);
      obs.measures(row, 4) = x(3 * upper_outer + 2);
    }
  }
  return t;
}

}  // namespace artiface::model
