// `handtrack bench`: our pipeline against the reference build of the same
// method (Config::kernels = reference: plain OpenCV calls and row loops),
// alternating in one process on the same decoded frames.
#pragma once

#include <CLI/CLI.hpp>

namespace handtrack
{

// Adds the subcommand to app; after parsing, run_bench_command runs it when it
// was given (returns -1 when it was not).
void add_bench_command(CLI::App &app, std::vector<std::string> &sets);
int run_bench_command();

} // namespace handtrack
