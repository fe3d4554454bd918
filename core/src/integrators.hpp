// The integrators: fixed-step RK4 and adaptive Dormand-Prince 5(4) with dense output,
// both with the same located events and stop times. Private to core.
//
// Both share `StepperBase` (state, mode, events, the event handler) and differ only in
// `step()`. The runners in simulate.cpp are templates over the stepper type, so the hot
// loop has no virtual dispatch; every state is a fixed-size Eigen vector, so a step
// allocates nothing (a logged step only when the log outgrows its capacity, which it
// keeps).
#pragma once

#include "kite/model.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cmath>
#include <complex>
#include <limits>
#include <vector>

namespace kite::detail {

// log2 x and 2^y for the step-size controller, which needs neither to the last bit: a
// polynomial on the mantissa, continuous across powers of two (within 2.6e-6 for log2
// and 1.3e-7 relative for 2^y; the step size moves by a fifth of that). glibc's log and
// exp there sat on the path from one step to the next (the next step's first stage waits
// for its size): these take 6 % off the time of a cold baseline evaluation.
inline double controller_log2(double x) {  // x > 0, normal
    const auto bits = std::bit_cast<std::uint64_t>(x);
    const double e = static_cast<double>(static_cast<int>(bits >> 52) - 1023);
    const double t = std::bit_cast<double>((bits & 0x000fffffffffffffULL) | 0x3ff0000000000000ULL) - 1.0;
    constexpr double c1 = 1.4425272726742757, c2 = -0.7179134800977494, c3 = 0.4565404110333277,
                     c4 = -0.2759689569974503, c5 = 0.12010025941830137, c6 = -0.025285506030705118;
    return e + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * (c5 + t * c6)))));
}
inline double controller_exp2(double y) {  // |y| < 1000
    const double n = std::floor(y);
    const double f = y - n;
    constexpr double c1 = 0.693152971603783, c2 = 0.2401475576375752, c3 = 0.0558533533925695,
                     c4 = 0.008950558809453349, c5 = 0.001895558556618937;
    const double q = 1.0 + f * (c1 + f * (c2 + f * (c3 + f * (c4 + f * c5))));
    return std::bit_cast<double>(std::bit_cast<std::uint64_t>(q) +
                                 (static_cast<std::uint64_t>(static_cast<std::int64_t>(n)) << 52));
}

// Events (DESIGN.md principle 4). Each event function is signed so that the event fires
// when it crosses zero upward, from below zero to zero or above.
enum EventId : int {
    EV_ENGAGE,         // n omega rises to omegaF: gear G catches up with G2 (Eq. 1)
    EV_DISENGAGE,      // the clutch force FC falls below zero
    EV_FLYWHEEL_STOP,  // omegaF falls to zero: the flywheel is held, never turns backwards
    EV_RELEASE,        // the arm held at rest through the clutch: M rises to n WLOAD RF
    EV_AOA_DESCENT,    // theta rises through theta_dsc while ascent is the target (time 3)
    EV_AOA_ASCENT,     // theta falls through theta_asc while descent is the target (time 6)
    EV_ARM_MIN,        // omega crosses zero upward: time 1, a cycle starts
    EV_ARM_MAX,        // omega crosses zero downward: time 5
    N_EVENTS
};
using EventMask = unsigned;
constexpr EventMask bit(EventId e) { return 1u << e; }

inline bool event_active(EventId e, const Mode& mode) {
    switch (e) {
        case EV_ENGAGE: return !mode.engaged;
        case EV_DISENGAGE: return mode.engaged;
        case EV_FLYWHEEL_STOP: return !mode.flywheel_held;
        case EV_RELEASE: return mode.arm_held();
        case EV_AOA_DESCENT: return !mode.descent_target;
        case EV_AOA_ASCENT: return mode.descent_target;
        default: return true;
    }
}

// Whether an event function reads the auxiliary quantities (the clutch force and the arm's
// moment do); the others are functions of the state alone.
inline bool event_needs_aux(EventId e) { return e == EV_DISENGAGE || e == EV_RELEASE; }

inline double event_value(EventId e, const Model& m, const State& x, const Aux& a) {
    switch (e) {
        case EV_ENGAGE: return m.n * x[OM] - x[OMF];
        case EV_DISENGAGE: return -a.FC;
        case EV_FLYWHEEL_STOP: return -x[OMF];
        case EV_RELEASE: return a.M - m.n * m.load_torque;
        case EV_AOA_DESCENT: return x[TH] - m.p.theta_dsc;
        case EV_AOA_ASCENT: return m.p.theta_asc - x[TH];
        case EV_ARM_MIN: return x[OM];
        case EV_ARM_MAX: return -x[OM];
        default: return 0.0;
    }
}

// Event times are located to this many seconds. They must be exact to rounding, not just
// small: an error that changes from cycle to cycle is noise in the return map and keeps a
// tight orbit tolerance from being met (1e-13 s already stalls orbit_rtol = 1e-13).
inline constexpr double kEventTimeTol = 1e-15;

// The orbit solver's section coordinates (OrbitSeed::kDim): theta, phi, V2A, omegaF,
// ramp_elapsed, ramp_from.
inline constexpr int kSectionDim = 6;

// What both steppers share: the state, the mode, the event handler. Between events the
// mode is fixed; only `apply_events` changes it, at the located instant, and the step
// restarts there.
class StepperBase {
public:
    explicit StepperBase(const Model& m) : max_steps(static_cast<long>(m.p.max_steps)), m_(m) {}

    Clock clock;              // simulated time
    State x = State::Zero();
    State f = State::Zero();  // f(t, x) in the current mode: k1 of the next step
    Aux a{};                  // auxiliary quantities at (t, x)
    Mode mode;
    bool step_underflow = false;  // the adaptive step size vanished: the run cannot go on
    // Steps taken in this evaluation, over every restart, against the budget max_steps:
    // simulated time bounds a run's work only when the steps are not tiny.
    long steps_taken = 0;
    const long max_steps;
    // Right-hand sides evaluated in this evaluation, over every restart (every stage,
    // rejected steps, event location and interior samples included): its cost in a unit
    // that does not depend on the machine.
    mutable long rhs_evaluations = 0;

