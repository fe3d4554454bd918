// What every method does with a trajectory: step to the next arm minimum with the
// checks of the valid range, record a cycle's extremes and trace, sum its integrals,
// account for the simulated time, and turn a cycle into a result (docs/methods.md,
// "Metrics and how extremes are located"). Private to core.
#pragma once

#include "kite/simulate.hpp"

#include "integrators.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <type_traits>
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

// Extremes and trace rows of a reported cycle. The extremes are first those of the
// samples (each step's end, and any points inside it the step was asked for);
// then locate() finds each one on the steps' own interpolant between the samples around
// it (docs/methods.md, "Metrics and how extremes are located").
struct Recorder {
    const Model* m = nullptr;
    std::vector<TraceRow>* trace = nullptr;
    Recorder() = default;
    Recorder(const Model* model, std::vector<TraceRow>* rows) : m(model), trace(rows) {}
    double Ft_max = -kInf, Ft_min = kInf, th_max = -kInf, th_min = kInf;
    double ld_max = -kInf, ld_min = kInf, ae_max = -kInf, ae_min = kInf, VK_max = 0.0, VR_max = 0.0;
    double r_max = -kInf;  // the kite's largest distance from A (elastic tether)

    // The quantities whose extremes are reported, at a sample.
    enum Quantity : int { Q_FT = 0, Q_TH, Q_LD, Q_AE, Q_VK, Q_VR, Q_R, kQuantities };
    using Values = std::array<double, kQuantities>;
    static Values quantities(const State& x, const Aux& a) {
        return {a.Ft, x[TH], a.CL / a.CD, a.alpha_eff, std::hypot(a.V1, a.V2), a.VR, x[RT]};
    }
    // Every sample's quantities in order, kept for locate() (while `keep`).
    bool keep = false;
    std::vector<Values> samples;

