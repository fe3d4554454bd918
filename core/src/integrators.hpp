// The integrators: fixed-step RK4 and adaptive Dormand-Prince 5(4) with dense output,
// both with located events and stop times, generic over a hybrid system `Sys` (for the
// kite, KiteSystem in hybrid.hpp). Private to core. docs/methods.md describes them.
//
// What an integrator asks of Sys: its State, Aux and Mode types through Point; the
// right-hand side, counted, with the stage look-ahead (rhs, lookahead, adopt); the next
// stop time (clip_to_stop); the events (event_active, event_value, event_needs_aux,
// apply_events, kEvents). The integrator never changes the mode itself: at a located
// event it hands the point to Sys::apply_events and restarts the step there.
//
// Every state is a fixed-size Eigen vector, so a step allocates nothing (a logged step
// only when the log outgrows its capacity, which it keeps). The methods are templates
// over the stepper, so the hot loop has no virtual dispatch.
#pragma once

#include "hybrid.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace kite::detail {

// log2 x and 2^y for the step-size controller, which needs neither to the last bit: a
// polynomial on the mantissa, continuous across powers of two (within 2.6e-6 for log2
// and 1.3e-7 relative for 2^y; the step size moves by a fifth of that). glibc's log and
// exp sat on the path from one step to the next (docs/performance.md).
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

// Event times are located to this many seconds. They must be exact to rounding, not just
// small: an error that changes from cycle to cycle is noise in the return map and keeps a
// tight orbit tolerance from being met (1e-13 s already stalls orbit_rtol = 1e-13).
inline constexpr double kEventTimeTol = 1e-15;

// Dormand-Prince 5(4) (Hairer, Norsett & Wanner, "Solving ODEs I", Sec. II.5 and the
// DOPRI5 code): the tableau, the embedded error's weights and the dense output's.
struct DP5 {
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

    // The continuous extension at `tau` into a step of length h, from the step's
    // coefficients r (contd5).
    template <class M>
    static void dense_at(const std::array<M, 5>& r, double tau, double h, M& out) {
        const double th = tau / h, th1 = 1.0 - th;
        out = r[0] + th * (r[1] + th1 * (r[2] + th * (r[3] + th1 * r[4])));
    }
    // Those coefficients from the step's start y0, end y1 and stage derivatives k.
    template <class M>
    static void dense_coefficients(const M& y0, const M& y1, const std::array<M, 7>& k, double h,
                                   std::array<M, 5>& r) {
        r[0] = y0;
        r[1] = y1 - y0;
        r[2] = h * k[0] - r[1];
        r[3] = r[1] - h * k[6] - r[2];
        r[4] = h * (d1 * k[0] + d3 * k[2] + d4 * k[3] + d5 * k[4] + d6 * k[5] + d7 * k[6]);
    }
};

// A step recorded while a log is asked for, so that a cycle found afterwards to be the
// one reported can be sampled inside its steps then (replay_samples) instead of being
// run again: the step's dense output, the part of it taken (up to an event), the ramp
// time at its start and the mode it ran in, and the state and Aux after it. RK4 has no
// dense output (h = 0: it takes no interior samples); it records the state and rate at
// its start (r[0], r[1]) and the step's length (rk4_h) instead, and the state inside the
// step is an RK4 step of the shorter length from there, as its events are located.
struct LoggedStep {
    LoggedStep() {}  // not zeroed first: the stepper fills every field it reads
    std::array<State, 5> r;
    double h, h_end, s;
    double rk4_h = 0.0;
    int interior = 0;  // the samples taken inside it (Dormand-Prince), evenly over [0, h_end]
    Mode mode;
    State x;
    Aux a;
    // The length of the step taken (up to an event, if one ended it).
    double taken() const { return rk4_h > 0.0 ? rk4_h : h_end; }
};
using StepLog = std::vector<LoggedStep>;

