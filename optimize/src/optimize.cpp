// Running an optimisation study with NLopt.
//
// NLopt works in normalised coordinates u in [0, 1]^n (x = lower + u (upper - lower)), so
// tolerances and first steps are fractions of each variable's range whatever its unit.
//
// What NLopt sees (maximised):
//   - a failed evaluation (the design did not converge, left the valid range, was an
//     invalid combination, or its evaluation threw: status internal_error): -kFailedValue,
//     and every constraint violated by kFailedValue;
//   - with an algorithm that takes constraints (COBYLA, ISRES, ORIG_DIRECT, AGS): the
//     objective, and each constraint's excess (metric - bound, in units of its scale);
//   - with any other algorithm: the objective when every constraint is met, otherwise
//     minus the total excess. The objectives (cp, power_W) are never negative, so every
//     infeasible point ranks below every feasible one, and among infeasible points the
//     less violated rank higher (a path back to the feasible region).
// Whatever NLopt reports, the study's best is the best *feasible* evaluation in the
// history, judged exactly (no tolerance), so a failure or a violation can never become
// the answer.
#include "kite/optimize.hpp"

#include "kite/batch.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <map>
#include <mutex>
#include <sstream>

namespace kite::opt {

namespace {

constexpr double kFailedValue = 1e6;
// Local starts taken from the global phase's history lie at least this far apart (Euclidean,
// in the box normalised to [0, 1]^n).
constexpr double kMinStartSeparation = 0.05;

std::uint64_t splitmix64(std::uint64_t x) {
    x += 0x9E3779B97F4A7C15ULL;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
    return x ^ (x >> 31);
}

// An independent seed for each stream (0: the global phase, k + 1: local start k).
std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream) { return splitmix64(splitmix64(seed) ^ stream); }

// Uniform in [0, 1) from 53 bits, the same on every platform (std::uniform_real_distribution is not).
double unit_uniform(std::uint64_t& state) {
    state = splitmix64(state);
    return static_cast<double>(state >> 11) * 0x1.0p-53;
}

Result default_simulate(const Params& p, Method m) { return simulate(p, m); }

std::vector<double> to_x(const Study& s, const std::vector<double>& u) {
    std::vector<double> x(u.size());
    for (std::size_t i = 0; i < u.size(); ++i) {
        const auto& v = s.variables[i];
        x[i] = std::clamp(v.lower + std::clamp(u[i], 0.0, 1.0) * (v.upper - v.lower), v.lower, v.upper);
    }
    return x;
}

std::vector<double> to_u(const Study& s, const std::vector<double>& x) {
    std::vector<double> u(x.size());
    for (std::size_t i = 0; i < x.size(); ++i) {
        const auto& v = s.variables[i];
        u[i] = std::clamp((x[i] - v.lower) / (v.upper - v.lower), 0.0, 1.0);
    }
    return u;
}

std::vector<double> start_x(const Study& s) {
    std::vector<double> x;
    for (const auto& v : s.variables) x.push_back(v.start);
    return x;
}

// The objective value and constraints of an evaluated design; never throws.
void judge(const Study& s, Evaluation& e) {
    e.objective.reset();
    e.feasible = false;
    e.violation = 0.0;
    if (!e.succeeded) return;
    const auto obj = e.metrics.get(s.objective);
    if (!obj || !std::isfinite(*obj)) {
        e.succeeded = false;
        e.message = "the objective " + s.objective + " was not computed";
        return;
    }
    for (const auto& c : s.constraints) {
        const auto v = e.metrics.get(c.metric);
        if (!v || !std::isfinite(*v)) {
            e.succeeded = false;
            e.message = "the constrained metric " + c.metric + " was not computed";
            return;
        }
        e.violation += std::max(0.0, c.excess(*v));
    }
    e.objective = obj;
    e.feasible = e.violation == 0.0;
}

// Fills `e` from an evaluation's outcome and judges it.
void record(const Study& s, Evaluation& e, PointResult r) {
    if (r.code) e.status = *r.code;
    e.status_text = std::move(r.status);
    e.succeeded = r.ok;
    e.message = std::move(r.message);
    e.metrics = std::move(r.metrics);
    judge(s, e);
}

// One evaluation under the batch failure policy: an exception is an internal_error.
Evaluation evaluate_params(const Study& s, const Params& p, std::vector<double> x, const Evaluator& evaluate) {
    Evaluation e;
    e.x = std::move(x);
    e.params = p;
    record(s, e, evaluate_guarded([&] { return evaluate ? evaluate(p, s.method) : default_simulate(p, s.method); }));
    return e;
}

// The same from the orbit `warm` (may be null), keeping the evaluation's own orbit.
Evaluation evaluate_params(const Study& s, const Params& p, std::vector<double> x, const SeededEvaluator& evaluate,
                           const OrbitSeed* warm) {
    Evaluation e;
    e.x = std::move(x);
    e.params = p;
    e.warm = warm && warm->valid();
    OrbitSeed out;
    record(s, e, evaluate_guarded([&] {
        return evaluate ? evaluate(p, s.method, e.warm ? warm : nullptr, &out)
                        : simulate(p, s.method, nullptr, e.warm ? warm : nullptr, &out);
    }));
    if (e.succeeded && out.valid()) e.seed = out;
    return e;
}

// Orbits found before a run starts (a neighbouring step's optimum, the global phase's
// evaluations): where in the normalised box, and the orbit.
struct Archive {
    std::vector<std::vector<double>> u;
    std::vector<const OrbitSeed*> seed;
    void add(std::vector<double> at, const OrbitSeed* orbit) {
        if (!orbit || !orbit->valid()) return;
        u.push_back(std::move(at));
        seed.push_back(orbit);
    }
};

double distance2(const std::vector<double>& a, const std::vector<double>& b) {
    double d2 = 0.0;
    for (std::size_t k = 0; k < a.size(); ++k) d2 += (a[k] - b[k]) * (a[k] - b[k]);
    return d2;
}

// Progress shared by the parallel runs.
struct Shared {
    std::mutex mutex;
    int evaluations = 0;
    std::optional<double> best;
    const RunOptions* options = nullptr;

