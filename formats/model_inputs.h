// What building a model reads: an observation table, a recipe, and the group side file,
// with the unit of the coordinates resolved once for the command line and the GUI.
#pragma once

#include <string>

#include "formats/recipe_io.h"
#include "model/observations.h"

namespace artiface::formats {

struct ModelInputs {
  model::Observations obs;  ///< with the side file's groups
  LoadedRecipe recipe;
  std::string unit;         ///< `unit` if given, else the side file's, else the recipe's
};

/// Reads the table `data` and the recipe (`av`, `ms` or a file); then the group side file
/// `groups` if given, else the recipe's `groups_file`. Throws InputError naming the file.
ModelInputs LoadModelInputs(const std::string& data, const std::string& recipe,
                            const std::string& groups = "", const std::string& unit = "");

}  // namespace artiface::formats