    // Interior samples of each step, for the extremes of a reported cycle (peak tension,
    // arm angles, ...), which would otherwise be sampled only at the step ends: with the
    // adaptive integrator those are up to 0.2 s apart (kMaxStep), and a peak between two
    // of them is cut off. `interior_samples` (at most kMaxInterior) is what the caller
    // asks of each step; the last step leaves `n_interior` states on its dense output and
    // their auxiliary quantities, evaluated in the mode the step ran in. RK4 leaves none:
    // its fixed step (dt) is already short.
    static constexpr int kMaxInterior = 3;
    int interior_samples = 0;
    int n_interior = 0;
    std::array<State, kMaxInterior> interior_x{};
    std::array<Aux, kMaxInterior> interior_a{};

    // A record of the steps taken while `log` is set, so that a cycle found afterwards to
    // be the one reported can be sampled inside its steps then (replay_samples), as
    // interior_samples = kMaxInterior would have sampled it, instead of being run again:
    // the step's dense output, the part of it taken (up to an event), the ramp time at
    // its start and the mode it ran in, and the state and Aux after it. RK4 records no
    // dense output (h = 0): it takes no interior samples. The vector keeps its capacity
    // from cycle to cycle (and simulate.cpp keeps spare ones on each thread), so a step
    // allocates nothing once it has grown.
    struct LoggedStep {
        LoggedStep() {}  // not zeroed first: record() fills every field it reads
        std::array<State, 5> r;
        double h, h_end, s;
        Mode mode;
        State x;
        Aux a;
    };
    std::vector<LoggedStep>* log = nullptr;

    // The variational equations of a cycle (the orbit solver's Jacobian, Dormand-Prince
    // only): while `sens` is set, each step carries the derivatives of the state with
    // respect to the section coordinates z it started from (theta, phi, V2A, omegaF,
    // ramp_elapsed, ramp_from, as set_section takes them) through the same stages, and
    // each event applies its saltation matrix. The time since a shift started is a
    // function of the shift's start time, so the shift's start time and its starting
    // alpha are carried too: constant between events, reset by an angle-of-attack event.
    struct Sensitivity {
        using Dyn = Eigen::Matrix<double, kSectionDim, kDynamicStates>;
        // Its columns theta, omega, phi, V2A: the ones the stages need (omegaF enters no
        // right-hand side, and its own derivative is n times omega's, engaged, or 0).
        using Act = Eigen::Matrix<double, kSectionDim, 4>;
        using Ramp = Eigen::Matrix<double, kSectionDim, 2>;
        using Row = Eigen::Matrix<double, kSectionDim, 1>;
        Dyn D;   // d(theta, omega, phi, V2A, omegaF)/dz, a column each
        Ramp C;  // d(start time of the shift, its starting alpha)/dz, a column each
        // False once the cycle meets a mode these equations do not follow (the arm held
        // through the clutch, the flywheel stopping while engaged, two events at once, a
        // non-finite derivative), or its steps let them grow unstably (step_impl): the
        // caller then takes finite differences instead.
        bool ok = true;
        // The derivative of D at the current state, when the last step's end left it
        // (first same as last, as for the state).
        bool K0_valid = false;
        Act K0;
        double growth = 0.0;  // log of the growth of D's fast part (Dopri5::sens_growth)
        // At the arm minimum that ends the cycle: the total derivatives of the state, of
        // the shift's start and starting alpha, and of the minimum's time.
        bool at_minimum = false;
        Dyn D_min;
        Ramp C_min;
        Row dt_min;
    };
    Sensitivity* sens = nullptr;

    // Starts the variational equations at the state set_section() placed: the identity
    // on the coordinates, omega = 0 fixed by the section, and the shift's start time
    // -ramp_elapsed and its starting alpha if a shift is in progress.
    void start_sensitivity(Sensitivity& s) const {
        s.D.setZero();
        s.C.setZero();
        s.D(0, TH) = 1.0;
        s.D(1, PHI) = 1.0;
        s.D(2, V2A) = 1.0;
        s.D(3, OMF) = 1.0;
        if (shifting()) {
            s.C(4, 0) = -1.0;
            s.C(5, 1) = 1.0;
        }
        s.ok = !mode.engaged && !mode.flywheel_held;
        s.at_minimum = false;
        s.K0_valid = false;
        s.growth = 0.0;
    }

    // The samples of the logged steps in the order a live run takes them: each step's
    // interior samples, then the state after it. `on_sample(x, a)` gets each.
    template <class F>
    void replay_samples(const std::vector<LoggedStep>& steps, F&& on_sample) const {
        State xc, fc;
        for (const LoggedStep& st : steps) {
            if (st.h > 0.0)
                for (int j = 0; j < kMaxInterior; ++j) {
                    const double tau = st.h_end * (j + 1) / (kMaxInterior + 1);
                    dense_at(st.r, tau, st.h, xc);
                    on_sample(xc, rhs(st.mode, st.s + tau, xc, fc));
                }
            on_sample(st.x, st.a);
        }
    }

    // The paper's initial state (MODEL.md section 5) from the parameters.
    void start_base() {
        const Params& p = m_.p;
        clock = Clock{};
        step_underflow = false;
        n_interior = 0;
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
        if (mode.engaged && p.omegaF0 <= 0.0) {  // arm and flywheel at rest together
            settle_at_rest();
            return;
        }
        refresh();
        if (mode.engaged && a.FC < 0.0) {  // the clutch cannot pull: it starts free
            mode.engaged = false;
            mode.flywheel_held = x[OMF] <= 0.0;
            refresh();
        }
    }

