// Text forms of patterns (JSON, chart text, written instructions, SVG, knitout), the stitch
// mesh and the view query.
#include <gtest/gtest.h>

#include <regex>
#include <sstream>

#include "core/error.h"
#include "core/random.h"
#include "stitch/pattern_io.h"
#include "stitch/stitch_mesh.h"

using namespace knit;

namespace {
std::vector<Pattern> samples() {
  std::vector<Pattern> out;
  for (const auto& n : patternNames()) {
    out.push_back(namedPattern(n).tiled(7, 11));  // sizes the repeats do not divide
    Pattern r = namedPattern(n).tiled(8, 8);
    r.inTheRound = true;
    out.push_back(r);
  }
  Rng rng(4);
  for (int k = 0; k < 20; ++k) {
    Pattern p;
    p.rows = rng.uniformInt(1, 9);
    p.cols = rng.uniformInt(1, 13);
    for (int i = 0; i < p.rows * p.cols; ++i) p.cells.push_back(rng.uniform() < 0.5 ? Stitch::Knit : Stitch::Purl);
    p.inTheRound = k % 3 == 0;
    out.push_back(p);
  }
  return out;
}

std::string errorOf(const std::string& text) {
  try {
    patternFromInstructions(text, "p.txt");
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

// The message of the InputError that patternFromJson(text, "p.json") throws ("no error" if none).
std::string patternJsonError(const std::string& text) {
  try {
    patternFromJson(text, "p.json");
  } catch (const InputError& e) {
    return std::string(e.what());
  }
  return std::string("no error");
}
}  // namespace

TEST(PatternForms, EveryTextFormRoundTrips) {
  for (const Pattern& p : samples()) {
    EXPECT_EQ(patternFromJson(patternJson(p), "p.json"), p) << patternJson(p);
    EXPECT_EQ(patternFromChartText(chartText(p), "p.txt"), p) << chartText(p);
    Pattern q = patternFromInstructions(writtenInstructions(p), "p.txt");
    // Written instructions carry no repeat box: the reader finds the smallest repeat.
    EXPECT_EQ(q.cells, p.cells) << writtenInstructions(p);
    EXPECT_EQ(q.inTheRound, p.inTheRound);
    EXPECT_TRUE(q.tiled(q.rows, q.cols) == q);
    EXPECT_LE(q.repeatWidth(), p.repeatWidth());
    EXPECT_LE(q.repeatHeight(), p.repeatHeight());
  }
}

TEST(PatternForms, InstructionsReadAsKnittersWriteThem) {
  EXPECT_EQ(writtenInstructions(namedPattern("stockinette").tiled(2, 10)),
            "Cast on 10 sts.\nRow 1 (RS): k to end.\nRow 2 (WS): p to end.\n");
  // Garter is knit every row, flat.
  EXPECT_EQ(writtenInstructions(namedPattern("garter").tiled(2, 6)), "Cast on 6 sts.\nRow 1 (RS): k to end.\nRow 2 (WS): k to end.\n");
  // 2x2 rib over 10 sts: the chart KKPPKKPPKK is worked from the right on the RS.
  EXPECT_EQ(writtenInstructions(patternFromChart({"KKPPKKPPKK", "KKPPKKPPKK"})),
            "Cast on 10 sts.\nRow 1 (RS): *k2, p2; rep from * to last 2 sts, k2.\nRow 2 (WS): *p2, k2; rep from * to last 2 sts, p2.\n");
  Pattern seed = namedPattern("seed").tiled(2, 8);
  seed.inTheRound = true;
  EXPECT_EQ(writtenInstructions(seed), "Cast on 8 sts and join in the round.\nRnd 1: *p1, k1; rep from * to end.\nRnd 2: *k1, p1; rep from * to end.\n");
  // A hand-written pattern parses to the chart it describes.
  Pattern p = patternFromInstructions("Cast on 6 sts.\nRow 1 (RS): *k1, p1; rep from * to end.\nRow 2 (WS): k1, p5.\n", "p.txt");
  EXPECT_EQ(p.chartRows(), (std::vector<std::string>{"PKPKPK", "PKKKKK"}));
}

TEST(PatternForms, MalformedRowsNameLineAndColumn) {
  EXPECT_EQ(errorOf("Cast on 4 sts.\nRow 1 (RS): k4.\nRow 2 (WS): k2, x2.\n"),
            "p.txt: line 3, column 17: expected k or p followed by a count, got 'x2.'");
  EXPECT_EQ(errorOf("Cast on 4 sts.\nRow 1 (RS): k3.\n"), "p.txt: line 2, column 12: 3 stitches, expected 4");
  EXPECT_EQ(errorOf("Cast on 4 sts.\nRow 2 (RS): k4.\n"), "p.txt: line 2, column 6: expected row 1");
  EXPECT_EQ(errorOf("Cast on 4 sts.\nRow 1 (RS): k4\n"), "p.txt: line 2, column 15: expected '.', got ''");
  EXPECT_EQ(errorOf("Cast on 5 sts.\nRow 1 (RS): *k2, p2; rep from * to end.\n"),
            "p.txt: line 2, column 39: the repeat of 4 sts does not divide the 5 sts of the row");
  EXPECT_EQ(errorOf("Row 1 (RS): k4.\n"), "p.txt: line 1, column 1: expected 'Cast on', got 'Row 1 (RS): '");
  // A chart line that is only a row number ended in an unlocated std::invalid_argument (found
  // by fuzz/fuzz_pattern.cpp).
  // A header repeat that does not tile the chart was kept, so the JSON written from it could
  // not be read back (found by fuzz/fuzz_pattern.cpp): the smallest repeat is used instead.
  const Pattern stated = patternFromChartText("# flat, repeat 2 sts x 1 rows\n  ||-- 1\n", "p.txt");
  EXPECT_EQ(stated.repeatWidth(), 4);
  EXPECT_EQ(patternFromJson(patternJson(stated), "p.json"), stated);
  try {
    patternFromChartText("# -|\n2\n", "p.txt");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "p.txt: line 2: a chart row of | (knit) and - (purl), got only a row number");
  }
}

TEST(PatternForms, JsonWithRepeatedKeysDeepNestingOrBadNumbersIsRefusedWithItsPlace) {
  const auto err = patternJsonError;
  EXPECT_EQ(err(R"({"chart": ["KP"], "construction": "flat", "construction": "round"})"),
            "p.json: /construction: duplicate key, expected each key once per object");
  EXPECT_EQ(err("{\"chart\": " + std::string(100000, '[')).rfind("p.json: line 1, column 266: nesting deeper than 256", 0), 0u);
  EXPECT_EQ(err("{\"chart\": [\"KP\"],\n\"repeat\": [1e400, 1]}"),
            "p.json: line 2, column 12: expected a number within the range of a double (about 1.8e308), got 1e400");
  EXPECT_EQ(err("{\"chart\": [\"KP\"]}"), "no error");
}

TEST(PatternForms, OnlyRegularFilesAreRead) {
  for (const char* path : {"/dev/zero", "/"}) {
    try {
      loadPattern(path);
      ADD_FAILURE() << path;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(std::string(path) + ": expected the pattern file to be a regular file, got a "), std::string::npos)
          << e.what();
    }
  }
}