    void extremes(const State& x, const Aux& a) {
        const Values q = quantities(x, a);
        if (keep) samples.push_back(q);
        Ft_max = std::max(Ft_max, q[Q_FT]);
        Ft_min = std::min(Ft_min, q[Q_FT]);
        th_max = std::max(th_max, q[Q_TH]);
        th_min = std::min(th_min, q[Q_TH]);
        ld_max = std::max(ld_max, q[Q_LD]);
        ld_min = std::min(ld_min, q[Q_LD]);
        ae_max = std::max(ae_max, q[Q_AE]);
        ae_min = std::min(ae_min, q[Q_AE]);
        VK_max = std::max(VK_max, q[Q_VK]);
        VR_max = std::max(VR_max, q[Q_VR]);
        r_max = std::max(r_max, q[Q_R]);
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

    // Locates each extreme of the kept samples on the steps of `log`, the steps those
    // samples were taken on (each step's interior samples, then its end; one sample of
    // the cycle's start before them, or none), and then forgets the samples.
    template <class In>
    void locate(const In& in, const StepLog& log);
};

// The largest value of g on [a, b] near x, given its values at a, x and b (x inside,
// g(x) at least g(a) and g(b)): Brent's method (parabolic steps, golden sections when
// they fail) on -g, to `tol` in the argument. The first step is the parabola's vertex
// through the three points given.
template <class G>
double maximise(G&& g, double a, double ga, double x, double gx, double b, double gb, double tol) {
    constexpr double kGolden = 0.3819660112501051;  // (3 - sqrt(5)) / 2
    double best = std::max({ga, gx, gb});
    double w = a, v = b, fx = -gx, fw = -ga, fv = -gb;
    double d = 0.0, e = b - a;  // e: the step before last, large so the parabola is tried first
    for (int iter = 0; iter < 40; ++iter) {
        const double xm = 0.5 * (a + b), tol2 = 2.0 * tol;
        if (std::abs(x - xm) <= tol2 - 0.5 * (b - a)) break;
        bool golden = true;
        if (std::abs(e) > tol) {
            double r = (x - w) * (fx - fv), q = (x - v) * (fx - fw), pp = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if (q > 0.0) pp = -pp;
            q = std::abs(q);
            if (std::abs(pp) < std::abs(0.5 * q * e) && pp > q * (a - x) && pp < q * (b - x)) {
                e = d;
                d = pp / q;
                const double u = x + d;
                if (u - a < tol2 || b - u < tol2) d = xm >= x ? tol : -tol;
                golden = false;
            }
        }
        if (golden) {
            e = (x >= xm ? a : b) - x;
            d = kGolden * e;
        }
        const double u = std::abs(d) >= tol ? x + d : x + (d > 0.0 ? tol : -tol);
        const double fu = -g(u);
        best = std::max(best, -fu);
        if (fu <= fx) {
            (u >= x ? a : b) = x;
            v = w, fv = fw, w = x, fw = fx, x = u, fx = fu;
        } else {
            (u < x ? a : b) = u;
            if (fu <= fw || w == x) {
                v = w, fv = fw, w = u, fw = fu;
            } else if (fu <= fv || v == x || v == w) {
                v = u, fv = fu;
            }
        }
    }
    return best;
}

template <class In>
void Recorder::locate(const In& in, const StepLog& log) {
    std::size_t expected = 0;
    for (const LoggedStep& st : log) expected += (st.h > 0.0 ? st.interior : 0) + 1;
    const std::vector<Values> q = std::move(samples);
    samples.clear();
    if (q.size() != expected && q.size() != expected + 1) return;  // not this log's samples: keep the sampled ones
    // Where each sample is: its step and the time into it.
    struct Where {
        std::size_t step;
        double tau;
    };
    std::vector<Where> at;
    at.reserve(q.size());
    if (q.size() == expected + 1) at.push_back({0, 0.0});
    for (std::size_t k = 0; k < log.size(); ++k) {
        const LoggedStep& st = log[k];
        if (st.h > 0.0)
            for (int j = 0; j < st.interior; ++j) at.push_back({k, st.h_end * (j + 1) / (st.interior + 1)});
        at.push_back({k, st.taken()});
    }
    // Each extreme, as the largest of sign * quantity.
    struct Target {
        Quantity qty;
        double sign;
        double* value;
    };
    const Target targets[] = {{Q_FT, 1.0, &Ft_max}, {Q_FT, -1.0, &Ft_min}, {Q_TH, 1.0, &th_max},
                              {Q_TH, -1.0, &th_min}, {Q_LD, 1.0, &ld_max}, {Q_LD, -1.0, &ld_min},
                              {Q_AE, 1.0, &ae_max}, {Q_AE, -1.0, &ae_min}, {Q_VK, 1.0, &VK_max},
                              {Q_VR, 1.0, &VR_max}, {Q_R, 1.0, &r_max}};
    const std::size_t n = q.size();
    State xc;
    for (const Target& t : targets) {
        if (t.qty == Q_R && !(m && m->elastic)) continue;  // the rigid tether's r is not a state
        const auto v = [&](std::size_t i) { return t.sign * q[i][t.qty]; };
        const auto value_at = [&](std::size_t k, double tau) {
            return t.sign * quantities(xc, in.state_in(log[k], tau, xc))[t.qty];
        };
        double best = t.sign * *t.value;
        for (std::size_t i = 0; i < n; ++i) {
            const double vi = v(i);
            const double dl = i > 0 ? vi - v(i - 1) : 0.0, dr = i + 1 < n ? vi - v(i + 1) : 0.0;
            // A sample at least as high as its neighbours, and not on a plateau.
            if (dl < 0.0 || dr < 0.0 || (dl == 0.0 && dr == 0.0)) continue;
            // A smooth peak between neighbours rises above the middle sample by at most an
            // eighth of the two drops to them (a parabola's vertex): only a sample within
            // four times that of the best value so far can hold the extreme.
            if (vi + 0.25 * (dl + dr) < best) continue;
            // The bracket from the sample before to the one after, in time u from sample
            // i: before it in i's step, after it in i's step or (i ending its step) in the
            // next one. At the cycle's ends the bracket stops at the end sample.
            const Where mid = at[i];
            const bool ends_step = mid.tau == log[mid.step].taken();
            const double u_lo = i > 0 ? (at[i - 1].step == mid.step ? at[i - 1].tau : 0.0) - mid.tau : 0.0;
            const double u_hi = i + 1 < n ? (ends_step ? at[i + 1].tau : at[i + 1].tau - mid.tau) : 0.0;
            if (!(u_hi - u_lo > 0.0)) continue;
            const auto g = [&](double u) {
                if (u <= 0.0 || !ends_step) return value_at(mid.step, mid.tau + u);
                return value_at(mid.step + 1, u);
            };
            const double tol = 1e-4 * (u_hi - u_lo);
            if (u_lo < 0.0 && u_hi > 0.0) {
                best = std::max(best, maximise(g, u_lo, v(i - 1), 0.0, vi, u_hi, v(i + 1), tol));
            } else {
                // One side only (the cycle's first or last sample): its midpoint starts it.
                const double um = 0.5 * (u_lo + u_hi);
                best = std::max(best, maximise(g, u_lo, u_lo < 0.0 ? v(i - 1) : vi, um, g(um), u_hi,
                                               u_hi > 0.0 ? v(i + 1) : vi, tol));
            }
        }
        *t.value = t.sign * best;
    }
}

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
    const double len = m->elastic ? x[RT] : p.Lt;
    r.x = p.RA * std::cos(x[TH]) + len * std::cos(x[PHI]);
    r.z = p.RA * std::sin(x[TH]) + len * std::sin(x[PHI]);
    r.engaged = pt.mode.engaged;
    return r;
}