// What a caller asks of a step besides the step: `interior` states sampled inside it
// (Dormand-Prince only; at most kMaxInterior), and a record of it in `log`. A reported
// cycle's extremes are located between its samples (Recorder::locate), which needs one
// inside each step (kExtremeInterior: with the step ends alone a sharp peak of L/D
// between them can go unseen); a transient's rainflow count takes the tension at
// kMaxInterior points inside each step.
struct StepRequest {
    static constexpr int kMaxInterior = 3;
    static constexpr int kExtremeInterior = 1;
    int interior = 0;
    StepLog* log = nullptr;
};

// A step's passenger that integrates something along the state through the same stages
// (the variational equations, variational.hpp). This one carries nothing.
struct NoPayload {
    static constexpr bool kActive = false;
};

// What both steppers share: the point (state, mode, clock), the work counters and the
// event location. Between events the mode is fixed; at a located event Sys::apply_events
// changes it, and the step restarts there.
template <class Sys>
class StepperBase : public Point {
public:
    using System = Sys;
    explicit StepperBase(const Sys& sys) : max_steps(static_cast<long>(sys.model().p.max_steps)), sys_(sys) {}

    bool step_underflow = false;  // the adaptive step size vanished: the run cannot go on
    // Steps taken in this evaluation, over every restart, against the budget max_steps:
    // simulated time bounds a run's work only when the steps are not tiny.
    long steps_taken = 0;
    const long max_steps;

    // The interior samples of the last step (StepRequest::interior): states on its dense
    // output and their auxiliary quantities, in the mode the step ran in. They catch a
    // peak between two step ends, which with the adaptive integrator are up to 0.2 s apart.
    int n_interior = 0;
    std::array<State, StepRequest::kMaxInterior> interior_x{};
    std::array<Aux, StepRequest::kMaxInterior> interior_a{};

    const Sys& system() const { return sys_; }

    // The samples of logged steps in the order a live run takes them: each step's
    // interior samples (as many as it took), then the state after it. `on_sample(x, a)`
    // gets each.
    template <class F>
    void replay_samples(const StepLog& steps, F&& on_sample) const {
        State xc, fc;
        for (const LoggedStep& st : steps) {
            const int k = st.interior;
            if (st.h > 0.0)
                for (int j = 0; j < k; ++j) {
                    const double tau = st.h_end * (j + 1) / (k + 1);
                    DP5::dense_at(st.r, tau, st.h, xc);
                    on_sample(xc, sys_.rhs(st.mode, st.s + tau, xc, fc));
                }
            on_sample(st.x, st.a);
        }
    }

    // The state `tau` into a logged step (0 <= tau <= st.taken()) and its Aux: on the
    // Dormand-Prince step's dense output, or an RK4 step of length tau from its start.
    Aux state_in(const LoggedStep& st, double tau, State& xc) const {
        State fc;
        if (st.rk4_h > 0.0) {
            const State& x0 = st.r[0];
            const State& f0 = st.r[1];
            State k2, k3, k4;
            sys_.rhs(st.mode, st.s + 0.5 * tau, State(x0 + (0.5 * tau) * f0), k2);
            sys_.rhs(st.mode, st.s + 0.5 * tau, State(x0 + (0.5 * tau) * k2), k3);
            sys_.rhs(st.mode, st.s + tau, State(x0 + tau * k3), k4);
            xc = x0 + (tau / 6.0) * (f0 + 2.0 * (k2 + k3) + k4);
        } else {
            DP5::dense_at(st.r, tau, st.h, xc);
        }
        return sys_.rhs(st.mode, st.s + tau, xc, fc);
    }

    // The system's initial state, or its section point z; the clock restarts at zero.
    void start_point() {
        step_underflow = false;
        n_interior = 0;
        sys_.start(*this);
    }
    void place_point(const typename Sys::Coords& z) {
        step_underflow = false;
        n_interior = 0;
        sys_.place(*this, z);
    }

protected:
    const Sys& sys_;
    using Values = std::array<double, Sys::kEvents>;

