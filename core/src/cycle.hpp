// What every method does with a trajectory: step to the next arm minimum with the
// checks of the valid range, record a cycle's extremes and trace, sum its integrals,
// account for the simulated time, and turn a cycle into a result (docs/methods.md,
// "Metrics and how extremes are sampled"). Private to core.
#pragma once

#include "kite/simulate.hpp"

#include "integrators.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace kite::detail {

inline constexpr double kInf = std::numeric_limits<double>::infinity();
// Smallest arm swing (max - min, rad) that counts as an oscillation.
inline constexpr double kMinSwing = 1e-6;

inline std::string fmt(double v, int precision = 6) {
    std::ostringstream s;
    s.precision(precision);
    s << v;
    return s.str();
}

struct Failure {
    Status status;
    std::string message;
};

// Simulated time of one evaluation, across every restart of the stepper's clock (each
// cycle of the orbit method starts at zero), and how much of it t_max counts: an
// attempt that starts again from rest (a march after Newton's method failed, a cold
// start after a warm one led nowhere) has the whole of t_max, as a run from rest has, so
// that its outcome is that run's own. The one place simulated time is kept.
struct Budget {
    double spent = 0.0;      // before the stepper's clock last restarted, this attempt
    double uncharged = 0.0;  // of `spent`, what t_max does not count
    double earlier = 0.0;    // spent by earlier attempts that ended (added last)

    // The clock is about to restart: its time so far is spent.
    template <class In>
    void restart(const In& in) { spent += in.t(); }
    template <class In>
    double total(const In& in) const { return spent + in.t() + earlier; }
    double limit(const Params& p) const { return p.t_max - (spent - uncharged); }
    // The work so far no longer counts against t_max.
    void waive() { uncharged = spent; }
    // A fresh attempt after this one: its time counts in total(), not against t_max.
    template <class In>
    Budget next_attempt(const In& in) const { return Budget{0.0, 0.0, total(in)}; }
};

// Extremes and trace rows of a reported cycle.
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

    // The point after a step: its extremes, with those of the step's interior samples
    // (if the stepper took any), and a trace row.
    template <class In>
    void sample(const In& in) {
        for (int i = 0; i < in.n_interior; ++i)
            extremes(in.interior_x[static_cast<std::size_t>(i)], in.interior_a[static_cast<std::size_t>(i)]);
        extremes(in.x, in.a);
        if (trace) trace->push_back(row(in));
    }
    TraceRow row(const Point& pt) const;
};

