// The rocking-arm system as a hybrid system (docs/model.md, "Events" and "The flywheel and the hold"): the
// continuous right-hand side of model.hpp together with everything discrete about it:
// the event functions and which of them a mode watches, the mode changes and state
// resets each event applies (Table 1), the hold of the arm through the clutch, the stop
// times of the angle-of-attack shifts, the initial state, the arm-minimum section of the
// orbit method, and the linearisation the orbit method's variational equations need
// (the right-hand side's sensitivities and each event's saltation data).
//
// The integrators (integrators.hpp) and the orbit solver are written against this
// class and know nothing of kites: a new physical option (another state, a polar, a
// time-varying wind) changes model.hpp and this file.
#pragma once

#include "kite/model.hpp"
#include "kite/transient.hpp"

#include <Eigen/Core>

#include <array>
#include <bit>
#include <cmath>
#include <complex>

namespace kite::detail {

// Events. Each event function is signed so that the event fires when it crosses zero
// upward, from below zero to zero or above.
enum EventId : int {
    EV_ENGAGE,         // n omega rises to omegaF: gear G catches up with G2 (Eq. 1)
    EV_DISENGAGE,      // the clutch force FC falls below zero
    EV_FLYWHEEL_STOP,  // omegaF falls to zero: the flywheel is held, never turns backwards
    EV_RELEASE,        // the arm held at rest through the clutch: M rises to n WLOAD RF
    EV_AOA_DESCENT,    // theta rises through theta_dsc while ascent is the target (time 3)
    EV_AOA_ASCENT,     // theta falls through theta_asc while descent is the target (time 6)
    EV_ARM_MIN,        // omega crosses zero upward: time 1, a cycle starts
    EV_ARM_MAX,        // omega crosses zero downward: time 5
    EV_SLACK,          // elastic tether: the line's tension function falls to zero (it goes slack)
    EV_TAUT,           // elastic tether: it rises through zero (the line is stretched and pulls)
    N_EVENTS
};
using EventMask = unsigned;
constexpr EventMask bit(EventId e) { return 1u << e; }

// A point of a trajectory: the time, the continuous state, its derivative and the
// auxiliary quantities there in the current mode, and the mode. Only the hybrid system
// changes the mode.
struct Point {
    Clock clock;
    State x = State::Zero();
    State f = State::Zero();  // f(t, x) in the current mode
    Aux a{};                  // auxiliary quantities at (t, x)
    Mode mode;
    double t() const { return clock.value(); }
    // Time since the current angle-of-attack shift started: the right-hand side's only
    // explicit time (absolute time is mode.ramp_start plus it).
    double t_ramp() const { return clock.since(mode.ramp_start); }
};

// The orbit method's section coordinates at an arm minimum (omega = 0): theta, phi, V2A,
// omegaF, and the shift to alpha_asc in progress there: seconds since it started (tAOA
// once it is over) and the alpha it started from (alpha_asc once it is over).
inline constexpr int kSectionDim = 6;
using Section = Eigen::Matrix<double, kSectionDim, 1>;

// The variational equations' unknowns: the derivatives of the state with respect to the
// section coordinates z a cycle started from. The time since a shift started depends on
// the shift's start time, so the shift's start time and its starting alpha are carried
// too: constant between events, reset by an angle-of-attack event.
struct Sensitivities {
    using Dyn = Eigen::Matrix<double, kSectionDim, kDynamicStates>;
    // The columns theta, omega, phi, V2A: the ones the right-hand side reads (omegaF
    // enters none, and its own derivative is n times omega's, engaged, or 0).
    using Rate = Eigen::Matrix<double, kSectionDim, 4>;
    using Ramp = Eigen::Matrix<double, kSectionDim, 2>;
    using Row = Eigen::Matrix<double, kSectionDim, 1>;
    Dyn D;   // d(theta, omega, phi, V2A, omegaF)/dz, a column each
    Ramp C;  // d(start time of the shift, its starting alpha)/dz, a column each
    // False once the cycle meets a mode these equations do not follow (the arm held
    // through the clutch, the flywheel stopping while engaged, two events at once, a
    // non-finite derivative), or its steps let them grow unstably: the caller then
    // takes finite differences instead.
    bool ok = true;
    // At the arm minimum that ends the cycle: the total derivatives of the state, of the
    // shift's start and starting alpha, and of the minimum's time.
    bool at_minimum = false;
    Dyn D_min;
    Ramp C_min;
    Row dt_min;
};

// The wind the system sees: steady (V0, the paper's; every method but transients), or
// varying in time (a WindHistory, kite transient). The choice is a template argument so
// that the steady right-hand side carries no test for a wind it never has.
struct SteadyWind {
    static constexpr bool kVarying = false;
};
struct VaryingWind {
    static constexpr bool kVarying = true;
};

// The tether: the paper's rigid rod of fixed length, or an elastic line that can go
// slack (tether_EA > 0), whose kite has its distance r from A and its rate as states and
// whose slack and taut transitions are events. A template argument too, so that the
// rigid right-hand side, events and section are the paper model's alone.
struct RigidTether {
    static constexpr bool kElastic = false;
};
struct ElasticTether {
    static constexpr bool kElastic = true;
};

template <class Wind, class Tether = RigidTether>
class KiteSystemT {
public:
    explicit KiteSystemT(const Model& m) : m_(m) {}
    const Model& model() const { return m_; }
    static constexpr bool kElastic = Tether::kElastic;

