// The `kite` program's commands. Each command lives in its own file and registers itself
// on the top-level app; main.cpp parses, dispatches and maps errors to exit statuses.
// The options that several commands share (--threads, --output, --quiet) are added by
// the helpers below, so they have the same check and the same words everywhere.
#pragma once

#include "kite/params.hpp"

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace kite::cli {

// Exit statuses shared by every command.
inline constexpr int kExitOk = 0;
inline constexpr int kExitInternal = 1;
inline constexpr int kExitBadInput = 2;   // the input must be corrected; nothing was written
inline constexpr int kExitFailedRun = 3;  // the work ran, but a result is not valid (see its status)

inline const char* kExitFooter = R"(Exit status: 0 success; 2 bad input (nothing is written); 3 a run without a valid
result (simulate: the result's "status" says why) or no feasible design (optimize);
1 internal error; 130 or 143 a sweep stopped by SIGINT or SIGTERM (finish it with --resume).
File formats: docs/formats.md; methods and statuses: docs/methods.md.)";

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
Command add_transient(CLI::App& parent);
Command add_merge(CLI::App& parent);
Command add_sensitivity(CLI::App& parent);
// `kite bench` and its nested benchmarks (`kite bench orbit`, `kite bench sweep`).
Command add_bench(CLI::App& parent);
// `kite power-curve` and `kite aep` (power curves and annual energy).
Command add_power_curve(CLI::App& parent);
Command add_aep(CLI::App& parent);

// --threads N: worker threads, 0 (the default) one per core, at most 1024.
inline CLI::Option* add_threads_option(CLI::App& app, int& threads, const std::string& what = "") {
    return app
        .add_option("--threads", threads,
                    "Worker threads" + (what.empty() ? std::string() : " " + what) +
                        "; 0 (the default) uses one per core. Results never depend on it.")
        ->type_name("N")
        ->check(CLI::Range(0, 1024));
}

// --output FILE: the command's JSON result, written whole (a temporary file, then renamed).
inline CLI::Option* add_output_option(CLI::App& app, std::string& file, const std::string& what) {
    return app.add_option("--output", file, what + " (written whole, or not at all).")->type_name("FILE.json");
}

// --quiet: nothing on stderr but errors.
inline CLI::Option* add_quiet_flag(CLI::App& app, bool& quiet) {
    return app.add_flag("--quiet", quiet, "Nothing on stderr but errors: no progress line, no summary line.");
}

// PARAMS (a parameter file) and --set NAME=VALUE..., for the commands that take one design;
// `set_more` adds to --set's help.
void add_design_options(CLI::App& app, std::string& params_file, std::vector<std::string>& sets,
                        const std::string& set_more = "");
// The design they give: the file, then each --set in order, then `more` (other options of
// the command), finalized; InputError names the source.
kite::Params read_design(const std::string& params_file, const std::vector<std::string>& sets,
                         const std::function<void(kite::Params&)>& more = {});

// The footer that lists the statuses and the metrics, for commands that report them.
std::string statuses_and_metrics_text();

}  // namespace kite::cli
