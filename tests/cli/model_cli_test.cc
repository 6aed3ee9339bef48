// The modelling commands end to end, through the artiface executable.
#include <gtest/gtest.h>

#include <gmock/gmock.h>

#include <map>
#include <regex>

#include "formats/csv.h"
#include "tests/cli/run.h"

namespace artiface::testing {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

const fs::path kVt = fs::path(ARTIFACE_SOURCE_DIR) / "testdata" / "vocal-tract-41";

struct Published {
  std::vector<std::string> step;
  std::vector<double> variance_pct, cumulative_rms;
  double loo_pct = 0, loo_rms = 0;
};

// The published table and leave-one-out figures, read from the data's own README.
Published ReadPublished() {
  const std::string readme = Slurp(kVt / "README.md");
  Published p;
  const std::regex row(R"(\|\s*(M[A-Z]+)\s*\|\s*([0-9.]+) %\s*\|\s*[0-9.]+ %\s*\|\s*([0-9.]+) cm\s*\|)");
  for (auto it = std::sregex_iterator(readme.begin(), readme.end(), row); it != std::sregex_iterator(); ++it) {
    p.step.push_back((*it)[1]);
    p.variance_pct.push_back(std::stod((*it)[2]));
    p.cumulative_rms.push_back(std::stod((*it)[3]));
  }
  std::smatch m;
  const std::regex loo(R"(cumulative variance explained ([0-9.]+) %, cumulative RMS ([0-9.]+) cm)");
  if (std::regex_search(readme, m, loo)) {
    p.loo_pct = std::stod(m[1]);
    p.loo_rms = std::stod(m[2]);
  }
  return p;
}

std::vector<std::map<std::string, std::string>> ParseCsvRows(const std::string& text) {
  const auto recs = formats::ParseCsv(text, "output");
  std::vector<std::map<std::string, std::string>> rows;
  for (size_t r = 1; r < recs.size(); ++r) {
    std::map<std::string, std::string> row;
    for (size_t c = 0; c < recs[0].fields.size() && c < recs[r].fields.size(); ++c) row[recs[0].fields[c]] = recs[r].fields[c];
    rows.push_back(row);
  }
  return rows;
}

TEST(VocalTract41, BuildAndReportReproduceThePublishedTable) {
  const Published pub = ReadPublished();
  ASSERT_EQ(pub.step.size(), 5u) << "the README's table was not found";
  const fs::path dir = Scratch("vt41-build");
  const std::string data = (kVt / "contours.csv").string(), recipe = (kVt / "recipe.json").string();
  RunResult build = RunArtiface("model build --data " + data + " --recipe " + recipe + " --out " +
                                    (dir / "vt.json").string() + " --quiet", dir);
  ASSERT_EQ(build.exit_code, 0) << build.err;
  RunResult rep = RunArtiface("model report " + (dir / "vt.json").string() + " --format csv", dir);
  ASSERT_EQ(rep.exit_code, 0) << rep.err;
  const auto rows = ParseCsvRows(rep.out);
  ASSERT_EQ(rows.size(), 5u);
  for (size_t k = 0; k < 5; ++k) {
    EXPECT_EQ(rows[k].at("step"), pub.step[k]);
    // Tolerances of the issue: 0.1 percentage points per step, 0.002 cm cumulative RMS.
    EXPECT_NEAR(std::stod(rows[k].at("variance_pct")), pub.variance_pct[k], 0.1) << pub.step[k];
    EXPECT_NEAR(std::stod(rows[k].at("cumulative_rms")), pub.cumulative_rms[k], 0.002) << pub.step[k];
  }
}

TEST(VocalTract41, LeaveOneSpeakerOutReproducesThePublishedFigures) {
  const Published pub = ReadPublished();
  ASSERT_GT(pub.loo_pct, 0) << "the README's leave-one-out figures were not found";
  const fs::path dir = Scratch("vt41-loo");
  RunResult cv = RunArtiface("model cross-validate --data " + (kVt / "contours.csv").string() + " --recipe " +
                                 (kVt / "recipe.json").string() + " --format csv",
                             dir);
  ASSERT_EQ(cv.exit_code, 0) << cv.err;
  const auto rows = ParseCsvRows(cv.out);
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_NEAR(std::stod(rows.back().at("cumulative_pct")), pub.loo_pct, 0.1);
  EXPECT_NEAR(std::stod(rows.back().at("cumulative_rms")), pub.loo_rms, 0.002);
}

TEST(ModelCli, PlotsWriteNonEmptyPngAndSvg) {
  const fs::path dir = Scratch("plots");
  RunResult demo = RunArtiface("demo --planted --out " + (dir / "demo").string(), dir);
  ASSERT_EQ(demo.exit_code, 0) << demo.err;
  EXPECT_THAT(demo.out, HasSubstr("== av model =="));
  EXPECT_THAT(demo.out, HasSubstr("== ms model =="));
  RunResult plot = RunArtiface("model plot " + (dir / "demo" / "av.json").string() + " --nomograms --ellipses --out " +
                                   (dir / "p").string(), dir);
  ASSERT_EQ(plot.exit_code, 0) << plot.err;
  for (const char* f : {"nomograms-front.png", "nomograms-profile.png", "ellipses-front.svg", "ellipses-profile.png",
                        "nomograms.csv"}) {
    ASSERT_TRUE(fs::exists(dir / "p" / f)) << f;
    EXPECT_GT(fs::file_size(dir / "p" / f), 1000u) << f;
  }
  // nomograms.csv: 6 parameters x 7 values x 63 points.
  EXPECT_EQ(ParseCsvRows(Slurp(dir / "p" / "nomograms.csv")).size(), 6u * 7u * 63u);
}

TEST(ModelCli, InvertAndSynthesizeAgree) {
  const fs::path dir = Scratch("invert");
  ASSERT_EQ(RunArtiface("demo --planted --out " + (dir / "demo").string(), dir).exit_code, 0);
  RunResult syn = RunArtiface("model synthesize " + (dir / "demo" / "av.json").string() + " jaw1=1.5 lip2=-1", dir);
  ASSERT_EQ(syn.exit_code, 0) << syn.err;
  // Turn the synthesised configuration into a one-row table and invert it.
  const auto pts = ParseCsvRows(syn.out);
  ASSERT_EQ(pts.size(), 63u);
  std::string head = "id", row = "s1";
  for (const auto& p : pts)
    for (const char* a : {"x", "y", "z"}) {
      head += "," + p.at("point") + "_" + a;
      row += "," + p.at(a);
    }
  std::ofstream(dir / "one.csv") << head << "\n" << row << "\n";
  RunResult inv = RunArtiface("model invert " + (dir / "demo" / "av.json").string() + " --data " + (dir / "one.csv").string(), dir);
  ASSERT_EQ(inv.exit_code, 0) << inv.err;
  const auto params = ParseCsvRows(inv.out);
  ASSERT_EQ(params.size(), 1u);
  EXPECT_NEAR(std::stod(params[0].at("rms")), 0, 1e-6);
  EXPECT_NE(std::stod(params[0].at("jaw1")), 0);
  EXPECT_NEAR(std::stod(params[0].at("lip1")), 0, 1e-6);
  EXPECT_NEAR(std::stod(params[0].at("skin1")), 0, 1e-6);
}

TEST(ModelCli, CompareAndPredictGroupPrintMachineReadableFigures) {
  const fs::path dir = Scratch("compare");
  ASSERT_EQ(RunArtiface("demo --planted --out " + (dir / "demo").string(), dir).exit_code, 0);
  const std::string table = (dir / "demo" / "articulation.csv").string();
  RunResult cmp = RunArtiface("model compare --from " + (dir / "demo" / "ms.json").string() + " --to " +
                                  (dir / "demo" / "av.json").string() + " --data " + table + " --format json", dir);
  ASSERT_EQ(cmp.exit_code, 0) << cmp.err;
  EXPECT_THAT(cmp.out, HasSubstr("\"rms_through\""));
  EXPECT_THAT(cmp.out, HasSubstr("\"correlations\""));
  const fs::path pred = dir / "pred.json";
  RunResult gp = RunArtiface("model predict-group --data " + table + " --recipe av --from skin --to incisor --out " +
                                 pred.string() + " --format json", dir);
  ASSERT_EQ(gp.exit_code, 0) << gp.err;
  EXPECT_THAT(gp.out, HasSubstr("\"nested_loo_rms\""));
  EXPECT_TRUE(fs::exists(pred));
  RunResult bad = RunArtiface("model predict-group --data " + table + " --recipe av --from skin --to tongue", dir);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.err, HasSubstr("unknown group 'tongue'"));
}

