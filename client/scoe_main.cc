// `scoe`: the command-line client. Local commands work on the domain and run
// jobs in-process; remote ones talk to scoe-server.
#include <cstdio>

#include "CLI/CLI.hpp"
#include "client/cli_common.h"
#include "client/remote_commands.h"

int main(int argc, char** argv) {
  CLI::App app{"scoe: scenario co-evolution for reinforcement learning"};
  app.require_subcommand(1);
  scoe::cli::AddDomainCommands(app);
  scoe::cli::AddLearnCommands(app);
  scoe::cli::AddCertifyCommands(app);
  scoe::cli::AddExportCommands(app);
  scoe::cli::AddRunCommands(app);
  scoe::cli::AddRemoteCommands(app);
  scoe::cli::AddSweepCommands(app);
  scoe::cli::AddImitateCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : scoe::cli::kExitUsage;
  }
  return scoe::cli::RunSelected();
}
