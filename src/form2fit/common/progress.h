#pragma once
/// Progress on long work: a redrawn bar on a terminal, plain lines otherwise (logs, CI), both on
/// stderr so stdout stays clean for --json.

#include <chrono>
#include <string>

namespace form2fit {

class Progress {
 public:
  /// @param what   unit name, e.g. "trials".
  /// @param total  number of units (> 0).
  /// @param already_done  units finished before this run (a resumed job): counted in the bar,
  ///        not in the rate.
  Progress(std::string what, int total, bool enabled = true, int already_done = 0);
  /// Reports `done` units finished, with an optional note ("success 0.95").
  void Update(int done, const std::string& note = "");
  /// Ends the bar's line on a terminal.
  void Finish();

 private:
  std::string what_;
  int total_, already_done_;
  bool enabled_, tty_;
  std::chrono::steady_clock::time_point start_;
  int last_percent_line_ = -1;
};

}  // namespace form2fit
