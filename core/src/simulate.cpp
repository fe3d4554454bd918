// The public face of the core: the names of methods, statuses and metrics, one
// evaluation (simulate), the orbit method's fallback policy, and the trace writer. The
// methods themselves are in march.hpp and orbit.hpp, over the integrators of
// integrators.hpp and the hybrid system of hybrid.hpp (docs/methods.md).
#include "kite/simulate.hpp"
#include "kite/transient.hpp"

#include "march.hpp"
#include "orbit.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <ostream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace kite {

std::string_view method_name(Method m) {
    switch (m) {
        case Method::paper: return "paper";
        case Method::converged: return "converged";
        case Method::orbit: return "orbit";
        case Method::transient: return "transient";
    }
    return "unknown";
}

std::optional<Method> parse_method(std::string_view name) {
    for (const Method m : kMethods)
        if (method_name(m) == name) return m;
    return std::nullopt;
}

std::string method_list(std::string_view separator) {
    std::string out;
    for (const Method m : kMethods) out += (out.empty() ? "" : std::string(separator)) + std::string(method_name(m));
    return out;
}

std::string_view integrator_name(IntegratorKind k) {
    switch (k) {
        case IntegratorKind::automatic: return "auto";
        case IntegratorKind::rk4: return "rk4";
        case IntegratorKind::dopri5: return "dopri5";
    }
    return "unknown";
}

std::optional<IntegratorKind> parse_integrator(std::string_view name) {
    for (const auto k : {IntegratorKind::automatic, IntegratorKind::rk4, IntegratorKind::dopri5})
        if (integrator_name(k) == name) return k;
    return std::nullopt;
}

IntegratorKind integrator_for(const Params& p, Method method) {
    const auto k = static_cast<IntegratorKind>(static_cast<int>(p.integrator));
    if (k != IntegratorKind::automatic) return k;
    return method == Method::orbit || method == Method::transient ? IntegratorKind::dopri5 : IntegratorKind::rk4;
}

bool OrbitSeed::valid() const {
    if (dim != kDim && dim != kElasticDim) return false;
    if (!(period > 0.0) || !std::isfinite(period)) return false;
    for (const double v : z)
        if (!std::isfinite(v)) return false;
    return true;
}

std::vector<double> OrbitSeed::to_array() const {
    const auto n = static_cast<std::size_t>(dim);
    std::vector<double> a(dim == kDim ? kSize : kElasticSize);
    std::copy_n(z.begin(), n, a.begin());
    a[n] = period;
    std::copy_n(jacobian.begin(), n * n, a.begin() + static_cast<std::ptrdiff_t>(n) + 1);
    return a;
}

OrbitSeed OrbitSeed::from_array(std::span<const double> a) {
    if (a.size() != kSize && a.size() != kElasticSize)
        throw std::invalid_argument("OrbitSeed: expected " + std::to_string(kSize) + " or " +
                                    std::to_string(kElasticSize) + " values, got " + std::to_string(a.size()));
    for (const double v : a)
        if (!std::isfinite(v)) throw std::invalid_argument("OrbitSeed: every value must be finite");
    OrbitSeed s;
    s.dim = a.size() == kSize ? kDim : kElasticDim;
    const auto n = static_cast<std::size_t>(s.dim);
    std::copy_n(a.begin(), n, s.z.begin());
    s.period = a[n];
    std::copy_n(a.begin() + static_cast<std::ptrdiff_t>(n) + 1, n * n, s.jacobian.begin());
    return s;
}

