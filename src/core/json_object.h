// Typed, validated reading of one JSON object: values with defaults and ranges, errors that
// name the file and the JSON pointer, and unknown keys reported when the reader is done.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

namespace knit {

/// "an integer", "a string", ... for messages.
const char* jsonTypeName(const nlohmann::json& v);

/// The deepest nesting of arrays and objects a JSON input may have.
constexpr int kMaxJsonDepth = 256;

/// Parses the JSON text of `file` (named in errors). Throws knit::InputError, one line, for
/// nesting deeper than kMaxJsonDepth (checked before parsing), any syntax error and a number
/// beyond the range of a double (each with line and column), and a key that an object repeats
/// (with the repeated key's JSON pointer).
nlohmann::json parseJson(const std::string& text, const std::string& file);

/// The integer JSON value `v` at `where` of `file` if it lies in [lo, hi], read exactly in its
/// own type: an unsigned value beyond the range of long long is out of range, never wrapped.
/// Throws knit::InputError naming the place and the range ("expected an integer in [1, 16384],
/// got 4294967360"; `what` replaces "an integer", e.g. "a width") otherwise, and for a value
/// that is not an integer.
long long jsonInteger(const nlohmann::json& v, const std::string& file, const std::string& where, long long lo, long long hi,
                      const std::string& what = "an integer");
/// The same for an unsigned 64-bit integer (seeds) in [lo, hi].
uint64_t jsonUnsigned(const nlohmann::json& v, const std::string& file, const std::string& where, uint64_t lo = 0,
                      uint64_t hi = UINT64_MAX, const std::string& what = "an integer");

class JsonObject {
 public:
  using json = nlohmann::json;
  /// `ptr` is the object's JSON pointer ("" for the root), `file` names it in errors.
  JsonObject(const json& j, std::string ptr, std::string file);
  /// Throws knit::InputError for the first key that no read asked for (unless finish() did).
  ~JsonObject() noexcept(false);
  /// The same check, called where the reader ends in a return: an exception from a destructor
  /// that runs after the return value is built leaks that value (CWG 2176, unfixed in GCC 12
  /// and Clang 14).
  void finish();

  std::string path(const std::string& key) const { return ptr_ + "/" + key; }
  const std::string& file() const { return file_; }
  [[noreturn]] void fail(const std::string& where, const std::string& what) const;
  bool has(const std::string& key);
  const json& raw(const std::string& key);
  void allow(const std::string& key) { seen_.insert(key); }

  double num(const std::string& key, double def, double lo, double hi, bool loOpen = false, bool hiOpen = false);
  int integer(const std::string& key, int def, int lo, int hi);
  /// Any integer in [0, 2^64 - 1] (seeds).
  uint64_t u64(const std::string& key, uint64_t def);
  std::string str(const std::string& key, const std::string& def, const std::vector<std::string>& choices = {});
  /// Three numbers, each in [-bound, bound] (so that arithmetic on them stays finite).
  Eigen::Vector3d vec3(const std::string& key, const Eigen::Vector3d& def, double bound = 1e6);
  Eigen::Array3f rgb(const std::string& key, const Eigen::Array3f& def, double hi);
  bool boolean(const std::string& key, bool def);
  double checkRange(const std::string& where, double x, double lo, double hi, bool loOpen, bool hiOpen) const;

 private:
  const json& j_;
  std::string ptr_, file_;
  std::set<std::string> seen_;
  bool finished_ = false;
};

}  // namespace knit
