// `artiface track` end to end on a short synthetic take: the CSV's shape, the jaw measures
// against the synthetic truth, the incisor predicted from the skin where the splint is not
// seen (--incisor-predictor), and bad input (a label naming no marker, a predictor from
// points that are not markers) refused with nothing written.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/cli/run.h"

namespace artiface::testing {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

std::vector<std::vector<std::string>> ReadCsv(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(Slurp(p));
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> row;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) row.push_back(cell);
    if (!line.empty() && line.back() == ',') row.emplace_back();
    rows.push_back(row);
  }
  return rows;
}

int Column(const std::vector<std::string>& header, const std::string& name) {
  for (size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<int>(i);
  ADD_FAILURE() << "no column " << name;
  return 0;
}

TEST(TrackCli, TracksASyntheticTakeAndMatchesTheJawTruth) {
  const fs::path dir = Scratch("track-cli");
  const fs::path take = dir / "take";
  constexpr int kFrames = 12;
  RunResult synth = RunArtiface(
      "synth session --out " + take.string() + " --items a --frames-per-item 12 --quiet", dir);
  ASSERT_EQ(synth.exit_code, 0) << synth.err;
  // The initial labelling: clicks (to the nearest pixel) on the markers visible in frame 0.
  const auto points = ReadCsv(take / "truth_points.csv");
  ASSERT_GT(points.size(), 1u);
  const auto& ph = points[0];
  const int c_frame = Column(ph, "frame"), c_name = Column(ph, "name");
  const int c_fu = Column(ph, "front_u_px"), c_fv = Column(ph, "front_v_px"),
            c_fvis = Column(ph, "front_visible");
  const int c_pu = Column(ph, "profile_u_px"), c_pv = Column(ph, "profile_v_px"),
            c_pvis = Column(ph, "profile_visible");
  std::string labels = "marker,view,u_px,v_px\n";
  for (size_t r = 1; r < points.size(); ++r) {
    const auto& p = points[r];
    if (p[static_cast<size_t>(c_frame)] != "0") continue;
    const std::string& name = p[static_cast<size_t>(c_name)];
    if (name.rfind("skin", 0) != 0 && name.rfind("ref", 0) != 0 && name.rfind("splint", 0) != 0)
      continue;
    auto click = [&](const char* view, int cu, int cv) {
      labels += name + "," + view + "," +
                std::to_string(std::lround(std::stod(p[static_cast<size_t>(cu)]))) + "," +
                std::to_string(std::lround(std::stod(p[static_cast<size_t>(cv)]))) + "\n";
    };
    if (p[static_cast<size_t>(c_fvis)] == "1") click("front", c_fu, c_fv);
    if (p[static_cast<size_t>(c_pvis)] == "1") click("profile", c_pu, c_pv);
  }
  { std::ofstream(dir / "labels.csv") << labels; }
  const std::string common = "track --rig " + (take / "rig.json").string() + " --layout " +
                             (take / "beads.json").string() + " --video " +
                             (take / "session.afv").string() + " --quiet";
  const fs::path out = dir / "frames.csv";
  RunResult track = RunArtiface(
      common + " --labels " + (dir / "labels.csv").string() + " --out " + out.string(), dir);
  ASSERT_EQ(track.exit_code, 0) << track.err;
  EXPECT_THAT(track.out, HasSubstr("12 frames tracked"));

  const auto rows = ReadCsv(out);
  ASSERT_EQ(rows.size(), static_cast<size_t>(kFrames + 1));
  const auto& h = rows[0];
  // 21 frame columns, 5 per marker (38 markers), 3 per lip control point (30).
  EXPECT_EQ(h.size(), 21u + 5 * 38 + 3 * 30);
  const int c_head = Column(h, "head_valid"), c_hei = Column(h, "JawHei"),
            c_adv = Column(h, "JawAdv"), c_lips = Column(h, "lips_flag"),
            c_source = Column(h, "incisor_source"), c_jaw = Column(h, "jaw_valid");
  const int c_ref1 = Column(h, "ref1_flag");
  const auto truth = ReadCsv(take / "truth_frames.csv");
  ASSERT_EQ(truth.size(), rows.size());
  const int t_hei = Column(truth[0], "JawHei"), t_adv = Column(truth[0], "JawAdv");
  // Adds row f's squared JawHei and JawAdv errors against the truth (the caller skips the
  // frames without the jaw).
  auto add_jaw_errors = [&](const std::vector<std::string>& r, int f, double& hei, double& adv) {
    const auto& t = truth[static_cast<size_t>(f)];
    hei += std::pow(
        std::stod(r[static_cast<size_t>(c_hei)]) - std::stod(t[static_cast<size_t>(t_hei)]), 2);
    adv += std::pow(
        std::stod(r[static_cast<size_t>(c_adv)]) - std::stod(t[static_cast<size_t>(t_adv)]), 2);
  };
  static constexpr const char* kLipMeasures[3] = {"ProTop", "LipHei", "LipTop"};
  int c_lip[3], t_lip[3], n_lip[3] = {0, 0, 0};
  double s_lip[3] = {0, 0, 0};
  for (int m = 0; m < 3; ++m) {
    c_lip[m] = Column(h, kLipMeasures[m]);
    t_lip[m] = Column(truth[0], kLipMeasures[m]);
  }
  double s_hei = 0, s_adv = 0;
  int jaw = 0;
  for (int f = 1; f <= kFrames; ++f) {
    const auto& r = rows[static_cast<size_t>(f)];
    ASSERT_EQ(r.size(), h.size()) << "row " << f;
    EXPECT_EQ(r[0], std::to_string(f - 1));
    EXPECT_EQ(r[static_cast<size_t>(c_head)], "1") << "frame " << f - 1;
    EXPECT_EQ(r[static_cast<size_t>(c_ref1)], "oo") << "frame " << f - 1;
    // The lips are measured on every frame with a head frame (LipTop only when the lips are
    // open); within a gross bound of the truth here, the accuracy figure is tracking/lips'.
    const std::string& lip_flag = r[static_cast<size_t>(c_lips)];
    EXPECT_TRUE(lip_flag.empty() || lip_flag.rfind("closed", 0) == 0) << lip_flag;
    for (int m = 0; m < 3; ++m) {
      const std::string& v = r[static_cast<size_t>(c_lip[m])];
      if (v.empty()) {
        EXPECT_EQ(m, 2) << "frame " << f - 1 << ": " << kLipMeasures[m] << " missing";
        continue;
      }
      const double e =
          std::stod(v) - std::stod(truth[static_cast<size_t>(f)][static_cast<size_t>(t_lip[m])]);
      s_lip[m] += e * e;
      ++n_lip[m];
    }
    // Without --incisor-predictor the incisor comes from the splint or not at all.
    EXPECT_EQ(r[static_cast<size_t>(c_source)],
              r[static_cast<size_t>(c_jaw)] == "1" ? "splint" : "")
        << "frame " << f - 1;
    if (r[static_cast<size_t>(c_hei)].empty()) continue;
    ++jaw;
    add_jaw_errors(r, f, s_hei, s_adv);
  }
  // In this take the jaw opens from the first frame, by more than 20 px a frame at the splint
  // in the front view. The splint markers are found again by their colour's pattern
  // (Tracker::SplintPattern) and exempt from the 3D step check when they have the splint's
  // shape, so that every frame has the jaw pose (1 of 12, then 5, before those). It must match
  // the truth to within a gross error (a wrong column, unit or frame); the accuracy figure is
  // the tracking/geometry tests'.
  EXPECT_EQ(jaw, kFrames);
  if (jaw > 0) {
    EXPECT_LT(std::sqrt(s_hei / jaw), 0.5);
    EXPECT_LT(std::sqrt(s_adv / jaw), 0.5);
  }
  for (int m = 0; m < 3; ++m) {
    std::printf("%s: RMS %.3f mm over %d frames\n", kLipMeasures[m],
                n_lip[m] ? std::sqrt(s_lip[m] / n_lip[m]) : 0.0, n_lip[m]);
    EXPECT_GT(n_lip[m], m == 2 ? 0 : kFrames - 1) << kLipMeasures[m];
    if (n_lip[m] > 0) {
      EXPECT_LT(std::sqrt(s_lip[m] / n_lip[m]), 0.5) << kLipMeasures[m];
    }
  }

  // --lamps: the same take with each view's lamp estimated (as `session process` does): the
  // jaw found in at least as many frames, and within the same gross bound of the truth.
  {
    const fs::path lamps_out = dir / "frames_lamps.csv";
    RunResult lit = RunArtiface(common + " --lamps --labels " + (dir / "labels.csv").string() +
                                    " --out " + lamps_out.string(),
                                dir);
    ASSERT_EQ(lit.exit_code, 0) << lit.err;
    const auto lit_rows = ReadCsv(lamps_out);
    ASSERT_EQ(lit_rows.size(), rows.size());
    double l_hei = 0, l_adv = 0;
    int l_jaw = 0;
    for (int f = 1; f <= kFrames; ++f) {
      const auto& r = lit_rows[static_cast<size_t>(f)];
      EXPECT_EQ(r[static_cast<size_t>(c_head)], "1") << "frame " << f - 1;
      if (r[static_cast<size_t>(c_hei)].empty()) continue;
      ++l_jaw;
      add_jaw_errors(r, f, l_hei, l_adv);
    }
    std::printf("jaw in %d of %d frames (%d without --lamps)", l_jaw, kFrames, jaw);
    if (l_jaw > 0)
      std::printf(": JawHei RMS %.3f, JawAdv RMS %.3f mm", std::sqrt(l_hei / l_jaw),
                  std::sqrt(l_adv / l_jaw));
    std::printf("\n");
    EXPECT_GE(l_jaw, jaw);
    if (l_jaw > 0) {
      EXPECT_LT(std::sqrt(l_hei / l_jaw), 0.5);
      EXPECT_LT(std::sqrt(l_adv / l_jaw), 0.5);
    }
  }

  // The references' clicks alone (six lines): the tracker finds the other markers from them;
  // the same frames with a head frame and the jaw, within the same gross bound of the truth.
  {
    std::string refs = "marker,view,u_px,v_px\n";
    std::istringstream all(labels);
    std::string line;
    while (std::getline(all, line))
      if (line.rfind("ref", 0) == 0) refs += line + "\n";
    { std::ofstream(dir / "refs.csv") << refs; }
    const fs::path refs_out = dir / "frames_refs.csv";
    RunResult few = RunArtiface(
        common + " --labels " + (dir / "refs.csv").string() + " --out " + refs_out.string(), dir);
    ASSERT_EQ(few.exit_code, 0) << few.err;
    const auto few_rows = ReadCsv(refs_out);
    ASSERT_EQ(few_rows.size(), rows.size());
    double f_hei = 0, f_adv = 0;
    int f_jaw = 0;
    for (int f = 1; f <= kFrames; ++f) {
      const auto& r = few_rows[static_cast<size_t>(f)];
      EXPECT_EQ(r[static_cast<size_t>(c_head)], "1") << "frame " << f - 1;
      if (r[static_cast<size_t>(c_hei)].empty()) continue;
      ++f_jaw;
      add_jaw_errors(r, f, f_hei, f_adv);
    }
    std::printf("from the references' 6 clicks (of %zu), without --lamps: jaw in %d of %d frames",
                static_cast<size_t>(std::count(labels.begin(), labels.end(), '\n') - 1), f_jaw,
                kFrames);
    if (f_jaw > 0)
      std::printf(": JawHei RMS %.3f, JawAdv RMS %.3f mm", std::sqrt(f_hei / f_jaw),
                  std::sqrt(f_adv / f_jaw));
    std::printf("\n");
    EXPECT_EQ(std::count(refs.begin(), refs.end(), '\n'), 7);
    EXPECT_EQ(f_jaw, kFrames);
    if (f_jaw > 0) {
      EXPECT_LT(std::sqrt(f_hei / f_jaw), 0.5);
      EXPECT_LT(std::sqrt(f_adv / f_jaw), 0.5);
    }
  }

  // --incisor-predictor: a predictor of the incisor from the skin beads, fitted on the true
  // table of another splint session (other items and seed), fills the frames without the jaw
  // pose, marked "predicted"; the frames with it keep the splint's incisor. Its inputs are the
  // skin beads this take measures in every frame (a bead never measured would leave nothing
  // to predict from).
  {
    std::vector<std::string> measured;
    for (int b = 1; b <= 32; ++b) {
      char name[16];
      std::snprintf(name, sizeof name, "skin%02d", b);
      const auto c = static_cast<size_t>(Column(h, std::string(name) + "_x_mm"));
      bool all = true;
      for (int f = 1; f <= kFrames; ++f) all = all && !rows[static_cast<size_t>(f)][c].empty();
      if (all) measured.emplace_back(name);
    }
    ASSERT_GE(measured.size(), 8u);
    const fs::path train = dir / "train";
    RunResult ts = RunArtiface("synth session --out " + train.string() +
                                   " --items a,i,u,E,O,y,apa,iki,uSu,ala,ata,upu "
                                   "--frames-per-item 6 --seed 3 --width 320 --height 180 --quiet",
                               dir);
    ASSERT_EQ(ts.exit_code, 0) << ts.err;
    // Its table: the incisor, lip01 and the measured beads of every frame, head frame.
    std::vector<std::string> table_points{"incisor", "lip01"};
    table_points.insert(table_points.end(), measured.begin(), measured.end());
    const auto tp = ReadCsv(train / "truth_points.csv");
    const auto t_frame = static_cast<size_t>(Column(tp[0], "frame")),
               t_name = static_cast<size_t>(Column(tp[0], "name")),
               t_x = static_cast<size_t>(Column(tp[0], "x_head_mm"));
    std::map<std::string, std::map<std::string, std::string>> cells;  // frame, point: x,y,z
    for (size_t r = 1; r < tp.size(); ++r)
      cells[tp[r][t_frame]][tp[r][t_name]] =
          tp[r][t_x] + "," + tp[r][t_x + 1] + "," + tp[r][t_x + 2];
    std::string table = "id";
    for (const std::string& p : table_points) table += "," + p + "_x," + p + "_y," + p + "_z";
    table += "\n";
    for (const auto& [frame, at] : cells) {
      table += "f" + frame;
      for (const std::string& p : table_points) table += "," + at.at(p);
      table += "\n";
    }
    { std::ofstream(dir / "table.csv") << table; }
    const fs::path predictor = dir / "incisor-from-skin.json";
    RunResult fit = RunArtiface("model predict-group --data " + (dir / "table.csv").string() +
                                    " --from skin --to incisor --out " + predictor.string(),
                                dir);
    ASSERT_EQ(fit.exit_code, 0) << fit.err;
    const fs::path out2 = dir / "frames-predicted.csv";
    RunResult pred =
        RunArtiface(common + " --labels " + (dir / "labels.csv").string() +
                        " --incisor-predictor " + predictor.string() + " --out " + out2.string(),
                    dir);
    ASSERT_EQ(pred.exit_code, 0) << pred.err;
    EXPECT_THAT(pred.out, HasSubstr("with the incisor predicted from the skin"));
    const auto rows2 = ReadCsv(out2);
    ASSERT_EQ(rows2.size(), rows.size());
    ASSERT_EQ(rows2[0], h);
    const auto c_ix = static_cast<size_t>(Column(h, "incisor_x_mm")),
               c_iz = static_cast<size_t>(Column(h, "incisor_z_mm"));
    int predicted = 0, splint = 0;
    double s_pred = 0;
    for (int f = 1; f <= kFrames; ++f) {
      const auto& r = rows2[static_cast<size_t>(f)];
      const auto& t = truth[static_cast<size_t>(f)];
      const std::string& source = r[static_cast<size_t>(c_source)];
      if (r[static_cast<size_t>(c_jaw)] == "1") {
        EXPECT_EQ(source, "splint") << "frame " << f - 1;
        ++splint;
        continue;
      }
      EXPECT_EQ(source, "predicted") << "frame " << f - 1;
      if (source != "predicted") continue;
      ++predicted;
      EXPECT_EQ(r[static_cast<size_t>(c_hei)], r[c_iz]);
      EXPECT_EQ(r[static_cast<size_t>(c_adv)], r[c_ix]);
      for (int c : {c_hei, c_adv}) {
        const int tc = c == c_hei ? t_hei : t_adv;
        s_pred += std::pow(
            std::stod(r[static_cast<size_t>(c)]) - std::stod(t[static_cast<size_t>(tc)]), 2);
      }
    }
    EXPECT_EQ(splint, jaw);
    EXPECT_EQ(predicted, kFrames - jaw);
    // Within a gross bound of the truth (a wrong column, axis or frame is off by several mm):
    // these are the take's fastest frames, tracked without the lamps, and a predictor fitted
    // on a noise-free table amplifies the beads' errors (about 0.7 mm here); the accuracy
    // figure is tracking/incisor_prediction's.
    if (predicted > 0) {
      const double rms = std::sqrt(s_pred / (2 * predicted));
      std::printf("predicted JawHei and JawAdv on %d frames: RMS %.3f mm\n", predicted, rms);
      EXPECT_LT(rms, 2.0);
    }

    // A predictor whose input is not a marker (the lips) is refused before tracking.
    const fs::path lips_predictor = dir / "incisor-from-lips.json";
    fit = RunArtiface("model predict-group --data " + (dir / "table.csv").string() +
                          " --from lips --to incisor --out " + lips_predictor.string(),
                      dir);
    ASSERT_EQ(fit.exit_code, 0) << fit.err;
    const fs::path out3 = dir / "frames-lips.csv";
    RunResult refused = RunArtiface(common + " --labels " + (dir / "labels.csv").string() +
                                        " --incisor-predictor " + lips_predictor.string() +
                                        " --out " + out3.string(),
                                    dir);
    EXPECT_EQ(refused.exit_code, 2);
    EXPECT_THAT(refused.err, HasSubstr("incisor-from-lips.json"));
    EXPECT_THAT(refused.err, HasSubstr("'lip01' is not a marker of the bead layout"));
    EXPECT_FALSE(fs::exists(out3));
  }

  // Bad input: a label naming a marker the layout does not have.
  {
    std::ofstream(dir / "bad_labels.csv")
        << "marker,view,u_px,v_px\nskin01,front,100,200\nnose9,front,1,2\n";
  }
  const fs::path bad_out = dir / "bad.csv";
  RunResult bad = RunArtiface(
      common + " --labels " + (dir / "bad_labels.csv").string() + " --out " + bad_out.string(),
      dir);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.err, HasSubstr("bad_labels.csv:3"));
  EXPECT_THAT(bad.err, HasSubstr("nose9"));
  EXPECT_FALSE(fs::exists(bad_out));
}

}  // namespace
}  // namespace artiface::testing
