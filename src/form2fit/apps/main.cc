// form2fit: the command-line tool. It parses flags and calls the library, nothing more
// (DESIGN.md, "Command line"). Errors become one line on stderr and exit code 1.

#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "form2fit/apps/commands.h"
#include "form2fit/common/error.h"
#include "form2fit/common/memory.h"
#include "form2fit/common/version.h"
#include "form2fit/nn/model.h"

int main(int argc, char** argv) {
  form2fit::KeepFreedMemoryForReuse();  // before any thread or tensor (common/memory.h)
  CLI::App app{
      "form2fit: learning kit assembly from disassembly (Form2Fit, Zakka et al. 2020) on a simulated "
      "MuJoCo kitting cell or real sensor files."};
  app.require_subcommand(1);
  // Flag errors read like every other error: one line on stderr.
  app.failure_message([](const CLI::App*, const CLI::Error& e) { return fmt::format("form2fit: error: {} (see --help)\n", e.what()); });
  app.set_version_flag("--version", fmt::format("form2fit {} (commit {})", form2fit::Version(), form2fit::BuildCommit()));
  form2fit::apps::AddKitsCommands(app);
  form2fit::apps::AddSceneCommands(app);
  form2fit::apps::AddHeightmapCommand(app);
  form2fit::apps::AddCollectCommands(app);
  form2fit::apps::AddTrainCommands(app);
  form2fit::apps::AddEvalCommands(app);
  form2fit::apps::AddLearnCommand(app);
  form2fit::apps::AddInspectCommand(app);
  form2fit::apps::AddDemoCommand(app);
  form2fit::nn::SetThreads();  // every core for inference; train --threads overrides
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    // Commands run inside parse() callbacks: any failure ends here as one line.
    std::fprintf(stderr, "form2fit: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
