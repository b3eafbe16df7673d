// What every command does the same way: exit code 2 for a bad command line or bad input
// (one line naming the file and place), 1 for any other failure.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <functional>
#include <optional>

#include "core/error.h"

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
/// exit code 2 and any other exception with exit code 1.
inline int runReportingErrors(const char* tool, const std::function<int()>& body) {
  try {
    return body();
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s: %s\n", tool, e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", tool, e.what());
    return 1;
  }
}

}  // namespace knit
