// What every batch of evaluations shares, sweeps and optimisations alike: one
// evaluation with one failure policy, and one parallel loop over pre-sized slots.
//
// Determinism: the work is listed first, the outputs are pre-sized, and each task writes
// only its own slot, so the results are the same on any number of threads.
#pragma once

#include "kite/simulate.hpp"

#include <cstddef>
#include <functional>
#include <optional>
#include <string>

namespace kite {

// Status recorded for an evaluation that threw (out of memory, say).
inline constexpr const char* kInternalErrorStatus = "internal_error";

// One evaluation's outcome, whatever happened inside it.
struct PointResult {
    bool ok = false;             // a valid result: is_success(*code)
    std::optional<Status> code;  // the core's status; empty for an internal error
    std::string status;          // status_name(*code), or kInternalErrorStatus
    std::string message;
    Metrics metrics;
};

// The failure policy: runs `evaluate`; an exception inside it becomes a failed result
// with status kInternalErrorStatus and the message "the evaluation failed: WHAT", and the
// batch goes on (a sweep records the point, an optimisation an infeasible evaluation).
PointResult evaluate_guarded(const std::function<Result()>& evaluate);

// The number of worker threads for `threads`: itself, or when 0 one per core (OpenMP's
// default, which OMP_NUM_THREADS overrides).
int worker_threads(int threads);

// Runs task(k) for every k in [0, n) on worker_threads(threads) OpenMP threads, the tasks
// handed out one at a time. The caller pre-sizes its outputs and each task writes only its
// own slot. An exception escaping a task is kept (the one of the lowest k) and rethrown
// when every task has finished; the other tasks still run.
void for_each_slot(std::size_t n, int threads, const std::function<void(std::size_t)>& task);

}  // namespace kite