    // The events the mode watches, and their values at the step's start into g0.
    EventMask active_events(Values& g0) const {
        EventMask active = 0;
        for (int e = 0; e < Sys::kEvents; ++e) {
            const auto id = static_cast<EventId>(e);
            if (!Sys::event_active(id, mode)) continue;
            active |= bit(id);
            g0[e] = sys_.event_value(id, x, a);
        }
        return active;
    }

    EventMask crossings(EventMask active, const Values& g0, const State& x1, const Aux& a1) const {
        EventMask out = 0;
        for (int e = 0; e < Sys::kEvents; ++e) {
            const auto id = static_cast<EventId>(e);
            if ((active & bit(id)) && g0[e] < 0.0 && sys_.event_value(id, x1, a1) >= 0.0) out |= bit(id);
        }
        return out;
    }

    // Illinois (modified regula falsi) on G(tau) = g(solution at tau into the step), where
    // `at(tau, x, f)` returns the Aux of the stepper's own solution at tau (the RK4 step
    // of length tau, or the Dormand-Prince interpolant) and `state_at(tau, x)` gives the
    // state alone. An event function of the state alone is iterated on the state, and the
    // right-hand side is evaluated once, at the end: the same iterates and the same root,
    // without a right-hand side per iterate. Returns the right end of the final bracket
    // (where the event has crossed), with its state, derivative and Aux.
    template <class At, class StateAt>
    double locate(EventId id, double g_lo, double h_hi, State& x_hi, State& f_hi, Aux& a_hi, At&& at,
                  StateAt&& state_at) const {
        double lo = 0.0, hi = h_hi;
        double G_lo = g_lo, G_hi = sys_.event_value(id, x_hi, a_hi);
        const bool state_only = !Sys::event_needs_aux(id);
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
                Gc = sys_.event_value(id, xc, a_hi);  // a_hi is not read for these events
            } else {
                ac = at(c, xc, fc);
                Gc = sys_.event_value(id, xc, ac);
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

    // Given a step of length h from the point to x1 (f1, a1 at its end) in which the
    // events `crossed` changed sign, finds the earliest crossing, moves the point there
    // (x1, f1, a1 then hold the state, derivative and Aux just before the events), and
    // applies the events. Returns the events fired.
    template <class At, class StateAt>
    EventMask finish_with_events(EventMask active, const Values& g0, double h, State& x1, State& f1, Aux& a1,
                                 EventMask crossed, At&& at, StateAt&& state_at) {
        // Each candidate that has still crossed by the current right end shrinks the
        // bracket to its own root.
        for (int e = 0; e < Sys::kEvents; ++e) {
            const auto id = static_cast<EventId>(e);
            if (!(crossed & bit(id)) || sys_.event_value(id, x1, a1) < 0.0) continue;
            h = locate(id, g0[e], h, x1, f1, a1, at, state_at);
        }
        const EventMask fired = crossings(active, g0, x1, a1);
        clock.advance(h);
        x = x1;
        sys_.apply_events(*this, fired);
        return fired;
    }

    void record(StepLog& log, const std::array<State, 5>* r, double h, double h_end, double s, const Mode& md,
                int interior = 0) {
        LoggedStep& st = log.emplace_back();
        if (r) st.r = *r;
        st.interior = interior;
        st.h = h;
        st.h_end = h_end;
        st.s = s;
        st.mode = md;
        st.x = x;
        st.a = a;
    }
};

// Fixed-step RK4 (the paper's integrator) with located events: the events are placed on
// the RK4 step itself (a step of length tau from the step's start), so locating them
// costs no accuracy. It takes no interior samples (its step, dt, is already short) and
// carries no payload.
template <class Sys>
class Rk4 : public StepperBase<Sys> {
    using Base = StepperBase<Sys>;
    using Base::sys_;

public:
    using Base::a, Base::f, Base::x, Base::mode, Base::clock;
    explicit Rk4(const Sys& sys) : Base(sys) {}

