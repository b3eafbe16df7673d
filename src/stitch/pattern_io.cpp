#include "stitch/pattern_io.h"

#include <algorithm>
#include <charconv>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_object.h"
#include "core/text_file.h"

namespace knit {
namespace {

using json = nlohmann::json;

/// Whether row r (0-based, bottom first) is worked from the right side.
bool rightSideRow(const Pattern& p, int r) { return p.inTheRound || r % 2 == 0; }

/// The row's stitches in working order, as the knitter works them: 'k' or 'p'. A RS row is
/// worked right to left and shows what it works; a WS row is worked left to right from the
/// back, so a RS knit is a WS purl.
std::string workingOrder(const Pattern& p, int r) {
  std::string s;
  const bool rs = rightSideRow(p, r);
  for (int i = 0; i < p.cols; ++i) {
    int c = rs ? p.cols - 1 - i : i;
    bool knitOnRs = p.at(r, c) == Stitch::Knit;
    s += (knitOnRs == rs) ? 'k' : 'p';
  }
  return s;
}

void setFromWorkingOrder(Pattern& p, int r, const std::string& seq, bool rs) {
  for (int i = 0; i < p.cols; ++i) {
    int c = rs ? p.cols - 1 - i : i;
    bool knitWorked = seq[i] == 'k';
    p.at(r, c) = (knitWorked == rs) ? Stitch::Knit : Stitch::Purl;
  }
}

/// "k2, p2" from a sequence of 'k'/'p'.
std::string runs(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size();) {
    size_t j = i;
    while (j < s.size() && s[j] == s[i]) ++j;
    out += (out.empty() ? "" : ", ") + std::string(1, s[i]) + std::to_string(j - i);
    i = j;
  }
  return out;
}

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

/// A cursor over one line of written instructions, for errors with line and column.
struct Cursor {
  const std::string& line;
  size_t pos;
  int lineNo;
  const std::string& file;
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(file, "line " + std::to_string(lineNo) + ", column " + std::to_string(pos + 1), what);
  }
  void skipSpace() {
    while (pos < line.size() && line[pos] == ' ') ++pos;
  }
  bool accept(const std::string& word) {
    skipSpace();
    if (line.compare(pos, word.size(), word) == 0) {
      pos += word.size();
      return true;
    }
    return false;
  }
  void expect(const std::string& word) {
    if (!accept(word)) fail("expected '" + word + "', got '" + line.substr(pos, 12) + "'");
  }
  /// A decimal number in [lo, hi] (lo == hi: that number), read exactly: digits beyond any integer type are out of
  /// range too (std::stoi threw std::out_of_range on them).
  long long number(const std::string& what, long long lo, long long hi) {
    skipSpace();
    size_t start = pos;
    while (pos < line.size() && std::isdigit((unsigned char)line[pos])) ++pos;
    if (start == pos) fail("expected a number, got '" + line.substr(pos, 12) + "'");
    const std::string digits = line.substr(start, pos - start);
    long long v = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
    if (ec != std::errc() || end != digits.data() + digits.size() || v < lo || v > hi) {
      if (lo == hi) fail("expected " + what + " " + std::to_string(lo));
      pos = start;
      fail("expected " + what + " in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + digits);
    }
    return v;
  }
  /// "k2, p2, k1": stitches until a ';' or '.' or the end of the list; at most `cols`
  /// stitches in all (the row's length), so a count never allocates more than a row.
  std::string items(int cols, const char* of = "of the row") {
    std::string seq;
    for (;;) {
      skipSpace();
      if (pos >= line.size() || (line[pos] != 'k' && line[pos] != 'p'))
        fail("expected k or p followed by a count, got '" + line.substr(pos, 12) + "'");
      const size_t itemStart = pos;
      char st = line[pos++];
      const int n = int(number("a count of stitches", 1, cols));
      if (seq.size() + size_t(n) > size_t(cols)) {
        pos = itemStart;
        fail("more than the " + std::to_string(cols) + " sts " + of);
      }
      seq.append(size_t(n), st);
      skipSpace();
      if (pos < line.size() && line[pos] == ',') {
        // "..., rep" never follows a comma; a comma means another item.
        ++pos;
        continue;
      }
      return seq;
    }
  }
};

/// One instruction body for a row of `cols` stitches, in working order.
std::string parseBody(Cursor& c, int cols) {
  std::string seq;
  if (c.accept("k to end") || c.accept("knit")) seq.assign(size_t(cols), 'k');
  else if (c.accept("p to end") || c.accept("purl")) seq.assign(size_t(cols), 'p');
  else if (c.accept("*")) {
    std::string rep = c.items(cols);
    c.expect(";");
    c.expect("rep from * to");
    if (c.accept("end")) {
      if (cols % int(rep.size()) != 0)
        c.fail("the repeat of " + std::to_string(rep.size()) + " sts does not divide the " + std::to_string(cols) + " sts of the row");
      for (int i = 0; i < cols; ++i) seq += rep[size_t(i) % rep.size()];
    } else {
      c.expect("last");
      const int n = int(c.number("a number of stitches", 1, cols));
      if (!c.accept("sts") && !c.accept("st")) c.fail("expected 'st' or 'sts'");
      c.expect(",");
      std::string tail = c.items(n, "after the repeat");
      if (int(tail.size()) != n) c.fail("expected " + std::to_string(n) + " sts after the repeat, got " + std::to_string(tail.size()));
      int body = cols - n;
      if (body < 0 || body % int(rep.size()) != 0)
        c.fail("the repeat of " + std::to_string(rep.size()) + " sts does not fill the row before its last " + std::to_string(n));
      for (int i = 0; i < body; ++i) seq += rep[size_t(i) % rep.size()];
      seq += tail;
    }
  } else {
    seq = c.items(cols);
  }
  c.expect(".");
  c.skipSpace();
  if (c.pos != c.line.size()) c.fail("unexpected text after the row's end");
  return seq;
}

}  // namespace