OrbitSeed predict_seed(std::span<const OrbitSeed> earlier, std::span<const double> at, double next) {
    if (earlier.empty() || earlier.size() != at.size()) return {};
    const std::size_t n = std::min<std::size_t>(earlier.size(), 3), first = earlier.size() - n;
    const OrbitSeed& newest = earlier.back();
    OrbitSeed out = newest;
    out.predicted_error = -1.0;
    const auto seed = [&](std::size_t k) -> const OrbitSeed& { return earlier[first + k]; };
    const auto pos = [&](std::size_t k) { return at[first + k]; };
    for (std::size_t k = 0; k < n; ++k)
        if (!seed(k).valid() || seed(k).dim != newest.dim || !std::isfinite(pos(k))) return newest;
    for (std::size_t k = 0; k + 1 < n; ++k)
        if (!(pos(k) != pos(k + 1))) return newest;
    if (n < 2 || !std::isfinite(next)) return newest;
    // Lagrange weights of the linear (the newest two) and the quadratic extrapolation.
    const double x0 = pos(n - 2), x1 = pos(n - 1);
    const std::array<double, 2> lin{(next - x1) / (x0 - x1), (next - x0) / (x1 - x0)};
    std::array<double, 3> quad{};
    if (n == 3) {
        const double y0 = pos(0), y1 = pos(1), y2 = pos(2);
        quad = {(next - y1) * (next - y2) / ((y0 - y1) * (y0 - y2)), (next - y0) * (next - y2) / ((y1 - y0) * (y1 - y2)),
                (next - y0) * (next - y1) / ((y2 - y0) * (y2 - y1))};
    }
    const auto extrapolate = [&](auto value) {
        const double l = lin[0] * value(seed(n - 2)) + lin[1] * value(seed(n - 1));
        if (n < 3) return std::pair{l, l};
        return std::pair{quad[0] * value(seed(0)) + quad[1] * value(seed(1)) + quad[2] * value(seed(2)), l};
    };
    double spread = 0.0;
    for (int i = 0; i < newest.dim; ++i) {
        const auto u = static_cast<std::size_t>(i);
        if (seed(n - 2).z[u] == newest.z[u]) continue;
        const auto [v, l] = extrapolate([&](const OrbitSeed& s) { return s.z[u]; });
        if (!std::isfinite(v)) return newest;
        out.z[u] = v;
        spread = std::max(spread, std::abs(v - l) / std::max(std::abs(newest.z[u]), 1.0));
    }
    const double period = extrapolate([](const OrbitSeed& s) { return s.period; }).first;
    if (period > 0.0 && std::isfinite(period)) out.period = period;
    if (n == 3) out.predicted_error = spread;
    return out;
}

std::string_view status_name(Status s) {
    switch (s) {
        case Status::converged: return "converged";
        case Status::completed: return "completed";
        case Status::recovered: return "recovered";
        case Status::not_recovered: return "not_recovered";
        case Status::not_converged: return "not_converged";
        case Status::no_oscillation: return "no_oscillation";
        case Status::kite_out_of_range: return "kite_out_of_range";
        case Status::arm_out_of_range: return "arm_out_of_range";
        case Status::unstable_orbit: return "unstable_orbit";
        case Status::solver_failed: return "solver_failed";
        case Status::alpha_out_of_range: return "alpha_out_of_range";
        case Status::non_finite: return "non_finite";
    }
    return "unknown";
}

bool is_success(Status s) { return s == Status::converged || s == Status::completed || s == Status::recovered; }

void Metrics::set(std::string_view name, double value) {
    for (auto& [k, v] : items_)
        if (k == name) {
            v = value;
            return;
        }
    items_.emplace_back(std::string(name), value);
}

std::optional<double> Metrics::get(std::string_view name) const {
    for (const auto& [k, v] : items_)
        if (k == name) return v;
    return std::nullopt;
}

bool is_count_metric(std::string_view name) {
    return name == "cycles" || name == "orbit_iterations" || name == "rhs_evaluations";
}

nlohmann::ordered_json Metrics::to_json() const {
    nlohmann::ordered_json j = nlohmann::ordered_json::object();
    for (const auto& [k, v] : items_) {
        // Counts print as integers (they are exact in a double up to 2^53).
        if (is_count_metric(k) && std::isfinite(v) && v == std::floor(v) && std::abs(v) < 9.0e15)
            j[k] = static_cast<std::int64_t>(v);
        else
            j[k] = v;
    }
    return j;
}

const std::vector<std::string_view>& metric_names() {
    static const std::vector<std::string_view> names{
        "power_W",          "cp",                "load_normalized",       "wind_mean_mps",
        "period_s",         "engaged_s",         "disengaged_s",          "flywheel_mean_radps",
        "tension_max_N",    "tension_min_N",     "arm_angle_max_deg",     "arm_angle_min_deg",
        "tether_angle_mean_deg", "lift_to_drag_max", "lift_to_drag_min", "alpha_eff_max_deg",
        "alpha_eff_min_deg", "kite_speed_max_mps", "relative_wind_max_mps", "tether_power_W",
        "cycles",           "simulated_s",       "orbit_residual",        "orbit_iterations",
        "orbit_multiplier", "rhs_evaluations"};
    return names;
}

const std::vector<std::string_view>& tether_metric_names() {
    static const std::vector<std::string_view> names{"slack_s", "stretch_max_m", "tether_loss_W",
                                                     "aero_relative_power_W"};
    return names;
}

