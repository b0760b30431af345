#include "common/output_dir.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "common/atomic_file.h"
#include "common/errors.h"

namespace demfem {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void refuse(const std::string& out, const std::string& why) {
  throw InputError("--out", "\"" + out + "\" " + why);
}

// The absolute path with every existing part's symbolic links resolved.
fs::path resolved(const fs::path& p) {
  std::error_code ec;
  fs::path r = fs::weakly_canonical(fs::absolute(p, ec), ec);
  return ec ? fs::absolute(p).lexically_normal() : r;
}

bool is_same_or_ancestor(const fs::path& ancestor, const fs::path& p) {
  auto a = ancestor.begin(), b = p.begin();
  for (; a != ancestor.end(); ++a, ++b)
    if (b == p.end() || *a != *b) return false;
  return true;
}

// Refusals shared by output directories and files.
void check_common(const std::string& out, const fs::path& p,
                  const std::vector<std::string>& inputs) {
  if (out.empty()) refuse(out, "is empty: give the output path");
  if (p.empty() || p == "." || p == ".." || p.filename() == "." || p.filename() == "..")
    refuse(out, "names the current directory or a parent of it");
  std::error_code ec;
  if (fs::is_symlink(fs::symlink_status(p, ec)))
    refuse(out, "is a symbolic link: give the path it stands for (or a new one)");
  const fs::path abs = resolved(p);
  if (abs == abs.root_path()) refuse(out, "is the root directory");
  const fs::path cwd = resolved(fs::current_path(ec));
  if (!ec && is_same_or_ancestor(abs, cwd))
    refuse(out, "is the current directory or a parent of it");
  for (const std::string& input : inputs) {
    if (input.empty()) continue;
    const fs::path in = resolved(input);
    if (in == abs) refuse(out, "is the input " + input);
    if (is_same_or_ancestor(abs, in)) refuse(out, "holds the input " + input);
  }
  // The nearest existing directory above it must be writable: the result is renamed there.
  fs::path parent = abs.parent_path();
  while (!parent.empty() && !fs::exists(parent, ec) && parent != parent.root_path())
    parent = parent.parent_path();
  if (!fs::is_directory(parent, ec)) refuse(out, "is inside " + parent.string() + ", a file");
  if (::access(parent.c_str(), W_OK | X_OK) != 0)
    refuse(out, "cannot be created: no write permission in " + parent.string());
}

}  // namespace

std::string normalized_output_path(const std::string& out) {
  fs::path p = fs::path(out).lexically_normal();
  if (p.filename().empty() && p.has_parent_path() && p != p.root_path()) p = p.parent_path();
  return p.string();
}

void check_output_directory(const std::string& out, const std::vector<std::string>& inputs) {
  const fs::path p = normalized_output_path(out);
  check_common(out, p, inputs);
  std::error_code ec;
  const fs::file_status st = fs::status(p, ec);
  if (!fs::exists(st)) return;
  if (!fs::is_directory(st))
    refuse(out, "exists and is not a directory; demfem never replaces a file it did not write");
  if (fs::is_empty(p, ec) || has_output_marker(p.string())) return;
  refuse(out, std::string("is a directory demfem did not write (it is not empty and has no ") +
                  output_marker_name +
                  " marker); demfem replaces only its own run directories: choose a new path");
}

void check_output_file(const std::string& out, const std::vector<std::string>& inputs,
                       const std::function<bool(const std::string&)>& written_by_demfem) {
  const fs::path p = normalized_output_path(out);
  check_common(out, p, inputs);
  std::error_code ec;
  const fs::file_status st = fs::status(p, ec);
  if (!fs::exists(st)) return;
  if (fs::is_directory(st)) refuse(out, "is a directory; give a file name");
  if (!fs::is_regular_file(st) || !written_by_demfem(p.string()))
    refuse(out,
           "exists and was not written by demfem; demfem never replaces it: choose a new "
           "path");
}

void write_output_marker(const std::string& dir, const std::string& kind) {
  const nlohmann::json marker = {
      {"tool", "demfem"}, {"format", output_format_version}, {"kind", kind}};
  write_file_atomically(dir + "/" + output_marker_name, marker.dump() + "\n");
}

bool has_output_marker(const std::string& dir) {
  const fs::path path = fs::path(dir) / output_marker_name;
  std::error_code ec;
  if (!fs::is_regular_file(fs::symlink_status(path, ec)) || fs::file_size(path, ec) > 4096)
    return false;
  std::ifstream in(path);
  const nlohmann::json m = nlohmann::json::parse(in, nullptr, false);
  return m.is_object() && m.value("tool", "") == "demfem" && m.contains("format") &&
         m["format"].is_number_integer() && m["format"].get<long>() >= 1 &&
         m["format"].get<long>() <= output_format_version;
}

void check_run_directory(const std::string& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) throw FileError(dir + ": no such run directory (nothing there)");
  if (!fs::is_directory(dir, ec)) throw FileError(dir + " is not a directory");
  if (!has_output_marker(dir))
    throw FileError(dir + " is not a run directory demfem wrote (no " +
                    std::string(output_marker_name) + " marker); demfem writes only into its own");
}

}  // namespace demfem