    // The orbit method's section coordinates (Section's, and with the elastic tether the
    // stretch r - Lt and its rate dr/dt after them: the stretch, not r, so that the
    // solver's scale for it, and its finite-difference step, are those of a stretch of
    // centimetres to metres, not of the tether's length), and whether the variational equations follow this system (the
    // rigid tether's do; the elastic tether's Jacobian comes from finite differences).
    static constexpr int kDim = kElastic ? kSectionDim + 2 : kSectionDim;
    using Coords = Eigen::Matrix<double, kDim, 1>;
    static constexpr bool kVariational = !kElastic;

    // Right-hand sides evaluated (every stage, rejected steps, event location and
    // interior samples included): an evaluation's cost in a unit that does not depend on
    // the machine.
    mutable long rhs_evaluations = 0;

    // ---- The right-hand side --------------------------------------------------------

    // model.hpp's evaluate, counted; `s` is the time since the shift started.
    Aux rhs(const Mode& md, double s, const State& x, State& dx) const {
        ++rhs_evaluations;
        if constexpr (Wind::kVarying) return in_wind(md, s, x, angles_of(x), dx);
        else if constexpr (kElastic) return evaluate<true>(m_, md, s, x, angles_of(x), dx);
        else return evaluate(m_, md, s, x, dx);
    }
    // The angles' part of the right-hand side at x (with the elastic tether, at its r).
    [[gnu::always_inline]] Angles angles_of(const State& x) const {
        if constexpr (kElastic) return angles(m_, x[TH], x[PHI], x[RT]);
        else return angles(m_, x[TH], x[PHI]);
    }

