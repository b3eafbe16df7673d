// The parameter tables (core/param_table.h): one row reads, range-checks, writes and documents
// a key, so the documentation's type, range and default are the reader's.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/param_table.h"

namespace knit {
namespace {

enum class Shape { Round, Flat };

struct Thing {
  int count = 3;
  double radius = 0.25;
  uint64_t seed = 1;
  bool hairy = false;
  Eigen::Vector3d position{0, 0, 100};
  Eigen::Array3f albedo{0.8f, 0.8f, 0.8f};
  Shape shape = Shape::Round;
};

const ParamTable<Thing>& table() {
  using T = Thing;
  static const ParamTable<T> t = {
      Param<T>{"count", &T::count}.in(1, 64).sym("n").means("how many").from("Eq. 5.2"),
      Param<T>{"radius_mm", &T::radius}.in(0, 50, true).inUnit("mm").means("radius, |w . f| apart"),
      Param<T>{"seed", &T::seed}.means("seed"),
      Param<T>{"hairy", &T::hairy}.means("with hairs"),
      Param<T>{"position", &T::position}.in(-1e6, 1e6).inUnit("mm").means("where"),
      Param<T>{"albedo", &T::albedo}.in(0, 1).mustBeGiven().means("colour"),
      Param<T>{"shape", choiceOf<T, Shape>(&T::shape, {{"round", Shape::Round}, {"flat", Shape::Flat}})}.means("cross-section"),
  };
  return t;
}

Thing read(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text);
  JsonObject o(j, "/thing", "scene.json");
  Thing t;
  readParams(o, t, table());
  o.finish();
  return t;
}

std::string errorOf(const std::string& text) {
  try {
    read(text);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ParamTable, ReadsEveryKindOfKeyAndKeepsTheDefaultsOfAbsentOnes) {
  const Thing t = read(R"({"count": 7, "seed": 18446744073709551615, "hairy": true, "position": [1, 2, 3],
                           "albedo": [0.1, 0.2, 0.3], "shape": "flat"})");
  EXPECT_EQ(t.count, 7);
  EXPECT_EQ(t.radius, 0.25);
  EXPECT_EQ(t.seed, UINT64_MAX);
  EXPECT_TRUE(t.hairy);
  EXPECT_EQ(t.position, Eigen::Vector3d(1, 2, 3));
  EXPECT_FLOAT_EQ(t.albedo[2], 0.3f);
  EXPECT_EQ(t.shape, Shape::Flat);
}

TEST(ParamTable, ErrorsNameThePointerAndTheRangeTheDocsShow) {
  EXPECT_EQ(errorOf(R"({"count": 65, "albedo": [1, 1, 1]})"), "scene.json: /thing/count: expected an integer in [1, 64], got 65");
  EXPECT_NE(errorOf(R"({"radius_mm": 0, "albedo": [1, 1, 1]})").find("/thing/radius_mm: expected a number in (0, 50]"), std::string::npos);
  EXPECT_NE(errorOf(R"({"shape": "square", "albedo": [1, 1, 1]})").find("/thing/shape"), std::string::npos);
  EXPECT_EQ(errorOf(R"({"count": 2})"), "scene.json: /thing/albedo: required, expected [r, g, b] in [0, 1]");
  EXPECT_NE(errorOf(R"({"albedo": [1, 1, 1], "colour": 1})").find("/thing/colour"), std::string::npos);
}

TEST(ParamTable, WritesWhatItReads) {
  Thing t;
  t.count = 9, t.radius = 0.125, t.seed = 42, t.hairy = true, t.shape = Shape::Flat;
  t.position = Eigen::Vector3d(-1, 0.5, 2);
  t.albedo = Eigen::Array3f(0.25f, 0.5f, 1);
  nlohmann::json j = nlohmann::json::object();
  writeParams(t, table(), j);
  const Thing back = read(j.dump());
  EXPECT_EQ(back.count, 9);
  EXPECT_EQ(back.radius, 0.125);
  EXPECT_EQ(back.seed, 42u);
  EXPECT_TRUE(back.hairy);
  EXPECT_EQ(back.shape, Shape::Flat);
  EXPECT_EQ(back.position, t.position);
  EXPECT_TRUE((back.albedo == t.albedo).all());
}

TEST(ParamTable, DocumentsTypeRangeDefaultAndSourceOfEachKey) {
  const std::string doc = docTable(table());
  EXPECT_NE(doc.find("| `count` | integer in [1, 64] | — | 3 | how many (Eq. 5.2) |"), std::string::npos) << doc;
  EXPECT_NE(doc.find("| `radius_mm` | number in (0, 50] | mm | 0.25 | radius, \\|w . f\\| apart |"), std::string::npos) << doc;
  EXPECT_NE(doc.find("| `seed` | integer in [0, 2^64 − 1] | — | 1 |"), std::string::npos) << doc;
  EXPECT_NE(doc.find("| `position` | [x, y, z] in [−10^6, 10^6] | mm | [0, 0, 100] |"), std::string::npos) << doc;
  EXPECT_NE(doc.find("| `albedo` | [r, g, b] in [0, 1] | — | *required* |"), std::string::npos) << doc;
  EXPECT_NE(doc.find("| `shape` | `\"round\"` or `\"flat\"` | — | `\"round\"` |"), std::string::npos) << doc;
  EXPECT_EQ(docNumber(0.8f, true), "0.8");
  EXPECT_EQ(docNumber(65536), "2^16");
  EXPECT_EQ(docNumber(1e5), "10^5");
  EXPECT_EQ(docNumber(-2.6), "−2.6");
  EXPECT_EQ(docNumber(M_PI), "π");
  EXPECT_EQ(docNumber(0.1 + 0.2), "0.30000000000000004");  // the shortest text that reads back the same
}

}  // namespace
}  // namespace knit
