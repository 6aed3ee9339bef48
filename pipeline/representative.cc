#include "pipeline/representative.h"

#include <cmath>
#include <limits>

namespace artiface::pipeline {

std::optional<SteadyFrame> SteadiestFrame(const std::vector<std::vector<double>>& frames,
                                          const std::vector<bool>& usable, int window) {
  const int n = static_cast<int>(frames.size());
  if (window < 2 || n < window) return std::nullopt;
  // Squared motion and point count between frame i and i+1 (NaN if either is unusable).
  std::vector<double> ss(static_cast<size_t>(n), 0.0);
  std::vector<long> cnt(static_cast<size_t>(n), 0);
  std::vector<bool> pair_ok(static_cast<size_t>(n), false);
  for (int i = 0; i + 1 < n; ++i) {
    const auto k = static_cast<size_t>(i);
    if (!usable[k] || !usable[k + 1] || frames[k].size() != frames[k + 1].size()) continue;
    for (size_t p = 0; p + 2 < frames[k].size(); p += 3) {
      double d2 = 0;
      bool ok = true;
      for (size_t a = 0; a < 3; ++a) {
        const double d = frames[k + 1][p + a] - frames[k][p + a];
        ok = ok && std::isfinite(d);
        d2 += d * d;
      }
      if (ok) {
        ss[k] += d2;
        ++cnt[k];
      }
    }
    pair_ok[k] = cnt[k] > 0;
  }
  std::optional<SteadyFrame> best;
  for (int start = 0; start + window <= n; ++start) {
    double s = 0;
    long c = 0;
    bool ok = true;
    for (int i = start; i + 1 < start + window && ok; ++i) {
      ok = pair_ok[static_cast<size_t>(i)];
      s += ss[static_cast<size_t>(i)];
      c += cnt[static_cast<size_t>(i)];
    }
    if (!ok || c == 0) continue;
    const double rms = std::sqrt(s / static_cast<double>(c));
    if (!best || rms < best->motion_mm) best = SteadyFrame{start + window / 2, rms};
  }
  return best;
}

}  // namespace artiface::pipeline
