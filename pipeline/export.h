// Exports of a processed session (docs/formats.md): the markers of every take as CSV, one
// take's markers as an OpenSim TRC file, and the session report as one self-contained HTML
// page (Table 1 of each model, nomograms and ellipses as inline SVG, calibration residuals).
// The articulation table itself is formats::FormatObservations of AssembleTable.
#pragma once

#include <cstdint>
#include <string>

#include "session/store.h"

namespace artiface::pipeline {

/// Every tracked frame of every take: take, item, attempt, frame, time_s, flags, then
/// <point>_x, <point>_y, <point>_z (head frame, mm; empty where missing) and the measures.
std::string FormatMarkersCsv(session::SessionStore& store);

/// One take's points as OpenSim TRC (PathFileType 4, tab-separated, mm, head frame; an empty
/// field where a point is missing). Throws InputError if the take has no tracked frame.
std::string FormatTrc(session::SessionStore& store, std::int64_t take_id,
                      const std::string& file_name);

/// The session report (HTML, no external file).
std::string FormatSessionReport(session::SessionStore& store);

}  // namespace artiface::pipeline
