#include "apps/sweep.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "apps/pipeline.h"
#include "common/atomic_file.h"
#include "common/errors.h"
#include "common/scene.h"
#include "common/strict_json.h"

namespace demfem {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Keys in the file's order: the sweep's grid and labels follow the order the user wrote.
using ordered = nlohmann::ordered_json;

template <class Json = json>
Json read_json_file(const std::string& path, const char* what) {
  return read_json_file_strictly<Json>(path, what);
}

// Sets scene["dem"]["time_step_factor"] from "dem.time_step_factor".
void set_dotted(json& scene, const std::string& dotted, const json& value) {
  json* node = &scene;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = dotted.find('.', start);
    const std::string key = dotted.substr(start, dot - start);
    if (key.empty()) throw InputError("vary", "bad key \"" + dotted + "\"");
    if (!node->is_object())
      throw InputError("vary." + dotted, "the scene has a non-object above this key");
    if (dot == std::string::npos) {
      (*node)[key] = value;
      return;
    }
    node = &(*node)[key];
    if (node->is_null()) *node = json::object();
    start = dot + 1;
  }
}

// Scene paths are relative to the scene file; a case scene is written elsewhere, so make them
// absolute against the file they came from.
void absolutise_paths(json& scene, const fs::path& base_dir) {
  const std::pair<const char*, const char*> keys[] = {{"packing", "file"}, {"dem", "area_file"}};
  for (const auto& [section, key] : keys)
    if (scene.contains(section) && scene[section].is_object() && scene[section].contains(key) &&
        scene[section][key].is_string()) {
      const fs::path p = scene[section][key].get<std::string>();
      if (!p.empty() && p.is_relative())
        scene[section][key] = fs::absolute(base_dir / p).lexically_normal().string();
    }
}

std::string value_text(const json& v) {
  return v.is_string() ? v.get<std::string>() : v.dump();
}

}  // namespace

Sweep read_sweep(const std::string& path) {
  const ordered file_in_order = read_json_file<ordered>(path, "sweep file");
  if (!file_in_order.is_object()) throw InputError("", path + ": a sweep file is a JSON object");
  const json file = json::parse(file_in_order.dump());
  const fs::path dir = fs::path(path).parent_path();
  static const std::set<std::string> known{"name", "description", "base",
                                           "vary", "cases",       "report"};
  for (const auto& [key, value] : file.items())
    if (!known.count(key))
      throw InputError(key,
                       "unknown sweep key (known: name, description, base, vary, cases, report)");
  Sweep sweep;
  sweep.source_path = path;
  for (const char* key : {"name", "description"})
    if (file.contains(key) && !file[key].is_string())
      throw InputError(key, "must be a string, got " + file[key].dump());
  if (file.contains("report") && !file["report"].is_object())
    throw InputError("report", "must be an object, got " + file["report"].dump());
  sweep.name = file.value("name", fs::path(path).stem().string());
  sweep.description = file.value("description", std::string());
  sweep.report = file.value("report", json::object());

  if (!file.contains("base")) throw InputError("base", "required: a scene file or a scene object");
  json base;
  if (file["base"].is_string()) {
    const fs::path base_path = dir / file["base"].get<std::string>();
    base = read_json_file(base_path.string(), "base scene");
    absolutise_paths(base, base_path.parent_path());
  } else if (file["base"].is_object()) {
    base = file["base"];
    absolutise_paths(base, dir);
  } else {
    throw InputError("base",
                     "must be a scene file name or a scene object, got " + file["base"].dump());
  }

  // The grid of `vary` (first key slowest), crossed with the explicit `cases` list.
  constexpr std::size_t max_cases = 10000;
  std::vector<ordered> grid{ordered::object()};
  if (file.contains("vary")) {
    if (!file["vary"].is_object()) throw InputError("vary", "must be an object of key: [values]");
    for (const auto& [key, values] : file_in_order["vary"].items()) {
      if (!values.is_array() || values.empty())
        throw InputError("vary." + key,
                         "must be a non-empty array of values, got " + values.dump());
      if (grid.size() * values.size() > max_cases)
        throw InputError("vary", "expands into more than " + std::to_string(max_cases) + " cases");
      sweep.varied.push_back(key);
      std::vector<ordered> next;
      for (const ordered& g : grid)
        for (const ordered& v : values) {
          ordered o = g;
          o[key] = v;
          next.push_back(o);
        }
      grid = std::move(next);
    }
  }
  std::vector<ordered> listed{ordered::object()};
  std::vector<std::string> case_keys;
  if (file.contains("cases")) {
    if (!file["cases"].is_array() || file["cases"].empty())
      throw InputError("cases", "must be a non-empty array of {key: value} objects");
    listed.clear();
    for (std::size_t k = 0; k < file["cases"].size(); ++k) {
      const ordered& c = file_in_order["cases"][k];
      if (!c.is_object())
        throw InputError("cases[" + std::to_string(k) + "]", "must be an object, got " + c.dump());
      for (const auto& [key, value] : c.items())
        if (std::find(case_keys.begin(), case_keys.end(), key) == case_keys.end())
          case_keys.push_back(key);
      listed.push_back(c);
    }
  }
  // The listed cases vary slowest: their keys come first.
  for (const std::string& key : sweep.varied)
    if (std::find(case_keys.begin(), case_keys.end(), key) == case_keys.end())
      case_keys.push_back(key);
  sweep.varied = case_keys;
  if (grid.size() * listed.size() > max_cases)
    throw InputError("vary", "expands into " + std::to_string(grid.size() * listed.size()) +
                                 " cases (at most " + std::to_string(max_cases) + ")");

  for (const ordered& l : listed)
    for (const ordered& g : grid) {
      SweepCase c;
      char id[16];
      std::snprintf(id, sizeof id, "%03zu", sweep.cases.size());
      c.id = id;
      ordered overrides = l;
      for (const auto& [key, value] : g.items()) overrides[key] = value;
      c.overrides = json::parse(overrides.dump());
      c.scene = base;
      for (const auto& [key, value] : overrides.items())
        set_dotted(c.scene, key, json::parse(value.dump()));
      // The base's paths are absolute already; what is still relative came with an override
      // (a key or a whole section) and is relative to the sweep file.
      absolutise_paths(c.scene, dir);
      std::string label;
      for (const auto& [key, value] : overrides.items())
        label += (label.empty() ? "" : ", ") + key + "=" + value_text(json::parse(value.dump()));
      c.scene["name"] = sweep.name + "-" + c.id;
      c.scene["description"] = label.empty() ? "the base scene" : label;
      try {
        Scene scene = parse_scene(c.scene, path);
        // the file must be readable too, and may give the size
        if (scene.packing.kind == "file") apply_packing_box(scene, make_packing(scene));
        validate_run_inputs(scene);
      } catch (const InputError& e) {
        throw InputError("", path + ": case " + c.id + " (" + label + "): " + e.what());
      } catch (const FileError& e) {
        throw FileError(path + ": case " + c.id + " (" + label + "): " + e.what());
      }
      sweep.cases.push_back(std::move(c));
    }
  return sweep;
}