// ---- JSON -------------------------------------------------------------------------------

std::string patternJson(const Pattern& p) {
  json j;
  j["chart"] = p.chartRows();
  j["repeat"] = {p.repeatWidth(), p.repeatHeight()};
  j["construction"] = p.inTheRound ? "round" : "flat";
  j["stitches"] = {p.cols, p.rows};
  return j.dump(2) + "\n";
}

Pattern patternFromJson(const std::string& text, const std::string& file) {
  const json j = parseJson(text, file);
  JsonObject o(j, "", file);
  o.allow("name");
  o.allow("stitches");
  if (!o.has("chart") || !o.raw("chart").is_array()) o.fail("/chart", "expected an array of K/P rows, bottom row first");
  std::vector<std::string> rows;
  const json& chart = o.raw("chart");
  for (size_t i = 0; i < chart.size(); ++i) {
    if (!chart[i].is_string()) o.fail("/chart/" + std::to_string(i), "expected a string of K and P");
    rows.push_back(chart[i].get<std::string>());
  }
  Pattern p;
  try {
    p = patternFromChart(rows);
  } catch (const std::invalid_argument& e) {
    o.fail("/chart", std::string("bad chart: ") + e.what());
  }
  if (o.has("repeat")) {
    const json& r = o.raw("repeat");
    if (!r.is_array() || r.size() != 2 || !r[0].is_number_integer() || !r[1].is_number_integer())
      o.fail("/repeat", "expected [columns, rows] of the repeat");
    p.repeatCols = int(jsonInteger(r[0], file, "/repeat/0", 1, p.cols, "a repeat width"));
    p.repeatRows = int(jsonInteger(r[1], file, "/repeat/1", 1, p.rows, "a repeat height"));
    if (!(p.tiled(p.rows, p.cols) == p)) o.fail("/repeat", "the chart does not repeat with this repeat");
  }
  p.inTheRound = o.str("construction", "flat", {"flat", "round"}) == "round";
  o.finish();
  return p;
}

// ---- Chart text -------------------------------------------------------------------------

