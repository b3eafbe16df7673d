// The farm's pieces: --vary parsing, sweeps validated by the scene reader, array ranges, the
// done check by scene hash, stale temporaries, and one job's attempts and retries.
#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "farm/image_meta.h"
#include "farm/manifest.h"
#include "farm/slurm.h"
#include "farm/state.h"
#include "farm/sweep.h"
#include "farm/task.h"
#include "render/image_io.h"
#include "scene/scene.h"

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace knit;
using namespace knit::farm;

namespace {
fs::path freshDir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("knit_farm_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// A farm of hand-written jobs (no renderer): each job is a shell command.
fs::path shellFarm(const std::string& name, const std::vector<Job>& jobs) {
  fs::path d = freshDir(name);
  writeManifest(d, jobs);
  return d;
}

Job shellJob(const std::string& id, const std::string& script, const std::string& output, const std::string& hash = "") {
  Job j;
  j.id = id;
  j.command = {"/bin/sh", "-c", script};
  j.outputs = {output};
  if (!hash.empty()) {
    j.hashedOutputs = {output};
    j.sceneHash = hash;
  }
  return j;
}
}  // namespace

TEST(FarmVary, ValuesSplitAtTopLevelCommasOnly) {
  const Vary v = parseVary("/objects/0/albedo=[0.8,0.2,0.2],[0.2,0.8,0.2]");
  EXPECT_EQ(v.pointer, "/objects/0/albedo");
  ASSERT_EQ(v.values.size(), 2u);
  EXPECT_EQ(v.values[0], json::parse("[0.8,0.2,0.2]"));
  EXPECT_EQ(v.values[1], json::parse("[0.2,0.8,0.2]"));
  const Vary w = parseVary("/objects/0/pattern=seed,\"a,b\",16");
  ASSERT_EQ(w.values.size(), 3u);
  EXPECT_EQ(w.values[0], "seed");   // a bare word is a string
  EXPECT_EQ(w.values[1], "a,b");
  EXPECT_EQ(w.values[2], 16);
  EXPECT_THROW(parseVary("/integrator/spp"), InputError);            // no '='
  EXPECT_THROW(parseVary("integrator/spp=1"), InputError);           // not a pointer
  EXPECT_THROW(parseVary("/objects/0/albedo=[0.8,0.2"), InputError);  // broken JSON
  EXPECT_THROW(parseVary("/integrator/spp=1,,2"), InputError);       // empty value
}

TEST(FarmSlurm, ArrayListsAreCompressedRanges) {
  EXPECT_EQ(arrayRanges({0, 1, 2, 5, 7, 8}), "0-2,5,7-8");
  EXPECT_EQ(arrayRanges({3}), "3");
  EXPECT_EQ(arrayRanges({}), "");
}

TEST(FarmSweep, EveryCombinationIsAValidSceneWithTheManifestHash) {
  const fs::path dir = freshDir("sweep");
  // A base that names its yarn file relative to itself: the sweep's scenes must still find it.
  json base = json::parse(slurp(TEST_DATA_DIR "/tiny.json"));
  base["objects"][0]["yarn"] = "yarn_tiny.json";
  fs::create_directories(dir / "in");
  std::ofstream(dir / "in" / "yarn_tiny.json") << "{\"fibers_per_ply\": 20, \"seed\": 2}";
  std::ofstream(dir / "in" / "base.json") << base.dump(2);

  SweepSpec spec;
  spec.base = dir / "in" / "base.json";
  spec.farmDir = dir / "farm";
  spec.knitrender = "knitrender";
  spec.vary = {parseVary("/integrator/spp=2,3,4"), parseVary("/objects/0/albedo=[0.5,0.5,0.5],[0.9,0.1,0.1]")};
  const auto jobs = writeSweep(spec);
  ASSERT_EQ(jobs.size(), 6u);
  const auto back = readManifest(spec.farmDir);
  ASSERT_EQ(back.size(), 6u);
  for (size_t i = 0; i < back.size(); ++i) {
    const Scene s = loadScene(spec.farmDir / back[i].inputs[0]);
    EXPECT_EQ(hashHex(s.hash), back[i].sceneHash);
    // The last --vary changes fastest.
    EXPECT_EQ(s.integrator.spp, 2 + int(i / 2));
    EXPECT_EQ(back[i].params["/objects/0/albedo"], spec.vary[1].values[i % 2]);
    EXPECT_DOUBLE_EQ(back[i].samples, double(s.integrator.spp) * 64 * 64);
  }
  EXPECT_FALSE(fs::exists(dir / ("." + std::string("farm") + ".tmp" + std::to_string(::getpid()))));
}

TEST(FarmSweep, ABadKeyOrValueIsOneErrorAndNothingIsWritten) {
  const fs::path dir = freshDir("sweep_bad");
  auto attempt = [&](const std::string& vary) -> std::string {
    SweepSpec spec;
    spec.base = TEST_DATA_DIR "/tiny.json";
    spec.farmDir = dir / "farm";
    spec.knitrender = "knitrender";
    spec.vary = {parseVary(vary)};
    try {
      writeSweep(spec);
    } catch (const InputError& e) {
      EXPECT_FALSE(fs::exists(dir / "farm")) << vary;
      EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 0) << vary;
      return e.what();
    }
    return "";
  };
  // A key the scene does not know: the scene reader's own message names it.
  EXPECT_NE(attempt("/objects/0/albdo=[1,1,1]").find("/objects/0/albdo"), std::string::npos);
  // A value out of range.
  const std::string spp = attempt("/integrator/spp=4,0");
  EXPECT_NE(spp.find("/integrator/spp"), std::string::npos) << spp;
  EXPECT_NE(spp.find("--vary /integrator/spp=0"), std::string::npos) << spp;
  // A pointer into nothing.
  EXPECT_NE(attempt("/nothing/here=1").find("/nothing/here"), std::string::npos);
}

