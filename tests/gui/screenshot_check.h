// Checks shared by the page tests: a screenshot is neither blank nor clipped.
#pragma once

#include <functional>
#include <string>

#include <QApplication>
#include <QElapsedTimer>
#include <QImage>
#include <QPushButton>
#include <QSet>
#include <QString>
#include <QTest>
#include <QWidget>

namespace artiface::gui::testing {

/// Empty if fine, else what is wrong. Not blank: many distinct colours over the image.
/// Not clipped: every visible widget of `window` lies inside it and every visible button is
/// at least as wide as its text needs.
inline QString CheckScreenshot(const QImage& shot, QWidget* window, int min_colours = 50) {
  if (shot.isNull() || shot.width() < 300 || shot.height() < 200)
    return "screenshot too small or null";
  QSet<QRgb> colours;
  for (int y = 0; y < shot.height(); y += 3)
    for (int x = 0; x < shot.width(); x += 3) colours.insert(shot.pixel(x, y));
  if (colours.size() < min_colours)
    return QString("screenshot looks blank (%1 colours)").arg(colours.size());
  const QRect inside = window->rect();
  for (QWidget* w : window->findChildren<QWidget*>()) {
    if (!w->isVisibleTo(window) || w->isWindow()) continue;
    const QRect r(w->mapTo(window, QPoint(0, 0)), w->size());
    // Widgets inside scroll areas may be scrolled out of sight; the page's own are not.
    if (!inside.contains(r) && !w->parentWidget()->inherits("QAbstractScrollArea") &&
        !(w->parentWidget()->parentWidget() &&
          w->parentWidget()->parentWidget()->inherits("QAbstractScrollArea")))
      return QString("%1 '%2' lies outside the window")
          .arg(w->metaObject()->className(), w->objectName());
    if (auto* b = qobject_cast<QPushButton*>(w)) {
      if (b->width() < b->fontMetrics().horizontalAdvance(b->text()))
        return QString("button '%1' is clipped").arg(b->text());
    }
  }
  return {};
}

}  // namespace artiface::gui::testing

namespace artiface::gui::testing {

/// "", or "-<factor>x" when run with QT_SCALE_FACTOR (the high-DPI run), or the value of
/// ARTIFACE_SHOT_SUFFIX (the Xvfb run): runs in parallel keep apart.
inline std::string ScaleSuffix() {
  const QString given = qEnvironmentVariable("ARTIFACE_SHOT_SUFFIX");
  if (!given.isEmpty()) return given.toStdString();
  const QString f = qEnvironmentVariable("QT_SCALE_FACTOR");
  return f.isEmpty() || f == "1" ? std::string() : "-" + f.toStdString() + "x";
}
/// "<page>.png", or "<page>-<factor>x.png" in the high-DPI run.
inline std::string ShotName(const std::string& page) { return page + ScaleSuffix() + ".png"; }

/// Runs the event loop until `done()` or `ms` milliseconds have passed; whether it was done.
inline bool WaitFor(const std::function<bool()>& done, int ms) {
  QElapsedTimer t;
  t.start();
  while (!done()) {
    if (t.elapsed() > ms) return false;
    QTest::qWait(10);
  }
  return true;
}

}  // namespace artiface::gui::testing
