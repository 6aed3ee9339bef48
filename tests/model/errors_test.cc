// Bad data and bad recipes give clear errors naming what is wrong.
#include <gtest/gtest.h>

#include <gmock/gmock.h>

#include "formats/recipe_io.h"
#include "formats/table_io.h"
#include "model/linear_model.h"
#include "util/error.h"

namespace artiface {
namespace {

using ::testing::HasSubstr;

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(TableErrors, NameFileLineAndColumn) {
  EXPECT_THAT(ErrorOf([] { formats::ParseObservations("id,a_x,a_y\nr1,1,2\nr2,1\n", "t.csv"); }),
              HasSubstr("t.csv:3: 2 fields, but the header has 3"));
  EXPECT_THAT(ErrorOf([] { formats::ParseObservations("id,a_x,a_y\nr1,1,inf\n", "t.csv"); }),
              HasSubstr("t.csv:2: column 'a_y': non-finite number 'inf'"));
  EXPECT_THAT(ErrorOf([] { formats::ParseObservations("id,a_x,a_y\nr1,1,2\nr2,x3,2\n", "t.csv"); }),
              HasSubstr("t.csv:3: column 'a_x': 'x3' is not a number"));
  EXPECT_THAT(ErrorOf([] { formats::ParseObservations("id,a_x,a_y\nr1,\"1,2\n", "t.csv"); }),
              HasSubstr("t.csv:2: unterminated quoted field"));
  EXPECT_THAT(ErrorOf([] { formats::ParseObservations("id,a_x,a_y\nr1,1,2\nr1,3,4\n", "t.csv"); }),
              HasSubstr("id 'r1' already used on line 2"));
  EXPECT_THAT(ErrorOf([] { formats::ParseObservations("id,a_x,a_y,b_x\nr1,1,2,3\n", "t.csv"); }),
              HasSubstr("point 'b' has no column b_y"));
  EXPECT_THAT(ErrorOf([] { formats::ParseObservations("id,a_x,a_x\nr1,1,2\n", "t.csv"); }),
              HasSubstr("column 'a_x' appears twice"));
}

TEST(TableParsing, MissingValuesTextAndMeasures) {
  const model::Observations o =
      formats::ParseObservations("id,label,a_x,a_y,b_x,b_y,JawHei\nr1,a,1,2,,4,5.5\n\"r,2\",\"say \"\"i\"\"\",3,4,5,6,\n", "t.csv");
  ASSERT_EQ(o.num_observations(), 2);
  EXPECT_EQ(o.dim, 2);
  EXPECT_EQ(o.ids[1], "r,2");
  EXPECT_EQ(o.text_columns[0].second[1], "say \"i\"");
  EXPECT_TRUE(std::isnan(o.coords(0, 2)));
  EXPECT_EQ(o.coords(1, 3), 6);
  EXPECT_EQ(o.measure_names, std::vector<std::string>{"JawHei"});
  EXPECT_TRUE(std::isnan(o.measures(1, 0)));
  EXPECT_EQ(o.source_lines, (std::vector<int>{2, 3}));
}

model::Observations Small(int n) {
  std::string csv = "id,a_x,a_y,b_x,b_y,M,C\n";
  for (int i = 0; i < n; ++i)
    csv += "o" + std::to_string(i) + "," + std::to_string(i) + "," + std::to_string(i * i % 7) + "," +
           std::to_string(3 * i % 5) + "," + std::to_string(i % 3) + "," + std::to_string(i * 0.5) + ",4\n";
  return formats::ParseObservations(csv, "small.csv");
}

model::Recipe RecipeText(const std::string& steps) {
  return formats::ParseRecipe("{\"name\":\"r\",\"groups\":{\"g\":[\"a\",\"b\"]},\"steps\":[" + steps + "]}", "r.json").recipe;
}

TEST(ModelErrors, NameTheCause) {
  const model::Observations o = Small(6);
  EXPECT_THAT(ErrorOf([&] { model::BuildModel(o, RecipeText(R"({"type":"pca","group":"lips","param":"L"})")); }),
              HasSubstr("unknown group 'lips'"));
  EXPECT_THAT(ErrorOf([&] { model::BuildModel(o, RecipeText(R"({"type":"measure","column":"JawHei","param":"J"})")); }),
              HasSubstr("unknown measure 'JawHei'"));
  EXPECT_THAT(ErrorOf([&] { model::BuildModel(o, RecipeText(R"({"type":"measure","column":"C","param":"J"})")); }),
              HasSubstr("parameter 'J' has zero variance (measure 'C' is constant)"));
  EXPECT_THAT(ErrorOf([&] {
                model::BuildModel(Small(3), RecipeText(R"({"type":"pca","group":"g","params":["A","B","C"]})"));
              }),
              HasSubstr("3 observations cannot determine 3 parameters"));
  model::Observations holes = o;
  holes.coords.row(2).setConstant(std::numeric_limits<double>::quiet_NaN());
  EXPECT_THAT(ErrorOf([&] { model::BuildModel(holes, RecipeText(R"({"type":"pca","group":"g","param":"A"})")); }),
              HasSubstr("observation 'o2' (small.csv line 4): every point is missing"));
  EXPECT_THAT(ErrorOf([&] {
                model::BuildModel(o, RecipeText(R"({"type":"measure","column":"M","param":"J","decorrelate":["Z"]})"));
              }),
              HasSubstr("'Z' is not an earlier parameter"));
}

TEST(RecipeErrors, NameTheStepAndField) {
  EXPECT_THAT(ErrorOf([] { RecipeText(R"({"type":"pca","grup":"g","param":"A"})"); }),
              HasSubstr("r.json: step 1: unknown field 'grup'"));
  EXPECT_THAT(ErrorOf([] { RecipeText(R"({"type":"pca","group":"g","param":"A"},{"type":"spline","param":"B"})"); }),
              HasSubstr("step 2: unknown type 'spline'"));
  EXPECT_THAT(ErrorOf([] { formats::ParseRecipe("{\n\"steps\": [\n  {,}\n]}", "bad.json"); }),
              HasSubstr("bad.json:3: not valid JSON"));
  EXPECT_THAT(ErrorOf([] { formats::LoadRecipe("nosuch.json"); }), HasSubstr("no such recipe file"));
}

}  // namespace
}  // namespace artiface
