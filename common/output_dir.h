// Where a run may write. An output directory is replaced only when it is one this tool wrote:
// every run, stage, sweep and packing directory carries a marker file (the tool's name and a
// format version). Everything else the user points --out at (a directory of their own, `/`, `.`,
// a parent of an input, a symbolic link, a file) is refused before any work is done.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace demfem {

inline constexpr const char* output_marker_name = ".demfem-output";
inline constexpr int output_format_version = 1;

// The path as given with no trailing separator and "." / ".." resolved lexically ("out/" ->
// "out"): the staging folder and the checkpoint file are named after it.
std::string normalized_output_path(const std::string& out);

// Throws InputError("--out", ...) unless `out` may become (or be replaced by) a run directory:
// not empty, not a symbolic link, not `/`, not the current directory or a parent of it, not an
// input file nor a directory holding one, not a file, not a non-empty directory without the
// marker, and in a directory this process can write.
void check_output_directory(const std::string& out, const std::vector<std::string>& inputs);

// The same for an output file (`demfem packing --out FILE`): an existing file is replaced only
// if `written_by_demfem` says this tool wrote it.
void check_output_file(const std::string& out, const std::vector<std::string>& inputs,
                       const std::function<bool(const std::string&)>& written_by_demfem);

// Writes the marker into `dir` ("kind": run, sweep, ...).
void write_output_marker(const std::string& dir, const std::string& kind);

// Whether `dir` holds a marker of this tool with a format version it understands.
bool has_output_marker(const std::string& dir);

// Throws FileError unless `dir` is a directory this tool wrote (for `compare` and `report`,
// which add files to a finished run).
void check_run_directory(const std::string& dir);

}  // namespace demfem
