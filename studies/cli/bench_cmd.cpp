// `kite bench`: benchmarks that print (they are not tests), all in this file. `kite bench
// orbit` (also plain `kite bench`) times the three ways to a steady state on the baseline
// and on design points drawn from the ranges of the paper's figures, and measures each
// one's error in Cp against a tight reference. `kite bench sweep` measures the sweep
// engine's points per second on one and two threads, cold and with warm starts.
#include "command.hpp"

#include "kite/batch.hpp"
#include "kite/params.hpp"
#include "kite/simulate.hpp"
#include "kite/sweep.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace kite::cli {

namespace {

struct OrbitBenchOptions {
    int points = 20;
    std::uint64_t seed = 2010;
    int reps = 3;
    double reference_dt = 1e-4;
    double reference_rtol = 1e-12;
    int threads = 0;  // for the reference only; 0: one per core
    std::vector<std::string> sets;  // applied to every point (the reference keeps its own solver)
    bool quiet = false;  // the bench writes its report on stdout; nothing goes to stderr but errors
};

// A design point: a name for the table and its parameters.
struct Point {
    std::string name;
    Params p;
};

// One uniform draw in [0, 1) from 53 random bits: the same on every platform, unlike
// std::uniform_real_distribution, so a seed names the same points everywhere.
double uniform(std::mt19937_64& gen) { return static_cast<double>(gen() >> 11) * 0x1.0p-53; }

// The ranges of the paper's figures: V0 (Figs. 6, 7), WLOAD (Figs. 7, 9: W* about 0.03
// to 0.09 at V0 = 6 m/s), AK with WK scaled in proportion (Fig. 8), WCTR (Fig. 10),
// alpha_L0 (Fig. 11), AR (Fig. 12). Every parameter is drawn for every point.
std::vector<Point> bench_points(int n, std::uint64_t seed, const std::vector<std::string>& sets) {
    std::vector<Point> out;
    Params base;
    for (const auto& a : sets) apply_assignment(base, a);
    finalize(base, "baseline");
    out.push_back({"baseline", base});
    std::mt19937_64 gen(seed);
    for (int i = 0; i < n; ++i) {
        Params p;
        const auto draw = [&](const char* name, double lo, double hi) {
            const double v = lo + (hi - lo) * uniform(gen);
            set_user(p, name, v, "bench");
            return v;
        };
        draw("V0", 5.0, 7.0);
        draw("WLOAD", 40.0, 140.0);
        const double AK = draw("AK", 15.0, 35.0);
        set_user(p, "WK", 55.0 * AK / 25.0, "bench");
        draw("WCTR", 200.0, 400.0);
        draw("alpha_L0", -8.0, 0.0);
        draw("AR", 3.0, 6.0);
        for (const auto& a : sets) apply_assignment(p, a);
        finalize(p, "bench point");
        out.push_back({"p" + std::to_string(i + 1), p});
    }
    return out;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Timed {
    Result result;
    double seconds = 0.0;  // best of the repetitions
};

// Best of `reps` runs: the machine may be shared, and the least disturbed run is the
// closest to the method's own cost. Each run is a complete evaluation.
template <class F>
Timed time_best(int reps, F&& run) {
    Timed t;
    t.seconds = std::numeric_limits<double>::infinity();
    for (int k = 0; k < reps; ++k) {
        const auto t0 = std::chrono::steady_clock::now();
        Result r = run();
        const double s = seconds_since(t0);
        if (s < t.seconds) t.seconds = s;
        t.result = std::move(r);
    }
    return t;
}

double median(std::vector<double> v) {
    if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string sci(double v, int digits = 2) {
    if (std::isinf(v)) return "inf";
    if (std::isnan(v)) return "-";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*e", digits, v);
    return buf;
}

std::string fixed(double v, int digits) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", digits, v);
    return buf;
}

// The reference of each point: fixed-step RK4 at reference_dt with located events,
// marched until the orbit agrees to reference_rtol. Computed in parallel (each point
// writes its own slot); it is not timed.
std::vector<Result> references(const std::vector<Point>& points, const OrbitBenchOptions& o) {
    std::vector<Result> ref(points.size());
    const auto t_ref = std::chrono::steady_clock::now();
    for_each_slot(points.size(), o.threads, [&](std::size_t i) {
        Params p = points[i].p;
        p.integrator = static_cast<double>(IntegratorKind::rk4);
        p.dt = o.reference_dt;
        p.orbit_rtol = o.reference_rtol;
        p.t_max = 5000.0;   // the references converge within about 800 s
        p.max_steps = 1e9;  // the march to 1e-12 takes far more steps than an evaluation's default budget
        ref[i] = simulate(p, Method::converged);
    });
    std::printf("reference: rk4, dt = %g s, located events, marched until the orbit agrees to %g (%.0f s wall)\n\n",
                o.reference_dt, o.reference_rtol, seconds_since(t_ref));
    return ref;
}

constexpr Method kBenchMethods[] = {Method::paper, Method::converged, Method::orbit};
constexpr int kNumMethods = 3;

// Each method's timed runs, point by point, the methods one after the other, so that a
// change in the shared machine's load falls on all three alike rather than on one
// method's whole pass.
std::array<std::vector<Timed>, kNumMethods> time_methods(const std::vector<Point>& points, int reps) {
    std::array<std::vector<Timed>, kNumMethods> runs;
    for (auto& r : runs) r.resize(points.size());
    for (std::size_t i = 0; i < points.size(); ++i)
        for (int k = 0; k < kNumMethods; ++k)
            runs[k][i] = time_best(kBenchMethods[k] == Method::converged ? std::min(reps, 2) : reps,
                                   [&] { return simulate(points[i].p, kBenchMethods[k]); });
    return runs;
}

// Relative Cp error of r against the reference rr: NaN where the reference failed,
// infinite where r did.
double cp_error(const Result& r, const Result& rr) {
    if (!is_success(rr.status)) return std::numeric_limits<double>::quiet_NaN();
    if (!is_success(r.status)) return std::numeric_limits<double>::infinity();
    const double c = *r.metrics.get("cp"), cr = *rr.metrics.get("cp");
    return std::abs(c - cr) / std::abs(cr);
}

// What the per-method table summarises: errors where the reference converged, times and
// right-hand sides of the successful runs, and failures.
struct MethodStats {
    std::vector<double> err, ms, rhs;
    std::vector<double> periods;  // orbit: right-hand sides over a period's worth (periods_of)
    int failed = 0;
};

// An orbit evaluation's cost in periods: its right-hand sides over those of one cycle of
// its orbit at ode_rtol (return_map_cost). NaN when it has no orbit.
double periods_of(const Params& p, const Result& r) {
    OrbitSeed seed;
    const Result again = simulate(p, Method::orbit, nullptr, nullptr, &seed);
    if (!seed.valid() || !is_success(again.status)) return std::numeric_limits<double>::quiet_NaN();
    const auto cycle = return_map_cost(p, seed);
    const auto rhs = r.metrics.get("rhs_evaluations");
    if (!cycle || *cycle <= 0 || !rhs) return std::numeric_limits<double>::quiet_NaN();
    return *rhs / static_cast<double>(*cycle);
}

// The per-point table; returns the per-method figures and the number of references that
// converged.
int point_table(const std::vector<Point>& points, const std::vector<Result>& ref,
                const std::array<std::vector<Timed>, kNumMethods>& runs, std::array<MethodStats, kNumMethods>& st) {
    std::printf("%-9s %-10s %11s | %-9s %9s | %-9s %9s | %-9s %9s %5s %7s\n", "point", "ref status", "ref cp", "paper",
                "ms", "converged", "ms", "orbit", "ms", "iter", "periods");
    int ref_ok = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
        const bool ok = is_success(ref[i].status);
        ref_ok += ok;
        std::printf("%-9s %-10s %11s", points[i].name.c_str(), std::string(status_name(ref[i].status)).substr(0, 10).c_str(),
                    ok ? fixed(*ref[i].metrics.get("cp"), 7).c_str() : "-");
        for (int k = 0; k < kNumMethods; ++k) {
            const Timed& t = runs[k][i];
            const bool success = is_success(t.result.status);
            const double e = cp_error(t.result, ref[i]);
            if (ok) {
                st[k].err.push_back(e);
                st[k].failed += !success;
            }
            if (success) {
                st[k].ms.push_back(1e3 * t.seconds);
                st[k].rhs.push_back(t.result.metrics.get("rhs_evaluations").value_or(0.0));
                if (kBenchMethods[k] == Method::orbit) st[k].periods.push_back(periods_of(points[i].p, t.result));
            }
            const std::string cell = success ? sci(e, 1) : std::string(status_name(t.result.status));
            std::printf(" | %-9s %9s", cell.substr(0, 9).c_str(), fixed(1e3 * t.seconds, 3).c_str());
        }
        const auto it = runs[2][i].result.metrics.get("orbit_iterations");
        const bool orbit_ok = is_success(runs[2][i].result.status);
        std::printf(" %5s %7s\n", it ? std::to_string(static_cast<int>(*it)).c_str() : "-",
                    orbit_ok && !st[2].periods.empty() && std::isfinite(st[2].periods.back())
                        ? fixed(st[2].periods.back(), 2).c_str()
                        : "-");
    }
    std::printf("(cells: relative Cp error against the reference, or the status; ms per evaluation; periods: the\n"
                "orbit method's right-hand sides over those of one cycle of its orbit)\n\n");
    return ref_ok;
}

// The per-method table and the ratios between methods; returns the median times (ms)
// and the worst errors.
struct Medians {
    std::array<double, kNumMethods> ms{}, worst{};
};
Medians method_table(const std::array<MethodStats, kNumMethods>& st, int ref_ok, std::size_t n) {
    Medians md;
    std::array<double, kNumMethods> med_rhs{};
    std::printf("%-10s %12s %12s %14s %14s %9s %12s\n", "method", "median ms", "evals/s", "worst |dCp|/Cp",
                "median |dCp|/Cp", "failures", "median rhs");
    for (int k = 0; k < kNumMethods; ++k) {
        md.ms[k] = median(st[k].ms);
        med_rhs[k] = median(st[k].rhs);
        md.worst[k] = st[k].err.empty() ? std::numeric_limits<double>::quiet_NaN()
                                        : *std::max_element(st[k].err.begin(), st[k].err.end());
        std::printf("%-10s %12s %12s %14s %14s %9d %12s\n", std::string(method_name(kBenchMethods[k])).c_str(),
                    fixed(md.ms[k], 3).c_str(), fixed(1e3 / md.ms[k], 1).c_str(), sci(md.worst[k]).c_str(),
                    sci(median(st[k].err)).c_str(), st[k].failed, fixed(med_rhs[k], 0).c_str());
    }
    std::printf("ratios of median time: paper/orbit %.1f, converged/orbit %.1f, converged/paper %.1f\n",
                md.ms[0] / md.ms[2], md.ms[1] / md.ms[2], md.ms[1] / md.ms[0]);
    // Right-hand sides per evaluation: the same on every machine. The ratios of time
    // follow them, less the adaptive step's own work (error estimate, step control,
    // dense output, Newton's linear algebra).
    std::printf("ratios of median right-hand sides (rhs_evaluations, the same on any machine): paper/orbit %.1f, "
                "converged/orbit %.1f\n",
                med_rhs[0] / med_rhs[2], med_rhs[1] / med_rhs[2]);
    std::vector<double> periods;
    for (const double v : st[2].periods)
        if (std::isfinite(v)) periods.push_back(v);
    std::printf("orbit: median %.2f periods' worth of right-hand sides per evaluation (cold; a period's worth: one cycle "
                "of its orbit at ode_rtol)\n",
                median(periods));
    std::printf("(errors over the %d of %zu points whose reference converged; a failure counts as an infinite error)\n\n",
                ref_ok, n);
    return md;
}

// Orbit evaluations per second of `base` over at least 0.5 s and 10 runs, from `warm`
// if given; the last run's result into `last`.
double throughput(const Params& base, const OrbitSeed* warm, Result& last) {
    int count = 0;
    const auto t0 = std::chrono::steady_clock::now();
    double s = 0.0;
    do {
        last = simulate(base, Method::orbit, nullptr, warm, nullptr);
        ++count;
        s = seconds_since(t0);
    } while (s < 0.5 || count < 10);
    return count / s;
}

// The baseline's throughput, cold and warm. The warm start takes the seed of a
// neighbouring design, WLOAD 81 N instead of 80 N: one step of a load sweep. Returns
// the two rates.
// The orbit of `base` with WLOAD set to `load`, as a seed.
OrbitSeed orbit_at_load(const Params& base, double load) {
    Params neighbour = base;
    set_user(neighbour, "WLOAD", load, "bench");
    finalize(neighbour, "bench");
    OrbitSeed seed;
    (void)simulate(neighbour, Method::orbit, nullptr, nullptr, &seed);
    return seed;
}

std::array<double, 2> baseline_throughput(const Params& base, const Result& ref) {
    const OrbitSeed seed = orbit_at_load(base, 81.0);
    // Along a chain of a 1 N load sweep coming down to 80 N, the engine seeds the point
    // with the orbit predicted from its three predecessors' (predict_seed).
    const std::array<OrbitSeed, 3> chain{orbit_at_load(base, 83.0), orbit_at_load(base, 82.0), seed};
    const std::array<double, 3> loads{83.0, 82.0, 81.0};
    const OrbitSeed predicted = predict_seed(chain, loads, 80.0);
    Result cold_r, warm_r, chain_r;
    const double cold_rate = throughput(base, nullptr, cold_r);
    const double warm_rate = throughput(base, seed.valid() ? &seed : nullptr, warm_r);
    const double chain_rate = throughput(base, predicted.valid() ? &predicted : nullptr, chain_r);
    const auto line = [&](const char* what, double rate, const Result& r) {
        std::printf("  %s: %.0f evals/s (%.3f ms each, %.0f right-hand sides, %.2f periods' worth), |dCp|/Cp %s, %d "
                    "Newton iterations\n",
                    what, rate, 1e3 / rate, r.metrics.get("rhs_evaluations").value_or(-1), periods_of(base, r),
                    sci(cp_error(r, ref)).c_str(), static_cast<int>(r.metrics.get("orbit_iterations").value_or(-1)));
    };
    std::printf("baseline, orbit method, one thread, evaluations per second over 0.5 s:\n");
    line("cold", cold_rate, cold_r);
    line("warm, seeded from the orbit of WLOAD = 81 N", warm_rate, warm_r);
    line("warm along a chain, seeded by the prediction from WLOAD = 83, 82 and 81 N", chain_rate, chain_r);
    std::printf("\n");
    return {cold_rate, warm_rate};
}

// The elastic tether's cost on the baseline against the rigid tether's: orbit
// evaluations, one thread, at a real line's stiffness and two stiff ones (the line's
// axial mode is stiff: its period falls as 1/sqrt(EA), and the explicit integrator's step
// with it); cold (from the rigid tether's orbit), and warm from the elastic orbit of
// WLOAD = 81 N.
void elastic_baseline(const Params& base, double rigid_rate, const Result& rigid) {
    const double rigid_rhs = rigid.metrics.get("rhs_evaluations").value_or(1.0);
    std::printf("elastic tether, baseline, orbit method, one thread, against the rigid tether's cold %.3f ms "
                "(%.0f right-hand sides):\n",
                1e3 / rigid_rate, rigid_rhs);
    const auto nan = std::numeric_limits<double>::quiet_NaN();
    for (const double EA : {3e5, 1e7, 1e8}) {
        Params p = base;
        set_user(p, "tether_EA", EA, "bench");
        finalize(p, "bench");
        Result r, w;
        const double rate = throughput(p, nullptr, r);
        const OrbitSeed seed = orbit_at_load(p, 81.0);
        const double warm_rate = throughput(p, seed.valid() ? &seed : nullptr, w);
        const double rhs = r.metrics.get("rhs_evaluations").value_or(-1);
        const double warm_rhs = w.metrics.get("rhs_evaluations").value_or(-1);
        std::printf("  tether_EA = %.0e N: %-10s %.3f ms each (%.1fx), %.0f right-hand sides (%.1fx, %.2f periods' "
                    "worth), slack %s s per cycle, cp %s\n",
                    EA, std::string(status_name(r.status)).c_str(), 1e3 / rate, rigid_rate / rate, rhs,
                    rhs / rigid_rhs, periods_of(p, r), fixed(r.metrics.get("slack_s").value_or(nan), 3).c_str(),
                    fixed(r.metrics.get("cp").value_or(nan), 5).c_str());
        std::printf("    warm from the orbit of WLOAD = 81 N: %.3f ms each (%.1fx), %.0f right-hand sides (%.1fx, %.2f "
                    "periods' worth), |dCp|/Cp against cold %s\n",
                    1e3 / warm_rate, rigid_rate / warm_rate, warm_rhs, warm_rhs / rigid_rhs, periods_of(p, w),
                    sci(std::abs(w.metrics.get("cp").value_or(nan) / r.metrics.get("cp").value_or(nan) - 1.0)).c_str());
    }
    std::printf("\n");
}

int run_orbit_bench(const OrbitBenchOptions& o) {
    const std::vector<Point> points = bench_points(o.points, o.seed, o.sets);
    std::printf("kite bench orbit: the baseline and %d design points drawn with seed %llu from the ranges of the\n"
                "paper's figures (V0 5-7 m/s, WLOAD 40-140 N, AK 15-35 m^2 with WK = 2.2 N/m^2 AK, WCTR 200-400 N,\n"
                "alpha_L0 -8-0 deg, AR 3-6). Times are per converged evaluation on one thread, best of %d runs,\n"
                "cold (no warm start) unless marked warm.\n\n",
                o.points, static_cast<unsigned long long>(o.seed), o.reps);
    std::fflush(stdout);
    const std::vector<Result> ref = references(points, o);
    const auto runs = time_methods(points, o.reps);
    std::array<MethodStats, kNumMethods> st;
    const int ref_ok = point_table(points, ref, runs, st);
    const Medians md = method_table(st, ref_ok, points.size());
    const auto rate = baseline_throughput(points[0].p, ref[0]);
    if (!(points[0].p.tether_EA > 0.0)) {
        Result rigid;
        const double rigid_rate = throughput(points[0].p, nullptr, rigid);
        elastic_baseline(points[0].p, rigid_rate, rigid);
    }
    std::printf("summary: orbit is %.1fx faster than paper (median, cold), worst relative Cp error %s over %d points "
                "(paper %s); baseline %.0f evals/s cold, %.0f warm\n",
                md.ms[0] / md.ms[2], sci(md.worst[2]).c_str(), ref_ok, sci(md.worst[0]).c_str(), rate[0], rate[1]);
    return kExitOk;
}

// The benchmark's study: 100 points around the baseline (4 wind speeds x 25 loads).
nlohmann::ordered_json bench_study_json(const std::string& method, bool warm) {
    auto j = nlohmann::ordered_json::parse(R"({
      "name": "bench_sweep",
      "description": "kite bench sweep: 4 wind speeds x 25 loads around the baseline",
      "axes": [{"parameter": "V0", "values": [5, 5.5, 6, 6.5]},
               {"parameter": "WLOAD", "range": {"from": 40, "to": 160, "count": 25}}]})");
    j["method"] = method;
    j["warm_start"] = warm;
    return j;
}

