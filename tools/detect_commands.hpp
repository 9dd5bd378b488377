// The detection phase's subcommands of the `handtrack` tool: train, detect-eval,
// detect-compare.
#pragma once

#include <CLI/CLI.hpp>

namespace handtrack
{

// Adds the subcommands to app; after parsing, run_detect_commands runs the one
// given (returns -1 when none of them was).
void add_detect_commands(CLI::App &app);
int run_detect_commands();

} // namespace handtrack