    void report(const Evaluation& e) {
        if (!options->progress) return;
        const std::lock_guard lock(mutex);
        ++evaluations;
        if (e.feasible && (!best || *e.objective > *best)) best = e.objective;
        options->progress(evaluations, best);
    }
};

// One NLopt run: its own history, its own error slot.
struct Run {
    const Study* study = nullptr;
    const Phase* phase = nullptr;
    const Evaluator* evaluate = nullptr;
    const SeededEvaluator* seeded = nullptr;  // warm-started runs: the evaluator with seeds
    const Archive* archive = nullptr;         // warm-started runs: orbits found before this run
    Shared* shared = nullptr;
    std::string phase_name;
    int start = 0;
    nlopt::opt* opt = nullptr;

    std::vector<Evaluation> history;
    std::map<std::vector<double>, std::size_t> seen;  // NLopt asks for f and each c at the same x
    std::exception_ptr error;
    bool budget_exhausted = false;

    // The evaluation at u, from the cache or new; nullptr when the budget is spent.
    const Evaluation* at(const double* u) {
        std::vector<double> key(u, u + study->variables.size());
        if (const auto it = seen.find(key); it != seen.end()) return &history[it->second];
        if (static_cast<int>(history.size()) >= phase->max_evaluations) {
            budget_exhausted = true;
            opt->force_stop();
            return nullptr;
        }
        Evaluation e = seeded ? evaluate_point(*study, to_x(*study, key), *seeded, nearest(key))
                              : evaluate_point(*study, to_x(*study, key), *evaluate);
        e.phase = phase_name;
        e.start = start;
        history.push_back(std::move(e));
        seen.emplace(std::move(key), history.size() - 1);
        shared->report(history.back());
        return &history.back();
    }

    // The orbit found nearest to u in the normalised box, before this run or by it (ties go
    // to the archive's first, then to the smallest u); null when none was found yet.
    const OrbitSeed* nearest(const std::vector<double>& u) const {
        const OrbitSeed* best = nullptr;
        double best_d2 = 0.0;
        const auto consider = [&](const std::vector<double>& at, const OrbitSeed* orbit) {
            const double d2 = distance2(u, at);
            if (!best || d2 < best_d2) {
                best = orbit;
                best_d2 = d2;
            }
        };
        if (archive)
            for (std::size_t i = 0; i < archive->u.size(); ++i) consider(archive->u[i], archive->seed[i]);
        for (const auto& [at, index] : seen)
            if (history[index].seed.valid()) consider(at, &history[index].seed);
        return best;
    }

    double objective_value(const Evaluation& e) const {
        if (!e.succeeded) return -kFailedValue;
        if (phase->native_constraints || e.feasible) return *e.objective;
        return -e.violation;
    }