namespace detail {
namespace {
void set_orbit_figures(Metrics& out, const OrbitFigures& orbit) {
    if (orbit.residual) out.set("orbit_residual", *orbit.residual);
    if (orbit.iterations) out.set("orbit_iterations", *orbit.iterations);
    if (orbit.multiplier) out.set("orbit_multiplier", *orbit.multiplier);
}
}  // namespace
}  // namespace detail

namespace detail {

Result cycle_result(Status status, const Model& m, const Sums& s, const Recorder& r, double simulated,
                    const OrbitFigures& orbit) {
    const Params& p = m.p;
    Result res;
    res.status = status;
    Metrics& out = res.metrics;
    const double omF_mean = s.omF / s.T;
    const double V_mean = s.V / s.T;
    const double P = p.WLOAD * p.RF * omF_mean;  // Eq. 24
    const double period = s.T / s.cycles;
    const double engaged = s.eng / s.cycles;
    out.set("power_W", P);
    // The density of Eqs. 30-31: rho, or with the standard atmosphere its density at the
    // kite's height at the mean tether angle.
    const double rho = air_density(p, p.Lt * std::sin(s.phi / s.T));
    out.set("cp", P / (0.5 * rho * V_mean * V_mean * V_mean * p.AK));            // Eq. 30
    out.set("load_normalized", p.WLOAD / (0.5 * rho * V_mean * V_mean * p.AK));  // Eq. 31
    out.set("wind_mean_mps", V_mean);
    out.set("period_s", period);
    out.set("engaged_s", engaged);
    out.set("disengaged_s", period - engaged);
    out.set("flywheel_mean_radps", omF_mean);
    out.set("tension_max_N", r.Ft_max);
    out.set("tension_min_N", r.Ft_min);
    out.set("arm_angle_max_deg", r.th_max / deg);
    out.set("arm_angle_min_deg", r.th_min / deg);
    out.set("tether_angle_mean_deg", s.phi / s.T / deg);
    out.set("lift_to_drag_max", r.ld_max);
    out.set("lift_to_drag_min", r.ld_min);
    out.set("alpha_eff_max_deg", r.ae_max / deg);
    out.set("alpha_eff_min_deg", r.ae_min / deg);
    out.set("kite_speed_max_mps", r.VK_max);
    out.set("relative_wind_max_mps", r.VR_max);
    out.set("tether_power_W", s.PK / s.T);  // Eq. 25 at point A
    if (m.elastic) {
        out.set("slack_s", s.slack / s.cycles);
        out.set("stretch_max_m", r.r_max - p.Lt);
        out.set("tether_loss_W", s.loss / s.T);
        out.set("aero_relative_power_W", s.aero / s.T);
    }
    out.set("cycles", s.cycles);
    out.set("simulated_s", simulated);
    set_orbit_figures(out, orbit);
    return res;
}

Result failure_result(const Failure& f, double simulated, const OrbitFigures& orbit) {
    Result r;
    r.status = f.status;
    r.message = f.message;
    r.metrics.set("simulated_s", simulated);
    set_orbit_figures(r.metrics, orbit);
    return r;
}

}  // namespace detail

