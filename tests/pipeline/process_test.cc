// The end-to-end pipeline on a small synthetic study (3 items): processing, idempotent
// re-runs, a process killed with SIGKILL and resumed (compared row by row with an
// uninterrupted run), a reader during the writes, and the errors: missing video, changed
// video, corrupt database, full disk. The adapter's decoding ahead against decoding in turn,
// and a corrupt frame. The incisor predicted from the skin where the splint is not seen, and a
// predictor that does not fit the bead layout refused. Exports on :memory:.
#include "pipeline/process.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <map>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <tuple>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "capture/recording.h"
#include "formats/csv.h"
#include "formats/model_io.h"
#include "formats/recipe_io.h"
#include "model/group_predictor.h"
#include "model/linear_model.h"
#include "pipeline/assemble.h"
#include "pipeline/export.h"
#include "pipeline/station.h"
#include "pipeline/synthetic_session.h"
#include "pipeline/track_take_adapter.h"
#include "report/tables.h"
#include "session/store.h"
#include "synth/articulation.h"
#include "synth/ground_truth.h"
#include "util/atomic_file.h"
#include "util/error.h"
#include "util/file_hash.h"

namespace artiface::pipeline {
namespace {

namespace fs = std::filesystem;

ProcessOptions Opts(int jobs, int batch, int window) {
  ProcessOptions o;
  o.jobs = jobs;
  o.batch_frames = batch;
  o.window = window;
  return o;
}

fs::path Scratch(const std::string& name) {
  const auto p = fs::path(ARTIFACE_BINARY_DIR) / "test-scratch" / "pipeline" / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// One study for the whole suite; each test works on a copy of its database.
class PipelineTest : public ::testing::Test {
 protected:
  // Written once and shared by the test processes (ctest runs each test in its own): the
  // first one writes it under a lock, the others reuse it. Tests only ever copy its database.
  static void SetUpTestSuite() {
    const fs::path root = fs::path(ARTIFACE_BINARY_DIR) / "test-scratch" / "pipeline";
    fs::create_directories(root);
    const fs::path dir = root / "study-3x12";
    const int lock = open((root / "study.lock").c_str(), O_CREAT | O_RDWR, 0644);
    ASSERT_GE(lock, 0);
    flock(lock, LOCK_EX);
    SyntheticStudy st;
    st.items = {"a", "i", "u"};
    st.db = dir / "session.db";
    for (const auto& it : st.items) st.take_dirs.push_back(dir / "takes" / it);
    if (!fs::exists(dir / "complete")) {
      fs::remove_all(dir);
      SyntheticStudyOptions o;
      o.dir = dir;
      o.items = st.items;
      o.frames_per_item = 12;
      o.calibration_frames = 6;
      o.seed = 3;
      st = WriteSyntheticStudy(o);
      WriteFileAtomically(dir / "complete", "");
    }
    flock(lock, LOCK_UN);
    close(lock);
    study_ = new SyntheticStudy(st);
  }
  static void TearDownTestSuite() {
    delete study_;
    study_ = nullptr;
  }
  static fs::path CopyDb(const std::string& name) {
    const fs::path dir = Scratch(name);
    const fs::path db = dir / "session.db";
    fs::copy_file(study_->db, db);
    return db;
  }
  // Runs the calibration step only: the run is cancelled as soon as the tracking starts.
  static void CalibrateOnly(const fs::path& db) {
    CancelToken cancel;
    EXPECT_THROW(ProcessSession(db.string(), Opts(1, 4, 5),
                                JobContext(
                                    [&](const Progress& p) {
                                      if (p.stage == "track") cancel.Cancel();
                                    },
                                    &cancel)),
                 Cancelled);
  }
  // Every stored row that processing writes, for comparing two runs.
  using Rows = std::map<std::tuple<std::int64_t, int>,
                        std::tuple<std::vector<double>, std::vector<double>, std::int64_t>>;
  static Rows AllResults(session::SessionStore& s) {
    Rows rows;
    for (const auto& t : s.Takes())
      for (const auto& r : s.Results(t.id))
        rows[{t.id, r.frame_index}] = {r.points, r.measures, r.flags};
    return rows;
  }
  static bool SameRows(const Rows& a, const Rows& b) {
    if (a.size() != b.size()) return false;
    for (const auto& [k, v] : a) {
      const auto it = b.find(k);
      if (it == b.end()) return false;
      const auto& [p1, m1, f1] = v;
      const auto& [p2, m2, f2] = it->second;
      if (f1 != f2 || p1.size() != p2.size() || m1.size() != m2.size()) return false;
      // Bitwise, NaN included: the pipeline is deterministic.
      if (!p1.empty() && std::memcmp(p1.data(), p2.data(), p1.size() * sizeof(double)) != 0)
        return false;
      if (!m1.empty() && std::memcmp(m1.data(), m2.data(), m1.size() * sizeof(double)) != 0)
        return false;
    }
    return true;
  }
  static int Count(session::SessionStore& s, const std::string& sql) {
    session::Statement& st = s.db().Prepare(sql);
    st.Step();
    const int n = static_cast<int>(st.Int(0));
    st.Reset();
    return n;
  }
  static SyntheticStudy* study_;
};
SyntheticStudy* PipelineTest::study_ = nullptr;

TEST_F(PipelineTest, ProcessesEveryTakeAndARerunChangesNothing) {
  const fs::path db = CopyDb("rerun");
  int progress_calls = 0;
  const ProcessReport r1 = ProcessSession(db.string(), Opts(2, 4, 5),
                                          JobContext([&](const Progress&) { ++progress_calls; }));
  EXPECT_GT(progress_calls, 0);
  EXPECT_EQ(r1.takes_tracked, 3);
  EXPECT_EQ(r1.frames_tracked, 36);
  session::SessionStore s(db.string());
  EXPECT_EQ(Count(s, "SELECT COUNT(*) FROM frame_results"), 36);
  EXPECT_EQ(Count(s, "SELECT COUNT(*) FROM takes WHERE status = 'tracked'"), 3);
  EXPECT_EQ(Count(s, "SELECT COUNT(*) FROM calibrations"), 1);
  for (const char* step : {"calibrate", "propose-frames", "models"})
    EXPECT_TRUE(s.StepDone(step)) << step;
  // What the tracking does not deliver is missing, never filled in: a frame flagged
  // "lips not tracked" has no lip point and no lip measure; any other frame has them all
  // (LipTop may be missing alone: closed lips show no inner contour).
  int with_lips = 0, without_lips = 0;
  for (const auto& t : s.Takes())
    for (const auto& res : s.Results(t.id)) {
      ASSERT_EQ(res.points.size(), 3 * TrackedResultLayout().points.size());
      const bool no_lips = (res.flags & kFlagLipsNotTracked) != 0;
      (no_lips ? without_lips : with_lips)++;
      for (size_t k = 3; k < 3 * 31; ++k) {
        EXPECT_EQ(std::isnan(res.points[k]), no_lips) << "take " << t.id << " point " << k;
      }
      for (size_t m = 2; m < 4; ++m) {
        EXPECT_EQ(std::isnan(res.measures[m]), no_lips) << "take " << t.id;  // ProTop LipHei
      }
      if (no_lips) {
        EXPECT_TRUE(std::isnan(res.measures[4]));
      }
    }
  EXPECT_GT(with_lips, 0);
  std::printf("frames with lips %d, without %d\n", with_lips, without_lips);
  const Rows before = AllResults(s);
  const int models_before = Count(s, "SELECT COUNT(*) FROM models");

  const ProcessReport r2 = ProcessSession(db.string(), Opts(2, 4, 5));
  EXPECT_EQ(r2.takes_tracked, 0);
  EXPECT_EQ(r2.skipped.size(), 4u);  // calibrate, track, propose-frames, models
  EXPECT_TRUE(SameRows(before, AllResults(s)));
  EXPECT_EQ(Count(s, "SELECT COUNT(*) FROM calibrations"), 1);
  EXPECT_EQ(Count(s, "SELECT COUNT(*) FROM models"), models_before);
}

TEST_F(PipelineTest, CancellationStopsAndTheNextRunFinishes) {
  const fs::path db = CopyDb("cancel");
  CancelToken cancel;
  const JobContext job(
      [&](const Progress& p) {
        if (p.stage == "track" && p.done >= 8) cancel.Cancel();
      },
      &cancel);
  EXPECT_THROW(ProcessSession(db.string(), Opts(1, 4, 5), job), Cancelled);
  {
    session::SessionStore s(db.string());
    const int n = Count(s, "SELECT COUNT(*) FROM frame_results");
    EXPECT_GE(n, 8);
    EXPECT_LT(n, 36);
  }
  ProcessSession(db.string(), Opts(2, 4, 5));
  session::SessionStore s(db.string());
  EXPECT_EQ(Count(s, "SELECT COUNT(*) FROM frame_results"), 36);
}

#ifdef ARTIFACE_EXE
// Runs `artiface session process DB` in a child process; returns its pid.
pid_t StartProcess(const fs::path& db) {
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string log = db.string() + ".log";
    if (!std::freopen(log.c_str(), "w", stdout) || !std::freopen(log.c_str(), "a", stderr))
      _exit(126);
    execl(ARTIFACE_EXE, ARTIFACE_EXE, "session", "process", db.c_str(), "--jobs", "2", "--quiet",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

int Wait(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return status;
}

TEST_F(PipelineTest, KilledWithSigkillResumesToTheSameResultsAndAReaderReadsMeanwhile) {
  const fs::path ref = CopyDb("kill-reference"), db = CopyDb("kill");
  const int ref_status = Wait(StartProcess(ref));
  ASSERT_TRUE(WIFEXITED(ref_status) && WEXITSTATUS(ref_status) == 0)
      << ReadFile(ref.string() + ".log");

  const pid_t pid = StartProcess(db);
  // A reader on its own connection while the pipeline writes: it sees whole batches only
  // (a multiple of 8 rows per take, or the whole take) and counts that never go down.
  int seen = 0, reads = 0;
  bool consistent = true;
  {
    session::SessionStore reader(db.string());
    for (int i = 0; i < 20000 && seen < 12; ++i) {
      usleep(2000);
      try {
        int total = 0;
        for (const auto& t : reader.Takes()) {
          const int n = reader.ResultCount(t.id);
          total += n;
          if (n % 8 != 0 && n != t.frame_count) consistent = false;
          if (t.status == "tracked" && n != t.frame_count) consistent = false;
        }
        if (total < seen) consistent = false;
        seen = total;
        ++reads;
      } catch (const session::SqliteError&) {
        // the schema may not be readable for a moment at the very start; try again
      }
    }
  }
  kill(pid, SIGKILL);
  const int st = Wait(pid);
  ASSERT_TRUE(WIFSIGNALED(st)) << "the process ended before it could be killed";
  EXPECT_TRUE(consistent);
  EXPECT_GT(reads, 0);
  {
    session::SessionStore s(db.string());
    const int n = Count(s, "SELECT COUNT(*) FROM frame_results");
    EXPECT_GE(n, 12) << "killed after some frames were stored";
    EXPECT_LT(n, 36) << "killed in the middle";
    session::Statement& ic = s.db().Prepare("PRAGMA integrity_check");
    ic.Step();
    EXPECT_EQ(ic.Text(0), "ok");
    ic.Reset();
  }
  const int again = Wait(StartProcess(db));
  ASSERT_TRUE(WIFEXITED(again) && WEXITSTATUS(again) == 0) << ReadFile(db.string() + ".log");
  session::SessionStore a(ref.string()), b(db.string());
  EXPECT_EQ(Count(b, "SELECT COUNT(*) FROM frame_results"), 36);  // none doubled, none lost
  EXPECT_TRUE(SameRows(AllResults(a), AllResults(b)));
  EXPECT_EQ(Count(b, "SELECT COUNT(*) FROM calibrations"), 1);
  EXPECT_EQ(Count(a, "SELECT COUNT(*) FROM models"), Count(b, "SELECT COUNT(*) FROM models"));
  for (const auto& item : a.Corpus()) {
    const auto ra = a.GetRepresentative(item.id), rb = b.GetRepresentative(item.id);
    ASSERT_EQ(ra.has_value(), rb.has_value()) << item.code;
    if (ra) {
      EXPECT_EQ(ra->take_id, rb->take_id);
      EXPECT_EQ(ra->frame_index, rb->frame_index);
    }
  }
}
#endif

// Expects ProcessSession to throw InputError whose message holds every one of `words`.
void ExpectInputError(const fs::path& db, const std::vector<std::string>& words,
                      const ProcessOptions& o = Opts(2, 4, 5)) {
  try {
    ProcessSession(db.string(), o);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    for (const auto& w : words)
      EXPECT_NE(std::string(e.what()).find(w), std::string::npos) << e.what() << " lacks " << w;
  }
}

TEST_F(PipelineTest, MissingOrChangedVideoIsRefusedBeforeAnyWork) {
  const fs::path dir = Scratch("videos");
  const fs::path db = CopyDb("videos-db");
  const fs::path video = dir / "copy.afv";
  std::int64_t take_id = 0;
  {
    session::SessionStore s(db.string());
    const auto t = s.Takes().at(1);
    take_id = t.id;
    fs::copy_file(t.video_path, video);
    s.db()
        .Prepare("UPDATE takes SET video_path = ?1 WHERE id = ?2")
        .Bind(1, video.string())
        .Bind(2, take_id)
        .Run();
  }
  fs::rename(video, dir / "moved.afv");
  ExpectInputError(db, {"take " + std::to_string(take_id), video.string(), "missing"});
  fs::rename(dir / "moved.afv", video);
  {
    std::ofstream f(video, std::ios::app | std::ios::binary);
    f << 'x';
  }
  ExpectInputError(db, {"take " + std::to_string(take_id), video.string(), "changed"});
  session::SessionStore s(db.string());
  EXPECT_EQ(Count(s, "SELECT COUNT(*) FROM frame_results"), 0);
  EXPECT_EQ(Count(s, "SELECT COUNT(*) FROM calibrations"), 0);
}

// A take without a labelling of its own is tracked from the references' clicks of the
// nearest labelled take (the speaker sits where they sat); the report says which. With no
// labelled take in the session, processing is refused before any work, naming a take.
TEST_F(PipelineTest, TakesWithoutALabellingAreTrackedFromAnotherTakesReferences) {
  const fs::path db = CopyDb("borrowed-labels");
  {
    session::SessionStore s(db.string());
    const auto takes = s.Takes();
    ASSERT_EQ(takes.size(), 3u);
    ASSERT_FALSE(s.TakeLabels(takes[0].id).empty());
    s.SetTakeLabels(takes[1].id, {});
    s.SetTakeLabels(takes[2].id, {});
  }
  const ProcessReport rep = ProcessSession(db.string(), Opts(2, 4, 5));
  bool said = false;
  for (const std::string& d : rep.done) {
    std::printf("%s\n", d.c_str());
    said = said || (d.find("2 takes without a labelling of their own") != std::string::npos &&
                    d.find("each has a head frame in every frame") != std::string::npos);
  }
  EXPECT_TRUE(said);
  EXPECT_EQ(rep.frames_with_head, 36);
  session::SessionStore s(db.string());
  for (const auto& t : s.Takes()) EXPECT_EQ(t.status, "tracked") << t.id;
  // The two takes tracked from take a's clicks: every stored marker point on its own bead.
  SyntheticStudy borrowed = *study_;
  borrowed.items.erase(borrowed.items.begin());
  borrowed.take_dirs.erase(borrowed.take_dirs.begin());
  const IdentityCheck id = CheckIdentities(s, borrowed);
  std::printf("takes i and u: %d marker points in %d frames, %d more than 3 mm from their truth\n",
              id.points, id.frames, id.wrong);
  EXPECT_EQ(id.frames, 24);
  EXPECT_GT(id.points, 24 * 15);
  EXPECT_EQ(id.wrong, 0) << id.worst_where;
  // Take a itself, from its own six clicks: on this fast take (the jaw opens in about three
  // frames) skin11's profile image was on skin06's bead at frame 8 before the fast-take changes
  // of 2026-12-16 (docs/tracking.md, Tracker).
  const IdentityCheck own = CheckIdentities(s, *study_);
  std::printf("all three takes: %d marker points, %d more than 3 mm from their truth (%s)\n",
              own.points, own.wrong, own.worst_where.c_str());
  EXPECT_EQ(own.frames, 36);
  EXPECT_EQ(own.wrong, 0) << own.worst_where;

  const fs::path none = CopyDb("no-labels");
  std::int64_t first = 0;
  {
    session::SessionStore n(none.string());
    for (const auto& t : n.Takes()) n.SetTakeLabels(t.id, {});
    first = n.Takes().front().id;
  }
  ExpectInputError(none, {"take " + std::to_string(first), "no initial labelling",
                          "no take of the session has one"});
  session::SessionStore n(none.string());
  EXPECT_EQ(Count(n, "SELECT COUNT(*) FROM frame_results"), 0);
}

TEST_F(PipelineTest, CorruptDatabaseIsNamedAndLeftAlone) {
  const fs::path db = CopyDb("corrupt");
  {
    // Overwrite pages 2 to 4 whole (b-tree headers included); page 1, the header, stays.
    std::fstream f(db, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(4096);
    const std::string junk(3 * 4096, '\x5a');
    f.write(junk.data(), static_cast<std::streamsize>(junk.size()));
  }
  const std::string before = FileContentHash(db);
  ExpectInputError(db, {db.string(), "corrupt", "not modified"});
  EXPECT_EQ(FileContentHash(db), before);
  EXPECT_FALSE(fs::exists(db.string() + "-wal") && fs::file_size(db.string() + "-wal") > 0);
}

TEST_F(PipelineTest, FullDiskGivesAClearErrorAndTheFileStaysReadable) {
  const fs::path db = CopyDb("full");
  CalibrateOnly(db);
  int pages = 0, stored = 0;
  {
    session::SessionStore s(db.string());
    pages = Count(s, "PRAGMA page_count");
    stored = Count(s, "SELECT COUNT(*) FROM frame_results");
  }
  ProcessOptions o = Opts(1, 4, 5);
  o.max_page_count = pages + 1;  // no room for the next batch of frames
  ExpectInputError(db, {db.string(), "disk is full", "resume"}, o);
  session::SessionStore s(db.string());
  session::Statement& ic = s.db().Prepare("PRAGMA integrity_check");
  ic.Step();
  EXPECT_EQ(ic.Text(0), "ok");
  ic.Reset();
  const int n = Count(s, "SELECT COUNT(*) FROM frame_results");
  EXPECT_EQ(n % 4, 0);  // whole batches only
  EXPECT_GE(n, stored);
  EXPECT_LT(n, 36);
  // Room again: it resumes and finishes.
  ProcessSession(db.string(), Opts(2, 4, 5));
  EXPECT_EQ(Count(s, "SELECT COUNT(*) FROM frame_results"), 36);
}

// The adapter decodes ahead on a thread of its own (capture::FramePrefetcher): its results
// are bitwise those of decoding each frame in turn on the tracking thread; a corrupt frame
// fails the take at that frame with the reader's message, after the batches before it; a
// cancellation stops it between frames.
TEST_F(PipelineTest, TrackTakeDecodingAheadMatchesSequentialAndFailsAtACorruptFrame) {
  const fs::path db = CopyDb("decode-ahead");
  CalibrateOnly(db);
  session::SessionStore s(db.string());
  const session::Take take = s.Takes().at(0);
  TakeTrackingInput in{take.video_path,
                       *s.CurrentCalibration(),
                       *s.StationFile("rig"),
                       *s.StationFile("bead_layout"),
                       s.TakeLabels(take.id),
                       "take " + std::to_string(take.id),
                       {},
                       {}};
  using Results = std::vector<session::FrameResult>;
  const auto into = [](Results& out) {
    return [&out](Results&& batch, bool) {
      for (auto& r : batch) out.push_back(std::move(r));
    };
  };
  const auto expect_same = [](const session::FrameResult& a, const session::FrameResult& b) {
    EXPECT_EQ(a.frame_index, b.frame_index);
    EXPECT_EQ(a.flags, b.flags) << "frame " << a.frame_index;
    EXPECT_EQ(a.quality_json, b.quality_json) << "frame " << a.frame_index;
    ASSERT_EQ(a.points.size(), b.points.size());
    ASSERT_EQ(a.measures.size(), b.measures.size());
    // Bitwise, NaN included.
    EXPECT_EQ(std::memcmp(a.points.data(), b.points.data(), a.points.size() * sizeof(double)), 0)
        << "frame " << a.frame_index;
    EXPECT_EQ(std::memcmp(a.measures.data(), b.measures.data(), a.measures.size() * sizeof(double)),
              0)
        << "frame " << a.frame_index;
  };

  Results ahead, in_turn;
  const TakeTrackingSummary sum = TrackTake(in, 4, into(ahead), JobContext());
  {
    capture::RecordingReader reader(in.video);
    reader.Open();
    int64_t next = 0;
    TrackTakeFrames(
        in, reader.FrameCount(),
        [&](capture::Frame& f) {
          f = reader.ReadAt(next++);
          return true;
        },
        4, into(in_turn), JobContext());
  }
  ASSERT_EQ(ahead.size(), 12u);
  ASSERT_EQ(in_turn.size(), ahead.size());
  for (size_t i = 0; i < ahead.size(); ++i) expect_same(ahead[i], in_turn[i]);
  EXPECT_EQ(sum.frames, 12);
  EXPECT_GT(sum.head_frames, 0);
  EXPECT_GT(sum.seconds_decoding, 0);
  EXPECT_GT(sum.seconds_tracking, 0);
  EXPECT_GE(sum.seconds_waiting, 0);

  // Frame 7's payload damaged in a copy of the video.
  const fs::path bad = Scratch("decode-ahead-video") / "bad.afv";
  fs::copy_file(in.video, bad);
  {
    const auto log = capture::ReadFrameLog(capture::Recorder::FrameLogPath(in.video));
    std::fstream f(bad, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(log.at(7).byte_offset + 40 + 10);
    f.put('\x5a');
    f.put('\xa5');
  }
  TakeTrackingInput damaged = in;
  damaged.video = bad;
  Results before;
  try {
    TrackTake(damaged, 2, into(before), JobContext());
    ADD_FAILURE() << "a corrupt frame was tracked";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(bad.string()), std::string::npos) << m;
    EXPECT_NE(m.find("frame 7"), std::string::npos) << m;
    EXPECT_NE(m.find("corrupt"), std::string::npos) << m;
  }
  // Batches of 2: frames 0-5 were handed over, frame 6 waited for its batch's second frame.
  ASSERT_EQ(before.size(), 6u);
  for (size_t i = 0; i < before.size(); ++i) expect_same(before[i], ahead[i]);

  // Cancelled once the first batch is handed over: it stops at the next frame.
  CancelToken stop;
  Results first;
  EXPECT_THROW(TrackTake(
                   in, 2,
                   [&](Results&& batch, bool last) {
                     into(first)(std::move(batch), last);
                     stop.Cancel();
                   },
                   JobContext({}, &stop)),
               Cancelled);
  EXPECT_EQ(first.size(), 2u);
}

// A stand-in for a complete tracking (lips included): each frame's true head-frame points
// and measures from the generator's files beside the take's video. Only to test the steps
// after tracking; the station never does this.
TakeTrackingSummary TruthTracking(
    const TakeTrackingInput& in, int batch,
    const std::function<void(std::vector<session::FrameResult>&&, bool)>& sink,
    const JobContext& job) {
  const fs::path dir = in.video.parent_path();
  const ResultLayout layout = TrackedResultLayout();
  std::map<std::string, size_t> index;
  for (size_t p = 0; p < layout.points.size(); ++p) index[layout.points[p]] = p;
  std::vector<session::FrameResult> all;
  for (const synth::TruthPointRow& r : synth::ReadTruthPoints(dir / "truth_points.csv")) {
    if (static_cast<size_t>(r.frame) >= all.size()) {
      all.resize(static_cast<size_t>(r.frame) + 1);
      all.back().frame_index = static_cast<int>(r.frame);
      all.back().points.assign(3 * layout.points.size(), NAN);
      all.back().measures.assign(layout.measures.size(), NAN);
    }
    if (!index.count(r.name)) continue;
    for (int a = 0; a < 3; ++a)
      all[static_cast<size_t>(r.frame)].points[3 * index[r.name] + static_cast<size_t>(a)] =
          r.head_mm[a];
  }
  const auto recs = formats::ParseCsv(ReadFile(dir / "truth_frames.csv"), "truth_frames.csv");
  std::map<std::string, size_t> col;
  for (size_t c = 0; c < recs[0].fields.size(); ++c) col[recs[0].fields[c]] = c;
  for (size_t k = 1; k < recs.size(); ++k) {
    const auto f = static_cast<size_t>(std::stoi(recs[k].fields[col.at("frame")]));
    for (size_t m = 0; m < layout.measures.size(); ++m)
      all.at(f).measures[m] = std::stod(recs[k].fields[col.at(layout.measures[m])]);
  }
  TakeTrackingSummary sum;
  std::vector<session::FrameResult> b;
  for (size_t f = 0; f < all.size(); ++f) {
    job.CheckCancelled();
    b.push_back(all[f]);
    ++sum.frames;
    if (static_cast<int>(b.size()) == batch || f + 1 == all.size()) {
      sink(std::move(b), f + 1 == all.size());
      b.clear();
    }
  }
  sum.head_frames = sum.jaw_frames = sum.lip_frames = sum.frames;
  return sum;
}

TEST(PipelineDownstream, WithACompleteTrackingTheModelsAreThoseOfTheTrueTable) {
  SyntheticStudyOptions o;
  o.dir = Scratch("downstream");
  o.items = {"i", "e", "a", "o", "u", "y", "apa", "iti", "uku", "asa"};
  o.frames_per_item = 8;
  o.calibration_frames = 6;
  o.seed = 5;
  const SyntheticStudy st = WriteSyntheticStudy(o);
  ProcessOptions po = Opts(2, 4, 3);
  po.track_take = TruthTracking;
  const ProcessReport rep = ProcessSession(st.db.string(), po);
  EXPECT_TRUE(rep.missing.empty()) << rep.missing.front();
  session::SessionStore s(st.db.string());
  const model::Observations truth = TruthAtRepresentativeFrames(s, st);
  const AssembledTable table = AssembleTable(s);
  ASSERT_EQ(table.obs.num_observations(), 10);
  ASSERT_EQ(truth.num_observations(), 10);
  EXPECT_LT((table.obs.coords - truth.coords).cwiseAbs().maxCoeff(), 1e-12);
  const TruthComparison cmp = CompareWithTruth(s, st);
  for (const auto& r : cmp.rows) {
    EXPECT_EQ(r.missing, 0) << r.name;
    EXPECT_LT(r.rms, 1e-9) << r.name;
  }
  // The identity check reads every stored frame: with the truth stored, nothing is wrong.
  const IdentityCheck id = CheckIdentities(s, st);
  EXPECT_EQ(id.takes, 10);
  EXPECT_EQ(id.frames, 80);
  EXPECT_GT(id.points, 80 * 30);
  EXPECT_EQ(id.wrong, 0);
  EXPECT_LT(id.worst_mm, 1e-9) << id.worst_where;
  {
    // Two beads' identities swapped in one frame: both are counted, and where.
    const std::int64_t take = s.Takes().front().id;
    const ResultLayout layout = GetResultLayout(s);
    const auto a = std::find(layout.points.begin(), layout.points.end(), "skin01");
    const auto b = std::find(layout.points.begin(), layout.points.end(), "skin02");
    ASSERT_TRUE(a != layout.points.end() && b != layout.points.end());
    session::FrameResult r = *s.Result(take, 3);
    const size_t ia = 3 * static_cast<size_t>(a - layout.points.begin());
    const size_t ib = 3 * static_cast<size_t>(b - layout.points.begin());
    for (size_t k = 0; k < 3; ++k) std::swap(r.points[ia + k], r.points[ib + k]);
    s.PutResults(take, {r});
    const IdentityCheck swapped = CheckIdentities(s, st);
    EXPECT_EQ(swapped.wrong, 2);
    EXPECT_NE(swapped.worst_where.find("frame 3 skin0"), std::string::npos) << swapped.worst_where;
  }
  for (const char* name : {"av", "ms"}) {
    const auto text = s.LatestModel(name);
    ASSERT_TRUE(text) << name;
    model::LinearModel want = model::BuildModel(truth, formats::LoadRecipe(name).recipe);
    want.unit = "mm";
    EXPECT_EQ(report::ModelReport(formats::ParseModel(*text, name), report::Format::kCsv),
              report::ModelReport(want, report::Format::kCsv))
        << name;
  }
  const std::string html = FormatSessionReport(s);
  EXPECT_NE(html.find("<h2>AV model</h2>\n<h3>Table 1</h3>"), std::string::npos);
  EXPECT_NE(html.find("<svg"), std::string::npos);
  fs::remove_all(o.dir);  // 10 takes of video
}

TEST(Export, TrcAndMarkersCsvOnAMemoryDatabase) {
  session::SessionStore s(":memory:");
  const auto item = s.AddCorpusItem("apa", "");
  session::Take t;
  t.item_id = item;
  t.video_path = "/nowhere.afv";
  t.content_hash = "0";
  t.frame_count = 3;
  std::vector<session::FrameInfo> frames;
  for (int f = 0; f < 3; ++f) frames.push_back({f, f, f * 16'666'667LL, 0});
  const auto id = s.AddTake(t, frames);
  PutResultLayout(s, {{"incisor", "skin01"}, {"JawHei"}});
  std::vector<session::FrameResult> rs;
  for (int f = 0; f < 3; ++f) rs.push_back({f, {1.0 * f, 2, 3, NAN, NAN, NAN}, {0.5}, 1, "{}"});
  s.PutResults(id, rs, "tracked");
  const std::string trc = FormatTrc(s, id, "x.trc");
  EXPECT_EQ(trc.rfind("PathFileType\t4\t(X/Y/Z)\tx.trc\n", 0), 0u);
  EXPECT_NE(trc.find("\nFrame#\tTime\tincisor\t\t\tskin01\t\t\n"), std::string::npos);
  EXPECT_NE(trc.find("\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"), std::string::npos);
  EXPECT_NE(trc.find("mm"), std::string::npos);
  // Frame 2 at 1/30 s; skin01 missing: three empty fields.
  EXPECT_NE(trc.find("\n3\t0.033333\t2.0000\t2.0000\t3.0000\t\t\t\n"), std::string::npos) << trc;
  const std::string csv = FormatMarkersCsv(s);
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "take,item,attempt,frame,time_s,flags,incisor_x,incisor_y,incisor_z,skin01_x,skin01_y,"
            "skin01_z,JawHei,incisor_source");
  EXPECT_NE(csv.find("\n1,apa,1,1,0.016667,1,1.0000,2.0000,3.0000,,,,0.5000,\n"), std::string::npos)
      << csv;
  EXPECT_NE(FormatSessionReport(s).find("<h1>Session report</h1>"), std::string::npos);
}

// The quality record's `incisor_source` of a stored result ("?" if it has none).
std::string IncisorSourceOf(const session::FrameResult& r) {
  const nlohmann::json j = nlohmann::json::parse(r.quality_json);
  return j.value("incisor_source", std::string("?"));
}

// The researcher's way without the splint: a session recorded with the splint is processed,
// a predictor (skin beads -> incisor) is fitted on its frames with the splint's incisor, and a
// later session whose takes lack the splint's markers (all of a take, or from its 7th frame
// on; the synthetic markers fall off, synth::Occlusion `lost`) is processed with it as its
// station file: the frames without the splint's jaw pose get the incisor, JawHei and JawAdv
// from the skin, `incisor_source` predicted; the frames with the splint keep its measure.
TEST_F(PipelineTest, PredictsTheIncisorFromTheSkinWhereTheSplintIsNotSeen) {
  // (1) The splint session: the suite's study (a i u, seed 3), processed.
  const fs::path splint_db = CopyDb("incisor-splint-session");
  ProcessSession(splint_db.string(), Opts(2, 4, 5));
  model::Observations table;
  {
    session::SessionStore s(splint_db.string());
    const ResultLayout layout = GetResultLayout(s);
    table.source_name = "splint session";
    table.dim = 3;
    table.point_names = layout.points;
    std::vector<std::vector<double>> rows;
    for (const auto& t : s.Takes())
      for (const auto& r : s.Results(t.id))
        if (IncisorSourceOf(r) == "splint") {
          rows.push_back(r.points);
          table.ids.push_back("take" + std::to_string(t.id) + "-" + std::to_string(r.frame_index));
        }
    ASSERT_GE(rows.size(), 30u);  // of 36 frames
    table.coords.resize(static_cast<Eigen::Index>(rows.size()), 3 * table.num_points());
    for (size_t i = 0; i < rows.size(); ++i)
      for (size_t c = 0; c < rows[i].size(); ++c)
        table.coords(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(c)) = rows[i][c];
    table.measures.resize(table.coords.rows(), 0);
  }
  // Its inputs: the skin beads measured in 90 % of those frames (a predictor needing a bead the
  // tracking does not measure would predict no frame; docs/tracking.md).
  std::vector<int> inputs;
  for (int p = 0; p < table.num_points(); ++p) {
    if (table.point_names[static_cast<size_t>(p)].rfind("skin", 0) != 0) continue;
    const Eigen::Index measured = table.coords.col(3 * p).array().isFinite().count();
    if (measured * 10 >= table.coords.rows() * 9) inputs.push_back(p);
  }
  ASSERT_GE(inputs.size(), 10u);
  const model::GroupPredictor fitted =
      model::FitGroupPredictor(table, inputs, {0}, "skin", "incisor");
  std::printf(
      "predictor on the splint session: %zu skin beads, %d rows (%d dropped), lambda %.3g, "
      "nested leave-one-out RMS %.3f mm per coordinate (predicting the mean %.3f)\n",
      inputs.size(), fitted.observations, fitted.dropped, fitted.lambda, fitted.nested_loo_rms,
      fitted.baseline_rms);
  const fs::path dir = Scratch("incisor-predicted");
  const fs::path predictor = dir / "P.json";
  WriteFileAtomically(predictor, formats::FormatGroupPredictor(fitted, table.point_names));

  // (2) The session without the splint: other takes of the same items (seed 7); "a" keeps the
  // splint, "i" has none, "u" loses it at frame 6. (The synthetic splint's bars stay drawn.)
  SyntheticStudyOptions o;
  o.dir = dir / "study";
  o.items = {"a", "i", "u"};
  o.frames_per_item = 12;
  o.calibration_frames = 6;
  o.seed = 7;
  constexpr int kUFrom = 6;
  for (const auto& m : synth::DefaultBeadLayout().splint) {
    o.lost_markers.push_back({"i", m.name, 0});
    o.lost_markers.push_back({"u", m.name, kUFrom});
  }
  const SyntheticStudy st = WriteSyntheticStudy(o);
  {
    session::SessionStore s(st.db.string());
    StationFileUpdate u;
    u.incisor_predictor = predictor;
    const std::vector<std::string> kinds = SetStationFiles(s, st.db.string(), u);
    ASSERT_EQ(kinds.size(), 1u);
    EXPECT_EQ(kinds[0], "incisor_predictor");
  }
  // A copy to be cancelled mid-tracking and resumed below.
  const fs::path resumed_db = dir / "resumed.db";
  fs::copy_file(st.db, resumed_db);
  const ProcessReport rep = ProcessSession(st.db.string(), Opts(2, 4, 5));
  for (const auto& d : rep.done) std::printf("%s\n", d.c_str());
  EXPECT_EQ(rep.frames_tracked, 36);
  EXPECT_GT(rep.frames_with_predicted_incisor, 0);

  session::SessionStore s(st.db.string());
  int splint = 0, predicted = 0, none = 0, splint_where_lost = 0;
  int with_splint_frames = 0;  // frames whose splint markers are there
  double ss = 0, worst = 0;
  std::map<std::string, int> predicted_in;
  for (size_t i = 0; i < st.items.size(); ++i) {
    const std::string& item = st.items[i];
    std::map<int, Eigen::Vector3d> truth;
    for (const synth::TruthPointRow& p :
         synth::ReadTruthPoints(st.take_dirs[i] / "truth_points.csv"))
      if (p.name == "incisor") truth[static_cast<int>(p.frame)] = p.head_mm;
    const std::vector<session::Take> takes = s.Takes();
    const std::int64_t item_id = s.FindItem(item)->id;
    const auto take = std::find_if(takes.begin(), takes.end(),
                                   [&](const session::Take& t) { return t.item_id == item_id; });
    ASSERT_NE(take, takes.end());
    for (const auto& r : s.Results(take->id)) {
      const std::string where = item + " frame " + std::to_string(r.frame_index);
      const bool has_splint = item == "a" || (item == "u" && r.frame_index < kUFrom);
      with_splint_frames += has_splint;
      const std::string src = IncisorSourceOf(r);
      const Eigen::Vector3d incisor(r.points[0], r.points[1], r.points[2]);
      const nlohmann::json q = nlohmann::json::parse(r.quality_json);
      const bool incisor_listed_missing =
          std::find(q["missing_points"].begin(), q["missing_points"].end(), "incisor") !=
          q["missing_points"].end();
      if (src == "splint") {
        ++splint;
        EXPECT_TRUE(has_splint) << where;  // never a splint pose where no marker is drawn
        splint_where_lost += !has_splint;
        EXPECT_TRUE(q["jaw_valid"].get<bool>()) << where;
      } else if (src == "predicted") {
        ++predicted;
        ++predicted_in[item];
        EXPECT_FALSE(q["jaw_valid"].get<bool>()) << where;
        ASSERT_TRUE(incisor.allFinite()) << where;
        EXPECT_EQ(r.measures[0], incisor.z()) << where;  // JawHei
        EXPECT_EQ(r.measures[1], incisor.x()) << where;  // JawAdv
        EXPECT_FALSE(incisor_listed_missing) << where;
        const double e = (incisor - truth.at(r.frame_index)).norm();
        ss += e * e;
        worst = std::max(worst, e);
      } else {
        EXPECT_EQ(src, "") << where;
        ++none;
        EXPECT_TRUE(std::isnan(r.points[0]) && std::isnan(r.measures[0])) << where;
        if ((r.flags & kFlagUnusable) == 0) {
          EXPECT_TRUE(incisor_listed_missing) << where;
        }
      }
    }
  }
  const double rms = predicted ? std::sqrt(ss / predicted) : 0;
  std::printf(
      "36 frames: the splint's incisor in %d (of %d with the splint's markers), predicted in %d "
      "(a %d, i %d, u %d), none in %d; predicted vs truth RMS %.3f mm, max %.3f mm\n",
      splint, with_splint_frames, predicted, predicted_in["a"], predicted_in["i"],
      predicted_in["u"], none, rms, worst);
  EXPECT_EQ(rep.frames_with_predicted_incisor, predicted);
  EXPECT_EQ(splint_where_lost, 0);
  // Most frames of the take without the splint and of the one that loses it are predicted
  // (the others lack an input bead), most frames with the splint keep its measure.
  EXPECT_GE(predicted_in["i"], 10);
  EXPECT_GE(predicted_in["u"], 5);
  EXPECT_GE(splint * 10, with_splint_frames * 8);
  // The stated tolerance (the tracking test's predictions are 0.06-0.09 mm RMS off).
  EXPECT_LE(rms, 0.3);
  EXPECT_LE(worst, 1.0);

  // The table says which items' incisor is predicted; the markers export says it per frame.
  std::string expected_items;
  int expected_n = 0;
  for (const std::string& item : st.items) {
    const auto rep_frame = s.GetRepresentative(s.FindItem(item)->id);
    ASSERT_TRUE(rep_frame) << item;
    if (IncisorSourceOf(*s.Result(rep_frame->take_id, rep_frame->frame_index)) == "predicted")
      expected_items += (expected_n++ ? " " : "") + item;
  }
  EXPECT_GE(expected_n, 1);  // "i" has no splint at all
  const AssembledTable table_out = AssembleTable(s);
  bool noted = false;
  for (const std::string& n : table_out.notes)
    noted = noted || n.find(std::to_string(expected_n) + " item(s) (" + expected_items +
                            ") predicted from the skin") != std::string::npos;
  EXPECT_TRUE(noted) << expected_items;
  const std::string markers = FormatMarkersCsv(s);
  EXPECT_NE(markers.find(",incisor_source\n"), std::string::npos);
  int predicted_rows = 0;
  for (size_t at = markers.find(",predicted\n"); at != std::string::npos;
       at = markers.find(",predicted\n", at + 1))
    ++predicted_rows;
  EXPECT_EQ(predicted_rows, predicted);
  EXPECT_NE(FormatSessionReport(s).find(std::to_string(predicted) +
                                        " with the incisor predicted from the skin beads"),
            std::string::npos);

  // A second run finds every take tracked: nothing is tracked again, the rows stay.
  const Rows before = AllResults(s);
  const ProcessReport again = ProcessSession(st.db.string(), Opts(2, 4, 5));
  EXPECT_EQ(again.takes_tracked, 0);
  EXPECT_TRUE(SameRows(before, AllResults(s)));

  // Cancelled after 8 frames were stored, then run again: the same rows, bit for bit, and the
  // same incisor sources, as the uninterrupted run.
  CancelToken cancel;
  EXPECT_THROW(ProcessSession(resumed_db.string(), Opts(2, 4, 5),
                              JobContext(
                                  [&](const Progress& p) {
                                    if (p.stage == "track" && p.done >= 8) cancel.Cancel();
                                  },
                                  &cancel)),
               Cancelled);
  ProcessSession(resumed_db.string(), Opts(2, 4, 5));
  session::SessionStore r(resumed_db.string());
  EXPECT_TRUE(SameRows(before, AllResults(r)));
  int compared = 0;
  for (const auto& t : s.Takes())
    for (const auto& res : s.Results(t.id)) {
      const auto other = r.Result(t.id, res.frame_index);
      ASSERT_TRUE(other) << "take " << t.id << " frame " << res.frame_index;
      EXPECT_EQ(IncisorSourceOf(*other), IncisorSourceOf(res));
      ++compared;
    }
  EXPECT_EQ(compared, 36);
}

// A group predictor file for the result layout's points with the given input points (all
// weights 0: only its binding matters here).
std::string PredictorFile(const std::vector<std::string>& input_points) {
  const std::vector<std::string> points = TrackedResultLayout().points;
  model::GroupPredictor gp;
  gp.from_group = "skin";
  gp.to_group = "incisor";
  gp.dim = 3;
  for (const std::string& name : input_points) {
    const auto p = std::find(points.begin(), points.end(), name) - points.begin();
    for (int a = 0; a < 3; ++a) gp.input_coords.push_back(3 * static_cast<int>(p) + a);
  }
  gp.output_coords = {0, 1, 2};
  gp.input_mean = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(gp.input_coords.size()));
  gp.output_mean = Eigen::Vector3d(1, 2, 3);
  gp.weights = Eigen::MatrixXd::Zero(3, static_cast<Eigen::Index>(gp.input_coords.size()));
  return formats::FormatGroupPredictor(gp, points);
}

TEST_F(PipelineTest, AnIncisorPredictorThatDoesNotFitTheLayoutIsRefused) {
  const fs::path db = CopyDb("incisor-refused");
  const fs::path dir = db.parent_path();
  const fs::path bad = dir / "bad-predictor.json", good = dir / "good-predictor.json";
  WriteFileAtomically(bad, PredictorFile({"skin10", "lip01"}));  // lip01: not a marker
  WriteFileAtomically(good, PredictorFile({"skin10", "skin20"}));
  auto message = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  session::SessionStore s(db.string());
  const std::string layout_before = *s.StationFile("bead_layout");
  // set-station: refused, naming the file and the point; nothing stored (the rig given with it
  // neither).
  StationFileUpdate u;
  u.incisor_predictor = bad;
  const std::string rig_file = (dir / "rig.json").string();
  WriteFileAtomically(rig_file, *s.StationFile("rig"));
  u.rig = rig_file;
  s.PutStationFile("rig", "{}");  // to see whether the rig is stored
  std::string m = message([&] { SetStationFiles(s, db.string(), u); });
  EXPECT_NE(m.find(bad.string()), std::string::npos) << m;
  EXPECT_NE(m.find("'lip01' is not a marker of the bead layout"), std::string::npos) << m;
  EXPECT_FALSE(s.StationFile("incisor_predictor"));
  EXPECT_EQ(*s.StationFile("rig"), "{}");
  // The good one is stored, with the rig.
  u.incisor_predictor = good;
  const std::vector<std::string> kinds = SetStationFiles(s, db.string(), u);
  ASSERT_EQ(kinds.size(), 2u);
  EXPECT_EQ(kinds[0], "rig");
  EXPECT_EQ(kinds[1], "incisor_predictor");
  EXPECT_EQ(*s.StationFile("incisor_predictor"), ReadFile(good));
  // A new bead layout without skin20 does not fit the stored predictor: refused, nothing stored.
  synth::BeadLayout fewer = synth::DefaultBeadLayout();
  fewer.skin.erase(fewer.skin.begin() + 19);
  const fs::path fewer_file = dir / "beads-without-skin20.json";
  WriteFileAtomically(fewer_file, synth::BeadLayoutToJson(fewer));
  StationFileUpdate beads;
  beads.bead_layout = fewer_file;
  m = message([&] { SetStationFiles(s, db.string(), beads); });
  EXPECT_NE(m.find("station file 'incisor_predictor'"), std::string::npos) << m;
  EXPECT_NE(m.find("'skin20' is not a marker of the bead layout"), std::string::npos) << m;
  EXPECT_NE(m.find(fewer_file.string()), std::string::npos) << m;
  EXPECT_EQ(*s.StationFile("bead_layout"), layout_before);

  // session process with a predictor that does not fit (stored by other means, e.g. by an
  // older station): refused at the check step, before any work, naming the station file.
  s.PutStationFile("incisor_predictor", ReadFile(bad));
  m = message([&] { ProcessSession(db.string(), Opts(1, 4, 5)); });
  EXPECT_NE(m.find(db.string() + ": station file 'incisor_predictor'"), std::string::npos) << m;
  EXPECT_NE(m.find("'lip01' is not a marker of the bead layout"), std::string::npos) << m;
  EXPECT_EQ(Count(s, "SELECT COUNT(*) FROM frame_results"), 0);
  EXPECT_EQ(Count(s, "SELECT COUNT(*) FROM calibrations"), 0);
  EXPECT_EQ(Count(s, "SELECT COUNT(*) FROM pipeline_steps"), 0);
}

}  // namespace
}  // namespace artiface::pipeline
