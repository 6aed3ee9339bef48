#include "pipeline/export.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include <nlohmann/json.hpp>

#include "formats/csv.h"
#include "formats/model_io.h"
#include "model/nomogram.h"
#include "pipeline/assemble.h"
#include "report/plots.h"
#include "report/tables.h"
#include "util/error.h"

namespace artiface::pipeline {
namespace {

std::string Num(double v, const char* fmt = "%.4f") {
  if (!std::isfinite(v)) return "";
  char b[40];
  std::snprintf(b, sizeof b, fmt, v);
  return b;
}

std::string Html(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else
      o += c;
  }
  return o;
}

std::map<std::int64_t, std::string> ItemCodes(session::SessionStore& s) {
  std::map<std::int64_t, std::string> m;
  for (const auto& it : s.Corpus()) m[it.id] = it.code;
  return m;
}

// The calibration residuals as a scatter plot per view (inline SVG), px.
std::string ResidualSvg(const nlohmann::json& residuals, int view, double scale_px) {
  const int size = 240;
  std::string o = "<svg xmlns='http://www.w3.org/2000/svg' width='" + std::to_string(size) +
                  "' height='" + std::to_string(size) +
                  "'><rect width='100%' height='100%' fill='white' stroke='#888'/>";
  o += "<line x1='0' y1='120' x2='240' y2='120' stroke='#ccc'/><line x1='120' y1='0' x2='120' "
       "y2='240' stroke='#ccc'/>";
  for (const auto& r : residuals) {
    if (r[0].get<int>() != view) continue;
    const double x = 120 + 110 * r[1].get<double>() / scale_px,
                 y = 120 - 110 * r[2].get<double>() / scale_px;
    o += "<circle cx='" + Num(x, "%.1f") + "' cy='" + Num(y, "%.1f") + "' r='1' fill='#236'/>";
  }
  o += "<text x='4' y='14' font-size='11'>" + std::string(view == 0 ? "front" : "profile") +
       ", full scale ±" + Num(scale_px, "%.2f") + " px</text></svg>";
  return o;
}

}  // namespace

std::string FormatMarkersCsv(session::SessionStore& s) {
  const ResultLayout layout = GetResultLayout(s);
  const auto codes = ItemCodes(s);
  formats::CsvWriter w;
  std::vector<std::string> head{"take", "item", "attempt", "frame", "time_s", "flags"};
  for (const auto& p : layout.points)
    for (const char* a : {"_x", "_y", "_z"}) head.push_back(p + a);
  for (const auto& m : layout.measures) head.push_back(m);
  head.push_back("incisor_source");
  w.Row(head);
  for (const session::Take& t : s.Takes()) {
    const auto frames = s.Frames(t.id);
    for (const session::FrameResult& r : s.Results(t.id)) {
      double time_s = 0;
      if (r.frame_index < static_cast<int>(frames.size()) && !frames.empty())
        time_s =
            1e-9 * static_cast<double>(frames[static_cast<size_t>(r.frame_index)].timestamp_ns -
                                       frames[0].timestamp_ns);
      std::vector<std::string> row{
          std::to_string(t.id),      codes.count(t.item_id) ? codes.at(t.item_id) : "",
          std::to_string(t.attempt), std::to_string(r.frame_index),
          Num(time_s, "%.6f"),       std::to_string(r.flags)};
      for (double v : r.points) row.push_back(Num(v));
      for (double v : r.measures) row.push_back(Num(v));
      row.push_back(QualityString(r.quality_json, "incisor_source"));
      w.Row(row);
    }
  }
  return w.str();
}

std::string FormatTrc(session::SessionStore& s, std::int64_t take_id,
                      const std::string& file_name) {
  const ResultLayout layout = GetResultLayout(s);
  const auto results = s.Results(take_id);
  if (results.empty())
    throw InputError(s.db().path() + ": take " + std::to_string(take_id) + " has no tracked frame");
  const auto frames = s.Frames(take_id);
  double rate = 0;
  if (frames.size() >= 2) {
    const double span =
        1e-9 * static_cast<double>(frames.back().timestamp_ns - frames.front().timestamp_ns);
    if (span > 0) rate = static_cast<double>(frames.size() - 1) / span;
  }
  if (rate <= 0) rate = 60;
  const size_t np = layout.points.size();
  std::string o = "PathFileType\t4\t(X/Y/Z)\t" + file_name + "\n";
  o += "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigN"
       "umFrames\n";
  const std::string r = Num(rate, "%.3f");
  o += r + "\t" + r + "\t" + std::to_string(results.size()) + "\t" + std::to_string(np) + "\tmm\t" +
       r + "\t1\t" + std::to_string(results.size()) + "\n";
  o += "Frame#\tTime";
  for (const auto& p : layout.points) o += "\t" + p + "\t\t";
  o += "\n\t";
  for (size_t i = 1; i <= np; ++i) {
    const std::string k = std::to_string(i);
    o += "\tX" + k + "\tY" + k + "\tZ" + k;
  }
  o += "\n\n";
  for (const session::FrameResult& fr : results) {
    double time_s = static_cast<double>(fr.frame_index) / rate;
    if (fr.frame_index < static_cast<int>(frames.size()))
      time_s = 1e-9 * static_cast<double>(frames[static_cast<size_t>(fr.frame_index)].timestamp_ns -
                                          frames[0].timestamp_ns);
    o += std::to_string(fr.frame_index + 1) + "\t" + Num(time_s, "%.6f");
    for (size_t c = 0; c < 3 * np; ++c)
      o += "\t" + (c < fr.points.size() ? Num(fr.points[c]) : std::string());
    o += "\n";
  }
  return o;
}

