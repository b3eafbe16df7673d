// knitrender as a user runs it: outputs and metadata, and one clear line with exit code 2
// and no output file for every kind of bad input.
#include <algorithm>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <random>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "scene/btf.h"
#include "render/image_io.h"
#include "scene/scene.h"
#include "stitch/pattern_io.h"
#include "yarn/yarn_io.h"

namespace fs = std::filesystem;

namespace {
struct Result {
  int code;
  std::string output;
};

Result run(const std::string& args, const char* exe = KNITRENDER_EXE) {
  std::string cmd = std::string(exe) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 512> buf;
  while (fgets(buf.data(), buf.size(), p)) out += buf.data();
  int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

/// Starts `cmd` through sh (exec'd, so the pid is the tool's), its output to /dev/null.
pid_t spawn(const std::string& cmd) {
  pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", ("exec " + cmd + " >/dev/null 2>&1").c_str(), (char*)nullptr);
    _exit(127);
  }
  return pid;
}

/// The exit code of `pid` once it ends within `seconds` (-1 if killed by a signal), or -2
/// when it did not (it is then killed); `took` gets the seconds waited.
int waitExit(pid_t pid, double seconds, double* took = nullptr) {
  const auto t0 = std::chrono::steady_clock::now();
  int status = 0;
  for (;;) {
    if (waitpid(pid, &status, WNOHANG) == pid) break;
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (t > seconds) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      if (took) *took = t;
      return -2;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (took) *took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}
/// Waits up to `seconds` until process `pid` catches signal `sig` (its handler is installed:
/// the signal's bit in SigCgt of /proc/PID/status). A signal sent before that, as under a
/// sanitizer's slow start, kills the process by its default action instead.
bool catches(pid_t pid, int sig, double seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    std::ifstream status("/proc/" + std::to_string(pid) + "/status");
    for (std::string line; std::getline(status, line);)
      if (line.rfind("SigCgt:", 0) == 0 && (std::stoull(line.substr(7), nullptr, 16) >> (sig - 1) & 1)) return true;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > seconds) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}
/// Waits up to `seconds` for `f` to exist.
bool appears(const fs::path& f, double seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  while (!fs::exists(f)) {
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > seconds) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

class Cli : public ::testing::Test {
 protected:
  fs::path dir;
  void SetUp() override {
    dir = fs::temp_directory_path() / ("knitcli_" + std::to_string(::getpid()) + "_" +
                                       ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }

  fs::path write(const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return dir / name;
  }
  std::string tiny() {
    std::ifstream in(std::string(TEST_DATA_DIR) + "/tiny.json");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  std::string replaced(const std::string& from, const std::string& to) {
    std::string s = tiny();
    size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return s.replace(at, from.size(), to);
  }
  /// Runs a bad scene; expects exit 2, one line naming file and pointer, and no output.
  void expectRejected(const std::string& scene, const std::string& fragment) {
    fs::path s = write("bad.json", scene);
    Result r = run(s.string() + " -q -o " + (dir / "out.exr").string());
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find(s.string()), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(fragment), std::string::npos) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_FALSE(fs::exists(dir / "out.exr"));
    EXPECT_FALSE(fs::exists(dir / "out.png"));
  }
};
}  // namespace

TEST_F(Cli, RendersExrWithMetadataAndPng) {
  fs::path s = write("tiny.json", tiny());
  Result r = run(s.string() + " -q --spp 2 --seed 9 -o " + (dir / "t.exr").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output, "");  // --quiet
  ASSERT_TRUE(fs::exists(dir / "t.exr"));
  ASSERT_TRUE(fs::exists(dir / "t.png"));
  EXPECT_EQ(knit::readImageAttribute(dir / "t.exr", "knit:spp"), "2");
  EXPECT_EQ(knit::readImageAttribute(dir / "t.exr", "knit:seed"), "9");
  EXPECT_EQ(knit::readImageAttribute(dir / "t.exr", "knit:scene_hash").size(), 16u);
  EXPECT_FALSE(knit::readImageAttribute(dir / "t.exr", "knit:render_time_s").empty());
  knit::Film f = knit::readImage(dir / "t.exr");
  EXPECT_EQ(f.width, 64);
  EXPECT_EQ(f.height, 64);
  // Nothing but the two outputs and the scene in the directory (no temporaries left).
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 3);
}

TEST_F(Cli, ProgressLinesWhenNotATerminal) {
  fs::path s = write("tiny.json", tiny());
  Result r = run(s.string() + " --spp 1 -o " + (dir / "t.exr").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("render: 100%"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("eta"), std::string::npos) << r.output;
}

TEST_F(Cli, RejectsMalformedJson) { expectRejected("{ \"camera\": ", "not valid JSON"); }

TEST_F(Cli, RejectsUnknownKey) {
  expectRejected(replaced("\"albedo\": [0.9, 0.9, 0.9]", "\"albedo\": [0.9, 0.9, 0.9], \"colour\": 1"),
                 "/objects/0/colour: unknown key");
}

TEST_F(Cli, RejectsWrongType) {
  expectRejected(replaced("\"fibers_per_ply\": 20", "\"fibers_per_ply\": \"many\""),
                 "/objects/0/yarn/fibers_per_ply: expected an integer, got a string");
}

TEST_F(Cli, RejectsNegativeSpp) {
  expectRejected(replaced("\"spp\": 4", "\"spp\": -4"), "/integrator/spp: expected an integer in [1, 1048576], got -4");
}

TEST_F(Cli, RejectsFovOutOfRange) {
  expectRejected(replaced("\"fov_deg\": 22.0", "\"fov_deg\": 190"), "/camera/fov_deg: expected a number in (0, 180), got 190");
}

TEST_F(Cli, RejectsZeroStitches) {
  expectRejected(replaced("\"stitches\": [6, 4]", "\"stitches\": [6, 0]"), "/objects/0/stitches/1: expected rows in [1, 400], got 0");
}

TEST_F(Cli, RejectsMissingPatternFile) {
  expectRejected(replaced("\"pattern\": \"stockinette\"", "\"pattern\": \"charts/none.json\""),
                 "/objects/0/pattern: pattern file");
}

TEST_F(Cli, RejectsMissingSceneFile) {
  Result r = run((dir / "nope.json").string() + " -q -o " + (dir / "out.exr").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("nope.json: cannot open the scene file"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out.exr"));
}

TEST_F(Cli, ReadsAPatternFileBesideTheScene) {
  write("rib.txt", "# 2x2 rib, top row first\nKKPPKK\nKKPPKK\n");
  fs::path s = write("tiny.json", replaced("\"pattern\": \"stockinette\"", "\"pattern\": \"rib.txt\""));
  Result r = run(s.string() + " -q --spp 1 -o " + (dir / "t.exr").string());
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "t.exr"));
}

TEST_F(Cli, InterruptLeavesNoFile) {
  // A long render interrupted with SIGINT exits non-zero and leaves no output or temporary.
  fs::path s = write("tiny.json", tiny());
  std::string cmd = std::string(KNITRENDER_EXE) + " " + s.string() + " -q --spp 100000 -o " + (dir / "t.exr").string();
  pid_t pid = spawn(cmd);
  // Signalled once its handler is installed (a loaded suite can delay the start past any fixed
  // wait, and the default action kills), then once the render is under way.
  ASSERT_TRUE(catches(pid, SIGINT, 60));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  kill(pid, SIGINT);
  EXPECT_EQ(waitExit(pid, 30), 130);
  EXPECT_FALSE(fs::exists(dir / "t.exr"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);  // only the scene
}

TEST_F(Cli, BtfCaptureWritesTheArrayItsDescriptionAndASheetAndResumes) {
  // The CI preset of scenes/btf: 6 directions, 8 texels along the seed stitch's 2 x 2 tile.
  fs::copy_file(fs::path(SCENES_DIR) / "btf" / "ci.btf.json", dir / "ci.btf.json");
  fs::copy_file(fs::path(SCENES_DIR) / "btf" / "seed.json", dir / "seed.json");
  const std::string spec = (dir / "ci.btf.json").string();
  Result r = run("--btf " + spec + " -o " + (dir / "ci.npy").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("6 views x 6 lights of 8x6 texels"), std::string::npos) << r.output;
  std::ifstream npy(dir / "ci.npy", std::ios::binary);
  std::string head(128, '\0');
  npy.read(head.data(), 128);
  EXPECT_EQ(head.substr(1, 5), "NUMPY");
  EXPECT_NE(head.find("'shape': (6, 6, 6, 8, 3)"), std::string::npos) << head;
  EXPECT_EQ(fs::file_size(dir / "ci.npy"), 128u + 6 * 6 * 6 * 8 * 3 * 4);
  std::ifstream desc(dir / "ci.npy.json");
  const std::string d((std::istreambuf_iterator<char>(desc)), {});
  EXPECT_NE(d.find("\"direction_set\": \"fibonacci\""), std::string::npos) << d;
  EXPECT_TRUE(fs::exists(dir / "ci.png"));
  EXPECT_FALSE(fs::exists(dir / "ci.npy.parts"));
  // The EXR atlas: lights across, views down.
  r = run("--btf " + spec + " -q -o " + (dir / "ci.exr").string());
  ASSERT_EQ(r.code, 0) << r.output;
  const knit::Film atlas = knit::readImage(dir / "ci.exr");
  EXPECT_EQ(atlas.width, 6 * 8);
  EXPECT_EQ(atlas.height, 6 * 6);
  EXPECT_EQ(knit::readImageAttribute(dir / "ci.exr", "knit:texels"), "8x6");

  // Bad input: one line, exit 2, nothing written.
  for (const auto& [args, fragment] : std::vector<std::pair<std::string, std::string>>{
           {"--btf " + spec + " --curves", "--btf"},
           {"--btf " + spec + " " + spec, "one of them"},
           {"--btf " + write("bad.btf.json", R"({"scene": "seed.json", "texel": 8})").string(), "/texel"},
           {"--btf " + spec + " -o " + (dir / "ci.tif").string(), "-o"},
       }) {
    r = run(args + " -q");
    EXPECT_EQ(r.code, 2) << args << ": " << r.output;
    EXPECT_NE(r.output.find(fragment), std::string::npos) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  }
  EXPECT_FALSE(fs::exists(dir / "bad.btf.npy"));

  // Interrupted after its first views, the capture keeps them, and the same command resumes.
  fs::remove(dir / "ci.npy");
  const std::string cmd = std::string(KNITRENDER_EXE) + " --btf " + spec + " -q --spp 400 -o " + (dir / "ci.npy").string();
  pid_t pid = spawn(cmd);
  const fs::path first = dir / "ci.npy.parts" / "view_000.bin";
  // Up to 5 minutes for the first view (the sanitizer build under a parallel suite is slow);
  // five more views of 400 spp are still to render when the signal comes.
  appears(first, 300);
  kill(pid, SIGINT);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130);
  EXPECT_FALSE(fs::exists(dir / "ci.npy"));
  ASSERT_TRUE(fs::exists(first));
  r = run("--btf " + spec + " --spp 400 -o " + (dir / "ci.npy").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output.find(", 0 resumed"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "ci.npy.parts"));
}

TEST_F(Cli, KnityarnSamplesSetsThatGenerateAndRender) {
  Result r = run("sample --seed 5 -n 3 -o " + (dir / "sets").string(), KNITYARN_EXE);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* name : {"yarn_0000.json", "yarn_0001.json", "yarn_0002.json"}) {
    fs::path f = dir / "sets" / name;
    ASSERT_TRUE(fs::exists(f)) << name;
    Result c = run("check " + f.string(), KNITYARN_EXE);
    EXPECT_EQ(c.code, 0) << c.output;
    EXPECT_NE(c.output.find("inside Table 5.B.1"), std::string::npos) << c.output;
  }
  Result g = run("generate " + (dir / "sets" / "yarn_0001.json").string() + " --length 5 -o " + (dir / "y.bcc").string(), KNITYARN_EXE);
  ASSERT_EQ(g.code, 0) << g.output;
  knit::FiberSet f = knit::readFibersBcc(dir / "y.bcc");
  knit::YarnParams p = knit::loadYarnFile(dir / "sets" / "yarn_0001.json", nullptr);
  EXPECT_GE(f.size(), size_t(p.plyCount * p.fibersPerPly));
  // The sampled file is a yarn knitrender uses, here in the tiny knit patch.
  fs::path s = write("yarn.json", replaced("\"yarn\": { \"fibers_per_ply\": 20, \"seed\": 2 }", "\"yarn\": \"sets/yarn_0001.json\""));
  Result k = run(s.string() + " -q --spp 1 -o " + (dir / "t.exr").string());
  EXPECT_EQ(k.code, 0) << k.output;
}

TEST_F(Cli, KnityarnRejectsImpossibleValuesAndWarnsOnOddOnes) {
  fs::path bad = write("bad.json", "{\"fibers_per_ply\": 0}");
  Result r = run("generate " + bad.string() + " -o " + (dir / "y.bcc").string(), KNITYARN_EXE);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("bad.json: /fibers_per_ply: expected an integer in [1, 5000], got 0"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "y.bcc"));
  fs::path odd = write("odd.json", "{\"ply_count\": 8, \"fibers_per_ply\": 10}");
  Result c = run("check " + odd.string(), KNITYARN_EXE);
  EXPECT_EQ(c.code, 0);
  EXPECT_NE(c.output.find("/ply_count: 8 is outside the interval [2, 6] of Table 5.B.1"), std::string::npos) << c.output;
}