    // With VaryingWind, the reference wind in time (a transient, transient.hpp): the wind
    // at the kite is scaled by V0(t) / V0, with t = the shift's start + s on the stepper's
    // clock. Its segments' ends are stop times (clip_to_stop); where it jumps (a step) the
    // caller stops there, moves `after_jump` on and refreshes the point.
    void set_wind(const WindHistory* w) {
        static_assert(Wind::kVarying, "a time-varying wind needs KiteSystemT<VaryingWind>");
        wind_ = w;
        inv_V0_ = 1.0 / m_.p.V0;
    }
    bool after_jump = false;
    // The part of a Runge-Kutta stage known before the previous stage's right-hand side
    // is done: the stage's angles theta and phi follow from that stage's own omega and
    // V2A (dtheta/dt and dphi/dt are states, not results), so their sines, cosines and
    // the wind are computed ahead, to overlap with it (model.hpp, `Angles`).
    // (With the elastic tether the kite's distance r is such a state too: dr/dt = V1A.)
    struct Lookahead {
        Angles g;
        double th, ph;
        double r;  // elastic tether only
    };
    // The stage whose state is `x` itself.
    [[gnu::always_inline]] Lookahead lookahead(const State& x) const {
        if constexpr (kElastic) return {angles(m_, x[TH], x[PHI], x[RT]), x[TH], x[PHI], x[RT]};
        else return {angles(m_, x[TH], x[PHI]), x[TH], x[PHI], 0.0};
    }
    // The next stage, whose state is p + ha k(cur) with `cur` the current stage's state.
    [[gnu::always_inline]] Lookahead lookahead(const State& p, double ha, const State& cur) const {
        const double th = p[TH] + ha * cur[OM];
        if constexpr (kElastic) {
            const double ph = p[PHI] + ha * (cur[V2A] * (1.0 / cur[RT]));
            const double r = p[RT] + ha * cur[V1A];
            return {angles(m_, th, ph, r), th, ph, r};
        } else {
            const double ph = p[PHI] + ha * (cur[V2A] * m_.inv_Lt);
            return {angles(m_, th, ph), th, ph, 0.0};
        }
    }
    // The stage's state takes the values computed ahead (equal to rounding).
    [[gnu::always_inline]] static void adopt(const Lookahead& la, State& x) {
        x[TH] = la.th;
        x[PHI] = la.ph;
        if constexpr (kElastic) x[RT] = la.r;
    }
    [[gnu::always_inline]] Aux rhs(const Mode& md, double s, const State& x, const Lookahead& la, State& dx) const {
        ++rhs_evaluations;
        if constexpr (Wind::kVarying) return in_wind(md, s, x, la.g, dx);
        else return evaluate<kElastic>(m_, md, s, x, la.g, dx);
    }
    void refresh(Point& p) const { p.a = rhs(p.mode, p.t_ramp(), p.x, p.f); }

    // Longest step to the next stop time, the end of the current angle-of-attack shift
    // (a kink in alpha), or `h` when there is none ahead. A remainder below 1e-14 s is
    // rounding of a shift's end already reached.
    double clip_to_stop(const Point& p, double h) const {
        if constexpr (Wind::kVarying) {
            const double to_boundary = wind_->next_boundary(p.t() + 1e-12) - p.t();
            if (to_boundary > 1e-14 && to_boundary < h) h = to_boundary;
        }
        if (p.mode.has_shift()) {
            const double to_ramp_end = m_.p.tAOA - p.t_ramp();
            if (to_ramp_end > 1e-14 && to_ramp_end < h) return to_ramp_end;
        }
        return h;
    }
    // Whether a step from ramp time `s` runs inside a shift (it ends at the shift's end).
    bool inside_shift(const Mode& md, double s) const { return md.has_shift() && m_.p.tAOA - s > 1e-14; }
    // Whether ramp time `s` is at a shift's end (the alpha partials drop to zero there).
    bool at_shift_end(double s) const { return m_.p.tAOA - s <= 1e-14; }

    // ---- Events ---------------------------------------------------------------------

    // The rigid tether watches none of the line's events.
    static constexpr int kEvents = kElastic ? N_EVENTS : EV_SLACK;

    static bool event_active(EventId e, const Mode& mode) {
        switch (e) {
            case EV_ENGAGE: return !mode.engaged;
            case EV_DISENGAGE: return mode.engaged;
            case EV_FLYWHEEL_STOP: return !mode.flywheel_held;
            case EV_RELEASE: return mode.arm_held();
            case EV_AOA_DESCENT: return !mode.descent_target;
            case EV_AOA_ASCENT: return mode.descent_target;
            case EV_SLACK: return !mode.slack;
            case EV_TAUT: return mode.slack;
            default: return true;
        }
    }
    // Whether an event function reads the auxiliary quantities (the clutch force and the
    // arm's moment do); the others are functions of the state alone.
    static bool event_needs_aux(EventId e) { return e == EV_DISENGAGE || e == EV_RELEASE; }

