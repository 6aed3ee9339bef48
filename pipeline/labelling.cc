#include "pipeline/labelling.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include "tracking/layout.h"
#include "util/error.h"

namespace artiface::pipeline {

std::vector<std::string> LabellingMarkers(const std::string& layout_json,
                                          const std::string& source) {
  const tracking::TrackingLayout layout = tracking::TrackingLayoutFromJson(layout_json, source);
  std::vector<std::string> out;
  for (tracking::MarkerKind k : {tracking::MarkerKind::kReference, tracking::MarkerKind::kSkin,
                                 tracking::MarkerKind::kSplint})
    for (int i : layout.IndicesOf(k)) out.push_back(layout.markers[static_cast<size_t>(i)].name);
  return out;
}

std::array<int, 2> ReferencesClicked(const std::vector<session::MarkerLabel>& labels) {
  std::array<int, 2> n{0, 0};
  for (const char* ref : kReferenceMarkers)
    for (int v = 0; v < 2; ++v)
      if (std::any_of(labels.begin(), labels.end(), [&](const session::MarkerLabel& l) {
            return l.marker == ref && l.view == v;
          }))
        ++n[static_cast<size_t>(v)];
  return n;
}

std::string ReferenceSummary(const std::vector<session::MarkerLabel>& labels) {
  const std::array<int, 2> n = ReferencesClicked(labels);
  std::string s = "ref1 ref2 ref3: front " + std::to_string(n[0]) + "/3, profile " +
                  std::to_string(n[1]) + "/3";
  const char* few = n[0] < 3 && n[1] < 3 ? "front and profile views"
                    : n[0] < 3           ? "front view"
                    : n[1] < 3           ? "profile view"
                                         : nullptr;
  if (few)
    s += std::string("; warning: fewer than three references in the ") + few +
         " (the tracking starts from the head frame of the three references in both views)";
  return s;
}

void CheckLabels(const std::vector<session::MarkerLabel>& labels,
                 const std::vector<std::string>& markers,
                 const std::function<std::string(size_t)>& where) {
  auto name = [&](size_t i) { return where ? where(i) : "click " + std::to_string(i + 1); };
  std::set<std::pair<std::string, int>> seen;
  for (size_t i = 0; i < labels.size(); ++i) {
    const session::MarkerLabel& l = labels[i];
    if (l.marker.empty()) throw InputError(name(i) + ": no marker name");
    if (l.view != 0 && l.view != 1)
      throw InputError(name(i) + ": view must be front (0) or profile (1)");
    if (!std::isfinite(l.x) || !std::isfinite(l.y))
      throw InputError(name(i) + ": x and y must be finite numbers");
    if (!markers.empty() && std::find(markers.begin(), markers.end(), l.marker) == markers.end())
      throw InputError(name(i) + ": '" + l.marker + "' is not a marker of the bead layout");
    if (!seen.insert({l.marker, l.view}).second)
      throw InputError(name(i) + ": " + l.marker + " is clicked twice in the " +
                       (l.view ? "profile" : "front") + " view");
  }
}

std::string TakeDisplayName(session::SessionStore& store, const session::Take& take) {
  std::string code = "?";
  for (const auto& it : store.Corpus())
    if (it.id == take.item_id) code = it.code;
  return "take " + std::to_string(take.id) + " (" + code + ", attempt " +
         std::to_string(take.attempt) + ")";
}

RelabelResult SetTakeLabelling(session::SessionStore& store, const std::string& db_name,
                               std::int64_t take_id,
                               const std::vector<session::MarkerLabel>& labels, bool discard_edits,
                               const std::function<std::string(size_t)>& where) {
  const std::optional<session::Take> take = store.GetTake(take_id);
  if (!take) throw InputError(db_name + ": no take " + std::to_string(take_id));
  std::vector<std::string> markers;
  if (const auto layout = store.StationFile("bead_layout"))
    markers = LabellingMarkers(*layout, db_name + ": station file 'bead_layout'");
  CheckLabels(labels, markers, where);
  const session::SessionStore::TakeEdits e = store.EditsOf(take_id);
  const bool has_results = e.results > 0 || take->status == "tracked";
  if (has_results && (e.corrections > 0 || e.validations > 0) && !discard_edits)
    throw InputError(TakeDisplayName(store, *take) + ": " + std::to_string(e.corrections) +
                     " correction(s) and " + std::to_string(e.validations) +
                     " accepted or rejected frame(s) were made on its tracked results, which the "
                     "next processing replaces; nothing was written (confirm, or give "
                     "--discard-edits, to delete them and store the labelling)");
  RelabelResult r;
  r.retrack = store.RelabelTake(take_id, labels, discard_edits && has_results);
  if (discard_edits && has_results) {
    r.discarded_corrections = e.corrections;
    r.discarded_validations = e.validations;
  }
  return r;
}

}  // namespace artiface::pipeline