TEST_F(Cli, SavedGridsOpenInOpenVdbsOwnTools) {
  fs::path s = write("tiny.json", tiny());
  Result r = run(s.string() + " -q --spp 1 -o " + (dir / "t.exr").string() + " --save-vdb " + (dir / "t.vdb").string());
  ASSERT_EQ(r.code, 0) << r.output;
  Result p = run("-l " + (dir / "t.vdb").string(), VDB_PRINT_EXE);
  ASSERT_EQ(p.code, 0) << p.output;
  EXPECT_NE(p.output.find("Name: density"), std::string::npos) << p.output;
  EXPECT_NE(p.output.find("Name: orientation"), std::string::npos) << p.output;
  EXPECT_NE(p.output.find("class: fog volume"), std::string::npos) << p.output;
  EXPECT_NE(p.output.find("voxel_size_mm: 0.25"), std::string::npos) << p.output;
}

TEST_F(Cli, RendersTheCurveReferenceAndRefusesGridsForIt) {
  fs::path s = write("tiny.json", tiny());
  Result r = run(s.string() + " --spp 1 -o " + (dir / "c.exr").string() + " --curves");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("curve segments"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(dir / "c.exr"));
  Result bad = run(s.string() + " -q --spp 1 -o " + (dir / "d.exr").string() + " --curves --save-vdb " + (dir / "d.vdb").string());
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("--curves"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(dir / "d.exr"));
}

TEST_F(Cli, EveryExampleSceneIsValid) {
  // Each scene in scenes/ and each BTF capture spec (*.btf.json, scenes/btf) parses and
  // validates (rendering them is the README's job).
  int n = 0, specs = 0;
  for (const auto& e : fs::recursive_directory_iterator(SCENES_DIR)) {
    if (e.path().extension() != ".json") continue;
    const bool spec = e.path().stem().extension() == ".btf";
    try {
      const knit::Scene sc = spec ? knit::loadBtfSpec(e.path()).scene : knit::loadScene(e.path());
      EXPECT_TRUE(sc.warnings.empty()) << e.path() << ": " << sc.warnings.front();
    } catch (const std::exception& ex) {
      ADD_FAILURE() << ex.what();
    }
    ++n;
    specs += spec;
  }
  EXPECT_GE(n, 6);
  EXPECT_GE(specs, 4);
}

TEST_F(Cli, KnitpatternConvertsBetweenForms) {
  Result r = run("named rib2x2 --size 10 4 -o " + (dir / "rib.instructions.txt").string(), KNITPATTERN_EXE);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* out : {"rib.json", "rib.txt", "rib.svg", "rib.k"}) {
    Result c = run("convert " + (dir / "rib.instructions.txt").string() + " " + (dir / out).string(), KNITPATTERN_EXE);
    EXPECT_EQ(c.code, 0) << c.output;
    EXPECT_TRUE(fs::exists(dir / out)) << out;
  }
  knit::Pattern p = knit::loadPattern(dir / "rib.json");
  EXPECT_EQ(p.chartRows(), knit::namedPattern("rib2x2").tiled(4, 10).chartRows());
  EXPECT_EQ(p.repeatWidth(), 4);
  // The converted chart renders as a knit patch's pattern.
  fs::path s = write("tiny.json", replaced("\"pattern\": \"stockinette\"", "\"pattern\": \"rib.txt\""));
  Result k = run(s.string() + " -q --spp 1 -o " + (dir / "t.exr").string());
  EXPECT_EQ(k.code, 0) << k.output;
  Result bad = run("convert " + (dir / "none.txt").string() + " " + (dir / "x.json").string(), KNITPATTERN_EXE);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.output.find("none.txt: the pattern file does not exist"), std::string::npos) << bad.output;
}

