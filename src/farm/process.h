// Child processes for the farm: start one with its output in a log, wait for children and for
// SIGINT/SIGTERM in one place, run a command and capture what it prints (sbatch, squeue).
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace knit::farm {

/// Blocks SIGCHLD, SIGINT and SIGTERM in this process so that waitEvent() receives them
/// (children started by spawn() get the default mask back).
void blockFarmSignals();

struct SpawnSpec {
  std::vector<std::string> argv;
  std::filesystem::path cwd;      ///< "" keeps the current directory
  std::filesystem::path log;      ///< stdout and stderr appended here ("" keeps ours)
  bool dieWithParent = true;      ///< SIGTERM to the child when its parent dies (PR_SET_PDEATHSIG)
};

/// Starts argv[0] (a path, or a name looked up first beside this executable, then on PATH);
/// throws std::runtime_error when it cannot be started.
pid_t spawn(const SpawnSpec& spec);

/// argv[0] resolved as spawn() does ("" if not found).
std::string resolveProgram(const std::string& name);
/// The directory of the running executable.
std::filesystem::path selfDirectory();
/// This machine's host name (where a job ran, in its record).
std::string hostName();

/// One event: a child that ended (pid > 0, its exit code as a shell reports it: 128 + signal
/// when killed), a signal (SIGINT or SIGTERM), or neither after `timeoutSeconds`.
struct Event {
  pid_t pid = 0;
  int exitCode = 0;
  int signal = 0;
};
Event waitEvent(double timeoutSeconds);

/// Runs argv to its end and returns its exit code with stdout and stderr; exit code 127 with
/// a message when it cannot be started.
struct Captured {
  int exitCode = 0;
  std::string out, err;
};
Captured capture(const std::vector<std::string>& argv);

}  // namespace knit::farm
