// Recipes as JSON files (docs/formats.md), and the built-in recipes `av` and `ms`.
#pragma once

#include <filesystem>
#include <string>

#include "model/recipe.h"

namespace artiface::formats {

struct LoadedRecipe {
  model::Recipe recipe;
  std::filesystem::path groups_file;  ///< resolved "groups_file", or empty
  std::string unit;                   ///< "unit", or empty
};

/// Parses a recipe from JSON text. `source` names it in messages; `base_dir` resolves a
/// relative groups_file. Throws InputError naming the source, the step and the field.
LoadedRecipe ParseRecipe(const std::string& text, const std::string& source,
                         const std::filesystem::path& base_dir = {});

/// `av`, `ms` (built in) or the path of a recipe file.
LoadedRecipe LoadRecipe(const std::string& name_or_path);

/// The JSON text of a built-in recipe, or empty if there is none of that name.
std::string BuiltinRecipeText(const std::string& name);

}  // namespace artiface::formats
