// Learning commands (train, eval, run, compare) arrive with the DQN issue.
#include "client/cli_common.h"

namespace scoe::cli {

void AddLearnCommands(CLI::App& app) {}

}  // namespace scoe::cli