TEST_F(Cli, KnitscanRecoversTheChartAndWritesEveryForm) {
  const std::string photo = std::string(TEST_DATA_DIR) + "/knitscan/photo.png";
  const fs::path out = dir / "scan";
  Result r = run(photo + " --templates knit:240,225,40,32 purl:120,225,40,32 -q -o " + out.string(), KNITSCAN_EXE);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"pattern.json", "chart.svg", "chart.png", "instructions.txt", "pattern.k", "grid_overlay.png",
                        "likelihood_knit.png", "likelihood_purl.png", "likelihood_max.png", "report.json"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const knit::Pattern p = knit::loadPattern(out / "pattern.json");
  EXPECT_EQ(p.repeatWidth(), 6);
  EXPECT_EQ(p.repeatHeight(), 4);
  EXPECT_EQ(knit::loadPattern(out / "instructions.txt").chartRows(), p.chartRows());
  // The recovered pattern renders as a knit patch.
  fs::copy_file(out / "pattern.json", dir / "scanned.json");
  fs::path s = write("tiny.json", replaced("\"pattern\": \"stockinette\"", "\"pattern\": \"scanned.json\""));
  Result k = run(s.string() + " -q --spp 1 -o " + (dir / "t.exr").string());
  EXPECT_EQ(k.code, 0) << k.output;
}

TEST_F(Cli, KnitscanRejectsBadInputWithOneLine) {
  const std::string photo = std::string(TEST_DATA_DIR) + "/knitscan/photo.png";
  const std::string out = " -q -o " + (dir / "scan").string();
  const fs::path corrupt = write("corrupt.png", "not a png at all");
  const fs::path tjson = write("t.json", "{\"templates\": [{\"type\": \"knit\", \"rect\": [1, 2, 3]}]}");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {(dir / "missing.png").string() + " --templates knit:1,1,40,40 purl:50,1,40,40", "missing.png: the photo does not exist"},
      {corrupt.string() + " --templates knit:1,1,40,40 purl:50,1,40,40", "corrupt.png: a PNG, JPEG, TIFF, BMP, WebP, PNM, OpenEXR or Radiance HDR photo; its first bytes are none of these"},
      {photo + " --templates knit:460,225,40,32 purl:120,225,40,32", "template knit: a rectangle x,y,w,h inside the 480x386 image"},
      {photo + " --templates knit:240,225,10,10 purl:120,225,40,32", "template knit: at least 12 px a side"},
      {photo + " --templates knit:240,225,40,32", "templates of at least two stitch types in the photo (e.g. knit and purl), got 1"},
      {photo + " --templates knit:240,225,40", "TYPE:X,Y,W,H"},
      {photo + " --templates knit:240,225,40,32 knit:120,225,40,32", "templates of at least two stitch types in the photo (e.g. knit and purl), got 1"},
      {photo + " --templates-file " + tjson.string(), "t.json: /templates/0/rect: [x, y, w, h]"},
  };
  for (const auto& [args, want] : cases) {
    Result r = run(args + out, KNITSCAN_EXE);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(want), std::string::npos) << args << "\n" << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_FALSE(fs::exists(dir / "scan")) << args;
  }
  // Small templates warn (the paper's 30 px minimum) but still scan.
  Result w = run(photo + " --templates knit:245,230,28,24 purl:125,230,28,24" + out, KNITSCAN_EXE);
  EXPECT_NE(w.output.find("warning: template knit is 28x24 px"), std::string::npos) << w.output;
}

TEST_F(Cli, KnitscanProposesTemplatesWithAutoAndRefusesWhereItCannot) {
  // On the test photo (stitches 40 x 32 px) the proposal's stitch size is printed and the scan
  // finds the grid with the 6 x 4 repeat the given templates find.
  const std::string photo = std::string(TEST_DATA_DIR) + "/knitscan/photo.png";
  const fs::path out = dir / "scan";
  Result r = run(photo + " --templates auto -o " + out.string(), KNITSCAN_EXE);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("templates proposed: knit:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("(stitch 40."), std::string::npos) << r.output;
  // 11 or 12 each way: columns and rows 1..12 of the patch show whole, and the 12th's centres
  // lie on the far border of where the templates fit (analysis_test, the known chart).
  EXPECT_TRUE(std::regex_search(r.output, std::regex("grid 1[12] x 1[12] stitches"))) << r.output;
  const knit::Pattern p = knit::loadPattern(out / "pattern.json");
  EXPECT_EQ(p.repeatWidth(), 6);
  EXPECT_EQ(p.repeatHeight(), 4);
  // A flat photo has no stitch size: exit 3 with the reason, nothing written.
  cv::imwrite((dir / "flat.png").string(), cv::Mat(200, 240, CV_8UC3, cv::Scalar(90, 120, 150)));
  Result f = run((dir / "flat.png").string() + " --templates auto -q -o " + (dir / "flat").string(), KNITSCAN_EXE);
  EXPECT_EQ(f.code, 3) << f.output;
  EXPECT_NE(f.output.find("flat.png: --templates auto: the photo is flat"), std::string::npos) << f.output;
  EXPECT_EQ(std::count(f.output.begin(), f.output.end(), '\n'), 1) << f.output;
  EXPECT_FALSE(fs::exists(dir / "flat"));
  // auto and a templates file together are refused.
  const fs::path tjson = write("t.json", "{\"templates\": [{\"type\": \"knit\", \"rect\": [1, 2, 30, 30]}]}");
  Result b = run(photo + " --templates auto --templates-file " + tjson.string() + " -q -o " + (dir / "b").string(), KNITSCAN_EXE);
  EXPECT_EQ(b.code, 2) << b.output;
  EXPECT_NE(b.output.find("either --templates auto or --templates-file"), std::string::npos) << b.output;
}

TEST_F(Cli, KnitscanWithoutAGridExitsThreeAndKeepsTheEvidenceWithDebug) {
  // The greedy baseline of Sec. 5 places more centres than the 11 x 11 grid has: no pattern.
  const std::string photo = std::string(TEST_DATA_DIR) + "/knitscan/photo.png";
  const fs::path out = dir / "scan";
  Result r = run(photo + " --templates knit:240,225,40,32 purl:120,225,40,32 --grid greedy --debug -q -o " + out.string(),
                 KNITSCAN_EXE);
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("the greedy search placed"), std::string::npos) << r.output;
  for (const char* f : {"likelihood_knit.png", "likelihood_max.png", "grid_overlay.png", "report.json"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_FALSE(fs::exists(out / "pattern.json"));
}

TEST_F(Cli, KnitscanRefusesAPhotoWithFewerThanTwoRepeats) {
  // A 280x225 crop of the test photo: 7 x 7 stitches of a 6 x 4 repeat.
  const std::string photo = std::string(TEST_DATA_DIR) + "/knitscan/one_repeat.png";
  Result r = run(photo + " --templates knit:240,64,40,32 purl:120,64,40,32 -q -o " + (dir / "scan").string(), KNITSCAN_EXE);
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("no repeat appears twice"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "scan" / "pattern.json"));
}

TEST_F(Cli, KnitbenchCiSetKeepsTheDefaultWithinItsRecordedBound) {
  // The CI-sized benchmark (docs/EVALUATION.md): three rendered photos with their truth; the
  // default method's mean e_G (a lost grid counting as 1) was 0.000 on it when recorded, and
  // the bound is the target of 0.02.
  const fs::path set = dir / "set";
  Result g = run("generate --preset ci --count 3 --seed 1 -q -o " + set.string(), KNITBENCH_EXE);
  ASSERT_EQ(g.code, 0) << g.output;
  for (const char* f : {"scene.json", "photo.png", "truth.json", "mask.png", "truth_overlay.png"})
    EXPECT_TRUE(fs::exists(set / "case_002" / f)) << f;
  // The scene of a case renders with knitrender as it stands.
  Result k = run((set / "case_000" / "scene.json").string() + " -q --spp 1 -o " + (dir / "c.exr").string());
  EXPECT_EQ(k.code, 0) << k.output;
  Result e = run("evaluate " + set.string() + " --configs bbsg,ncc --check-eg 0.02 -q", KNITBENCH_EXE);
  EXPECT_EQ(e.code, 0) << e.output;
  EXPECT_NE(e.output.find("| bbsg |"), std::string::npos) << e.output;
  std::ifstream csv(set / "results.csv");
  const std::string text((std::istreambuf_iterator<char>(csv)), std::istreambuf_iterator<char>());
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1 + 3 * 2) << text;
  for (const char* f : {"summary.md", "speed_accuracy.csv", "speed_accuracy.png"}) EXPECT_TRUE(fs::exists(set / f)) << f;

  // Another renderer's image of a case (here knitrender's own at 1 spp, as a linear.exr) is
  // made into the case's photo by the same command, and the truth names its renderer.
  const cv::Mat before = cv::imread((set / "case_000" / "photo.png").string());
  fs::copy_file(dir / "c.exr", set / "case_000" / "linear.exr");
  Result x = run("generate --preset ci --count 3 --seed 1 -q -o " + set.string(), KNITBENCH_EXE);
  ASSERT_EQ(x.code, 0) << x.output;
  const cv::Mat after = cv::imread((set / "case_000" / "photo.png").string());
  ASSERT_EQ(after.size(), before.size());
  EXPECT_GT(cv::norm(after, before, cv::NORM_L1), 0);  // 1 spp, not the preset's samples
  std::ifstream tin(set / "case_000" / "truth.json");
  const std::string truth((std::istreambuf_iterator<char>(tin)), std::istreambuf_iterator<char>());
  EXPECT_NE(truth.find("\"renderer\": \"external (linear.exr)\""), std::string::npos);
  // One of another size is refused with the file named, and kept.
  knit::Film small;
  small.width = 4, small.height = 3;
  small.pixels.assign(12, knit::Rgb(0.2f, 0.2f, 0.2f));
  knit::writeExr(set / "case_001" / "linear.exr", small, {});
  Result bad = run("generate --preset ci --count 3 --seed 1 -q -o " + set.string(), KNITBENCH_EXE);
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("case_001/linear.exr: a linear render of the case's camera"), std::string::npos) << bad.output;
  EXPECT_EQ(std::count(bad.output.begin(), bad.output.end(), '\n'), 1) << bad.output;
  EXPECT_TRUE(fs::exists(set / "case_001" / "linear.exr"));
  EXPECT_FALSE(fs::exists(set / "case_001" / "truth.json"));
}

