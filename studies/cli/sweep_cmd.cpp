// `kite sweep`: run a sweep study in parallel into a result grid (JSON and CSV), with a
// checkpoint that --resume continues after an interruption. Also `kite bench sweep`.
#include "command.hpp"

#include "kite/io.hpp"
#include "kite/sweep.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <chrono>
#include <csignal>
#include <iomanip>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

#include <omp.h>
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

int omp_cores() { return omp_get_num_procs(); }

std::string fixed(double v, int digits) {
    std::ostringstream s;
    s.setf(std::ios::fixed);
    s.precision(digits);
    s << v;
    return s.str();
}

// A progress line on stderr, redrawn at most five times a second; only on a terminal.
class Progress {
public:
    Progress(std::string label, bool enabled) : label_(std::move(label)), on_(enabled) {}
    ~Progress() { finish(); }
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;

    void update(std::size_t done, std::size_t total) {
        if (!on_) return;
        const auto now = std::chrono::steady_clock::now();
        if (first_done_ == kUnset) {
            first_done_ = done;
            start_ = now;
        }
        if (done != total && now - last_ < std::chrono::milliseconds(200)) return;
        last_ = now;
        const double secs = std::chrono::duration<double>(now - start_).count();
        const double rate = secs > 0 ? static_cast<double>(done - first_done_) / secs : 0.0;
        std::string line = "\r" + label_ + ": " + std::to_string(done) + "/" + std::to_string(total) + " points";
        if (rate > 0) {
            line += ", " + fixed(rate, 1) + " points/s";
            if (done < total) line += ", ETA " + fixed(static_cast<double>(total - done) / rate, 0) + " s";
        }
        std::cerr << line << "   " << std::flush;
        drawn_ = true;
    }
    void finish() {
        if (drawn_) std::cerr << '\n';
        drawn_ = false;
    }

private:
    static constexpr std::size_t kUnset = static_cast<std::size_t>(-1);
    std::string label_;
    bool on_;
    bool drawn_ = false;
    std::size_t first_done_ = kUnset;
    std::chrono::steady_clock::time_point start_{}, last_{};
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
    Progress progress("kite sweep " + study.name, !o.quiet && ::isatty(STDERR_FILENO));
    so.progress = [&](std::size_t done, std::size_t total) { progress.update(done, total); };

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
    if (!o.quiet) {
        const auto& summary = grid.at("summary");
        std::cerr << "kite sweep " << study.name << ": " << points.size() << " points, "
                  << summary.at("converged").get<std::size_t>() << " valid, " << summary.at("failed").get<std::size_t>()
                  << " failed, in " << fixed(run.seconds, 1) << " s";
        if (run.resumed) std::cerr << " (" << run.resumed << " resumed from the checkpoint)";
        std::cerr << "; wrote " << output << " and " << csv << '\n';
    }
    return kExitOk;
}

}  // namespace

Command add_sweep(CLI::App& parent) {
    auto o = std::make_shared<SweepCliOptions>();
    CLI::App* app = parent.add_subcommand(
        "sweep", "Evaluate every point of a sweep study in parallel and write its result grid (JSON and CSV).");
    app->add_option("STUDY", o->study_file, "Sweep study file (README \"Sweep studies\").")
        ->type_name("STUDY.json")
        ->required();
    app->add_option("--threads", o->threads, "Worker threads; 0 (default) uses one per core.")
        ->type_name("N")
        ->check(CLI::Range(0, 1024));
    app->add_option("--output", o->output,
                    "Result grid file (default NAME.grid.json in the current directory, NAME from the study). "
                    "The CSV goes beside it (x.json -> x.csv), the checkpoint to OUTPUT.checkpoint.")
        ->type_name("FILE.json");
    app->add_flag("--resume", o->resume,
                  "Continue an interrupted sweep from its checkpoint: only the missing points are evaluated, and "
                  "the grid is the one an uninterrupted run writes.");
    app->add_flag("--quiet", o->quiet, "No progress line and no summary on stderr.");
    app->footer(
        "The grid is {\"study\", \"points\": [{\"parameters\", \"status\", \"message\"?, \"metrics\"}], \"summary\"}, "
        "points in the\norder the axes define (first axis slowest), the same on any number of threads. Each "
        "finished point\nis appended to the checkpoint; the grid and CSV are written whole at the end and the "
        "checkpoint is\nremoved. A failed point keeps its status and message and the sweep goes on. With the study's\n"
        "\"warm_start\" (default true) each point starts from the orbit of the one before it along the last axis,\n"
        "in chains of up to 8 points fixed by the study.\n"
        "Exit status: 0 the grid was written (failed points included); 2 bad input (nothing is written);\n"
        "130 or 143 stopped by SIGINT or SIGTERM (the checkpoint is kept: finish with --resume); 1 internal error.");
    return {app, [o] { return run_sweep_command(*o); }};
}

}  // namespace kite::cli