    static constexpr bool kAdaptive = false;
    void start() { Base::start_point(); }
    void place(const typename Sys::Coords& z) { Base::place_point(z); }
    void restart_at_section() {}            // nothing carries over between steps
    void set_tolerances(double, double) {}  // a fixed step has none

    // One step of at most dt, shortened to the next stop time (a ramp end or `t_stop`);
    // if an event occurs inside, the step ends exactly there. Returns the events fired.
    EventMask step(double t_stop, const StepRequest& req = {}, NoPayload& = no_payload_) {
        const double h = sys_.clip_to_stop(*this, std::min(sys_.model().p.dt, t_stop - this->t()));
        // What a log records of the step's start (LoggedStep).
        const State x0 = req.log ? x : State(), f0 = req.log ? f : State();
        const Mode md0 = mode;
        const double s0 = this->t_ramp();
        const Clock c0 = clock;
        typename Base::Values g0{};
        const EventMask active = Base::active_events(g0);
        State x1, f1;
        rk4(h, x1);
        Aux a1 = sys_.rhs(mode, this->t_ramp() + h, x1, f1);
        EventMask fired = Base::crossings(active, g0, x1, a1);
        if (!fired) {
            clock.advance(h);
            x = x1;
            f = f1;
            a = a1;
        } else {
            const double s = this->t_ramp();
            fired = Base::finish_with_events(
                active, g0, h, x1, f1, a1, fired,
                [&](double t, State& xc, State& fc) {
                    rk4(t, xc);
                    return sys_.rhs(mode, s + t, xc, fc);
                },
                [&](double t, State& xc) { rk4(t, xc); });
        }
        if (req.log) {
            Base::record(*req.log, nullptr, 0.0, 0.0, s0, md0);
            LoggedStep& st = req.log->back();
            st.r[0] = x0;
            st.r[1] = f0;
            st.rk4_h = clock.since(c0);
        }
        return fired;
    }

private:
    static inline NoPayload no_payload_{};

    // Each stage's angles computed ahead (Sys::lookahead), as in Dopri5.
    void rk4(double h, State& out) const {
        const double s = this->t_ramp();
        State k2, k3, k4, tmp;
        tmp = x + (0.5 * h) * f;
        const auto g2 = sys_.lookahead(tmp);
        const auto g3 = sys_.lookahead(x, 0.5 * h, tmp);
        sys_.rhs(mode, s + 0.5 * h, tmp, g2, k2);
        tmp = x + (0.5 * h) * k2;
        Sys::adopt(g3, tmp);
        const auto g4 = sys_.lookahead(x, h, tmp);
        sys_.rhs(mode, s + 0.5 * h, tmp, g3, k3);
        tmp = x + h * k3;
        Sys::adopt(g4, tmp);
        sys_.rhs(mode, s + h, tmp, g4, k4);
        out = x + (h / 6.0) * (f + 2.0 * (k2 + k3) + k4);
    }
};

// Dormand-Prince 5(4) with FSAL and a continuous extension of order four over each
// step. Events are located on the interpolant; the state at an event is the
// interpolant's value there. Ramp ends and t_stop are stop times (the step is shortened
// to land on them). After every event the step restarts cleanly: the mode has changed,
// so f is re-evaluated and the step-size controller forgets its history (it keeps only
// the last step size as a first guess).
//
// Error control: max over all components (the quadratures included, so the cycle
// averages are as accurate as the state; the elastic tether's, zero with the rigid
// tether, add nothing) of |err_i| / (atol + rtol max(|x_i|, |x1_i|)).
template <class Sys>
class Dopri5 : public StepperBase<Sys> {
    using Base = StepperBase<Sys>;
    using Base::sys_;

public:
    using Base::a, Base::f, Base::x, Base::mode, Base::clock;
    explicit Dopri5(const Sys& sys) : Base(sys), rtol_(sys.model().p.ode_rtol), atol_(sys.model().p.ode_atol) {}

