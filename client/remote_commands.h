// The `scoe` commands that talk to scoe-server: submit, list, status, watch,
// cancel, results, health.
#ifndef SCOE_CLIENT_REMOTE_COMMANDS_H_
#define SCOE_CLIENT_REMOTE_COMMANDS_H_

#include "CLI/CLI.hpp"

namespace scoe::cli {

void AddRemoteCommands(CLI::App& app);

}  // namespace scoe::cli

#endif  // SCOE_CLIENT_REMOTE_COMMANDS_H_
