// OpenCV image to QImage (a deep copy: the QImage owns its pixels).
#pragma once

#include <QImage>
#include <opencv2/core.hpp>

namespace artiface::gui {

/// 8-bit grey, BGR or BGRA to a QImage; an empty or other image gives a null QImage.
QImage ToQImage(const cv::Mat& image);

}  // namespace artiface::gui
