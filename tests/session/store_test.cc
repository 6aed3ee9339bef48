#include "session/store.h"

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "util/error.h"

namespace artiface::session {
namespace {

namespace fs = std::filesystem;

fs::path Scratch(const std::string& name) {
  const fs::path p = fs::path(ARTIFACE_BINARY_DIR) / "test-scratch" / ("session-" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

FrameResult MakeResult(int frame, int points) {
  FrameResult r;
  r.frame_index = frame;
  for (int p = 0; p < points; ++p)
    for (int a = 0; a < 3; ++a) r.points.push_back(frame + 0.1 * p + 0.01 * a);
  r.measures = {1.0 * frame, std::nan("")};
  r.flags = frame % 3;
  return r;
}

class Store : public ::testing::TestWithParam<bool> {
 protected:
  std::string Path() {
    if (!GetParam()) return ":memory:";
    return (Scratch(::testing::UnitTest::GetInstance()->current_test_info()->name()) / "s.db").string();
  }
};

TEST_P(Store, CorpusTakesResultsRoundTrip) {
  SessionStore s(Path());
  s.SetSpeaker("speaker A", "glued 32 beads");
  EXPECT_EQ(*s.Speaker(), "speaker A");
  s.EnsureReferenceCorpus();
  s.EnsureReferenceCorpus();  // idempotent
  const auto corpus = s.Corpus();
  ASSERT_EQ(corpus.size(), 34u);
  EXPECT_EQ(corpus[0].code, "i");
  EXPECT_EQ(corpus[33].code, "ulu");
  s.PutStationFile("rig", "{\"a\":1}");
  s.PutStationFile("rig", "{\"a\":2}");
  EXPECT_EQ(*s.StationFile("rig"), "{\"a\":2}");
  EXPECT_FALSE(s.StationFile("bead_layout"));

  Take t;
  t.item_id = s.FindItem("apa")->id;
  t.video_path = "takes/apa-1.avi";
  t.content_hash = "abc";
  t.frame_count = 3;
  const auto id = s.AddTake(t, {{0, 10, 1000, 0}, {1, 11, 2000, 0}, {2, 13, 4000, 1}});
  EXPECT_EQ(s.Frames(id).size(), 3u);
  EXPECT_EQ(s.Frames(id)[2].dropped_before, 1);
  s.PutResults(id, {MakeResult(0, 4), MakeResult(1, 4)});
  s.PutResults(id, {MakeResult(1, 4), MakeResult(2, 4)});  // frame 1 again: replaced, not doubled
  EXPECT_EQ(s.ResultCount(id), 3);
  const auto r = s.Result(id, 2);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->points, MakeResult(2, 4).points);
  EXPECT_TRUE(std::isnan(r->measures[1]));
  EXPECT_EQ(r->flags, 2);
  EXPECT_EQ(s.FlaggedFrames(id), (std::vector<int>{1, 2}));
  // A frame with no measure (an empty list) is stored as such.
  s.PutResults(id, {{2, {1, 2, 3}, {}, 0, ""}});
  EXPECT_TRUE(s.Result(id, 2)->measures.empty());
}

TEST_P(Store, CorrectionsKeepHistoryAndUndoRedo) {
  SessionStore s(Path());
  s.EnsureReferenceCorpus();
  Take t{0, s.FindItem("a")->id, 1, "a.avi", "h", 2, "", ""};
  const auto id = s.AddTake(t, {});
  s.PutResults(id, {MakeResult(0, 3), MakeResult(1, 3)});
  const double moved[3] = {9, 8, 7}, again[3] = {1, 2, 3};
  s.CorrectPoint(id, 1, 2, moved);
  s.CorrectPoint(id, 1, 2, again);
  EXPECT_EQ(s.Result(id, 1)->points[6], 1);
  ASSERT_TRUE(s.UndoLastCorrection(id, 1));
  EXPECT_EQ(s.Result(id, 1)->points[6], 9);
  ASSERT_TRUE(s.UndoLastCorrection(id, 1));
  EXPECT_EQ(s.Result(id, 1)->points, MakeResult(1, 3).points);
  EXPECT_FALSE(s.UndoLastCorrection(id, 1));
  ASSERT_TRUE(s.RedoCorrection(id, 1));
  EXPECT_EQ(s.Result(id, 1)->points[6], 9);
  const auto hist = s.Corrections(id);
  ASSERT_EQ(hist.size(), 2u);
  EXPECT_FALSE(hist[0].undone);
  EXPECT_TRUE(hist[1].undone);
  EXPECT_EQ(hist[0].after, (std::vector<double>{9, 8, 7}));
  EXPECT_THROW(s.CorrectPoint(id, 1, 5, moved), InputError);
  EXPECT_THROW(s.CorrectPoint(id, 7, 0, moved), InputError);
}

TEST_P(Store, ValidationAndRepresentativeFrames) {
  SessionStore s(Path());
  s.EnsureReferenceCorpus();
  const auto item = s.FindItem("u")->id;
  const auto id = s.AddTake({0, item, 1, "u.avi", "h", 10, "", ""}, {});
  EXPECT_EQ(s.GetValidation(id, 4), Validation::kUnreviewed);
  s.SetValidation(id, 4, Validation::kAccepted);
  EXPECT_EQ(s.GetValidation(id, 4), Validation::kAccepted);
  EXPECT_THROW(s.SetValidation(id, 5, Validation::kRejected), InputError);
  s.SetValidation(id, 5, Validation::kRejected, "bead 12 hidden by the hand");
  EXPECT_EQ(*s.RejectionReason(id, 5), "bead 12 hidden by the hand");
  s.ProposeRepresentative(item, id, 3);
  EXPECT_EQ(s.GetRepresentative(item)->frame_index, 3);
  s.OverrideRepresentative(item, id, 6);
  s.ProposeRepresentative(item, id, 2);  // a later proposal keeps the researcher's choice
  EXPECT_EQ(s.GetRepresentative(item)->frame_index, 6);
  EXPECT_TRUE(s.GetRepresentative(item)->overridden);
}

TEST_P(Store, PipelineStepsLabelsAndResultsWithStatus) {
  SessionStore s(Path());
  EXPECT_EQ(s.db().UserVersion(), kSchemaVersion);
  EXPECT_FALSE(s.StepDone("calibrate"));
  s.MarkStepDone("calibrate", R"({"sigma_px": 0.1})");
  s.MarkStepDone("models");
  EXPECT_EQ(*s.StepDone("calibrate"), R"({"sigma_px": 0.1})");
  s.MarkStepDone("calibrate", R"({"sigma_px": 0.2})");  // replaced, not doubled
  EXPECT_EQ(*s.StepDone("calibrate"), R"({"sigma_px": 0.2})");
  s.ClearSteps("mod");
  EXPECT_FALSE(s.StepDone("models"));
  EXPECT_TRUE(s.StepDone("calibrate"));
  s.EnsureReferenceCorpus();
  Take t;
  t.item_id = s.FindItem("a")->id;
  t.video_path = "/x.afv";
  t.content_hash = "0";
  t.frame_count = 2;
  const auto id = s.AddTake(t, {{0, 0, 0, 0}, {1, 1, 100, 0}});
  s.SetTakeLabels(id, {{"ref1", 0, 10.5, 20}, {"ref1", 1, 700, 21}});
  s.SetTakeLabels(id, {{"ref1", 0, 11, 20}});  // replaces the whole labelling
  const auto labels = s.TakeLabels(id);
  ASSERT_EQ(labels.size(), 1u);
  EXPECT_EQ(labels[0].x, 11);
  s.PutResults(id, {MakeResult(0, 2)});
  EXPECT_EQ(s.GetTake(id)->status, "recorded");
  s.PutResults(id, {MakeResult(1, 2)}, "tracked");
  EXPECT_EQ(s.GetTake(id)->status, "tracked");
  const auto all = s.Results(id);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[1].points, MakeResult(1, 2).points);

  // A new labelling of the tracked take: without discarding, its corrections and validations
  // stay and the status goes back to "recorded" (tracked again by the next processing).
  const double moved[3] = {1, 2, 3};
  s.CorrectPoint(id, 1, 0, moved);
  s.SetValidation(id, 0, Validation::kAccepted);
  SessionStore::TakeEdits e = s.EditsOf(id);
  EXPECT_EQ(e.results, 2);
  EXPECT_EQ(e.corrections, 1);
  EXPECT_EQ(e.validations, 1);
  EXPECT_TRUE(s.RelabelTake(id, {{"ref2", 1, 5, 6}}, /*discard_edits=*/false));
  EXPECT_EQ(s.GetTake(id)->status, "recorded");
  ASSERT_EQ(s.TakeLabels(id).size(), 1u);
  EXPECT_EQ(s.TakeLabels(id)[0].marker, "ref2");
  EXPECT_EQ(s.EditsOf(id).corrections, 1);
  // Discarding deletes both, in the same transaction as the labels.
  EXPECT_TRUE(s.RelabelTake(id, {{"ref3", 0, 7, 8}}, /*discard_edits=*/true));
  e = s.EditsOf(id);
  EXPECT_EQ(e.corrections, 0);
  EXPECT_EQ(e.validations, 0);
  EXPECT_EQ(e.results, 2);
  EXPECT_TRUE(s.Corrections(id).empty());
  EXPECT_EQ(s.GetValidation(id, 0), Validation::kUnreviewed);
  EXPECT_THROW(s.RelabelTake(id + 100, {}, false), InputError);
}

INSTANTIATE_TEST_SUITE_P(MemoryAndDisk, Store, ::testing::Values(false, true),
                         [](const auto& i) { return i.param ? std::string("disk") : std::string("memory"); });

TEST(StoreFiles, NotADatabaseNewerSchemaAndReaderDuringWrite) {
  const fs::path dir = Scratch("files");
  std::ofstream(dir / "junk.db") << "this is not a database, just some text long enough to be read as a header.....";
  try {
    SessionStore s((dir / "junk.db").string());
    FAIL() << "no error";
  } catch (const SqliteError& e) {
    EXPECT_NE(std::string(e.what()).find("junk.db"), std::string::npos) << e.what();
    EXPECT_TRUE(e.corrupt());
  }
  {
    Database db((dir / "new.db").string());
    db.SetUserVersion(kSchemaVersion + 1);
  }
  EXPECT_THROW(SessionStore((dir / "new.db").string()), SqliteError);

  // A reader sees committed data while a writer holds an open transaction (WAL).
  const std::string path = (dir / "rw.db").string();
  SessionStore writer(path);
  writer.EnsureReferenceCorpus();
  Transaction open(writer.db());
  writer.db().Exec("INSERT INTO corpus_items(position, code) VALUES (99, 'extra')");
  SessionStore reader(path);
  EXPECT_EQ(reader.Corpus().size(), 34u);
  open.Commit();
  EXPECT_EQ(reader.Corpus().size(), 35u);
}

TEST(StoreFiles, MigratesAVersion1File) {
  const fs::path db = Scratch("migrate") / "v1.db";
  {
    SessionStore s(db.string());
    s.EnsureReferenceCorpus();
    // Make it a version 1 file: without the tables version 2 added.
    s.db().Exec("DROP TABLE pipeline_steps; DROP TABLE take_labels;");
    s.db().SetUserVersion(1);
  }
  SessionStore s(db.string());
  EXPECT_EQ(s.db().UserVersion(), 2);
  EXPECT_EQ(s.Corpus().size(), 34u);  // kept
  s.MarkStepDone("calibrate");
  EXPECT_TRUE(s.StepDone("calibrate"));
}

TEST(StoreFiles, KillDuringWritesLeavesAReadableDatabase) {
  const fs::path dir = Scratch("kill");
  const std::string path = (dir / "s.db").string();
  {
    SessionStore s(path);
    s.EnsureReferenceCorpus();
    s.AddTake({0, s.FindItem("a")->id, 1, "a.avi", "h", 100000, "", ""}, {});
  }
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    SessionStore s(path);
    for (int f = 0; f < 100000; f += 10) {
      std::vector<FrameResult> batch;
      for (int k = 0; k < 10; ++k) batch.push_back(MakeResult(f + k, 63));
      s.PutResults(1, batch);
    }
    _exit(0);
  }
  usleep(300000);
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  SessionStore s(path);
  Statement& check = s.db().Prepare("PRAGMA integrity_check");
  ASSERT_TRUE(check.Step());
  EXPECT_EQ(check.Text(0), "ok");
  check.Reset();
  const int n = s.ResultCount(1);
  EXPECT_GT(n, 0);
  EXPECT_EQ(n % 10, 0) << "a batch is all or nothing";
  for (int f = 0; f < n; ++f) ASSERT_TRUE(s.Result(1, f)) << f;
}

}  // namespace
}  // namespace artiface::session
