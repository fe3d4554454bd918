// One evaluation of a design: integrate the model with located events and report the
// cycle metrics (docs/methods.md, "Metrics and how extremes are located") with an honest
// status.
#pragma once

#include "kite/params.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace kite {

enum class Method {
    paper,      // RK4 at dt, discard t_discard, average paper_cycles whole cycles (the paper's procedure)
    converged,  // RK4 at dt until the periodic orbit converges to orbit_rtol, then report its cycle
    orbit,      // Newton's method on the return map at the arm minimum (Dormand-Prince 5(4) by default)
    transient,  // from the orbit through the parameters' gust (gust_*), until the orbit is regained (transient.hpp)
};
// Every method, in the order the help lists them.
inline constexpr Method kMethods[] = {Method::paper, Method::converged, Method::orbit, Method::transient};
std::string_view method_name(Method m);
// nullopt for an unknown name.
std::optional<Method> parse_method(std::string_view name);
// "paper, converged, orbit": the allowed names, for help and error messages.
std::string method_list(std::string_view separator = ", ");

// The integrator, by the code the `integrator` parameter holds.
enum class IntegratorKind {
    automatic = 0,  // the method's own: rk4 for paper and converged, dopri5 for orbit
    rk4 = 1,        // fixed-step RK4 at dt, events located on the RK4 step
    dopri5 = 2,     // adaptive Dormand-Prince 5(4), ode_rtol/ode_atol, events located on its interpolant
};
std::string_view integrator_name(IntegratorKind k);
std::optional<IntegratorKind> parse_integrator(std::string_view name);
// The integrator `method` uses under the parameters' `integrator` setting.
IntegratorKind integrator_for(const Params& p, Method method);

enum class Status {
    converged,          // converged method: the periodic orbit met orbit_rtol
    completed,          // paper method: the procedure ran to its end (no convergence claim)
    recovered,          // transient: the orbit was regained after the wind settled
    not_recovered,      // transient: it was not, within transient_limit after the wind settled
    not_converged,      // t_max reached first
    no_oscillation,     // the arm came to rest, or reached no new minimum for kNoOscillationSeconds
    kite_out_of_range,  // tether angle left (0, 180) deg: the kite reached the ground
    arm_out_of_range,   // arm angle reached +-90 deg: past vertical
    unstable_orbit,     // orbit method: a periodic orbit exists but is unstable (a multiplier beyond 1)
    solver_failed,      // the adaptive integrator cannot meet its tolerance (its step size vanished)
    alpha_out_of_range, // the effective angle of attack left the polar's table (polar.hpp)
    non_finite,         // the state became NaN or infinite (keep last: the help text lists up to it)
};
std::string_view status_name(Status s);
// True for the statuses whose metrics describe a valid result (converged, completed).
bool is_success(Status s);

// The arm must reach a new minimum within this many simulated seconds, or the run ends
// with status no_oscillation.
inline constexpr double kNoOscillationSeconds = 200.0;

// Named metrics in a fixed order; a metric that was not computed is absent.
class Metrics {
public:
    void set(std::string_view name, double value);
    std::optional<double> get(std::string_view name) const;
    const std::vector<std::pair<std::string, double>>& items() const { return items_; }
    nlohmann::ordered_json to_json() const;

private:
    std::vector<std::pair<std::string, double>> items_;
};

// The metric names a successful evaluation reports, in output order.
const std::vector<std::string_view>& metric_names();
// The elastic tether's metrics (tether_EA > 0), reported after tether_power_W: the slack
// time per cycle, the largest stretch, the line's loss (the power the kite puts into it)
// and the aerodynamic force's power on the kite's motion relative to A (the kite's side
// of the energy balance).
const std::vector<std::string_view>& tether_metric_names();
// Whether a metric is a count (cycles, orbit_iterations, rhs_evaluations): JSON prints
// it as an integer.
bool is_count_metric(std::string_view name);

// One row of a time trace (Figs. 3-5). Angles in radians here; the CSV writer converts.
struct TraceRow {
    double t, theta, omega, omegaG, omegaF, phi, V2A, Ft, alpha, alpha_eff, gamma, beta;
    double VK, VR, CL, CD, PK, PLOAD, x, z;
    bool engaged;
};

struct Result {
    Status status = Status::not_converged;
    std::string message;  // what happened, for a person; empty when nothing to add
    Metrics metrics;
};

