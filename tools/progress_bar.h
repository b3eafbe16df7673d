// Progress display for the command-line tools: a bar with ETA on a terminal, plain periodic
// lines otherwise, nothing when quiet. Also turns Ctrl-C into a cancellation request.
#pragma once

#include <chrono>
#include <string>

namespace knit {

/// "1:05" or "2h03m": a duration as the progress lines show it.
std::string formatDuration(double seconds);

class ProgressBar {
 public:
  explicit ProgressBar(bool quiet);
  /// Draws the stage's progress; returns false once Ctrl-C was pressed.
  bool update(const std::string& stage, double fraction);
  /// Ends the current line.
  void finish();

  /// Installs a SIGINT/SIGTERM handler that makes update() return false.
  static void installInterruptHandler();
  static bool interrupted();

 private:
  bool quiet_, tty_;
  std::string stage_;
  std::chrono::steady_clock::time_point stageStart_, lastPrint_;
  int lastPercent_ = -1;
  bool lineOpen_ = false;
};

}  // namespace knit