TEST_F(Cli, KnitbenchRejectsBadInputWithOneLine) {
  fs::create_directories(dir / "empty");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"evaluate " + (dir / "empty").string(), "a directory of cases written by knitbench generate"},
      {"generate --preset huge -o " + (dir / "g").string(), "--preset: huge: full, eval or ci"},
      {"evaluate " + (dir / "empty").string() + " --configs bbsg,xyz", "--configs: xyz: one of bbsg"},
  };
  for (const auto& [args, want] : cases) {
    Result r = run(args + " -q", KNITBENCH_EXE);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(want), std::string::npos) << args << "\n" << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  }
  EXPECT_FALSE(fs::exists(dir / "g" / "case_000"));
}

TEST_F(Cli, KnitbenchSweepWritesItsTableChartAndPhotos) {
  // One base photo, one perturbation, one method: a row per level, a chart, the breakdown.
  const fs::path out = dir / "sweep";
  Result r = run("sweep --bases 1 --perturbations underexposure --methods ncc -q -o " + out.string(), KNITBENCH_EXE);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("| underexposure (exposure (EV)) |"), std::string::npos) << r.output;
  std::ifstream csv(out / "sweep.csv");
  const std::string text((std::istreambuf_iterator<char>(csv)), std::istreambuf_iterator<char>());
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1 + 5) << text;  // levels 0, -1, -2, -3, -4
  for (const char* f : {"sweep_underexposure.png", "breakdown.md", "underexposure_0.png", "underexposure_-4.png"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  // The charts are redrawn from the CSV alone.
  fs::remove(out / "sweep_underexposure.png");
  Result c = run("chart -q " + out.string(), KNITBENCH_EXE);
  EXPECT_EQ(c.code, 0) << c.output;
  EXPECT_TRUE(fs::exists(out / "sweep_underexposure.png"));
}

namespace {
std::string slurp(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
/// The names in `d`, sorted: what a refused command must leave exactly as it was.
std::vector<std::string> listing(const fs::path& d) {
  std::vector<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(d)) names.push_back(fs::relative(e.path(), d).string());
  std::sort(names.begin(), names.end());
  return names;
}
}  // namespace

TEST_F(Cli, OutputsNeverOverwriteInputsOrClashWithEachOtherOrTheirKind) {
  // Each refusal: exit 2, one line naming the option, the input byte for byte as it was and
  // no file (or temporary) added to the directory.
  const fs::path s = write("scene.json", tiny());
  const std::string scene = slurp(s);
  const std::vector<std::string> before = listing(dir);
  auto refused = [&](const std::string& args, const std::string& want) {
    Result r = run(args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(want), std::string::npos) << args << "\n" << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_EQ(slurp(s), scene) << args;
    EXPECT_EQ(listing(dir), before) << args;
  };
  const std::string q = s.string() + " -q --spp 1";
  const std::string exr = (dir / "t.exr").string();
  refused(q + " -o " + exr + " --png " + s.string(), s.string() + ": --png: is the input scene; refusing to overwrite an input");
  refused(q + " -o " + exr + " --variance " + s.string(), "--variance: is the input scene");
  refused(q + " -o " + exr + " --png " + (dir / "other.exr").string(), "other.exr: --png: expected a path ending in .png");
  refused(q + " -o " + exr + " --save-vdb " + (dir / "grids.exr").string(), "grids.exr: --save-vdb: expected a path ending in .vdb");
  refused(q + " -o " + exr + " --variance " + (dir / "v.png").string(), "v.png: --variance: expected a path ending in .exr");
  refused(q + " -o " + exr + " --png " + exr, "t.exr: --png: is also the -o output");
  refused(q + " -o " + exr + " --variance " + exr, "t.exr: --variance: is also the -o output");
  // The same file by another spelling of its path, and an input inside --export-mitsuba's DIR.
  refused(q + " -o " + exr + " --png " + (dir / "." / "scene.json").string(), "--png: is the input scene");
  refused(q + " -o " + exr + " --export-mitsuba " + dir.string(), "scene.json: --export-mitsuba: is the input scene");
  // A pattern file the scene reads is an input too: here one that --export-mitsuba would
  // overwrite with its scene.json.
  fs::create_directories(dir / "m");
  knit::savePattern(dir / "m" / "scene.json", knit::namedPattern("rib2x2"));
  const fs::path rs = write("rib.json", replaced("\"pattern\": \"stockinette\"", "\"pattern\": \"m/scene.json\""));
  const std::string rib = slurp(dir / "m" / "scene.json");
  const std::vector<std::string> withRib = listing(dir);
  Result r = run(rs.string() + " -q --spp 1 -o " + exr + " --export-mitsuba " + (dir / "m").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("scene.json: --export-mitsuba: is a file the scene reads; refusing to overwrite an input"),
            std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_EQ(slurp(dir / "m" / "scene.json"), rib);
  EXPECT_EQ(listing(dir), withRib);
}

TEST_F(Cli, KnitpatternAndKnityarnRefuseToOverwriteTheirInput) {
  const fs::path p = write("rib.txt", "KKPP\nKKPP\n");
  const std::string text = slurp(p);
  Result r = run("convert " + p.string() + " " + p.string(), KNITPATTERN_EXE);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("rib.txt: output: is the input pattern; refusing to overwrite an input"), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_EQ(slurp(p), text);
  EXPECT_EQ(listing(dir), std::vector<std::string>{"rib.txt"});

  // A yarn file named like a fiber file, generated onto itself.
  const fs::path y = write("yarn.obj", "{\"fibers_per_ply\": 4, \"seed\": 3}");
  const std::string yarn = slurp(y);
  Result g = run("generate " + y.string() + " --length 2 -o " + y.string(), KNITYARN_EXE);
  EXPECT_EQ(g.code, 2) << g.output;
  EXPECT_NE(g.output.find("yarn.obj: -o: is the yarn parameter file; refusing to overwrite an input"), std::string::npos) << g.output;
  EXPECT_EQ(std::count(g.output.begin(), g.output.end(), '\n'), 1) << g.output;
  EXPECT_EQ(slurp(y), yarn);
  EXPECT_EQ((listing(dir)), (std::vector<std::string>{"rib.txt", "yarn.obj"}));
}

TEST_F(Cli, KnitscanRefusesAnOutputDirectoryHoldingItsPhoto) {
  // knitscan writes fixed names (chart.png, ...) into DIR; a photo of that name there is kept.
  fs::create_directories(dir / "scan");
  fs::copy_file(std::string(TEST_DATA_DIR) + "/knitscan/photo.png", dir / "scan" / "chart.png");
  const std::string photo = slurp(dir / "scan" / "chart.png");
  Result r = run((dir / "scan" / "chart.png").string() + " --templates knit:240,225,40,32 purl:120,225,40,32 -q -o " +
                     (dir / "scan").string(), KNITSCAN_EXE);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("chart.png: -o: is the photo; refusing to overwrite an input"), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_EQ(slurp(dir / "scan" / "chart.png"), photo);
  EXPECT_EQ((listing(dir)), (std::vector<std::string>{"scan", "scan/chart.png"}));
}

// Hostile inputs to the input-reading layer: each refused with exit 2 and one line naming the
// file, never a crash, a hang or a raw library message.
namespace {
/// Runs a tool under `timeout`, so that a hang fails the test (exit 124) instead of stalling it.
Result runBounded(const std::string& args, const char* exe) { return run(args, (std::string("timeout 60 ") + exe).c_str()); }

void expectOneLineRefusal(const Result& r, const std::string& what, const std::string& file, const std::string& fragment) {
  EXPECT_EQ(r.code, 2) << what << "\n" << r.output;
  EXPECT_NE(r.output.find(file), std::string::npos) << what << "\n" << r.output;
  EXPECT_NE(r.output.find(fragment), std::string::npos) << what << "\n" << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << what << "\n" << r.output;
}
}  // namespace

TEST_F(Cli, EveryToolRefusesJsonNestedTooDeep) {
  // 100000 nested arrays crashed the scene reader (the parser recursed); 257 is one too many.
  const std::string deep(100000, '[');
  const fs::path scene = write("deep.json", deep);
  expectOneLineRefusal(runBounded(scene.string() + " -q -o " + (dir / "out.exr").string(), KNITRENDER_EXE), "scene", scene.string(),
                       "line 1, column 257: nesting deeper than 256");
  std::string nestedObjects;
  for (int i = 0; i < 300; ++i) nestedObjects += "{\"a\": ";
  const fs::path objects = write("objects.json", nestedObjects);
  expectOneLineRefusal(runBounded(objects.string() + " -q -o " + (dir / "out.exr").string(), KNITRENDER_EXE), "objects", objects.string(),
                       "nesting deeper than 256");
  const fs::path yarn = write("yarn.json", "{\"seed\": " + deep);
  expectOneLineRefusal(runBounded("check " + yarn.string(), KNITYARN_EXE), "yarn", yarn.string(), "nesting deeper than 256");
  const fs::path pattern = write("pattern.json", "{\"chart\": " + deep);
  expectOneLineRefusal(runBounded("convert " + pattern.string() + " " + (dir / "p.txt").string(), KNITPATTERN_EXE), "pattern",
                       pattern.string(), "nesting deeper than 256");
  const fs::path templates = write("templates.json", "{\"templates\": " + deep);
  expectOneLineRefusal(runBounded(std::string(TEST_DATA_DIR) + "/knitscan/photo.png --templates-file " + templates.string() + " -q -o " +
                                      (dir / "scan").string(), KNITSCAN_EXE),
                       "templates", templates.string(), "nesting deeper than 256");
  // Nesting to the limit (the scene, the camera, the position and 253 more) is read as JSON;
  // brackets inside strings do not count.
  auto position = [](int depth) {
    return "\"position\": [\"[[[[{{{{\", " + std::string(size_t(depth), '[') + std::string(size_t(depth), ']') + "]";
  };
  const fs::path fine = write("fine.json", replaced("\"position\": [10.8, 5.8, 60.0]", position(253)));
  Result r = runBounded(fine.string() + " -q -o " + (dir / "out.exr").string(), KNITRENDER_EXE);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("/camera/position: expected an array of 3 numbers"), std::string::npos) << r.output;
  const fs::path over = write("over.json", replaced("\"position\": [10.8, 5.8, 60.0]", position(254)));
  expectOneLineRefusal(runBounded(over.string() + " -q -o " + (dir / "out.exr").string(), KNITRENDER_EXE), "over", over.string(),
                       "nesting deeper than 256");
  EXPECT_FALSE(fs::exists(dir / "out.exr"));
  EXPECT_FALSE(fs::exists(dir / "scan"));
  EXPECT_FALSE(fs::exists(dir / "p.txt"));
}

TEST_F(Cli, EveryToolReadsOnlyRegularFilesOfBoundedSize) {
  const fs::path fifo = dir / "fifo.json";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  fs::create_directories(dir / "folder.json");
  const fs::path big = dir / "big.json";
  std::ofstream(big) << "{";
  fs::resize_file(big, (uint64_t(64) << 20) + 1);  // sparse: one byte over the limit
  const std::vector<std::tuple<std::string, std::string, std::string>> inputs = {
      {"/dev/zero", "/dev/zero", "a character device"},
      {fifo.string(), fifo.string(), "a FIFO"},
      {(dir / "folder.json").string(), "folder.json", "a directory"},
      {big.string(), big.string(), "of at most 64 MiB (the limit of text inputs, checked before reading), got 67108865 bytes"},
  };
  for (const auto& [path, file, why] : inputs) {
    expectOneLineRefusal(runBounded(path + " -q -o " + (dir / "out.exr").string(), KNITRENDER_EXE), "scene " + path, file,
                         "scene file");
    expectOneLineRefusal(runBounded(path + " -q -o " + (dir / "out.exr").string(), KNITRENDER_EXE), "scene " + path, file, why);
    expectOneLineRefusal(runBounded("check " + path, KNITYARN_EXE), "yarn " + path, file, why);
    expectOneLineRefusal(runBounded("generate " + path + " -o " + (dir / "y.bcc").string(), KNITYARN_EXE), "yarn " + path, file, why);
    expectOneLineRefusal(runBounded("convert " + path + " " + (dir / "p.txt").string(), KNITPATTERN_EXE), "pattern " + path, file, why);
    expectOneLineRefusal(runBounded(std::string(TEST_DATA_DIR) + "/knitscan/photo.png --templates-file " + path + " -q -o " +
                                        (dir / "scan").string(), KNITSCAN_EXE),
                         "templates " + path, file, why);
  }
  // A scene naming a FIFO as its yarn file or its pattern.
  expectOneLineRefusal(runBounded(write("y.json", replaced("{ \"fibers_per_ply\": 20, \"seed\": 2 }", "\"fifo.json\"")).string() +
                                      " -q -o " + (dir / "out.exr").string(), KNITRENDER_EXE),
                       "yarn fifo", fifo.string(), "expected the yarn file to be a regular file, got a FIFO");
  expectOneLineRefusal(runBounded(write("p.json", replaced("\"stockinette\"", "\"fifo.json\"")).string() + " -q -o " +
                                      (dir / "out.exr").string(), KNITRENDER_EXE),
                       "pattern fifo", fifo.string(), "expected the pattern file to be a regular file, got a FIFO");
  EXPECT_FALSE(fs::exists(dir / "out.exr"));
  EXPECT_FALSE(fs::exists(dir / "y.bcc"));
  EXPECT_FALSE(fs::exists(dir / "p.txt"));
  EXPECT_FALSE(fs::exists(dir / "scan"));
}

TEST_F(Cli, RejectsDuplicateKeysWithTheirPointer) {
  // The first, invalid value was never reported: the parser kept the last.
  expectRejected(replaced("\"spp\": 4", "\"spp\": \"x\", \"spp\": 4"), "/integrator/spp: duplicate key, expected each key once per object");
  expectRejected(replaced("\"seed\": 2", "\"seed\": 2, \"seed\": 3"), "/objects/0/yarn/seed: duplicate key");
  const fs::path yarn = write("yarn.json", "{\"ply_count\": 2,\n \"ply_count\": 3}");
  expectOneLineRefusal(run("check " + yarn.string(), KNITYARN_EXE), "yarn", yarn.string(), "/ply_count: duplicate key");
  const fs::path pattern = write("pattern.json", "{\"chart\": [\"KP\"], \"construction\": \"flat\", \"construction\": \"round\"}");
  expectOneLineRefusal(run("convert " + pattern.string() + " " + (dir / "p.txt").string(), KNITPATTERN_EXE), "pattern",
                       pattern.string(), "/construction: duplicate key");
  EXPECT_FALSE(fs::exists(dir / "p.txt"));
}

TEST_F(Cli, RejectsNumbersBeyondADoubleWithLineAndColumn) {
  // Was a raw "[json.exception.out_of_range.406]" with exit code 1.
  const std::string scene = replaced("\"fov_deg\": 22.0", "\"fov_deg\": 1e400");
  const size_t at = scene.find("1e400");
  const size_t line = 1 + std::count(scene.begin(), scene.begin() + at, '\n');
  const size_t column = at - scene.rfind('\n', at);
  expectRejected(scene, "line " + std::to_string(line) + ", column " + std::to_string(column) +
                            ": expected a number within the range of a double (about 1.8e308), got 1e400");
  expectRejected("{\n  \"camera\": }", "line 2, column 13: not valid JSON: syntax error while parsing value");
}

TEST_F(Cli, KnitscanRejectsTemplateNumbersOutOfRange) {
  // Was "error: stoi" with exit code 1; values that fit an int but not a photo are refused too.
  const std::string photo = std::string(TEST_DATA_DIR) + "/knitscan/photo.png";
  const std::string out = " -q -o " + (dir / "scan").string();
  const fs::path big = write("big.json", "{\"templates\": [{\"type\": \"knit\", \"rect\": [1, 2, 3, 99999999999]}]}");
  const fs::path huge = write("huge.json", "{\"templates\": [{\"type\": \"knit\", \"rect\": [18446744073709551615, 2, 3, 4]}]}");
  const fs::path neg = write("neg.json", "{\"templates\": [{\"type\": \"knit\", \"rect\": [1, 2, -3, 4]}]}");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--templates knit:99999999999,225,40,32 purl:120,225,40,32",
       "--templates: knit:99999999999,225,40,32: expected x in [-1000000000, 1000000000] photo pixels, got 99999999999"},
      {"--templates knit:240,-99999999999999999999999,40,32 purl:120,225,40,32", "expected y in [-1000000000, 1000000000] photo pixels"},
      {"--templates knit:240,225,40,32 purl:120,225,2147483648,32", "expected w in [0, 1000000000] photo pixels, got 2147483648"},
      {"--templates-file " + big.string(), "big.json: /templates/0/rect/3: expected h in [0, 1000000000] photo pixels, got 99999999999"},
      {"--templates-file " + huge.string(), "huge.json: /templates/0/rect/0: expected x in [-1000000000, 1000000000] photo pixels"},
      {"--templates-file " + neg.string(), "neg.json: /templates/0/rect/2: expected w in [0, 1000000000] photo pixels, got -3"},
  };
  for (const auto& [args, want] : cases) {
    Result r = run(photo + " " + args + out, KNITSCAN_EXE);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(want), std::string::npos) << args << "\n" << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  }
  EXPECT_FALSE(fs::exists(dir / "scan"));
}

