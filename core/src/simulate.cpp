#include "kite/simulate.hpp"

#include "kite/model.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <ostream>
#include <sstream>

namespace kite {

std::string_view method_name(Method m) { return m == Method::paper ? "paper" : "converged"; }

std::optional<Method> parse_method(std::string_view name) {
    if (name == "paper") return Method::paper;
    if (name == "converged") return Method::converged;
    return std::nullopt;
}

std::string_view status_name(Status s) {
    switch (s) {
        case Status::converged: return "converged";
        case Status::completed: return "completed";
        case Status::not_converged: return "not_converged";
        case Status::no_oscillation: return "no_oscillation";
        case Status::kite_out_of_range: return "kite_out_of_range";
        case Status::arm_out_of_range: return "arm_out_of_range";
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
        "cycles",           "simulated_s",       "orbit_residual"};
    return names;
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Smallest arm swing (max - min, rad) that counts as an oscillation.
constexpr double kMinSwing = 1e-6;

// Events (DESIGN.md principle 4). Each event function is signed so that the event fires
// when it crosses zero upward, from below zero to zero or above.
enum EventId : int {
    EV_ENGAGE,         // n omega rises to omegaF: gear G catches up with G2 (Eq. 1)
    EV_DISENGAGE,      // the clutch force FC falls below zero
    EV_FLYWHEEL_STOP,  // omegaF falls to zero: the flywheel is held, never turns backwards
    EV_AOA_DESCENT,    // theta rises through theta_dsc while ascent is the target (time 3)
    EV_AOA_ASCENT,     // theta falls through theta_asc while descent is the target (time 6)
    EV_ARM_MIN,        // omega crosses zero upward: time 1, a cycle starts
    EV_ARM_MAX,        // omega crosses zero downward: time 5
    N_EVENTS
};
using EventMask = unsigned;
constexpr EventMask bit(EventId e) { return 1u << e; }

bool event_active(EventId e, const Mode& mode) {
    switch (e) {
        case EV_ENGAGE: return !mode.engaged;
        case EV_DISENGAGE: return mode.engaged;
        case EV_FLYWHEEL_STOP: return !mode.flywheel_held;
        case EV_AOA_DESCENT: return !mode.descent_target;
        case EV_AOA_ASCENT: return mode.descent_target;
        default: return true;
    }
}

double event_value(EventId e, const Model& m, const State& x, const Aux& a) {
    switch (e) {
        case EV_ENGAGE: return m.n * x[OM] - x[OMF];
        case EV_DISENGAGE: return -a.FC;
        case EV_FLYWHEEL_STOP: return -x[OMF];
        case EV_AOA_DESCENT: return x[TH] - m.p.theta_dsc;
        case EV_AOA_ASCENT: return m.p.theta_asc - x[TH];
        case EV_ARM_MIN: return x[OM];
        case EV_ARM_MAX: return -x[OM];
        default: return 0.0;
    }
}

// Fixed-step RK4 with located events and stop times. Between events the mode is fixed;
// only `apply_events` changes it, at the located instant, and the step restarts there.
class Integrator {
public:
    explicit Integrator(const Model& m) : m_(m) {}

    Clock clock;              // simulated time
    State x = State::Zero();
    State f = State::Zero();  // f(t, x) in the current mode: k1 of the next step
    Aux a{};                  // auxiliary quantities at (t, x)
    Mode mode;

    void start() {
        const Params& p = m_.p;
        clock = Clock{};
        x.setZero();
        x[TH] = p.theta0;
        x[OM] = p.omega0;
        x[PHI] = p.phi0;
        x[V2A] = p.V2A0;
        x[OMF] = p.omegaF0;
        mode = Mode{};
        mode.ramp_from = mode.ramp_to = p.alpha_asc;  // no shift in progress
        mode.descent_target = false;
        // finalize() guarantees n omega0 <= omegaF0: equal means gear G and G2 turn
        // together, so the clutch starts engaged (the paper's start: both at rest).
        mode.engaged = m_.n * p.omega0 >= p.omegaF0;
        mode.flywheel_held = !mode.engaged && p.omegaF0 <= 0.0;
        refresh();
        if (mode.engaged && a.FC < 0.0) {  // the clutch cannot pull: it starts free
            mode.engaged = false;
            mode.flywheel_held = x[OMF] <= 0.0;
            refresh();
        }
        if (mode.engaged && x[OMF] <= 0.0 && f[OM] < 0.0) {  // at rest and about to turn backwards
            mode.engaged = false;
            mode.flywheel_held = true;
            refresh();
        }
    }

    // One step of at most dt, shortened to the next stop time (a ramp end or `t_stop`);
    // if an event occurs inside, the step ends exactly there. Returns the events fired.
    EventMask step(double t_stop) {
        double h = std::min(m_.p.dt, t_stop - t());
        if (mode.has_shift()) {
            // A remainder below 1e-14 s is rounding of a ramp end already reached.
            const double to_ramp_end = m_.p.tAOA - t_ramp();
            if (to_ramp_end > 1e-14 && to_ramp_end < h) h = to_ramp_end;
        }

        std::array<double, N_EVENTS> g0{};
        EventMask active = 0;
        for (int e = 0; e < N_EVENTS; ++e) {
            const auto id = static_cast<EventId>(e);
            if (!event_active(id, mode)) continue;
            active |= bit(id);
            g0[e] = event_value(id, m_, x, a);
        }

        State x1, f1;
        rk4(h, x1);
        Aux a1 = evaluate(m_, mode, t_ramp() + h, x1, f1);
        const EventMask crossed = crossings(active, g0, x1, a1);
        if (!crossed) {
            clock.advance(h);
            x = x1;
            f = f1;
            a = a1;
            return 0;
        }

        // Locate the earliest crossing: each candidate that has still crossed by the
        // current right end shrinks the bracket to its own root.
        for (int e = 0; e < N_EVENTS; ++e) {
            const auto id = static_cast<EventId>(e);
            if (!(crossed & bit(id)) || event_value(id, m_, x1, a1) < 0.0) continue;
            h = locate(id, g0[e], h, x1, f1, a1);
        }
        const EventMask fired = crossings(active, g0, x1, a1);
        clock.advance(h);
        x = x1;
        apply_events(fired);
        refresh();
        return fired;
    }

    void refresh() { a = evaluate(m_, mode, t_ramp(), x, f); }
    double t() const { return clock.value(); }
    // Time since the current angle-of-attack shift started.
    double t_ramp() const { return clock.since(mode.ramp_start); }

private:
    const Model& m_;

    void rk4(double h, State& out) const {
        const double s = t_ramp();
        State k2, k3, k4, tmp;
        tmp = x + (0.5 * h) * f;
        evaluate(m_, mode, s + 0.5 * h, tmp, k2);
        tmp = x + (0.5 * h) * k2;
        evaluate(m_, mode, s + 0.5 * h, tmp, k3);
        tmp = x + h * k3;
        evaluate(m_, mode, s + h, tmp, k4);
        out = x + (h / 6.0) * (f + 2.0 * (k2 + k3) + k4);
    }

    EventMask crossings(EventMask active, const std::array<double, N_EVENTS>& g0, const State& x1,
                        const Aux& a1) const {
        EventMask out = 0;
        for (int e = 0; e < N_EVENTS; ++e) {
            const auto id = static_cast<EventId>(e);
            if ((active & bit(id)) && g0[e] < 0.0 && event_value(id, m_, x1, a1) >= 0.0) out |= bit(id);
        }
        return out;
    }

    // Illinois (modified regula falsi) on G(tau) = g(RK4 step of length tau): the event
    // is placed on the RK4 solution itself, so locating it costs no accuracy. Returns the
    // right end of the final bracket (where the event has crossed) and its state.
    double locate(EventId id, double g_lo, double h_hi, State& x_hi, State& f_hi, Aux& a_hi) const {
        // s. Event times must be exact to rounding, not just small: an error that changes
        // from cycle to cycle is noise in the return map and keeps a tight orbit
        // tolerance from being met (1e-13 s here already stalls orbit_rtol = 1e-13).
        constexpr double kTimeTol = 1e-15;
        double lo = 0.0, hi = h_hi;
        double G_lo = g_lo, G_hi = event_value(id, m_, x_hi, a_hi);
        int side = 0;
        State xc, fc;
        for (int iter = 0; iter < 200 && hi - lo > kTimeTol; ++iter) {
            double c = hi - G_hi * (hi - lo) / (G_hi - G_lo);
            if (!(c > lo && c < hi)) c = 0.5 * (lo + hi);
            rk4(c, xc);
            const Aux ac = evaluate(m_, mode, t_ramp() + c, xc, fc);
            const double Gc = event_value(id, m_, xc, ac);
            if (Gc >= 0.0) {
                hi = c;
                G_hi = Gc;
                x_hi = xc;
                f_hi = fc;
                a_hi = ac;
                if (side == +1) G_lo *= 0.5;
                side = +1;
            } else {
                lo = c;
                G_lo = Gc;
                if (side == -1) G_hi *= 0.5;
                side = -1;
            }
        }
        return hi;
    }

    // The only place the mode changes (Table 1).
    void apply_events(EventMask fired) {
        const Params& p = m_.p;
        if (fired & bit(EV_FLYWHEEL_STOP)) {
            x[OMF] = 0.0;
            mode.flywheel_held = true;
            mode.engaged = false;
        }
        if (fired & bit(EV_DISENGAGE)) mode.engaged = false;
        if (fired & bit(EV_ENGAGE)) {
            mode.engaged = true;
            mode.flywheel_held = false;
            x[OMF] = m_.n * x[OM];  // equal to rounding at the located instant: no jump
        }
        if (fired & (bit(EV_AOA_DESCENT) | bit(EV_AOA_ASCENT))) {
            const bool to_descent = (fired & bit(EV_AOA_DESCENT)) != 0;
            mode.ramp_from = m_.alpha(mode, t_ramp());  // from the alpha in force at this instant
            mode.ramp_to = to_descent ? p.alpha_dsc : p.alpha_asc;
            mode.ramp_start = clock;
            mode.descent_target = to_descent;
        }
    }
};

// Extremes and trace rows of the reported cycles.
struct Recorder {
    const Model& m;
    std::vector<TraceRow>* trace;
    double Ft_max = -kInf, Ft_min = kInf, th_max = -kInf, th_min = kInf;
    double ld_max = -kInf, ld_min = kInf, ae_max = -kInf, ae_min = kInf, VK_max = 0.0, VR_max = 0.0;

    void sample(const Integrator& in) {
        const Params& p = m.p;
        const Aux& a = in.a;
        const State& x = in.x;
        const double VK = std::hypot(a.V1, a.V2);
        const double ld = a.CL / a.CD;
        Ft_max = std::max(Ft_max, a.Ft);
        Ft_min = std::min(Ft_min, a.Ft);
        th_max = std::max(th_max, x[TH]);
        th_min = std::min(th_min, x[TH]);
        ld_max = std::max(ld_max, ld);
        ld_min = std::min(ld_min, ld);
        ae_max = std::max(ae_max, a.alpha_eff);
        ae_min = std::min(ae_min, a.alpha_eff);
        VK_max = std::max(VK_max, VK);
        VR_max = std::max(VR_max, a.VR);
        if (!trace) return;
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
std::optional<Failure> check_state(const Integrator& in) {
    const State& x = in.x;
    if (!x.allFinite() || !std::isfinite(in.a.Ft))
        return Failure{Status::non_finite, "the state became non-finite at t = " + fmt(in.t()) +
                                               " s (a light kite or a large one makes the kite's equation stiff: "
                                               "a smaller dt may integrate it)"};
    if (x[PHI] <= 0.0 || x[PHI] >= std::numbers::pi)
        return Failure{Status::kite_out_of_range,
                       "the kite reached the ground: tether angle " + fmt(x[PHI] / deg) + " deg at t = " + fmt(in.t()) + " s"};
    if (std::abs(x[TH]) >= 0.5 * std::numbers::pi)
        return Failure{Status::arm_out_of_range,
                       "the rocking arm passed vertical: arm angle " + fmt(x[TH] / deg) + " deg at t = " + fmt(in.t()) + " s"};
    return std::nullopt;
}

// Steps until the arm passes its next minimum (EV_ARM_MIN fired), recording each step if
// `rec` is given. Returns a failure, or nullopt at the minimum.
std::optional<Failure> to_next_minimum(Integrator& in, double t_limit, Recorder* rec) {
    const double t_enter = in.t();
    double th_max = in.x[TH];
    for (;;) {
        if (in.t() >= t_limit)
            return Failure{Status::not_converged, "the time limit t_max = " + fmt(t_limit) + " s was reached"};
        if (in.t() - t_enter > kNoOscillationSeconds)
            return Failure{Status::no_oscillation, "the arm reached no new minimum within " +
                                                       fmt(kNoOscillationSeconds) + " s (t = " + fmt(in.t()) + " s)"};
        const EventMask fired = in.step(t_limit);
        if (auto bad = check_state(in)) return bad;
        if (rec) rec->sample(in);
        th_max = std::max(th_max, in.x[TH]);
        if (fired & bit(EV_ARM_MIN)) {
            // A minimum without a swing before it is the arm at rest, where omega crosses
            // zero only by rounding: an equilibrium, not a cycle.
            if (th_max - in.x[TH] < kMinSwing)
                return Failure{Status::no_oscillation, "the arm came to rest at " + fmt(in.x[TH] / deg) +
                                                           " deg (t = " + fmt(in.t()) + " s)"};
            return std::nullopt;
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

// Distance between the states at two successive arm minima, relative to each state's
// magnitude or its natural unit (1 rad, 1 rad/s, 1 m/s), whichever is larger; the
// period is compared relative to itself.
double section_distance(const State& a, const State& b, double Ta, double Tb) {
    double d = std::abs(Ta - Tb) / std::max(std::abs(Ta), 1e-300);
    for (int i = 0; i < kDynamicStates; ++i)
        d = std::max(d, std::abs(a[i] - b[i]) / std::max({std::abs(a[i]), std::abs(b[i]), 1.0}));
    return d;
}

Result run_converged(const Model& m, Integrator& in, std::vector<TraceRow>* trace) {
    const Params& p = m.p;
    // The first minimum ends the start-up transient's first swing; cycles start there.
    if (auto bad = to_next_minimum(in, p.t_max, nullptr)) return fail(*bad, in.t());
    reset_integrals(in.x);
    State prev = in.x;
    Clock t_prev = in.clock;
    double T_prev = 0.0;
    std::deque<double> ratios;  // successive distance ratios: the return map's contraction
    double d_prev = 0.0, residual = kInf;
    int n_min = 1;
    for (;;) {
        if (auto bad = to_next_minimum(in, p.t_max, nullptr)) {
            Result r = fail(*bad, in.t());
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
            }
            d_prev = d;
            // The error of the latest state is about d lambda/(1-lambda) for a
            // contraction lambda; use the largest recent ratio to stay on the safe side.
            // Once d is far below the tolerance the ratios are rounding noise.
            const double lambda = ratios.empty() ? 1.0 : *std::max_element(ratios.begin(), ratios.end());
            residual = lambda < 1.0 ? d / (1.0 - lambda) : kInf;
            const bool converged = (ratios.size() >= 4 && residual <= p.orbit_rtol) || d <= 1e-3 * p.orbit_rtol;
            if (converged) {
                residual = std::min(residual, d);
                break;
            }
        }
        prev = in.x;
        t_prev = in.clock;
        T_prev = T;
        reset_integrals(in.x);
    }

    // Report the orbit's next whole cycle.
    reset_integrals(in.x);
    Recorder rec{m, trace};
    rec.sample(in);
    const Clock t0 = in.clock;
    if (auto bad = to_next_minimum(in, kInf, &rec)) return fail(*bad, in.t());
    Sums sums;
    sums.add(in.clock.since(t0), in.x);
    Result r;
    r.status = Status::converged;
    r.metrics = cycle_metrics(m, sums, rec, in.t());
    r.metrics.set("orbit_residual", residual);
    return r;
}

Result run_paper(const Model& m, Integrator& in, std::vector<TraceRow>* trace) {
    const Params& p = m.p;
    // Discard t_discard seconds, then start at the next arm minimum.
    do {
        if (auto bad = to_next_minimum(in, p.t_max, nullptr)) return fail(*bad, in.t());
    } while (in.t() < p.t_discard);
    reset_integrals(in.x);
    Recorder rec{m, trace};
    rec.sample(in);
    Sums sums;
    for (int k = 0; k < static_cast<int>(p.paper_cycles); ++k) {
        const Clock t0 = in.clock;
        if (auto bad = to_next_minimum(in, p.t_max, &rec)) return fail(*bad, in.t());
        sums.add(in.clock.since(t0), in.x);
        reset_integrals(in.x);
    }
    Result r;
    r.status = Status::completed;
    r.metrics = cycle_metrics(m, sums, rec, in.t());
    return r;
}

}  // namespace

Result simulate(const Params& p, Method method, std::vector<TraceRow>* trace) {
    const Model m(p);
    Integrator in(m);
    in.start();
    if (auto bad = check_state(in)) return fail(*bad, 0.0);
    const std::size_t trace_start = trace ? trace->size() : 0;
    Result r = method == Method::paper ? run_paper(m, in, trace) : run_converged(m, in, trace);
    if (trace && !is_success(r.status)) trace->resize(trace_start);
    return r;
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
