// `artiface session set-labels`: a take's initial labelling replaced from the command line,
// checked like add-take's (a bad line named, nothing written), a tracked take set back to be
// tracked again, and a take with corrections or validations refused unless --discard-edits.
#include <cmath>
#include <limits>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "session/store.h"
#include "tests/cli/run.h"

namespace artiface::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

void Write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

TEST(SetLabelsCli, GoodAndBadLabellingsAndATrackedTake) {
  const fs::path dir = Scratch("set-labels-cli");
  ASSERT_EQ(RunArtiface("synth session --out " + (dir / "synth").string() +
                            " --items a --frames-per-item 3 --width 320 --height 180",
                        dir)
                .exit_code,
            0);
  const std::string db = (dir / "s.db").string();
  ASSERT_EQ(RunArtiface("session new --db " + db, dir).exit_code, 0);
  RunResult st = RunArtiface("session set-station --db " + db + " --rig " +
                                 (dir / "synth" / "rig.json").string() + " --beads " +
                                 (dir / "synth" / "beads.json").string(),
                             dir);
  ASSERT_EQ(st.exit_code, 0) << st.err;
  Write(dir / "first.csv", "marker,view,x,y\nref1,front,1,2\n");
  RunResult add = RunArtiface("session add-take --db " + db + " --item a --video " +
                                  (dir / "synth" / "session.afv").string() + " --labels " +
                                  (dir / "first.csv").string(),
                              dir);
  ASSERT_EQ(add.exit_code, 0) << add.err;
  const auto labels = [&] {
    session::SessionStore s(db);
    return s.TakeLabels(1);
  };
  const auto status = [&] {
    session::SessionStore s(db);
    return s.GetTake(1)->status;
  };

  // The six clicks of the references.
  const fs::path six = dir / "six.csv";
  Write(six,
        "marker,view,x,y\nref1,front,100.5,50\nref2,front,120,60.25\nref3,0,110,80\n"
        "ref1,profile,200,51\nref2,1,220,61\nref3,profile,210,81\n");
  RunResult ok =
      RunArtiface("session set-labels " + db + " --take 1 --labels " + six.string(), dir);
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_THAT(ok.out, HasSubstr("take 1 (a, attempt 1): 6 clicks stored"));
  EXPECT_THAT(ok.out, HasSubstr("ref1 ref2 ref3: front 3/3, profile 3/3"));
  EXPECT_THAT(ok.out, Not(HasSubstr("warning")));
  EXPECT_THAT(ok.out, Not(HasSubstr("tracks it again")));  // it was never tracked
  auto got = labels();
  ASSERT_EQ(got.size(), 6u);  // ordered by marker, then view
  EXPECT_EQ(got[0].marker, "ref1");
  EXPECT_EQ(got[0].view, 0);
  EXPECT_EQ(got[0].x, 100.5);
  EXPECT_EQ(got[3].marker, "ref2");
  EXPECT_EQ(got[3].view, 1);
  EXPECT_EQ(got[3].x, 220);
  EXPECT_EQ(got[2].y, 60.25);

  // Bad input: the file and line named, the stored labelling unchanged.
  struct Bad {
    std::string text, message;
  };
  for (const Bad& b : std::vector<Bad>{
           {"marker,view,x,y\nref1,front,1,2\nref2,side,3,4\n",
            "bad.csv:3: view must be front or profile, got 'side'"},
           {"marker,view,x,y\nref1,front,1,2x\n", "bad.csv:2: x and y must be numbers"},
           {"marker,view,x,y\nref1,front,1,2\nnose,front,3,4\n",
            "bad.csv:3: 'nose' is not a marker of the bead layout"},
           {"marker,view,x,y\nref1,front,1,2\nskin05,1,3,4\nref1,0,5,6\n",
            "bad.csv:4: ref1 is clicked twice in the front view"},
           {"name,view,x,y\nref1,front,1,2\n", "bad.csv:1: the header must be marker,view,x,y"},
           {"marker,view,x,y\nref1,front\n", "bad.csv:2: expected marker,view,x,y"}}) {
    Write(dir / "bad.csv", b.text);
    RunResult r = RunArtiface(
        "session set-labels " + db + " --take 1 --labels " + (dir / "bad.csv").string(), dir);
    EXPECT_EQ(r.exit_code, 2) << b.text;
    EXPECT_THAT(r.err, HasSubstr(b.message));
    EXPECT_EQ(labels().size(), 6u) << b.text;
  }
  RunResult no_take =
      RunArtiface("session set-labels " + db + " --take 7 --labels " + six.string(), dir);
  EXPECT_EQ(no_take.exit_code, 2);
  EXPECT_THAT(no_take.err, HasSubstr("no take 7"));

  // Four clicks: stored, with a warning for the profile view.
  const fs::path four = dir / "four.csv";
  Write(four,
        "marker,view,x,y\nref1,front,1,2\nref2,front,3,4\nref3,front,5,6\nref1,profile,7,8\n");
  RunResult few =
      RunArtiface("session set-labels " + db + " --take 1 --labels " + four.string(), dir);
  ASSERT_EQ(few.exit_code, 0) << few.err;
  EXPECT_THAT(few.out, HasSubstr("front 3/3, profile 1/3; warning: fewer than three references in "
                                 "the profile view"));
  EXPECT_EQ(labels().size(), 4u);

  // A tracked take without edits: set back to "recorded", which `session process` tracks.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  {
    session::SessionStore s(db);
    std::vector<session::FrameResult> rs;
    for (int f = 0; f < 3; ++f) rs.push_back({f, {1, 2, 3, nan, nan, nan}, {}, 0, "{}"});
    s.PutResults(1, rs, "tracked");
  }
  RunResult re =
      RunArtiface("session set-labels " + db + " --take 1 --labels " + six.string(), dir);
  ASSERT_EQ(re.exit_code, 0) << re.err;
  EXPECT_THAT(re.out, HasSubstr("the next `session process` tracks it again"));
  EXPECT_EQ(status(), "recorded");

  // Tracked again, then corrected and validated: refused without --discard-edits.
  {
    session::SessionStore s(db);
    s.SetTakeStatus(1, "tracked");
    const double xyz[3] = {4, 5, 6};
    s.CorrectPoint(1, 2, 0, xyz);
    s.SetValidation(1, 1, session::Validation::kRejected, "blink");
  }
  RunResult refused =
      RunArtiface("session set-labels " + db + " --take 1 --labels " + four.string(), dir);
  EXPECT_EQ(refused.exit_code, 2);
  EXPECT_THAT(refused.err, HasSubstr("take 1 (a, attempt 1): 1 correction(s) and 1 accepted or "
                                     "rejected frame(s)"));
  EXPECT_THAT(refused.err, HasSubstr("nothing was written"));
  EXPECT_EQ(labels().size(), 6u);
  EXPECT_EQ(status(), "tracked");
  {
    session::SessionStore s(db);
    EXPECT_EQ(s.EditsOf(1).corrections, 1);
    EXPECT_EQ(s.GetValidation(1, 1), session::Validation::kRejected);
  }
  RunResult forced = RunArtiface(
      "session set-labels " + db + " --take 1 --labels " + four.string() + " --discard-edits", dir);
  ASSERT_EQ(forced.exit_code, 0) << forced.err;
  EXPECT_THAT(forced.out, HasSubstr("1 correction(s) and 1 validation(s) deleted"));
  EXPECT_EQ(labels().size(), 4u);
  EXPECT_EQ(status(), "recorded");
  {
    session::SessionStore s(db);
    EXPECT_EQ(s.EditsOf(1).corrections, 0);
    EXPECT_EQ(s.EditsOf(1).validations, 0);
  }
  EXPECT_THAT(RunArtiface("session --help", dir).out, HasSubstr("set-labels"));
  EXPECT_THAT(RunArtiface("session set-labels --help", dir).out, HasSubstr("--discard-edits"));
}

}  // namespace
}  // namespace artiface::testing
