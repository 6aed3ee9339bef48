// `artiface model ...`: build, report, plot, compare, cross-validate, predict-group,
// invert and synthesize.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "cli/commands.h"
#include "formats/csv.h"
#include "formats/model_inputs.h"
#include "formats/model_io.h"
#include "formats/recipe_io.h"
#include "formats/table_io.h"
#include "model/group_predictor.h"
#include "model/linear_model.h"
#include "model/transform.h"
#include "model/validation.h"
#include "report/plots.h"
#include "report/tables.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace artiface::cli {
namespace {

namespace fs = std::filesystem;

struct DataOptions {
  std::string data;
  std::string recipe = "av";
  std::string groups;
  std::string unit;
};

void AddDataOptions(CLI::App* cmd, DataOptions& o) {
  cmd->add_option("--data", o.data, "Observation table (CSV, docs/formats.md)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--recipe", o.recipe, "Recipe: av, ms (built in) or a recipe file (JSON)")->capture_default_str();
  cmd->add_option("--groups", o.groups, "Group side file (JSON); overrides the recipe's groups_file");
  cmd->add_option("--unit", o.unit, "Unit of the coordinates, for reports (default: from the groups file or recipe)");
}

formats::ModelInputs LoadInputs(const DataOptions& o) {
  return formats::LoadModelInputs(o.data, o.recipe, o.groups, o.unit);
}

void Print(const std::string& s) {
  std::fwrite(s.data(), 1, s.size(), stdout);
  std::fflush(stdout);
}

std::string FormatHelp() { return "Output format: table, csv or json"; }

}  // namespace

