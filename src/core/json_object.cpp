#include "core/json_object.h"

#include <algorithm>
#include <exception>
#include <sstream>

#include "core/error.h"

namespace knit {

using json = nlohmann::json;

const char* jsonTypeName(const json& v) {
  switch (v.type()) {
    case json::value_t::null: return "null";
    case json::value_t::object: return "an object";
    case json::value_t::array: return "an array";
    case json::value_t::string: return "a string";
    case json::value_t::boolean: return "a boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned: return "an integer";
    case json::value_t::number_float: return "a number";
    default: return "a value";
  }
}

JsonObject::JsonObject(const json& j, std::string ptr, std::string file) : j_(j), ptr_(std::move(ptr)), file_(std::move(file)) {
  if (!j_.is_object()) fail(ptr_.empty() ? "/" : ptr_, std::string("expected an object, got ") + jsonTypeName(j_));
}

JsonObject::~JsonObject() noexcept(false) {
  if (std::uncaught_exceptions()) return;
  for (auto it = j_.begin(); it != j_.end(); ++it)
    if (!seen_.count(it.key())) {
      std::string allowed;
      for (const auto& k : seen_) allowed += (allowed.empty() ? "" : ", ") + k;
      fail(path(it.key()), "unknown key, expected one of: " + allowed);
    }
}

void JsonObject::fail(const std::string& where, const std::string& what) const { throw InputError(file_, where, what); }

bool JsonObject::has(const std::string& key) {
  seen_.insert(key);
  return j_.contains(key);
}

const json& JsonObject::raw(const std::string& key) {
  seen_.insert(key);
  return j_.at(key);
}

double JsonObject::num(const std::string& key, double def, double lo, double hi, bool loOpen, bool hiOpen) {
  if (!has(key)) return def;
  const json& v = j_.at(key);
  if (!v.is_number()) fail(path(key), std::string("expected a number, got ") + jsonTypeName(v));
  return checkRange(path(key), v.get<double>(), lo, hi, loOpen, hiOpen);
}

int JsonObject::integer(const std::string& key, int def, int lo, int hi) {
  if (!has(key)) return def;
  const json& v = j_.at(key);
  if (!v.is_number_integer()) fail(path(key), std::string("expected an integer, got ") + jsonTypeName(v));
  long long x = v.get<long long>();
  if (x < lo || x > hi)
    fail(path(key), "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(x));
  return int(x);
}

uint64_t JsonObject::u64(const std::string& key, uint64_t def) {
  if (!has(key)) return def;
  const json& v = j_.at(key);
  if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<long long>() >= 0))
    fail(path(key), "expected a non-negative integer, got " + v.dump());
  return v.get<uint64_t>();
}

std::string JsonObject::str(const std::string& key, const std::string& def, const std::vector<std::string>& choices) {
  if (!has(key)) return def;
  const json& v = j_.at(key);
  if (!v.is_string()) fail(path(key), std::string("expected a string, got ") + jsonTypeName(v));
  std::string s = v.get<std::string>();
  if (!choices.empty() && std::find(choices.begin(), choices.end(), s) == choices.end()) {
    std::string list;
    for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
    fail(path(key), "expected one of " + list + ", got '" + s + "'");
  }
  return s;
}

Eigen::Vector3d JsonObject::vec3(const std::string& key, const Eigen::Vector3d& def) {
  if (!has(key)) return def;
  const json& v = j_.at(key);
  if (!v.is_array() || v.size() != 3) fail(path(key), "expected an array of 3 numbers");
  Eigen::Vector3d out;
  for (int i = 0; i < 3; ++i) {
    if (!v[i].is_number()) fail(path(key) + "/" + std::to_string(i), std::string("expected a number, got ") + jsonTypeName(v[i]));
    out[i] = v[i].get<double>();
  }
  return out;
}

Eigen::Array3f JsonObject::rgb(const std::string& key, const Eigen::Array3f& def, double hi) {
  if (!has(key)) return def;
  Eigen::Vector3d v = vec3(key, def.cast<double>().matrix());
  for (int i = 0; i < 3; ++i) checkRange(path(key) + "/" + std::to_string(i), v[i], 0, hi, false, false);
  return v.cast<float>().array();
}

bool JsonObject::boolean(const std::string& key, bool def) {
  if (!has(key)) return def;
  const json& v = j_.at(key);
  if (!v.is_boolean()) fail(path(key), std::string("expected true or false, got ") + jsonTypeName(v));
  return v.get<bool>();
}

double JsonObject::checkRange(const std::string& where, double x, double lo, double hi, bool loOpen, bool hiOpen) const {
  bool ok = (loOpen ? x > lo : x >= lo) && (hiOpen ? x < hi : x <= hi);
  if (!ok) {
    std::ostringstream os;
    os << "expected a number in " << (loOpen ? "(" : "[") << lo << ", " << hi << (hiOpen ? ")" : "]") << ", got " << x;
    fail(where, os.str());
  }
  return x;
}

}  // namespace knit