// Where a periodic orbit crosses the arm-minimum section (omega = 0, rising; clutch free,
// ascent the target): enough to start the next evaluation of a neighbouring design near
// its orbit (a warm start). A plain value: `to_array`/`from_array` turn it into doubles
// for a checkpoint file.
struct OrbitSeed {
    // The rigid tether's section has six coordinates; the elastic tether's adds two.
    static constexpr int kDim = 6;
    static constexpr int kElasticDim = kDim + 2;
    static constexpr int kMaxDim = kElasticDim;
    // The number of coordinates: kDim, or kElasticDim for an orbit with an elastic tether.
    int dim = kDim;
    // At the arm minimum: theta (rad), phi (rad), V2A (m/s), omegaF (rad/s), and the shift
    // to alpha_asc in progress there: seconds since it started (tAOA when it is over) and
    // the alpha it started from (rad; alpha_asc when it is over). With an elastic tether,
    // then the line's stretch (m) and its rate V1A (m/s). Entries from dim on are zero.
    std::array<double, kMaxDim> z{};
    double period = 0.0;  // s; 0 marks an empty seed
    // The return map's Jacobian at z in the units of z (row-major, dim x dim, in the first
    // dim * dim entries; the rest zero), or all zero when unknown. It saves the orbit
    // method the finite differences of a cold start.
    std::array<double, kMaxDim * kMaxDim> jacobian{};

    // A seed made by predict_seed: its estimated distance from the orbit, in the orbit
    // method's scaled norm (each coordinate over the larger of its magnitude and 1);
    // negative when unknown. A seed this close skips the method's coarse phase
    // (docs/methods.md, "Warm starts and OrbitSeed"). Not part of to_array: a stored seed is a found orbit.
    double predicted_error = -1.0;

    // The number of doubles to_array gives: the section point, the period and the
    // Jacobian (43 for the rigid tether, 73 for the elastic one).
    static constexpr std::size_t kSize = kDim + 1 + kDim * kDim;
    static constexpr std::size_t kElasticSize = kElasticDim + 1 + kElasticDim * kElasticDim;
    bool valid() const;
    double jacobian_at(int i, int j) const { return jacobian[static_cast<std::size_t>(i * dim + j)]; }
    std::vector<double> to_array() const;
    // Throws std::invalid_argument unless the size is kSize or kElasticSize and every
    // value is finite.
    static OrbitSeed from_array(std::span<const double> a);
};

// A seed for the next point of a chain of evaluations: the orbits `earlier` (oldest
// first, at most three used: the newest ones) were found at positions `at` along the
// chain (a parameter's values), and the next point is at `next`. The section point and
// the period are extrapolated by the polynomial through them (linear from two, quadratic
// from three); the Jacobian is the newest one's. From three seeds, predicted_error is the
// scaled distance between the quadratic and the linear extrapolation, which bounds the
// quadratic's error where the orbit's dependence is smooth. A coordinate the newest two
// share exactly (pinned by the mode: a shift that is over) is kept. With one seed, or
// positions that do not differ, the newest seed itself.
OrbitSeed predict_seed(std::span<const OrbitSeed> earlier, std::span<const double> at, double next);

// Runs one evaluation. `p` must have passed finalize(). If `trace` is given, the rows of
// the reported cycles (one orbit for `converged` and `orbit`, paper_cycles for `paper`)
// are appended.
Result simulate(const Params& p, Method method, std::vector<TraceRow>* trace = nullptr);

// The same with a warm start. `converged` and `orbit` start from `warm` (if given and
// valid) instead of the initial state, and fall back to a cold start if the seed leads
// nowhere; `paper` ignores it (its procedure starts at rest). On success, `out` (if
// given) receives the orbit's seed; otherwise it is left empty. The result agrees with a
// cold start to the orbit tolerance.
Result simulate(const Params& p, Method method, std::vector<TraceRow>* trace, const OrbitSeed* warm,
                OrbitSeed* out);

// The Jacobian of the orbit method's return map (arm minimum to arm minimum, Dormand-
// Prince at ode_rtol) at the section state z (the rigid tether's: OrbitSeed's first kDim
// coordinates), row-major: by the
// cycle's variational equations, as the orbit method takes it, or by central differences
// with a relative step `step`. `p` must have passed finalize(). Empty when the cycle from
// z fails, or (variational) when the variational equations are refused (a mode they do
// not follow, or unstable growth; README, "How it computes"). For tests and diagnostics.
enum class JacobianBy { variational, central_differences };
std::optional<std::array<double, OrbitSeed::kDim * OrbitSeed::kDim>> return_map_jacobian(
    const Params& p, std::span<const double, OrbitSeed::kDim> z0, JacobianBy by, double step = 1e-5);

// The right-hand sides one cycle of the orbit method's return map takes from the seed's
// section point (Dormand-Prince at ode_rtol, as the reported cycle is integrated; the
// elastic tether's section for a seed of its dimension): a period's worth of work, the
// unit `kite bench` counts an evaluation's cost in. Empty when the cycle fails, or when
// the seed's dimension is not the tether's. `p` must have passed finalize().
std::optional<long> return_map_cost(const Params& p, const OrbitSeed& at);

// Writes the trace as CSV with a header naming each column and its unit (angles in deg).
void write_trace_csv(std::ostream& out, const std::vector<TraceRow>& rows);

}  // namespace kite