struct BadCase {
  const char* name;
  const char* csv;
  const char* recipe;  // built-in name or JSON text
  const char* message;
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class BadInput : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadInput, ClearMessageNonZeroExitNoOutputFile) {
  const BadCase& c = GetParam();
  const fs::path dir = Scratch(std::string("bad-") + c.name);
  std::ofstream(dir / "data.csv") << c.csv;
  std::string recipe = c.recipe;
  if (recipe.starts_with("{")) {
    std::ofstream(dir / "recipe.json") << recipe;
    recipe = (dir / "recipe.json").string();
  }
  const fs::path out = dir / "model.json";
  RunResult r = RunArtiface("model build --data " + (dir / "data.csv").string() + " --recipe " + recipe + " --out " +
                                out.string(), dir);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr(c.message));
  EXPECT_FALSE(fs::exists(out));
  for (const auto& e : fs::directory_iterator(dir))  // no temporary left either
    EXPECT_FALSE(e.path().filename().string().starts_with(".model.json")) << e.path();
}

constexpr const char* kMeasureJawHei = R"({"steps":[{"type":"measure","column":"JawHei","param":"ZJH"}]})";
constexpr const char* kPcaAB = R"({"groups":{"g":["a","b"]},"steps":[{"type":"pca","group":"g","params":["A","B"]}]})";

