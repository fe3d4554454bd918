// Sweeps over MPI ranks (Open MPI): `mpirun -n N kite sweep STUDY.json`.
//
// Rank 0 coordinates: it hands out the pending warm-start chains in batches as the ranks
// ask for them (larger batches first, smaller towards the end), evaluates chains itself on
// a thread of its own, takes every finished point into the checkpoint as the
// single-process run does, and writes the grid. Every other rank asks for chains,
// evaluates them on its OpenMP threads and sends back the points' checkpoint lines. The
// lines are the ones a single process writes, so the grid and the checkpoint are the
// single-process ones: an interrupted MPI run resumes with or without MPI.
//
// MPI is initialised only by MpiSession, and only when the process was started by an MPI
// launcher (launched_by_mpi()), so the other commands and the tests never pay for it.
#pragma once

#include "kite/sweep.hpp"

#include <cstddef>
#include <string>
#include <vector>

namespace kite {

// Whether this kite was built with MPI.
bool built_with_mpi();
// Whether an MPI launcher started this process with more than one rank or with MPI's
// environment (OMPI_COMM_WORLD_SIZE, PMIX_RANK or PMI_RANK is set).
bool launched_by_mpi();

// MPI_Init_thread (MPI_THREAD_FUNNELED) when launched_by_mpi(), MPI_Finalize at the end.
class MpiSession {
public:
    MpiSession();
    ~MpiSession();
    MpiSession(const MpiSession&) = delete;
    MpiSession& operator=(const MpiSession&) = delete;
    bool active() const { return active_; }
    int rank() const { return rank_; }
    int size() const { return size_; }

private:
    bool active_ = false;
    int rank_ = 0, size_ = 1;
};

// What the coordinating rank measured.
struct MpiStats {
    int ranks = 1;
    std::vector<std::size_t> points;  // evaluated by each rank
    std::size_t messages = 0;         // results received from the other ranks
    double busy_seconds = 0.0;        // CPU time of the coordinator's main thread receiving, writing, replying
};

// Runs the sweep (or its shard) over the session's ranks; the options are run_sweep's.
// On rank 0 it returns the run as run_sweep does; on the others a run with no results.
// Throws InputError as run_sweep does (rank 0 first tells the other ranks to stop).
SweepRun run_sweep_mpi(const MpiSession& mpi, const Study& s, const std::vector<Params>& points,
                       const SweepOptions& o, MpiStats* stats = nullptr);

}  // namespace kite
