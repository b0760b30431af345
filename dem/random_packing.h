// Random polydisperse packings (issue 3). Placeholder interface; see docs/packings.md.
#pragma once
