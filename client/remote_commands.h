// The `scoe` commands that talk to scoe-server: submit, list, status, watch,
// cancel, results, health.
#ifndef SCOE_CLIENT_REMOTE_COMMANDS_H_
#define SCOE_CLIENT_REMOTE_COMMANDS_H_

#include <cstdio>
#include <optional>
#include <string>

#include "CLI/CLI.hpp"
#include "client/remote.h"

namespace scoe::cli {

void AddRemoteCommands(CLI::App& app);

// `scoe watch`: follows job `job_id`'s progress on stderr until it ends,
// reconnecting for up to `reconnect_seconds` (default 120) when the server
// is lost; prints its end on `end_out`. Exit 0 when the job succeeds,
// kExitNo when it fails or is cancelled, kExitUsage when the server cannot
// be reached.
int WatchJob(const Remote& remote, const std::string& job_id,
             std::optional<double> reconnect_seconds, std::FILE* end_out);

}  // namespace scoe::cli

#endif  // SCOE_CLIENT_REMOTE_COMMANDS_H_