    // Places the state at an arm minimum (omega = 0) in the section mode: clutch free,
    // flywheel turning, ascent the target. The shift to alpha_asc started `ramp_elapsed`
    // seconds ago from `ramp_from` (a shift that has run its course: ramp_elapsed >= tAOA).
    // The clock restarts at zero.
    void set_section(double theta, double phi, double v2a, double omegaF, double ramp_elapsed, double ramp_from) {
        clock = Clock{};
        step_underflow = false;
        n_interior = 0;
        x.setZero();
        x[TH] = theta;
        x[PHI] = phi;
        x[V2A] = v2a;
        x[OMF] = omegaF;
        mode = Mode{};
        // A flywheel at rest (it stopped during the idle phase and was held) is caught by
        // gear G at the minimum itself, where n omega = 0 = omegaF: the clutch engages
        // there, as at the paper's start. Otherwise the clutch is free.
        mode.engaged = omegaF <= 0.0;
        mode.flywheel_held = false;
        mode.descent_target = false;
        mode.ramp_to = m_.p.alpha_asc;
        const bool shifting = ramp_elapsed < m_.p.tAOA;
        mode.ramp_from = shifting ? ramp_from : mode.ramp_to;
        mode.ramp_start.hi = shifting ? -ramp_elapsed : 0.0;
        if (mode.engaged) settle_at_rest();
        else refresh();
    }

    // The clutch engaged on a flywheel at rest (n omega = omegaF = 0; at the start, at an
    // arm minimum that catches a held flywheel, or a flywheel that stops while engaged).
    // If the arm's moment M can lift the load (M >= n WLOAD RF), arm and flywheel move
    // off together. If it cannot but presses the arm forward (0 < M), the held flywheel,
    // which never turns backwards, holds the arm at rest through the clutch until M rises
    // to n WLOAD RF (EV_RELEASE) or falls to 0 (EV_DISENGAGE: the arm swings back free).
    // If M <= 0, the arm swings back free at once. (Without the hold, the clutch would
    // let go and catch again at the same instant, and the arm rose idle with the
    // flywheel standing.)
    void settle_at_rest() {
        x[OM] = 0.0;
        x[OMF] = 0.0;
        mode.engaged = true;
        mode.flywheel_held = true;
        refresh();
        if (a.M >= m_.n * m_.load_torque) {
            mode.flywheel_held = false;
        } else if (a.M <= 0.0) {
            mode.engaged = false;
        } else {
            return;  // held at rest: a is current
        }
        refresh();
    }

    // Whether the current mode is a section mode of set_section(): the clutch free with
    // the flywheel turning, or just engaged on a flywheel at rest.
    bool in_section_mode() const {
        const bool free = !mode.engaged && !mode.flywheel_held;
        return (free || caught_at_rest()) && !mode.descent_target && mode.ramp_to == m_.p.alpha_asc;
    }
    // The clutch engaged at the minimum on a flywheel that was at rest (omegaF = n omega,
    // zero to rounding); its section coordinate omegaF is then exactly 0.
    bool caught_at_rest() const { return mode.engaged && std::abs(x[OMF]) <= 1e-9; }
    // The shift's elapsed time and starting alpha as set_section() takes them; a shift
    // that has run its course reads (tAOA, alpha_asc), so the two are constant then.
    double section_ramp_elapsed() const {
        return mode.has_shift() && t_ramp() < m_.p.tAOA ? t_ramp() : m_.p.tAOA;
    }
    double section_ramp_from() const {
        return mode.has_shift() && t_ramp() < m_.p.tAOA ? mode.ramp_from : m_.p.alpha_asc;
    }

    // Whether an angle-of-attack shift is in progress.
    bool shifting() const { return mode.has_shift() && t_ramp() < m_.p.tAOA; }

    void refresh() { a = rhs(mode, t_ramp(), x, f); }
    double t() const { return clock.value(); }
    // Time since the current angle-of-attack shift started.
    double t_ramp() const { return clock.since(mode.ramp_start); }

protected:
    const Model& m_;

    // Dormand-Prince's continuous extension at `tau` into a step of length h, from the
    // step's coefficients r (Dopri5::dense_coefficients).
    template <class M>
    static void dense_at(const std::array<M, 5>& r, double tau, double h, M& out) {
        const double th = tau / h, th1 = 1.0 - th;
        out = r[0] + th * (r[1] + th1 * (r[2] + th * (r[3] + th1 * r[4])));
    }

    // The right-hand side (model.hpp's evaluate), counted.
    Aux rhs(const Mode& md, double t_ramp, const State& xs, State& dx) const {
        ++rhs_evaluations;
        return evaluate(m_, md, t_ramp, xs, dx);
    }
    // The same, with the angles' part computed ahead (`g` = angles(m_, xs[TH], xs[PHI])).
    [[gnu::always_inline]] Aux rhs(const Mode& md, double t_ramp, const State& xs, const Angles& g, State& dx) const {
        ++rhs_evaluations;
        return evaluate(m_, md, t_ramp, xs, g, dx);
    }

    // Longest step to the end of the current angle-of-attack shift (a kink in alpha),
    // or `h` when there is none ahead. A remainder below 1e-14 s is rounding of a ramp
    // end already reached.
    double clip_to_ramp_end(double h) const {
        if (mode.has_shift()) {
            const double to_ramp_end = m_.p.tAOA - t_ramp();
            if (to_ramp_end > 1e-14 && to_ramp_end < h) return to_ramp_end;
        }
        return h;
    }

