// The initial labelling of a take (clicks on markers in its first frame, per view) as
// `artiface session set-labels` and the Studio's Label page store it: the markers that can be
// clicked (the bead layout's, the references first), the check of the clicks, the count of
// references clicked per view, and the store, which sets a tracked take back to be tracked
// again and refuses, unless told, when that would replace corrections or validations.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "session/store.h"

namespace artiface::pipeline {

/// The three head references: clicked in both views (six clicks) they label a take.
inline constexpr std::array<const char*, 3> kReferenceMarkers{"ref1", "ref2", "ref3"};

/// The markers of a bead layout's text that can be clicked: the references, then the skin
/// beads, then the splint markers, each in file order. Throws InputError naming `source`.
std::vector<std::string> LabellingMarkers(const std::string& layout_json,
                                          const std::string& source);

/// How many of ref1..ref3 the clicks hold in each view (0 front, 1 profile).
std::array<int, 2> ReferencesClicked(const std::vector<session::MarkerLabel>& labels);
/// "ref1 ref2 ref3: front 3/3, profile 2/3", and a warning if a view has fewer than three.
std::string ReferenceSummary(const std::vector<session::MarkerLabel>& labels);

/// Checks clicks: view 0 or 1, finite x and y, no marker twice in a view and, when
/// `markers` is not empty, each a marker of it. `where(i)` names click i in the message
/// (e.g. "L.csv:4"). Throws InputError.
void CheckLabels(const std::vector<session::MarkerLabel>& labels,
                 const std::vector<std::string>& markers,
                 const std::function<std::string(size_t)>& where);

struct RelabelResult {
  bool retrack = false;  ///< the take had results: the next processing tracks it again
  int discarded_corrections = 0, discarded_validations = 0;
};

/// Stores a take's labelling (session::SessionStore::RelabelTake, one transaction), after
/// CheckLabels against the session's bead layout (if it has one). If the take has results and
/// corrections or validations made on them, and `discard_edits` is false, throws InputError
/// saying how many (and writes nothing): tracking the take again would replace them.
/// `db_name` names the session in messages.
RelabelResult SetTakeLabelling(session::SessionStore& store, const std::string& db_name,
                               std::int64_t take_id,
                               const std::vector<session::MarkerLabel>& labels, bool discard_edits,
                               const std::function<std::string(size_t)>& where = {});

/// "take 3 (apa, attempt 1)".
std::string TakeDisplayName(session::SessionStore& store, const session::Take& take);

}  // namespace artiface::pipeline
