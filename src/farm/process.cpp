#include "farm/process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace knit::farm {
namespace fs = std::filesystem;

namespace {
sigset_t farmSignals() {
  sigset_t s;
  sigemptyset(&s);
  sigaddset(&s, SIGCHLD);
  sigaddset(&s, SIGINT);
  sigaddset(&s, SIGTERM);
  return s;
}

int exitCodeOf(int status) { return WIFEXITED(status) ? WEXITSTATUS(status) : WIFSIGNALED(status) ? 128 + WTERMSIG(status) : 1; }

std::vector<char*> cArgv(const std::vector<std::string>& argv) {
  std::vector<char*> a;
  for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
  a.push_back(nullptr);
  return a;
}
}  // namespace

void blockFarmSignals() {
  sigset_t s = farmSignals();
  sigprocmask(SIG_BLOCK, &s, nullptr);
}

fs::path selfDirectory() {
  std::error_code ec;
  fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : self.parent_path();
}

std::string hostName() {
  char buf[256] = {};
  ::gethostname(buf, sizeof buf - 1);
  return buf;
}

std::string resolveProgram(const std::string& name) {
  if (name.find('/') != std::string::npos) return name;
  const fs::path beside = selfDirectory() / name;
  if (::access(beside.c_str(), X_OK) == 0) return beside.string();
  const char* path = std::getenv("PATH");
  std::string p = path ? path : "/usr/bin:/bin";
  for (size_t start = 0; start <= p.size();) {
    size_t end = p.find(':', start);
    if (end == std::string::npos) end = p.size();
    const fs::path cand = fs::path(p.substr(start, end - start).empty() ? "." : p.substr(start, end - start)) / name;
    if (::access(cand.c_str(), X_OK) == 0 && fs::is_regular_file(cand)) return cand.string();
    start = end + 1;
  }
  return "";
}

pid_t spawn(const SpawnSpec& spec) {
  if (spec.argv.empty()) throw std::runtime_error("spawn: no program");
  const std::string program = resolveProgram(spec.argv[0]);
  if (program.empty()) throw std::runtime_error(spec.argv[0] + ": not found beside knitfarm nor on PATH");
  int logFd = -1;
  if (!spec.log.empty()) {
    logFd = ::open(spec.log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (logFd < 0) throw std::runtime_error(spec.log.string() + ": " + std::strerror(errno));
  }
  auto argv = cArgv(spec.argv);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    if (logFd >= 0) ::close(logFd);
    throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  }
  if (pid == 0) {
    // Child: default signal mask and handlers, output to the log, then exec.
    if (spec.dieWithParent) {
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (::getppid() != parent) ::_exit(143);
    }
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    sigset_t all = farmSignals();
    sigprocmask(SIG_UNBLOCK, &all, nullptr);
    if (!spec.cwd.empty() && ::chdir(spec.cwd.c_str()) != 0) ::_exit(126);
    const int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) ::dup2(devnull, STDIN_FILENO);
    if (logFd >= 0) {
      ::dup2(logFd, STDOUT_FILENO);
      ::dup2(logFd, STDERR_FILENO);
    }
    ::execv(program.c_str(), argv.data());
    const std::string msg = program + ": cannot execute: " + std::strerror(errno) + "\n";
    (void)!::write(STDERR_FILENO, msg.data(), msg.size());
    ::_exit(127);
  }
  if (logFd >= 0) ::close(logFd);
  return pid;
}

Event waitEvent(double timeoutSeconds) {
  Event ev;
  // A child that already ended is reported first.
  int status = 0;
  pid_t done = ::waitpid(-1, &status, WNOHANG);
  if (done > 0) {
    ev.pid = done;
    ev.exitCode = exitCodeOf(status);
    return ev;
  }
  sigset_t s = farmSignals();
  timespec ts;
  ts.tv_sec = time_t(timeoutSeconds);
  ts.tv_nsec = long((timeoutSeconds - std::floor(timeoutSeconds)) * 1e9);
  const int sig = ::sigtimedwait(&s, nullptr, &ts);
  if (sig == SIGINT || sig == SIGTERM) {
    ev.signal = sig;
    return ev;
  }
  done = ::waitpid(-1, &status, WNOHANG);
  if (done > 0) {
    ev.pid = done;
    ev.exitCode = exitCodeOf(status);
  }
  return ev;
}

Captured capture(const std::vector<std::string>& argv) {
  Captured c;
  const std::string program = resolveProgram(argv.at(0));
  if (program.empty()) {
    c.exitCode = 127;
    c.err = argv[0] + ": not found on PATH";
    return c;
  }
  int outPipe[2], errPipe[2];
  if (::pipe2(outPipe, O_CLOEXEC) != 0 || ::pipe2(errPipe, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
  auto a = cArgv(argv);
  const pid_t pid = ::fork();
  if (pid == 0) {
    sigset_t all = farmSignals();
    sigprocmask(SIG_UNBLOCK, &all, nullptr);
    ::dup2(outPipe[1], STDOUT_FILENO);
    ::dup2(errPipe[1], STDERR_FILENO);
    ::execv(program.c_str(), a.data());
    ::_exit(127);
  }
  ::close(outPipe[1]);
  ::close(errPipe[1]);
  // Read both pipes to their ends (poll-free: stderr of these tools is short, read it after).
  char buf[4096];
  for (ssize_t n; (n = ::read(outPipe[0], buf, sizeof buf)) > 0 || (n < 0 && errno == EINTR);)
    if (n > 0) c.out.append(buf, size_t(n));
  for (ssize_t n; (n = ::read(errPipe[0], buf, sizeof buf)) > 0 || (n < 0 && errno == EINTR);)
    if (n > 0) c.err.append(buf, size_t(n));
  ::close(outPipe[0]);
  ::close(errPipe[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  c.exitCode = exitCodeOf(status);
  return c;
}

}  // namespace knit::farm