std::string chartText(const Pattern& p) {
  std::ostringstream os;
  os << "# knit chart, " << p.cols << " sts x " << p.rows << " rows, " << (p.inTheRound ? "in the round" : "flat")
     << ", repeat " << p.repeatWidth() << " sts x " << p.repeatHeight() << " rows\n";
  os << "# key: | knit on the right side (blank square), - purl on the right side (dot)\n";
  os << "# top row first; each row's number is on the side where it starts\n";
  const int w = int(std::to_string(p.rows).size());
  for (int r = p.rows - 1; r >= 0; --r) {
    std::string cells;
    for (int c = 0; c < p.cols; ++c) cells += p.at(r, c) == Stitch::Knit ? '|' : '-';
    std::string num = std::to_string(r + 1);
    if (rightSideRow(p, r)) os << std::string(size_t(w) + 1, ' ') << cells << ' ' << num << '\n';
    else os << std::string(size_t(w) - num.size(), ' ') << num << ' ' << cells << '\n';
  }
  return os.str();
}

Pattern patternFromChartText(const std::string& text, const std::string& file) {
  std::vector<std::string> rowsTopFirst;
  std::vector<int> lineNos;
  bool round = false;
  std::istringstream is(text);
  std::string line;
  for (int lineNo = 1; std::getline(is, line); ++lineNo) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find("in the round") != std::string::npos && line.rfind("#", 0) == 0) round = true;
    size_t first = line.find_first_not_of(' ');
    if (first == std::string::npos || line[first] == '#') continue;
    // Cells are the non-space characters that are not digits (row numbers on either side).
    std::string cells;
    for (size_t i = 0; i < line.size(); ++i) {
      char ch = line[i];
      if (ch == ' ' || std::isdigit((unsigned char)ch)) continue;
      if (ch == '|' || ch == 'K' || ch == 'k' || ch == '.') cells += 'K';
      else if (ch == '-' || ch == 'P' || ch == 'p' || ch == 'o') cells += 'P';
      else
        throw InputError(file, "line " + std::to_string(lineNo) + ", column " + std::to_string(i + 1),
                         "'" + std::string(1, ch) + "', expected | or K (knit), - or P (purl)");
    }
    if (cells.empty())
      throw InputError(file, "line " + std::to_string(lineNo), "a chart row of | (knit) and - (purl), got only a row number");
    rowsTopFirst.push_back(cells);
    lineNos.push_back(lineNo);
  }
  if (rowsTopFirst.empty()) throw InputError(file, "", "no chart rows");
  for (size_t i = 1; i < rowsTopFirst.size(); ++i)
    if (rowsTopFirst[i].size() != rowsTopFirst[0].size())
      throw InputError(file, "line " + std::to_string(lineNos[i]),
                       std::to_string(rowsTopFirst[i].size()) + " stitches, expected " + std::to_string(rowsTopFirst[0].size()));
  std::reverse(rowsTopFirst.begin(), rowsTopFirst.end());
  Pattern p;
  try {
    p = patternFromChart(rowsTopFirst);
  } catch (const std::invalid_argument& e) {
    throw InputError(file, "", std::string("a chart of at most the pattern limits: ") + e.what());
  }
  p.inTheRound = round;
  // The repeat, if the header states it ("repeat W sts x H rows"), else the chart is one
  // repeat of the tiled fabric: the smallest repeat that tiles to the same fabric.
  p.findSmallestTilingRepeat();
  size_t at = text.find("repeat ");
  if (at != std::string::npos) {
    // Read exactly (sscanf's %d overflowed on long digit strings); a header repeat that does
    // not fit the chart is ignored, as before.
    long long w = 0, h = 0;
    char sts[5] = "", x = 0, rowsWord[5] = "";
    const char* q = text.c_str() + at + 7;
    auto digits = [&](long long& v) {
      const char* end = q;
      while (std::isdigit((unsigned char)*end)) ++end;
      const auto [stop, ec] = std::from_chars(q, end, v);
      const bool ok = end != q && ec == std::errc() && stop == end;
      q = end;
      return ok;
    };
    if (digits(w) && std::sscanf(q, " %3s %c", sts, &x) == 2 && std::string(sts) == "sts" && x == 'x') {
      q = std::strchr(q, 'x') + 1;
      while (*q == ' ') ++q;
      if (digits(h) && std::sscanf(q, " %4s", rowsWord) == 1 && std::string(rowsWord) == "rows" && w >= 1 && h >= 1 && w <= p.cols &&
          h <= p.rows) {
        // Only a repeat that tiles the chart (the JSON form refuses any other).
        Pattern stated = p;
        stated.repeatCols = int(w);
        stated.repeatRows = int(h);
        if (stated.tiled(p.rows, p.cols) == stated) p = stated;
      }
    }
  }
  return p;
}