TEST(PatternForms, SmallestRepeatOfWrittenInstructions) {
  Pattern p = patternFromInstructions("Cast on 10 sts.\nRow 1 (RS): *k2, p2; rep from * to last 2 sts, k2.\n"
                                      "Row 2 (WS): *p2, k2; rep from * to last 2 sts, p2.\n", "p.txt");
  EXPECT_EQ(p.repeatWidth(), 4);
  EXPECT_EQ(p.repeatHeight(), 1);
  // A view of seed stitch 7 wide: its period is 2 though 2 does not divide 7.
  Pattern seed = namedPattern("seed").tiled(6, 7);
  seed.findSmallestRepeatOfView();
  EXPECT_EQ(seed.repeatWidth(), 2);
  EXPECT_EQ(seed.repeatHeight(), 2);
  // As one repeat of a tiled fabric, the same 6 x 7 chart repeats every 7 columns.
  seed.findSmallestTilingRepeat();
  EXPECT_EQ(seed.repeatWidth(), 7);
  EXPECT_EQ(seed.repeatHeight(), 2);
}

TEST(PatternForms, AChartRepeatsAsItIsTiled) {
  // A 5-row, 6-column chart whose sixth column repeats its first: tiled, the fabric repeats
  // every 6 columns, so its repeat is the whole width (the view of it alone has period 5).
  const std::string text = "|--|-|\n-||-|-\n||--||\n--||--\n|-|--|\n";
  const Pattern read = patternFromChartText(text, "c.txt");
  EXPECT_EQ(read.repeatWidth(), 6);
  EXPECT_EQ(read.repeatHeight(), 5);
  Pattern view = read;
  view.findSmallestRepeatOfView();
  EXPECT_EQ(view.repeatWidth(), 5);
  // Tiled to 12 columns, the fabric is the chart twice over, as a knitter repeats it.
  const Pattern fabric = read.tiled(5, 12);
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 12; ++c) EXPECT_EQ(fabric.at(r, c), read.at(r, c % 6)) << r << "," << c;
  // A chart that is two repeats of a 3-wide one is reduced to it.
  const Pattern twice = patternFromChartText("|-||-|\n-|--|-\n", "t.txt");
  EXPECT_EQ(twice.repeatWidth(), 3);
  EXPECT_EQ(twice.repeatHeight(), 2);
}

