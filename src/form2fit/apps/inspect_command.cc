#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <thread>

#include <fmt/format.h>

#include "form2fit/apps/commands.h"
#include "form2fit/apps/planner_flags.h"
#include "form2fit/inspect/inspector.h"
#include "form2fit/inspect/server.h"

namespace form2fit::apps {
namespace {

struct InspectFlags {
  inspect::Sources sources;
  inspect::ServeOptions serve;
};

std::atomic<int> stop_signal{0};
extern "C" void OnStopSignal(int sig) { stop_signal = sig; }

void InspectCommand(const InspectFlags& f) {
  inspect::Inspector inspector(f.sources);
  inspect::Server server(inspector, f.serve);
  const int port = server.Bind();
  if (!inspect::IsLoopback(f.serve.host))
    fmt::print(stderr,
               "warning: --host {}: the inspector serves the given folders' files to anyone who can reach this address; "
               "it has no authentication\n",
               f.serve.host);
  const std::string host = f.serve.host.find(':') != std::string::npos ? "[" + f.serve.host + "]" : f.serve.host;
  // SIGINT and SIGTERM (whichever thread receives them) set a flag that a watcher turns into Stop.
  std::signal(SIGINT, OnStopSignal);
  std::signal(SIGTERM, OnStopSignal);
  std::atomic<bool> done{false};
  std::thread watcher([&] {
    while (!done) {  // again until Listen returns: a signal may come before it has started
      if (stop_signal != 0) server.Stop();
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  fmt::print("form2fit inspect: serving http://{}:{}/ (Ctrl-C stops)\n", host, port);
  std::fflush(stdout);
  server.Listen();
  done = true;
  watcher.join();
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  fmt::print("form2fit inspect: stopped\n");
  std::fflush(stdout);
}

}  // namespace

void AddInspectCommand(CLI::App& app) {
  auto f = std::make_shared<InspectFlags>();
  CLI::App* c = app.add_subcommand("inspect", "A local web page to look inside plans, descriptors, datasets and evaluations (docs/INSPECT.md)");
  c->add_option("--model", f->sources.model, "Model directory, or a shipped model's name: plans and correspondences");
  c->add_option("--data", f->sources.data, "A collected dataset's folder: its sequences, steps and labels");
  c->add_option("--eval", f->sources.eval, "An eval success --out folder: its trials, steps and failures");
  c->add_option("--heightmap", f->sources.heightmap, "A folder with heightmap_gray.png, heightmap_depth.png (+ _depth.json), as plan reads");
  c->add_option("--kit", f->sources.kit, "The simulated cell with this kit (name or file): a new scene per seed on the page");
  c->add_option("--seed", f->sources.seed, "The first simulated scene's seed")->capture_default_str();
  c->add_option("--sensor", f->sources.sensor, SensorFlagHelp())->capture_default_str();
  c->add_option("--device", f->sources.device, "The networks' device: cpu, or cuda with a CUDA libtorch")->capture_default_str();
  c->add_option("--host", f->serve.host, "Address to listen on (another than the loopback only on purpose: it warns)")->capture_default_str();
  c->add_option("--port", f->serve.port, "Port to listen on (0: any free port, printed)")->capture_default_str();
  c->add_option("--threads", f->serve.threads, "Requests answered at once")->capture_default_str()->check(CLI::Range(1, 64));
  c->callback([f] { InspectCommand(*f); });
}

}  // namespace form2fit::apps
