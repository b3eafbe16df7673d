#include "progress_bar.h"

#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>

namespace knit {
namespace {
std::atomic<bool> gInterrupted{false};
void onSignal(int) { gInterrupted = true; }
}  // namespace

std::string formatDuration(double s) {
  char buf[32];
  int t = int(s + 0.5);
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%dh%02dm", t / 3600, (t / 60) % 60);
  else std::snprintf(buf, sizeof buf, "%d:%02d", t / 60, t % 60);
  return buf;
}

ProgressBar::ProgressBar(bool quiet) : quiet_(quiet), tty_(::isatty(STDERR_FILENO)) {}

void ProgressBar::installInterruptHandler() {
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
}
bool ProgressBar::interrupted() { return gInterrupted; }

bool ProgressBar::update(const std::string& stage, double fraction) {
  auto now = std::chrono::steady_clock::now();
  if (stage != stage_) {
    finish();
    stage_ = stage;
    stageStart_ = now;
    lastPrint_ = now - std::chrono::hours(1);
    lastPercent_ = -1;
  }
  if (quiet_) return !gInterrupted;
  double elapsed = std::chrono::duration<double>(now - stageStart_).count();
  std::string eta = fraction > 0.01 ? formatDuration(elapsed * (1 - fraction) / fraction) : "?";
  int percent = int(fraction * 100);
  if (tty_) {
    if (percent == lastPercent_ && std::chrono::duration<double>(now - lastPrint_).count() < 0.5) return !gInterrupted;
    const int width = 30;
    int filled = int(fraction * width);
    std::string bar(filled, '#');
    bar += std::string(width - filled, '.');
    std::fprintf(stderr, "\r%-7s [%s] %3d%%  elapsed %s  eta %s ", stage.c_str(), bar.c_str(), percent,
                 formatDuration(elapsed).c_str(), eta.c_str());
    std::fflush(stderr);
    lineOpen_ = true;
  } else {
    // Plain lines: at most every 5 s, and at every 25%.
    bool quarter = percent / 25 != lastPercent_ / 25;
    if (!quarter && std::chrono::duration<double>(now - lastPrint_).count() < 5.0) return !gInterrupted;
    std::fprintf(stderr, "%s: %d%% (elapsed %s, eta %s)\n", stage.c_str(), percent, formatDuration(elapsed).c_str(),
                 eta.c_str());
  }
  lastPercent_ = percent;
  lastPrint_ = now;
  return !gInterrupted;
}

void ProgressBar::finish() {
  if (lineOpen_) std::fprintf(stderr, "\n");
  lineOpen_ = false;
}

}  // namespace knit