// Sums of the cycle integrals over the reported cycles.
struct Sums {
    double T = 0, omF = 0, V = 0, PK = 0, phi = 0, eng = 0;
    double loss = 0, aero = 0, slack = 0;  // the elastic tether's
    int cycles = 0;
    void add(double period, const State& x) {
        T += period;
        omF += x[Q_OMF];
        V += x[Q_V];
        PK += x[Q_PK];
        phi += x[Q_PHI];
        eng += x[Q_ENG];
        loss += x[Q_LOSS];
        aero += x[Q_AERO];
        slack += x[Q_SLACK];
        ++cycles;
    }
};

inline void reset_integrals(State& x) { x.tail<N_STATE - kFirstIntegral>().setZero(); }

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
    if constexpr (In::System::kElastic)
        if (!(x[RT] > 0.0))
            return Failure{Status::kite_out_of_range, "the kite reached the tether's point A: its distance " +
                                                          fmt(x[RT]) + " m at t = " + fmt(in.t()) + " s"};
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
// map's Jacobian, and back. A seed holds the section of the system that found it: the
// rigid tether's (OrbitSeed::kDim coordinates) or the elastic tether's (two more).
static_assert(kSectionDim == OrbitSeed::kDim);
using SectionMatrix = Eigen::Matrix<double, kSectionDim, kSectionDim>;
template <int N>
OrbitSeed make_seed(const Eigen::Matrix<double, N, 1>& z, double period,
                    const std::type_identity_t<Eigen::Matrix<double, N, N>>* J) {
    static_assert(N == OrbitSeed::kDim || N == OrbitSeed::kElasticDim);
    OrbitSeed s;
    s.dim = N;
    for (int i = 0; i < N; ++i) s.z[static_cast<std::size_t>(i)] = z[i];
    s.period = period;
    if (J)
        for (int i = 0; i < N; ++i)
            for (int j = 0; j < N; ++j) s.jacobian[static_cast<std::size_t>(i * N + j)] = (*J)(i, j);
    return s;
}
// The first coordinates of `a` as a section point of Vec's dimension.
template <class Vec = Section, std::size_t M>
Vec to_section(const std::array<double, M>& a) {
    static_assert(static_cast<std::size_t>(Vec::RowsAtCompileTime) <= M);
    Vec z;
    for (int i = 0; i < Vec::RowsAtCompileTime; ++i) z[i] = a[static_cast<std::size_t>(i)];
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
// sampled at its steps and then located (Recorder::locate), its trace if `rec` has one,
// its integrals into `sums`.
template <class In>
std::optional<Failure> report_cycle(In& in, double t_limit, Recorder& rec, Sums& sums) {
    const Clock t0 = in.clock;
    StepLog log;
    Leg leg;
    leg.step.interior = StepRequest::kExtremeInterior;
    leg.step.log = &log;
    leg.rec = &rec;
    rec.keep = true;
    rec.samples.clear();
    if (auto bad = to_next_minimum(in, t_limit, leg)) return bad;
    rec.locate(in, log);
    rec.keep = false;
    sums.add(in.clock.since(t0), in.x);
    reset_integrals(in.x);
    return std::nullopt;
}

}  // namespace kite::detail
