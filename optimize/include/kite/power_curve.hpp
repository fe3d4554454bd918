// The optimal power curve: at each wind speed V0 (at the reference height z0), the design
// variables re-optimised for the largest power within the hardware's limits, each speed
// warm-started from its neighbour's optimum (its settings and its orbit).
//
// A power-curve study is an optimisation study (optimize.hpp: variables, objective,
// constraints, global and local phases, starts, seed) with the wind speeds in place of a
// continuation and a drivetrain efficiency. It is validated once, here; the run then does
// no input checks. Its output is a result grid (grid.hpp), one point per wind speed.
#pragma once

#include "kite/optimize.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace kite::site {

struct PowerCurveStudy {
    nlohmann::ordered_json source;  // the study as read
    std::string file;               // where it was read from, for messages
    std::string name;               // the study's "name"
    opt::Study optimisation;        // what is optimised at every speed (its base V0 is replaced)
    std::vector<double> wind_speeds;  // V0 in m/s, strictly increasing
    double efficiency = 1.0;        // drivetrain, mechanical to electrical, in (0, 1]
    std::size_t start = 0;          // index of the wind speed the two chains start from
};

// Validates a study (docs/formats.md, "Power-curve studies"). `source` names the file for
// messages; `base_dir` resolves a "base" given as a file name. Throws InputError.
PowerCurveStudy parse_power_curve_study(const nlohmann::ordered_json& j, std::string_view source,
                                        const std::string& base_dir = ".");
PowerCurveStudy load_power_curve_study(const std::string& path);

// One wind speed's optimisation and what it found.
struct SpeedOutcome {
    double wind_speed = 0.0;  // V0, m/s
    opt::Outcome outcome;
    bool warm = false;        // started from a neighbour's optimum
    // The design reported: the best feasible evaluation that a cold start (from the initial
    // state, as `kite simulate` runs it) reproduces, evaluated cold. Empty when none is.
    std::optional<opt::Evaluation> reported;
    // "converged" (or the method's success status) for a feasible optimum; otherwise why
    // there is none: "infeasible" (designs oscillate, none within the constraints) or the
    // failure status of the evaluations (no_oscillation, ...). `message` says more.
    std::string status;
    std::string message;
};

struct PowerCurve {
    std::vector<SpeedOutcome> speeds;  // in the study's order (increasing wind speed)
    std::optional<double> cut_in;      // the lowest wind speed with a feasible optimum
    std::optional<double> cut_out;     // the highest
    double seconds = 0.0;              // wall time of the run
};

struct PowerCurveOptions {
    int threads = 0;  // 0: one per core; the outcome does not depend on it
    // Empty: kite::simulate (with seeds when the study warm-starts). For tests.
    opt::Evaluator evaluate;
    // Called after each wind speed (serialised) with the speeds done and their number.
    std::function<void(std::size_t, std::size_t)> progress;
};

// Runs the study: the start speed first (with the global phase, if any), then two chains in
// parallel, upward and downward, each speed warm-started from the nearest speed of its
// chain that found a feasible optimum (a speed with none before it in its chain runs the
// global phase too). The same study gives the same curve on any number of threads.
PowerCurve run_power_curve(const PowerCurveStudy& study, const PowerCurveOptions& options = {});

// The output: a result grid (grid.hpp) with one point per wind speed, each point's
// metrics with "power_electrical_W" added and its "evaluations", and after the summary a
// "power_curve" object: {"efficiency", "cut_in_mps", "cut_out_mps", "max_power_W",
// "max_power_electrical_W", "evaluations", "rhs_evaluations"}.
nlohmann::ordered_json power_curve_json(const PowerCurveStudy& study, const PowerCurve& curve);
// The same rows as CSV: index, V0, the variables, status, every metric, power_electrical_W,
// message.
std::string power_curve_csv(const PowerCurveStudy& study, const PowerCurve& curve);

}  // namespace kite::site