// Exact numbers: every integer in its own type with a range, every float finite and in range;
// a refusal names the key or option and the range, on one line, with exit 2.
TEST_F(Cli, NumbersAreReadExactlyOrRefusedWithTheKeyAndTheRange) {
  const std::string out = " -q -o " + (dir / "out.exr").string();
  // 4294967360 = 2^32 + 64 rendered a 64 x 64 image.
  expectRejected(replaced("\"resolution\": [64, 64]", "\"resolution\": [4294967360, 64]"),
                 "/camera/resolution/0: expected a width in [1, 16384], got 4294967360");
  expectRejected(replaced("\"stitches\": [6, 4]", "\"stitches\": [6, 18446744073709551615]"),
                 "/objects/0/stitches/1: expected rows in [1, 400], got 18446744073709551615");
  expectRejected(replaced("\"seed\": 5", "\"seed\": -1"), "/integrator/seed: expected an integer in [0, 18446744073709551615], got -1");
  const fs::path s = write("tiny.json", tiny());
  // Command-line integers: CLI11 clamped 64-bit values, read "010" as octal and "0x10" as hex,
  // and wrapped -1 into an unsigned seed.
  const std::vector<std::tuple<std::string, const char*, std::string>> cases = {
      {s.string() + " --seed 99999999999999999999" + out, KNITRENDER_EXE,
       "knitrender: --seed: expected an integer in [0, 18446744073709551615], got 99999999999999999999"},
      {s.string() + " --seed -1" + out, KNITRENDER_EXE, "knitrender: --seed: expected an integer in [0, 18446744073709551615], got -1"},
      {s.string() + " --spp 0x10" + out, KNITRENDER_EXE, "knitrender: --spp: expected an integer in [1, 1048576], got '0x10'"},
      {s.string() + " --threads 4294967297" + out, KNITRENDER_EXE, "knitrender: --threads: expected an integer in [1, 1024], got 4294967297"},
      {"sample --seed -1 -n 1 -o " + (dir / "sets").string(), KNITYARN_EXE,
       "knityarn: --seed: expected an integer in [0, 18446744073709551615], got -1"},
      {"sample --seed 18446744073709551616 -n 1 -o " + (dir / "sets").string(), KNITYARN_EXE,
       "knityarn: --seed: expected an integer in [0, 18446744073709551615], got 18446744073709551616"},
      {"sample -n 0x10 -o " + (dir / "sets").string(), KNITYARN_EXE, "knityarn: -n: expected an integer in [1, 1000000], got '0x10'"},
      {"named seed --size 99999999999 4 -o " + (dir / "p.txt").string(), KNITPATTERN_EXE,
       "knitpattern: --size: expected an integer in [1, 10000], got 99999999999"},
      {"named seed --size 10000 10000 -o " + (dir / "p.txt").string(), KNITPATTERN_EXE,
       "p.txt: --size: expected at most 16777216 stitches in all, got 10000 x 10000"},
      {std::string(TEST_DATA_DIR) + "/knitscan/photo.png --templates knit:240,225,40,32 purl:120,225,40,32 --scale nan -o " +
           (dir / "scan").string(), KNITSCAN_EXE, "knitscan: --scale: expected a finite number in [0.05, 4], got 'nan'"},
      {std::string(TEST_DATA_DIR) + "/knitscan/photo.png --templates knit:240,225,40,32 purl:120,225,40,32 --ilp-time-limit inf -o " +
           (dir / "scan").string(), KNITSCAN_EXE, "knitscan: --ilp-time-limit: expected a finite number in [0.1, 3600], got 'inf'"},
      {"generate -o " + (dir / "bench").string() + " --seed -1", KNITBENCH_EXE,
       "knitbench: --seed: expected an integer in [0, 18446744073709551615], got -1"},
  };
  for (const auto& [args, exe, want] : cases) {
    Result r = run(args, exe);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(want), std::string::npos) << args << "\n" << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << args << "\n" << r.output;
  }
  // --length nan gave a two-vertex yarn; inf and values past the scene's 10 m are refused too.
  const fs::path yarn = write("yarn.json", "{\"fibers_per_ply\": 4, \"seed\": 3}");
  for (const char* length : {"nan", "inf", "-inf", "1e6", "0"}) {
    Result r = run("generate " + yarn.string() + " --length " + length + " -o " + (dir / "y.bcc").string(), KNITYARN_EXE);
    EXPECT_EQ(r.code, 2) << length << "\n" << r.output;
    EXPECT_NE(r.output.find("knityarn: --length: expected a finite number in (0, 10000], got '" + std::string(length) + "'"),
              std::string::npos) << r.output;
  }
  // A pattern casting on a billion stitches was accepted.
  const fs::path pattern = write("p.instructions.txt", "Cast on 1000000000 sts.\nRow 1 (RS): k to end.\n");
  expectOneLineRefusal(run("convert " + pattern.string() + " " + (dir / "p.txt").string(), KNITPATTERN_EXE), "cast on",
                       pattern.string() + ": line 1, column 9", "expected a number of stitches to cast on in [1, 10000], got 1000000000");
  EXPECT_FALSE(fs::exists(dir / "out.exr"));
  EXPECT_FALSE(fs::exists(dir / "sets"));
  EXPECT_FALSE(fs::exists(dir / "p.txt"));
  EXPECT_FALSE(fs::exists(dir / "y.bcc"));
  EXPECT_FALSE(fs::exists(dir / "scan"));
  EXPECT_FALSE(fs::exists(dir / "bench"));
  // Values at the ends of their ranges are taken as written: the full 64-bit seed (clamped to
  // 2^63 - 1 before) and a decimal 010 (octal 8 before).
  Result ok = run(s.string() + " -q --spp 010 --seed 18446744073709551615 -o " + (dir / "t.exr").string());
  ASSERT_EQ(ok.code, 0) << ok.output;
  EXPECT_EQ(knit::readImageAttribute(dir / "t.exr", "knit:seed"), "18446744073709551615");
  EXPECT_EQ(knit::readImageAttribute(dir / "t.exr", "knit:spp"), "10");
}