INSTANTIATE_TEST_SUITE_P(
    Cases, BadInput,
    ::testing::Values(
        BadCase{"malformed", "id,a_x,a_y\nr1,1,2\nr2,\"3,4\n", kPcaAB, "data.csv:3: unterminated quoted field"},
        BadCase{"nonfinite", "id,a_x,a_y,b_x,b_y\nr1,1,2,3,4\nr2,nan,2,3,4\n", kPcaAB, "data.csv:3: column 'a_x': non-finite number 'nan'"},
        BadCase{"allmissing", "id,a_x,a_y,b_x,b_y\nr1,1,2,3,4\nr2,,,,\nr3,2,2,1,4\nr4,3,1,3,3\n", kPcaAB,
                "observation 'r2' (", },
        BadCase{"fewobs", "id,a_x,a_y,b_x,b_y\nr1,1,2,3,4\nr2,2,2,3,1\n", kPcaAB, "2 observations cannot determine 2 parameters"},
        BadCase{"zerovariance", "id,a_x,a_y,JawHei,ProTop,LipHei,LipTop,JawAdv\nr1,1,2,3,1,1,1,1\nr2,2,3,3,2,2,2,2\nr3,0,1,3,3,5,3,4\nr4,5,1,3,0,1,0,1\nr5,1,1,3,4,4,1,2\nr6,2,2,3,1,1,5,2\nr7,3,3,3,2,4,2,0\nr8,1,5,3,3,3,3,3\n",
                kMeasureJawHei, "measure 'JawHei' is constant"},
        BadCase{"unknowngroup", "id,a_x,a_y,b_x,b_y\nr1,1,2,3,4\nr2,2,2,3,1\nr3,0,1,2,2\n",
                R"({"steps":[{"type":"pca","group":"lips","param":"L"}]})", "unknown group 'lips'"},
        BadCase{"unknownmeasure", "id,a_x,a_y,b_x,b_y\nr1,1,2,3,4\nr2,2,2,3,1\nr3,0,1,2,2\n", kMeasureJawHei, "unknown measure 'JawHei'"}),
    [](const ::testing::TestParamInfo<BadCase>& i) { return std::string(i.param.name); });

TEST(ModelCli, HelpOnEverySubcommand) {
  const fs::path dir = Scratch("help");
  for (const char* sub : {"model build", "model report", "model plot", "model compare", "model cross-validate",
                          "model predict-group", "model invert", "model synthesize", "demo"}) {
    RunResult r = RunArtiface(std::string(sub) + " --help", dir);
    EXPECT_EQ(r.exit_code, 0) << sub;
    EXPECT_THAT(r.out, HasSubstr("Usage")) << sub;
  }
}

}  // namespace
}  // namespace artiface::testing
