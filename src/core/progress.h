// Progress reporting from long-running work. Modules call the callback; tools draw it.
#pragma once

#include <functional>
#include <string>

namespace knit {

/// Called with a stage name and the fraction done in [0, 1]. It may be called from any
/// thread, but never from two threads at once. Returning false asks the work to stop early
/// (it then throws knit::Cancelled).
using ProgressFn = std::function<bool(const std::string& stage, double fraction)>;

/// Thrown by long-running work when its ProgressFn asked it to stop (e.g. on Ctrl-C).
struct Cancelled {};

}  // namespace knit