    // pagmo2's pattern: nothing escapes into NLopt's C code. The evaluator's own exceptions
    // are internal_error evaluations already (evaluate_params); anything else (the history
    // failing to grow, say) is kept, NLopt is told to stop, and optimize() rethrows it.
    static double objective(unsigned, const double* u, double*, void* data) {
        auto* run = static_cast<Run*>(data);
        try {
            const Evaluation* e = run->at(u);
            return e ? run->objective_value(*e) : -kFailedValue;
        } catch (...) {
            run->error = std::current_exception();
            run->opt->force_stop();
            return -kFailedValue;
        }
    }
};

struct ConstraintData {
    Run* run;
    std::size_t index;
    static double value(unsigned, const double* u, double*, void* data) {
        auto* c = static_cast<ConstraintData*>(data);
        Run* run = c->run;
        try {
            const Evaluation* e = run->at(u);
            if (!e || !e->succeeded) return kFailedValue;
            const Constraint& k = run->study->constraints[c->index];
            return k.excess(*e->metrics.get(k.metric));
        } catch (...) {
            run->error = std::current_exception();
            run->opt->force_stop();
            return kFailedValue;
        }
    }
};

// Better of two evaluations for the study: feasible beats infeasible; then the larger
// objective (feasible) or the smaller violation (infeasible); failures rank last.
bool better(const Evaluation& a, const Evaluation& b) {
    if (a.feasible != b.feasible) return a.feasible;
    if (a.feasible) return *a.objective > *b.objective;
    if (a.succeeded != b.succeeded) return a.succeeded;
    return a.succeeded && a.violation < b.violation;
}

struct RunOutput {
    std::vector<Evaluation> history;
    PhaseReport report;
    std::exception_ptr error;
};

// The phase's stopping rules and bounds on `opt`, in the box normalised to [0, 1].
void configure(nlopt::opt& opt, const Phase& ph, unsigned n) {
    opt.set_lower_bounds(std::vector<double>(n, 0.0));
    opt.set_upper_bounds(std::vector<double>(n, 1.0));
    opt.set_maxeval(ph.max_evaluations);
    opt.set_xtol_abs(ph.xtol);
    opt.set_ftol_rel(ph.ftol_rel);
    if (ph.ftol_abs > 0.0) opt.set_ftol_abs(ph.ftol_abs);
    if (ph.stop_value) opt.set_stopval(*ph.stop_value);
    if (ph.algorithm.starts_with("LN_")) opt.set_initial_step(ph.initial_step);
}

// NLopt's run from u, its exceptions turned into its result codes.
nlopt::result run_nlopt(nlopt::opt& opt, std::vector<double>& u, std::uint64_t seed) {
    double f = 0.0;
    nlopt::srand(seed);  // NLopt's generator is thread-local: each run seeds its own
    try {
        return opt.optimize(u, f);
    } catch (const nlopt::forced_stop&) {
        return nlopt::FORCED_STOP;
    } catch (const nlopt::roundoff_limited&) {
        return nlopt::ROUNDOFF_LIMITED;
    } catch (const std::invalid_argument&) {
        return nlopt::INVALID_ARGS;
    } catch (const std::bad_alloc&) {
        return nlopt::OUT_OF_MEMORY;
    } catch (const std::runtime_error&) {
        return nlopt::FAILURE;
    }
}

RunOutput run_phase(const Study& s, const Phase& ph, const std::string& name, int start, const std::vector<double>& x0,
                    std::uint64_t seed, const Evaluator& evaluate, const SeededEvaluator* seeded,
                    const Archive* archive, Shared& shared) {
    const unsigned n = static_cast<unsigned>(s.variables.size());
    nlopt::opt opt(static_cast<nlopt::algorithm>(ph.code), n);
    Run run;
    run.study = &s;
    run.phase = &ph;
    run.evaluate = &evaluate;
    run.seeded = seeded;
    run.archive = archive;
    run.shared = &shared;
    run.phase_name = name;
    run.start = start;
    run.opt = &opt;
    run.history.reserve(static_cast<std::size_t>(ph.max_evaluations));

    configure(opt, ph, n);
    opt.set_max_objective(&Run::objective, &run);
    std::vector<ConstraintData> cdata;  // outlives the run: NLopt holds pointers into it
    cdata.reserve(s.constraints.size());
    if (ph.native_constraints)
        for (std::size_t i = 0; i < s.constraints.size(); ++i) {
            cdata.push_back({&run, i});
            opt.add_inequality_constraint(&ConstraintData::value, &cdata.back(), 0.0);
        }

    std::vector<double> u = to_u(s, x0);
    nlopt::result res = run_nlopt(opt, u, seed);
    if (res == nlopt::FORCED_STOP && run.budget_exhausted && !run.error) res = nlopt::MAXEVAL_REACHED;

    RunOutput out;
    out.report.phase = name;
    out.report.start = start;
    out.report.algorithm = ph.algorithm;
    out.report.x0 = x0;
    out.error = run.error;
    if (!out.error && res == nlopt::INVALID_ARGS)
        out.error = std::make_exception_ptr(InputError(
            s.file + ": " + name + ".algorithm: NLopt rejected " + ph.algorithm + " with these settings (" +
            std::to_string(n) + " variable(s)" + (ph.native_constraints ? ", constraints" : "") + ")" +
            (opt.get_errmsg() ? std::string(": ") + opt.get_errmsg() : std::string()) + "; choose another algorithm"));
    out.report.result = nlopt_result_to_string(static_cast<nlopt_result>(res));
    out.report.evaluations = static_cast<int>(run.history.size());
    for (const auto& e : run.history)
        if (e.feasible && (!out.report.best_objective || *e.objective > *out.report.best_objective))
            out.report.best_objective = e.objective;
    out.history = std::move(run.history);
    return out;
}

}  // namespace

