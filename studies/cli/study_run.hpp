// What `kite sweep` and `kite sensitivity` share: running a study on the sweep engine in
// this process or over MPI ranks, with a checkpoint, a progress line and the stop signals.
#pragma once

#include "kite/mpi.hpp"
#include "kite/sweep.hpp"

#include <string>
#include <vector>

namespace kite::cli {

struct StudyRun {
    SweepRun run;
    MpiStats stats;
    bool stopped = false;   // stopped by a signal before every point was done
    int exit_status = 0;    // 128 + the signal when stopped
};

// Runs the study's points (or one shard's) with a checkpoint at `checkpoint`, a progress
// line labelled `label` unless quiet, SIGINT and SIGTERM stopping it cleanly. Over MPI
// when `mpi` is active. A stopped run prints on rank 0 how many points are saved and how
// to finish (the same command with --resume).
StudyRun run_study(const MpiSession& mpi, const Study& study, const std::vector<Params>& points,
                   SweepOptions so, const std::string& label, const std::string& command, bool quiet);

// Refuses (InputError) an MPI launch of a kite built without MPI: every rank would run the
// whole study into the same files.
void check_mpi_launch();

// " over 3 MPI ranks (points by rank: 300, 290, 221; coordinator busy 0.4 % of the time)".
std::string mpi_summary(const MpiSession& mpi, const StudyRun& r);

}  // namespace kite::cli