namespace kite::cli {

namespace {

// The benchmark's study: 100 points around the baseline (4 wind speeds x 25 loads).
nlohmann::ordered_json bench_study_json(const std::string& method, bool warm) {
    return nlohmann::ordered_json::parse(R"({
      "name": "bench_sweep",
      "description": "kite bench sweep: 4 wind speeds x 25 loads around the baseline",
      "method": ")" + method + R"(",
      "warm_start": )" + (warm ? "true" : "false") + R"(,
      "axes": [{"parameter": "V0", "values": [5, 5.5, 6, 6.5]},
               {"parameter": "WLOAD", "range": {"from": 40, "to": 160, "count": 25}}]})");
}

// The grid without its timing, for comparing runs.
std::string grid_text(const Study& study, const std::vector<Params>& points, const SweepRun& run) {
    nlohmann::ordered_json g = grid_json(study, points, run);
    g["summary"].erase("seconds");
    return g.dump();
}

int run_bench_sweep(const std::string& method_text) {
    std::cout << "kite bench sweep: 100 points (4 V0 x 25 WLOAD), method " << method_text << ", " << omp_cores()
              << " cores; each point from rest (cold) and with warm-start chains of up to " << kWarmChain
              << " points (warm)\n";
    std::cout << "start  threads  seconds  points/s\n";
    double rate[2][2] = {{0, 0}, {0, 0}};  // [warm][threads - 1]
    bool identical = true;
    std::vector<nlohmann::ordered_json> grids[2];
    for (const bool warm : {false, true}) {
        const Study study = parse_study(bench_study_json(method_text, warm), "kite bench sweep");
        const std::vector<Params> points = expand(study);
        std::string first;
        for (const int threads : {1, 2}) {
            SweepOptions so;
            so.threads = threads;
            const SweepRun run = run_sweep(study, points, so);
            const std::string text = grid_text(study, points, run);
            if (first.empty()) first = text;
            identical = identical && text == first;
            const double r = static_cast<double>(points.size()) / run.seconds;
            rate[warm][threads - 1] = r;
            std::cout << std::left << std::setw(7) << (warm ? "warm" : "cold") << std::setw(9) << threads
                      << std::setw(9) << fixed(run.seconds, 2) << fixed(r, 2) << '\n';
            if (threads == 2) grids[warm] = grid_json(study, points, run)["points"];
        }
    }
    // Warm against cold, point by point: the same statuses, and Cp to the accuracy target.
    std::size_t status_diff = 0, compared = 0;
    double worst = 0.0;
    for (std::size_t i = 0; i < grids[0].size(); ++i) {
        const auto& c = grids[0][i];
        const auto& w = grids[1][i];
        if (c["status"] != w["status"]) {
            ++status_diff;
            continue;
        }
        if (!c["metrics"].contains("cp")) continue;
        const double a = c["metrics"]["cp"].get<double>(), b = w["metrics"]["cp"].get<double>();
        worst = std::max(worst, std::abs(b - a) / std::abs(a));
        ++compared;
    }
    std::ostringstream err;
    err.precision(2);
    err << std::scientific << worst;
    std::cout << "speed-up with 2 threads: cold " << fixed(rate[0][1] / rate[0][0], 2) << ", warm "
              << fixed(rate[1][1] / rate[1][0], 2) << " (target >= 1.8); grids identical on 1 and 2 threads: "
              << (identical ? "yes" : "NO") << '\n';
    std::cout << "warm starts: " << fixed(rate[1][1] / rate[0][1], 2) << "x the points/s of cold on 2 threads ("
              << fixed(rate[1][0] / rate[0][0], 2) << "x on 1); statuses that differ: " << status_diff
              << "; worst |dCp|/Cp against cold over " << compared << " points: " << err.str()
              << " (target <= 1e-6)\n";
    return identical ? kExitOk : kExitInternal;
}

}  // namespace

Command add_bench_sweep(CLI::App& bench) {
    auto method = std::make_shared<std::string>("converged");
    CLI::App* app = bench.add_subcommand(
        "sweep", "Points per second of the sweep engine on one and on two threads (100 points), from rest and with "
        "warm starts, the ratios, and the warm grid's largest Cp difference from the cold one.");
    app->add_option("--method", *method, "Evaluation method of the benchmark's points.")->capture_default_str();
    return {app, [method] { return run_bench_sweep(*method); }};
}

}  // namespace kite::cli
