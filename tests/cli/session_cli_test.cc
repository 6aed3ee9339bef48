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

}  // namespace
}  // namespace artiface::testing
