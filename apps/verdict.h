// The verdict of a run (docs/scene.md, `verdict`; docs/compare.md, "Verdict"): each judged
// figure's |relative error| against its tolerance, and whether all pass.
#pragma once

#include <nlohmann/json.hpp>

#include "common/scene.h"

namespace demfem {

// summary.json's `verdict`: {"pass": bool, "failed": [names], "rows": [{figure, key, value,
// tolerance, status}]} with status "pass", "fail" or "n/a" (no value: the row's `reason`). A
// figure without a value does not fail the verdict; a run with no judged value at all does.
nlohmann::json make_verdict(const Scene& scene, const nlohmann::json& summary);

}  // namespace demfem
