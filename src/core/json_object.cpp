#include "core/json_object.h"

#include <algorithm>
#include <climits>
#include <limits>
#include <exception>
#include <sstream>

#include "core/error.h"
#include "core/text_file.h"

namespace knit {

using json = nlohmann::json;

namespace {

/// Where a JSON text first nests arrays and objects deeper than kMaxJsonDepth (brackets inside
/// strings do not count), or npos. The parser and the values' destructors would otherwise
/// recurse as deep as the input.
size_t tooDeepAt(const std::string& text) {
  int depth = 0;
  bool inString = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (inString) {
      if (c == '\\') ++i;
      else if (c == '"') inString = false;
    } else if (c == '"') {
      inString = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth) return i;
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return std::string::npos;
}

std::string pointerToken(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

/// Builds the document as nlohmann's own DOM parser does, and also stops at a repeated key
/// (which that parser would silently overwrite) and keeps where a parse error happened.
class CheckedDomBuilder : public nlohmann::json_sax<json> {
 public:
  json root;
  std::string duplicate;  // JSON pointer of the first repeated key
  bool failed = false;    // a parse error (position, token, id, message below)
  size_t errorPosition = 0;
  std::string errorToken, errorMessage;
  int errorId = 0;

  bool null() override { return put(json(nullptr)); }
  bool boolean(bool v) override { return put(json(v)); }
  bool number_integer(number_integer_t v) override { return put(json(v)); }
  bool number_unsigned(number_unsigned_t v) override { return put(json(v)); }
  bool number_float(number_float_t v, const string_t&) override { return put(json(v)); }
  bool string(string_t& v) override { return put(json(std::move(v))); }
  bool binary(binary_t& v) override { return put(json::binary(std::move(v))); }
  bool start_object(std::size_t) override { return open(json::object()); }
  bool start_array(std::size_t) override { return open(json::array()); }
  bool end_object() override { return close(); }
  bool end_array() override { return close(); }
  bool key(string_t& k) override {
    Frame& f = stack_.back();
    if (f.value->contains(k)) {
      duplicate = pointer(stack_.size() - 1) + "/" + pointerToken(k);
      return false;
    }
    f.key = k;
    (*f.value)[k] = nullptr;
    return true;
  }
  bool parse_error(std::size_t position, const std::string& lastToken, const nlohmann::detail::exception& ex) override {
    failed = true;
    errorPosition = position;
    errorToken = lastToken;
    errorId = ex.id;
    errorMessage = ex.what();
    return false;
  }

 private:
  struct Frame {
    json* value;
    std::string key;  // of the member being read, in an object
  };
  std::vector<Frame> stack_;

  /// The pointer of the member being read in each of the first `levels` open values.
  std::string pointer(size_t levels) const {
    std::string p;
    for (size_t i = 0; i < levels; ++i)
      p += "/" + (stack_[i].value->is_array() ? std::to_string(stack_[i].value->size() - 1) : pointerToken(stack_[i].key));
    return p;
  }
  json* place(json v) {
    if (stack_.empty()) {
      root = std::move(v);
      return &root;
    }
    Frame& f = stack_.back();
    if (f.value->is_array()) {
      f.value->push_back(std::move(v));
      return &f.value->back();
    }
    json& slot = (*f.value)[f.key];
    slot = std::move(v);
    return &slot;
  }
  bool put(json v) {
    place(std::move(v));
    return true;
  }
  bool open(json v) {
    stack_.push_back({place(std::move(v)), ""});
    return true;
  }
  bool close() {
    stack_.pop_back();
    return true;
  }
};

}  // namespace

json parseJson(const std::string& text, const std::string& file) {
  const size_t deep = tooDeepAt(text);
  if (deep != std::string::npos)
    throw InputError(file, textPosition(text, deep),
                     "nesting deeper than " + std::to_string(kMaxJsonDepth) + " (expected at most " +
                         std::to_string(kMaxJsonDepth) + " arrays and objects inside each other)");
  CheckedDomBuilder b;
  const bool ok = json::sax_parse(text, &b);
  if (!b.duplicate.empty()) throw InputError(file, b.duplicate, "duplicate key, expected each key once per object");
  if (b.failed) {
    if (b.errorId == 406) {  // a number beyond the range of a double: the position is after it
      const size_t end = b.errorPosition > 0 ? b.errorPosition - 1 : 0;
      const size_t start = end >= b.errorToken.size() ? end - b.errorToken.size() + 1 : 0;
      throw InputError(file, textPosition(text, start),
                       "expected a number within the range of a double (about 1.8e308), got " + b.errorToken);
    }
    // nlohmann's message less its "[json.exception.parse_error.101] parse error at line L,
    // column C: " prefix; the place is ours, from the byte offset, as for the other errors.
    std::string what = b.errorMessage;
    const size_t colon = what.find(": ");
    if (what.compare(0, 15, "[json.exception") == 0 && colon != std::string::npos) what = what.substr(colon + 2);
    throw InputError(file, textPosition(text, b.errorPosition > 0 ? b.errorPosition - 1 : 0), "not valid JSON: " + what);
  }
  if (!ok) throw InputError(file, "", "not valid JSON");
  return std::move(b.root);
}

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

namespace {
[[noreturn]] void integerOutOfRange(const json& v, const std::string& file, const std::string& where, const std::string& lo,
                                    const std::string& hi, const std::string& what) {
  throw InputError(file, where, "expected " + what + " in [" + lo + ", " + hi + "], got " +
                                    (v.is_number_integer() ? v.dump() : std::string(jsonTypeName(v))));
}
}  // namespace

long long jsonInteger(const json& v, const std::string& file, const std::string& where, long long lo, long long hi,
                      const std::string& what) {
  if (!v.is_number_integer()) throw InputError(file, where, "expected " + what + ", got " + jsonTypeName(v));
  // nlohmann keeps non-negative integers as unsigned 64-bit values; get<long long>() of one
  // beyond LLONG_MAX would wrap to a negative number.
  const bool fits = v.is_number_unsigned() ? v.get<unsigned long long>() <= (unsigned long long)LLONG_MAX : true;
  const long long x = fits ? v.get<long long>() : 0;
  if (!fits || x < lo || x > hi) integerOutOfRange(v, file, where, std::to_string(lo), std::to_string(hi), what);
  return x;
}

uint64_t jsonUnsigned(const json& v, const std::string& file, const std::string& where, uint64_t lo, uint64_t hi,
                      const std::string& what) {
  if (!v.is_number_integer()) throw InputError(file, where, "expected " + what + ", got " + jsonTypeName(v));
  if (!v.is_number_unsigned() && v.get<long long>() < 0)
    integerOutOfRange(v, file, where, std::to_string(lo), std::to_string(hi), what);
  const uint64_t x = v.get<uint64_t>();
  if (x < lo || x > hi) integerOutOfRange(v, file, where, std::to_string(lo), std::to_string(hi), what);
  return x;
}

JsonObject::JsonObject(const json& j, std::string ptr, std::string file) : j_(j), ptr_(std::move(ptr)), file_(std::move(file)) {
  if (!j_.is_object()) fail(ptr_.empty() ? "/" : ptr_, std::string("expected an object, got ") + jsonTypeName(j_));
}

JsonObject::~JsonObject() noexcept(false) {
  if (std::uncaught_exceptions() || finished_) return;
  finish();
}

void JsonObject::finish() {
  finished_ = true;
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
  return int(jsonInteger(j_.at(key), file_, path(key), lo, hi));
}

uint64_t JsonObject::u64(const std::string& key, uint64_t def) {
  if (!has(key)) return def;
  return jsonUnsigned(j_.at(key), file_, path(key));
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

Eigen::Vector3d JsonObject::vec3(const std::string& key, const Eigen::Vector3d& def, double bound) {
  if (!has(key)) return def;
  const json& v = j_.at(key);
  if (!v.is_array() || v.size() != 3) fail(path(key), "expected an array of 3 numbers");
  Eigen::Vector3d out;
  for (int i = 0; i < 3; ++i) {
    if (!v[i].is_number()) fail(path(key) + "/" + std::to_string(i), std::string("expected a number, got ") + jsonTypeName(v[i]));
    out[i] = checkRange(path(key) + "/" + std::to_string(i), v[i].get<double>(), -bound, bound, false, false);
  }
  return out;
}

Eigen::Array3f JsonObject::rgb(const std::string& key, const Eigen::Array3f& def, double hi) {
  if (!has(key)) return def;
  Eigen::Vector3d v = vec3(key, def.cast<double>().matrix(), std::numeric_limits<double>::max());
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
