#include "tracking/incisor_prediction.h"

#include <cmath>

#include "util/error.h"

namespace artiface::tracking {
namespace {

// The table's point and axis of coordinate c, e.g. "skin07 (z)", for messages.
std::string DescribeCoord(const std::vector<std::string>& points, int c) {
  const auto p = static_cast<size_t>(c / 3);
  return (p < points.size() ? points[p] : "point " + std::to_string(p)) + " (" +
         model::AxisName(c % 3) + ")";
}

}  // namespace

IncisorPredictor BindIncisorPredictor(const model::GroupPredictor& gp,
                                      const std::vector<std::string>& point_names,
                                      const TrackingLayout& layout, const std::string& source) {
  const std::string what = source + ": group predictor '" + gp.from_group + "' -> '" +
                           gp.to_group + "'";
  if (gp.dim != 3)
    throw InputError(what + " is " + std::to_string(gp.dim) +
                     "-D; the tracked markers are 3-D (fit it on a 3-D table)");
  const auto n_in = gp.input_coords.size(), n_out = gp.output_coords.size();
  if (n_in == 0 || n_in % 3 != 0 || gp.input_mean.size() != static_cast<Eigen::Index>(n_in) ||
      gp.output_mean.size() != static_cast<Eigen::Index>(n_out) ||
      gp.weights.rows() != static_cast<Eigen::Index>(n_out) ||
      gp.weights.cols() != static_cast<Eigen::Index>(n_in))
    throw InputError(what + ": the sizes of input_coords, output_coords, input_mean, "
                     "output_mean and weights do not agree");
  const int n_coords = 3 * static_cast<int>(point_names.size());
  for (const std::vector<int>* coords : {&gp.input_coords, &gp.output_coords})
    for (int c : *coords)
      if (c < 0 || c >= n_coords)
        throw InputError(what + ": coordinate " + std::to_string(c) + " is not one of the " +
                         std::to_string(point_names.size()) + " points it lists");

  // The output: the three coordinates of the point `incisor`, in the order x, y, z, so that
  // the prediction is the incisor's position as it is.
  const int incisor = [&] {
    for (size_t p = 0; p < point_names.size(); ++p)
      if (point_names[p] == "incisor") return static_cast<int>(p);
    return -1;
  }();
  const std::vector<int> want{3 * incisor, 3 * incisor + 1, 3 * incisor + 2};
  if (incisor < 0 || gp.output_coords != want) {
    std::string got;
    for (size_t k = 0; k < n_out; ++k)
      got += (k ? ", " : "") + DescribeCoord(point_names, gp.output_coords[k]);
    throw InputError(what + " predicts " + got + "; an incisor predictor predicts the point "
                     "'incisor' (x, y, z) alone");
  }

  IncisorPredictor out;
  out.predictor = gp;
  out.source = source;
  out.points = point_names;
  // Inputs come in whole points (FitGroupPredictor takes every axis of a point): each one a
  // marker measured without the splint.
  for (size_t k = 0; k < n_in; k += 3) {
    const int c = gp.input_coords[k];
    if (c % 3 != 0 || gp.input_coords[k + 1] != c + 1 || gp.input_coords[k + 2] != c + 2)
      throw InputError(what + ": its inputs must be whole points (x, y, z of each); " +
                       DescribeCoord(point_names, c) + " is not followed by its other axes");
    const std::string& name = point_names[static_cast<size_t>(c / 3)];
    const int m = layout.IndexOf(name);
    if (m < 0)
      throw InputError(what + ": its input point '" + name +
                       "' is not a marker of the bead layout");
    if (layout.markers[static_cast<size_t>(m)].kind == MarkerKind::kSplint)
      throw InputError(what + ": its input point '" + name +
                       "' is a splint marker; the incisor is predicted for frames without the "
                       "splint");
    out.input_markers.push_back(m);
  }
  return out;
}

std::optional<Eigen::Vector3d> PredictIncisor(const IncisorPredictor& p,
                                              const FrameRecord& record) {
  if (!record.quality.head_valid) return std::nullopt;
  // PredictGroup reads the inputs from a full row of the predictor's table.
  Eigen::VectorXd row = Eigen::VectorXd::Constant(3 * static_cast<Eigen::Index>(p.points.size()),
                                                  kNaN);
  for (size_t k = 0; k < p.input_markers.size(); ++k) {
    const auto m = static_cast<size_t>(p.input_markers[k]);
    ARTIFACE_CHECK(m < record.markers.size());
    const MarkerRecord& mr = record.markers[m];
    if (!mr.valid || !mr.head_mm.allFinite()) return std::nullopt;
    row.segment<3>(p.predictor.input_coords[3 * k]) = mr.head_mm;
  }
  const Eigen::VectorXd y = model::PredictGroup(p.predictor, row);
  return Eigen::Vector3d(y(0), y(1), y(2));
}

bool FillPredictedIncisor(const IncisorPredictor& p, FrameRecord& record) {
  if (record.incisor_source == IncisorSource::kSplint || record.quality.jaw_valid) return false;
  const std::optional<Eigen::Vector3d> incisor = PredictIncisor(p, record);
  if (!incisor) return false;
  record.incisor_head_mm = *incisor;
  // docs/geometry.md: JawHei is the incisor's height, JawAdv its advance, in the head frame.
  record.jaw_hei_mm = incisor->z();
  record.jaw_adv_mm = incisor->x();
  record.incisor_source = IncisorSource::kPredicted;
  return true;
}

}  // namespace artiface::tracking
