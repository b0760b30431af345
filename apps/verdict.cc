#include "apps/verdict.h"

#include <cmath>

namespace demfem {

using nlohmann::json;

namespace {

// Why a figure has no value: the DEM's recorded reason, or the missing stage.
std::string missing_reason(const json& summary, const VerdictFigure& f) {
  if (!summary.contains(f.section)) return std::string("no ") + f.section + " stage in this run";
  const json& section = summary[f.section];
  if (section.contains("skipped")) return section["skipped"].get<std::string>();
  const std::string measure = std::string(f.key).substr(0, std::string(f.key).rfind("_error"));
  if (section.contains("undefined") && section["undefined"].contains(measure))
    return section["undefined"][measure].get<std::string>();
  return std::string("no ") + f.section + "." + f.key;
}

}  // namespace

json make_verdict(const Scene& scene, const json& summary) {
  json rows = json::array(), failed = json::array();
  long judged = 0;
  const auto& figures = verdict_figures();
  for (std::size_t k = 0; k < figures.size(); ++k) {
    const VerdictFigure& f = figures[k];
    const double tolerance = scene.verdict.tolerance.at(k).second;
    if (std::isnan(tolerance)) continue;  // not judged
    json row = {{"figure", f.name},
                {"key", std::string(f.section) + "." + f.key},
                {"tolerance", tolerance}};
    const json* value = nullptr;
    if (summary.contains(f.section) && summary[f.section].contains(f.key))
      value = &summary[f.section][f.key];
    if (value && value->is_number()) {
      const double v = value->get<double>();
      const bool pass = std::abs(v) <= tolerance;
      row["value"] = v;
      row["status"] = pass ? "pass" : "fail";
      ++judged;
      if (!pass) failed.push_back(f.name);
    } else {
      row["value"] = nullptr;
      row["status"] = "n/a";
      row["reason"] = missing_reason(summary, f);
    }
    rows.push_back(row);
  }
  json v;
  v["pass"] = failed.empty() && judged > 0;
  v["failed"] = failed;
  v["judged"] = judged;
  v["rows"] = rows;
  if (judged == 0) v["reason"] = "no judged figure has a value";
  return v;
}

}  // namespace demfem