    // The current shift's alpha as a function of its start time and its starting alpha,
    // at ramp time s of a step that runs inside the shift (`ramp`): d alpha/d start,
    // d alpha/d from and d alpha/dt. All zero outside a shift.
    struct AlphaPartials {
        double start = 0.0, from = 0.0, time = 0.0;
    };
    AlphaPartials alpha_partials(const Mode& md, double s, bool ramp) const {
        AlphaPartials d;
        if (ramp) {
            d.time = (md.ramp_to - md.ramp_from) * m_.inv_tAOA;
            d.start = -d.time;
            d.from = 1.0 - s * m_.inv_tAOA;
        }
        return d;
    }
    // The variational equations' right-hand side at a stage: dD/dt for the state xs in
    // `md` (its angles g and auxiliary quantities as), with sensitivities D and C; the
    // partials it used into `d_out`, if given.
    [[gnu::always_inline]] Sensitivity::Act sens_rhs(const Mode& md, const AlphaPartials& al, const State& xs,
                                                     const Angles& g, const Aux& as, const Sensitivity::Act& D,
                                                     const Sensitivity::Ramp& C, Partials* d_out = nullptr) const {
        const Partials d = partials(m_, md, xs, g, as);
        if (d_out) *d_out = d;
        const Sensitivity::Row dal = al.start * C.col(0) + al.from * C.col(1);
        Sensitivity::Act K;
        K.col(TH) = D.col(OM);
        K.col(PHI) = D.col(V2A) * m_.inv_Lt;
        K.col(OM) = d.dom[D_TH] * D.col(TH) + d.dom[D_OM] * D.col(OM) + d.dom[D_PHI] * D.col(PHI) +
                    d.dom[D_V2A] * D.col(V2A) + d.dom[D_ALPHA] * dal;
        K.col(V2A) = d.dv2a[D_TH] * D.col(TH) + d.dv2a[D_OM] * D.col(OM) + d.dv2a[D_PHI] * D.col(PHI) +
                     d.dv2a[D_V2A] * D.col(V2A) + d.dv2a[D_ALPHA] * dal;
        return K;
    }
    // The saltation of the sensitivities across the event `fired`, located where the
    // state before it was x0 (f0, a0 in md0 at ramp time s0 of a step inside a shift if
    // `ramp`) with sensitivities D, C; x, f and mode are those after it. With the event's
    // time t*(z) from g(state(t*), t*) = 0 and the event's reset R (omegaF = n omega when
    // the clutch engages, 0 when the flywheel stops; the shift's start and starting alpha
    // at a shift), the sensitivities after it are R (D + f0 dt*) + R_t dt* - f dt*.
    void apply_saltation(Sensitivity& S, EventMask fired, const Mode& md0, double s0, bool ramp, const State& x0,
                         const State& f0, const Aux& a0) const {
        const Sensitivity::Dyn D = S.D;
        const Sensitivity::Ramp C = S.C;
        const bool one = std::has_single_bit(fired);
        if (!one || (fired & bit(EV_RELEASE)) || mode.arm_held() || ((fired & bit(EV_FLYWHEEL_STOP)) && md0.engaged) ||
            ((fired & bit(EV_ENGAGE)) && md0.flywheel_held)) {
            S.ok = false;
            return;
        }
        const AlphaPartials al = alpha_partials(md0, s0, ramp);
        Eigen::Matrix<double, kDynamicStates, 1> gD = Eigen::Matrix<double, kDynamicStates, 1>::Zero();
        Eigen::Matrix<double, 2, 1> gC = Eigen::Matrix<double, 2, 1>::Zero();
        double gt = 0.0;
        const auto id = static_cast<EventId>(std::countr_zero(fired));
        switch (id) {
            case EV_ENGAGE: gD[OM] = m_.n; gD[OMF] = -1.0; break;
            case EV_DISENGAGE: {
                // g = -FC = -(n / RC) (IF n domega/dt + WLOAD RF), engaged.
                const Partials d = partials(m_, md0, x0, angles(m_, x0[TH], x0[PHI]), a0);
                const double k = -m_.n * m_.n * m_.p.IF / m_.p.RC;
                for (int u = 0; u < 4; ++u) gD[u] = k * d.dom[static_cast<std::size_t>(u)];
                gC << k * d.dom[D_ALPHA] * al.start, k * d.dom[D_ALPHA] * al.from;
                gt = k * d.dom[D_ALPHA] * al.time;
                break;
            }
            case EV_FLYWHEEL_STOP: gD[OMF] = -1.0; break;
            case EV_AOA_DESCENT: gD[TH] = 1.0; break;
            case EV_AOA_ASCENT: gD[TH] = -1.0; break;
            case EV_ARM_MIN: gD[OM] = 1.0; break;
            case EV_ARM_MAX: gD[OM] = -1.0; break;
            default: S.ok = false; return;
        }
        const double rate = gD.dot(f0.head<kDynamicStates>()) + gt;
        const Sensitivity::Row dt = -(D * gD + C * gC) / rate;
        Sensitivity::Dyn Y = D + dt * f0.head<kDynamicStates>().transpose();  // the state's at the event
        if (id == EV_ARM_MIN) {
            S.D_min = Y;
            S.C_min = C;
            S.dt_min = dt;
            S.at_minimum = true;
        }
        if (id == EV_ENGAGE) Y.col(OMF) = m_.n * Y.col(OM);
        if (id == EV_FLYWHEEL_STOP) Y.col(OMF).setZero();
        S.D = Y - dt * f.head<kDynamicStates>().transpose();
        if (id == EV_AOA_DESCENT || id == EV_AOA_ASCENT) {
            S.C.col(0) = dt;
            S.C.col(1) = al.start * C.col(0) + al.from * C.col(1) + al.time * dt;
        }
        if (!std::isfinite(rate) || rate == 0.0 || !S.D.allFinite() || !S.C.allFinite()) S.ok = false;
    }

