#include "kite/simulate.hpp"

#include "kite/model.hpp"

#include "integrators.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <stdexcept>
#include <utility>
#include <vector>

#include <Eigen/Dense>
#include <limits>
#include <ostream>
#include <sstream>

namespace kite {

std::string_view method_name(Method m) {
    switch (m) {
        case Method::paper: return "paper";
        case Method::converged: return "converged";
        case Method::orbit: return "orbit";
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
    return method == Method::orbit ? IntegratorKind::dopri5 : IntegratorKind::rk4;
}

bool OrbitSeed::valid() const {
    if (!(period > 0.0) || !std::isfinite(period)) return false;
    for (const double v : z)
        if (!std::isfinite(v)) return false;
    return true;
}

std::array<double, OrbitSeed::kSize> OrbitSeed::to_array() const {
    std::array<double, kSize> a{};
    std::copy(z.begin(), z.end(), a.begin());
    a[kDim] = period;
    std::copy(jacobian.begin(), jacobian.end(), a.begin() + kDim + 1);
    return a;
}

OrbitSeed OrbitSeed::from_array(const std::array<double, kSize>& a) {
    for (const double v : a)
        if (!std::isfinite(v)) throw std::invalid_argument("OrbitSeed: every value must be finite");
    OrbitSeed s;
    std::copy(a.begin(), a.begin() + kDim, s.z.begin());
    s.period = a[kDim];
    std::copy(a.begin() + kDim + 1, a.end(), s.jacobian.begin());
    return s;
}

std::string_view status_name(Status s) {
    switch (s) {
        case Status::converged: return "converged";
        case Status::completed: return "completed";
        case Status::not_converged: return "not_converged";
        case Status::no_oscillation: return "no_oscillation";
        case Status::kite_out_of_range: return "kite_out_of_range";
        case Status::arm_out_of_range: return "arm_out_of_range";
        case Status::unstable_orbit: return "unstable_orbit";
        case Status::solver_failed: return "solver_failed";
        case Status::non_finite: return "non_finite";
    }
    return "unknown";
}

bool is_success(Status s) { return s == Status::converged || s == Status::completed; }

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

nlohmann::ordered_json Metrics::to_json() const {
    nlohmann::ordered_json j = nlohmann::ordered_json::object();
    for (const auto& [k, v] : items_) j[k] = v;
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

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Smallest arm swing (max - min, rad) that counts as an oscillation.
constexpr double kMinSwing = 1e-6;

using namespace detail;

// Extremes and trace rows of the reported cycles.
struct Recorder {
    const Model* m;
    std::vector<TraceRow>* trace;
    double Ft_max = -kInf, Ft_min = kInf, th_max = -kInf, th_min = kInf;
    double ld_max = -kInf, ld_min = kInf, ae_max = -kInf, ae_min = kInf, VK_max = 0.0, VR_max = 0.0;

    void extremes(const State& x, const Aux& a) {
        const double ld = a.CL / a.CD;
        Ft_max = std::max(Ft_max, a.Ft);
        Ft_min = std::min(Ft_min, a.Ft);
        th_max = std::max(th_max, x[TH]);
        th_min = std::min(th_min, x[TH]);
        ld_max = std::max(ld_max, ld);
        ld_min = std::min(ld_min, ld);
        ae_max = std::max(ae_max, a.alpha_eff);
        ae_min = std::min(ae_min, a.alpha_eff);
        VK_max = std::max(VK_max, std::hypot(a.V1, a.V2));
        VR_max = std::max(VR_max, a.VR);
    }

    // The state after a step: its extremes, with those of the step's interior samples
    // (if the stepper took any), and a trace row.
    void sample(const StepperBase& in) {
        const Params& p = m->p;
        const Aux& a = in.a;
        const State& x = in.x;
        for (int i = 0; i < in.n_interior; ++i)
            extremes(in.interior_x[static_cast<std::size_t>(i)], in.interior_a[static_cast<std::size_t>(i)]);
        extremes(x, a);
        if (!trace) return;
        const double VK = std::hypot(a.V1, a.V2);
        TraceRow r{};
        r.t = in.t();
        r.theta = x[TH];
        r.omega = x[OM];
        r.omegaG = p.RC * x[OM] / p.RG;  // Eq. 12
        r.omegaF = x[OMF];
        r.phi = x[PHI];
        r.V2A = x[V2A];
        r.Ft = a.Ft;
        r.alpha = a.alpha;
        r.alpha_eff = a.alpha_eff;
        r.gamma = a.gamma;
        r.beta = x[PHI] + std::atan2(a.V2, a.V1);  // Eq. 20
        r.VK = VK;
        r.VR = a.VR;
        r.CL = a.CL;
        r.CD = a.CD;
        r.PK = a.PK;                          // Eq. 28 at point A
        r.PLOAD = p.WLOAD * p.RF * x[OMF];    // Eq. 29
        r.x = p.RA * std::cos(x[TH]) + p.Lt * std::cos(x[PHI]);
        r.z = p.RA * std::sin(x[TH]) + p.Lt * std::sin(x[PHI]);
        r.engaged = in.mode.engaged;
        trace->push_back(r);
    }
};

struct Failure {
    Status status;
    std::string message;
};

std::string fmt(double v, int precision = 6) {
    std::ostringstream s;
    s.precision(precision);
    s << v;
    return s.str();
}

// Whether the state is still inside the model's valid range.
std::optional<Failure> check_state(const StepperBase& in) {
    const State& x = in.x;
    if (!x.allFinite() || !std::isfinite(in.a.Ft))
        return Failure{Status::non_finite, "the state became non-finite at t = " + fmt(in.t()) +
                                               " s (a light kite or a large one makes the kite's equation stiff: "
                                               "a smaller dt may integrate it)"};
    if (in.step_underflow)
        return Failure{Status::solver_failed, "the adaptive step size fell below 1e-12 s at t = " + fmt(in.t()) +
                                               " s: the equations are too stiff for dopri5 at ode_rtol; "
                                               "integrator=1 (RK4) with a small dt may integrate them"};
    if (x[PHI] <= 0.0 || x[PHI] >= std::numbers::pi)
        return Failure{Status::kite_out_of_range,
                       "the kite reached the ground: tether angle " + fmt(x[PHI] / deg) + " deg at t = " + fmt(in.t()) + " s"};
    if (std::abs(x[TH]) >= 0.5 * std::numbers::pi)
        return Failure{Status::arm_out_of_range,
                       "the rocking arm passed vertical: arm angle " + fmt(x[TH] / deg) + " deg at t = " + fmt(in.t()) + " s"};
    return std::nullopt;
}

// A state that left the valid range in a step that moved an angle by more than 1 rad and
// by more than 10 times what its rate at the step's start gives is the integration blowing
// up, not the kite reaching the ground or the arm passing vertical: a physical exit
// crosses the boundary at the speed it had. (RK4 at dt = 2 ms on stiff designs: on 34 of
// 2,000 random designs it ended so, at tether angles of up to 4e60 deg, and the adaptive
// integrator converges on 7 of them.)
template <class In>
std::optional<Failure> diverged(const In& in, double th0, double ph0, double dth0, double dph0, double h) {
    const auto jumped = [h](double a0, double a1, double rate) {
        const double d = std::abs(a1 - a0);
        return d > 1.0 && d > 10.0 * std::abs(rate) * h;
    };
    const bool tether = jumped(ph0, in.x[PHI], dph0);
    if (!tether && !jumped(th0, in.x[TH], dth0)) return std::nullopt;
    const double from = tether ? ph0 : th0, to = tether ? in.x[PHI] : in.x[TH];
    const std::string hint = In::kAdaptive
                                 ? "the adaptive step did not hold it: a smaller ode_rtol may integrate it"
                                 : "RK4's fixed step is unstable for this design: a smaller dt, or integrator=2 "
                                   "(dopri5, adaptive), may integrate it";
    return Failure{Status::solver_failed, "the integration diverged at t = " + fmt(in.t()) + " s: the " +
                                              std::string(tether ? "tether" : "arm") + " angle jumped from " +
                                              fmt(from / deg) + " to " + fmt(to / deg) + " deg in one step of " +
                                              fmt(h) + " s (" + hint + ")"};
}

// Steps until the arm passes its next minimum (EV_ARM_MIN fired), recording each step if
// `rec` is given. Returns a failure, or nullopt at the minimum. `from_start`: the run
// starts here from its initial state (the start-up transient's first swing).
template <class In>
std::optional<Failure> to_next_minimum(In& in, double t_limit, Recorder* rec, bool from_start = false) {
    const double t_enter = in.t();
    double th_max = in.x[TH];
    bool swingless_is_rest = !from_start;  // whether a minimum with no swing before it ends the run
    for (;;) {
        if (in.t() >= t_limit)
            return Failure{Status::not_converged, "the time limit t_max was reached"};
        if (in.t() - t_enter > kNoOscillationSeconds) {
            if (in.mode.arm_held())
                return Failure{Status::no_oscillation,
                               "the arm reached no new minimum within " + fmt(kNoOscillationSeconds) +
                                   " s and is held at " + fmt(in.x[TH] / deg) +
                                   " deg: the kite's pull does not lift the load through the clutch (t = " +
                                   fmt(in.t()) + " s)"};
            return Failure{Status::no_oscillation, "the arm reached no new minimum within " +
                                                       fmt(kNoOscillationSeconds) + " s (t = " + fmt(in.t()) + " s)"};
        }
        const double th0 = in.x[TH], ph0 = in.x[PHI], dth0 = in.f[TH], dph0 = in.f[PHI], t0 = in.t();
        const EventMask fired = in.step(t_limit);
        if (auto bad = check_state(in)) {
            const bool left = bad->status == Status::kite_out_of_range || bad->status == Status::arm_out_of_range;
            if (left)
                if (auto blown = diverged(in, th0, ph0, dth0, dph0, in.t() - t0)) return blown;
            return bad;
        }
        if (++in.steps_taken > in.max_steps)
            return Failure{Status::not_converged, "the step budget max_steps = " + fmt(static_cast<double>(in.max_steps)) +
                                                      " was used up at t = " + fmt(in.t()) +
                                                      " s (a stiff design takes very short steps)"};
        if (rec) rec->sample(in);
        th_max = std::max(th_max, in.x[TH]);
        if (fired & bit(EV_ARM_MIN)) {
            if (th_max - in.x[TH] >= kMinSwing) return std::nullopt;
            // A minimum without a swing before it is the arm at rest, where omega crosses
            // zero only by rounding (an equilibrium, not a cycle), or the arm caught at
            // rest by the clutch. At the start of a run it may also be a dip: the arm,
            // released at rest or moving down, sinks by a fraction of a microradian before
            // the kite's pull turns it, and swings from there (5 of 2,000 designs drawn as
            // the property test draws them: 3 with an orbit, 2 that leave the valid range).
            // So the first such minimum of a run is passed; a second one with no swing
            // between is rest.
            if (swingless_is_rest)
                return Failure{Status::no_oscillation, "the arm came to rest at " + fmt(in.x[TH] / deg) +
                                                           " deg (t = " + fmt(in.t()) + " s)"};
            swingless_is_rest = true;
            th_max = in.x[TH];
        }
    }
}

// Sums of the cycle integrals over the reported cycles.
struct Sums {
    double T = 0, omF = 0, V = 0, PK = 0, phi = 0, eng = 0;
    int cycles = 0;
    void add(double period, const State& x) {
        T += period;
        omF += x[Q_OMF];
        V += x[Q_V];
        PK += x[Q_PK];
        phi += x[Q_PHI];
        eng += x[Q_ENG];
        ++cycles;
    }
};

void reset_integrals(State& x) { x.tail<N_STATE - kDynamicStates>().setZero(); }

Metrics cycle_metrics(const Model& m, const Sums& s, const Recorder& r, double simulated) {
    const Params& p = m.p;
    Metrics out;
    const double omF_mean = s.omF / s.T;
    const double V_mean = s.V / s.T;
    const double P = p.WLOAD * p.RF * omF_mean;                         // Eq. 24
    const double period = s.T / s.cycles;
    const double engaged = s.eng / s.cycles;
    out.set("power_W", P);
    out.set("cp", P / (0.5 * p.rho * V_mean * V_mean * V_mean * p.AK));  // Eq. 30
    out.set("load_normalized", p.WLOAD / (0.5 * p.rho * V_mean * V_mean * p.AK));  // Eq. 31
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
    out.set("tether_power_W", s.PK / s.T);                             // Eq. 25 at point A
    out.set("cycles", s.cycles);
    out.set("simulated_s", simulated);
    return out;
}

Result fail(const Failure& f, double simulated) {
    Result r;
    r.status = f.status;
    r.message = f.message;
    r.metrics.set("simulated_s", simulated);
    return r;
}

// A cycle of Newton's iteration (a trial step or a finite-difference perturbation) may
// last at most this many times the period of the cycle it departs from.
constexpr double kCycleLimit = 3.0;

// Section distances below this are the rounding noise of the integration (a cycle is
// tens of thousands of steps at a small dt), and so are the ratios between them.
constexpr double kNoiseDistance = 1e-11;

// Distance between the states at two successive arm minima, relative to each state's
// magnitude or its natural unit (1 rad, 1 rad/s, 1 m/s), whichever is larger; the
// period is compared relative to itself.
double section_distance(const State& a, const State& b, double Ta, double Tb) {
    double d = std::abs(Ta - Tb) / std::max(std::abs(Ta), 1e-300);
    for (int i = 0; i < kDynamicStates; ++i)
        d = std::max(d, std::abs(a[i] - b[i]) / std::max({std::abs(a[i]), std::abs(b[i]), 1.0}));
    return d;
}

// The section coordinates of the orbit solver: theta, phi, V2A, omegaF at an arm minimum
// (omega = 0 there by definition).
static_assert(kSectionDim == OrbitSeed::kDim);
using Vec4 = Eigen::Matrix<double, OrbitSeed::kDim, 1>;
using Mat4 = Eigen::Matrix<double, OrbitSeed::kDim, OrbitSeed::kDim>;

Vec4 section_of(const StepperBase& in) {
    Vec4 z;
    z << in.x[TH], in.x[PHI], in.x[V2A], in.caught_at_rest() ? 0.0 : in.x[OMF], in.section_ramp_elapsed(),
        in.section_ramp_from();
    return z;
}

void place(StepperBase& in, const Vec4& z) { in.set_section(z[0], z[1], z[2], z[3], z[4], z[5]); }

Vec4 to_vec(const std::array<double, OrbitSeed::kDim>& a) {
    Vec4 z;
    for (int i = 0; i < OrbitSeed::kDim; ++i) z[i] = a[static_cast<std::size_t>(i)];
    return z;
}

OrbitSeed make_seed(const Vec4& z, double period, const Mat4* J) {
    OrbitSeed s;
    for (int i = 0; i < OrbitSeed::kDim; ++i) s.z[static_cast<std::size_t>(i)] = z[i];
    s.period = period;
    if (J)
        for (int i = 0; i < OrbitSeed::kDim; ++i)
            for (int j = 0; j < OrbitSeed::kDim; ++j)
                s.jacobian[static_cast<std::size_t>(i * OrbitSeed::kDim + j)] = (*J)(i, j);
    return s;
}

// Time already simulated before the integrator's clock last restarted, so that
// simulated_s counts the whole evaluation, and how much of it t_max does not count: a
// march that starts again from rest (the orbit method's fallback, a converged run whose
// warm start led nowhere) has the whole of t_max, as a converged run from rest has, so
// that its outcome is that run's own.
struct Budget {
    double spent = 0.0;
    double uncharged = 0.0;
    double total(const StepperBase& in) const { return spent + in.t(); }
    double limit(const Params& p) const { return p.t_max - (spent - uncharged); }
    // The work so far no longer counts against t_max.
    void waive() { uncharged = spent; }
};

// A march that may hand the orbit back to Newton's method (the orbit method's fallback):
// once the estimated distance from the orbit is at most `distance` at an arm minimum in a
// section mode, the march stops there, with `in` at that minimum, and sets `taken`.
struct Handover {
    double distance = 0.0;
    bool taken = false;
    int cycles = 0;       // the march's cycles so far
    double period = 0.0;  // the last one's period, s
};

// The time-marching converged method. `at_minimum`: `in` already sits at an arm minimum
// (a warm start, or the orbit solver's fallback); otherwise the first minimum ends the
// start-up transient's first swing.
template <class In>
Result run_converged(const Model& m, In& in, std::vector<TraceRow>* trace, bool at_minimum, Budget& budget,
                     OrbitSeed* out, Handover* handover = nullptr) {
    const Params& p = m.p;
    if (!at_minimum)
        if (auto bad = to_next_minimum(in, budget.limit(p), nullptr, true)) return fail(*bad, budget.total(in));
    // Each cycle starts the adaptive integrator afresh at its arm minimum, as the orbit
    // method's return map does, so that the march iterates a map of the state alone;
    // otherwise the step sizes carried from cycle to cycle keep it from repeating itself
    // to the orbit tolerance and shift its fixed point by the integration error.
    reset_integrals(in.x);
    in.restart_at_section();
    State prev = in.x;
    Clock t_prev = in.clock;
    double T_prev = 0.0;
    std::deque<double> ratios;  // successive distance ratios: the return map's contraction
    std::deque<double> measured;  // the latest ones above the noise floor
    double d_prev = 0.0, residual = kInf, multiplier = kInf;
    int n_min = 1;
    for (;;) {
        if (auto bad = to_next_minimum(in, budget.limit(p), nullptr)) {
            Result r = fail(*bad, budget.total(in));
            if (std::isfinite(residual)) r.metrics.set("orbit_residual", residual);
            return r;
        }
        ++n_min;
        const double T = in.clock.since(t_prev);
        if (n_min >= 3) {
            const double d = section_distance(in.x, prev, T, T_prev);
            if (d_prev > 0.0) {
                ratios.push_back(d / d_prev);
                if (ratios.size() > 4) ratios.pop_front();
                // Above rounding noise, the ratio estimates the slowest multiplier.
                if (d > kNoiseDistance && d_prev > kNoiseDistance) {
                    multiplier = d / d_prev;
                    measured.push_back(multiplier);
                    if (measured.size() > 4) measured.pop_front();
                }
            }
            d_prev = d;
            // The error of the latest state is about d lambda/(1-lambda) for a
            // contraction lambda; use the largest recent ratio to stay on the safe side.
            // Near the noise floor the ratios are rounding noise (often above 1), and the
            // contraction is the one last measured above it.
            double lambda = ratios.empty() ? 1.0 : *std::max_element(ratios.begin(), ratios.end());
            if (d <= kNoiseDistance && measured.size() >= 2) {
                const double m_max = *std::max_element(measured.begin(), measured.end());
                if (m_max < 1.0) lambda = m_max;
            }
            residual = lambda < 1.0 ? d / (1.0 - lambda) : kInf;
            const bool converged = (ratios.size() >= 4 && residual <= p.orbit_rtol) || d <= 1e-3 * p.orbit_rtol;
            if (converged) {
                residual = std::min(residual, d);
                break;
            }
            if (handover && ratios.size() >= 4 && residual <= handover->distance && in.in_section_mode()) {
                handover->taken = true;
                handover->cycles = n_min;
                handover->period = T;
                return Result{};
            }
        }
        prev = in.x;
        t_prev = in.clock;
        T_prev = T;
        reset_integrals(in.x);
        in.restart_at_section();
    }

    // Report the orbit's next whole cycle.
    reset_integrals(in.x);
    in.restart_at_section();
    const Vec4 z0 = section_of(in);
    const bool seedable = in.in_section_mode();
    Recorder rec{&m, trace};
    rec.sample(in);
    const Clock t0 = in.clock;
    in.interior_samples = StepperBase::kMaxInterior;
    const auto bad_report = to_next_minimum(in, kInf, &rec);
    in.interior_samples = 0;
    if (bad_report) return fail(*bad_report, budget.total(in));
    Sums sums;
    sums.add(in.clock.since(t0), in.x);
    Result r;
    r.status = Status::converged;
    r.metrics = cycle_metrics(m, sums, rec, budget.total(in));
    r.metrics.set("orbit_residual", residual);
    r.metrics.set("orbit_iterations", n_min);
    if (std::isfinite(multiplier)) r.metrics.set("orbit_multiplier", multiplier);
    if (out && seedable) *out = make_seed(z0, sums.T, nullptr);
    return r;
}

template <class In>
Result run_paper(const Model& m, In& in, std::vector<TraceRow>* trace) {
    const Params& p = m.p;
    // Discard t_discard seconds, then start at the next arm minimum.
    bool first = true;
    do {
        if (auto bad = to_next_minimum(in, p.t_max, nullptr, first)) return fail(*bad, in.t());
        first = false;
    } while (in.t() < p.t_discard);
    reset_integrals(in.x);
    Recorder rec{&m, trace};
    rec.sample(in);
    Sums sums;
    in.interior_samples = StepperBase::kMaxInterior;
    for (int k = 0; k < static_cast<int>(p.paper_cycles); ++k) {
        const Clock t0 = in.clock;
        if (auto bad = to_next_minimum(in, p.t_max, &rec)) return fail(*bad, in.t());
        sums.add(in.clock.since(t0), in.x);
        reset_integrals(in.x);
    }
    in.interior_samples = 0;
    Result r;
    r.status = Status::completed;
    r.metrics = cycle_metrics(m, sums, rec, in.t());
    return r;
}

using StepLog = std::vector<StepperBase::LoggedStep>;

// Logs of cycles that are done with, kept for the next cycles on this thread with their
// capacity: a log of a cycle at ode_rtol is about 100 kB, and allocating it afresh for
// every evaluation (and touching new pages) cost more than the log saves.
thread_local std::vector<StepLog> spare_logs;

// One cycle of the return map P: section state z -> the section state at the next arm
// minimum, with the cycle's period, integrals and extremes. The map always starts the
// integrator the same way (clock at zero, the same first step), so P is a deterministic
// function of z alone: the finite differences of the Jacobian see no noise from history.
struct Cycle {
    explicit Cycle(const Model& m) : rec{&m, nullptr} {}
    Cycle(Cycle&&) = default;
    Cycle& operator=(Cycle&&) = default;
    Cycle(const Cycle&) = delete;
    Cycle& operator=(const Cycle&) = delete;
    ~Cycle() {
        if (log.capacity() == 0) return;
        log.clear();
        spare_logs.push_back(std::move(log));
    }
    Vec4 z1 = Vec4::Zero();
    Sums sums;
    Recorder rec;
    bool interior = false;  // its extremes include the steps' interior samples
    bool logged = false;    // its steps are in `log`, to be sampled inside if it is reported
    StepLog log;
    // The map's Jacobian at z from the cycle's variational equations, when asked for and
    // the cycle stayed in the modes they follow (has_J).
    bool has_J = false;
    Mat4 J = Mat4::Zero();
};

// How a cycle samples its extremes: not at all (a cycle that is never reported: a
// finite difference, a cycle at the coarse tolerance), inside its steps as it runs (the
// reported cycle run again for a trace), or from its logged steps afterwards, if it
// turns out to be the one reported (sample_logged).
enum class Sampling { none, inside, logged };

// `max_period`: a cycle that has not reached the next minimum by then has failed (a trial
// step or a perturbation of Newton's that fell into another regime, such as an arm held
// for good), instead of running on to the no-oscillation limit or t_max.
// `jacobian`: the cycle also integrates its variational equations (Dormand-Prince only),
// for c.J.
template <class In>
std::optional<Failure> return_map(const Model& m, In& in, Budget& budget, const Vec4& z, Cycle& c,
                                  Sampling sampling = Sampling::none, double max_period = kInf,
                                  bool jacobian = false) {
    budget.spent += in.t();
    place(in, z);
    in.restart_at_section();
    c.has_J = false;
    if (auto bad = check_state(in)) return bad;
    StepperBase::Sensitivity sens;
    if (In::kAdaptive && jacobian) {
        in.start_sensitivity(sens);
        if (sens.ok) in.sens = &sens;
    }
    c.sums = Sums{};
    c.rec = Recorder{&m, c.rec.trace};
    c.interior = sampling == Sampling::inside;
    c.logged = sampling == Sampling::logged;
    // Only a cycle with interior samples is ever reported (run_orbit samples a logged
    // one afterwards, and runs any other again), so only such a cycle, or one that
    // writes a trace, records its extremes as it runs; a logged one records its start
    // now and the rest from its log.
    Recorder* rec = c.interior || c.rec.trace ? &c.rec : nullptr;
    if (rec || c.logged) c.rec.sample(in);
    c.log.clear();
    if (c.logged) {
        if (c.log.capacity() == 0) {
            if (!spare_logs.empty()) {
                c.log = std::move(spare_logs.back());
                spare_logs.pop_back();
            } else {
                c.log.reserve(256);  // a cycle at ode_rtol: about 150 steps
            }
        }
        in.log = &c.log;
    }
    in.interior_samples = c.interior ? StepperBase::kMaxInterior : 0;
    const double limit = budget.limit(m.p);
    auto bad = to_next_minimum(in, std::min(limit, max_period), rec);
    in.interior_samples = 0;
    in.log = nullptr;
    const bool with_J = in.sens != nullptr;
    in.sens = nullptr;
    if (bad && max_period < limit && in.t() >= max_period)
        bad = Failure{Status::not_converged, "a cycle of Newton's iteration took longer than " + fmt(max_period) +
                                                 " s, " + fmt(kCycleLimit) + " times the period it started from"};
    if (bad) return bad;
    if (!in.in_section_mode())
        return Failure{Status::not_converged, "the orbit reached its next arm minimum in another mode"};
    c.z1 = section_of(in);
    c.sums.add(in.clock.since(Clock{}), in.x);
    if (with_J && sens.ok && sens.at_minimum) {
        // The section coordinates at the minimum: the state's, and the shift's elapsed
        // time (t* minus its start) and starting alpha while it is in progress.
        c.J.row(0) = sens.D_min.col(TH).transpose();
        c.J.row(1) = sens.D_min.col(PHI).transpose();
        c.J.row(2) = sens.D_min.col(V2A).transpose();
        c.J.row(3) = sens.D_min.col(OMF).transpose();
        if (in.shifting()) {
            c.J.row(4) = (sens.dt_min - sens.C_min.col(0)).transpose();
            c.J.row(5) = sens.C_min.col(1).transpose();
        } else {
            c.J.row(4).setZero();
            c.J.row(5).setZero();
        }
        // As the finite differences do: a coordinate the map returns bit for bit is
        // pinned by the mode, and its column is never used.
        for (int j = 0; j < OrbitSeed::kDim; ++j)
            if (c.z1[j] == z[j]) c.J.col(j).setZero();
        c.has_J = c.J.allFinite();
    }
    return std::nullopt;
}

// The interior samples of a logged cycle, now that it is the one reported: the extremes
// it would have had with interior samples taken as it ran, to the last bit.
template <class In>
void sample_logged(const In& in, Cycle& c) {
    in.replay_samples(c.log, [&](const State& x, const Aux& a) { c.rec.extremes(x, a); });
    c.interior = true;
}

// Newton's method on the return map at the arm-minimum section (DESIGN.md: a Newton step
// on the periodic orbit, Eigen for the small linear algebra). The fixed point z* = P(z*)
// is found from G(z) = P(z) - z: the Jacobian of P comes from forward differences (or a
// warm seed) and is then kept up to date by Broyden's rank-one updates, so each
// iteration costs one cycle. The estimated distance of z from the orbit is the scaled
// Newton step |(I - J)^-1 (P(z) - z)|; the cycle from z is reported once that meets
// orbit_rtol. If Newton fails (no convergence within orbit_max_iter, or a cycle that
// leaves the section mode), the orbit is marched to as by the converged method.
// Trust region of the Newton step, in the scaled norm: its first radius, and its bounds.
// A step that the radius shortened and that the map accepted at full length doubles it;
// a plain cycle taken instead of a step halves it. (With a fixed radius of 1, and the
// shortest of four halvings accepted when none reduced the residual, Newton wandered on
// 800 of the 1170 designs that an earlier run of studies/optimize/design_v6.json
// evaluated and fell back to marching; with this step control on 48 (at 20 iterations;
// 28 at orbit_max_iter = 40, the default). Plain cycles with a fixed radius of 1 left
// 177, a fixed radius of 0.25 without plain cycles 796.)
constexpr double kTrustFirst = 0.25;
constexpr double kTrustMin = 0.05;
constexpr double kTrustMax = 1.0;
// The orbit method's coarse phase: its integration tolerance, and the estimated distance
// from the coarse orbit at which it hands over to ode_rtol. Since the fine phase starts
// on the exact Jacobian of its first cycle (variational equations), the hand-over can
// come early: 3e-4 and 1e-3 take 4,988 right-hand sides at the bench's median and 6,536
// on average over 201 designs drawn from its ranges, against 5,617 and 7,601 at 1e-4
// and 3e-5 (1e-4 and 1e-3: 5,258 and 7,123; 1e-3 and 1e-3: 5,543 and 6,848). (With
// finite differences and Broyden's updates alone, a coarse tolerance of 1e-3 let Newton
// wander: 15 iterations on a test design that takes 8, and a stable fixed point on the
// design whose only orbit found at 1e-4 is unstable.)
constexpr double kCoarseTol = 3e-4;
constexpr double kCoarseSwitch = 1e-3;
constexpr int kRefreshes = 3;
constexpr int kWarmupCycles = 1;
// The fallback march hands the orbit back to Newton's method at this estimated distance
// from it, and that second attempt has at most this many iterations. (Of the 1170 designs
// an earlier run of studies/optimize/design_v6.json evaluated, the 25 on which Newton ran
// out of iterations from the cold start and the march converged took 3 to 5 iterations
// from the march's state at 1e-2, 2 to 3 at 1e-3, where march and attempt cost 29 % more.
// With the handover at 1e-2, the 27 fallbacks of that run that had been marched to the
// end take 0.57 s together instead of 1.21 s.)
constexpr double kHandoverDistance = 1e-2;
constexpr int kRetryMaxIter = 10;

// The second attempt of Newton's method, from the state the fallback march reached:
// `spent` is the time simulated before it. It never falls back itself (neither to a cold
// start nor to marching); it fails instead, and the march goes on.
struct Retry {
    double spent = 0.0;
    double uncharged = 0.0;  // of which t_max does not count (the march's Budget)
};

template <class In>
Result run_orbit(const Model& m, In& in, std::vector<TraceRow>* trace, const OrbitSeed* warm, OrbitSeed* out,
                 const Retry* retry = nullptr) {
    const Params& p = m.p;
    Budget budget;
    if (retry) budget = Budget{retry->spent, retry->uncharged};
    // Relative step of the forward differences: large against the integrator's error
    // (ode_rtol), small against the map's curvature.
    const double fd_step = std::clamp(std::sqrt(p.ode_rtol) * 1e-1, 1e-7, 1e-4);
    const bool use_warm = warm && warm->valid();
    Vec4 z;
    Mat4 J = Mat4::Zero();
    bool have_J = false;

    // The second attempt's failure: the march it started from goes on.
    const auto give_up = [&](const std::string& why) {
        Result r;
        r.status = Status::not_converged;
        r.message = why;
        r.metrics.set("simulated_s", budget.total(in));
        return r;
    };
    // A warm start that goes wrong is retried cold, so the answer never depends on it
    // (the second attempt gives up instead, through `march`).
    const auto cold = [&](double spent) {
        Result r = run_orbit(m, in, trace, nullptr, out);
        if (auto s = r.metrics.get("simulated_s")) r.metrics.set("simulated_s", *s + spent);
        return r;
    };
    // The fallback: the converged method's march. `from_start` restarts it from the
    // initial state, so that the answer is the converged method's own, whatever state
    // Newton's iterations left behind; otherwise `in` sits at the first arm minimum of
    // the cold start, where the converged method would be too.
    // Once the march is near its orbit, Newton's method has a second attempt from there
    // (a design on which Newton fails from the cold start often has a strongly nonlinear
    // return map far from the orbit, and a slow march: multipliers of 0.5 to 0.97). The
    // orbit is the one the march approaches, so the answer is still the converged
    // method's to the orbit tolerance. If the attempt fails, the march goes on from where
    // it stopped; the attempt's simulated time counts in simulated_s, not against the
    // march's t_max.
    const auto march = [&](int iterations, const std::string& why, bool from_start) {
        if (retry) return give_up(why);
        in.set_tolerances(p.ode_rtol, p.ode_atol);
        if (from_start) {
            budget.spent += in.t();
            in.start();
        }
        budget.waive();
        Handover handover{kHandoverDistance};
        Result r = run_converged(m, in, trace, !from_start, budget, out, &handover);
        const int marched = handover.cycles;
        std::string second_failed;
        if (handover.taken) {
            const OrbitSeed seed = make_seed(section_of(in), handover.period, nullptr);
            if (seed.valid()) {
                In attempt(in);
                const std::size_t trace_size = trace ? trace->size() : 0;
                const Retry second{budget.spent, budget.uncharged};
                Result rr = run_orbit(m, attempt, trace, &seed, out, &second);
                // The attempt's work counts, whatever its outcome.
                in.steps_taken = attempt.steps_taken;
                in.rhs_evaluations = attempt.rhs_evaluations;
                if (rr.status == Status::converged) {
                    rr.metrics.set("orbit_iterations",
                                   iterations + marched + rr.metrics.get("orbit_iterations").value_or(0.0));
                    rr.message = why + "; the orbit was found by Newton's method again, from the state a march reached in " +
                                 std::to_string(marched) + " cycles";
                    return rr;
                }
                if (trace) trace->resize(trace_size);
                // The attempt's time is the march's cost, not the march's own time.
                const double spent = rr.metrics.get("simulated_s").value_or(budget.total(in)) - in.t();
                budget.uncharged += spent - budget.spent;
                budget.spent = spent;
                second_failed = "; a second attempt of Newton's method, from the state the march reached in " +
                                std::to_string(marched) + " cycles, failed: " + rr.message;
            }
            r = run_converged(m, in, trace, true, budget, out);
        }
        r.metrics.set("orbit_iterations", iterations + marched + r.metrics.get("orbit_iterations").value_or(0.0));
        if (r.status == Status::converged)
            r.message = why + "; the orbit was found by marching instead" + second_failed;
        else
            r.message += " (marching, because " + why + second_failed + ")";
        return r;
    };

    // A start away from the orbit (a cold start, or a warm start from a neighbour's
    // orbit) first converges on the map integrated at a coarse tolerance (a cycle costs
    // about half as much), Jacobian included; the last few iterations then run at
    // ode_rtol. (A warm start at ode_rtol throughout: 5,213 right-hand sides and 4
    // iterations on the bench's warm baseline, against 3,209 and 2.) Inexact Newton: the
    // coarse phase only has to bring z close, so its integration error does not reach the
    // answer. The start-up transient
    // to the first minimum runs at the coarse tolerance too (3 % of the bench's right-hand
    // sides at the median, 8 % on average). Where it fails, or ends outside a section mode,
    // the converged method's own transient at ode_rtol decides: the transient is run again
    // at ode_rtol, or the march starts from rest.
    bool coarse = In::kAdaptive && p.ode_rtol < kCoarseTol;
    const auto set_coarse = [&] { in.set_tolerances(kCoarseTol, std::max(p.ode_atol, kCoarseTol)); };

    if (use_warm) {
        z = to_vec(warm->z);
        for (int i = 0; i < OrbitSeed::kDim; ++i)
            for (int j = 0; j < OrbitSeed::kDim; ++j)
                J(i, j) = warm->jacobian[static_cast<std::size_t>(i * OrbitSeed::kDim + j)];
        have_J = J.allFinite() && J.cwiseAbs().maxCoeff() > 0.0;
    } else {
        in.start();
        if (auto bad = check_state(in)) return fail(*bad, 0.0);
        if (coarse) set_coarse();
        bool transient_coarse = coarse;
        if (auto bad = to_next_minimum(in, budget.limit(p), nullptr, true)) {
            if (!transient_coarse) return fail(*bad, budget.total(in));
            // Again at ode_rtol, as the converged method runs it: its outcome is the answer.
            transient_coarse = false;
            in.set_tolerances(p.ode_rtol, p.ode_atol);
            budget.spent += in.t();
            in.start();
            if (auto again = to_next_minimum(in, budget.limit(p), nullptr, true))
                return fail(*again, budget.total(in));
        }
        reset_integrals(in.x);
        if (!in.in_section_mode())
            return march(0,
                         "the arm minimum is not in a section mode of the Newton solver (clutch free, or just "
                         "engaged on a flywheel at rest)",
                         transient_coarse);
        z = section_of(in);
        if (coarse) set_coarse();
        // One plain cycle first lets the fast modes (multipliers about 0.1) die out, so
        // that the Jacobian is taken where the map is closer to linear.
        for (int k = 0; k < kWarmupCycles; ++k) {
            Cycle cw{m};
            if (return_map(m, in, budget, z, cw)) break;
            z = cw.z1;
        }
    }

    Vec4 scale;
    for (int i = 0; i < OrbitSeed::kDim; ++i) scale[i] = std::max(std::abs(z[i]), 1.0);
    const auto norm = [&](const Vec4& v) { return v.cwiseQuotient(scale).cwiseAbs().maxCoeff(); };

    Cycle c{m};
    if (coarse) set_coarse();
    // The first cycle's variational equations give J (and replace a warm seed's, which
    // is the neighbour's).
    if (auto bad = return_map(m, in, budget, z, c, coarse ? Sampling::none : Sampling::logged, kInf, true)) {
        if (use_warm && !retry) return cold(budget.total(in));
        return march(0, "the first cycle failed: " + bad->message, true);
    }
    // The Jacobian of the map at z by forward differences, P(z) being c.z1. Returns the
    // failure of a perturbed cycle, if any.
    Cycle cj{m};
    const auto fd_jacobian = [&](const Vec4& z0, const Cycle& c0) -> std::optional<Failure> {
        J.setZero();
        for (int j = 0; j < OrbitSeed::kDim; ++j) {
            // A coordinate the map returns bit for bit is pinned by the mode (a shift that
            // is over, or one that started from a fully reached alpha_dsc): its row of J
            // is zero, so the Newton step never moves it and its column is never used.
            if (c0.z1[j] == z0[j]) continue;
            Vec4 zj = z0;
            const double dz = fd_step * scale[j];
            zj[j] += dz;
            if (auto bad = return_map(m, in, budget, zj, cj, Sampling::none, kCycleLimit * c0.sums.T)) return bad;
            J.col(j) = (cj.z1 - c0.z1) / dz;
        }
        return std::nullopt;
    };
    if (c.has_J) {
        J = c.J;
        have_J = true;
    }
    if (!have_J)
        if (auto bad = fd_jacobian(z, c)) {
            if (use_warm && !retry) return cold(budget.total(in));
            return march(0, "a finite-difference cycle failed: " + bad->message, true);
        }

    const int max_iter = retry ? std::min(kRetryMaxIter, static_cast<int>(p.orbit_max_iter))
                               : static_cast<int>(p.orbit_max_iter);
    int iterations = 0, refreshes = 0;
    // Whether the fine phase still solves with the J the coarse phase converged on,
    // without Broyden's updates (see the update below).
    bool keep_J = false;
    double trust = kTrustFirst;
    double residual = kInf;
    Vec4 r = c.z1 - z;
    Cycle cn{m};  // the next iterate's cycle
    for (;;) {
        const Vec4 step = (Mat4::Identity() - J).partialPivLu().solve(r);
        residual = step.allFinite() ? norm(step) : kInf;
        if (coarse && (residual <= kCoarseSwitch || iterations >= max_iter / 2)) {
            // Near the coarse orbit: from here on the map is integrated at ode_rtol, and
            // only its residual counts for convergence. The coarse phase's last Newton
            // step is taken without a coarse cycle to check it (the fine map's first
            // cycle does), and the fine phase starts on the coarse phase's J. That first
            // cycle is not logged: it is off the fine orbit by the difference between the
            // coarse and the fine map, 3e-6 on the baseline (if it were the last, it
            // would be run again for its samples; it was on none of 423 designs).
            coarse = false;
            keep_J = residual <= kCoarseSwitch;
            if (keep_J) z += step;
            in.set_tolerances(p.ode_rtol, p.ode_atol);
            if (auto bad = return_map(m, in, budget, z, c, Sampling::none, kInf, true))
                return march(iterations, bad->message, true);
            if (c.has_J) {
                J = c.J;
                keep_J = true;
            }
            r = c.z1 - z;
            continue;
        }
        if (!coarse && residual <= p.orbit_rtol) {
            // The map jumps where the flywheel comes to rest: a cycle from a flywheel that
            // still turns at the minimum, however slowly, starts with the clutch free,
            // and one from a flywheel at rest starts caught by the clutch (section_of
            // reads 0 then). A cycle that ends caught at rest from a z whose flywheel
            // turns is within the tolerance of z only across that jump, not at an orbit
            // (one paper-study point at a coarse tolerance of 1e-3: omegaF 6.5e-10 rad/s,
            // cp 2.3e-5 off): the iteration goes on from the flywheel at rest. (A z with
            // omegaF below 0 is placed at rest already: its cycle is the one from 0.)
            if (c.z1[3] == 0.0 && z[3] > 0.0) {
                z[3] = 0.0;
                if (auto bad = return_map(m, in, budget, z, c, Sampling::logged))
                    return march(iterations, bad->message, true);
                r = c.z1 - z;
                continue;
            }
            break;
        }
        if (iterations >= max_iter || !std::isfinite(residual)) {
            if (use_warm && !retry) return cold(budget.total(in));
            // No step at all: I - J is singular, a multiplier of exactly 1 (the flywheel
            // that the arm never catches moves by the same amount whatever it starts at).
            return march(iterations,
                         std::isfinite(residual)
                             ? "Newton's method on the return map did not converge in " + std::to_string(iterations) +
                                   " iterations (estimated distance " + fmt(residual) + ")"
                             : "Newton's method on the return map found no step after " + std::to_string(iterations) +
                                   " iterations: the map's Jacobian has a multiplier of 1",
                         true);
        }
        ++iterations;
        // Far from the orbit the map is far from linear: a step is at most `trust` in the
        // scaled norm (each coordinate's own magnitude, or its unit).
        const bool limited = residual > trust;
        Vec4 dz = limited ? Vec4(step * (trust / residual)) : step;
        // Any cycle at ode_rtol may be the one reported: it logs its steps.
        const Sampling sampling = coarse ? Sampling::none : Sampling::logged;
        // A step that does not reduce the residual is halved once. If the half does not
        // either, the linear model is poor here, and the iteration takes a plain cycle
        // instead, z <- P(z): what marching does, a contraction on a stable orbit, and a
        // secant for the Jacobian like any other step.
        bool ok = false;
        for (int k = 0; k < 2 && !ok; ++k) {
            const auto bad = return_map(m, in, budget, z + dz, cn, sampling, kCycleLimit * c.sums.T);
            ok = !bad && norm(cn.z1 - (z + dz)) < std::max(norm(r), 4.0 * p.orbit_rtol);
            if (ok && k == 0 && limited) trust = std::min(2.0 * trust, kTrustMax);
            if (!ok) dz *= 0.5;
        }
        if (!ok) {
            trust = std::max(0.5 * trust, kTrustMin);
            dz = c.z1 - z;
            if (return_map(m, in, budget, z + dz, cn, sampling)) {
                if (use_warm && !retry) return cold(budget.total(in));
                return march(iterations, "no Newton step on the return map stayed in the section mode", true);
            }
        }
        // Progress check: a residual that fell by less than a tenth of what the linear
        // model promised for the step taken means the Jacobian has gone stale (rank-one
        // updates cannot follow a map that bends or kinks), so it is recomputed by finite
        // differences at the new point, at most kRefreshes times. A Newton step cut to a
        // fraction theta of its length promises a fall to (1 - theta) |r|; a full step or
        // a plain cycle, a fall to zero. (Measured against a full step's promise, every
        // short step far from the orbit counted as stalled and cost a fresh Jacobian.)
        const double theta = ok ? std::min(1.0, norm(dz) / residual) : 1.0;
        const double r_next = norm(cn.z1 - (z + dz));
        const bool stalled = r_next > (1.0 - 0.1 * theta) * norm(r) && refreshes < kRefreshes;
        // Good Broyden update in scaled coordinates: J_s += (dG_s - J_s dz_s) dz_s^T / |dz_s|^2.
        // A step far below the integrator's error level carries no information about J,
        // only noise, so the update is skipped then. Steps down to a tenth of the
        // tolerance still teach it: with the fine phase's updates kept (they were skipped
        // below ten times the tolerance), one bench point's fine iterations fall from 9 to
        // 4, and the bench's right-hand sides by 4 %, with the same worst cp error.
        // After the switch to ode_rtol, though, the fine phase keeps the J it starts on
        // (its first cycle's, from the variational equations, or else the coarse phase's)
        // for as long as each step at least halves the residual. The coarse phase's J,
        // taken at the warm-up point and Broyden-updated, was accurate but for the omegaF
        // row on the baseline (an entry off by 59: the map's change between the warm-up
        // point and the orbit), and an update along the first fine step corrected that
        // row along the step alone and spoiled the rest (fine residuals 3.5e-6, 3.1e-7,
        // 6.8e-10 without updates; 3.5e-6, 3.1e-7, 3.9e-8, 9.5e-12 with them). Kept for
        // good, the J fails where the fine phase starts far off: a test design whose
        // coarse phase did not converge needs the updates.
        if (!coarse && keep_J && !(r_next <= 0.5 * norm(r))) keep_J = false;
        const Vec4 dzs = dz.cwiseQuotient(scale);
        if (stalled) {
            ++refreshes;
            // The cycle from z + dz again, with its variational equations (the same cycle
            // to the last bit), or else finite differences there.
            Cycle cv{m};
            if (!return_map(m, in, budget, z + dz, cv, Sampling::none, kInf, true) && cv.has_J) J = cv.J;
            else if (auto bad = fd_jacobian(z + dz, cn)) {
                if (use_warm && !retry) return cold(budget.total(in));
                return march(iterations, "a finite-difference cycle failed: " + bad->message, true);
            }
        } else if (!(keep_J && !coarse) && dzs.cwiseAbs().maxCoeff() > 0.1 * (coarse ? kCoarseTol : p.ode_rtol)) {
            const Vec4 dPs = (cn.z1 - c.z1).cwiseQuotient(scale);
            Mat4 Js = scale.cwiseInverse().asDiagonal() * J * scale.asDiagonal();
            Js += (dPs - Js * dzs) * dzs.transpose() / dzs.squaredNorm();
            J = scale.asDiagonal() * Js * scale.cwiseInverse().asDiagonal();
        }
        z += dz;
        std::swap(c, cn);  // cn's buffers are reused by the next iteration
        r = c.z1 - z;
    }

    // Stability: the largest multiplier of the return map (its Jacobian's eigenvalues).
    // Broyden's updates can leave a spurious eigenvalue in J (one bench point showed 1.92
    // beside its true 0.74), so an orbit is called unstable only by a Jacobian computed
    // afresh, by finite differences at the orbit.
    double multiplier = Eigen::EigenSolver<Mat4>(J, false).eigenvalues().cwiseAbs().maxCoeff();
    if (!(multiplier < 1.0)) {
        if (auto bad = fd_jacobian(z, c)) {
            if (use_warm && !retry) return cold(budget.total(in));
            return march(iterations, "a finite-difference cycle at the orbit failed: " + bad->message, true);
        }
        multiplier = Eigen::EigenSolver<Mat4>(J, false).eigenvalues().cwiseAbs().maxCoeff();
    }
    if (!(multiplier < 1.0)) {
        if (use_warm && !retry) return cold(budget.total(in));
        Result res;
        res.status = Status::unstable_orbit;
        res.message = "a periodic orbit exists but is unstable: the largest multiplier of its return map is " +
                      fmt(multiplier) + " (the system does not settle on it)";
        res.metrics.set("simulated_s", budget.total(in));
        res.metrics.set("orbit_residual", residual);
        res.metrics.set("orbit_iterations", iterations);
        res.metrics.set("orbit_multiplier", multiplier);
        return res;
    }
    if (trace) {  // the reported cycle again (return_map is deterministic), recorded
        c.rec = Recorder{&m, trace};
        if (auto bad = return_map(m, in, budget, z, c, Sampling::inside)) return fail(*bad, budget.total(in));
    } else if (!c.interior) {
        if (c.logged) sample_logged(in, c);
        else if (auto bad = return_map(m, in, budget, z, c, Sampling::inside)) return fail(*bad, budget.total(in));
    }
    Result res;
    res.status = Status::converged;
    res.metrics = cycle_metrics(m, c.sums, c.rec, budget.total(in));
    res.metrics.set("orbit_residual", residual);
    res.metrics.set("orbit_iterations", iterations);
    res.metrics.set("orbit_multiplier", multiplier);
    if (out) *out = make_seed(z, c.sums.T, &J);
    return res;
}

template <class In>
Result run_method(const Model& m, In& in, Method method, std::vector<TraceRow>* trace, const OrbitSeed* warm,
                  OrbitSeed* out) {
    if (method == Method::orbit) return run_orbit(m, in, trace, warm, out);
    Budget budget;
    if (method == Method::converged && warm && warm->valid()) {
        const std::size_t trace_start = trace ? trace->size() : 0;
        place(in, to_vec(warm->z));
        in.restart_at_section();
        if (!check_state(in)) {
            Result r = run_converged(m, in, trace, true, budget, out);
            if (r.status == Status::converged) return r;
        }
        if (trace) trace->resize(trace_start);
        budget.spent += in.t();  // the seed led nowhere: start again from rest
        budget.waive();
    }
    in.start();
    if (auto bad = check_state(in)) return fail(*bad, budget.total(in));
    if (method == Method::paper) return run_paper(m, in, trace);
    return run_converged(m, in, trace, false, budget, out);
}

// The evaluation with its cost in right-hand sides, whatever its outcome.
template <class In>
Result run_counted(const Model& m, Method method, std::vector<TraceRow>* trace, const OrbitSeed* warm,
                   OrbitSeed* out) {
    In in(m);
    Result r = run_method(m, in, method, trace, warm, out);
    r.metrics.set("rhs_evaluations", static_cast<double>(in.rhs_evaluations));
    return r;
}

}  // namespace

Result simulate(const Params& p, Method method, std::vector<TraceRow>* trace) {
    return simulate(p, method, trace, nullptr, nullptr);
}

Result simulate(const Params& p, Method method, std::vector<TraceRow>* trace, const OrbitSeed* warm,
                OrbitSeed* out) {
    const Model m(p);
    if (out) *out = OrbitSeed{};
    const std::size_t trace_start = trace ? trace->size() : 0;
    Result r = integrator_for(p, method) == IntegratorKind::dopri5 ? run_counted<Dopri5>(m, method, trace, warm, out)
                                                                   : run_counted<Rk4>(m, method, trace, warm, out);
    if (trace && !is_success(r.status)) trace->resize(trace_start);
    if (out && !is_success(r.status)) *out = OrbitSeed{};
    return r;
}

std::optional<std::array<double, OrbitSeed::kDim * OrbitSeed::kDim>> return_map_jacobian(
    const Params& p, const std::array<double, OrbitSeed::kDim>& z0, JacobianBy by, double step) {
    const Model m(p);
    Dopri5 in(m);
    Budget budget;
    const Vec4 z = to_vec(z0);
    Cycle c{m};
    if (return_map(m, in, budget, z, c, Sampling::none, kInf, by == JacobianBy::variational)) return std::nullopt;
    Mat4 J = Mat4::Zero();
    if (by == JacobianBy::variational) {
        if (!c.has_J) return std::nullopt;
        J = c.J;
    } else {
        Cycle cp{m}, cm{m};
        for (int j = 0; j < OrbitSeed::kDim; ++j) {
            if (c.z1[j] == z[j]) continue;  // pinned, as the orbit solver treats it
            const double dz = step * std::max(std::abs(z[j]), 1.0);
            Vec4 zp = z, zm = z;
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