// ---- Written instructions ---------------------------------------------------------------

std::string writtenInstructions(const Pattern& p) {
  std::ostringstream os;
  os << "Cast on " << p.cols << " sts" << (p.inTheRound ? " and join in the round" : "") << ".\n";
  for (int r = 0; r < p.rows; ++r) {
    const std::string s = workingOrder(p, r);
    // The shortest period q with s[i] = s[i mod q].
    size_t q = 1;
    for (; q < s.size(); ++q) {
      bool ok = true;
      for (size_t i = q; i < s.size() && ok; ++i) ok = s[i] == s[i - q];
      if (ok) break;
    }
    std::string body;
    if (q == 1) body = std::string(1, s[0]) + " to end";
    else if (q == s.size() || s.size() < 2 * q) body = runs(s);
    else if (s.size() % q == 0) body = "*" + runs(s.substr(0, q)) + "; rep from * to end";
    else {
      size_t tail = s.size() % q;
      body = "*" + runs(s.substr(0, q)) + "; rep from * to last " + std::to_string(tail) + (tail == 1 ? " st, " : " sts, ") +
             runs(s.substr(s.size() - tail));
    }
    if (p.inTheRound) os << "Rnd " << r + 1 << ": " << body << ".\n";
    else os << "Row " << r + 1 << (rightSideRow(p, r) ? " (RS): " : " (WS): ") << body << ".\n";
  }
  return os.str();
}

Pattern patternFromInstructions(const std::string& text, const std::string& file) {
  std::istringstream is(text);
  std::string line;
  int lineNo = 0, cols = -1;
  bool round = false;
  std::vector<std::string> rows;
  std::vector<bool> rs;
  while (std::getline(is, line)) {
    ++lineNo;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(' ') == std::string::npos) continue;
    Cursor c{line, 0, lineNo, file};
    if (cols < 0) {
      c.expect("Cast on");
      cols = int(c.number("a number of stitches to cast on", 1, kMaxPatternSide));
      c.expect("sts");
      round = c.accept("and join in the round");
      c.expect(".");
      continue;
    }
    const int expected = int(rows.size()) + 1;
    if (expected > kMaxPatternSide || double(expected) * cols > double(kMaxPatternCells))
      c.fail("more rows than a pattern may have: at most " + std::to_string(kMaxPatternSide) + " rows and " +
             std::to_string(kMaxPatternCells) + " stitches in all");
    bool rightSide;
    if (round) {
      c.expect("Rnd");
      c.number("round", expected, expected);
      rightSide = true;
    } else {
      c.expect("Row");
      c.number("row", expected, expected);
      if (c.accept("(RS)")) rightSide = true;
      else if (c.accept("(WS)")) rightSide = false;
      else c.fail("expected (RS) or (WS)");
    }
    c.expect(":");
    size_t bodyStart = c.pos;
    std::string seq = parseBody(c, cols);
    if (int(seq.size()) != cols) {
      c.pos = bodyStart;
      c.fail(std::to_string(seq.size()) + " stitches, expected " + std::to_string(cols));
    }
    rows.push_back(seq);
    rs.push_back(rightSide);
  }
  if (cols < 0) throw InputError(file, "line 1", "expected 'Cast on N sts.'");
  if (rows.empty()) throw InputError(file, "line " + std::to_string(lineNo), "expected at least one row");
  Pattern p;
  p.rows = int(rows.size());
  p.cols = cols;
  p.inTheRound = round;
  p.cells.assign(size_t(p.rows) * cols, Stitch::Knit);
  for (int r = 0; r < p.rows; ++r) setFromWorkingOrder(p, r, rows[r], rs[r]);
  // Written instructions carry no repeat box, and describe a finite piece ("*k2, p2; rep
  // from * to last 2 sts, k2" over 10 stitches): its repeat is the smallest period of that
  // view, 4, whether it divides the width or not.
  p.findSmallestRepeatOfView();
  return p;
}

