// libFuzzer target: the scene parser. Any input must either parse or be refused with an
// InputError / FileError (the one-line errors of docs/cli.md); anything else (another exception
// type, a crash, undefined behaviour under the sanitizers) is a finding. The raw bytes first go
// through the strict JSON check the file reader applies (duplicate keys, nesting depth, numbers
// beyond a double); text it accepts is parsed and read as a scene, including its numeric range.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstdlib>
#include <string>

#include "common/errors.h"
#include "common/scene.h"
#include "common/strict_json.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    demfem::check_json_text(text, "fuzz/scene.json");
  } catch (const demfem::InputError&) {
    return 0;
  }
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) return 0;  // not JSON: read_scene reports it; nothing else to test
  try {
    demfem::parse_scene(j, "fuzz/scene.json");
  } catch (const demfem::InputError&) {
  } catch (const demfem::FileError&) {
  }
  return 0;
}
