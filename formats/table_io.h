// The observation table (docs/formats.md): CSV with a header row, an `id` column (or, if
// there is none, the first column), point coordinates `<point>_x`, `<point>_y` and for 3D
// `<point>_z`, optional text columns, and numeric measure columns. Empty cell = missing.
#pragma once

#include <filesystem>
#include <string>

#include "model/observations.h"

namespace artiface::formats {

/// Reads an observation table. Throws InputError naming the file, line and column for a
/// malformed file, a non-finite number, a non-numeric coordinate, a duplicate id, ...
model::Observations ReadObservations(const std::filesystem::path& path);

/// Parses an observation table from text; `source` names it in messages.
model::Observations ParseObservations(const std::string& text, const std::string& source);

/// Writes an observation table (coordinates, measures and text columns) as CSV text.
std::string FormatObservations(const model::Observations& obs);

/// Reads a group side file (JSON: group name -> list of point names or 1-based indices, or
/// a single index; optional "points_are_1_based" (default true) and "units") into
/// obs.groups, and returns its "units" (or ""). Throws InputError naming the file and group.
std::string ReadGroupsFile(const std::filesystem::path& path, model::Observations& obs);

}  // namespace artiface::formats