// ---- Chart image (SVG) --------------------------------------------------------------------

std::string chartSvg(const Pattern& p, const std::string& title) {
  const int s = 20, margin = 40, keyH = 70;
  const int W = std::max(p.cols * s + 2 * margin, 520), H = p.rows * s + 2 * margin + keyH;
  std::ostringstream os;
  os << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  os << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H << "\" viewBox=\"0 0 " << W << ' ' << H
     << "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  os << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  if (!title.empty()) os << "<text x=\"" << margin << "\" y=\"20\" font-size=\"14\">" << title << "</text>\n";
  auto cellX = [&](int c) { return margin + c * s; };
  auto cellY = [&](int r) { return margin + (p.rows - 1 - r) * s; };  // row 1 at the bottom
  for (int r = 0; r < p.rows; ++r)
    for (int c = 0; c < p.cols; ++c) {
      os << "<rect x=\"" << cellX(c) << "\" y=\"" << cellY(r) << "\" width=\"" << s << "\" height=\"" << s
         << "\" fill=\"white\" stroke=\"#888\" stroke-width=\"1\"/>";
      if (p.at(r, c) == Stitch::Purl)
        os << "<circle cx=\"" << cellX(c) + s / 2 << "\" cy=\"" << cellY(r) + s / 2 << "\" r=\"" << s / 6 << "\" fill=\"black\"/>";
      os << '\n';
    }
  // Row numbers on the side where each row starts: RS rows at the right, WS rows at the left.
  for (int r = 0; r < p.rows; ++r) {
    int y = cellY(r) + s / 2 + 4;
    if (rightSideRow(p, r)) os << "<text x=\"" << cellX(p.cols) + 6 << "\" y=\"" << y << "\">" << r + 1 << "</text>\n";
    else os << "<text x=\"" << margin - 6 << "\" y=\"" << y << "\" text-anchor=\"end\">" << r + 1 << "</text>\n";
  }
  // Stitch numbers along the bottom, counted from the right as RS rows are worked.
  for (int c = 0; c < p.cols; ++c)
    os << "<text x=\"" << cellX(c) + s / 2 << "\" y=\"" << cellY(0) + s + 14 << "\" text-anchor=\"middle\" font-size=\"9\">"
       << p.cols - c << "</text>\n";
  // The repeat, boxed, anchored at the bottom left.
  os << "<rect x=\"" << cellX(0) << "\" y=\"" << cellY(p.repeatHeight() - 1) << "\" width=\"" << p.repeatWidth() * s
     << "\" height=\"" << p.repeatHeight() * s << "\" fill=\"none\" stroke=\"#d00\" stroke-width=\"3\"/>\n";
  // Key.
  int ky = margin + p.rows * s + 34;
  os << "<rect x=\"" << margin << "\" y=\"" << ky << "\" width=\"" << s << "\" height=\"" << s
     << "\" fill=\"white\" stroke=\"#888\"/><text x=\"" << margin + s + 6 << "\" y=\"" << ky + 14
     << "\">knit on RS, purl on WS</text>\n";
  os << "<rect x=\"" << margin + 170 << "\" y=\"" << ky << "\" width=\"" << s << "\" height=\"" << s
     << "\" fill=\"white\" stroke=\"#888\"/><circle cx=\"" << margin + 170 + s / 2 << "\" cy=\"" << ky + s / 2 << "\" r=\"" << s / 6
     << "\"/><text x=\"" << margin + 170 + s + 6 << "\" y=\"" << ky + 14 << "\">purl on RS, knit on WS</text>\n";
  os << "<rect x=\"" << margin + 350 << "\" y=\"" << ky << "\" width=\"" << s << "\" height=\"" << s
     << "\" fill=\"none\" stroke=\"#d00\" stroke-width=\"3\"/><text x=\"" << margin + 350 + s + 6 << "\" y=\"" << ky + 14
     << "\">repeat</text>\n";
  os << "</svg>\n";
  return os.str();
}

