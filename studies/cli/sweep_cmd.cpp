// `kite sweep`: run a sweep study in parallel into a result grid (JSON and CSV), with a
// checkpoint that --resume continues after an interruption.
#include "command.hpp"
#include "progress.hpp"

#include "kite/io.hpp"
#include "kite/sweep.hpp"

#include <atomic>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include <unistd.h>

namespace kite::cli {

namespace {

std::atomic<int> g_stop_signal{0};
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs a lock-free flag");
std::atomic<bool> g_cancel{false};

extern "C" void on_stop_signal(int sig) {
    // A second signal stops at once; the checkpoint holds whole lines only, so even
    // that loses at most the points still running.
    if (g_stop_signal.exchange(sig) != 0) ::_exit(128 + sig);
    g_cancel.store(true);
}

// Installs SIGINT and SIGTERM handlers for the lifetime of the object.
class StopSignals {
public:
    StopSignals() {
        struct sigaction sa {};
        sa.sa_handler = on_stop_signal;
        sigemptyset(&sa.sa_mask);
        sigaction(SIGINT, &sa, &old_int_);
        sigaction(SIGTERM, &sa, &old_term_);
    }
    ~StopSignals() {
        sigaction(SIGINT, &old_int_, nullptr);
        sigaction(SIGTERM, &old_term_, nullptr);
    }
    StopSignals(const StopSignals&) = delete;
    StopSignals& operator=(const StopSignals&) = delete;

private:
    struct sigaction old_int_ {}, old_term_ {};
};

struct SweepCliOptions {
    std::string study_file;
    int threads = 0;
    std::string output;
    bool resume = false;
    bool quiet = false;
};

int run_sweep_command(const SweepCliOptions& o) {
    const Study study = load_study(o.study_file);
    const std::vector<Params> points = expand(study);
    const std::string output = o.output.empty() ? study.name + ".grid.json" : o.output;
    const std::string csv = csv_path(output);
    AtomicFile grid_file(output), csv_file(csv);  // unwritable outputs fail before any work

    SweepOptions so;
    so.threads = o.threads;
    so.checkpoint = checkpoint_path(output);
    so.resume = o.resume;
    so.cancel = &g_cancel;
    Progress progress("kite sweep " + study.name, o.quiet);
    so.progress = [&](std::size_t done, std::size_t total) { progress.count(done, total, "points"); };

    g_stop_signal = 0;
    g_cancel = false;
    SweepRun run;
    {
        const StopSignals signals;
        run = run_sweep(study, points, so);
    }
    progress.finish();
    if (!run.complete) {
        const int sig = g_stop_signal.load();
        std::size_t saved = 0;
        for (const auto& r : run.results) saved += r.is_null() ? 0 : 1;
        std::cerr << "kite sweep: stopped by " << (sig == SIGTERM ? "SIGTERM" : "SIGINT") << ": " << saved << " of "
                  << points.size() << " points are saved in " << so.checkpoint
                  << "; run the same command with --resume to finish\n";
        return 128 + (sig != 0 ? sig : SIGINT);
    }
    const nlohmann::ordered_json grid = grid_json(study, points, run);
    grid_file.commit(grid.dump(2) + "\n");
    csv_file.commit(grid_csv(study, points, run));
    std::remove(so.checkpoint.c_str());
    const auto& summary = grid.at("summary");
    std::string line = "kite sweep " + study.name + ": " + std::to_string(points.size()) + " points, " +
                       std::to_string(summary.at("converged").get<std::size_t>()) + " valid, " +
                       std::to_string(summary.at("failed").get<std::size_t>()) + " failed, in " +
                       Progress::fixed(run.seconds, run.seconds < 10.0 ? 2 : 1) + " s";
    if (run.resumed) line += " (" + std::to_string(run.resumed) + " resumed from the checkpoint)";
    summary_line(o.quiet, line + "; wrote " + output + " and " + csv);
    return kExitOk;
}

}  // namespace

Command add_sweep(CLI::App& parent) {
    auto o = std::make_shared<SweepCliOptions>();
    CLI::App* app = parent.add_subcommand(
        "sweep", "Evaluate every point of a sweep study in parallel and write its result grid (JSON and CSV).");
    app->add_option("STUDY", o->study_file,
                    "Sweep study file: {\"name\", \"axes\", \"method\"? (default orbit), \"base\"?, \"links\"?, "
                    "\"warm_start\"?, \"description\"?} (docs/formats.md, Sweep studies).")
        ->type_name("STUDY.json")
        ->required();
    add_threads_option(*app, o->threads);
    add_output_option(*app, o->output,
                      "Result grid file (default NAME.grid.json in the current directory, NAME from the study). "
                      "The CSV goes beside it (x.json -> x.csv), the checkpoint to OUTPUT.checkpoint");
    app->add_flag("--resume", o->resume,
                  "Continue an interrupted sweep from its checkpoint: only the missing points are evaluated, and "
                  "the grid is the one an uninterrupted run writes.");
    add_quiet_flag(*app, o->quiet);
    app->footer(
        "The grid is {\"kite_version\", \"study\", \"points\": [{\"parameters\", \"status\", \"message\"?, "
        "\"metrics\"}],\n\"summary\"}, the points in the order the axes define (first axis slowest), the same on "
        "any number\nof threads. Each finished point is appended to the checkpoint; the grid and CSV are written "
        "whole\nat the end and the checkpoint is removed. A failed point keeps its status and message and the\n"
        "sweep goes on. With the study's \"warm_start\" (default true) each point starts from the orbit of\n"
        "the one before it along the last axis, in chains of up to 8 points fixed by the study.\n"
        "Exit status: 0 the grid was written (failed points included); 2 bad input (nothing is written);\n"
        "130 or 143 stopped by SIGINT or SIGTERM (the checkpoint is kept: finish with --resume); 1 internal error.");
    return {app, [o] { return run_sweep_command(*o); }};
}

}  // namespace kite::cli

