// knitdocs: writes the key tables of docs/scene-format.md and docs/yarn-format.md from the
// parameter tables the parsers read by (src/scene/scene_keys.cpp, src/yarn/yarn_io.cpp), so
// the documentation cannot drift from the code.
//   knitdocs [--check] DOCS_DIR
// Each table stands in its file between a line that begins `<!-- knitdocs: NAME` and the line
// `<!-- knitdocs end -->`; what is between them is replaced. With --check nothing is written
// and the exit code is 1 where a file differs from what would be written (the test suite runs
// it on the committed docs).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include "cli_main.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/text_file.h"
#include "scene/scene.h"
#include "yarn/yarn_io.h"

namespace fs = std::filesystem;
using namespace knit;

namespace {

const std::string kBegin = "<!-- knitdocs: ", kEnd = "<!-- knitdocs end -->";

/// `text` with every marked block replaced by its table; each of `tables` must be placed once.
std::string generate(const fs::path& file, const std::string& text, const std::vector<std::pair<std::string, std::string>>& tables) {
  std::map<std::string, std::string> byName(tables.begin(), tables.end());
  std::map<std::string, int> placed;
  std::istringstream in(text);
  std::string out, line, open;
  int lineNo = 0, openLine = 0;
  while (std::getline(in, line)) {
    ++lineNo;
    const std::string where = "line " + std::to_string(lineNo);
    if (line.rfind(kBegin, 0) == 0) {
      if (!open.empty()) throw InputError(file.string(), where, "expected " + kEnd + " closing the block of line " + std::to_string(openLine));
      std::string name = line.substr(kBegin.size());
      name = name.substr(0, name.find_first_of(" -"));
      if (!byName.count(name)) {
        std::string list;
        for (const auto& [n, t] : tables) list += (list.empty() ? "" : ", ") + n;
        throw InputError(file.string(), where, "unknown table '" + name + "', expected one of " + list);
      }
      if (placed[name]++) throw InputError(file.string(), where, "table '" + name + "' placed a second time");
      open = name;
      openLine = lineNo;
      out += line + "\n" + byName[name];
    } else if (line == kEnd) {
      if (open.empty()) throw InputError(file.string(), where, kEnd + " without a block it closes");
      open.clear();
      out += line + "\n";
    } else if (open.empty()) {
      out += line + "\n";
    }
  }
  if (!open.empty()) throw InputError(file.string(), "line " + std::to_string(openLine), "expected " + kEnd + " closing this block");
  for (const auto& [n, t] : tables)
    if (!placed.count(n)) throw InputError(file.string(), "", "expected the table '" + n + "' (a line " + kBegin + n + " -->)");
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"knitdocs: write the key tables of docs/scene-format.md and docs/yarn-format.md from the parsers' tables"};
  std::string dir;
  bool check = false;
  app.add_option("docs", dir, "the docs folder")->required();
  app.add_flag("--check", check, "write nothing; exit 1 where a file differs from the code's tables");
  if (auto rc = parseCommandLine(app, argc, argv)) return *rc;
  return runReportingErrors("knitdocs", [&] {
    const std::vector<std::pair<fs::path, std::vector<std::pair<std::string, std::string>>>> docs = {
        {fs::path(dir) / "scene-format.md", sceneFormatTables()}, {fs::path(dir) / "yarn-format.md", yarnFormatTables()}};
    int differ = 0;
    for (const auto& [file, tables] : docs) {
      const std::string text = readTextFile(file, "documentation file");
      const std::string updated = generate(file, text, tables);
      if (updated == text) continue;
      if (check) {
        std::fprintf(stderr, "%s: its key tables differ from the code's; run knitdocs %s\n", file.c_str(), dir.c_str());
        ++differ;
      } else {
        writeFileAtomically(file, updated);
        std::printf("%s: key tables written\n", file.c_str());
      }
    }
    return differ ? 1 : 0;
  });
}
