#include "form2fit/common/progress.h"

#include <unistd.h>

#include <cstdio>

#include <fmt/format.h>

namespace form2fit {

Progress::Progress(std::string what, int total, bool enabled, int already_done)
    : what_(std::move(what)), total_(total > 0 ? total : 1), already_done_(already_done), enabled_(enabled), tty_(isatty(fileno(stderr))),
      start_(std::chrono::steady_clock::now()) {}

void Progress::Update(int done, const std::string& note) {
  if (!enabled_) return;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = elapsed > 0 ? (done - already_done_) / elapsed : 0;
  const double eta = rate > 0 ? (total_ - done) / rate : 0;
  const std::string tail = fmt::format("{}/{} {}  {:.2f} {}/s  ETA {:.0f}s{}{}", done, total_, what_, rate, what_, eta,
                                       note.empty() ? "" : "  ", note);
  if (tty_) {
    constexpr int kWidth = 30;
    const int filled = done * kWidth / total_;
    fmt::print(stderr, "\r[{}{}] {}\033[K", std::string(filled, '#'), std::string(kWidth - filled, '.'), tail);
    std::fflush(stderr);
  } else {
    // Plain lines: at most one per 10% (and the last), so logs stay short.
    const int decile = done * 10 / total_;
    if (decile == last_percent_line_ && done != total_) return;
    last_percent_line_ = decile;
    fmt::print(stderr, "progress: {}\n", tail);
  }
}

void Progress::Finish() {
  if (enabled_ && tty_) fmt::print(stderr, "\n");
}

}  // namespace form2fit