namespace {

using namespace detail;

// The second attempt of Newton's method, on a copy of the stepper at the arm minimum the
// march handed over at: the converged result, or nullopt with why it failed in
// `why_not` (empty when no attempt was made), and its iterations. Its work counts whatever its outcome; its
// simulated time counts in simulated_s, not against the march's t_max.
template <class In>
std::optional<Result> newton_again(const Model& m, In& in, Budget& budget, std::vector<TraceRow>* trace,
                                   OrbitSeed* out, const MarchEnd& e, std::string& why_not,
                                   int& iterations) {
    using Solver = OrbitSolver<In>;
    const OrbitSeed seed = make_seed(in.system().section_of(in), e.period, nullptr);
    if (!seed.valid()) return std::nullopt;
    In attempt(in);
    const std::size_t trace_size = trace ? trace->size() : 0;
    Budget second = budget;
    Attempt a = Solver(m, attempt, second, trace, out, Solver::Kind::retry).run(&seed);
    in.steps_taken = attempt.steps_taken;
    iterations = a.iterations;
    if (a.result && a.result->status == Status::converged) return std::move(a.result);
    if (trace) trace->resize(trace_size);
    why_not = a.result ? a.result->message : a.why;
    // The attempt's time is the march's cost, not the march's own time.
    const double spent = (second.spent + attempt.t()) - in.t();
    budget.uncharged += spent - budget.spent;
    budget.spent = spent;
    return std::nullopt;
}
// The march that replaces a failed cold attempt: from rest (so that the answer is the
// converged method's own, whatever state Newton's iterations left), or from the first
// arm minimum `in` sits at, where the converged method would be too.
template <class In>
Result march_instead(const Model& m, In& in, Budget& budget, std::vector<TraceRow>* trace, OrbitSeed* out,
                     const Attempt& failed) {
    in.set_tolerances(m.p.ode_rtol, m.p.ode_atol);
    if (failed.march_from_start) {
        budget.restart(in);
        in.start();
    }
    budget.waive();
    MarchEnd e = march(m, in, !failed.march_from_start, budget, kHandoverDistance);
    int marched = 0;
    std::string second_failed;
    if (e.handed_over) {
        marched = e.minima;
        const std::string cycles = "march reached in " + std::to_string(marched) + " cycles";
        std::string why_not;
        int again = 0;
        if (auto r = newton_again(m, in, budget, trace, out, e, why_not, again)) {
            r->metrics.set("orbit_iterations", failed.iterations + marched + again);
            r->message = failed.why + "; the orbit was found by Newton's method again, from the state a " + cycles;
            return std::move(*r);
        }
        if (!why_not.empty())
            second_failed =
                "; a second attempt of Newton's method, from the state the " + cycles + ", failed: " + why_not;
        e = march(m, in, true, budget);
    }
    Result r = march_result(m, in, e, trace, budget, out, failed.iterations + marched);
    if (r.status == Status::converged)
        r.message = failed.why + "; the orbit was found by marching instead" + second_failed;
    else
        r.message += " (marching, because " + failed.why + second_failed + ")";
    return r;
}

// The orbit method's fallback policy (docs/methods.md, "The orbit method": the fallback policy): a warm start that
// goes wrong is retried cold, so the answer never depends on the seed; where Newton's
// method fails from the cold start, the converged method's march takes over, and once
// it is near its orbit Newton's method has a second attempt from there (a design on
// which Newton fails from rest often has a strongly nonlinear return map far from the
// orbit, and a slow march: multipliers of 0.5 to 0.97). The orbit is the one the march
// approaches, so the answer is still the converged method's to the orbit tolerance. If
// the second attempt fails, the march goes on from where it stopped.
template <class In>
Result run_orbit(const Model& m, In& in, std::vector<TraceRow>* trace, const OrbitSeed* warm, OrbitSeed* out) {
    using Solver = OrbitSolver<In>;
    Budget budget;
    if (warm && warm->valid()) {
        Attempt a = Solver(m, in, budget, trace, out, Solver::Kind::warm).run(warm);
        if (a.result) return std::move(*a.result);
        budget = budget.next_attempt(in);
    }
    Attempt a = Solver(m, in, budget, trace, out, Solver::Kind::cold).run(nullptr);
    if (a.result) return std::move(*a.result);
    return march_instead(m, in, budget, trace, out, a);
}


// The converged method (from a warm seed first, if given: a seed that leads nowhere is
// followed by a start from rest with the whole of t_max) and the paper's procedure.
template <class In>
Result run_marching(const Model& m, In& in, Method method, std::vector<TraceRow>* trace, const OrbitSeed* warm,
                    OrbitSeed* out) {
    Budget budget;
    if (method == Method::converged && warm && warm->valid()) {
        const std::size_t trace_start = trace ? trace->size() : 0;
        in.place(to_section<typename In::System::Coords>(warm->z));
        if (!check_state(in)) {
            Result r = run_converged(m, in, trace, true, budget, out);
            if (r.status == Status::converged) return r;
        }
        if (trace) trace->resize(trace_start);
        budget.restart(in);
        budget.waive();
    }
    in.start();
    if (auto bad = check_state(in)) return failure_result(*bad, budget.total(in));
    if (method == Method::paper) return run_paper(m, in, trace, budget);
    return run_converged(m, in, trace, false, budget, out);
}

// The evaluation with its cost in right-hand sides, whatever its outcome.
template <template <class> class Stepper, class Sys = KiteSystem>
Result run_counted(const Model& m, Method method, std::vector<TraceRow>* trace, const OrbitSeed* warm,
                   OrbitSeed* out) {
    const Sys sys(m);
    Stepper<Sys> in(sys);
    Result r;
    try {
        r = method == Method::orbit ? run_orbit(m, in, trace, warm, out) : run_marching(m, in, method, trace, warm, out);
    } catch (const PolarRangeError& e) {
        // An evaluation outside the polar's table ends the run (there is no value there).
        r = Result{};
        r.status = Status::alpha_out_of_range;
        r.message = std::string(e.what()) + " at t = " + std::to_string(in.t()) + " s";
        r.metrics.set("simulated_s", in.t());
    }
    r.metrics.set("rhs_evaluations", static_cast<double>(sys.rhs_evaluations));
    return r;
}
using ElasticSystem = KiteSystemT<SteadyWind, ElasticTether>;

// The elastic tether's orbit method starts from the rigid tether's orbit, where there is
// one: its section point, with the line stretched to carry the rigid tether's tension
// there and not stretching (V1A = 0), and its period; no Jacobian. Near the stiff limit
// this is close to the elastic orbit, and it spares the start-up transient from rest,
// whose axial oscillation of the line can throw the arm past its limits. An empty seed
// where the rigid tether has no orbit. `rhs` and `simulated` get the rigid solve's cost.
OrbitSeed elastic_seed_from_rigid(const Model& elastic, const OrbitSeed* rigid_warm, double& rhs, double& simulated) {
    Params rigid = elastic.p;
    rigid.tether_EA = 0.0;
    OrbitSeed seed;
    const Result r = simulate(rigid, Method::orbit, nullptr, rigid_warm, &seed);
    rhs = r.metrics.get("rhs_evaluations").value_or(0.0);
    simulated = r.metrics.get("simulated_s").value_or(0.0);
    if (r.status != Status::converged || !seed.valid()) return {};
    const Model m(rigid);
    const KiteSystem sys(m);
    Dopri5<KiteSystem> in(sys);
    in.place(to_section(seed.z));
    OrbitSeed out;
    out.dim = OrbitSeed::kElasticDim;
    std::copy_n(seed.z.begin(), OrbitSeed::kDim, out.z.begin());
    out.z[OrbitSeed::kDim] = std::max(in.a.Ft, 0.0) / elastic.line_k;
    out.z[OrbitSeed::kDim + 1] = 0.0;
    out.period = seed.period;
    return out;
}

}  // namespace

