#include "gui/image_convert.h"

namespace artiface::gui {

QImage ToQImage(const cv::Mat& m) {
  if (m.empty() || m.depth() != CV_8U) return {};
  const int step = static_cast<int>(m.step);
  switch (m.channels()) {
    case 1:
      return QImage(m.data, m.cols, m.rows, step, QImage::Format_Grayscale8).copy();
    case 3:
      return QImage(m.data, m.cols, m.rows, step, QImage::Format_BGR888).copy();
    case 4:
      return QImage(m.data, m.cols, m.rows, step, QImage::Format_ARGB32).copy();
    default:
      return {};
  }
}

}  // namespace artiface::gui
