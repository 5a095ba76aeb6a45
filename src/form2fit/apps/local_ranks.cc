#include "form2fit/apps/local_ranks.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "form2fit/common/error.h"
#include "form2fit/nn/ranks.h"

extern char** environ;

namespace form2fit::apps {

namespace {

volatile sig_atomic_t g_forward_signal = 0;

void RememberSignal(int sig) { g_forward_signal = sig; }

/// This process's argv, from /proc/self/cmdline.
std::vector<std::string> OwnCommandLine() {
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  const std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::string> args;
  std::string cur;
  for (char c : all) {
    if (c == '\0') {
      args.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (args.empty()) throw InputError("--nprocs: cannot read this process's command line (/proc/self/cmdline)");
  return args;
}

std::string HowItEnded(int status) {
  if (WIFEXITED(status)) return fmt::format("exited with status {}", WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return fmt::format("was killed by signal {}", WTERMSIG(status));
  return "ended";
}

}  // namespace

void RunLocalRanks(int nprocs) {
  if (nprocs < 1) throw InputError(fmt::format("--nprocs: must be at least 1, got {}", nprocs));
  if (std::getenv("RANK") || std::getenv("WORLD_SIZE"))
    throw InputError("--nprocs: RANK / WORLD_SIZE are set (a launcher such as torchrun started this process): give one or the other");
  std::vector<std::string> args = OwnCommandLine();
  std::vector<std::string> child_args;
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--nprocs") {
      ++i;  // and its value
      continue;
    }
    if (args[i].rfind("--nprocs=", 0) == 0) continue;
    child_args.push_back(args[i]);
  }
  const int port = nn::FreeLoopbackPort();
  // The environment less the variables set below: getenv reads the first of duplicates, so a
  // MASTER_PORT left over in the shell would otherwise win over this run's.
  const std::vector<std::string> ours = {"RANK=", "WORLD_SIZE=", "LOCAL_RANK=", "LOCAL_WORLD_SIZE=", "MASTER_ADDR=", "MASTER_PORT="};
  std::vector<std::string> base_env;
  for (char** e = environ; *e; ++e) {
    const std::string var(*e);
    if (std::none_of(ours.begin(), ours.end(), [&](const std::string& p) { return var.rfind(p, 0) == 0; })) base_env.push_back(var);
  }

  struct sigaction sa{};
  sa.sa_handler = RememberSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: waitpid returns on the signal
  struct sigaction old_int{}, old_term{};
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);

  std::vector<pid_t> pids;
  for (int r = 0; r < nprocs; ++r) {
    std::vector<std::string> env = base_env;
    for (const auto& [k, v] : std::vector<std::pair<const char*, std::string>>{{"RANK", std::to_string(r)},
                                                                             {"WORLD_SIZE", std::to_string(nprocs)},
                                                                             {"LOCAL_RANK", std::to_string(r)},
                                                                             {"LOCAL_WORLD_SIZE", std::to_string(nprocs)},
                                                                             {"MASTER_ADDR", "127.0.0.1"},
                                                                             {"MASTER_PORT", std::to_string(port)}})
      env.push_back(fmt::format("{}={}", k, v));
    std::vector<char*> argv, envp;
    for (auto& a : child_args) argv.push_back(a.data());
    argv.push_back(nullptr);
    for (auto& e : env) envp.push_back(e.data());
    envp.push_back(nullptr);
    const pid_t pid = ::fork();
    if (pid < 0) {
      for (pid_t p : pids) ::kill(p, SIGKILL);
      throw InputError(fmt::format("--nprocs: cannot start rank {}: {}", r, std::strerror(errno)));
    }
    if (pid == 0) {
      sigaction(SIGINT, &old_int, nullptr);
      sigaction(SIGTERM, &old_term, nullptr);
      ::execve("/proc/self/exe", argv.data(), envp.data());
      std::fprintf(stderr, "form2fit: error: --nprocs: cannot start rank %d: %s\n", r, std::strerror(errno));
      ::_exit(127);
    }
    pids.push_back(pid);
  }

  std::vector<bool> running(nprocs, true);
  int left = nprocs;
  std::string failure;
  auto stop_others = [&](int sig) {
    for (int r = 0; r < nprocs; ++r)
      if (running[r]) ::kill(pids[r], sig);
  };
  auto reap = [&](pid_t pid, int status) {
    for (int r = 0; r < nprocs; ++r)
      if (pids[r] == pid && running[r]) {
        running[r] = false;
        --left;
        const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
        if (!ok && failure.empty()) {
          failure = fmt::format("rank {} of {} {}", r, nprocs, HowItEnded(status));
          stop_others(SIGTERM);
        }
      }
  };
  auto deadline = std::chrono::steady_clock::time_point::max();
  while (left > 0) {
    if (g_forward_signal) {
      stop_others(g_forward_signal);
      if (failure.empty()) failure = fmt::format("stopped by signal {}", static_cast<int>(g_forward_signal));
      g_forward_signal = 0;
    }
    if (!failure.empty() && deadline == std::chrono::steady_clock::time_point::max())
      deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    if (std::chrono::steady_clock::now() > deadline) stop_others(SIGKILL);
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, failure.empty() ? 0 : WNOHANG);
    if (pid > 0) {
      reap(pid, status);
    } else if (pid == 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    } else if (errno != EINTR) {
      break;
    }
  }
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  if (!failure.empty()) throw InputError(fmt::format("train --nprocs {}: {}; the other ranks were stopped", nprocs, failure));
}

}  // namespace form2fit::apps