Result simulate(const Params& p, Method method, std::vector<TraceRow>* trace) {
    return simulate(p, method, trace, nullptr, nullptr);
}

Result simulate(const Params& p, Method method, std::vector<TraceRow>* trace, const OrbitSeed* warm,
                OrbitSeed* out) {
    if (method == Method::transient) {
        // The parameters' gust, from the orbit (transient.hpp); `warm` seeds the orbit and
        // `out` gets it.
        TransientResult t = run_transient(p, WindHistory::of(p), 0.0, trace, nullptr, warm, out);
        Result r;
        r.status = t.status;
        r.message = std::move(t.message);
        r.metrics = std::move(t.metrics);
        return r;
    }
    const Model m(p);
    if (out) *out = OrbitSeed{};
    const std::size_t trace_start = trace ? trace->size() : 0;
    const bool dopri5 = integrator_for(p, method) == IntegratorKind::dopri5;
    Result r;
    if (!m.elastic) {
        const OrbitSeed* fit = warm && warm->dim == OrbitSeed::kDim ? warm : nullptr;
        r = dopri5 ? run_counted<Dopri5>(m, method, trace, fit, out) : run_counted<Rk4>(m, method, trace, fit, out);
    } else {
        // A seed of the rigid tether's section seeds only the rigid orbit the elastic
        // tether's orbit method starts from.
        const OrbitSeed* fit = warm && warm->dim == OrbitSeed::kElasticDim ? warm : nullptr;
        OrbitSeed from_rigid;
        double rigid_rhs = 0.0, rigid_s = 0.0;
        if (!fit && method == Method::orbit && dopri5) {
            from_rigid = elastic_seed_from_rigid(m, warm && warm->dim == OrbitSeed::kDim ? warm : nullptr, rigid_rhs,
                                                 rigid_s);
            if (from_rigid.valid()) fit = &from_rigid;
        }
        r = dopri5 ? run_counted<Dopri5, ElasticSystem>(m, method, trace, fit, out)
                   : run_counted<Rk4, ElasticSystem>(m, method, trace, fit, out);
        if (rigid_rhs > 0.0) {
            r.metrics.set("rhs_evaluations", r.metrics.get("rhs_evaluations").value_or(0.0) + rigid_rhs);
            r.metrics.set("simulated_s", r.metrics.get("simulated_s").value_or(0.0) + rigid_s);
        }
    }
    if (trace && !is_success(r.status)) trace->resize(trace_start);
    if (out && !is_success(r.status)) *out = OrbitSeed{};
    return r;
}