    // The longest step: the event functions are checked only at step ends, so a step
    // must be short against the cycle (about 3 s) for no sign change to hide inside one.
    // It bounds the steps of the engaged phase, where the solution is smooth; the idle
    // phase's steps are set by the error of V2A (docs/performance.md has the choice).
    static constexpr double kMaxStep = 0.2;
    // Below this step (s) the error control has failed.
    static constexpr double kMinStep = 1e-12;
    // The first step size tried after a start: the controller adapts it at once.
    static constexpr double kFirstStep = 1e-3;

    static constexpr bool kAdaptive = true;
    void set_tolerances(double rtol, double atol) {
        rtol_ = rtol;
        atol_ = atol;
    }
    void start() {
        Base::start_point();
        restart_at_section();
    }
    void place(const typename Sys::Coords& z) {
        Base::place_point(z);
        restart_at_section();
    }
    // The same first step whenever the state is placed afresh, so that a cycle from a
    // given state does not depend on what was integrated before it.
    void restart_at_section() {
        h_ = kFirstStep;
        restart();
    }

    // One accepted step of at most kMaxStep, shortened to the next stop time; if an event
    // occurs inside, the step ends exactly there. `pl` rides along (variational.hpp).
    template <class Payload = NoPayload>
    EventMask step(double t_stop, const StepRequest& req, Payload& pl) {
        typename Base::Values g0{};
        const EventMask active = Base::active_events(g0);
        const double s = this->t_ramp();
        this->n_interior = 0;
        if constexpr (Payload::kActive) pl.begin_step(sys_, *this, s);
        for (;;) {
            const double h = sys_.clip_to_stop(*this, std::min({h_, kMaxStep, t_stop - this->t()}));
            const bool clipped = h < h_;
            State x1;
            Aux a1 = stages(h, s, x1, pl);
            const double en = error_norm(h, x1);
            if (!(en <= 1.0)) {
                // Rejected (or non-finite: shrink hard). At a vanishing step the run
                // gives up: a non-finite state is left for the caller's check, a finite
                // one is flagged as an underflow.
                if (h >= kMinStep) {
                    h_ = std::isfinite(en) ? h * std::max(0.2, 0.9 * std::pow(en, -0.2)) : 0.1 * h;
                    continue;
                }
                this->step_underflow = std::isfinite(en);
                if constexpr (Payload::kActive) pl.fail();
                accept(h, x1, a1);
                return 0;
            }
            if constexpr (Payload::kActive) pl.accepted(h);
            adapt(h, en, clipped);
            const EventMask crossed = Base::crossings(active, g0, x1, a1);
            if (!crossed) {
                finish_plain(h, s, x1, a1, req, pl);
                return 0;
            }
            return finish_at_event(active, g0, h, s, x1, a1, crossed, req, pl);
        }
    }
    EventMask step(double t_stop, const StepRequest& req = {}) {
        NoPayload none;
        return step(t_stop, req, none);
    }

private:
    // Forget the controller's history after a discontinuity in the state or the mode.
    void restart() { log_err_old_ = kLogErrFloor; }

