#include "study_run.hpp"

#include "progress.hpp"

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <iostream>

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

}  // namespace

void check_mpi_launch() {
    if (built_with_mpi() || !launched_by_mpi()) return;
    const char* size = std::getenv("OMPI_COMM_WORLD_SIZE");
    if (size && std::atoi(size) > 1)
        throw InputError("this kite was built without MPI, so under mpirun each of the " + std::string(size) +
                         " ranks would run the whole study into the same files; build with Open MPI "
                         "(libopenmpi-dev) or use --shard K/N");
}

StudyRun run_study(const MpiSession& mpi, const Study& study, const std::vector<Params>& points, SweepOptions so,
                   const std::string& label, const std::string& command, bool quiet) {
    const bool coordinator = !mpi.active() || mpi.rank() == 0;
    Progress progress(label, quiet || !coordinator);
    so.cancel = &g_cancel;
    so.progress = [&](std::size_t done, std::size_t total) { progress.count(done, total, "points"); };
    g_stop_signal = 0;
    g_cancel = false;
    StudyRun out;
    {
        const StopSignals signals;
        out.run = run_sweep_mpi(mpi, study, points, so, &out.stats);
    }
    progress.finish();
    if (!coordinator) {
        out.stopped = g_stop_signal.load() != 0;
        out.exit_status = out.stopped ? 128 + g_stop_signal.load() : 0;
        return out;
    }
    if (!out.run.complete) {
        const int sig = g_stop_signal.load();
        std::size_t saved = 0;
        for (const auto& r : out.run.results) saved += r.is_null() ? 0 : 1;
        std::cerr << command << ": stopped by " << (sig == SIGTERM ? "SIGTERM" : "SIGINT")
                  << (mpi.active() ? " (mpirun stops every rank when one of them fails or is stopped)" : "") << ": "
                  << saved << " of " << points.size() << " points are saved in " << so.checkpoint
                  << "; run the same command with --resume to finish (with or without mpirun)\n";
        out.stopped = true;
        out.exit_status = 128 + (sig != 0 ? sig : SIGINT);
    }
    return out;
}

std::string mpi_summary(const MpiSession& mpi, const StudyRun& r) {
    if (!mpi.active()) return "";
    std::string by;
    for (const auto n : r.stats.points) by += (by.empty() ? "" : ", ") + std::to_string(n);
    const double busy = r.run.seconds > 0 ? 100.0 * r.stats.busy_seconds / r.run.seconds : 0.0;
    return " over " + std::to_string(mpi.size()) + " MPI ranks (points by rank: " + by + "; coordinator busy " +
           Progress::fixed(busy, 1) + " % of the time)";
}

}  // namespace kite::cli
