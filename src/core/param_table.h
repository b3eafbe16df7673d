// Parameter tables: one per object type of a file format (a scene's camera, a light, a yarn),
// each key with the member it sets, its unit, range, meaning and the seed's equation. The same
// table reads the keys (range-checked, errors naming the JSON pointer), writes them back, and
// generates the key's row of the format's documentation (docs/scene-format.md,
// docs/yarn-format.md through `knitdocs`), so that the documentation cannot drift from the code:
// a default, a range or a meaning changed here is changed there. Keys whose form no table
// type has (a pattern, a yarn given inline or as a file) are `custom` rows: documented by the
// table, read by the parser's own code. Include only from parsers (this pulls in
// nlohmann-json through core/json_object.h).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "core/json_object.h"

namespace knit {

/// A key whose value is one of named choices (an enum member): its names in order and how
/// the member is read and set by the index of its name.
template <class S>
struct ParamChoice {
  std::vector<std::string> names;
  std::function<int(const S&)> get;
  std::function<void(S&, int)> set;
};

/// A key read by the parser's own code; `type` and `byDefault` are its documentation.
struct ParamCustom {
  std::string type, byDefault;
};

template <class S>
using ParamMember = std::variant<int S::*, double S::*, uint64_t S::*, bool S::*, Eigen::Vector3d S::*, Eigen::Array3f S::*,
                                 ParamChoice<S>, ParamCustom>;

/// One key. Built as Param<S>{"key", &S::member}.in(lo, hi).inUnit("mm").means("...").from("Eq. 5.2").
template <class S>
struct Param {
  Param(std::string k, ParamMember<S> m) : key(std::move(k)), member(std::move(m)) {}

  std::string key;
  ParamMember<S> member;
  std::string unit;     ///< "mm", "degrees", ...; "" for none
  std::string meaning;  ///< Markdown
  std::string source;   ///< the seed's equation, table or section; "" where it is silent
  std::string symbol;   ///< the seed's symbol for it (Table 5.1); "" if none
  /// Range: an integer or number in [lo, hi] (an end excluded where open); a vector's or
  /// colour's components in [-hi, hi] / [0, hi].
  double lo = 0, hi = 0;
  bool loOpen = false, hiOpen = false;
  bool required = false;  ///< absent is an error (the default column says *required*)
  std::string shownDefault;  ///< the default column's text where the member's value is a sentinel

  Param in(double l, double h, bool lOpen = false, bool hOpen = false) const {
    Param p = *this;
    p.lo = l, p.hi = h, p.loOpen = lOpen, p.hiOpen = hOpen;
    return p;
  }
  Param inUnit(std::string u) const { Param p = *this; p.unit = std::move(u); return p; }
  Param means(std::string m) const { Param p = *this; p.meaning = std::move(m); return p; }
  Param from(std::string src) const { Param p = *this; p.source = std::move(src); return p; }
  Param sym(std::string s) const { Param p = *this; p.symbol = std::move(s); return p; }
  Param mustBeGiven() const { Param p = *this; p.required = true; return p; }
  Param defaultShownAs(std::string d) const { Param p = *this; p.shownDefault = std::move(d); return p; }
};

template <class S>
using ParamTable = std::vector<Param<S>>;

// ---- building rows -------------------------------------------------------------------------

template <class S, class E>
ParamChoice<S> choiceOf(E S::*m, std::vector<std::pair<std::string, E>> named) {
  ParamChoice<S> c;
  std::vector<E> values;
  for (auto& [n, v] : named) {
    c.names.push_back(n);
    values.push_back(v);
  }
  c.get = [m, values](const S& s) {
    for (size_t i = 0; i < values.size(); ++i)
      if (values[i] == s.*m) return int(i);
    return 0;
  };
  c.set = [m, values](S& s, int i) { s.*m = values[size_t(i)]; };
  return c;
}

// ---- reading and writing -------------------------------------------------------------------

template <class S>
std::string docType(const Param<S>& p);

/// Reads every non-custom key of the table that `o` has into s (absent keys keep s's value).
template <class S>
void readParams(JsonObject& o, S& s, const ParamTable<S>& table) {
  for (const Param<S>& p : table) {
    const std::string& k = p.key;
    if (p.required && !o.has(k)) o.fail(o.path(k), "required, expected " + docType(p));
    std::visit(
        [&](auto&& m) {
          using M = std::decay_t<decltype(m)>;
          if constexpr (std::is_same_v<M, int S::*>) s.*m = o.integer(k, s.*m, int(p.lo), int(p.hi));
          else if constexpr (std::is_same_v<M, double S::*>) s.*m = o.num(k, s.*m, p.lo, p.hi, p.loOpen, p.hiOpen);
          else if constexpr (std::is_same_v<M, uint64_t S::*>) s.*m = o.u64(k, s.*m);
          else if constexpr (std::is_same_v<M, bool S::*>) s.*m = o.boolean(k, s.*m);
          else if constexpr (std::is_same_v<M, Eigen::Vector3d S::*>) s.*m = o.vec3(k, s.*m, p.hi);
          else if constexpr (std::is_same_v<M, Eigen::Array3f S::*>) s.*m = o.rgb(k, s.*m, p.hi);
          else if constexpr (std::is_same_v<M, ParamChoice<S>>) {
            const std::string name = o.str(k, m.names[size_t(m.get(s))], m.names);
            for (size_t i = 0; i < m.names.size(); ++i)
              if (m.names[i] == name) m.set(s, int(i));
          }
        },
        p.member);
  }
}

/// Writes every non-custom key of the table with s's value into j.
template <class S>
void writeParams(const S& s, const ParamTable<S>& table, nlohmann::json& j) {
  for (const Param<S>& p : table) {
    std::visit(
        [&](auto&& m) {
          using M = std::decay_t<decltype(m)>;
          if constexpr (std::is_same_v<M, Eigen::Vector3d S::*>) j[p.key] = {(s.*m).x(), (s.*m).y(), (s.*m).z()};
          else if constexpr (std::is_same_v<M, Eigen::Array3f S::*>) j[p.key] = {(s.*m)[0], (s.*m)[1], (s.*m)[2]};
          else if constexpr (std::is_same_v<M, ParamChoice<S>>) j[p.key] = m.names[size_t(m.get(s))];
          else if constexpr (!std::is_same_v<M, ParamCustom>) j[p.key] = s.*m;
        },
        p.member);
  }
}

// ---- documentation -------------------------------------------------------------------------

/// A number as the documentation writes it: π, powers of ten from 10^5 and of two from 2^16
/// as such, otherwise the shortest form that reads back the same (%g up to 17 digits; as a
/// float where `single`, so a colour's 0.8f is 0.8).
inline std::string docNumber(double x, bool single = false) {
  if (x < 0) return "−" + docNumber(-x, single);
  if (std::abs(x - M_PI) < 1e-12) return "π";
  if (x >= 1e5) {
    const double e = std::round(std::log10(x));
    if (std::pow(10.0, e) == x) return "10^" + std::to_string(int(e));
  }
  if (x >= 65536) {
    const double b = std::round(std::log2(x));
    if (std::ldexp(1.0, int(b)) == x) return "2^" + std::to_string(int(b));
  }
  char buf[40];
  for (int prec = 6; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, x);
    if (single ? std::strtof(buf, nullptr) == float(x) : std::strtod(buf, nullptr) == x) break;
  }
  return buf;
}

