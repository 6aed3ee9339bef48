#include "pipeline/assemble.h"

#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/representative.h"
#include "util/error.h"

namespace artiface::pipeline {
namespace {

// A take of `n` frames of 4 points: onset (moving), plateau with small jitter, offset.
std::vector<std::vector<double>> Take(int n, int plateau_from, int plateau_to, double jitter_at = -1) {
  std::vector<std::vector<double>> frames;
  for (int f = 0; f < n; ++f) {
    double s;
    if (f < plateau_from) s = static_cast<double>(f) / plateau_from;
    else if (f <= plateau_to) s = 1.0;
    else s = 1.0 - static_cast<double>(f - plateau_to) / (n - plateau_to);
    std::vector<double> pts;
    for (int p = 0; p < 4; ++p)
      for (int a = 0; a < 3; ++a) {
        double v = 10.0 * p + 5.0 * s * (a + 1);
        v += 0.01 * std::sin(3.7 * f + p + a);  // tracking noise
        if (f == jitter_at) v += 2.0;            // one bad frame
        pts.push_back(v);
      }
    frames.push_back(pts);
  }
  return frames;
}

TEST(Representative, PicksThePlateauAndAvoidsUnusableFrames) {
  const auto frames = Take(40, 10, 29);
  std::vector<bool> usable(frames.size(), true);
  auto s = SteadiestFrame(frames, usable, 8);
  ASSERT_TRUE(s);
  EXPECT_GE(s->frame, 14);
  EXPECT_LE(s->frame, 25);
  EXPECT_LT(s->motion_mm, 0.05);
  // Unusable frames in the middle of the plateau: the proposal moves off them.
  for (int f = 16; f <= 24; ++f) usable[static_cast<size_t>(f)] = false;
  s = SteadiestFrame(frames, usable, 6);
  ASSERT_TRUE(s);
  EXPECT_TRUE((s->frame >= 13 && s->frame <= 15) || (s->frame >= 25 && s->frame <= 27)) << s->frame;
  EXPECT_FALSE(SteadiestFrame(Take(5, 1, 3), std::vector<bool>(5, true), 6));
}

TEST(Assemble, TableFromRepresentativeFrames) {
  session::SessionStore store(":memory:");
  store.EnsureReferenceCorpus();
  EXPECT_THROW(AssembleTable(store), InputError);
  PutResultLayout(store, {{"p1", "p2", "p3", "p4"}, {"JawHei"}});
  const char* items[] = {"a", "i", "u"};
  for (int k = 0; k < 3; ++k) {
    const auto item = store.FindItem(items[k])->id;
    const auto take = store.AddTake({0, item, 1, std::string(items[k]) + ".afv", "h", 40, "", ""}, {});
    const auto frames = Take(40, 10, 29, /*bad frame*/ 20);
    std::vector<session::FrameResult> results;
    for (int f = 0; f < 40; ++f) results.push_back({f, frames[static_cast<size_t>(f)], {1.0 * k}, 0, ""});
    store.PutResults(take, results);
  }
  const auto none = ProposeRepresentativeFrames(store, 6);
  EXPECT_EQ(none.size(), 31u);  // 34 items, 3 with takes
  const auto rep = store.GetRepresentative(store.FindItem("i")->id);
  ASSERT_TRUE(rep);
  EXPECT_GE(rep->frame_index, 10);
  EXPECT_LE(rep->frame_index, 29);
  EXPECT_TRUE(rep->frame_index < 17 || rep->frame_index > 23) << "the jittered frame's window is not the steadiest";
  store.SetValidation(rep->take_id, rep->frame_index, session::Validation::kRejected, "blink");
  const AssembledTable t = AssembleTable(store);
  EXPECT_EQ(t.obs.num_observations(), 2);
  EXPECT_EQ(t.obs.ids, (std::vector<std::string>{"a", "u"}));
  EXPECT_EQ(t.obs.num_points(), 4);
  EXPECT_EQ(t.obs.measures(1, 0), 2.0);
  EXPECT_EQ(t.skipped.size(), 32u);
}

TEST(Job, CancellationStopsAtTheNextCheckPoint) {
  session::SessionStore store(":memory:");
  store.EnsureReferenceCorpus();
  CancelToken cancel;
  int reports = 0;
  JobContext job([&](const Progress& p) {
    EXPECT_EQ(p.stage, "propose-frames");
    if (++reports == 3) cancel.Cancel();
  }, &cancel);
  EXPECT_THROW(ProposeRepresentativeFrames(store, 6, job), Cancelled);
  EXPECT_EQ(reports, 3);
}

}  // namespace
}  // namespace artiface::pipeline
