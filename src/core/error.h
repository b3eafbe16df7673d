// Errors that name what was wrong with the user's input.
#pragma once

#include <stdexcept>
#include <string>

namespace knit {

/// Bad input: a file, the place in it (a JSON pointer such as /patch/yarn/ply_count, or a
/// line number), and what was expected. Tools print what() as one line and exit with code 2.
class InputError : public std::runtime_error {
 public:
  InputError(const std::string& file, const std::string& where, const std::string& expected)
      : std::runtime_error(file + (where.empty() ? "" : ": " + where) + ": " + expected),
        file_(file), where_(where), expected_(expected) {}
  const std::string& file() const { return file_; }
  const std::string& where() const { return where_; }
  const std::string& expected() const { return expected_; }

 private:
  std::string file_, where_, expected_;
};

}  // namespace knit