namespace {

// The design at x (clamped to the bounds, integers rounded, finalized) into `p` and `used`;
// an invalid combination comes back as its evaluation.
std::optional<Evaluation> prepare(const Study& s, const std::vector<double>& x, Params& p, std::vector<double>& used) {
    p = s.base;
    used = x;
    try {
        for (std::size_t i = 0; i < s.variables.size(); ++i) {
            const auto& v = s.variables[i];
            double value = std::clamp(x[i], v.lower, v.upper);
            if (v.info->kind == Kind::integer) value = std::round(value);
            used[i] = value;
            set_user(p, *v.info, value, "variable " + v.name);
        }
        finalize(p, "design");
    } catch (const InputError& err) {
        Evaluation e;
        e.x = used;
        e.params = p;
        e.status_text = "invalid_parameters";
        e.message = err.what();
        return e;
    }
    return std::nullopt;
}

}  // namespace

Evaluation evaluate_point(const Study& s, const std::vector<double>& x, const Evaluator& evaluate) {
    Params p;
    std::vector<double> used;
    if (auto invalid = prepare(s, x, p, used)) return std::move(*invalid);
    return evaluate_params(s, p, used, evaluate);
}

Evaluation evaluate_point(const Study& s, const std::vector<double>& x, const SeededEvaluator& evaluate,
                          const OrbitSeed* warm) {
    Params p;
    std::vector<double> used;
    if (auto invalid = prepare(s, x, p, used)) return std::move(*invalid);
    return evaluate_params(s, p, used, evaluate, warm);
}

// The global phase's best points that succeeded, best first, each at least
// kMinStartSeparation from the ones chosen before in the normalised box: where the local
// starts begin, at most s.starts of them.
std::vector<std::vector<double>> distinct_best(const Study& s, const std::vector<Evaluation>& history) {
    std::vector<std::size_t> order(history.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return better(history[a], history[b]); });
    std::vector<std::vector<double>> chosen;
    for (const std::size_t i : order) {
        if (static_cast<int>(chosen.size()) >= s.starts || !history[i].succeeded) break;
        const std::vector<double> u = to_u(s, history[i].x);
        const bool apart = std::all_of(chosen.begin(), chosen.end(), [&](const std::vector<double>& c) {
            const std::vector<double> uc = to_u(s, c);
            double d2 = 0.0;
            for (std::size_t k = 0; k < u.size(); ++k) d2 += (u[k] - uc[k]) * (u[k] - uc[k]);
            return d2 >= kMinStartSeparation * kMinStartSeparation;
        });
        if (apart) chosen.push_back(history[i].x);
    }
    return chosen;
}

// The local starts' points: the chosen ones first; for any left over, start 0 at the
// study's start and the others at points drawn uniformly from the box with their own seeds.
std::vector<std::vector<double>> local_starts(const Study& s, const std::vector<std::vector<double>>& chosen) {
    std::vector<std::vector<double>> x0(static_cast<std::size_t>(s.starts));
    for (int k = 0; k < s.starts; ++k) {
        if (k < static_cast<int>(chosen.size())) {
            x0[k] = chosen[k];
        } else if (k == 0) {
            x0[k] = start_x(s);
        } else {
            std::uint64_t state = derive_seed(s.seed, static_cast<std::uint64_t>(k) + 1);
            for (const auto& v : s.variables) x0[k].push_back(v.lower + unit_uniform(state) * (v.upper - v.lower));
        }
    }
    return x0;
}

