// knitfarm-task FARMDIR --index I[,J,K-L] [--retries R] [--threads T] [--worker T --workers W]
// Runs jobs of a farm one after the other: the unit that both of knitfarm's backends start (a
// local pool's process, a Slurm array task). It links only the farm's runner (no image or
// render libraries), since it starts once per job.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "cli_main.h"
#include "core/error.h"
#include "farm/manifest.h"
#include "farm/task.h"

using namespace knit;

namespace {
// "3,5-7" -> {3, 5, 6, 7}.
std::vector<size_t> parseIndexList(const std::string& s) {
  std::vector<size_t> out;
  size_t start = 0;
  auto bad = [&] { return InputError("--index", s, "expected job indices such as 3 or 0,2,5-9"); };
  while (start <= s.size()) {
    const size_t comma = std::min(s.find(',', start), s.size());
    const std::string item = s.substr(start, comma - start);
    const size_t dash = item.find('-');
    try {
      size_t used = 0;
      const size_t a = std::stoul(item.substr(0, dash), &used);
      if (used != std::min(dash, item.size())) throw bad();
      size_t b = a;
      if (dash != std::string::npos) {
        b = std::stoul(item.substr(dash + 1), &used);
        if (used != item.size() - dash - 1 || b < a) throw bad();
      }
      if (b - a > 10000000) throw bad();
      for (size_t i = a; i <= b; ++i) out.push_back(i);
    } catch (const std::logic_error&) {
      throw bad();
    }
    start = comma + 1;
  }
  return out;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"knitfarm-task: run jobs of a farm (what knitfarm's backends start)"};
  std::string farmDir, indexList;
  farm::TaskOptions opt;
  app.add_option("farm", farmDir, "farm directory")->required();
  app.add_option("--index", indexList, "the jobs' lines in jobs.jsonl, from 0 (e.g. 3 or 0,2,5-9)")->required();
  app.add_option("--retries", opt.retries, "further attempts of a failure")->check(CLI::Range(0, 100));
  app.add_option("--threads", opt.threads, "threads for the jobs' commands")->check(CLI::Range(0, 1024));
  int64_t worker = -1, workers = 0;
  app.add_option("--worker", worker, "work as worker T of --workers W on the list: start at its T/W, wrap around, and skip jobs "
                                     "that are done or held by another runner")->check(CLI::NonNegativeNumber);
  app.add_option("--workers", workers, "the number of workers sharing the list")->check(CLI::Range(int64_t(1), int64_t(1) << 30));
  if (auto code = parseCommandLine(app, argc, argv)) return *code;
  return runReportingErrors("knitfarm-task", [&]() -> int {
    const std::vector<size_t> list = parseIndexList(indexList);
    if (worker >= 0) {
      if (workers < 1 || worker >= workers) throw InputError("--worker", std::to_string(worker), "expected a worker below --workers");
      return farm::runWorker(farmDir, list, size_t(worker) * list.size() / size_t(workers), opt);
    }
    const std::vector<farm::Job> jobs = farm::readManifest(farmDir);
    int worst = 0;
    for (size_t i : list) {
      const int rc = farm::runTask(farmDir, jobs, i, opt);
      if (rc > 128) return rc;  // stopped by a signal: the rest of the group waits for a resume
      worst = std::max(worst, rc);
    }
    return worst;
  });
}
