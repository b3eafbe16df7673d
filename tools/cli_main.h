// What every command does the same way: exit code 2 for a bad command line or bad input
// (one line naming the file and place), 1 for any other failure.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <functional>
#include <optional>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/progress.h"

namespace knit {

/// Parses the command line. On an error (or --help) returns the exit code to end with:
/// 0 for --help, 2 for a bad command line; nullopt when parsing succeeded.
inline std::optional<int> parseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  return std::nullopt;
}

/// Runs a command's body, reporting knit::InputError as "tool: file: place: expected" with
/// exit code 2, an interruption (knit::Cancelled) with exit code 130 after removing every
/// unfinished output, and any other exception with exit code 1. `beforeReport` runs first on
/// every such exit (e.g. to end a progress line).
inline int runReportingErrors(const char* tool, const std::function<int()>& body,
                              const std::function<void()>& beforeReport = {}) {
  try {
    return body();
  } catch (const InputError& e) {
    if (beforeReport) beforeReport();
    std::fprintf(stderr, "%s: %s\n", tool, e.what());
    return 2;
  } catch (const Cancelled&) {
    if (beforeReport) beforeReport();
    AtomicFile::removeAllPending();
    std::fprintf(stderr, "%s: interrupted, unfinished outputs removed\n", tool);
    return 130;
  } catch (const std::exception& e) {
    if (beforeReport) beforeReport();
    std::fprintf(stderr, "%s: error: %s\n", tool, e.what());
    return 1;
  }
}

}  // namespace knit