    double event_value(EventId e, const State& x, const Aux& a) const {
        switch (e) {
            case EV_ENGAGE: return m_.n * x[OM] - x[OMF];
            case EV_DISENGAGE: return -a.FC;
            case EV_FLYWHEEL_STOP: return -x[OMF];
            case EV_RELEASE: return a.M - m_.n * m_.load_torque;
            case EV_AOA_DESCENT: return x[TH] - m_.p.theta_dsc;
            case EV_AOA_ASCENT: return m_.p.theta_asc - x[TH];
            case EV_ARM_MIN: return x[OM];
            case EV_ARM_MAX: return -x[OM];
            case EV_SLACK: return -m_.line_tension_function(x[RT], x[V1A]);
            case EV_TAUT: return m_.line_tension_function(x[RT], x[V1A]);
            default: return 0.0;
        }
    }

    // The mode changes and resets of the events `fired` at p (Table 1), and p's
    // derivative in the new mode. The only place the mode changes, with settle_at_rest()
    // for a clutch that engages on a flywheel at rest.
    void apply_events(Point& pt, EventMask fired) const {
        const Params& p = m_.p;
        Mode& mode = pt.mode;
        bool at_rest = false;
        if (fired & bit(EV_FLYWHEEL_STOP)) {
            pt.x[OMF] = 0.0;
            at_rest = mode.engaged;  // the arm, geared to it, stops with it
            mode.flywheel_held = true;
            mode.engaged = false;
        }
        if (fired & bit(EV_DISENGAGE)) mode.engaged = false;
        if (fired & bit(EV_RELEASE)) mode.flywheel_held = false;  // M lifts the load: both move off
        if (fired & bit(EV_SLACK)) mode.slack = true;
        if (fired & bit(EV_TAUT)) mode.slack = false;
        if (fired & bit(EV_ENGAGE)) {
            at_rest = mode.flywheel_held;  // gear G catches the held flywheel: n omega = 0
            mode.engaged = true;
            mode.flywheel_held = false;
            pt.x[OMF] = m_.n * pt.x[OM];  // equal to rounding at the located instant: no jump
        }
        if (fired & (bit(EV_AOA_DESCENT) | bit(EV_AOA_ASCENT))) {
            const bool to_descent = (fired & bit(EV_AOA_DESCENT)) != 0;
            mode.ramp_from = m_.alpha(mode, pt.t_ramp());  // from the alpha in force at this instant
            mode.ramp_to = to_descent ? p.alpha_dsc : p.alpha_asc;
            mode.ramp_start = pt.clock;
            mode.descent_target = to_descent;
        }
        if (at_rest) settle_at_rest(pt);
        refresh(pt);
    }

    // ---- Starts and the section -----------------------------------------------------

    // The paper's initial state (docs/model.md, "The initial state"), clock at zero.
    void start(Point& pt) const {
        const Params& p = m_.p;
        pt.clock = Clock{};
        pt.x.setZero();
        pt.x[TH] = p.theta0;
        pt.x[OM] = p.omega0;
        pt.x[PHI] = p.phi0;
        pt.x[V2A] = p.V2A0;
        pt.x[OMF] = p.omegaF0;
        Mode& mode = pt.mode;
        mode = Mode{};
        mode.ramp_from = mode.ramp_to = p.alpha_asc;  // no shift in progress
        mode.descent_target = false;
        // finalize() guarantees n omega0 <= omegaF0: equal means gear G and G2 turn
        // together, so the clutch starts engaged (the paper's start: both at rest).
        mode.engaged = m_.n * p.omega0 >= p.omegaF0;
        mode.flywheel_held = !mode.engaged && p.omegaF0 <= 0.0;
        if constexpr (kElastic) start_line(pt);
        if (mode.engaged && p.omegaF0 <= 0.0) {  // arm and flywheel at rest together
            settle_at_rest(pt);
            return;
        }
        refresh(pt);
        if (mode.engaged && pt.a.FC < 0.0) {  // the clutch cannot pull: it starts free
            mode.engaged = false;
            mode.flywheel_held = pt.x[OMF] <= 0.0;
            refresh(pt);
        }
    }

