// The session commands end to end, through the artiface executable.
#include <gtest/gtest.h>

#include <gmock/gmock.h>

#include <nlohmann/json.hpp>

#include "tests/cli/run.h"

namespace artiface::testing {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

TEST(SessionCli, NewAddTakeStatusAndAChangedVideo) {
  const fs::path dir = Scratch("session-cli");
  RunResult synth = RunArtiface("synth session --out " + (dir / "synth").string() +
                                    " --items a --frames-per-item 4 --width 320 --height 180", dir);
  ASSERT_EQ(synth.exit_code, 0) << synth.err;
  const std::string db = (dir / "s.db").string();
  ASSERT_EQ(RunArtiface("session new --db " + db + " --speaker S1", dir).exit_code, 0);
  RunResult again = RunArtiface("session new --db " + db, dir);
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_THAT(again.err, HasSubstr("already exists"));
  RunResult add = RunArtiface("session add-take --db " + db + " --item a --video " + (dir / "synth" / "session.afv").string(), dir);
  ASSERT_EQ(add.exit_code, 0) << add.err;
  EXPECT_THAT(add.out, HasSubstr("4 frames"));
  RunResult bad_item = RunArtiface("session add-take --db " + db + " --item zzz --video " + (dir / "synth" / "session.afv").string(), dir);
  EXPECT_EQ(bad_item.exit_code, 2);
  EXPECT_THAT(bad_item.err, HasSubstr("no corpus item 'zzz'"));

  RunResult st = RunArtiface("session status --db " + db + " --json", dir);
  ASSERT_EQ(st.exit_code, 0) << st.err;
  auto j = nlohmann::json::parse(st.out);
  EXPECT_EQ(j["speaker"], "S1");
  EXPECT_EQ(j["corpus_items"], 34);
  EXPECT_EQ(j["takes"], 1);
  EXPECT_EQ(j["frames"], 4);
  EXPECT_TRUE(j["video_problems"].empty());
  // A video that changed after it was added is reported, not silently used.
  { std::ofstream(dir / "synth" / "session.afv", std::ios::app) << "x"; }
  j = nlohmann::json::parse(RunArtiface("session status --db " + db + " --json", dir).out);
  ASSERT_EQ(j["video_problems"].size(), 1u);
  EXPECT_EQ(j["video_problems"][0]["problem"], "changed");
}

TEST(SessionCli, ACorruptDatabaseIsNamedAndLeftAlone) {
  const fs::path dir = Scratch("session-corrupt");
  const fs::path db = dir / "junk.db";
  const std::string junk(4096, 'j');
  { std::ofstream(db) << junk; }
  RunResult st = RunArtiface("session status --db " + db.string(), dir);
  EXPECT_EQ(st.exit_code, 2);
  EXPECT_THAT(st.err, HasSubstr("junk.db"));
  EXPECT_EQ(Slurp(db), junk);  // nothing written into it
  RunResult missing = RunArtiface("session status --db " + (dir / "none.db").string(), dir);
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err, HasSubstr("no such session database"));
  EXPECT_FALSE(fs::exists(dir / "none.db"));
}

// A group predictor file (docs/formats.md) from the points incisor, skin10, lip01 to the
// incisor, with the given input point (its weights 0: only its binding matters here).
std::string PredictorJson(int input_point) {
  nlohmann::json j = {{"format", "artiface-group-predictor"},
                      {"version", 1},
                      {"from", "skin"},
                      {"to", "incisor"},
                      {"dim", 3},
                      {"points", {"incisor", "skin10", "lip01"}},
                      {"input_coords", {3 * input_point, 3 * input_point + 1, 3 * input_point + 2}},
                      {"output_coords", {0, 1, 2}},
                      {"input_mean", {0, 0, 0}},
                      {"output_mean", {1, 2, 3}},
                      {"weights", {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}},
                      {"lambda", 1},
                      {"loo_rms", 0},
                      {"nested_loo_rms", 0},
                      {"baseline_rms", 0},
                      {"observations", 10}};
  return j.dump();
}

TEST(SessionCli, SetStationChecksTheIncisorPredictorAgainstTheBeadLayout) {
  const fs::path dir = Scratch("session-cli-predictor");
  const std::string beads = (dir / "beads.json").string();
  const RunResult layout = RunArtiface("synth layout --out " + beads, dir);
  ASSERT_EQ(layout.exit_code, 0) << layout.err;
  const std::string db = (dir / "s.db").string();
  ASSERT_EQ(RunArtiface("session new --db " + db, dir).exit_code, 0);
  const fs::path bad = dir / "bad.json", good = dir / "good.json";
  { std::ofstream(bad) << PredictorJson(2); }   // lip01: not a marker of the layout
  { std::ofstream(good) << PredictorJson(1); }  // skin10
  auto station_files = [&] {
    const RunResult st = RunArtiface("session status --db " + db + " --json", dir);
    EXPECT_EQ(st.exit_code, 0) << st.err;
    return nlohmann::json::parse(st.out)["station_files"].dump();
  };
  // No bead layout yet: nothing to check the predictor against.
  RunResult r = RunArtiface("session set-station --db " + db + " --incisor-predictor " + good.string(), dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("good.json: the session has no bead layout"));
  EXPECT_EQ(station_files(), "[]");
  // With the layout in the same call, a predictor that does not bind: neither is stored.
  r = RunArtiface("session set-station --db " + db + " --beads " + beads + " --incisor-predictor " + bad.string(), dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("bad.json"));
  EXPECT_THAT(r.err, HasSubstr("'lip01' is not a marker of the bead layout"));
  EXPECT_EQ(station_files(), "[]");
  r = RunArtiface("session set-station --db " + db + " --beads " + beads + " --incisor-predictor " + good.string(), dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("stored bead_layout incisor_predictor"));
  EXPECT_EQ(station_files(), R"(["bead_layout","incisor_predictor"])");
  // Later, against the stored layout: the bad one is refused, the stored one stays.
  r = RunArtiface("session set-station --db " + db + " --incisor-predictor " + bad.string(), dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("station file 'bead_layout'"));
  // --help tells what the option is for.
  EXPECT_THAT(RunArtiface("session set-station --help", dir).out, HasSubstr("--incisor-predictor"));
}

}  // namespace
}  // namespace artiface::testing