namespace {
/// A pid that is no process now: a child that has exited and been reaped.
pid_t deadPid() {
  pid_t pid = fork();
  if (pid == 0) _exit(0);
  waitpid(pid, nullptr, 0);
  return pid;
}
void makeOld(const fs::path& f) { fs::last_write_time(f, fs::file_time_type::clock::now() - std::chrono::minutes(5)); }
}  // namespace

TEST_F(Cli, StaleTemporariesOfDeadProcessesAreRemovedByTheNextRun) {
  // A SIGKILL-ed render leaves its temporaries; the next render of the same outputs removes
  // those of processes that are gone (and older than a minute), and only those.
  const fs::path s = write("tiny.json", tiny());
  const std::string dead = std::to_string(deadPid());
  const std::string live = std::to_string(::getpid());
  const std::vector<std::string> stale = {".t.tmp" + dead + ".exr", ".t.tmp" + dead + ".png"};
  const std::vector<std::string> kept = {
      ".t.tmp" + live + ".exr",     // a live process's
      ".t.tmp" + dead + ".vdb",     // of an output this run does not write
      ".u.tmp" + dead + ".exr",     // of another target
      ".t.tmpx" + dead + ".exr",    // not a PID
      ".t.tmp" + dead + "9.exr.bak" // not the pattern
  };
  for (const auto& n : stale) makeOld(write(n, "partial"));
  for (const auto& n : kept) makeOld(write(n, "partial"));
  const fs::path recent = write(".t.tmp" + std::to_string(deadPid()) + ".exr", "written a moment ago");  // dead, but not a minute old
  Result r = run(s.string() + " -q --spp 1 -o " + (dir / "t.exr").string());
  ASSERT_EQ(r.code, 0) << r.output;
  for (const auto& n : stale) EXPECT_FALSE(fs::exists(dir / n)) << n;
  for (const auto& n : kept) EXPECT_TRUE(fs::exists(dir / n)) << n;
  EXPECT_TRUE(fs::exists(recent));
  EXPECT_TRUE(fs::exists(dir / "t.exr"));

  // A killed export's temporary folder goes the same way.
  fs::create_directories(dir / (".m.tmp" + dead) / "inner");
  write(".m.tmp" + dead + "/S.vol", "partial");
  makeOld(dir / (".m.tmp" + dead));
  const fs::path sggx = write("sggx.json", replaced("\"voxel_size_mm\": 0.25", "\"voxel_size_mm\": 0.25, \"phase_function\": \"sggx\""));
  Result m = run(sggx.string() + " -q --spp 1 -o " + (dir / "t.exr").string() + " --export-mitsuba " + (dir / "m").string());
  ASSERT_EQ(m.code, 0) << m.output;
  EXPECT_FALSE(fs::exists(dir / (".m.tmp" + dead)));
  for (const char* f : {"sigma_t.vol", "S.vol", "scene.json"}) EXPECT_TRUE(fs::exists(dir / "m" / f)) << f;
}

