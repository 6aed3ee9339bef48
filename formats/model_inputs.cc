#include "formats/model_inputs.h"

#include "formats/table_io.h"

namespace artiface::formats {

ModelInputs LoadModelInputs(const std::string& data, const std::string& recipe, const std::string& groups,
                            const std::string& unit) {
  ModelInputs in;
  in.recipe = LoadRecipe(recipe);
  in.obs = ReadObservations(data);
  const std::filesystem::path side = !groups.empty() ? std::filesystem::path(groups) : in.recipe.groups_file;
  const std::string side_unit = side.empty() ? std::string() : ReadGroupsFile(side, in.obs);
  in.unit = !unit.empty() ? unit : !side_unit.empty() ? side_unit : in.recipe.unit;
  return in;
}

}  // namespace artiface::formats