// The best feasible evaluation of the history, and the NLopt result of the run that found
// it (the last run's when none did).
void pick_best(Outcome& out) {
    for (std::size_t i = 0; i < out.history.size(); ++i)
        if (out.history[i].feasible && (!out.best || *out.history[i].objective > *out.history[*out.best].objective))
            out.best = i;
    if (!out.phases.empty()) out.result = out.phases.back().result;
    if (!out.best) return;
    const auto& b = out.history[*out.best];
    for (const auto& ph : out.phases)
        if (ph.phase == b.phase && ph.start == b.start) out.result = ph.result;
}

Outcome optimize(const Study& s, const RunOptions& options) {
    const auto t0 = std::chrono::steady_clock::now();
    Shared shared;
    shared.options = &options;
    const Evaluator& evaluate = options.evaluate;
    // Warm starts need seeds: a plain evaluator given alone runs cold.
    const bool warm = s.warm_start && (options.evaluate_seeded || !options.evaluate);
    const SeededEvaluator* seeded = warm ? &options.evaluate_seeded : nullptr;
    Archive before;  // what the global phase starts with: the orbit handed in
    if (warm && options.warm && options.warm_x.size() == s.variables.size())
        before.add(to_u(s, options.warm_x), &*options.warm);

    Outcome out;
    std::vector<double> xb;
    for (const auto& v : s.variables) xb.push_back(get_user(s.base, *v.info));
    out.baseline = evaluate_params(s, s.base, xb, evaluate);
    out.baseline.phase = "baseline";

    std::vector<std::vector<double>> chosen;
    if (s.global) {
        RunOutput g = run_phase(s, *s.global, "global", 0, start_x(s), derive_seed(s.seed, 0), evaluate, seeded,
                                &before, shared);
        if (g.error) std::rethrow_exception(g.error);
        chosen = distinct_best(s, g.history);
        out.history = std::move(g.history);
        out.phases.push_back(std::move(g.report));
    }
    // The local starts begin with the global phase's orbits too (out.history does not
    // change while they run).
    Archive after = before;
    if (warm)
        for (const auto& e : out.history) after.add(to_u(s, e.x), &e.seed);
    if (s.local) {
        const std::vector<std::vector<double>> x0 = local_starts(s, chosen);
        // Pre-sized results; each start writes only its own slot, so any thread count gives
        // the same outcome.
        std::vector<RunOutput> runs(x0.size());
        for_each_slot(runs.size(), options.threads, [&](std::size_t k) {
            const int start = static_cast<int>(k);
            runs[k] = run_phase(s, *s.local, "local", start, x0[k], derive_seed(s.seed, static_cast<std::uint64_t>(k) + 1),
                                evaluate, seeded, &after, shared);
        });
        for (auto& r : runs)
            if (r.error) std::rethrow_exception(r.error);
        for (auto& r : runs) {
            for (auto& e : r.history) out.history.push_back(std::move(e));
            out.phases.push_back(std::move(r.report));
        }
    }
    pick_best(out);
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

std::vector<StepOutcome> run_continuation(const Study& study, const RunOptions& options) {
    std::vector<StepOutcome> steps;
    if (!study.continuation) {
        steps.push_back({0.0, optimize(study, options)});
        return steps;
    }
    const Continuation& c = *study.continuation;
    std::optional<std::vector<double>> warm;
    RunOptions step_options = options;
    for (std::size_t i = 0; i < c.values.size(); ++i) {
        Study st = study;
        st.continuation.reset();
        const std::string where = study.file + ": continuation.values[" + std::to_string(i) + "]";
        set_user(st.base, *c.info, c.values[i], where);
        finalize(st.base, where);
        if (warm)
            for (std::size_t k = 0; k < st.variables.size(); ++k) st.variables[k].start = (*warm)[k];
        StepOutcome step{c.values[i], optimize(st, step_options)};
        if (step.outcome.best) {
            const Evaluation& b = step.outcome.history[*step.outcome.best];
            warm = b.x;
            if (b.seed.valid()) {  // warm-started studies: the next step starts near this orbit
                step_options.warm = b.seed;
                step_options.warm_x = b.x;
            }
        }
        steps.push_back(std::move(step));
    }
    return steps;
}

}  // namespace kite::opt
