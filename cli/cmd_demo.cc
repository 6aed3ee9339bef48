// `artiface demo`: the station's main job on data that needs no hardware. At this stage it
// builds the AV and MS models from a planted synthetic table (known structure), prints
// their reports, the MS-to-AV comparison and a cross-validation.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli/commands.h"
#include "formats/model_io.h"
#include "formats/recipe_io.h"
#include "formats/table_io.h"
#include "model/linear_model.h"
#include "model/planted.h"
#include "model/transform.h"
#include "model/validation.h"
#include "report/plots.h"
#include "report/tables.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::cli {

void RegisterDemoCommand(CLI::App& app) {
  auto out = std::make_shared<std::string>("demo-out");
  auto seed = std::make_shared<unsigned>(1);
  CLI::App* c = app.add_subcommand("demo",
      "Run the pipeline on embedded synthetic data (no hardware): a planted 34-item corpus table, "
      "the AV and MS models, their reports, plots and the MS-to-AV comparison");
  c->add_option("--out", *out, "Folder for the table, models and plots")->capture_default_str();
  c->add_option("--seed", *seed, "Seed of the synthetic data")->capture_default_str();
  c->callback([out, seed] {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::create_directories(*out, ec);
    if (ec) throw InputError(*out + ": cannot create folder: " + ec.message());
    model::PlantedOptions opt;
    opt.seed = *seed;
    const model::PlantedTable planted = model::PlantedArticulation(opt);
    const fs::path table = fs::path(*out) / "articulation.csv";
    WriteFileAtomically(table, formats::FormatObservations(planted.obs));
    const model::Observations obs = formats::ReadObservations(table);
    std::printf("Synthetic corpus: %d observations (34 items), %d points in 3D, measures JawHei JawAdv ProTop LipHei LipTop\n"
                "Table: %s\n\n", obs.num_observations(), obs.num_points(), table.c_str());
    model::LinearModel models[2];
    int k = 0;
    for (const char* name : {"av", "ms"}) {
      model::LinearModel m = model::BuildModel(obs, formats::LoadRecipe(name).recipe);
      m.unit = "mm";
      formats::SaveModel(m, fs::path(*out) / (std::string(name) + ".json"));
      report::WriteModelPlots(m, fs::path(*out) / (std::string(name) + "-plots"), true, true);
      const std::string rep = report::ModelReport(m, report::Format::kTable);
      std::printf("== %s model ==\n%s\n", name, rep.c_str());
      models[k++] = std::move(m);
    }
    const model::ParameterTransform t = model::FitTransform(models[1], models[0], obs);
    std::printf("== MS to AV ==\n%s\n", report::TransformReport(t, "mm", report::Format::kTable).c_str());
    const model::CrossValidation cv =
        model::LeaveOneOut(obs, formats::LoadRecipe("av").recipe, model::HeldOutMode::kMeasure);
    std::printf("== AV, leave-one-out ==\n%s\n",
                report::CrossValidationReport(models[0], cv, report::Format::kTable).c_str());
    std::printf("Models, plots and the table are in %s\n", out->c_str());
  });
}

}  // namespace artiface::cli