// The grid without its timing, for comparing runs.
std::string grid_text(const Study& study, const std::vector<Params>& points, const SweepRun& run) {
    nlohmann::ordered_json g = grid_json(study, points, run);
    g["summary"].erase("seconds");
    return g.dump();
}

// Warm against cold, point by point: the same statuses, and Cp to the accuracy target.
struct WarmAgainstCold {
    std::size_t status_diff = 0, compared = 0;
    double worst = 0.0;  // largest |dCp|/Cp
};

WarmAgainstCold compare(const nlohmann::ordered_json& cold, const nlohmann::ordered_json& warm) {
    WarmAgainstCold out;
    for (std::size_t i = 0; i < cold.size(); ++i) {
        const auto& c = cold[i];
        const auto& w = warm[i];
        if (c["status"] != w["status"]) {
            ++out.status_diff;
            continue;
        }
        if (!c["metrics"].contains("cp")) continue;
        const double a = c["metrics"]["cp"].get<double>(), b = w["metrics"]["cp"].get<double>();
        out.worst = std::max(out.worst, std::abs(b - a) / std::abs(a));
        ++out.compared;
    }
    return out;
}

int run_bench_sweep(const std::string& method_text, int reps) {
    std::cout << "kite bench sweep: 100 points (4 V0 x 25 WLOAD), method " << method_text << ", " << omp_get_num_procs()
              << " cores; each point from rest (cold) and with warm-start chains of up to " << kWarmChain
              << " points (warm); the fastest of " << reps << " runs, cold and warm alternated\n";
    double best[2][2] = {{0, 0}, {0, 0}};  // [warm][threads - 1]: seconds
    double rhs[2] = {0, 0};                // [warm]: right-hand sides per point
    bool identical = true;
    nlohmann::ordered_json grids[2];
    std::string first[2];
    Study studies[2] = {parse_study(bench_study_json(method_text, false), "kite bench sweep"),
                        parse_study(bench_study_json(method_text, true), "kite bench sweep")};
    const std::vector<Params> points = expand(studies[0]);
    for (int rep = 0; rep < reps; ++rep)
        for (const bool warm : {false, true})
            for (const int threads : {1, 2}) {
                const Study& study = studies[warm];
                SweepOptions so;
                so.threads = threads;
                const SweepRun run = run_sweep(study, points, so);
                const std::string text = grid_text(study, points, run);
                if (first[warm].empty()) first[warm] = text;
                identical = identical && text == first[warm];
                double& b = best[warm][threads - 1];
                if (rep == 0 || run.seconds < b) b = run.seconds;
                if (rep == 0 && threads == 2) {
                    grids[warm] = grid_json(study, points, run)["points"];
                    double total = 0.0;
                    for (const auto& pt : grids[warm])
                        if (pt["metrics"].contains("rhs_evaluations")) total += pt["metrics"]["rhs_evaluations"].get<double>();
                    rhs[warm] = total / static_cast<double>(points.size());
                }
            }
    double rate[2][2];
    std::cout << "start  threads  seconds  points/s  rhs/point\n";
    for (const bool warm : {false, true})
        for (const int threads : {1, 2}) {
            rate[warm][threads - 1] = static_cast<double>(points.size()) / best[warm][threads - 1];
            std::printf("%-7s%-9d%-9s%-10s%s\n", warm ? "warm" : "cold", threads, fixed(best[warm][threads - 1], 3).c_str(),
                        fixed(rate[warm][threads - 1], 1).c_str(), fixed(rhs[warm], 0).c_str());
        }
    const WarmAgainstCold cmp = compare(grids[0], grids[1]);
    std::ostringstream err;
    err.precision(2);
    err << std::scientific << cmp.worst;
    std::cout << "speed-up with 2 threads: cold " << fixed(rate[0][1] / rate[0][0], 2) << ", warm "
              << fixed(rate[1][1] / rate[1][0], 2) << " (target >= 1.8); grids identical on 1 and 2 threads: "
              << (identical ? "yes" : "NO") << '\n';
    std::cout << "warm starts: " << fixed(rate[1][1] / rate[0][1], 2) << "x the points/s of cold on 2 threads ("
              << fixed(rate[1][0] / rate[0][0], 2) << "x on 1); statuses that differ: " << cmp.status_diff
              << "; worst |dCp|/Cp against cold over " << cmp.compared << " points: " << err.str()
              << " (target <= 1e-6)\n";
    return identical ? kExitOk : kExitInternal;
}