/// The range [lo, hi] with its open ends, e.g. "(0, 50]".
inline std::string docInterval(double lo, double hi, bool loOpen, bool hiOpen) {
  return std::string(loOpen ? "(" : "[") + docNumber(lo) + ", " + docNumber(hi) + (hiOpen ? ")" : "]");
}

/// The documentation's type column: "integer in [1, 64]", "number in (0, 1]", "[x, y, z]"...
template <class S>
std::string docType(const Param<S>& p) {
  return std::visit(
      [&](auto&& m) -> std::string {
        using M = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<M, int S::*>) return "integer in " + docInterval(p.lo, p.hi, false, false);
        else if constexpr (std::is_same_v<M, double S::*>) return "number in " + docInterval(p.lo, p.hi, p.loOpen, p.hiOpen);
        else if constexpr (std::is_same_v<M, uint64_t S::*>) return "integer in [0, 2^64 − 1]";
        else if constexpr (std::is_same_v<M, bool S::*>) return "boolean";
        else if constexpr (std::is_same_v<M, Eigen::Vector3d S::*>) return "[x, y, z] in " + docInterval(-p.hi, p.hi, false, false);
        else if constexpr (std::is_same_v<M, Eigen::Array3f S::*>) return "[r, g, b] in " + docInterval(0, p.hi, false, false);
        else if constexpr (std::is_same_v<M, ParamChoice<S>>) {
          std::string t;
          for (size_t i = 0; i < m.names.size(); ++i)
            t += (i == 0 ? "" : i + 1 == m.names.size() ? " or " : ", ") + ("`\"" + m.names[i] + "\"`");
          return t;
        } else
          return m.type;
      },
      p.member);
}

/// The documentation's default column: the value in a default-constructed S.
template <class S>
std::string docDefault(const Param<S>& p, const S& defaults) {
  if (p.required) return "*required*";
  if (!p.shownDefault.empty()) return p.shownDefault;
  return std::visit(
      [&](auto&& m) -> std::string {
        using M = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<M, Eigen::Vector3d S::*>)
          return "[" + docNumber((defaults.*m).x()) + ", " + docNumber((defaults.*m).y()) + ", " + docNumber((defaults.*m).z()) + "]";
        else if constexpr (std::is_same_v<M, Eigen::Array3f S::*>)
          return "[" + docNumber((defaults.*m)[0], true) + ", " + docNumber((defaults.*m)[1], true) + ", " +
                 docNumber((defaults.*m)[2], true) + "]";
        else if constexpr (std::is_same_v<M, bool S::*>) return defaults.*m ? "true" : "false";
        else if constexpr (std::is_same_v<M, ParamChoice<S>>) return "`\"" + m.names[size_t(m.get(defaults))] + "\"`";
        else if constexpr (std::is_same_v<M, ParamCustom>) return m.byDefault;
        else return docNumber(double(defaults.*m));
      },
      p.member);
}

/// Text as a Markdown table cell: its pipes escaped, so a meaning such as |w . f| stays one cell.
inline std::string docCell(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '|') out += '\\';
    out += c;
  }
  return out;
}

/// A Markdown table of the keys, one row each: key | type | unit | default | meaning, the
/// seed's source appended to the meaning.
template <class S>
std::string docTable(const ParamTable<S>& table, const S& defaults = S{}) {
  std::string t = "| key | type | unit | default | meaning |\n| --- | --- | --- | --- | --- |\n";
  for (const Param<S>& p : table) {
    std::string meaning = docCell(p.meaning);
    if (!p.source.empty()) meaning += " (" + docCell(p.source) + ")";
    t += "| `" + p.key + "` | " + docType(p) + " | " + (p.unit.empty() ? "—" : p.unit) + " | " + docDefault(p, defaults) + " | " +
         meaning + " |\n";
  }
  return t;
}

}  // namespace knit
