// Transients: how the system rides a time-varying wind, from its periodic orbit
// (docs/methods.md, "Transients"). The reference wind V0(t) at z0 varies in time; the
// wind profile scales it with height as usual.
#pragma once

#include "kite/params.hpp"
#include "kite/simulate.hpp"

#include <cstddef>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace kite {

// The reference wind speed V0(t), t in seconds from the transient's start on the orbit.
// It is made of segments whose ends are the integrator's stop times, so no step
// straddles a kink: a gust's start and end, a wind file's rows.
class WindHistory {
public:
    // V0 constant.
    static WindHistory constant(double V0);
    // A gust on V0 from `start` (docs/model.md, "Gusts and wind records"):
    //   one-minus-cos: V0 + A/2 (1 - cos(2 pi tau / T)) for 0 <= tau = t - start <= T;
    //   eog (IEC 61400-1's extreme operating gust): V0 - 0.37 A sin(3 pi tau / T)
    //        (1 - cos(2 pi tau / T)) over T (peak 0.74 A at tau = T / 2);
    //   step: V0 + A from `start` on.
    static WindHistory gust(double V0, GustShape shape, double amplitude, double duration, double start);
    // The parameters' gust (gust_amplitude, gust_duration, gust_start, gust_shape) on p.V0.
    static WindHistory of(const Params& p);
    // A record: V0 linear between the rows, the first row's value before it and the last
    // row's held after it. Throws InputError naming `source` and the row when the times do
    // not increase, a value is not finite, or a speed is negative; or when it is empty.
    static WindHistory table(std::vector<double> t, std::vector<double> V0, std::string_view source);
    // A CSV file with the columns t_s and V0_mps (others are ignored); InputError on a
    // missing column, a malformed or non-finite number, or times that do not increase.
    static WindHistory read_csv(const std::string& path);

    // V0 at time t. Where it jumps (a step), `after_jump` says which side.
    double at(double t, bool after_jump = true) const;
    // The first segment end after t (infinity when none).
    double next_boundary(double t) const;
    // Where V0 jumps (a step's start), or NaN.
    double jump_time() const { return jump_; }
    // From this time on V0 is constant, at final_speed().
    double settled_at() const;
    double final_speed() const;
    // The smallest and largest V0 over [t0, t1] (a gust's shape sampled at 4,001 points
    // inside it, within 1e-6 of its extremes; a record's rows).
    std::pair<double, double> range(double t0, double t1) const;
    // When the wind first differs from its starting value (the gust's start; a record's
    // first change); 0 when it never does.
    double disturbance_start() const;

private:
    enum class Kind { constant, one_minus_cos, eog, step, table };
    Kind kind_ = Kind::constant;
    double V0_ = 0.0, A_ = 0.0, T_ = 1.0, start_ = 0.0;
    double jump_ = std::numeric_limits<double>::quiet_NaN();
    std::vector<double> t_, v_;  // table rows
};

// One counted cycle of a load history (ASTM E1049-85, 5.4.4 rainflow counting): its
// range, its mean and whether it is a whole cycle (1) or a half (0.5).
struct RainflowCycle {
    double range;
    double mean;
    double count;
};
// The turning points of a series (its local extremes, first and last values included).
std::vector<double> turning_points(const std::vector<double>& series);
// Rainflow counting of a load history (its turning points are taken first).
std::vector<RainflowCycle> rainflow(const std::vector<double>& series);
// The damage-equivalent load of counted cycles for Woehler exponent m over n_eq
// equivalent cycles: (sum count_i range_i^m / n_eq)^(1/m), by Miner's rule.
double damage_equivalent_load(const std::vector<RainflowCycle>& cycles, double m, double n_eq);

// What kite transient and the transient method report.
struct TransientResult {
    Status status = Status::not_recovered;
    std::string message;
    Result steady;      // the orbit it starts on (and the new wind's orbit for a step: `target`)
    Result target;      // the orbit it must regain (the steady one unless the wind settles elsewhere)
    Metrics metrics;    // over the whole record (docs/methods.md, "Transients")
    Result last_cycle;  // the record's last whole cycle, as a cycle result (cp, period, ...)
};

// Runs a transient: from the orbit of `p` (by the orbit method; `warm` seeds it, `out`
// receives its seed), marches through `wind` with the adaptive integrator and located
// events until the orbit (of the wind's final speed) is regained at an arm minimum and
// at least `min_duration` seconds have passed, or p.transient_limit seconds pass after the
// wind settles. `trace` receives every step's row and `trace_V0` the reference wind at
// each.
TransientResult run_transient(const Params& p, const WindHistory& wind, double min_duration = 0.0,
                              std::vector<TraceRow>* trace = nullptr,
                              std::vector<double>* trace_V0 = nullptr, const OrbitSeed* warm = nullptr,
                              OrbitSeed* out = nullptr);

// The transient metrics' names, in output order.
const std::vector<std::string_view>& transient_metric_names();

}  // namespace kite
