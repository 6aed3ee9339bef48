#include "report/plots.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "formats/csv.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::report {
namespace {

constexpr int kTitlePx = 56;
constexpr int kPanelTitlePx = 22;
constexpr int kMarginPx = 12;

std::array<unsigned char, 3> Diverging(double t) {  // t in [0, 1]: blue -> grey -> red
  const double a = std::clamp(t, 0.0, 1.0);
  if (a < 0.5) {
    const double u = a / 0.5;
    return {static_cast<unsigned char>(30 + 130 * u), static_cast<unsigned char>(80 + 80 * u),
            static_cast<unsigned char>(200 - 40 * u)};
  }
  const double u = (a - 0.5) / 0.5;
  return {static_cast<unsigned char>(160 + 60 * u), static_cast<unsigned char>(160 - 120 * u),
          static_cast<unsigned char>(160 - 130 * u)};
}

Eigen::Vector2d Project2(const Eigen::VectorXd& x, int point, int dim, const model::Projection& p) {
  return {x(point * dim + p.horizontal), x(point * dim + p.vertical)};
}

// Splits a configuration's points into dot strokes, one per valid point set.
Figure::Stroke Dots(const model::LinearModel& m, const Eigen::VectorXd& x, const model::Projection& p,
                    std::array<unsigned char, 3> rgb, double w) {
  Figure::Stroke s;
  s.dots = true;
  s.rgb = rgb;
  s.width_px = w;
  for (int pt = 0; pt < m.num_points(); ++pt) {
    const Eigen::Vector2d v = Project2(x, pt, m.dim, p);
    if (v.allFinite()) s.points.push_back(v);
  }
  return s;
}

struct Layout {
  double scale = 1, x0 = 0, y0 = 0;  // data -> panel pixels
  int width = 0, height = 0, rows = 0, cols = 0, panel_h = 0;
};

Layout Arrange(const Figure& fig) {
  double lo_x = std::numeric_limits<double>::infinity(), lo_y = lo_x, hi_x = -lo_x, hi_y = -lo_x;
  for (const auto& panel : fig.panels)
    for (const auto& s : panel.strokes)
      for (const auto& p : s.points) {
        lo_x = std::min(lo_x, p.x());
        hi_x = std::max(hi_x, p.x());
        lo_y = std::min(lo_y, p.y());
        hi_y = std::max(hi_y, p.y());
      }
  if (!std::isfinite(lo_x)) lo_x = lo_y = 0, hi_x = hi_y = 1;
  Layout l;
  l.cols = std::max(1, std::min(fig.columns, static_cast<int>(fig.panels.size())));
  l.rows = (static_cast<int>(fig.panels.size()) + l.cols - 1) / l.cols;
  const double span = std::max({hi_x - lo_x, hi_y - lo_y, 1e-12});
  const int inner = fig.panel_px - 2 * kMarginPx;
  l.scale = inner / span;
  l.x0 = (lo_x + hi_x) / 2;
  l.y0 = (lo_y + hi_y) / 2;
  l.panel_h = fig.panel_px + kPanelTitlePx;
  l.width = l.cols * fig.panel_px;
  l.height = kTitlePx + l.rows * l.panel_h;
  return l;
}

Eigen::Vector2d ToPixels(const Figure& fig, const Layout& l, int panel, const Eigen::Vector2d& p) {
  const int col = panel % l.cols, row = panel / l.cols;
  const double cx = col * fig.panel_px + fig.panel_px / 2.0;
  const double cy = kTitlePx + row * l.panel_h + kPanelTitlePx + fig.panel_px / 2.0;
  return {cx + (p.x() - l.x0) * l.scale, cy - (p.y() - l.y0) * l.scale};  // data y up
}

std::string Hex(std::array<unsigned char, 3> c) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", c[0], c[1], c[2]);
  return buf;
}

std::string XmlEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else o += c;
  }
  return o;
}

}  // namespace

