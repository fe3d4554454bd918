// `kite sweep`: run a sweep study in parallel into a result grid (JSON and CSV), with a
// checkpoint that --resume continues after an interruption; one shard of it (--shard K/N)
// into a shard file for `kite merge`; over MPI ranks when mpirun started it.
#include "command.hpp"
#include "progress.hpp"
#include "study_run.hpp"

#include "kite/io.hpp"
#include "kite/shard.hpp"
#include "kite/sweep.hpp"

#include <cstdio>
#include <memory>
#include <optional>
#include <string>

namespace kite::cli {

namespace {

struct SweepCliOptions {
    std::string study_file;
    int threads = 0;
    std::string output;
    bool resume = false;
    bool quiet = false;
    std::string shard;
};

int sweep_study(const MpiSession& mpi, const SweepCliOptions& o) {
    const bool coordinator = !mpi.active() || mpi.rank() == 0;
    const Study study = load_study(o.study_file);
    const std::vector<Params> points = expand(study);
    const std::optional<Shard> shard = o.shard.empty() ? std::nullopt : std::optional(parse_shard(o.shard, "--shard"));
    const std::string output =
        !o.output.empty() ? o.output
        : shard           ? study.name + ".shard-" + std::to_string(shard->index) + "-of-" +
                      std::to_string(shard->count) + ".json"
                          : study.name + ".grid.json";
    const std::string csv = csv_path(output);
    std::unique_ptr<AtomicFile> grid_file, csv_file;  // unwritable outputs fail before any work
    if (coordinator) {
        grid_file = std::make_unique<AtomicFile>(output);
        if (!shard) csv_file = std::make_unique<AtomicFile>(csv);
    }

    SweepOptions so;
    so.threads = o.threads;
    so.checkpoint = checkpoint_path(output);
    so.resume = o.resume;
    if (shard) so.shard = *shard;
    const std::string label = "kite sweep " + study.name + (shard ? " shard " + shard->text() : "");
    const StudyRun r = run_study(mpi, study, points, so, label, "kite sweep", o.quiet);
    if (!coordinator) return r.exit_status;
    if (r.stopped) return r.exit_status;
    const SweepRun& run = r.run;
    std::string wrote;
    std::size_t count = points.size(), ok = 0, failed = 0;
    if (shard) {
        const nlohmann::ordered_json file = shard_json(study, points, run, *shard);
        grid_file->commit(file.dump(2) + "\n");
        count = file.at("summary").at("points").get<std::size_t>();
        ok = file.at("summary").at("converged").get<std::size_t>();
        failed = file.at("summary").at("failed").get<std::size_t>();
        wrote = "wrote " + output + " (merge the shards with 'kite merge')";
    } else {
        const nlohmann::ordered_json grid = grid_json(study, points, run);
        grid_file->commit(grid.dump(2) + "\n");
        csv_file->commit(grid_csv(study, points, run));
        ok = grid.at("summary").at("converged").get<std::size_t>();
        failed = grid.at("summary").at("failed").get<std::size_t>();
        wrote = "wrote " + output + " and " + csv;
    }
    std::remove(so.checkpoint.c_str());
    std::string line = label + ": " + std::to_string(count) + " points, " + std::to_string(ok) + " valid, " +
                       std::to_string(failed) + " failed, in " +
                       Progress::fixed(run.seconds, run.seconds < 10.0 ? 2 : 1) + " s" + mpi_summary(mpi, r);
    if (run.resumed) line += " (" + std::to_string(run.resumed) + " resumed from the checkpoint)";
    summary_line(o.quiet, line + "; " + wrote);
    return kExitOk;
}

int run_sweep_command(const SweepCliOptions& o) {
    check_mpi_launch();
    const MpiSession mpi;  // MPI_Init only under an MPI launcher
    try {
        return sweep_study(mpi, o);
    } catch (const InputError&) {
        if (mpi.active() && mpi.rank() != 0) return kExitBadInput;  // rank 0 reports it
        throw;
    }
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
    app->add_option("--shard", o->shard,
                    "Evaluate shard K of N only (whole warm-start chains, the shares balanced) and write a shard "
                    "file (default NAME.shard-K-of-N.json) for 'kite merge'; resumable like any sweep. For a Slurm "
                    "array: --shard $((SLURM_ARRAY_TASK_ID+1))/$SLURM_ARRAY_TASK_COUNT (docs/scaling.md).")
        ->type_name("K/N");
    add_quiet_flag(*app, o->quiet);
    app->footer(
        "The grid is {\"kite_version\", \"study\", \"points\": [{\"parameters\", \"status\", \"message\"?, "
        "\"metrics\"}],\n\"summary\"}, the points in the order the axes define (first axis slowest), the same on "
        "any number\nof threads. Each finished point is appended to the checkpoint; the grid and CSV are written "
        "whole\nat the end and the checkpoint is removed. A failed point keeps its status and message and the\n"
        "sweep goes on. With the study's \"warm_start\" (default true) each point starts from the orbit of\n"
        "the one before it along the last axis, in chains of up to 8 points fixed by the study.\n"
        "Under mpirun (a kite built with Open MPI) rank 0 hands the chains out to every rank and writes\n"
        "the grid and checkpoint; the grid is the single-process one (docs/scaling.md).\n"
        "Exit status: 0 the grid was written (failed points included); 2 bad input (nothing is written);\n"
        "130 or 143 stopped by SIGINT or SIGTERM (the checkpoint is kept: finish with --resume); 1 internal error.");
    return {app, [o] { return run_sweep_command(*o); }};
}

}  // namespace kite::cli