Command add_bench_sweep(CLI::App& bench) {
    struct Options {
        std::string method = "orbit";
        int reps = 3;
        bool quiet = false;  // the report goes to stdout; nothing goes to stderr but errors
    };
    auto o = std::make_shared<Options>();
    CLI::App* app = bench.add_subcommand(
        "sweep", "Points per second of the sweep engine on one and on two threads (100 points), from rest and with "
        "warm starts, the ratios, and the warm grid's largest Cp difference from the cold one.");
    app->add_option("--method", o->method, "Evaluation method of the benchmark's points.")->capture_default_str();
    app->add_option("--reps", o->reps, "Runs of each configuration, cold and warm alternated; the fastest counts.")
        ->check(CLI::Range(1, 100))
        ->capture_default_str();
    add_quiet_flag(*app, o->quiet);
    return {app, [o] { return run_bench_sweep(o->method, o->reps); }};
}

}  // namespace

static void add_orbit_options(CLI::App& app, OrbitBenchOptions& o) {
    app.add_option("--points", o.points, "Number of drawn design points (besides the baseline).")
        ->check(CLI::Range(0, 1000))
        ->capture_default_str();
    app.add_option("--seed", o.seed, "Seed of the design-point draw.")->capture_default_str();
    app.add_option("--reps", o.reps, "Runs per method and point; the fastest counts.")
        ->check(CLI::Range(1, 100))
        ->capture_default_str();
    app.add_option("--reference-dt", o.reference_dt, "RK4 step of the reference, s.")
        ->check(CLI::Range(1e-6, 0.01))
        ->capture_default_str();
    app.add_option("--reference-rtol", o.reference_rtol, "Orbit tolerance of the reference.")
        ->check(CLI::Range(1e-14, 1e-6))
        ->capture_default_str();
    app.add_option("--set", o.sets,
                     "Set a parameter on every point, NAME=VALUE (for example a solver setting such as "
                     "ode_rtol=1e-7); the reference keeps its own integrator, dt and orbit tolerance.")
        ->type_name("NAME=VALUE")
        ->allow_extra_args(false)
        ->take_all();
    add_threads_option(app, o.threads, "for the reference computation only (timings use one thread)");
    add_quiet_flag(app, o.quiet);
}