    // Places the point at an arm minimum (omega = 0) in a section mode: clutch free,
    // flywheel turning, ascent the target. The clock restarts at zero.
    void place(Point& pt, const Coords& z) const {
        const double ramp_elapsed = z[4], ramp_from = z[5];
        pt.clock = Clock{};
        pt.x.setZero();
        pt.x[TH] = z[0];
        pt.x[PHI] = z[1];
        pt.x[V2A] = z[2];
        pt.x[OMF] = z[3];
        Mode& mode = pt.mode;
        mode = Mode{};
        // A flywheel at rest (it stopped during the idle phase and was held) is caught by
        // gear G at the minimum itself, where n omega = 0 = omegaF: the clutch engages
        // there, as at the paper's start. Otherwise the clutch is free.
        mode.engaged = z[3] <= 0.0;
        mode.flywheel_held = false;
        mode.descent_target = false;
        mode.ramp_to = m_.p.alpha_asc;
        const bool shift = ramp_elapsed < m_.p.tAOA;
        mode.ramp_from = shift ? ramp_from : mode.ramp_to;
        mode.ramp_start.hi = shift ? -ramp_elapsed : 0.0;
        if constexpr (kElastic) {
            pt.x[RT] = m_.p.Lt + z[kSectionDim];
            pt.x[V1A] = z[kSectionDim + 1];
            mode.slack = !(m_.line_tension_function(pt.x[RT], pt.x[V1A]) > 0.0);
        }
        if (mode.engaged) settle_at_rest(pt);
        else refresh(pt);
    }

    // The section coordinates of a point at an arm minimum.
    Coords section_of(const Point& pt) const {
        Coords z;
        z.template head<kSectionDim>() << pt.x[TH], pt.x[PHI], pt.x[V2A], caught_at_rest(pt) ? 0.0 : pt.x[OMF],
            section_ramp_elapsed(pt), section_ramp_from(pt);
        if constexpr (kElastic) {
            z[kSectionDim] = pt.x[RT] - m_.p.Lt;
            z[kSectionDim + 1] = pt.x[V1A];
        }
        return z;
    }

    // Whether the mode is a section mode of place(): the clutch free with the flywheel
    // turning, or just engaged on a flywheel at rest.
    bool in_section_mode(const Point& pt) const {
        const Mode& mode = pt.mode;
        const bool free = !mode.engaged && !mode.flywheel_held;
        return (free || caught_at_rest(pt)) && !mode.descent_target && mode.ramp_to == m_.p.alpha_asc;
    }
    // Whether an angle-of-attack shift is in progress.
    bool shifting(const Point& pt) const { return pt.mode.has_shift() && pt.t_ramp() < m_.p.tAOA; }

    // The return map jumps where the flywheel comes to rest: a cycle from a flywheel that
    // still turns at the minimum, however slowly, starts with the clutch free, and one
    // from a flywheel at rest starts caught by the clutch (section_of reads 0 then). A
    // cycle from z that ends at z1 caught at rest while z's flywheel turns is close to z
    // only across that jump, not at an orbit: z moves to the flywheel at rest, and true.
    static bool across_jump(Coords& z, const Coords& z1) {
        if (!(z1[3] == 0.0 && z[3] > 0.0)) return false;
        z[3] = 0.0;
        return true;
    }

    // ---- The linearisation (the orbit method's variational equations) --------------

