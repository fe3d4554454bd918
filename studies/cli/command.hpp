// The `kite` program's commands. Each command lives in its own file and registers itself
// on the top-level app; main.cpp parses, dispatches and maps errors to exit statuses.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace kite::cli {

// Exit statuses shared by every command (README "Exit status").
inline constexpr int kExitOk = 0;
inline constexpr int kExitInternal = 1;
inline constexpr int kExitBadInput = 2;   // the input must be corrected; nothing was written
inline constexpr int kExitFailedRun = 3;  // the work ran, but a result is not valid (see its status)

inline const char* kExitFooter = R"(Exit status: 0 success; 2 bad input (nothing is written); 3 the model
left its valid range or did not converge (the result's "status" says which); 1 internal error;
130 or 143 a sweep stopped by SIGINT or SIGTERM (finish it with --resume).
See README.md for the file formats and the statuses.)";

// A registered command: its subcommand and what runs when it was chosen. `run` may throw
// kite::InputError (exit status 2); anything else escaping is an internal error.
struct Command {
    CLI::App* app = nullptr;
    std::function<int()> run;
};

Command add_params(CLI::App& parent);
Command add_simulate(CLI::App& parent);
Command add_sweep(CLI::App& parent);
Command add_optimize(CLI::App& parent);
// `kite bench` and its nested benchmarks (`kite bench orbit`, `kite bench sweep`).
Command add_bench(CLI::App& parent);
// Nested under `kite bench`.
Command add_bench_sweep(CLI::App& bench);

// The footer that lists the statuses and the metrics, for commands that report them.
std::string statuses_and_metrics_text();

}  // namespace kite::cli
