// What every command does the same way: exit code 2 for a bad command line or bad input
// (one line naming the file and place), 1 for any other failure.
#pragma once

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <type_traits>
#include <functional>
#include <optional>

#include "core/atomic_file.h"
#include "core/budget.h"
#include "core/error.h"
#include "core/progress.h"

namespace knit {

/// A CLI11 transform for an integer option of type T: decimal digits with an optional '-',
/// read exactly and in [lo, hi], else "expected an integer in [lo, hi], got TEXT". CLI11's own
/// conversion reads "010" as octal and "0x10" as hex, clamps values beyond 64 bits and wraps
/// "-1" into an unsigned type; the text it converts is rewritten here to the checked value.
template <class T>
CLI::Validator integerIn(T lo, T hi) {
  static_assert(std::is_integral_v<T>);
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        const bool negative = !text.empty() && text[0] == '-';
        const std::string digits = text.substr(negative ? 1 : 0);
        if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos)
          return "expected an integer in " + range + ", got '" + text + "'";
        unsigned long long magnitude = 0;
        const auto ec = std::from_chars(digits.data(), digits.data() + digits.size(), magnitude).ec;
        const __int128 value = negative ? -__int128(magnitude) : __int128(magnitude);
        if (ec == std::errc::result_out_of_range || value < __int128(lo) || value > __int128(hi))
          return "expected an integer in " + range + ", got " + text;
        text = std::to_string(T(value));
        return std::string();
      },
      "INT in " + range);
}

/// A CLI11 check for a floating-point option: a finite number in [lo, hi] (an open end where
/// loOpen or hiOpen), else "expected a finite number in (lo, hi], got TEXT". CLI11's
/// PositiveNumber and Range let nan through (every comparison with it is false).
inline CLI::Validator numberIn(double lo, double hi, bool loOpen = false, bool hiOpen = false) {
  std::ostringstream os;
  os << (loOpen ? "(" : "[") << lo << ", " << hi << (hiOpen ? ")" : "]");
  const std::string range = os.str();
  return CLI::Validator(
      [lo, hi, loOpen, hiOpen, range](std::string& text) -> std::string {
        char* end = nullptr;
        errno = 0;
        const double x = text.empty() ? NAN : std::strtod(text.c_str(), &end);
        const bool parsed = !text.empty() && end == text.c_str() + text.size();
        const bool inside = std::isfinite(x) && (loOpen ? x > lo : x >= lo) && (hiOpen ? x < hi : x <= hi);
        if (!parsed || !inside) return "expected a finite number in " + range + ", got '" + text + "'";
        return std::string();
      },
      "NUMBER in " + range);
}

/// --max-memory SIZE: the memory budget of every estimate the tool checks before its work
/// (core/budget.h); KNIT_MAX_MEMORY sets it too, the option wins.
inline void addMemoryBudgetOption(CLI::App& app) {
  app.add_option_function<std::string>(
         "--max-memory", [](const std::string& text) {
           uint64_t bytes = 0;
           parseByteSize(text, bytes);
           setMemoryBudget(bytes);
         },
         "memory budget, e.g. 8G or 512M (default: KNIT_MAX_MEMORY, else 16G); inputs estimated to need more are refused up front")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            uint64_t bytes = 0;
            return parseByteSize(text, bytes) ? std::string() : "expected a size from 1M to 1024T such as 8G or 512M, got '" + text + "'";
          },
          "SIZE"));
}

/// Parses the command line. On an error (or --help) returns the exit code to end with:
/// 0 for --help, 2 for a bad command line (reported as one line, "tool: --option: what was
/// expected"); nullopt when parsing succeeded.
inline std::optional<int> parseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    const std::string tool = argc > 0 ? std::filesystem::path(argv[0]).filename().string() : std::string("knit");
    std::fprintf(stderr, "%s: %s\n", tool.c_str(), what.c_str());
    return 2;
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