Figure NomogramFigure(const model::LinearModel& m, const model::Projection& proj) {
  Figure fig;
  fig.title = "Nomograms of '" + m.recipe_name + "' (" + proj.name + " view)";
  fig.caption = "each parameter from -3 (blue) to +3 (red) standard deviations, the others at 0" +
                (m.unit.empty() ? std::string() : "; unit " + m.unit);
  const std::vector<model::Nomogram> noms = model::Nomograms(m, -3, 3, 7);
  for (const auto& nm : noms) {
    Figure::Panel panel;
    panel.title = nm.param;
    for (size_t k = 0; k < nm.values.size(); ++k) {
      const double t = (nm.values[k] + 3) / 6;
      const bool end = k == 0 || k + 1 == nm.values.size() || nm.values[k] == 0;
      panel.strokes.push_back(Dots(m, nm.configurations[k], proj, Diverging(t), end ? 2.2 : 1.2));
    }
    fig.panels.push_back(std::move(panel));
  }
  return fig;
}

Figure EllipseFigure(const model::LinearModel& m, const model::Projection& proj) {
  Figure fig;
  fig.title = "Dispersion ellipses (+-1 sd) of '" + m.recipe_name + "' (" + proj.name + " view)";
  fig.caption = "left: the data about the mean; right: the residuals of the full model" +
                (m.unit.empty() ? std::string() : "; unit " + m.unit);
  fig.columns = 2;
  fig.panel_px = 420;
  for (bool residual : {false, true}) {
    Figure::Panel panel;
    panel.title = residual ? "residuals" : "data";
    panel.strokes.push_back(Dots(m, m.mean, proj, {60, 60, 60}, 1.5));
    for (int pt = 0; pt < m.num_points(); ++pt) {
      const Eigen::Vector2d c = Project2(m.mean, pt, m.dim, proj);
      const Eigen::Matrix2d cov = model::ProjectedCovariance(m, pt, proj, residual);
      if (!c.allFinite() || !cov.allFinite()) continue;
      Figure::Stroke s;
      s.points = model::EllipseOutline(cov, c, 1.0, 40);
      s.rgb = residual ? std::array<unsigned char, 3>{200, 60, 40} : std::array<unsigned char, 3>{40, 90, 200};
      s.width_px = 1.0;
      panel.strokes.push_back(std::move(s));
    }
    fig.panels.push_back(std::move(panel));
  }
  return fig;
}

std::string RenderSvg(const Figure& fig) {
  const Layout l = Arrange(fig);
  std::ostringstream o;
  o.precision(6);
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << l.width << "\" height=\"" << l.height
    << "\" viewBox=\"0 0 " << l.width << " " << l.height << "\" font-family=\"sans-serif\">\n";
  o << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  o << "<text x=\"10\" y=\"24\" font-size=\"18\">" << XmlEscape(fig.title) << "</text>\n";
  o << "<text x=\"10\" y=\"46\" font-size=\"12\" fill=\"#555\">" << XmlEscape(fig.caption) << "</text>\n";
  for (size_t pi = 0; pi < fig.panels.size(); ++pi) {
    const auto& panel = fig.panels[pi];
    const int col = static_cast<int>(pi) % l.cols, row = static_cast<int>(pi) / l.cols;
    const int px = col * fig.panel_px, py = kTitlePx + row * l.panel_h;
    o << "<g>\n<rect x=\"" << px + 2 << "\" y=\"" << py + 2 << "\" width=\"" << fig.panel_px - 4 << "\" height=\""
      << l.panel_h - 4 << "\" fill=\"none\" stroke=\"#ccc\"/>\n";
    o << "<text x=\"" << px + 8 << "\" y=\"" << py + 17 << "\" font-size=\"14\">" << XmlEscape(panel.title) << "</text>\n";
    for (const auto& s : panel.strokes) {
      if (s.dots) {
        o << "<g fill=\"" << Hex(s.rgb) << "\">";
        for (const auto& p : s.points) {
          const Eigen::Vector2d q = ToPixels(fig, l, static_cast<int>(pi), p);
          o << "<circle cx=\"" << q.x() << "\" cy=\"" << q.y() << "\" r=\"" << s.width_px << "\"/>";
        }
        o << "</g>\n";
      } else {
        o << "<polyline fill=\"none\" stroke=\"" << Hex(s.rgb) << "\" stroke-width=\"" << s.width_px << "\" points=\"";
        for (const auto& p : s.points) {
          const Eigen::Vector2d q = ToPixels(fig, l, static_cast<int>(pi), p);
          o << q.x() << "," << q.y() << " ";
        }
        o << "\"/>\n";
      }
    }
    o << "</g>\n";
  }
  o << "</svg>\n";
  return o.str();
}

