// Design optimisation with NLopt: decision variables by parameter name, a maximised
// objective (cp or power_W), constraints on any metric, a global algorithm then a local
// polish from several starts, and an honest record of every evaluation.
//
// The layer knows the core only through "parameters in, result out" (an Evaluator, by
// default kite::simulate) and the parameter registry. Studies are validated once, here,
// at the boundary: parse_study() throws kite::InputError with one line naming the file,
// the key path, the value and what is allowed; run_study() then does no input checks.
#pragma once

#include "kite/params.hpp"
#include "kite/simulate.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace kite::opt {

// One decision variable: a registry parameter, its bounds and its start, in interface
// units (degrees for angles). Integer parameters are rounded to the nearest whole value
// before each evaluation.
struct Variable {
    std::string name;
    const ParamInfo* info = nullptr;
    double lower = 0.0;
    double upper = 0.0;
    double start = 0.0;  // the study's "start", else the base value if inside the bounds, else the midpoint
};

// "METRIC >= BOUND" or "METRIC <= BOUND". Violation is measured in units of `scale`
// (max(|bound|, 1) in the metric's units) so constraints of different sizes are comparable.
struct Constraint {
    std::string text;  // as written in the study
    std::string metric;
    bool at_least = true;  // true: metric >= bound; false: metric <= bound
    double bound = 0.0;
    double scale = 1.0;
    // Positive when violated, in scale units; <= 0 when met (its magnitude is the margin).
    double excess(double value) const { return (at_least ? bound - value : value - bound) / scale; }
    // Signed distance to the bound in the metric's units; >= 0 when met.
    double margin(double value) const { return at_least ? value - bound : bound - value; }
};

// One NLopt run's settings: the algorithm and its stopping rules.
struct Phase {
    std::string algorithm;       // NLopt's name, e.g. "GN_DIRECT_L", "LN_BOBYQA"
    int code = 0;                // nlopt::algorithm
    bool native_constraints = false;  // NLopt handles the constraints itself (COBYLA, ISRES, ORIG_DIRECT, AGS)
    int max_evaluations = 100;   // hard budget per run
    double xtol = 1e-4;          // stop when a step moves every variable by less than this fraction of its range
    double ftol_rel = 1e-7;      // stop when the objective changes by less than this relative amount
    double ftol_abs = 0.0;       // ... or by less than this absolute amount (0: off)
    double initial_step = 0.1;   // local algorithms: first step, as a fraction of each range
    std::optional<double> stop_value;  // stop once a feasible objective reaches this
};

// Run the optimisation once per value of one parameter, in order, each warm-started from
// the previous value's optimum (study c: the optimal power curve).
struct Continuation {
    std::string parameter;
    const ParamInfo* info = nullptr;
    std::vector<double> values;
};

struct Study {
    nlohmann::ordered_json source;  // the study as read
    std::string file;               // where it was read from, for messages
    Params base;                    // base parameters, finalized
    Method method = Method::orbit;  // the study's "method", default orbit
    std::vector<Variable> variables;
    std::string objective = "cp";   // "cp" or "power_W", maximised
    std::vector<Constraint> constraints;
    std::optional<Phase> global;    // run once over the whole box
    // Run from `starts` points, in parallel: after a global phase, from its best distinct
    // points that succeeded (best first); then (or without a global phase) start 0 from the
    // variables' start and the rest from uniform random points, each with its own seed.
    std::optional<Phase> local;
    int starts = 1;
    std::uint64_t seed = 0;
    std::optional<Continuation> continuation;
    // The study's "warm_start" (default false): each evaluation starts from the orbit of the
    // nearest evaluation (in the normalised box) that found one earlier in its run. It changes
    // the cost, and the evaluations by up to the orbit tolerance, so an optimisation's path
    // can move; off by default so that existing studies keep their outcome to the bit.
    bool warm_start = false;
};

// The objectives a study may maximise. Both are non-negative, so every infeasible point can
// be ranked below every feasible one (optimize.cpp says how).
const std::vector<std::string>& objective_names();
// The NLopt algorithms a study may name: the derivative-free ones that need no
// subsidiary optimiser. (The simulator gives no gradients; constraints are handled by
// ranking infeasible points below feasible ones, so AUGLAG and MLSL wrappers are not needed.)
std::vector<std::string> algorithm_names();
// True for the algorithms above that take nonlinear inequality constraints themselves.
bool supports_constraints(std::string_view algorithm);

// Validates a study. `source` names the file for messages; `base_dir` resolves a "base"
// given as a file name. Throws InputError.
Study parse_study(const nlohmann::ordered_json& j, std::string_view source, const std::string& base_dir = ".");
Study load_study(const std::string& path);

// Parameters in, result out. Default: kite::simulate.
using Evaluator = std::function<Result(const Params&, Method)>;
// The same with a warm start: `warm` (may be null) is the orbit to start from, and `out`
// receives the evaluation's own orbit (left empty when it has none). Default: kite::simulate
// with its seed arguments.
using SeededEvaluator = std::function<Result(const Params&, Method, const OrbitSeed* warm, OrbitSeed* out)>;

