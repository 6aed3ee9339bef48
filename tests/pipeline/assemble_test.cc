#include "pipeline/assemble.h"

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "pipeline/representative.h"
#include "util/error.h"

namespace artiface::pipeline {
namespace {

// A take of `n` frames of 4 points: onset (moving), plateau with small jitter, offset.
std::vector<std::vector<double>> Take(int n, int plateau_from, int plateau_to,
                                      double jitter_at = -1) {
  std::vector<std::vector<double>> frames;
  for (int f = 0; f < n; ++f) {
    double s;
    if (f < plateau_from)
      s = static_cast<double>(f) / plateau_from;
    else if (f <= plateau_to)
      s = 1.0;
    else
      s = 1.0 - static_cast<double>(f - plateau_to) / (n - plateau_to);
    std::vector<double> pts;
    for (int p = 0; p < 4; ++p)
      for (int a = 0; a < 3; ++a) {
        double v = 10.0 * p + 5.0 * s * (a + 1);
        v += 0.01 * std::sin(3.7 * f + p + a);  // tracking noise
        if (f == jitter_at) v += 2.0;           // one bad frame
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
    const auto take =
        store.AddTake({0, item, 1, std::string(items[k]) + ".afv", "h", 40, "", ""}, {});
    const auto frames = Take(40, 10, 29, /*bad frame*/ 20);
    std::vector<session::FrameResult> results;
    for (int f = 0; f < 40; ++f)
      results.push_back({f, frames[static_cast<size_t>(f)], {1.0 * k}, 0, ""});
    store.PutResults(take, results);
  }
  const auto none = ProposeRepresentativeFrames(store, 6);
  EXPECT_EQ(none.size(), 31u);  // 34 items, 3 with takes
  const auto rep = store.GetRepresentative(store.FindItem("i")->id);
  ASSERT_TRUE(rep);
  EXPECT_GE(rep->frame_index, 10);
  EXPECT_LE(rep->frame_index, 29);
  EXPECT_TRUE(rep->frame_index < 17 || rep->frame_index > 23)
      << "the jittered frame's window is not the steadiest";
  store.SetValidation(rep->take_id, rep->frame_index, session::Validation::kRejected, "blink");
  const AssembledTable t = AssembleTable(store);
  EXPECT_EQ(t.obs.num_observations(), 2);
  EXPECT_EQ(t.obs.ids, (std::vector<std::string>{"a", "u"}));
  EXPECT_EQ(t.obs.num_points(), 4);
  EXPECT_EQ(t.obs.measures(1, 0), 2.0);
  EXPECT_EQ(t.skipped.size(), 32u);
}

// The inner lips' depth where the opening is not seen, from the speaker's frames where it is:
// frames whose inner depth follows x05 - x20 = 2.5 + 0.2 (x05 - 13) and x13 - x27 = 1.5; an
// item whose frame has a default depth gets the fitted one, its lateral inner points scaled
// about the commissures; an item with its depth measured is left alone.
TEST(Assemble, FillsTheUnseenInnerLipDepthFromTheSpeakersOwnFrames) {
  session::SessionStore store(":memory:");
  store.EnsureReferenceCorpus();
  std::vector<std::string> names;
  for (int k = 1; k <= 30; ++k) {
    char n[8];
    std::snprintf(n, sizeof n, "lip%02d", k);
    names.push_back(n);
  }
  PutResultLayout(store, {names, {"LipHei"}});
  const double xc = -6;  // the commissures' depth
  // A row: lip05 at x05, lip13 at x13, inner midlines at the given depths, the lateral points
  // halfway between the commissures and their midline (scaled like the tracker's).
  auto row = [&](double x05, double x13, double x20, double x27) {
    std::vector<double> p(90, 0.0);
    auto set_x = [&](int k, double x) { p[3 * static_cast<size_t>(k - 1)] = x; };
    for (int k = 1; k <= 30; ++k) set_x(k, xc);
    set_x(5, x05);
    set_x(13, x13);
    for (int k = 17; k <= 23; ++k) set_x(k, k == 20 ? x20 : xc + 0.5 * (x20 - xc));
    for (int k = 24; k <= 30; ++k) set_x(k, k == 27 ? x27 : xc + 0.5 * (x27 - xc));
    return p;
  };
  auto offset_u = [](double x05) { return 2.5 + 0.2 * (x05 - 13); };
  const char* seen_items[] = {"a", "i", "e", "E"};
  const double x05s[] = {11.0, 12.5, 14.0, 15.5};
  for (int k = 0; k < 4; ++k) {
    const auto item = store.FindItem(seen_items[k])->id;
    const auto take =
        store.AddTake({0, item, 1, std::string(seen_items[k]) + ".afv", "h", 3, "", ""}, {});
    std::vector<session::FrameResult> results;
    for (int f = 0; f < 3; ++f) {
      const double x05 = x05s[k] + 0.1 * f, x13 = x05 - 3;
      results.push_back({f,
                         row(x05, x13, x05 - offset_u(x05), x13 - 1.5),
                         {2.0},
                         0,
                         R"({"lips_inner_depth":"measured"})"});
    }
    store.PutResults(take, results);
    store.ProposeRepresentative(item, take, 1);
  }
  // Rounded and closed: the opening not seen, the tracker's default 2 mm behind lip05.
  const auto u = store.FindItem("u")->id;
  const auto take_u = store.AddTake({0, u, 1, "u.afv", "h", 1, "", ""}, {});
  const double x05u = 18.0, x13u = 15.0;
  store.PutResults(take_u, {{0,
                             row(x05u, x13u, x05u - 2.0, x13u - 1.0),
                             {0.0},
                             0,
                             R"({"lips_inner_depth":"default"})"}});
  store.ProposeRepresentative(u, take_u, 0);
  const AssembledTable t = AssembleTable(store);
  ASSERT_EQ(t.notes.size(), 1u);
  std::printf("%s\n", t.notes[0].c_str());
  const auto row_of = [&](const std::string& id) {
    for (int i = 0; i < t.obs.num_observations(); ++i)
      if (t.obs.ids[static_cast<size_t>(i)] == id) return i;
    return -1;
  };
  const int iu = row_of("u"), ia = row_of("a");
  ASSERT_GE(iu, 0);
  ASSERT_GE(ia, 0);
  auto x = [&](int r, int k) { return t.obs.coords(r, 3 * (k - 1)); };
  // Extrapolated along the fitted line: 2.5 + 0.2 * 5 = 3.5 mm behind lip05.
  EXPECT_NEAR(x05u - x(iu, 20), offset_u(x05u), 1e-6);
  EXPECT_NEAR(x13u - x(iu, 27), 1.5, 1e-6);
  // The lateral points keep their place between the commissures and the midline.
  EXPECT_NEAR(x(iu, 18), xc + 0.5 * (x(iu, 20) - xc), 1e-6);
  EXPECT_NEAR(x(iu, 29), xc + 0.5 * (x(iu, 27) - xc), 1e-6);
  // A measured frame is not touched.
  EXPECT_NEAR(x(ia, 20), 11.1 - offset_u(11.1), 1e-9);
}

TEST(Job, CancellationStopsAtTheNextCheckPoint) {
  session::SessionStore store(":memory:");
  store.EnsureReferenceCorpus();
  CancelToken cancel;
  int reports = 0;
  JobContext job(
      [&](const Progress& p) {
        EXPECT_EQ(p.stage, "propose-frames");
        if (++reports == 3) cancel.Cancel();
      },
      &cancel);
  EXPECT_THROW(ProposeRepresentativeFrames(store, 6, job), Cancelled);
  EXPECT_EQ(reports, 3);
}

}  // namespace
}  // namespace artiface::pipeline