void WritePng(const Figure& fig, const std::filesystem::path& path) {
  const Layout l = Arrange(fig);
  cv::Mat img(l.height, l.width, CV_8UC3, cv::Scalar(255, 255, 255));
  auto bgr = [](std::array<unsigned char, 3> c) { return cv::Scalar(c[2], c[1], c[0]); };
  constexpr int kShift = 4;  // sub-pixel precision for drawing
  auto fixed = [](const Eigen::Vector2d& q) {
    return cv::Point(static_cast<int>(std::lround(q.x() * (1 << kShift))), static_cast<int>(std::lround(q.y() * (1 << kShift))));
  };
  cv::putText(img, fig.title, {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, fig.caption, {10, 46}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {85, 85, 85}, 1, cv::LINE_AA);
  for (size_t pi = 0; pi < fig.panels.size(); ++pi) {
    const auto& panel = fig.panels[pi];
    const int col = static_cast<int>(pi) % l.cols, row = static_cast<int>(pi) / l.cols;
    const int px = col * fig.panel_px, py = kTitlePx + row * l.panel_h;
    cv::rectangle(img, {px + 2, py + 2}, {px + fig.panel_px - 3, py + l.panel_h - 3}, {204, 204, 204}, 1);
    cv::putText(img, panel.title, {px + 8, py + 17}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
    for (const auto& s : panel.strokes) {
      if (s.dots) {
        const int r = std::max(1, static_cast<int>(std::lround(s.width_px * (1 << kShift))));
        for (const auto& p : s.points)
          cv::circle(img, fixed(ToPixels(fig, l, static_cast<int>(pi), p)), r, bgr(s.rgb), cv::FILLED, cv::LINE_AA, kShift);
      } else {
        std::vector<cv::Point> pts;
        for (const auto& p : s.points) pts.push_back(fixed(ToPixels(fig, l, static_cast<int>(pi), p)));
        cv::polylines(img, pts, false, bgr(s.rgb), std::max(1, static_cast<int>(std::lround(s.width_px))), cv::LINE_AA, kShift);
      }
    }
  }
  std::vector<unsigned char> buf;
  if (!cv::imencode(".png", img, buf)) throw InputError(path.string() + ": PNG encoding failed");
  WriteFileAtomically(path, std::string_view(reinterpret_cast<const char*>(buf.data()), buf.size()));
}

std::vector<std::filesystem::path> WriteModelPlots(const model::LinearModel& m, const std::filesystem::path& dir,
                                                   bool nomograms, bool ellipses) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir.string() + ": cannot create folder: " + ec.message());
  std::vector<std::filesystem::path> written;
  for (const model::Projection& proj : model::ProjectionsFor(m.dim)) {
    auto emit = [&](const Figure& fig, const std::string& stem) {
      const auto png = dir / (stem + "-" + proj.name + ".png");
      const auto svg = dir / (stem + "-" + proj.name + ".svg");
      WritePng(fig, png);
      WriteFileAtomically(svg, RenderSvg(fig));
      written.push_back(png);
      written.push_back(svg);
    };
    if (nomograms) emit(NomogramFigure(m, proj), "nomograms");
    if (ellipses) emit(EllipseFigure(m, proj), "ellipses");
  }
  if (nomograms) {
    formats::CsvWriter w;
    std::vector<std::string> head{"param", "value_sd", "point"};
    for (int a = 0; a < m.dim; ++a) head.push_back(std::string(1, "xyz"[a]));
    w.Row(head);
    for (const auto& nm : model::Nomograms(m, -3, 3, 7))
      for (size_t k = 0; k < nm.values.size(); ++k)
        for (int pt = 0; pt < m.num_points(); ++pt) {
          std::vector<std::string> row{nm.param, formats::FormatNumber(nm.values[k]), m.point_names[static_cast<size_t>(pt)]};
          for (int a = 0; a < m.dim; ++a) row.push_back(formats::FormatNumber(nm.configurations[k](pt * m.dim + a)));
          w.Row(row);
        }
    const auto csv = dir / "nomograms.csv";
    WriteFileAtomically(csv, w.str());
    written.push_back(csv);
  }
  return written;
}

}  // namespace artiface::report