Command add_bench(CLI::App& parent) {
    CLI::App* bench = parent.add_subcommand(
        "bench", "Benchmarks that print timings and errors (not tests): 'kite bench orbit' (plain 'kite bench' runs it) "
        "and 'kite bench sweep'.");
    bench->require_subcommand(0, 1);

    auto o = std::make_shared<OrbitBenchOptions>();
    CLI::App* orbit = bench->add_subcommand(
        "orbit",
        "Time the paper, converged and orbit methods on the baseline and on design points drawn from the "
        "paper's figures, with each one's Cp error against a fixed-step RK4 reference (dt = 1e-4 s, orbit "
        "agreed to 1e-12), the ratios between methods, and the baseline's evaluations per second cold and warm.");
    // On `bench` too, so that plain `kite bench --points 5` runs the orbit benchmark.
    add_orbit_options(*orbit, *o);
    add_orbit_options(*bench, *o);

    // The nested benchmarks: the one chosen runs; none chosen runs `orbit`.
    auto nested = std::make_shared<std::vector<Command>>();
    nested->push_back({orbit, [o] { return run_orbit_bench(*o); }});
    nested->push_back(add_bench_sweep(*bench));
    return {bench, [nested] {
                for (const auto& b : *nested)
                    if (b.app->parsed()) return b.run();
                return nested->front().run();
            }};
}

}  // namespace kite::cli