    // The stages of a step of length h from ramp time s (k_[1..6], the end state x1 and
    // its Aux; k_[6] is its derivative). Each stage's state is the sum of the part known
    // before the last stage and that stage's term, so that it waits for one product and
    // one sum after the last stage instead of the whole sum; and each stage's angles are
    // computed ahead (Sys::lookahead), to overlap with the last stage's right-hand side.
    template <class Payload>
    [[gnu::always_inline]] Aux stages(double h, double s, State& x1, Payload& pl) {
        using T = DP5;
        k_[0] = f;
        State tmp = x + (h * T::a21) * k_[0];
        State p3 = x + (h * T::a31) * k_[0];
        State p4 = x + (h * T::a41) * k_[0];
        State p5 = x + (h * T::a51) * k_[0];
        State p6 = x + (h * T::a61) * k_[0];
        State p7 = x + (h * T::a71) * k_[0];
        auto g = sys_.lookahead(tmp);
        auto g_n = sys_.lookahead(p3, h * T::a32, tmp);
        [[maybe_unused]] const Aux a2 = sys_.rhs(mode, s + T::c2 * h, tmp, g, k_[1]);
        if constexpr (Payload::kActive) pl.template stage<1>(sys_, h, T::c2 * h, tmp, g.g, a2);
        tmp = p3 + (h * T::a32) * k_[1];
        Sys::adopt(g_n, tmp);
        p4 += (h * T::a42) * k_[1];
        p5 += (h * T::a52) * k_[1];
        p6 += (h * T::a62) * k_[1];
        g = g_n;
        g_n = sys_.lookahead(p4, h * T::a43, tmp);
        [[maybe_unused]] const Aux a3 = sys_.rhs(mode, s + T::c3 * h, tmp, g, k_[2]);
        if constexpr (Payload::kActive) pl.template stage<2>(sys_, h, T::c3 * h, tmp, g.g, a3);
        tmp = p4 + (h * T::a43) * k_[2];
        Sys::adopt(g_n, tmp);
        p5 += (h * T::a53) * k_[2];
        p6 += (h * T::a63) * k_[2];
        p7 += (h * T::a73) * k_[2];
        g = g_n;
        g_n = sys_.lookahead(p5, h * T::a54, tmp);
        [[maybe_unused]] const Aux a4 = sys_.rhs(mode, s + T::c4 * h, tmp, g, k_[3]);
        if constexpr (Payload::kActive) pl.template stage<3>(sys_, h, T::c4 * h, tmp, g.g, a4);
        tmp = p5 + (h * T::a54) * k_[3];
        Sys::adopt(g_n, tmp);
        p6 += (h * T::a64) * k_[3];
        p7 += (h * T::a74) * k_[3];
        g = g_n;
        g_n = sys_.lookahead(p6, h * T::a65, tmp);
        [[maybe_unused]] const Aux a5 = sys_.rhs(mode, s + T::c5 * h, tmp, g, k_[4]);
        if constexpr (Payload::kActive) pl.template stage<4>(sys_, h, T::c5 * h, tmp, g.g, a5);
        tmp = p6 + (h * T::a65) * k_[4];
        Sys::adopt(g_n, tmp);
        p7 += (h * T::a75) * k_[4];
        g = g_n;
        g_n = sys_.lookahead(p7, h * T::a76, tmp);
        [[maybe_unused]] const Aux a6 = sys_.rhs(mode, s + h, tmp, g, k_[5]);
        if constexpr (Payload::kActive) pl.template stage<5>(sys_, h, h, tmp, g.g, a6);
        x1 = p7 + (h * T::a76) * k_[5];
        Sys::adopt(g_n, x1);
        const Aux a1 = sys_.rhs(mode, s + h, x1, g_n, k_[6]);
        if constexpr (Payload::kActive) pl.end_stage(sys_, h, x1, g_n.g, a1);
        return a1;
    }

    double error_norm(double h, const State& x1) const {
        using T = DP5;
        const State err =
            h * (T::e1 * k_[0] + T::e3 * k_[2] + T::e4 * k_[3] + T::e5 * k_[4] + T::e6 * k_[5] + T::e7 * k_[6]);
        double en = 0.0;
        for (int i = 0; i < N_STATE; ++i)
            en = std::max(en, std::abs(err[i]) / (atol_ + rtol_ * std::max(std::abs(x[i]), std::abs(x1[i]))));
        return en;
    }

