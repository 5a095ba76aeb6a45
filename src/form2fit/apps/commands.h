#pragma once
/// Registration of the CLI's command groups; each runs its work in a CLI11 callback.

#include <CLI/CLI.hpp>

namespace form2fit::apps {

void AddKitsCommands(CLI::App& app);   ///< kits list | show | make
void AddSceneCommands(CLI::App& app);  ///< scene render | run
void AddDemoCommand(CLI::App& app);    ///< demo
void AddHeightmapCommand(CLI::App& app);  ///< heightmap (from captured files)
void AddCollectCommands(CLI::App& app);   ///< collect, data check
void AddTrainCommands(CLI::App& app);     ///< train, model check
void AddEvalCommands(CLI::App& app);      ///< plan, eval success | add-auc | tsne
void AddLearnCommand(CLI::App& app);      ///< learn (collect + train + evaluate)
void AddInspectCommand(CLI::App& app);    ///< inspect (the local web page)

}  // namespace form2fit::apps