std::optional<std::array<double, OrbitSeed::kDim * OrbitSeed::kDim>> return_map_jacobian(
    const Params& p, std::span<const double, OrbitSeed::kDim> z0, JacobianBy by, double step) {
    const Model m(p);
    if (m.elastic) return std::nullopt;  // the elastic tether's section has two more coordinates
    const KiteSystem sys(m);
    Dopri5<KiteSystem> in(sys);
    Budget budget;
    Section z;
    for (int i = 0; i < OrbitSeed::kDim; ++i) z[i] = z0[static_cast<std::size_t>(i)];
    Cycle c{m};
    const auto jacobian = [&]() -> std::optional<std::array<double, OrbitSeed::kDim * OrbitSeed::kDim>> {
        if (return_map(m, in, budget, z, c, {Sampling::none, kInf, by == JacobianBy::variational}))
            return std::nullopt;
        SectionMatrix J = SectionMatrix::Zero();
        if (by == JacobianBy::variational) {
            if (!c.has_J) return std::nullopt;
            J = c.J;
        } else {
            Cycle cp{m}, cm{m};
            for (int j = 0; j < OrbitSeed::kDim; ++j) {
                if (c.z1[j] == z[j]) continue;  // pinned, as the orbit solver treats it
                const double dz = step * std::max(std::abs(z[j]), 1.0);
                Section zp = z, zm = z;
                zp[j] += dz;
                zm[j] -= dz;
                if (return_map(m, in, budget, zp, cp) || return_map(m, in, budget, zm, cm)) return std::nullopt;
                J.col(j) = (cp.z1 - cm.z1) / (2.0 * dz);
            }
        }
        std::array<double, OrbitSeed::kDim * OrbitSeed::kDim> out{};
        for (int i = 0; i < OrbitSeed::kDim; ++i)
            for (int j = 0; j < OrbitSeed::kDim; ++j) out[static_cast<std::size_t>(i * OrbitSeed::kDim + j)] = J(i, j);
        return out;
    };
    try {
        return jacobian();
    } catch (const PolarRangeError&) {
        return std::nullopt;  // a cycle left the polar's table
    }
}

namespace {
template <class Sys>
std::optional<long> cycle_cost(const Model& m, const OrbitSeed& at) {
    const Sys sys(m);
    Dopri5<Sys> in(sys);
    Budget budget;
    Cycle<Sys::kDim> c{m};
    if (return_map(m, in, budget, to_section<typename Sys::Coords>(at.z), c)) return std::nullopt;
    return sys.rhs_evaluations;
}
}  // namespace

std::optional<long> return_map_cost(const Params& p, const OrbitSeed& at) {
    const Model m(p);
    if (at.dim != (m.elastic ? OrbitSeed::kElasticDim : OrbitSeed::kDim)) return std::nullopt;
    return m.elastic ? cycle_cost<ElasticSystem>(m, at) : cycle_cost<KiteSystem>(m, at);
}

void write_trace_csv(std::ostream& out, const std::vector<TraceRow>& rows) {
    out << "t_s,theta_deg,omega_radps,omegaG_radps,omegaF_radps,phi_deg,V2A_mps,Ft_N,alpha_deg,"
           "alpha_eff_deg,gamma_deg,beta_deg,VK_mps,VR_mps,CL,CD,PK_W,PLOAD_W,x_m,z_m,engaged\n";
    out.precision(10);
    for (const auto& r : rows) {
        out << r.t << ',' << r.theta / deg << ',' << r.omega << ',' << r.omegaG << ',' << r.omegaF << ','
            << r.phi / deg << ',' << r.V2A << ',' << r.Ft << ',' << r.alpha / deg << ',' << r.alpha_eff / deg << ','
            << r.gamma / deg << ',' << r.beta / deg << ',' << r.VK << ',' << r.VR << ',' << r.CL << ',' << r.CD
            << ',' << r.PK << ',' << r.PLOAD << ',' << r.x << ',' << r.z << ',' << (r.engaged ? 1 : 0) << '\n';
    }
}

}  // namespace kite