TEST(FarmState, DoneMeansEveryOutputCarriesTheScenesHash) {
  const fs::path dir = freshDir("done");
  Film film;
  film.width = film.height = 4;
  film.pixels.assign(16, {0.5f, 0.5f, 0.5f});
  fs::create_directories(dir / "r");
  writePng(dir / "r" / "a.png", film, 0, {{"knit:scene_hash", "00000000000000aa"}});
  Job job = shellJob("a", "true", "r/a.png", "00000000000000aa");
  std::string why;
  EXPECT_TRUE(outputsDone(dir, job, &why)) << why;
  job.sceneHash = "00000000000000bb";  // the scene changed since
  EXPECT_FALSE(outputsDone(dir, job, &why));
  EXPECT_NE(why.find("another scene"), std::string::npos) << why;
  job.outputs.push_back("r/b.exr");
  EXPECT_FALSE(outputsDone(dir, job, &why));
  EXPECT_NE(why.find("r/b.exr is missing"), std::string::npos) << why;
}

TEST(FarmState, HeadersAreReadAsOpenImageIOWroteThem) {
  // The runner reads EXR attributes and PNG tEXt chunks itself; check against OIIO's writers.
  const fs::path dir = freshDir("meta");
  Film film;
  film.width = 3;
  film.height = 2;
  film.pixels.assign(6, {0.25f, 0.5f, 1.0f});
  const std::map<std::string, std::string> meta = {{"knit:scene_hash", "0123456789abcdef"}, {"knit:spp", "4"}};
  writeExr(dir / "a.exr", film, meta);
  writePng(dir / "a.png", film, 0, meta);
  for (const char* f : {"a.exr", "a.png"}) {
    EXPECT_EQ(imageStringAttribute(dir / f, "knit:scene_hash"), "0123456789abcdef") << f;
    EXPECT_EQ(imageStringAttribute(dir / f, "knit:spp"), "4") << f;
    EXPECT_EQ(imageStringAttribute(dir / f, "knit:nothing"), "") << f;
  }
  // A truncated header or another kind of file reads as no attribute.
  const std::string exr = slurp(dir / "a.exr");
  std::ofstream(dir / "cut.exr", std::ios::binary) << exr.substr(0, 40);
  EXPECT_EQ(imageStringAttribute(dir / "cut.exr", "knit:scene_hash"), "");
  std::ofstream(dir / "text.png") << "not a png";
  EXPECT_EQ(imageStringAttribute(dir / "text.png", "knit:scene_hash"), "");
}

TEST(FarmState, OnlyTheAtomicWritersTemporariesOfTheJobAreRemoved) {
  const fs::path dir = freshDir("stale");
  fs::create_directories(dir / "r");
  for (const char* f : {".0001.tmp4242.exr", ".0001.tmp77.exr", "0001.exr", ".0001.tmpabc.exr", ".0002.tmp4242.exr", ".0001.tmp4242.png"})
    std::ofstream(dir / "r" / f) << "x";
  const Job job = shellJob("0001", "true", "r/0001.exr");
  EXPECT_EQ(removeStaleTemporaries(dir, job), 2);
  EXPECT_TRUE(fs::exists(dir / "r" / "0001.exr"));
  EXPECT_TRUE(fs::exists(dir / "r" / ".0001.tmpabc.exr"));   // not a pid
  EXPECT_TRUE(fs::exists(dir / "r" / ".0002.tmp4242.exr"));  // another job's
  EXPECT_TRUE(fs::exists(dir / "r" / ".0001.tmp4242.png"));  // another output's
}