TEST_F(Cli, AnInterruptedOrRefusedMitsubaExportLeavesNothing) {
  // Refused up front (no fiber microflake in Mitsuba 3): it left an empty folder.
  const fs::path s = write("tiny.json", tiny());
  Result r = run(s.string() + " -q --spp 1 -o " + (dir / "t.exr").string() + " --export-mitsuba " + (dir / "m").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--export-mitsuba: Mitsuba 3 has no fiber microflake phase function"), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_EQ(listing(dir), std::vector<std::string>{"tiny.json"});
  // SIGINT during the render, after the export: its volumes were left in DIR.
  const fs::path sggx = write("sggx.json", replaced("\"voxel_size_mm\": 0.25", "\"voxel_size_mm\": 0.25, \"phase_function\": \"sggx\""));
  const pid_t pid = spawn(std::string(KNITRENDER_EXE) + " " + sggx.string() + " -q --spp 100000 -o " + (dir / "t.exr").string() +
                          " --export-mitsuba " + (dir / "m").string());
  const fs::path staged = dir / (".m.tmp" + std::to_string(pid)) / "scene.json", direct = dir / "m" / "scene.json";
  const auto t0 = std::chrono::steady_clock::now();
  while (!fs::exists(staged) && !fs::exists(direct) && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(catches(pid, SIGINT, 60));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(pid, SIGINT);
  EXPECT_EQ(waitExit(pid, 30), 130);
  EXPECT_EQ(listing(dir), (std::vector<std::string>{"sggx.json", "tiny.json"}));
}

TEST_F(Cli, UnwritableOutputsAreRefusedUpFrontNamingTheUsersPath) {
  // They failed after the render, with exit 1, naming the temporary file.
  const fs::path s = write("tiny.json", tiny());
  const std::string q = s.string() + " -q --spp 1";
  ASSERT_EQ(::symlink("loop", (dir / "loop").c_str()), 0);             // a folder that loops
  ASSERT_EQ(::symlink("l2.exr", (dir / "l1.exr").c_str()), 0);         // an output that loops
  ASSERT_EQ(::symlink("l1.exr", (dir / "l2.exr").c_str()), 0);
  write("file", "");
  const fs::path sggx = write("sggx.json", replaced("\"voxel_size_mm\": 0.25", "\"voxel_size_mm\": 0.25, \"phase_function\": \"sggx\""));
  const std::string longName = std::string(300, 'a') + ".exr";
  const std::string photo = std::string(TEST_DATA_DIR) + "/knitscan/photo.png --templates knit:240,225,40,32 purl:120,225,40,32 -q";
  const std::vector<std::tuple<std::string, const char*, std::string>> cases = {
      {q + " -o /proc/x.exr", KNITRENDER_EXE, "/proc/x.exr: -o: expected a writable folder, cannot create a file in '/proc'"},
      {q + " -o " + (dir / "loop" / "x.exr").string(), KNITRENDER_EXE,
       (dir / "loop" / "x.exr").string() + ": -o: expected a folder to write into, cannot reach"},
      {q + " -o " + (dir / "l1.exr").string(), KNITRENDER_EXE, "l1.exr: -o: expected a file or a link to one, got a symbolic link that loops"},
      {q + " -o " + (dir / longName).string(), KNITRENDER_EXE, longName + ": -o: expected a file name of at most 255 bytes, got 304"},
      {q + " -o " + (dir / "file" / "x.exr").string(), KNITRENDER_EXE, "x.exr: -o: expected a folder to write into"},
      {sggx.string() + " -q --spp 1 -o " + (dir / "t.exr").string() + " --export-mitsuba " + (dir / "file").string(), KNITRENDER_EXE,
       "file: --export-mitsuba: expected an output folder, got a file"},
      {"generate " + s.string() + " -o " + (dir / "loop" / "y.bcc").string(), KNITYARN_EXE, "y.bcc: -o: expected a folder to write into"},
      {"named seed -o " + (dir / "loop" / "p.txt").string(), KNITPATTERN_EXE, "p.txt: output: expected a folder to write into"},
      {photo + " -o /proc/scan", KNITSCAN_EXE, "/proc/scan: -o: expected a writable folder"},
      {photo + " -o " + (dir / "file").string(), KNITSCAN_EXE, "file: -o: expected an output folder, got a file"},
  };
  for (const auto& [args, exe, want] : cases) {
    Result r = run(args, exe);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(want), std::string::npos) << args << "\n" << r.output;
    EXPECT_EQ(r.output.find(".tmp"), std::string::npos) << args << "\n" << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << args << "\n" << r.output;
  }
  // (Links that loop: the names alone, without following them.)
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"file", "l1.exr", "l2.exr", "loop", "sggx.json", "tiny.json"}));
  // A name that fits but whose temporary would not (".NAME.tmpPID.exr" is longer) is written:
  // the temporary's stem is shortened.
  const std::string fits = std::string(250, 'b') + ".exr";
  Result r = run(q + " -o " + (dir / fits).string());
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / fits));
  EXPECT_TRUE(fs::exists(dir / (std::string(250, 'b') + ".png")));
}

namespace {
/// A 160 x 160 photo made by `pixel(x, y)` (grey level), written as PNG.
template <class F>
fs::path syntheticPhoto(const fs::path& file, F pixel) {
  cv::Mat m(160, 160, CV_8UC3);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) {
      const uint8_t v = uint8_t(std::clamp(pixel(x, y), 0.0, 255.0));
      m.at<cv::Vec3b>(y, x) = cv::Vec3b(v, v, v);
    }
  cv::imwrite(file.string(), m);
  return file;
}
}  // namespace

TEST_F(Cli, KnitscanSaysNoToAPhotoWithoutStitchStructure) {
  const fs::path out = dir / "scan";
  auto scan = [&](const fs::path& photo, const std::string& templates) {
    return run(photo.string() + " --templates " + templates + " -q -o " + out.string(), KNITSCAN_EXE);
  };
  // A flat grey photo was "found" to be an 8 x 8 stockinette (exit 0).
  const fs::path flat = syntheticPhoto(dir / "flat.png", [](int, int) { return 128.0; });
  Result r = scan(flat, "knit:10,10,40,40 purl:60,10,40,40");
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("flat.png: the photo is flat (a standard deviation of 0.00 grey levels)"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "pattern.json"));
  // Identical knit and purl templates gave an all-K chart: the same rectangle, and two
  // rectangles a period apart on a periodic texture.
  r = run(std::string(TEST_DATA_DIR) + "/knitscan/photo.png --templates knit:240,225,40,32 purl:240,225,40,32 -q -o " + out.string(),
          KNITSCAN_EXE);
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("the templates of knit and purl show the same pixels (240,225,40,32 and 240,225,40,32)"), std::string::npos)
      << r.output;
  const fs::path periodic = syntheticPhoto(dir / "periodic.png", [](int x, int y) {
    return 128 + 100 * std::sin(2 * M_PI * (x % 40) / 40) * std::cos(2 * M_PI * (y % 40) / 40);
  });
  r = run(periodic.string() + " --templates knit:20,20,40,40 purl:60,20,40,40 --no-align -q -o " + out.string(), KNITSCAN_EXE);
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("show the same pixels"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "pattern.json"));
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  // Noise was "found" to be a grid (exit 0): white and grey noise, coloured or not.
  std::mt19937 gen(3);
  std::uniform_real_distribution<double> uniform(0, 255);
  std::normal_distribution<double> normal(128, 30);
  for (const char* kind : {"uniform", "normal"}) {
    const fs::path noise = syntheticPhoto(dir / (std::string(kind) + ".png"), [&](int, int) {
      return std::string(kind) == "uniform" ? uniform(gen) : normal(gen);
    });
    r = scan(noise, "knit:10,10,40,32 purl:70,10,40,32");
    EXPECT_EQ(r.code, 3) << kind << ": " << r.output;
    EXPECT_NE(r.output.find("the photo shows no stitch structure: nothing in it repeats at about the templates' size"),
              std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(out / "pattern.json"));
  }
}