json sweep_row(const SweepCase& c, const json& summary, double seconds) {
  json row;
  row["case"] = c.id;
  for (const auto& [key, value] : c.overrides.items()) row[key] = value;
  for (const char* section : {"dem", "fem", "compare", "areas"}) {
    if (!summary.contains(section)) continue;
    for (const auto& [key, value] : summary[section].items())
      if (value.is_primitive()) row[std::string(section) + "." + key] = value;
  }
  row["label"] = c.scene.value("description", std::string());  // the case's own overrides
  row["scene_file"] = "cases/" + c.id + ".json";
  row["case_seconds"] = seconds;
  return row;
}

void write_sweep_tables(const std::string& directory, const Sweep& sweep,
                        const std::vector<json>& rows) {
  json out;
  out["name"] = sweep.name;
  out["description"] = sweep.description;
  out["source"] = sweep.source_path;
  out["varied"] = sweep.varied;
  out["report"] = sweep.report;
  out["rows"] = rows;
  write_file_atomically(directory + "/sweep.json", out.dump(2) + "\n");

  // CSV: the case and the varied keys first, then every other column in sorted order.
  std::vector<std::string> columns{"case"};
  for (const std::string& k : sweep.varied) columns.push_back(k);
  std::set<std::string> rest;
  for (const json& r : rows)
    for (const auto& [key, value] : r.items())
      if (std::find(columns.begin(), columns.end(), key) == columns.end()) rest.insert(key);
  columns.insert(columns.end(), rest.begin(), rest.end());
  auto cell = [](const json& v) {
    if (v.is_null()) return std::string();
    std::string s = v.is_string() ? v.get<std::string>() : v.dump();
    if (s.find_first_of(",\"\n") != std::string::npos) {
      std::string quoted = "\"";
      for (char ch : s) quoted += ch == '"' ? std::string("\"\"") : std::string(1, ch);
      return quoted + "\"";
    }
    return s;
  };
  std::ostringstream csv;
  for (std::size_t k = 0; k < columns.size(); ++k) csv << (k ? "," : "") << cell(columns[k]);
  csv << "\n";
  for (const json& r : rows) {
    for (std::size_t k = 0; k < columns.size(); ++k)
      csv << (k ? "," : "") << (r.contains(columns[k]) ? cell(r[columns[k]]) : std::string());
    csv << "\n";
  }
  write_file_atomically(directory + "/sweep.csv", csv.str());
}

}  // namespace demfem