std::string FormatSessionReport(session::SessionStore& s) {
  std::string o =
      "<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>Artiface session report</title>"
      "<style>body{font-family:sans-serif;max-width:1100px;margin:2em "
      "auto}pre{background:#f4f4f4;padding:8px}"
      "td,th{padding:2px 8px;text-align:right}svg{margin:4px}</style></head><body>\n";
  o += "<h1>Session report</h1>\n<p>Session " + Html(s.db().path()) + "; speaker " +
       Html(s.Speaker().value_or("(none)")) + "; " + std::to_string(s.Corpus().size()) +
       " corpus items, " + std::to_string(s.Takes().size()) + " takes.</p>\n";

  // Calibration.
  o += "<h2>Calibration</h2>\n";
  session::Statement& cs =
      s.db().Prepare("SELECT summary FROM calibrations ORDER BY id DESC LIMIT 1");
  std::string summary;
  if (cs.Step()) summary = cs.Text(0);
  cs.Reset();
  const auto cj = nlohmann::json::parse(summary.empty() ? "{}" : summary, nullptr, false);
  if (summary.empty()) {
    o += "<p>No calibration.</p>\n";
  } else if (!cj.is_object() || !cj.contains("rms_px")) {
    o += "<p>The calibration was given with the session (no residuals stored).</p>\n";
  } else {
    o += "<table><tr><th>model</th><th>residual sigma (px)</th><th>RMS front (px)</th><th>RMS "
         "profile (px)</th>"
         "<th>points front</th><th>points profile</th><th>frames</th></tr><tr><td>" +
         Html(cj.value("used", "")) + "</td><td>" + Num(cj.value("sigma_px", NAN)) + "</td><td>" +
         Num(cj["rms_px"].value("front", NAN)) + "</td><td>" +
         Num(cj["rms_px"].value("profile", NAN)) + "</td><td>" +
         std::to_string(cj["points"].value("front", 0)) + "</td><td>" +
         std::to_string(cj["points"].value("profile", 0)) + "</td><td>" +
         std::to_string(cj.value("frames_used", 0)) + "</td></tr></table>\n";
    if (cj.contains("residuals") && !cj["residuals"].empty()) {
      double mx = 0;
      for (const auto& r : cj["residuals"])
        mx = std::max({mx, std::abs(r[1].get<double>()), std::abs(r[2].get<double>())});
      o += "<p>Residuals (projected minus detected) of every inlier observation:</p>\n" +
           ResidualSvg(cj["residuals"], 0, mx) + ResidualSvg(cj["residuals"], 1, mx) + "\n";
    }
  }

  // Tracking and the table.
  o += "<h2>Tracking</h2>\n";
  session::Statement& ts = s.db().Prepare(
      "SELECT COUNT(*), SUM(flags & 2 = 0), SUM(flags & 1 != 0), SUM(flags & 4 != 0), "
      "SUM(quality LIKE '%\"incisor_source\":\"predicted\"%') FROM frame_results");
  ts.Step();
  o += "<p>" + std::to_string(ts.Int(0)) + " frames tracked; " + std::to_string(ts.Int(1)) +
       " with a head frame; " + std::to_string(ts.Int(2)) + " with a marker missing; " +
       std::to_string(ts.Int(3)) + " without the lips (not tracked yet)";
  if (ts.Int(4) > 0)
    o += "; " + std::to_string(ts.Int(4)) +
         " with the incisor predicted from the skin beads (no splint pose)";
  o += ".</p>\n";
  ts.Reset();
  if (const auto info = s.StepDone("models")) {
    const auto j = nlohmann::json::parse(*info, nullptr, false);
    if (j.is_object()) {
      o += "<p>Articulation table: " + std::to_string(j.value("items", 0)) + " items.</p>\n";
      if (j.contains("missing") && !j["missing"].empty()) {
        o += "<p>Missing from the table:</p><ul>";
        for (const auto& m : j["missing"]) o += "<li>" + Html(m.get<std::string>()) + "</li>";
        o += "</ul>\n";
      }
      if (j.contains("models")) {
        o += "<ul>";
        for (const auto& el : j["models"].items())
          o += "<li>" + Html(el.value().get<std::string>()) + "</li>";
        o += "</ul>\n";
      }
    }
  }

  // Models.
  for (const char* name : {"av", "ms"}) {
    const auto text = s.LatestModel(name);
    o += std::string("<h2>") + (std::string(name) == "av" ? "AV" : "MS") + " model</h2>\n";
    if (!text) {
      o += "<p>Not built.</p>\n";
      continue;
    }
    const model::LinearModel m = formats::ParseModel(*text, s.db().path() + ": model " + name);
    o +=
        "<h3>Table 1</h3><pre>" + Html(report::ModelReport(m, report::Format::kTable)) + "</pre>\n";
    for (const model::Projection& proj : model::ProjectionsFor(m.dim)) {
      o += "<h3>Nomograms, " + Html(proj.name) + "</h3>\n" +
           report::RenderSvg(report::NomogramFigure(m, proj)) + "\n";
      o += "<h3>Ellipses, " + Html(proj.name) + "</h3>\n" +
           report::RenderSvg(report::EllipseFigure(m, proj)) + "\n";
    }
  }
  o += "</body></html>\n";
  return o;
}

}  // namespace artiface::pipeline