    // Lund's PI controller as in DOPRI5 (beta = 0.04): fac = en^(0.2 - 0.75 beta)
    // err_old^(-beta) / 0.9, from one logarithm and one exponential, both base 2 and
    // approximate (controller_log2). A step shortened to a stop time says nothing about
    // the step size the solution allows: the earlier proposal is kept then.
    void adapt(double h, double en, bool clipped) {
        const double log_en = controller_log2(std::max(en, 1e-10));
        const double fac = controller_exp2((0.2 - 0.04 * 0.75) * log_en - 0.04 * log_err_old_) / 0.9;
        const double h_new = h / std::clamp(fac, 0.1, 5.0);
        log_err_old_ = std::max(log_en, kLogErrFloor);
        if (!clipped) h_ = h_new;
        else h_ = std::max(h_, h_new);
    }

    void accept(double h, const State& x1, const Aux& a1) {
        clock.advance(h);
        x = x1;
        f = k_[6];
        a = a1;
    }

    // The step accepted whole: its interior samples and its record if asked for.
    template <class Payload>
    void finish_plain(double h, double s, const State& x1, const Aux& a1, const StepRequest& req, Payload& pl) {
        if (req.interior > 0 || req.log) DP5::dense_coefficients(x, x1, k_, h, r_);
        if (req.interior > 0) sample_interior(req.interior, h, h, s, mode);
        accept(h, x1, a1);
        if constexpr (Payload::kActive) pl.accept_whole(sys_, h, s);
        if (req.log) Base::record(*req.log, &r_, h, h, s, mode, logged_interior(req));
    }

    // The step cut at its earliest event: located on the interpolant, the events
    // applied, the payload carried across them.
    template <class Payload>
    EventMask finish_at_event(EventMask active, const typename Base::Values& g0, double h, double s, State& x1,
                              Aux& a1, EventMask crossed, const StepRequest& req, Payload& pl) {
        DP5::dense_coefficients(x, x1, k_, h, r_);
        if constexpr (Payload::kActive) pl.dense(h);
        State f1 = k_[6];
        const auto interpolate = [&](double tau, State& xc) { DP5::dense_at(r_, tau, h, xc); };
        const Mode mode0 = mode;
        const Clock t0 = clock;
        const EventMask fired = Base::finish_with_events(
            active, g0, h, x1, f1, a1, crossed,
            [&](double t, State& xc, State& fc) {
                interpolate(t, xc);
                return sys_.rhs(mode, s + t, xc, fc);
            },
            interpolate);
        // The step ran to the event, in the mode before it.
        const double tau = clock.since(t0);
        if (req.interior > 0) sample_interior(req.interior, tau, h, s, mode0);
        if (req.log) Base::record(*req.log, &r_, h, tau, s, mode0, logged_interior(req));
        if constexpr (Payload::kActive) pl.across_event(sys_, *this, fired, mode0, s, tau, h, x1, f1, a1);
        restart();
        return fired;
    }

    // The samples inside a logged step: those it took, or, not sampled as it ran, those a
    // reported cycle's replay takes (replay_samples).
    int logged_interior(const StepRequest& req) const {
        return req.interior > 0 ? this->n_interior : StepRequest::kExtremeInterior;
    }

    // k states evenly inside [0, h_end] of the step of length h that started at ramp
    // time s in `md`.
    void sample_interior(int k, double h_end, double h, double s, const Mode& md) {
        k = std::min(k, StepRequest::kMaxInterior);
        State fc;
        for (int j = 0; j < k; ++j) {
            const double tau = h_end * (j + 1) / (k + 1);
            const auto u = static_cast<std::size_t>(j);
            DP5::dense_at(r_, tau, h, this->interior_x[u]);
            this->interior_a[u] = sys_.rhs(md, s + tau, this->interior_x[u], fc);
        }
        this->n_interior = k;
    }

    double rtol_, atol_;
    double h_ = kFirstStep;  // proposal for the next step
    // log2 of the last accepted step's error norm, at least log2(1e-4) (1e-4 as in DOPRI5).
    static constexpr double kLogErrFloor = -13.287712379549449;  // log2(1e-4)
    double log_err_old_ = kLogErrFloor;
    std::array<State, 7> k_;
    std::array<State, 5> r_;
};

}  // namespace kite::detail