TEST(PatternForms, ChartTextPutsRowNumbersWhereRowsStart) {
  std::string t = chartText(patternFromChart({"KKPP", "PPKK", "KPKP"}));
  EXPECT_NE(t.find("\n  |-|- 3\n"), std::string::npos) << t;  // RS row 3 starts at the right
  EXPECT_NE(t.find("\n2 --||\n"), std::string::npos) << t;     // WS row 2 starts at the left
  try {
    patternFromChartText("||--\n|x--\n", "c.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "c.txt: line 2, column 2: 'x', expected | or K (knit), - or P (purl)");
  }
}

TEST(PatternForms, KnitoutHasOneKnitPerStitchPerRow) {
  Pattern p = namedPattern("rib2x2").tiled(5, 10);
  std::istringstream is(knitout(p));
  std::string line;
  std::getline(is, line);
  EXPECT_EQ(line, ";!knitout-2");
  const std::regex knit(R"(knit ([+-]) ([fb])(\d+) 3)"), xfer(R"(xfer ([fb])(\d+) ([fb])(\d+))"),
      tuck(R"(tuck [+-] f(\d+) 3)");
  int row = 0, tucks = 0;
  std::vector<int> knits(p.rows, 0), back(p.rows, 0);
  std::vector<std::vector<int>> onBack(p.rows + 1, std::vector<int>(p.cols + 1, 0));
  std::smatch m;
  while (std::getline(is, line)) {
    if (line.rfind("; row ", 0) == 0) row = std::stoi(line.substr(6));
    else if (std::regex_match(line, m, tuck)) ++tucks;
    else if (std::regex_match(line, m, knit)) {
      ASSERT_GE(row, 1) << line;
      int n = std::stoi(m[3]);
      ASSERT_TRUE(n >= 1 && n <= p.cols) << line;
      ++knits[row - 1];
      // Row 1 leftward, then alternating; back-bed knits are the purls of the chart.
      EXPECT_EQ(m[1], row % 2 == 1 ? "-" : "+") << line;
      EXPECT_EQ(m[2] == "b", p.at(row - 1, n - 1) == Stitch::Purl) << line;
      back[row - 1] += m[2] == "b";
    } else if (std::regex_match(line, m, xfer)) {
      EXPECT_EQ(m[2], m[4]) << line;  // transfers go straight across
      onBack[row][std::stoi(m[2])] += m[1] == "f" ? 1 : -1;
    }
  }
  EXPECT_EQ(tucks, p.cols);
  for (int r = 0; r < p.rows; ++r) {
    EXPECT_EQ(knits[r], p.cols) << "row " << r + 1;
    int purls = 0;
    for (int c = 0; c < p.cols; ++c) purls += p.at(r, c) == Stitch::Purl;
    EXPECT_EQ(back[r], purls);
    for (int c = 1; c <= p.cols; ++c) EXPECT_EQ(onBack[r + 1][c], 0) << "every loop returns to the front bed";
  }
}

TEST(PatternForms, SvgChartHasASquarePerStitchADotPerPurlAndTheRepeatBoxed) {
  Pattern p = namedPattern("diamond").tiled(9, 18);
  std::string svg = chartSvg(p, "diamond");
  auto count = [&](const std::string& needle) {
    size_t n = 0;
    for (size_t at = svg.find(needle); at != std::string::npos; at = svg.find(needle, at + 1)) ++n;
    return n;
  };
  EXPECT_EQ(count("stroke=\"#888\" stroke-width=\"1\"/>"), size_t(9 * 18));
  EXPECT_EQ(count("fill=\"black\"/>"), size_t(2 * 16));  // 16 purls per 9x9 diamond repeat
  EXPECT_EQ(count("stroke=\"#d00\" stroke-width=\"3\"/>"), 2u);  // the box and its key entry
  EXPECT_NE(svg.find("width=\"180\" height=\"180\" fill=\"none\" stroke=\"#d00\""), std::string::npos);
}

TEST(StitchMesh, FacesEdgesAndNeighboursOfADisc) {
  Pattern p = namedPattern("seed").tiled(4, 6);
  StitchMesh m = buildStitchMesh(p, 3.6, 2.9);
  EXPECT_EQ(m.faces.size(), 24u);
  EXPECT_EQ(m.vertices.size(), size_t(7 * 5));
  EXPECT_EQ(m.edges.size(), size_t(5 * 6 + 4 * 7));
  EXPECT_EQ(int(m.vertices.size()) - int(m.edges.size()) + int(m.faces.size()), 1);  // Euler: a disc
  for (int i = 0; i < int(m.faces.size()); ++i) {
    const StitchFace& f = m.faces[i];
    EXPECT_EQ(f.type, p.at(f.row, f.col));
    if (f.right >= 0) EXPECT_EQ(m.faces[f.right].left, i);
    if (f.above >= 0) EXPECT_EQ(m.faces[f.above].below, i);
  }
  int course = 0;
  for (const auto& e : m.edges) {
    course += e.course;
    EXPECT_TRUE(e.faceA >= 0 || e.faceB >= 0);
  }
  EXPECT_EQ(course, 5 * 6);
}

TEST(StitchMesh, ViewQueryKeepsTheStitchesACameraSees) {
  Pattern p = namedPattern("stockinette").tiled(40, 40);
  StitchMesh m = buildStitchMesh(p, 3.6, 2.9);
  LoopShape s = loopShapeFor(3.6, 2.9, 0.68);
  // The whole patch in view.
  Eigen::Vector3d centre(72, 58, 0);
  auto all = visibleStitches(m, s, 0.68, ViewFrustum::perspective(centre + Eigen::Vector3d(0, 0, 300), centre, {0, 1, 0}, 40, 1), 0);
  EXPECT_EQ(all.size(), m.faces.size());
  // A close-up of the stitch at row 10, column 10: a few stitches around it, never the far corner.
  Eigen::Vector3d at(10.5 * 3.6, 10.5 * 2.9, 0);
  auto some = visibleStitches(m, s, 0.68, ViewFrustum::perspective(at + Eigen::Vector3d(0, 0, 30), at, {0, 1, 0}, 20, 1), 0);
  EXPECT_LT(some.size(), 80u);
  EXPECT_GT(some.size(), 4u);
  EXPECT_NE(std::find(some.begin(), some.end(), m.face(10, 10)), some.end());
  EXPECT_EQ(std::find(some.begin(), some.end(), m.face(39, 39)), some.end());
  // Looking away from the patch: nothing.
  auto none = visibleStitches(m, s, 0.68, ViewFrustum::perspective(centre + Eigen::Vector3d(0, 0, 30), centre + Eigen::Vector3d(0, 0, 60), {0, 1, 0}, 40, 1), 0);
  EXPECT_TRUE(none.empty());
}

TEST(PatternForms, NumbersInWrittenInstructionsAreRangeChecked) {
  // "Cast on 1000000000 sts." was accepted (and a row of it allocated a GB); digits beyond an
  // int threw std::out_of_range from std::stoi.
  EXPECT_EQ(errorOf("Cast on 1000000000 sts.\nRow 1 (RS): k to end.\n"),
            "p.txt: line 1, column 9: expected a number of stitches to cast on in [1, 10000], got 1000000000");
  EXPECT_EQ(errorOf("Cast on 0 sts.\n"), "p.txt: line 1, column 9: expected a number of stitches to cast on in [1, 10000], got 0");
  EXPECT_EQ(errorOf("Cast on 4 sts.\nRow 1 (RS): k99999999999999999999.\n"),
            "p.txt: line 2, column 14: expected a count of stitches in [1, 4], got 99999999999999999999");
  EXPECT_EQ(errorOf("Cast on 4 sts.\nRow 99999999999999999999 (RS): k4.\n"), "p.txt: line 2, column 25: expected row 1");
  EXPECT_EQ(errorOf("Cast on 4 sts.\nRow 1 (RS): k2, p2, k2.\n"), "p.txt: line 2, column 21: more than the 4 sts of the row");
  EXPECT_EQ(errorOf("Cast on 6 sts.\nRow 1 (RS): *k1, p1; rep from * to last 99999999999 sts, k2.\n"),
            "p.txt: line 2, column 41: expected a number of stitches in [1, 6], got 99999999999");
  EXPECT_EQ(errorOf("Cast on 10000 sts.\nRow 1 (RS): k to end.\n"), "no error");
  // A pattern of more rows than a pattern may have stops at the first one too many.
  std::string rows = "Cast on 5000 sts.\n";
  for (int r = 1; r <= 3356; ++r) rows += "Row " + std::to_string(r) + (r % 2 ? " (RS)" : " (WS)") + ": k to end.\n";
  EXPECT_EQ(errorOf(rows), "p.txt: line 3357, column 1: more rows than a pattern may have: at most 10000 rows and 16777216 stitches in all");
}

TEST(PatternForms, RepeatAndChartSizesAreReadExactly) {
  const auto err = patternJsonError;
  // 4294967297 wrapped to 1 and was accepted as a repeat of one stitch.
  EXPECT_EQ(err(R"({"chart": ["KK", "KK"], "repeat": [4294967297, 1]})"), "p.json: /repeat/0: expected a repeat width in [1, 2], got 4294967297");
  EXPECT_EQ(err(R"({"chart": ["KK", "KK"], "repeat": [1, 18446744073709551615]})"),
            "p.json: /repeat/1: expected a repeat height in [1, 2], got 18446744073709551615");
  EXPECT_EQ(err(R"({"chart": ["KK", "KK"], "repeat": [1, 1]})"), "no error");
  EXPECT_THROW(patternFromChart(std::vector<std::string>(2, std::string(10001, 'K'))), std::invalid_argument);
  // A header repeat whose digits overflow an int is ignored, as one that does not fit.
  const Pattern p = patternFromChartText("# knit chart, 4 sts x 2 rows, flat, repeat 99999999999 sts x 1 rows\n  KKPP 2\n  KKPP 1\n", "c.txt");
  EXPECT_EQ(p.repeatWidth(), 4);
  EXPECT_EQ(p.repeatHeight(), 1);
}