TEST(FarmTask, AFailureIsRetriedUpToTheLimitWithItsLastLogLine) {
  const fs::path dir = shellFarm("retry", {shellJob("j", "echo 'disk on fire'; exit 3", "out.txt")});
  TaskOptions opt;
  opt.retries = 2;
  EXPECT_EQ(runTask(dir, 0, opt), 3);
  const JobRecord r = readRecord(dir, readManifest(dir)[0]);
  EXPECT_EQ(r.status, "failed");
  EXPECT_EQ(r.attempts, 3);
  EXPECT_EQ(r.exitCode, 3);
  EXPECT_EQ(r.lastLog, "disk on fire");
}

TEST(FarmTask, BadInputIsNotRetried) {
  const fs::path dir = shellFarm("badinput", {shellJob("j", "echo 'scene.json: /x: expected a number'; exit 2", "out.txt")});
  EXPECT_EQ(runTask(dir, 0, {}), 2);
  EXPECT_EQ(readRecord(dir, readManifest(dir)[0]).attempts, 1);
}

TEST(FarmTask, ADoneJobIsNotRunAgain) {
  // The command appends to a counter beside its output: a second run would show.
  const std::string script = "echo run >> runs.txt; printf '{\"scene_hash\": \"0123456789abcdef\"}' > out.json";
  const fs::path dir = shellFarm("once", {shellJob("j", script, "out.json", "0123456789abcdef")});
  EXPECT_EQ(runTask(dir, 0, {}), 0);
  EXPECT_EQ(runTask(dir, 0, {}), 0);
  EXPECT_EQ(slurp(dir / "runs.txt"), "run\n");
  const JobRecord r = readRecord(dir, readManifest(dir)[0]);
  EXPECT_EQ(r.status, "done");
  EXPECT_EQ(r.attempts, 1);
}

TEST(FarmTask, ACommandThatExitsZeroWithoutItsOutputHasFailed) {
  const fs::path dir = shellFarm("nooutput", {shellJob("j", "true", "out.png")});
  TaskOptions opt;
  opt.retries = 0;
  EXPECT_EQ(runTask(dir, 0, opt), 1);
  EXPECT_NE(readRecord(dir, readManifest(dir)[0]).lastLog.find("out.png is missing"), std::string::npos);
}

TEST(FarmTask, AMissingInputFailsAtOnceWithoutRunning) {
  Job job = shellJob("j", "echo ran > ran.txt", "out.txt");
  job.inputs = {"scenes/j.json"};
  const fs::path dir = shellFarm("noinput", {job});
  EXPECT_EQ(runTask(dir, 0, {}), 2);
  EXPECT_FALSE(fs::exists(dir / "ran.txt"));
  const JobRecord r = readRecord(dir, readManifest(dir)[0]);
  EXPECT_EQ(r.status, "failed");
  EXPECT_EQ(r.lastLog, "input scenes/j.json is missing");
}

TEST(FarmManifest, BadLinesAreNamed) {
  const fs::path dir = freshDir("manifest");
  std::ofstream(dir / "jobs.jsonl") << "{\"id\":\"a\",\"command\":[\"true\"],\"outputs\":[\"x\"]}\n"
                                    << "{\"id\":\"a\",\"command\":[\"true\"],\"outputs\":[\"y\"]}\n";
  try {
    readManifest(dir);
    FAIL() << "a duplicate id was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("line 2: /id"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "jobs.jsonl") << "{\"id\":\"a\",\"command\":[\"true\"],\"outputs\":[\"../../etc/passwd\"]}\n";
  EXPECT_THROW(readManifest(dir), InputError);
  std::ofstream(dir / "jobs.jsonl") << "{\"id\":\"a\",\"command\":[\"true\"],\"outputs\":[\"x\"]}\n\n{\"id\": \"b\",, }\n";
  try {
    readManifest(dir);
    FAIL() << "a broken line was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("jobs.jsonl: line 3, column 12"), std::string::npos) << e.what();
  }
}