void RegisterModelCommands(CLI::App& app) {
  CLI::App* model_cmd = app.add_subcommand("model", "Build, report and use linear articulatory models (guided PCA)");
  model_cmd->require_subcommand(1);

  // build
  {
    auto o = std::make_shared<DataOptions>();
    auto out = std::make_shared<std::string>();
    auto fmt = std::make_shared<std::string>("table");
    auto quiet = std::make_shared<bool>(false);
    CLI::App* c = model_cmd->add_subcommand("build", "Build a model from an observation table by a recipe");
    AddDataOptions(c, *o);
    c->add_option("--out", *out, "Model file to write (JSON); written only if the build succeeds")->required();
    c->add_option("--format", *fmt, FormatHelp() + " of the report printed after the build")->capture_default_str();
    c->add_flag("--quiet", *quiet, "Print no report");
    c->callback([o, out, fmt, quiet] {
      const report::Format f = report::ParseFormat(*fmt);
      formats::ModelInputs l = LoadInputs(*o);
      model::LinearModel m = model::BuildModel(l.obs, l.recipe.recipe);
      m.unit = l.unit;
      formats::SaveModel(m, *out);
      if (!*quiet) Print(report::ModelReport(m, f));
    });
  }
  // report
  {
    auto path = std::make_shared<std::string>();
    auto fmt = std::make_shared<std::string>("table");
    CLI::App* c = model_cmd->add_subcommand("report", "Print a model's variance explained, RMS and correlations");
    c->add_option("model", *path, "Model file (JSON)")->required()->check(CLI::ExistingFile);
    c->add_option("--format", *fmt, FormatHelp() + " (csv columns: step, variance_pct, cumulative_pct, cumulative_rms, cumulative_rms_point)")
        ->capture_default_str();
    c->callback([path, fmt] { Print(report::ModelReport(formats::LoadModel(*path), report::ParseFormat(*fmt))); });
  }
  // plot
  {
    auto path = std::make_shared<std::string>();
    auto out = std::make_shared<std::string>();
    auto nom = std::make_shared<bool>(false);
    auto ell = std::make_shared<bool>(false);
    CLI::App* c = model_cmd->add_subcommand("plot", "Draw nomograms and dispersion ellipses as PNG and SVG (front and profile views for 3D data)");
    c->add_option("model", *path, "Model file (JSON)")->required()->check(CLI::ExistingFile);
    c->add_flag("--nomograms", *nom, "Each parameter from -3 to +3 standard deviations, the others at 0; also nomograms.csv");
    c->add_flag("--ellipses", *ell, "Ellipses at +-1 standard deviation of each point, data and residuals");
    c->add_option("--out", *out, "Folder to write into (created if needed)")->required();
    c->callback([path, out, nom, ell] {
      if (!*nom && !*ell) throw InputError("model plot: choose --nomograms, --ellipses or both");
      for (const fs::path& p : report::WriteModelPlots(formats::LoadModel(*path), *out, *nom, *ell))
        std::printf("%s\n", p.c_str());
    });
  }
  // compare
  {
    auto from = std::make_shared<std::string>();
    auto to = std::make_shared<std::string>();
    auto data = std::make_shared<std::string>();
    auto fmt = std::make_shared<std::string>("table");
    CLI::App* c = model_cmd->add_subcommand("compare",
        "Fit the linear transform from one model's parameters to another's (e.g. MS to AV) on the same observations; "
        "print correlations and the RMS of reconstructing through it");
    c->alias("transform");
    c->add_option("--from", *from, "Model whose parameters are transformed")->required()->check(CLI::ExistingFile);
    c->add_option("--to", *to, "Model whose parameters are predicted")->required()->check(CLI::ExistingFile);
    c->add_option("--data", *data, "The observation table both were built from")->required()->check(CLI::ExistingFile);
    c->add_option("--format", *fmt, FormatHelp())->capture_default_str();
    c->callback([from, to, data, fmt] {
      const report::Format f = report::ParseFormat(*fmt);
      const model::LinearModel a = formats::LoadModel(*from), b = formats::LoadModel(*to);
      const model::ParameterTransform t = model::FitTransform(a, b, formats::ReadObservations(*data));
      Print(report::TransformReport(t, b.unit, f));
    });
  }
  // cross-validate
  {
    auto o = std::make_shared<DataOptions>();
    auto mode = std::make_shared<std::string>("measure");
    auto fmt = std::make_shared<std::string>("table");
    CLI::App* c = model_cmd->add_subcommand("cross-validate",
        "Leave-one-observation-out cross-validation of a recipe: held-out variance explained and RMS per step");
    AddDataOptions(c, *o);
    c->add_option("--mode", *mode, "How held-out parameters are found: measure (by their definitions) or invert (least squares)")
        ->check(CLI::IsMember({"measure", "invert"}))->capture_default_str();
    c->add_option("--format", *fmt, FormatHelp() + " (csv columns: step, cumulative_pct, cumulative_rms)")->capture_default_str();
    c->callback([o, mode, fmt] {
      const report::Format f = report::ParseFormat(*fmt);
      formats::ModelInputs l = LoadInputs(*o);
      model::LinearModel full = model::BuildModel(l.obs, l.recipe.recipe);
      full.unit = l.unit;
      const model::CrossValidation cv = model::LeaveOneOut(
          l.obs, l.recipe.recipe, *mode == "invert" ? model::HeldOutMode::kInvert : model::HeldOutMode::kMeasure);
      Print(report::CrossValidationReport(full, cv, f));
    });
  }
  // predict-group
  {
    auto o = std::make_shared<DataOptions>();
    auto from = std::make_shared<std::string>();
    auto to = std::make_shared<std::string>();
    auto out = std::make_shared<std::string>();
    auto fmt = std::make_shared<std::string>("table");
    CLI::App* c = model_cmd->add_subcommand("predict-group",
        "Fit a ridge-regularised linear predictor of one point group from another (e.g. the incisor from the skin), "
        "lambda chosen by leave-one-out; print the held-out RMS");
    AddDataOptions(c, *o);
    c->add_option("--from", *from, "Input group")->required();
    c->add_option("--to", *to, "Output group")->required();
    c->add_option("--out", *out, "Predictor file to write (JSON)");
    c->add_option("--format", *fmt, FormatHelp() + " (csv: the lambda curve)")->capture_default_str();
    c->callback([o, from, to, out, fmt] {
      const report::Format f = report::ParseFormat(*fmt);
      formats::ModelInputs l = LoadInputs(*o);
      const auto groups = model::ResolveGroups(l.recipe.recipe, l.obs);
      auto group = [&](const std::string& name) -> std::vector<int> {
        auto it = groups.find(name);
        if (it == groups.end())
          throw InputError("predict-group: unknown group '" + name + "' (define it in the recipe or --groups)");
        return it->second;
      };
      const model::GroupPredictor gp = model::FitGroupPredictor(l.obs, group(*from), group(*to), *from, *to);
      if (!out->empty()) WriteFileAtomically(*out, formats::FormatGroupPredictor(gp, l.obs.point_names));
      Print(report::GroupPredictorReport(gp, l.unit, f));
    });
  }
  // invert
  {
    auto path = std::make_shared<std::string>();
    auto data = std::make_shared<std::string>();
    auto out = std::make_shared<std::string>();
    auto method = std::make_shared<std::string>("invert");
    CLI::App* c = model_cmd->add_subcommand("invert",
        "The parameters of each observation of a table (possibly with missing points), as CSV: id, parameters, rms");
    c->add_option("model", *path, "Model file (JSON)")->required()->check(CLI::ExistingFile);
    c->add_option("--data", *data, "Observation table with the model's points")->required()->check(CLI::ExistingFile);
    c->add_option("--method", *method, "invert (least squares over the available coordinates) or measure (the definitions)")
        ->check(CLI::IsMember({"invert", "measure"}))->capture_default_str();
    c->add_option("--out", *out, "CSV file to write (default: standard output)");
    c->callback([path, data, out, method] {
      const model::LinearModel m = formats::LoadModel(*path);
      const model::Observations obs = formats::ReadObservations(*data);
      if (obs.point_names != m.point_names || obs.dim != m.dim)
        throw InputError(*data + ": its points differ from those of the model " + *path);
      const model::Inverter inv(m);
      formats::CsvWriter w;
      std::vector<std::string> head{"id"};
      for (const auto& p : m.params) head.push_back(p.name);
      head.push_back("rms");
      w.Row(head);
      for (int i = 0; i < obs.num_observations(); ++i) {
        const Eigen::VectorXd x = obs.coords.row(i).transpose();
        Eigen::VectorXd p;
        try {
          p = *method == "measure" ? model::MeasureParameters(m, x, model::MeasuresFor(m, obs, i)) : inv.Solve(x);
        } catch (const InputError& e) {
          throw InputError(obs.Describe(i) + ": " + e.what());
        }
        std::vector<std::string> row{obs.ids[static_cast<size_t>(i)]};
        for (Eigen::Index k = 0; k < p.size(); ++k) row.push_back(formats::FormatNumber(p(k)));
        row.push_back(formats::FormatNumber(inv.ResidualRms(x, p)));
        w.Row(row);
      }
      if (out->empty()) Print(w.str());
      else WriteFileAtomically(*out, w.str());
    });
  }
  // synthesize
  {
    auto path = std::make_shared<std::string>();
    auto values = std::make_shared<std::vector<std::string>>();
    CLI::App* c = model_cmd->add_subcommand("synthesize",
        "The configuration for given parameter values (NAME=VALUE in standard deviations; others 0), as CSV: point, x, y[, z]");
    c->add_option("model", *path, "Model file (JSON)")->required()->check(CLI::ExistingFile);
    c->add_option("values", *values, "Parameter values, e.g. jaw1=2 lip1=-1");
    c->callback([path, values] {
      const model::LinearModel m = formats::LoadModel(*path);
      Eigen::VectorXd p = Eigen::VectorXd::Zero(m.num_params());
      for (const std::string& kv : *values) {
        const auto eq = kv.find('=');
        double v = 0;
        bool fin = false;
        if (eq == std::string::npos || !formats::ParseNumber(kv.substr(eq + 1), &v, &fin) || !fin)
          throw InputError("synthesize: '" + kv + "' is not NAME=NUMBER");
        const int q = m.ParamIndex(kv.substr(0, eq));
        if (q < 0) throw InputError("synthesize: the model has no parameter '" + kv.substr(0, eq) + "'");
        p(q) = v * m.params[static_cast<size_t>(q)].sd;
      }
      const Eigen::VectorXd x = m.Synthesize(p);
      formats::CsvWriter w;
      std::vector<std::string> head{"point", "x", "y"};
      if (m.dim == 3) head.push_back("z");
      w.Row(head);
      for (int pt = 0; pt < m.num_points(); ++pt) {
        std::vector<std::string> row{m.point_names[static_cast<size_t>(pt)]};
        for (int a = 0; a < m.dim; ++a) row.push_back(formats::FormatNumber(x(pt * m.dim + a)));
        w.Row(row);
      }
      Print(w.str());
    });
  }
}

}  // namespace artiface::cli