TEST_F(Cli, KnitscanStopsWithinASecondOnSigintOrSigtermAndLeavesNothing) {
  // At --scale 2 the matching alone takes tens of seconds; knitscan ignored both signals.
  for (int sig : {SIGINT, SIGTERM}) {
    const fs::path out = dir / "scan";
    const pid_t pid = spawn(std::string(KNITSCAN_EXE) + " " + TEST_DATA_DIR + "/knitscan/photo.png --templates knit:240,225,40,32 " +
                            "purl:120,225,40,32 --scale 2 -q -o " + out.string());
    ASSERT_TRUE(catches(pid, sig, 30)) << strsignal(sig);
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // into the matching
    kill(pid, sig);
    double took = 0;
    EXPECT_EQ(waitExit(pid, 10, &took), 130) << strsignal(sig);
    EXPECT_LT(took, 1.5) << strsignal(sig);
    EXPECT_FALSE(fs::exists(out)) << strsignal(sig);
    EXPECT_EQ(listing(dir), std::vector<std::string>{}) << strsignal(sig);
  }
}

namespace {
/// A PNG of `w` x `h` pixels whose header is all there is (no pixel data): what a budget must
/// refuse before decoding anything.
void writePngHeaderOnly(const fs::path& file, uint32_t w, uint32_t h) {
  auto crc = [](const std::string& bytes) {
    uint32_t c = 0xFFFFFFFFu;
    for (unsigned char b : bytes) {
      c ^= b;
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return c ^ 0xFFFFFFFFu;
  };
  auto be = [](uint32_t v) { return std::string{char(v >> 24), char(v >> 16), char(v >> 8), char(v)}; };
  auto chunk = [&](const std::string& type, const std::string& data) { return be(uint32_t(data.size())) + type + data + be(crc(type + data)); };
  const std::string ihdr = be(w) + be(h) + std::string{8, 2, 0, 0, 0};
  std::ofstream(file, std::ios::binary) << std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) + chunk("IDAT", std::string("\x78\x9c", 2)) +
                                                      chunk("IEND", "");
}
}  // namespace

TEST_F(Cli, EveryToolRefusesWorkOverTheMemoryBudgetBeforeStartingIt) {
  auto oneLine = [](const Result& r) { return std::count(r.output.begin(), r.output.end(), '\n') == 1; };
  const std::string out = (dir / "out.exr").string();
  // voxel_size_mm at its documented minimum: about 18 GiB of medium for a 6 x 4 patch; it
  // ran for minutes into std::bad_alloc.
  fs::path s = write("fine.json", replaced("\"voxel_size_mm\": 0.25", "\"voxel_size_mm\": 0.005"));
  Result r = run(s.string() + " -q -o " + out);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("fine.json: /objects/0/voxel_size_mm: the medium at 0.005 mm voxels"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("over the memory budget of 16 GiB; raise it with --max-memory or KNIT_MAX_MEMORY"), std::string::npos)
      << r.output;
  EXPECT_TRUE(oneLine(r)) << r.output;
  EXPECT_FALSE(fs::exists(out));
  // A 16384 x 16384 film under a 1 GiB budget, given by the option and by the variable.
  s = write("film.json", replaced("\"resolution\": [64, 64]", "\"resolution\": [16384, 16384]"));
  r = run(s.string() + " -q --max-memory 1G -o " + out);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("film.json: /camera/resolution: a film of 16384 x 16384 pixels needs about 8.0 GiB, over the memory "
                          "budget of 1.0 GiB (--max-memory)"), std::string::npos) << r.output;
  r = run(s.string() + " -q -o " + out, ("KNIT_MAX_MEMORY=1G " + std::string(KNITRENDER_EXE)).c_str());
  EXPECT_NE(r.output.find("over the memory budget of 1.0 GiB (KNIT_MAX_MEMORY)"), std::string::npos) << r.output;
  r = run(s.string() + " -q -o " + out, ("KNIT_MAX_MEMORY=lots " + std::string(KNITRENDER_EXE)).c_str());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("KNIT_MAX_MEMORY: expected a size from 1M to 1024T such as 8G or 512M, got 'lots'"), std::string::npos)
      << r.output;
  r = run(s.string() + " -q --max-memory 12 -o " + out);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--max-memory: expected a size from 1M to 1024T"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
  // "auto" voxels (0.18 mm at 128 x 128 pixels, about 40 MiB) are coarsened to fit (and
  // said so), not refused.
  std::string autoScene = replaced("\"voxel_size_mm\": 0.25", "\"voxel_size_mm\": \"auto\"");
  autoScene.replace(autoScene.find("[64, 64]"), 8, "[128, 128]");
  s = write("auto.json", autoScene);
  r = run(s.string() + " -q --max-memory 20M -o " + out);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("knitrender: warning: voxel size coarsened from 0.1822 mm (the pixel footprint) to"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("inside the memory budget of 20 MiB"), std::string::npos) << r.output;
  const double coarsened = std::stod(knit::readImageAttribute(out, "knit:voxel_size_mm"));
  r = run(s.string() + " -q -o " + out);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_GT(coarsened, 1.1 * std::stod(knit::readImageAttribute(out, "knit:voxel_size_mm")));
  // knitscan: a 20000 x 20000 PNG header (a 1 MB file could hold it) is refused unread.
  const fs::path png = dir / "huge.png";
  writePngHeaderOnly(png, 20000, 20000);
  r = run(png.string() + " --templates knit:10,10,40,32 purl:70,10,40,32 -q -o " + (dir / "scan").string(), KNITSCAN_EXE);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("huge.png: scanning a 20000 x 20000 photo needs about"), std::string::npos) << r.output;
  EXPECT_TRUE(oneLine(r)) << r.output;
  EXPECT_FALSE(fs::exists(dir / "scan"));
  // knityarn: 10 m of yarn under 64 MiB; knitpattern: 4096 x 4096 stitches as SVG under 1 GiB.
  const fs::path yarn = write("yarn.json", "{\"fibers_per_ply\": 20}");
  r = run("generate " + yarn.string() + " --length 10000 --max-memory 64M -o " + (dir / "y.bcc").string(), KNITYARN_EXE);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("yarn.json: --length:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("fiber vertices needs about"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "y.bcc"));
  r = run("named seed --size 4096 4096 --max-memory 1G -o " + (dir / "p.svg").string(), KNITPATTERN_EXE);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("a chart of 4096 x 4096 stitches as .svg needs about"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "p.svg"));
}

#ifndef KNIT_SANITIZED
TEST_F(Cli, ThreadsTheSystemRefusesAreDoneWithoutNotAborted) {
  // --threads 1024 under a 3 GiB address-space limit (1024 stacks of 8 MiB do not fit) ended
  // in "terminate called without an active exception"; the image is the same with fewer.
  const fs::path s = write("tiny.json", tiny());
  Result ref = run(s.string() + " -q --threads 2 -o " + (dir / "ref.exr").string());
  ASSERT_EQ(ref.code, 0) << ref.output;
  Result r = run("-c 'ulimit -v 3000000; exec " + std::string(KNITRENDER_EXE) + " " + s.string() + " -q --threads 1024 -o " +
                     (dir / "many.exr").string() + "'",
                 "bash");
  EXPECT_EQ(r.code, 0) << r.output;
  const knit::Film a = knit::readImage(dir / "ref.exr"), b = knit::readImage(dir / "many.exr");
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  for (size_t i = 0; i < a.pixels.size(); ++i) ASSERT_EQ(a.pixels[i].matrix(), b.pixels[i].matrix()) << i;
}
#endif
