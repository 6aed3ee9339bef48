// The identity criterion on a whole session: the 34 items of the reference corpus,
// synthesised as video, processed end to end with the real tracking (from each take's
// first-frame labelling), and every stored marker point of every frame compared with the
// generator's truth. A bead taken for another would be several millimetres off. On the same
// processed session (what `make demo` runs): the recovered-versus-true comparison at the
// representative frames, every point group and measure recovered for every item (LipTop
// where the lips are open) and within its stated tolerance.
#include <cstdio>
#include <filesystem>

#include <gtest/gtest.h>

#include "pipeline/process.h"
#include "pipeline/synthetic_session.h"
#include "session/store.h"

namespace artiface::pipeline {
namespace {

namespace fs = std::filesystem;

TEST(Identity, NoBeadIsTakenForAnotherOverA34ItemSession) {
  SyntheticStudyOptions o;
  o.dir = fs::path(ARTIFACE_BINARY_DIR) / "test-scratch" / "pipeline-identity";
  fs::remove_all(o.dir);
  o.frames_per_item = 16;
  o.calibration_frames = 10;
  o.seed = 1;
  const SyntheticStudy st = WriteSyntheticStudy(o);
  ASSERT_EQ(st.items.size(), 34u);
  const ProcessReport rep = ProcessSession(st.db.string(), ProcessOptions{});
  session::SessionStore s(st.db.string());
  const IdentityCheck id = CheckIdentities(s, st);
  std::printf(
      "identity over every frame: %d marker points in %d frames of %d takes, %d more than "
      "3 mm from their truth; largest error %.3f mm (%s)\n",
      id.points, id.frames, id.takes, id.wrong, id.worst_mm, id.worst_where.c_str());
  EXPECT_EQ(id.takes, 34);
  EXPECT_EQ(id.frames, 34 * 16);
  // Most marker points are recovered (a point flagged missing has no 3D and is not compared).
  EXPECT_GT(id.points, 34 * 16 * 15);
  EXPECT_EQ(id.wrong, 0) << "worst: " << id.worst_where;
  const TruthComparison cmp = CompareWithTruth(s, st);
  EXPECT_EQ(cmp.items, 34);
  EXPECT_EQ(cmp.rows.size(), 8u);
  for (const auto& r : cmp.rows) {
    std::printf("%-8s compared %4d missing %3d RMS %.3f max %.3f (tolerance %.2f)\n",
                r.name.c_str(), r.compared, r.missing, r.rms, r.max, ComparisonTolerance(r.name));
    EXPECT_GT(r.compared, 0) << r.name;
    EXPECT_LE(r.rms, ComparisonTolerance(r.name)) << r.name;
    // Issue 5's bound on the five measures, tracked from video: within 0.1 mm RMS of the truth.
    if (r.name == "JawHei" || r.name == "JawAdv" || r.name == "ProTop" || r.name == "LipHei" ||
        r.name == "LipTop") {
      EXPECT_LE(r.rms, 0.1) << r.name;
    }
    // Skin beads on the face's outline are not measured in the profile view (docs/status.md);
    // closed lips have no LipTop. Everything else is recovered for every item.
    if (r.name != "skin" && r.name != "LipTop") {
      EXPECT_EQ(r.missing, 0) << r.name;
    }
  }
  fs::remove_all(o.dir);
}

}  // namespace
}  // namespace artiface::pipeline