inline TraceRow Recorder::row(const Point& pt) const {
    const Params& p = m->p;
    const Aux& a = pt.a;
    const State& x = pt.x;
    TraceRow r{};
    r.t = pt.t();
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
    r.VK = std::hypot(a.V1, a.V2);
    r.VR = a.VR;
    r.CL = a.CL;
    r.CD = a.CD;
    r.PK = a.PK;                        // Eq. 28 at point A
    r.PLOAD = p.WLOAD * p.RF * x[OMF];  // Eq. 29
    r.x = p.RA * std::cos(x[TH]) + p.Lt * std::cos(x[PHI]);
    r.z = p.RA * std::sin(x[TH]) + p.Lt * std::sin(x[PHI]);
    r.engaged = pt.mode.engaged;
    return r;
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

inline void reset_integrals(State& x) { x.tail<N_STATE - kDynamicStates>().setZero(); }

// Whether the state is still inside the model's valid range.
template <class In>
std::optional<Failure> check_state(const In& in) {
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
        return Failure{Status::kite_out_of_range, "the kite reached the ground: tether angle " + fmt(x[PHI] / deg) +
                                                      " deg at t = " + fmt(in.t()) + " s"};
    if (std::abs(x[TH]) >= 0.5 * std::numbers::pi)
        return Failure{Status::arm_out_of_range, "the rocking arm passed vertical: arm angle " + fmt(x[TH] / deg) +
                                                     " deg at t = " + fmt(in.t()) + " s"};
    return std::nullopt;
}

// A state that left the valid range in a step that moved an angle by more than 1 rad and
// by more than 10 times what its rate at the step's start gives is the integration blowing
// up, not the kite reaching the ground or the arm passing vertical: a physical exit
// crosses the boundary at the speed it had (docs/methods.md, "Statuses").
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

// One step with the checks of the valid range and of the step budget. Returns the events
// fired, or the failure.
template <class In, class Payload>
std::optional<Failure> checked_step(In& in, double t_limit, const StepRequest& req, Payload& pl, EventMask& fired) {
    const double th0 = in.x[TH], ph0 = in.x[PHI], dth0 = in.f[TH], dph0 = in.f[PHI], t0 = in.t();
    fired = in.step(t_limit, req, pl);
    if (auto bad = check_state(in)) {
        const bool left = bad->status == Status::kite_out_of_range || bad->status == Status::arm_out_of_range;
        if (left)
            if (auto blown = diverged(in, th0, ph0, dth0, dph0, in.t() - t0)) return blown;
        return bad;
    }
    if (++in.steps_taken > in.max_steps)
        return Failure{Status::not_converged, "the step budget max_steps = " +
                                                  fmt(static_cast<double>(in.max_steps)) + " was used up at t = " +
                                                  fmt(in.t()) + " s (a stiff design takes very short steps)"};
    return std::nullopt;
}

// The failure of a stretch that reached no new arm minimum in kNoOscillationSeconds.
template <class In>
Failure no_new_minimum(const In& in) {
    const std::string within = "the arm reached no new minimum within " + fmt(kNoOscillationSeconds) + " s";
    if (in.mode.arm_held())
        return Failure{Status::no_oscillation,
                       within + " and is held at " + fmt(in.x[TH] / deg) +
                           " deg: the kite's pull does not lift the load through the clutch (t = " + fmt(in.t()) +
                           " s)"};
    return Failure{Status::no_oscillation, within + " (t = " + fmt(in.t()) + " s)"};
}

// What a stretch of integration to the next arm minimum asks for: the step request, the
// recorder of each step (if any), and whether the run starts here from its initial
// state (the start-up transient's first swing).
struct Leg {
    StepRequest step;
    Recorder* rec = nullptr;
    bool from_start = false;
};

// Steps until the arm passes its next minimum (EV_ARM_MIN fired). Returns a failure, or
// nullopt at the minimum.
template <class In, class Payload = NoPayload>
std::optional<Failure> to_next_minimum(In& in, double t_limit, const Leg& leg = {}, Payload&& pl = NoPayload{}) {
    const double t_enter = in.t();
    double th_max = in.x[TH];
    bool swingless_is_rest = !leg.from_start;  // whether a minimum with no swing before it ends the run
    for (;;) {
        if (in.t() >= t_limit) return Failure{Status::not_converged, "the time limit t_max was reached"};
        if (in.t() - t_enter > kNoOscillationSeconds) return no_new_minimum(in);
        EventMask fired = 0;
        if (auto bad = checked_step(in, t_limit, leg.step, pl, fired)) return bad;
        if (leg.rec) leg.rec->sample(in);
        th_max = std::max(th_max, in.x[TH]);
        if (!(fired & bit(EV_ARM_MIN))) continue;
        if (th_max - in.x[TH] >= kMinSwing) return std::nullopt;
        // A minimum without a swing before it is the arm at rest, where omega crosses
        // zero only by rounding (an equilibrium, not a cycle), or the arm caught at rest
        // by the clutch. At the start of a run it may also be a dip: the arm, released at
        // rest or moving down, sinks by a fraction of a microradian before the kite's pull
        // turns it, and swings from there. So the first such minimum of a run is passed;
        // a second one with no swing between is rest.
        if (swingless_is_rest)
            return Failure{Status::no_oscillation,
                           "the arm came to rest at " + fmt(in.x[TH] / deg) + " deg (t = " + fmt(in.t()) + " s)"};
        swingless_is_rest = true;
        th_max = in.x[TH];
    }
}

// A section point as a warm-start seed, with the period and (if given) the return
// map's Jacobian, and back.
static_assert(kSectionDim == OrbitSeed::kDim);
using SectionMatrix = Eigen::Matrix<double, kSectionDim, kSectionDim>;
inline OrbitSeed make_seed(const Section& z, double period, const SectionMatrix* J) {
    OrbitSeed s;
    for (int i = 0; i < kSectionDim; ++i) s.z[static_cast<std::size_t>(i)] = z[i];
    s.period = period;
    if (J)
        for (int i = 0; i < kSectionDim; ++i)
            for (int j = 0; j < kSectionDim; ++j)
                s.jacobian[static_cast<std::size_t>(i * kSectionDim + j)] = (*J)(i, j);
    return s;
}
inline Section to_section(const std::array<double, OrbitSeed::kDim>& a) {
    Section z;
    for (int i = 0; i < kSectionDim; ++i) z[i] = a[static_cast<std::size_t>(i)];
    return z;
}

// The figures of an orbit's search that a result reports beside its cycle.
struct OrbitFigures {
    std::optional<double> residual;
    std::optional<int> iterations;
    std::optional<double> multiplier;
};

// The one result of a reported cycle (or of paper_cycles of them), for every method:
// the cycle metrics of docs/methods.md, the simulated time, and the orbit's figures.
Result cycle_result(Status status, const Model& m, const Sums& s, const Recorder& r, double simulated,
                    const OrbitFigures& orbit = {});
// A failed evaluation: the status and message, the simulated time, and the orbit's
// figures known so far.
Result failure_result(const Failure& f, double simulated, const OrbitFigures& orbit = {});

// Runs one whole cycle from the arm minimum `in` sits at, reporting it: its extremes
// sampled inside every step, its trace if `rec` has one, its integrals into `sums`.
template <class In>
std::optional<Failure> report_cycle(In& in, double t_limit, Recorder& rec, Sums& sums) {
    const Clock t0 = in.clock;
    Leg leg;
    leg.step.interior = StepRequest::kMaxInterior;
    leg.rec = &rec;
    if (auto bad = to_next_minimum(in, t_limit, leg)) return bad;
    sums.add(in.clock.since(t0), in.x);
    reset_integrals(in.x);
    return std::nullopt;
}

}  // namespace kite::detail
