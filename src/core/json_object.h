// Typed, validated reading of one JSON object: values with defaults and ranges, errors that
// name the file and the JSON pointer, and unknown keys reported when the reader is done.
#pragma once

#include <Eigen/Core>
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

class JsonObject {
 public:
  using json = nlohmann::json;
  /// `ptr` is the object's JSON pointer ("" for the root), `file` names it in errors.
  JsonObject(const json& j, std::string ptr, std::string file);
  /// Throws knit::InputError for the first key that no read asked for.
  ~JsonObject() noexcept(false);

  std::string path(const std::string& key) const { return ptr_ + "/" + key; }
  const std::string& file() const { return file_; }
  [[noreturn]] void fail(const std::string& where, const std::string& what) const;
  bool has(const std::string& key);
  const json& raw(const std::string& key);
  void allow(const std::string& key) { seen_.insert(key); }

  double num(const std::string& key, double def, double lo, double hi, bool loOpen = false, bool hiOpen = false);
  int integer(const std::string& key, int def, int lo, int hi);
  uint64_t u64(const std::string& key, uint64_t def);
  std::string str(const std::string& key, const std::string& def, const std::vector<std::string>& choices = {});
  Eigen::Vector3d vec3(const std::string& key, const Eigen::Vector3d& def);
  Eigen::Array3f rgb(const std::string& key, const Eigen::Array3f& def, double hi);
  bool boolean(const std::string& key, bool def);
  double checkRange(const std::string& where, double x, double lo, double hi, bool loOpen, bool hiOpen) const;

 private:
  const json& j_;
  std::string ptr_, file_;
  std::set<std::string> seen_;
};

}  // namespace knit
