// Plots of a model: nomograms and dispersion ellipses, drawn once as a vector figure and
// rendered to SVG (text) and PNG (through OpenCV's imgcodecs).
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/linear_model.h"
#include "model/nomogram.h"

namespace artiface::report {

/// A figure: panels in a grid, each with its own title and data-space primitives; all
/// panels of a figure share one scale so that shapes compare across them.
struct Figure {
  struct Stroke {
    std::vector<Eigen::Vector2d> points;  // data coordinates
    std::array<unsigned char, 3> rgb{0, 0, 0};
    double width_px = 1.0;
    bool dots = false;                    // draw each point as a dot instead of a line
  };
  struct Panel {
    std::string title;
    std::vector<Stroke> strokes;
  };
  std::string title;
  std::string caption;  // under the title, e.g. the unit and what the colours mean
  std::vector<Panel> panels;
  int columns = 3;
  int panel_px = 320;
};

/// The nomograms of a model in one projection: one panel per parameter, the parameter at
/// -3, -2, ..., +3 standard deviations (blue to red), the others at 0.
Figure NomogramFigure(const model::LinearModel& m, const model::Projection& proj);

/// Ellipses at +-1 standard deviation of each point, for the data and for the residuals
/// of the full model, in one projection (two panels).
Figure EllipseFigure(const model::LinearModel& m, const model::Projection& proj);

std::string RenderSvg(const Figure& fig);
/// Writes a PNG (atomically). Throws InputError naming the file on failure.
void WritePng(const Figure& fig, const std::filesystem::path& path);

/// Writes nomograms and ellipses of every projection as PNG and SVG into `dir`
/// (nomograms-<projection>.png/.svg, ellipses-<projection>.png/.svg) and the nomogram data as
/// nomograms.csv; returns the files written.
std::vector<std::filesystem::path> WriteModelPlots(const model::LinearModel& m, const std::filesystem::path& dir,
                                                   bool nomograms, bool ellipses);

}  // namespace artiface::report