struct Evaluation {
    std::vector<double> x;          // decision variables, interface units, study order
    Params params;                  // every parameter as evaluated
    Status status = Status::not_converged;
    std::string status_text;        // status_name(status), "invalid_parameters" or "internal_error"
    std::string message;
    Metrics metrics;
    bool succeeded = false;         // a valid result (is_success) with the objective and constrained metrics computed
    std::optional<double> objective;  // the metric, when the evaluation succeeded
    bool feasible = false;          // succeeded and every constraint met
    double violation = 0.0;         // sum of constraint excesses (scale units) when it succeeded
    std::string phase;              // "global", "local", "baseline"
    int start = 0;                  // local start index
    OrbitSeed seed;                 // warm-started studies: the evaluation's orbit (empty when none)
    bool warm = false;              // it started from another evaluation's orbit
};

struct PhaseReport {
    std::string phase;        // "global" or "local"
    int start = 0;
    std::string algorithm;
    std::string result;       // NLopt's result code by name, e.g. "XTOL_REACHED"
    int evaluations = 0;
    std::vector<double> x0;   // where it started (interface units)
    std::optional<double> best_objective;  // best feasible objective it found
};

struct Outcome {
    std::vector<Evaluation> history;   // global phase first, then each local start in order
    std::optional<std::size_t> best;   // index into history of the best feasible evaluation
    std::vector<PhaseReport> phases;
    std::string result;                // result code of the phase that found the best (else of the last phase)
    Evaluation baseline;               // the base parameters themselves (not counted in history)
    double seconds = 0.0;
};

struct RunOptions {
    int threads = 0;  // 0: OpenMP's default
    Evaluator evaluate;  // empty: kite::simulate
    // Called after each evaluation (serialised), with the evaluations so far in this run
    // and the best feasible objective so far. For progress display only.
    std::function<void(int, std::optional<double>)> progress;
    // For warm-started studies (Study::warm_start): the evaluator with seeds. When empty,
    // `evaluate` (if set) runs without seeds, otherwise kite::simulate with them.
    SeededEvaluator evaluate_seeded;
    // Warm-started studies: an orbit already found elsewhere (a neighbouring study's optimum,
    // say) at the decision variables `warm_x`, the first candidate of every run's nearest-
    // orbit search.
    std::optional<OrbitSeed> warm;
    std::vector<double> warm_x;
};

// Runs one optimisation of `study` (its continuation, if any, is ignored). An exception
// thrown by the evaluator is the failure policy of every batch (evaluate_guarded,
// batch.hpp): that evaluation is recorded with status "internal_error", infeasible, and
// the optimisation goes on. The same study gives the same outcome on any number of threads.
Outcome optimize(const Study& study, const RunOptions& options = {});

struct StepOutcome {
    double value = 0.0;  // the continuation parameter's value
    Outcome outcome;
};
// Runs the continuation: one optimisation per value, each warm-started from the previous
// step's best feasible point (the variables' start), or from the study's start when the
// previous step found none.
std::vector<StepOutcome> run_continuation(const Study& study, const RunOptions& options = {});

// Evaluates the decision variables `x` (interface units) on the study's base parameters.
// Never throws for a bad design: invalid combinations (finalize() refusing them) come
// back with status_text "invalid_parameters", an evaluator that throws with
// "internal_error"; both count as infeasible.
Evaluation evaluate_point(const Study& study, const std::vector<double>& x, const Evaluator& evaluate = {});
// The same started from the orbit `warm` (may be null), keeping the evaluation's own orbit
// in Evaluation::seed. An empty `evaluate` is kite::simulate.
Evaluation evaluate_point(const Study& study, const std::vector<double>& x, const SeededEvaluator& evaluate,
                          const OrbitSeed* warm);

// The output document of `kite optimize` for a study without continuation: {"kite_version",
// "study", "best", "result", "evaluations", "seconds", "baseline", "phases", "history"}.
nlohmann::ordered_json outcome_to_json(const Study& study, const Outcome& outcome, bool with_study = true);
// For a continuation study: {"kite_version", "study", "continuation", "evaluations", "seconds",
// "steps": [outcome without kite_version and study]}.
nlohmann::ordered_json continuation_to_json(const Study& study, const std::vector<StepOutcome>& steps);

// The best point of each step (a plain study has one step) as a result grid (grid.hpp):
// {"kite_version", "study", "points": [{"parameters", "status", "metrics"}], "summary"}. A
// step with no feasible point is written with status "infeasible" and no metrics.
nlohmann::ordered_json grid_json(const Study& study, const std::vector<StepOutcome>& steps);
// The same grid as CSV, in the sweep's layout: index, the parameters that vary (the
// continuation's, then the variables), status, every metric (empty when absent), message.
std::string grid_csv(const Study& study, const std::vector<StepOutcome>& steps);

}  // namespace kite::opt
