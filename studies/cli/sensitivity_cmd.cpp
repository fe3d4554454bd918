// `kite sensitivity`: first-order and total Sobol' indices of a study's metrics from its
// Saltelli design, evaluated on the sweep engine (checkpoint, resume, MPI) or read from
// the grid of an earlier sweep or merge.
#include "command.hpp"
#include "progress.hpp"
#include "study_run.hpp"

#include "kite/io.hpp"
#include "kite/sensitivity.hpp"
#include "kite/shard.hpp"
#include "kite/sweep.hpp"

#include <cstdio>
#include <memory>
#include <string>

namespace kite::cli {

namespace {

struct SensitivityCliOptions {
    std::string study_file;
    int threads = 0;
    std::string output;
    std::string grid;
    std::string from_grid;
    bool resume = false;
    bool quiet = false;
};

int sensitivity_study(const MpiSession& mpi, const SensitivityCliOptions& o) {
    const bool coordinator = !mpi.active() || mpi.rank() == 0;
    const Study study = load_study(o.study_file);
    check_sensitivity_study(study);
    const std::vector<Params> points = expand(study);
    const std::string output = o.output.empty() ? study.name + ".sensitivity.json" : o.output;
    std::unique_ptr<AtomicFile> out_file, out_csv, grid_file, grid_csv_file;
    if (coordinator) {
        out_file = std::make_unique<AtomicFile>(output);
        out_csv = std::make_unique<AtomicFile>(csv_path(output));
    }
    SweepRun run;
    std::string how;
    if (!o.from_grid.empty()) {
        if (mpi.active() && mpi.size() > 1)
            throw InputError("--from-grid: reading a grid needs no MPI ranks; run it without mpirun");
        run = read_grid(study, points, o.from_grid);
        how = "from " + o.from_grid;
    } else {
        const std::string grid = o.grid.empty() ? study.name + ".grid.json" : o.grid;
        if (coordinator) {
            grid_file = std::make_unique<AtomicFile>(grid);
            grid_csv_file = std::make_unique<AtomicFile>(csv_path(grid));
        }
        SweepOptions so;
        so.threads = o.threads;
        so.checkpoint = checkpoint_path(grid);
        so.resume = o.resume;
        const StudyRun r = run_study(mpi, study, points, so, "kite sensitivity " + study.name, "kite sensitivity",
                                     o.quiet);
        if (!coordinator || r.stopped) return r.exit_status;
        run = r.run;
        grid_file->commit(grid_json(study, points, run).dump(2) + "\n");
        grid_csv_file->commit(grid_csv(study, points, run));
        std::remove(so.checkpoint.c_str());
        how = "in " + Progress::fixed(run.seconds, run.seconds < 10.0 ? 2 : 1) + " s" + mpi_summary(mpi, r) +
              "; wrote " + grid + " and " + csv_path(grid);
    }
    const SensitivityResult result = sensitivity(study, run);
    out_file->commit(sensitivity_json(study, result).dump(2) + "\n");
    out_csv->commit(sensitivity_csv(result));
    std::string dropped;
    for (const auto& m : result.metrics)
        if (m.dropped) dropped += " " + m.metric + ": " + std::to_string(m.dropped) + " base rows left out;";
    summary_line(o.quiet, "kite sensitivity " + study.name + ": " + std::to_string(points.size()) + " evaluations, " +
                              std::to_string(result.failed) + " failed, " + how + ";" + dropped + " wrote " + output +
                              " and " + csv_path(output));
    return kExitOk;
}

int run_sensitivity_command(const SensitivityCliOptions& o) {
    check_mpi_launch();
    const MpiSession mpi;  // MPI_Init only under an MPI launcher
    try {
        return sensitivity_study(mpi, o);
    } catch (const InputError&) {
        if (mpi.active() && mpi.rank() != 0) return kExitBadInput;  // rank 0 reports it
        throw;
    }
}

}  // namespace

Command add_sensitivity(CLI::App& parent) {
    auto o = std::make_shared<SensitivityCliOptions>();
    CLI::App* app = parent.add_subcommand(
        "sensitivity", "First-order and total Sobol' indices of a study's metrics (Saltelli design, bootstrap "
                       "intervals), as JSON and CSV.");
    app->add_option("STUDY", o->study_file,
                    "Sensitivity study: a sweep study whose one axis is a \"saltelli\" sample, with optional "
                    "\"sensitivity\": {\"metrics\", \"bootstrap\", \"confidence\", \"seed\"} (docs/formats.md, "
                    "Sensitivity studies).")
        ->type_name("STUDY.json")
        ->required();
    add_threads_option(*app, o->threads);
    add_output_option(*app, o->output,
                      "Indices file (default NAME.sensitivity.json in the current directory); the CSV goes beside it");
    app->add_option("--grid", o->grid,
                    "Where the sweep of the design's points goes (default NAME.grid.json), with its CSV and, while "
                    "it runs, its checkpoint GRID.checkpoint.")
        ->type_name("GRID.json");
    app->add_option("--from-grid", o->from_grid,
                    "Compute the indices from this complete grid of the study (from 'kite sweep', 'kite merge' of "
                    "its shards, or an MPI run) instead of evaluating the points.")
        ->type_name("GRID.json");
    app->add_flag("--resume", o->resume, "Continue an interrupted evaluation of the points from its checkpoint.");
    add_quiet_flag(*app, o->quiet);
    app->footer(
        "S_i (first order, Saltelli 2010) and ST_i (total, Jansen 1999) of each parameter of the sample, with\n"
        "percentile bootstrap intervals over the base rows. A base row with a point that lacks the metric\n"
        "(a failed design) is left out and counted. Draw them: studies/plot_sensitivity.py FILE.json.\n"
        "Shards: 'kite sweep STUDY --shard K/N' for every K, 'kite merge', then --from-grid.\n"
        "Exit status: 0 written; 2 bad input (nothing is written); 130 or 143 stopped by a signal\n"
        "(finish with --resume); 1 internal error.");
    return {app, [o] { return run_sensitivity_command(*o); }};
}

}  // namespace kite::cli