    // The identity on the section coordinates at a point place() put there: omega = 0 is
    // fixed by the section, and the shift's start time -ramp_elapsed and its starting
    // alpha are carried while a shift is in progress. Not ok unless the clutch is free
    // (the equations do not follow the hold).
    void start_sensitivities(const Point& pt, Sensitivities& s) const {
        s.D.setZero();
        s.C.setZero();
        s.D(0, TH) = 1.0;
        s.D(1, PHI) = 1.0;
        s.D(2, V2A) = 1.0;
        s.D(3, OMF) = 1.0;
        if (shifting(pt)) {
            s.C(4, 0) = -1.0;
            s.C(5, 1) = 1.0;
        }
        s.ok = kVariational && !pt.mode.engaged && !pt.mode.flywheel_held;
        s.at_minimum = false;
    }

    // The columns of D the right-hand side reads, and D completed from a new value of
    // them: omegaF's column follows omega's, by n times its change while geared in `md`.
    static Sensitivities::Rate rate_part(const Sensitivities::Dyn& D) { return D.leftCols<4>(); }
    Sensitivities::Dyn complete(const Sensitivities::Dyn& D_start, const Mode& md,
                                const Sensitivities::Rate& R) const {
        Sensitivities::Dyn D;
        D.leftCols<4>() = R;
        D.col(OMF) = omegaF_column(D_start, md, R.col(OM));
        return D;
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

    // The variational equations' right-hand side: dD/dt at the state x in `md` (ramp
    // time s, inside a shift if `ramp`; its angles g and auxiliary quantities a), with
    // sensitivities D (its rate part) and C; the partials used into `d_out`, if given.
    [[gnu::always_inline]] Sensitivities::Rate sens_rhs(const Mode& md, double s, bool ramp, const State& x,
                                                        const Angles& g, const Aux& a, const Sensitivities::Rate& D,
                                                        const Sensitivities::Ramp& C, Partials* d_out = nullptr) const {
        const AlphaPartials al = alpha_partials(md, s, ramp);
        const Partials d = partials(m_, md, x, g, a);
        if (d_out) *d_out = d;
        const Sensitivities::Row dal = al.start * C.col(0) + al.from * C.col(1);
        Sensitivities::Rate K;
        K.col(TH) = D.col(OM);
        K.col(PHI) = D.col(V2A) * m_.inv_Lt;
        K.col(OM) = d.dom[D_TH] * D.col(TH) + d.dom[D_OM] * D.col(OM) + d.dom[D_PHI] * D.col(PHI) +
                    d.dom[D_V2A] * D.col(V2A) + d.dom[D_ALPHA] * dal;
        K.col(V2A) = d.dv2a[D_TH] * D.col(TH) + d.dv2a[D_OM] * D.col(OM) + d.dv2a[D_PHI] * D.col(PHI) +
                     d.dv2a[D_V2A] * D.col(V2A) + d.dv2a[D_ALPHA] * dal;
        return K;
    }

    // log max(1, |R(h lambda)|) over the eigenvalues lambda of the velocities' block of
    // the Jacobian (partials `d`), for Dormand-Prince's stability function R(z) =
    // sum_k<=5 z^k/k! + z^6/600. The state's error control keeps its own fast modes in
    // check, not the sensitivities': where h times a fast mode of the arm's and the
    // kite's velocities leaves the stability region, D grows by |R(h lambda)| a step
    // while the state, resting on its slow manifold, does not show it.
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

    // The saltation of the sensitivities across the event `fired`, located where the
    // point before it had state x0 (f0, a0 in md0 at ramp time s0 of a step inside a
    // shift if `ramp`); `after` is the point after it. With the event's time t*(z) from
    // g(state(t*), t*) = 0 and the event's reset R (omegaF = n omega when the clutch
    // engages, 0 when the flywheel stops; the shift's start and starting alpha at a
    // shift), the sensitivities after it are R (D + f0 dt*) + R_t dt* - f dt*.
    void saltation(Sensitivities& S, EventMask fired, const Mode& md0, double s0, bool ramp, const State& x0,
                   const State& f0, const Aux& a0, const Point& after) const {
        const bool one = std::has_single_bit(fired);
        if (!one || (fired & bit(EV_RELEASE)) || after.mode.arm_held() ||
            ((fired & bit(EV_FLYWHEEL_STOP)) && md0.engaged) || ((fired & bit(EV_ENGAGE)) && md0.flywheel_held)) {
            S.ok = false;
            return;
        }
        const auto id = static_cast<EventId>(std::countr_zero(fired));
        const AlphaPartials al = alpha_partials(md0, s0, ramp);
        EventGradient gr;
        if (!event_gradient(id, md0, x0, a0, al, gr)) {
            S.ok = false;
            return;
        }
        const Sensitivities::Dyn D = S.D;
        const Sensitivities::Ramp C = S.C;
        const double rate = gr.dx.dot(f0.head<kDynamicStates>()) + gr.dt;
        const Sensitivities::Row dt = -(D * gr.dx + C * gr.dramp) / rate;
        Sensitivities::Dyn Y = D + dt * f0.head<kDynamicStates>().transpose();  // the state's at the event
        if (id == EV_ARM_MIN) {
            S.D_min = Y;
            S.C_min = C;
            S.dt_min = dt;
            S.at_minimum = true;
        }
        if (id == EV_ENGAGE) Y.col(OMF) = m_.n * Y.col(OM);
        if (id == EV_FLYWHEEL_STOP) Y.col(OMF).setZero();
        S.D = Y - dt * after.f.head<kDynamicStates>().transpose();
        if (id == EV_AOA_DESCENT || id == EV_AOA_ASCENT) {
            S.C.col(0) = dt;
            S.C.col(1) = al.start * C.col(0) + al.from * C.col(1) + al.time * dt;
        }
        if (!std::isfinite(rate) || rate == 0.0 || !S.D.allFinite() || !S.C.allFinite()) S.ok = false;
    }

    // The return map's Jacobian at the section, from the sensitivities at the arm minimum
    // that ended the cycle (`end`, the point there): the state's rows, and the shift's
    // elapsed time (t* minus its start) and starting alpha while it is in progress.
    using SectionJacobian = Eigen::Matrix<double, kSectionDim, kSectionDim>;
    SectionJacobian section_jacobian(const Sensitivities& S, const Point& end) const {
        SectionJacobian J;
        J.row(0) = S.D_min.col(TH).transpose();
        J.row(1) = S.D_min.col(PHI).transpose();
        J.row(2) = S.D_min.col(V2A).transpose();
        J.row(3) = S.D_min.col(OMF).transpose();
        if (shifting(end)) {
            J.row(4) = (S.dt_min - S.C_min.col(0)).transpose();
            J.row(5) = S.C_min.col(1).transpose();
        } else {
            J.row(4).setZero();
            J.row(5).setZero();
        }
        return J;
    }

private:
    const Model& m_;
    const WindHistory* wind_ = nullptr;
    double inv_V0_ = 0.0;

    Aux in_wind(const Mode& md, double s, const State& x, Angles g, State& dx) const {
        g.V *= wind_->at(md.ramp_start.value() + s, after_jump) * inv_V0_;
        return evaluate<kElastic>(m_, md, s, x, g, dx);
    }

    // The elastic line at the start: stretched to carry the rigid tether's tension there
    // (at rest along it), or slack at its length where that tension is not positive.
    void start_line(Point& pt) const {
        State dx;
        pt.x[RT] = m_.p.Lt;
        pt.x[V1A] = 0.0;
        ++rhs_evaluations;
        const double F = evaluate<false>(m_, pt.mode, pt.t_ramp(), pt.x, angles(m_, pt.x[TH], pt.x[PHI]), dx).Ft;
        pt.mode.slack = !(F > 0.0);
        if (F > 0.0) pt.x[RT] += F / m_.line_k;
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
    void settle_at_rest(Point& pt) const {
        pt.x[OM] = 0.0;
        pt.x[OMF] = 0.0;
        pt.mode.engaged = true;
        pt.mode.flywheel_held = true;
        refresh(pt);
        if (pt.a.M >= m_.n * m_.load_torque) {
            pt.mode.flywheel_held = false;
        } else if (pt.a.M <= 0.0) {
            pt.mode.engaged = false;
        } else {
            return;  // held at rest: a is current
        }
        refresh(pt);
    }

    // The clutch engaged at the minimum on a flywheel that was at rest (omegaF = n omega,
    // zero to rounding); its section coordinate omegaF is then exactly 0.
    static bool caught_at_rest(const Point& pt) { return pt.mode.engaged && std::abs(pt.x[OMF]) <= 1e-9; }
    // The shift's elapsed time and starting alpha as place() takes them; a shift that
    // has run its course reads (tAOA, alpha_asc), so the two are constant then.
    double section_ramp_elapsed(const Point& pt) const {
        return pt.mode.has_shift() && pt.t_ramp() < m_.p.tAOA ? pt.t_ramp() : m_.p.tAOA;
    }
    double section_ramp_from(const Point& pt) const {
        return pt.mode.has_shift() && pt.t_ramp() < m_.p.tAOA ? pt.mode.ramp_from : m_.p.alpha_asc;
    }

    // omegaF's column of the sensitivities after a step in `md` whose omega column went
    // from D_start's to om_col.
    Sensitivities::Row omegaF_column(const Sensitivities::Dyn& D_start, const Mode& md,
                                     const Sensitivities::Row& om_col) const {
        if (md.engaged && !md.flywheel_held) return D_start.col(OMF) + m_.n * (om_col - D_start.col(OM));
        return D_start.col(OMF);
    }

    // An event function's gradient: by the dynamic states, by the shift's start time and
    // starting alpha, and by time. False for an event the variational equations do not
    // follow.
    struct EventGradient {
        Eigen::Matrix<double, kDynamicStates, 1> dx = Eigen::Matrix<double, kDynamicStates, 1>::Zero();
        Eigen::Matrix<double, 2, 1> dramp = Eigen::Matrix<double, 2, 1>::Zero();
        double dt = 0.0;
    };
    bool event_gradient(EventId id, const Mode& md0, const State& x0, const Aux& a0, const AlphaPartials& al,
                        EventGradient& gr) const {
        switch (id) {
            case EV_ENGAGE: gr.dx[OM] = m_.n; gr.dx[OMF] = -1.0; return true;
            case EV_DISENGAGE: {
                // g = -FC = -(n / RC) (IF n domega/dt + WLOAD RF), engaged.
                const Partials d = partials(m_, md0, x0, angles(m_, x0[TH], x0[PHI]), a0);
                const double k = -m_.n * m_.n * m_.p.IF / m_.p.RC;
                for (int u = 0; u < 4; ++u) gr.dx[u] = k * d.dom[static_cast<std::size_t>(u)];
                gr.dramp << k * d.dom[D_ALPHA] * al.start, k * d.dom[D_ALPHA] * al.from;
                gr.dt = k * d.dom[D_ALPHA] * al.time;
                return true;
            }
            case EV_FLYWHEEL_STOP: gr.dx[OMF] = -1.0; return true;
            case EV_AOA_DESCENT: gr.dx[TH] = 1.0; return true;
            case EV_AOA_ASCENT: gr.dx[TH] = -1.0; return true;
            case EV_ARM_MIN: gr.dx[OM] = 1.0; return true;
            case EV_ARM_MAX: gr.dx[OM] = -1.0; return true;
            default: return false;
        }
    }
};

using KiteSystem = KiteSystemT<SteadyWind>;
using GustySystem = KiteSystemT<VaryingWind>;
using GustyElasticSystem = KiteSystemT<VaryingWind, ElasticTether>;

}  // namespace kite::detail