    EventMask active_events(std::array<double, N_EVENTS>& g0) const {
        EventMask active = 0;
        for (int e = 0; e < N_EVENTS; ++e) {
            const auto id = static_cast<EventId>(e);
            if (!event_active(id, mode)) continue;
            active |= bit(id);
            g0[e] = event_value(id, m_, x, a);
        }
        return active;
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

    // Illinois (modified regula falsi) on G(tau) = g(solution at tau into the step), where
    // `at(tau, x, f)` returns the Aux of the stepper's own solution at tau (the RK4 step
    // of length tau, or the Dormand-Prince interpolant) and `state_at(tau, x)` gives the
    // state alone. An event function of the state alone (all but the clutch force) is
    // iterated on the state, and the right-hand side is evaluated once, at the end: the
    // same iterates and the same root, without a right-hand side per iterate. Returns
    // the right end of the final bracket (where the event has crossed) and its state.
    template <class At, class StateAt>
    double locate(EventId id, double g_lo, double h_hi, State& x_hi, State& f_hi, Aux& a_hi, At&& at,
                  StateAt&& state_at) const {
        double lo = 0.0, hi = h_hi;
        double G_lo = g_lo, G_hi = event_value(id, m_, x_hi, a_hi);
        const bool state_only = !event_needs_aux(id);
        bool moved = false;  // hi moved inside the step: f_hi and a_hi are still to compute
        int side = 0;
        State xc, fc;
        for (int iter = 0; iter < 200 && hi - lo > kEventTimeTol; ++iter) {
            double c = hi - G_hi * (hi - lo) / (G_hi - G_lo);
            if (!(c > lo && c < hi)) c = 0.5 * (lo + hi);
            double Gc;
            Aux ac{};
            if (state_only) {
                state_at(c, xc);
                Gc = event_value(id, m_, xc, a_hi);  // a_hi is not read for these events
            } else {
                ac = at(c, xc, fc);
                Gc = event_value(id, m_, xc, ac);
            }
            if (Gc >= 0.0) {
                hi = c;
                G_hi = Gc;
                x_hi = xc;
                if (state_only) {
                    moved = true;
                } else {
                    f_hi = fc;
                    a_hi = ac;
                }
                if (side == +1) G_lo *= 0.5;
                side = +1;
            } else {
                lo = c;
                G_lo = Gc;
                if (side == -1) G_hi *= 0.5;
                side = -1;
            }
        }
        if (moved) a_hi = at(hi, x_hi, f_hi);
        return hi;
    }

    // Given a step of length h from (x, f) to x1 with f1, a1 at its end and the events
    // that crossed inside it, finds the earliest crossing, moves the state there, applies
    // the events and restarts from the event. Returns the events fired.
    template <class At, class StateAt>
    EventMask finish_with_events(EventMask active, const std::array<double, N_EVENTS>& g0, double h, State& x1,
                                 State& f1, Aux& a1, EventMask crossed, At&& at, StateAt&& state_at) {
        // Each candidate that has still crossed by the current right end shrinks the
        // bracket to its own root.
        for (int e = 0; e < N_EVENTS; ++e) {
            const auto id = static_cast<EventId>(e);
            if (!(crossed & bit(id)) || event_value(id, m_, x1, a1) < 0.0) continue;
            h = locate(id, g0[e], h, x1, f1, a1, at, state_at);
        }
        const EventMask fired = crossings(active, g0, x1, a1);
        clock.advance(h);
        x = x1;
        apply_events(fired);
        refresh();
        return fired;
    }

    // The only place the mode changes (Table 1), with settle_at_rest() for a clutch that
    // engages on a flywheel at rest.
    void apply_events(EventMask fired) {
        const Params& p = m_.p;
        bool at_rest = false;
        if (fired & bit(EV_FLYWHEEL_STOP)) {
            x[OMF] = 0.0;
            at_rest = mode.engaged;  // the arm, geared to it, stops with it
            mode.flywheel_held = true;
            mode.engaged = false;
        }
        if (fired & bit(EV_DISENGAGE)) mode.engaged = false;
        if (fired & bit(EV_RELEASE)) mode.flywheel_held = false;  // M lifts the load: both move off
        if (fired & bit(EV_ENGAGE)) {
            at_rest = mode.flywheel_held;  // gear G catches the held flywheel: n omega = 0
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
        if (at_rest) settle_at_rest();
    }
};

// Fixed-step RK4 (the paper's integrator) with located events: the events are placed on
// the RK4 step itself (a step of length tau from the step's start), so locating them
// costs no accuracy.
class Rk4 : public StepperBase {
public:
    explicit Rk4(const Model& m) : StepperBase(m) {}

    static constexpr bool kAdaptive = false;
    void start() { start_base(); }
    void restart_at_section() {}  // nothing carries over between steps
    void set_tolerances(double, double) {}  // a fixed step has none

    // One step of at most dt, shortened to the next stop time (a ramp end or `t_stop`);
    // if an event occurs inside, the step ends exactly there. Returns the events fired.
    EventMask step(double t_stop) {
        const double h = clip_to_ramp_end(std::min(m_.p.dt, t_stop - t()));
        std::array<double, N_EVENTS> g0{};
        const EventMask active = active_events(g0);
        State x1, f1;
        rk4(h, x1);
        Aux a1 = rhs(mode, t_ramp() + h, x1, f1);
        const EventMask crossed = crossings(active, g0, x1, a1);
        if (!crossed) {
            clock.advance(h);
            x = x1;
            f = f1;
            a = a1;
            record();
            return 0;
        }
        const double s = t_ramp();
        const EventMask fired = finish_with_events(
            active, g0, h, x1, f1, a1, crossed,
            [&](double tau, State& xc, State& fc) {
                rk4(tau, xc);
                return rhs(mode, s + tau, xc, fc);
            },
            [&](double tau, State& xc) { rk4(tau, xc); });
        record();
        return fired;
    }

    long steps() const { return 0; }

private:
    void record() {
        if (!log) return;
        LoggedStep& st = log->emplace_back();
        st.h = 0.0;
        st.x = x;
        st.a = a;
    }

    // Each stage's angles (theta, phi) computed ahead, as in Dopri5::step.
    void rk4(double h, State& out) const {
        const double s = t_ramp();
        State k2, k3, k4, tmp;
        tmp = x + (0.5 * h) * f;
        const Angles g2 = angles(m_, tmp[TH], tmp[PHI]);
        double th = x[TH] + (0.5 * h) * tmp[OM], ph = x[PHI] + (0.5 * h) * (tmp[V2A] * m_.inv_Lt);
        const Angles g3 = angles(m_, th, ph);
        rhs(mode, s + 0.5 * h, tmp, g2, k2);
        tmp = x + (0.5 * h) * k2;
        tmp[TH] = th;
        tmp[PHI] = ph;
        th = x[TH] + h * tmp[OM];
        ph = x[PHI] + h * (tmp[V2A] * m_.inv_Lt);
        const Angles g4 = angles(m_, th, ph);
        rhs(mode, s + 0.5 * h, tmp, g3, k3);
        tmp = x + h * k3;
        tmp[TH] = th;
        tmp[PHI] = ph;
        rhs(mode, s + h, tmp, g4, k4);
        out = x + (h / 6.0) * (f + 2.0 * (k2 + k3) + k4);
    }
};

// Dormand-Prince 5(4) (Hairer, Norsett & Wanner, "Solving ODEs I", Sec. II.5 and the
// DOPRI5 code): a fifth-order solution with a fourth-order embedded error estimate, FSAL,
// and a continuous extension of order four over each step. Events are located on the
// interpolant; the state at an event is the interpolant's value there. Ramp ends and
// t_stop are stop times (the step is shortened to land on them). After every event the
// step restarts cleanly: the mode has changed, so f is re-evaluated and the step-size
// controller forgets its history (it keeps only the last step size as a first guess).
//
// Error control: max over all ten components (the quadratures included, so the cycle
// averages are as accurate as the state) of |err_i| / (atol + rtol max(|x_i|, |x1_i|)).
class Dopri5 : public StepperBase {
public:
    explicit Dopri5(const Model& m) : StepperBase(m), rtol_(m.p.ode_rtol), atol_(m.p.ode_atol) {}

    // The longest step: the event functions are checked only at step ends, so a step
    // must be short against the cycle (about 3 s) for no sign change to hide inside one.
    // It bounds the steps of the engaged phase, where the solution is smooth; the idle
    // phase's steps are set by the error of V2A (0.01 to 0.03 s at ode_rtol). 0.1 s
    // instead of 0.05 s saved about 9 % of the orbit method's time, 0.2 s instead of
    // 0.1 s saves 4 % of the bench's right-hand sides (median). Over the paper studies
    // (811 points, orbit and converged) and the 1170 designs of a design_v6 run, 0.2 s
    // gives the same status on every point as 0.1 s, and cp within 8.3e-8.
    static constexpr double kMaxStep = 0.2;
    // Below this step (s) the error control has failed.
    static constexpr double kMinStep = 1e-12;

    static constexpr bool kAdaptive = true;
    void set_tolerances(double rtol, double atol) {
        rtol_ = rtol;
        atol_ = atol;
    }

    // The first step size tried after a start: the controller adapts it at once.
    static constexpr double kFirstStep = 1e-3;

    void start() {
        start_base();
        restart_at_section();
    }
    // The same first step whenever the state is placed afresh, so that a cycle from a
    // given state does not depend on what was integrated before it.
    void restart_at_section() {
        h_ = kFirstStep;
        restart();
    }
    // Forget the controller's history after a discontinuity in the state or the mode.
    void restart() { log_err_old_ = kLogErrFloor; }

    EventMask step(double t_stop) { return sens ? step_impl<true>(t_stop) : step_impl<false>(t_stop); }

    long steps() const { return steps_; }

private:
    template <bool kSens>
    EventMask step_impl(double t_stop) {
        std::array<double, N_EVENTS> g0{};
        const EventMask active = active_events(g0);
        const double s = t_ramp();
        n_interior = 0;
        // The variational equations: whether this step runs inside a shift (steps end at
        // its end), and the sensitivities' stage derivatives.
        [[maybe_unused]] const bool ramp = kSens && mode.has_shift() && m_.p.tAOA - s > 1e-14;
        using Dyn = Sensitivity::Dyn;
        using Act = Sensitivity::Act;
        [[maybe_unused]] Partials pd1{};  // at the step's end
        // The stages' sensitivities start from D0; omegaF's column follows omega's: a
        // step's change of it is n times omega's while engaged, none otherwise.
        [[maybe_unused]] const Act D0 = kSens ? Act(sens->D.leftCols<4>()) : Act();
        [[maybe_unused]] const bool geared = mode.engaged && !mode.flywheel_held;  // the step's mode
        [[maybe_unused]] const auto omegaF_column = [&](const auto& om_col) -> Sensitivity::Row {
            if (geared) return sens->D.col(OMF) + m_.n * (om_col - sens->D.col(OM));
            return sens->D.col(OMF);
        };
        [[maybe_unused]] const auto sens_at = [&](double tau, const State& xs, const Angles& ga, const Aux& as,
                                                  const Act& D, Partials* d_out = nullptr) {
            return sens_rhs(mode, alpha_partials(mode, s + tau, ramp), xs, ga, as, D, sens->C, d_out);
        };
        if constexpr (kSens) {
            if (sens->K0_valid) KS_[0] = sens->K0;
            else KS_[0] = sens_at(0.0, x, angles(m_, x[TH], x[PHI]), a, sens->D.leftCols<4>());
        }
        for (;;) {
            const double h_stop = t_stop - t();
            double h = clip_to_ramp_end(std::min({h_, kMaxStep, h_stop}));
            const bool clipped = h < h_;
            // Stages (Butcher tableau of DOPRI5; c = 0, 1/5, 3/10, 4/5, 8/9, 1, 1).
            k_[0] = f;
            // Each stage's state as the sum of the part known before the last stage and
            // that stage's term, so that it waits for one product and one sum after the
            // last stage instead of the whole sum (5 to 7 % off the cold baseline's time).
            // And each stage's angles (theta, phi) are known before the last stage's
            // right-hand side is done, from that stage's own omega and V2A, so their sines,
            // cosines and wind (`Angles`) are computed ahead, to overlap with it; the stage
            // state then takes the same two values.
            State tmp = x + (h * a21) * k_[0];
            State p3 = x + (h * a31) * k_[0];
            State p4 = x + (h * a41) * k_[0];
            State p5 = x + (h * a51) * k_[0];
            State p6 = x + (h * a61) * k_[0];
            State p7 = x + (h * a71) * k_[0];
            // The angles of the stage after the one whose state is `tmp`, whose own term
            // in that stage's sum is (h a) times tmp's derivative.
            const auto ahead = [&](const State& p, double ha, double& th, double& ph) {
                th = p[TH] + ha * tmp[OM];
                ph = p[PHI] + ha * (tmp[V2A] * m_.inv_Lt);
                return angles(m_, th, ph);
            };
            double th_n = 0.0, ph_n = 0.0;
            Angles g = angles(m_, tmp[TH], tmp[PHI]);
            Angles g_n = ahead(p3, h * a32, th_n, ph_n);
            [[maybe_unused]] const Aux a2 = rhs(mode, s + c2 * h, tmp, g, k_[1]);
            if constexpr (kSens) KS_[1] = sens_at(c2 * h, tmp, g, a2, D0 + (h * a21) * KS_[0]);
            tmp = p3 + (h * a32) * k_[1];
            tmp[TH] = th_n;
            tmp[PHI] = ph_n;
            p4 += (h * a42) * k_[1];
            p5 += (h * a52) * k_[1];
            p6 += (h * a62) * k_[1];
            g = g_n;
            g_n = ahead(p4, h * a43, th_n, ph_n);
            [[maybe_unused]] const Aux a3 = rhs(mode, s + c3 * h, tmp, g, k_[2]);
            if constexpr (kSens)
                KS_[2] = sens_at(c3 * h, tmp, g, a3, D0 + h * (a31 * KS_[0] + a32 * KS_[1]));
            tmp = p4 + (h * a43) * k_[2];
            tmp[TH] = th_n;
            tmp[PHI] = ph_n;
            p5 += (h * a53) * k_[2];
            p6 += (h * a63) * k_[2];
            p7 += (h * a73) * k_[2];
            g = g_n;
            g_n = ahead(p5, h * a54, th_n, ph_n);
            [[maybe_unused]] const Aux a4 = rhs(mode, s + c4 * h, tmp, g, k_[3]);
            if constexpr (kSens)
                KS_[3] = sens_at(c4 * h, tmp, g, a4, D0 + h * (a41 * KS_[0] + a42 * KS_[1] + a43 * KS_[2]));
            tmp = p5 + (h * a54) * k_[3];
            tmp[TH] = th_n;
            tmp[PHI] = ph_n;
            p6 += (h * a64) * k_[3];
            p7 += (h * a74) * k_[3];
            g = g_n;
            g_n = ahead(p6, h * a65, th_n, ph_n);
            [[maybe_unused]] const Aux a5 = rhs(mode, s + c5 * h, tmp, g, k_[4]);
            if constexpr (kSens)
                KS_[4] = sens_at(c5 * h, tmp, g, a5,
                                 D0 + h * (a51 * KS_[0] + a52 * KS_[1] + a53 * KS_[2] + a54 * KS_[3]));
            tmp = p6 + (h * a65) * k_[4];
            tmp[TH] = th_n;
            tmp[PHI] = ph_n;
            p7 += (h * a75) * k_[4];
            g = g_n;
            g_n = ahead(p7, h * a76, th_n, ph_n);
            [[maybe_unused]] const Aux a6 = rhs(mode, s + h, tmp, g, k_[5]);
            if constexpr (kSens)
                KS_[5] = sens_at(h, tmp, g, a6,
                                 D0 + h * (a61 * KS_[0] + a62 * KS_[1] + a63 * KS_[2] + a64 * KS_[3] +
                                                a65 * KS_[4]));
            State x1 = p7 + (h * a76) * k_[5];
            x1[TH] = th_n;
            x1[PHI] = ph_n;
            Aux a1 = rhs(mode, s + h, x1, g_n, k_[6]);
            [[maybe_unused]] Dyn D1;
            if constexpr (kSens) {
                D1.leftCols<4>() = D0 + h * (a71 * KS_[0] + a73 * KS_[2] + a74 * KS_[3] + a75 * KS_[4] + a76 * KS_[5]);
                D1.col(OMF) = omegaF_column(D1.col(OM));
                KS_[6] = sens_at(h, x1, g_n, a1, D1.leftCols<4>(), &pd1);
            }
            const State err =
                h * (e1 * k_[0] + e3 * k_[2] + e4 * k_[3] + e5 * k_[4] + e6 * k_[5] + e7 * k_[6]);
            double en = 0.0;
            for (int i = 0; i < N_STATE; ++i)
                en = std::max(en, std::abs(err[i]) / (atol_ + rtol_ * std::max(std::abs(x[i]), std::abs(x1[i]))));
            if (!(en <= 1.0)) {
                // Rejected (or non-finite: shrink hard). At a vanishing step the run
                // gives up: a non-finite state is left for the caller's check, a finite
                // one is flagged as an underflow.
                if (h < kMinStep) {
                    step_underflow = std::isfinite(en);
                    if constexpr (kSens) sens->ok = false;
                    return accept_plain(h, x1, a1);
                }
                h_ = std::isfinite(en) ? h * std::max(0.2, 0.9 * std::pow(en, -0.2)) : 0.1 * h;
                continue;
            }
            ++steps_;
            // The state's error control keeps its own fast modes in check, not the
            // sensitivities': where h times a fast mode of the arm's and the kite's
            // velocities (an eigenvalue of d(omega', V2A')/d(omega, V2A)) leaves
            // Dormand-Prince's stability region, D grows by |R(h lambda)| a step while the
            // state, resting on its slow manifold, does not show it. Such growth is
            // summed over the cycle; beyond kSensGrowth the derivatives are not trusted.
            if constexpr (kSens) {
                sens->growth += sens_growth(h, pd1);  // at the step's end (its start: the last step's end)
                if (sens->growth > kSensGrowth) sens->ok = false;
            }
            // Lund's PI controller as in DOPRI5 (beta = 0.04):
            // fac = en^(0.2 - 0.75 beta) err_old^(-beta) / 0.9, from one logarithm and one
            // exponential (two pow() calls took 4 % of the orbit method's time), both base 2
            // and approximate (controller_log2).
            const double log_en = controller_log2(std::max(en, 1e-10));
            const double fac = controller_exp2((0.2 - 0.04 * 0.75) * log_en - 0.04 * log_err_old_) / 0.9;
            const double h_new = h / std::clamp(fac, 0.1, 5.0);
            log_err_old_ = std::max(log_en, kLogErrFloor);
            // A step shortened to a stop time says nothing about the step size the
            // solution allows: keep the earlier proposal then.
            if (!clipped) h_ = h_new;
            else h_ = std::max(h_, h_new);

            const EventMask crossed = crossings(active, g0, x1, a1);
            if (!crossed) {
                if (interior_samples > 0 || log) dense_coefficients(h, x1);
                if (interior_samples > 0) sample_interior(h, h, s, mode);
                accept_plain(h, x1, a1);
                if constexpr (kSens) {
                    sens->D = D1;
                    sens->K0 = KS_[6];
                    // (not across a shift's end, where the alpha partials drop to zero)
                    sens->K0_valid = !(ramp && m_.p.tAOA - (s + h) <= 1e-14);
                }
                if (log) record(h, h, s, mode);
                return 0;
            }

            dense_coefficients(h, x1);
            if constexpr (kSens) sens_dense_coefficients(h, D1);
            State f1 = k_[6];
            const auto interpolate = [&](double tau, State& xc) { dense(tau, h, xc); };
            const Mode mode0 = mode;
            const Clock t0 = clock;
            const EventMask fired = finish_with_events(
                active, g0, h, x1, f1, a1, crossed,
                [&](double tau, State& xc, State& fc) {
                    interpolate(tau, xc);
                    return rhs(mode, s + tau, xc, fc);
                },
                interpolate);
            // The step ran to the event, in the mode before it.
            const double tau = clock.since(t0);
            if (interior_samples > 0) sample_interior(tau, h, s, mode0);
            if (log) record(h, tau, s, mode0);
            if constexpr (kSens) {
                // The sensitivities just before the event; x1, f1 and a1 are the state,
                // its derivative and Aux there (finish_with_events located them).
                Act De;
                dense_at(rS_, tau, h, De);
                sens->D.col(OMF) = omegaF_column(De.col(OM));
                sens->D.leftCols<4>() = De;
                sens->K0_valid = false;
                apply_saltation(*sens, fired, mode0, s + tau, ramp, x1, f1, a1);
            }
            restart();
            return fired;
        }
    }

    double rtol_, atol_;
    double h_ = kFirstStep;  // proposal for the next step
    // log2 of the last accepted step's error norm, at least log2(1e-4) (1e-4 as in DOPRI5).
    static constexpr double kLogErrFloor = -13.287712379549449;  // log2(1e-4)
    double log_err_old_ = kLogErrFloor;
    long steps_ = 0;
    std::array<State, 7> k_;
    std::array<State, 5> r_;
    // The sensitivities' stage derivatives and dense output (while `sens` is set).
    std::array<Sensitivity::Act, 7> KS_;
    // log max(1, |R(h lambda)|) over the eigenvalues lambda of the velocities' block of
    // the Jacobian, for Dormand-Prince's R(z) = sum_k<=5 z^k/k! + z^6/600.
    static double sens_growth(double h, const Partials& d) {
        const double a = h * d.dom[D_OM], b = h * d.dom[D_V2A], c = h * d.dv2a[D_OM], e = h * d.dv2a[D_V2A];
        const double mean = 0.5 * (a + e), disc = 0.25 * (a - e) * (a - e) + b * c;
        const std::complex<double> root = disc >= 0.0 ? std::complex<double>(std::sqrt(disc), 0.0)
                                                      : std::complex<double>(0.0, std::sqrt(-disc));
        double g = 0.0;
        for (const std::complex<double> z : {mean + root, mean - root}) {
            const std::complex<double> R =
                1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6 + z * (1.0 / 24 + z * (1.0 / 120 + z * (1.0 / 600))))));
            const double n2 = std::norm(R);
            if (!(n2 <= 1.0)) g = std::max(g, 0.5 * std::log(n2));
        }
        return std::isfinite(g) ? g : kSensGrowth + 1.0;
    }
    // ln 10: the sensitivities' fast part may grow tenfold over a cycle.
    static constexpr double kSensGrowth = 2.302585092994046;
    std::array<Sensitivity::Act, 5> rS_;

    // The dense output of the sensitivities, as dense_coefficients() for the state.
    void sens_dense_coefficients(double h, const Sensitivity::Dyn& D1) {
        rS_[0] = sens->D.leftCols<4>();
        rS_[1] = D1.leftCols<4>() - rS_[0];
        rS_[2] = h * KS_[0] - rS_[1];
        rS_[3] = rS_[1] - h * KS_[6] - rS_[2];
        rS_[4] = h * (d1 * KS_[0] + d3 * KS_[2] + d4 * KS_[3] + d5 * KS_[4] + d6 * KS_[5] + d7 * KS_[6]);
    }

    // Dense output coefficients of the step just taken (DOPRI5's contd5), and the
    // interpolant at `tau` into the step of length h.
    void dense_coefficients(double h, const State& x1) {
        r_[0] = x;
        r_[1] = x1 - x;
        r_[2] = h * k_[0] - r_[1];
        r_[3] = r_[1] - h * k_[6] - r_[2];
        r_[4] = h * (d1 * k_[0] + d3 * k_[2] + d4 * k_[3] + d5 * k_[4] + d6 * k_[5] + d7 * k_[6]);
    }
    void dense(double tau, double h, State& out) const { dense_at(r_, tau, h, out); }
    // The step just taken, into `log`: its dense output, and the state after it.
    void record(double h, double h_end, double s, const Mode& md) {
        LoggedStep& st = log->emplace_back();
        st.r = r_;
        st.h = h;
        st.h_end = h_end;
        st.s = s;
        st.mode = md;
        st.x = x;
        st.a = a;
    }
    // interior_samples states evenly inside [0, h_end] of the step of length h that
    // started at ramp time s in `md`.
    void sample_interior(double h_end, double h, double s, const Mode& md) {
        const int k = std::min(interior_samples, kMaxInterior);
        State fc;
        for (int j = 0; j < k; ++j) {
            const double tau = h_end * (j + 1) / (k + 1);
            dense(tau, h, interior_x[static_cast<std::size_t>(j)]);
            interior_a[static_cast<std::size_t>(j)] = rhs(md, s + tau, interior_x[static_cast<std::size_t>(j)], fc);
        }
        n_interior = k;
    }

    EventMask accept_plain(double h, const State& x1, const Aux& a1) {
        clock.advance(h);
        x = x1;
        f = k_[6];
        a = a1;
        return 0;
    }

    static constexpr double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
    static constexpr double a21 = 1.0 / 5;
    static constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
    static constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
    static constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729;
    static constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176,
                            a65 = -5103.0 / 18656;
    static constexpr double a71 = 35.0 / 384, a73 = 500.0 / 1113, a74 = 125.0 / 192, a75 = -2187.0 / 6784,
                            a76 = 11.0 / 84;
    static constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200,
                            e6 = 22.0 / 525, e7 = -1.0 / 40;
    static constexpr double d1 = -12715105075.0 / 11282082432.0, d3 = 87487479700.0 / 32700410799.0,
                            d4 = -10690763975.0 / 1880347072.0, d5 = 701980252875.0 / 199316789632.0,
                            d6 = -1453857185.0 / 822651844.0, d7 = 69997945.0 / 29380423.0;
};

}  // namespace kite::detail