// ---- Knitout ----------------------------------------------------------------------------

std::string knitout(const Pattern& p, int carrier) {
  std::ostringstream os;
  const std::string cs = std::to_string(carrier);
  os << ";!knitout-2\n;;Carriers: 1 2 3 4 5 6 7 8 9 10\n";
  os << "; flat swatch, " << p.cols << " sts x " << p.rows << " rows, right side facing the front bed;\n";
  os << "; chart column c (from the left, as the RS shows it) is needle c + 1\n";
  os << "inhook " << cs << "\n";
  // Cast on: tuck every other needle leftward, the others rightward.
  os << "; cast on\n";
  for (int n = p.cols; n >= 1; --n)
    if ((p.cols - n) % 2 == 0) os << "tuck - f" << n << ' ' << cs << '\n';
  for (int n = 1; n <= p.cols; ++n)
    if ((p.cols - n) % 2 == 1) os << "tuck + f" << n << ' ' << cs << '\n';
  os << "releasehook " << cs << "\n";
  for (int r = 0; r < p.rows; ++r) {
    // Row 1 is worked leftward (RS rows are read right to left); then directions alternate.
    const bool leftward = r % 2 == 0;
    os << "; row " << r + 1 << '\n';
    for (int c = 0; c < p.cols; ++c)
      if (p.at(r, c) == Stitch::Purl) os << "xfer f" << c + 1 << " b" << c + 1 << '\n';
    for (int i = 0; i < p.cols; ++i) {
      int c = leftward ? p.cols - 1 - i : i;
      os << "knit " << (leftward ? '-' : '+') << ' ' << (p.at(r, c) == Stitch::Purl ? 'b' : 'f') << c + 1 << ' ' << cs << '\n';
    }
    for (int c = 0; c < p.cols; ++c)
      if (p.at(r, c) == Stitch::Purl) os << "xfer b" << c + 1 << " f" << c + 1 << '\n';
  }
  os << "; take the swatch off the machine\nouthook " << cs << '\n';
  for (int n = 1; n <= p.cols; ++n) os << "drop f" << n << '\n';
  return os.str();
}

// ---- Files ------------------------------------------------------------------------------

Pattern loadPattern(const std::filesystem::path& file) {
  std::string text = readTextFile(file, "pattern file");
  size_t first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && text[first] == '{') return patternFromJson(text, file.string());
  if (text.compare(first == std::string::npos ? 0 : first, 7, "Cast on") == 0) return patternFromInstructions(text, file.string());
  return patternFromChartText(text, file.string());
}

void savePattern(const std::filesystem::path& file, const Pattern& p, const std::string& title) {
  const std::string name = file.filename().string();
  if (endsWith(name, ".json")) writeFileAtomically(file, patternJson(p));
  else if (endsWith(name, "instructions.txt")) writeFileAtomically(file, writtenInstructions(p));
  else if (endsWith(name, ".txt")) writeFileAtomically(file, chartText(p));
  else if (endsWith(name, ".svg")) writeFileAtomically(file, chartSvg(p, title));
  else if (endsWith(name, ".k")) writeFileAtomically(file, knitout(p));
  else throw InputError(file.string(), "", "expected a pattern file ending in .json, .txt, instructions.txt, .svg or .k");
}

}  // namespace knit
