// The orbit method (docs/methods.md, "The orbit method"): Newton's method on the return map at the
// arm-minimum section. Private to core.
//
// `return_map` integrates one cycle, section point to section point. `OrbitSolver` is
// one attempt of Newton's method, in named phases: a start (from rest, through the
// start-up transient and a warm-up cycle, or from a seed; a predicted seed close to its
// orbit straight at ode_rtol), the first cycle with its variational Jacobian, Newton's
// iterations (at a coarse tolerance, then at ode_rtol), the stability check and the
// report. `run_orbit` (simulate.cpp) is the fallback policy
// over such attempts: warm, then cold, then a march, then Newton again from the march.
#pragma once

#include "cycle.hpp"
#include "variational.hpp"

#include <Eigen/Dense>

#include <utility>

namespace kite::detail {

// The section's coordinates and the return map's Jacobian, of the system's dimension
// (Sys::kDim: the rigid tether's Section, or the elastic tether's with r and dr/dt).
template <int N>
using VecN = Eigen::Matrix<double, N, 1>;
template <int N>
using MatN = Eigen::Matrix<double, N, N>;

// Logs of cycles that are done with, kept for the next cycles on this thread with their
// capacity: a log of a cycle at ode_rtol is about 100 kB, and allocating it afresh for
// every evaluation (and touching new pages) cost more than the log saves.
inline thread_local std::vector<StepLog> spare_logs;

// One cycle of the return map P: section point z -> the section point at the next arm
// minimum, with the cycle's period, integrals and extremes. The map always starts the
// integrator the same way (clock at zero, the same first step), so P is a deterministic
// function of z alone: finite differences of it see no noise from history.
template <int N = kSectionDim>
struct Cycle {
    using Vec = VecN<N>;
    using Mat = MatN<N>;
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
    Vec z1 = Vec::Zero();
    Sums sums;
    Recorder rec;
    bool interior = false;  // its extremes include the steps' interior samples
    bool logged = false;    // its steps are in `log`, to be sampled inside if it is reported
    StepLog log;
    // The map's Jacobian at z from the cycle's variational equations, when asked for and
    // the cycle stayed in the modes they follow (has_J).
    bool has_J = false;
    Mat J = Mat::Zero();
};

// How a cycle samples its extremes: not at all (a cycle that is never reported: a
// finite difference, a cycle at the coarse tolerance), inside its steps as it runs (the
// reported cycle run again for a trace), or from its logged steps afterwards, if it
// turns out to be the one reported (sample_logged).
enum class Sampling { none, inside, logged };

// What a cycle of the map asks for besides its start: its sampling, the longest it may
// last (a trial step or a perturbation that fell into another regime, such as an arm
// held for good, fails then instead of running on to the no-oscillation limit or t_max),
// and its variational equations (Dormand-Prince only), for c.J.
struct CycleAsk {
    Sampling sampling = Sampling::none;
    double max_period = kInf;
    bool jacobian = false;
};

// A cycle of Newton's iteration (a trial step or a finite-difference perturbation) may
// last at most this many times the period of the cycle it departs from.
inline constexpr double kCycleLimit = 3.0;

template <class In, class C>
void attach_log(In&, C& c, Leg& leg) {
    c.log.clear();
    if (!c.logged) return;
    if (c.log.capacity() == 0) {
        if (!spare_logs.empty()) {
            c.log = std::move(spare_logs.back());
            spare_logs.pop_back();
        } else {
            c.log.reserve(256);  // a cycle at ode_rtol: about 150 steps
        }
    }
    leg.step.log = &c.log;
}

// One cycle of the map from z into c.
template <class In>
std::optional<Failure> return_map(const Model& m, In& in, Budget& budget, const typename In::System::Coords& z,
                                  Cycle<In::System::kDim>& c, const CycleAsk& ask = {}) {
    using Sys = typename In::System;
    const Sys& sys = in.system();
    budget.restart(in);
    in.place(z);
    c.has_J = false;
    if (auto bad = check_state(in)) return bad;
    c.sums = Sums{};
    c.rec = Recorder{&m, c.rec.trace};
    c.interior = ask.sampling == Sampling::inside;
    // A cycle sampled inside is logged too: its extremes are located on its steps.
    c.logged = ask.sampling == Sampling::logged || c.interior;
    c.rec.keep = c.logged;
    // Only a cycle with interior samples is ever reported (a logged one is sampled
    // afterwards, any other run again), so only such a cycle, or one that writes a
    // trace, records its extremes as it runs; a logged one records its start now and
    // the rest from its log.
    Leg leg;
    leg.rec = c.interior || c.rec.trace ? &c.rec : nullptr;
    if (leg.rec || c.logged) c.rec.sample(in);
    attach_log(in, c, leg);
    leg.step.interior = c.interior ? StepRequest::kExtremeInterior : 0;
    const double limit = budget.limit(m.p);
    const double t_limit = std::min(limit, ask.max_period);
    std::optional<Failure> bad;
    bool with_J = false;
    Variational<Sys> var;
    if constexpr (In::kAdaptive && Sys::kVariational) {
        if (ask.jacobian) var.start(sys, in);
        with_J = ask.jacobian && var.ok();
    }
    if (with_J) {
        if constexpr (In::kAdaptive && Sys::kVariational) bad = to_next_minimum(in, t_limit, leg, var);
    } else {
        bad = to_next_minimum(in, t_limit, leg);
    }
    if (bad && ask.max_period < limit && in.t() >= ask.max_period)
        bad = Failure{Status::not_converged, "a cycle of Newton's iteration took longer than " + fmt(ask.max_period) +
                                                 " s, " + fmt(kCycleLimit) + " times the period it started from"};
    if (bad) return bad;
    if (!sys.in_section_mode(in))
        return Failure{Status::not_converged, "the orbit reached its next arm minimum in another mode"};
    c.z1 = sys.section_of(in);
    c.sums.add(in.clock.since(Clock{}), in.x);
    if constexpr (Sys::kVariational) {
        if (with_J && var.S.ok && var.S.at_minimum) {
            c.J = sys.section_jacobian(var.S, in);
            // As the finite differences do: a coordinate the map returns bit for bit is
            // pinned by the mode, and its column is never used.
            for (int j = 0; j < kSectionDim; ++j)
                if (c.z1[j] == z[j]) c.J.col(j).setZero();
            c.has_J = c.J.allFinite();
        }
    }
    return std::nullopt;
}

// The interior samples of a logged cycle, now that it is the one reported: the extremes
// it would have had with interior samples taken as it ran, to the last bit.
template <class In, class C>
void sample_logged(const In& in, C& c) {
    in.replay_samples(c.log, [&](const State& x, const Aux& a) { c.rec.extremes(x, a); });
    c.interior = true;
}

// Newton's step control (docs/methods.md, "The orbit method"; docs/performance.md, "Why
// the orbit method's constants are what they are", has the measurements behind each). The trust region in the scaled norm: its first
// radius, and its bounds.
inline constexpr double kTrustFirst = 0.25;
inline constexpr double kTrustMin = 0.05;
inline constexpr double kTrustMax = 1.0;
// The coarse phase's integration tolerance, and the estimated distance from the coarse
// orbit at which it hands over to ode_rtol.
inline constexpr double kCoarseTol = 3e-4;
inline constexpr double kCoarseSwitch = 1e-3;
// Fresh Jacobians at stalled steps, at most.
inline constexpr int kRefreshes = 3;
inline constexpr int kWarmupCycles = 1;
// The fallback march hands the orbit back to Newton's method at this estimated distance
// from it, and that second attempt has at most this many iterations.
inline constexpr double kHandoverDistance = 1e-2;
inline constexpr int kRetryMaxIter = 10;
// A warm seed predicted this close to its orbit (OrbitSeed::predicted_error) starts at
// ode_rtol with a variational cycle; it goes on at ode_rtol if that cycle puts it within
// kWarmFineStart, and takes the coarse phase otherwise.
inline constexpr double kFineStartPrediction = 2e-4;
inline constexpr double kWarmFineStart = 1e-3;

// How an attempt of Newton's method ended: with a result that ends the evaluation, or a
// failure the fallback policy handles (why, the iterations spent, and whether a march
// would start from rest or from the arm minimum `in` sits at).
struct Attempt {
    std::optional<Result> result;
    std::string why;
    int iterations = 0;  // Newton's iterations spent
    bool march_from_start = true;

    static Attempt done(Result r, int iterations = 0) { return Attempt{std::move(r), {}, iterations, true}; }
    static Attempt failed(std::string why, int iterations, bool from_start = true) {
        return Attempt{std::nullopt, std::move(why), iterations, from_start};
    }
};

template <class In>
class OrbitSolver {
    static constexpr int kDim = In::System::kDim;
    using Vec = VecN<kDim>;
    using Mat = MatN<kDim>;
    using Cycle = detail::Cycle<kDim>;

public:
    // cold: from rest; warm: from a neighbour's seed; retry: from the state a fallback
    // march reached (fewer iterations; an unstable orbit is its result, not a fallback).
    enum class Kind { cold, warm, retry };

    OrbitSolver(const Model& m, In& in, Budget& budget, std::vector<TraceRow>* trace, OrbitSeed* out, Kind kind)
        : m_(m), p_(m.p), in_(in), budget_(budget), trace_(trace), out_(out), kind_(kind), c_(m), cn_(m), cj_(m) {}

    Attempt run(const OrbitSeed* seed) {
        if (kind_ == Kind::cold) {
            if (auto a = start_from_rest()) return std::move(*a);
        } else {
            start_from_seed(*seed);
            if constexpr (kDim != kSectionDim)
                if (!have_J_) warm_up();
        }
        if (kind_ == Kind::warm && coarse_ && have_J_ && seed->predicted_error >= 0.0 &&
            seed->predicted_error <= kFineStartPrediction) {
            if (auto a = fine_start()) return std::move(*a);
        }
        if (!fine_started_)
            if (auto a = first_cycle()) return std::move(*a);
        if (auto a = iterate()) return std::move(*a);
        if (auto a = check_stability()) return std::move(*a);
        return report();
    }

private:
    // ---- Phases ---------------------------------------------------------------------

    // The start-up transient to the first arm minimum (at the coarse tolerance; again at
    // ode_rtol if that fails, whose outcome is then the answer, as the converged method
    // runs it), then a warm-up cycle that lets the fast modes (multipliers about 0.1) die
    // out, so that the Jacobian is taken where the map is closer to linear.
    std::optional<Attempt> start_from_rest() {
        in_.start();
        if (auto bad = check_state(in_)) return Attempt::done(failure_result(*bad, budget_.total(in_)));
        if (coarse_) set_coarse();
        bool transient_coarse = coarse_;
        Leg first;
        first.from_start = true;
        if (auto bad = to_next_minimum(in_, budget_.limit(p_), first)) {
            if (!transient_coarse) return Attempt::done(failure_result(*bad, budget_.total(in_)));
            transient_coarse = false;
            set_fine();
            budget_.restart(in_);
            in_.start();
            if (auto again = to_next_minimum(in_, budget_.limit(p_), first))
                return Attempt::done(failure_result(*again, budget_.total(in_)));
        }
        reset_integrals(in_.x);
        if (!sys().in_section_mode(in_))
            return Attempt::failed("the arm minimum is not in a section mode of the Newton solver (clutch free, or "
                                   "just engaged on a flywheel at rest)",
                                   0, transient_coarse);
        z_ = sys().section_of(in_);
        warm_up();
        return std::nullopt;
    }

    // Warm-up cycles from z_ (at the coarse tolerance in the coarse phase).
    void warm_up() {
        if (coarse_) set_coarse();
        for (int k = 0; k < kWarmupCycles; ++k) {
            Cycle cw{m_};
            if (return_map(m_, in_, budget_, z_, cw)) break;
            z_ = cw.z1;
        }
    }

    // simulate() passes only seeds of the system's dimension.
    void start_from_seed(const OrbitSeed& seed) {
        z_ = to_section<Vec>(seed.z);
        for (int i = 0; i < kDim; ++i)
            for (int j = 0; j < kDim; ++j) J_(i, j) = seed.jacobian_at(i, j);
        have_J_ = J_.allFinite() && J_.cwiseAbs().maxCoeff() > 0.0;
    }

    // The first cycle, with its variational equations: they give J (and replace a warm
    // seed's, which is the neighbour's); finite differences where they are refused.
    std::optional<Attempt> first_cycle() {
        for (int i = 0; i < kDim; ++i) scale_[i] = std::max(std::abs(z_[i]), 1.0);
        if (coarse_) set_coarse();
        const CycleAsk ask{coarse_ ? Sampling::none : Sampling::logged, kInf, true};
        if (auto bad = return_map(m_, in_, budget_, z_, c_, ask))
            return Attempt::failed("the first cycle failed: " + bad->message, 0);
        if (c_.has_J) {
            J_ = c_.J;
            have_J_ = true;
        }
        if (!have_J_)
            if (auto bad = fd_jacobian(z_, c_))
                return Attempt::failed("a finite-difference cycle failed: " + bad->message, 0);
        r_ = c_.z1 - z_;
        return std::nullopt;
    }

    // A warm seed predicted close to its orbit skips the coarse phase: the first cycle
    // runs at ode_rtol with its variational equations (their J replaces the seed's, the
    // neighbour's), logged (it may be the one reported). If its Newton step is longer than
    // kWarmFineStart, the cycle is spent and the coarse phase starts as from any seed.
    std::optional<Attempt> fine_start() {
        for (int i = 0; i < kDim; ++i) scale_[i] = std::max(std::abs(z_[i]), 1.0);
        set_fine();
        if (return_map(m_, in_, budget_, z_, c_, {Sampling::logged, kInf, true})) return std::nullopt;
        if (c_.has_J) J_ = c_.J;
        const Vec r = c_.z1 - z_;
        const Vec step = (Mat::Identity() - J_).partialPivLu().solve(r);
        const double d = step.allFinite() ? norm(step) : kInf;
        if (!(d <= kWarmFineStart)) return std::nullopt;
        coarse_ = false;
        fine_started_ = true;
        keep_J_ = true;
        r_ = r;
        return std::nullopt;
    }

    // Newton's iterations until the estimated distance from the orbit meets orbit_rtol
    // at ode_rtol.
    std::optional<Attempt> iterate() {
        const int max_iter = kind_ == Kind::retry ? std::min(kRetryMaxIter, static_cast<int>(p_.orbit_max_iter))
                                                  : static_cast<int>(p_.orbit_max_iter);
        for (;;) {
            const Vec step = (Mat::Identity() - J_).partialPivLu().solve(r_);
            residual_ = step.allFinite() ? norm(step) : kInf;
            if (coarse_ && (residual_ <= kCoarseSwitch || iterations_ >= max_iter / 2)) {
                if (auto a = switch_to_fine(step)) return a;
                continue;
            }
            if (!coarse_ && residual_ <= p_.orbit_rtol) {
                if (!across_rest_jump()) return std::nullopt;
                if (auto bad = return_map(m_, in_, budget_, z_, c_, {Sampling::logged}))
                    return Attempt::failed(bad->message, iterations_);
                r_ = c_.z1 - z_;
                continue;
            }
            if (iterations_ >= max_iter || !std::isfinite(residual_)) return not_converging();
            ++iterations_;
            if (auto a = newton_step(step)) return a;
        }
    }

    // Stability: the largest multiplier of the return map (its Jacobian's eigenvalues).
    // Broyden's updates can leave a spurious eigenvalue in J, so an orbit is called
    // unstable only by a Jacobian computed afresh, by finite differences at the orbit.
    std::optional<Attempt> check_stability() {
        multiplier_ = largest_multiplier();
        if (!(multiplier_ < 1.0)) {
            if (auto bad = fd_jacobian(z_, c_))
                return Attempt::failed("a finite-difference cycle at the orbit failed: " + bad->message, iterations_);
            multiplier_ = largest_multiplier();
        }
        if (multiplier_ < 1.0) return std::nullopt;
        const Failure unstable{Status::unstable_orbit,
                               "a periodic orbit exists but is unstable: the largest multiplier of its return map "
                               "is " + fmt(multiplier_) + " (the system does not settle on it)"};
        if (kind_ == Kind::warm) return Attempt::failed(unstable.message, iterations_);
        return Attempt::done(failure_result(unstable, budget_.total(in_), figures()), iterations_);
    }

    // The reported cycle: run again with a trace (return_map is deterministic), or
    // sampled from its log, or run again for its samples.
    Attempt report() {
        if (trace_) {
            c_.rec = Recorder{&m_, trace_};
            if (auto bad = return_map(m_, in_, budget_, z_, c_, {Sampling::inside}))
                return Attempt::done(failure_result(*bad, budget_.total(in_)));
        } else if (!c_.interior) {
            if (c_.logged) sample_logged(in_, c_);
            else if (auto bad = return_map(m_, in_, budget_, z_, c_, {Sampling::inside}))
                return Attempt::done(failure_result(*bad, budget_.total(in_)));
        }
        c_.rec.locate(in_, c_.log);
        if (out_) *out_ = make_seed(z_, c_.sums.T, &J_);
        return Attempt::done(cycle_result(Status::converged, m_, c_.sums, c_.rec, budget_.total(in_), figures()),
                             iterations_);
    }

    // ---- Steps of the iteration -----------------------------------------------------

    // Near the coarse orbit: from here on the map is integrated at ode_rtol, and only its
    // residual counts for convergence. The coarse phase's last Newton step is taken
    // without a coarse cycle to check it (the fine map's first cycle does), and the fine
    // phase starts on that cycle's variational J, or else on the coarse phase's. That
    // first cycle is not logged: it is off the fine orbit by the difference between the
    // coarse and the fine map.
    std::optional<Attempt> switch_to_fine(const Vec& step) {
        coarse_ = false;
        keep_J_ = residual_ <= kCoarseSwitch;
        if (keep_J_) z_ += step;
        set_fine();
        if (auto bad = return_map(m_, in_, budget_, z_, c_, {Sampling::none, kInf, true}))
            return Attempt::failed(bad->message, iterations_);
        if (c_.has_J) {
            J_ = c_.J;
            keep_J_ = true;
        }
        r_ = c_.z1 - z_;
        return std::nullopt;
    }

    // A cycle within the tolerance of its start only across a jump of the map is not at
    // an orbit (Sys::across_jump): the iteration goes on from the far side. True when it
    // does.
    bool across_rest_jump() { return sys().across_jump(z_, c_.z1); }

    std::optional<Attempt> not_converging() {
        // No step at all: I - J is singular, a multiplier of exactly 1 (the flywheel that
        // the arm never catches moves by the same amount whatever it starts at).
        if (std::isfinite(residual_))
            return Attempt::failed("Newton's method on the return map did not converge in " +
                                       std::to_string(iterations_) + " iterations (estimated distance " +
                                       fmt(residual_) + ")",
                                   iterations_);
        return Attempt::failed("Newton's method on the return map found no step after " + std::to_string(iterations_) +
                                   " iterations: the map's Jacobian has a multiplier of 1",
                               iterations_);
    }

    // One iteration: a step limited by the trust region and checked by the map (halved
    // once, or else replaced by a plain cycle), then the Jacobian refreshed at a stalled
    // step or Broyden-updated.
    std::optional<Attempt> newton_step(const Vec& step) {
        const bool limited = residual_ > trust_;
        Vec dz = limited ? Vec(step * (trust_ / residual_)) : step;
        // Any cycle at ode_rtol may be the one reported: it logs its steps.
        const Sampling sampling = coarse_ ? Sampling::none : Sampling::logged;
        const bool ok = try_step(dz, limited, sampling);
        if (!ok) {
            // The linear model is poor here: a plain cycle, z <- P(z), what marching does
            // (a contraction on a stable orbit), and a secant for the Jacobian like any
            // other step.
            trust_ = std::max(0.5 * trust_, kTrustMin);
            dz = c_.z1 - z_;
            if (return_map(m_, in_, budget_, z_ + dz, cn_, {sampling}))
                return Attempt::failed("no Newton step on the return map stayed in the section mode", iterations_);
        }
        if (auto a = update_jacobian(dz, ok)) return a;
        z_ += dz;
        std::swap(c_, cn_);  // cn_'s buffers are reused by the next iteration
        r_ = c_.z1 - z_;
        return std::nullopt;
    }

    // The step dz, or its half if it does not reduce the residual; the trust radius
    // doubles when a limited step is accepted whole. True when one was accepted (its
    // cycle is cn_).
    bool try_step(Vec& dz, bool limited, Sampling sampling) {
        for (int k = 0; k < 2; ++k) {
            const CycleAsk ask{sampling, kCycleLimit * c_.sums.T, false};
            const auto bad = return_map(m_, in_, budget_, z_ + dz, cn_, ask);
            if (!bad && norm(cn_.z1 - (z_ + dz)) < std::max(norm(r_), 4.0 * p_.orbit_rtol)) {
                if (k == 0 && limited) trust_ = std::min(2.0 * trust_, kTrustMax);
                return true;
            }
            dz *= 0.5;
        }
        return false;
    }

    // Progress check: a residual that fell by less than a tenth of what the linear model
    // promised for the step taken means the Jacobian has gone stale (rank-one updates
    // cannot follow a map that bends or kinks), so it is recomputed at the new point, at
    // most kRefreshes times. A step cut to a fraction theta of its length promises a fall
    // to (1 - theta) |r|; a full step or a plain cycle, a fall to zero. Otherwise a good
    // Broyden update, skipped for a step far below the integrator's error level (it
    // carries only noise), and in the fine phase while the J it started on keeps at
    // least halving the residual.
    std::optional<Attempt> update_jacobian(const Vec& dz, bool ok) {
        const double theta = ok ? std::min(1.0, norm(dz) / residual_) : 1.0;
        const double r_next = norm(cn_.z1 - (z_ + dz));
        const bool stalled = r_next > (1.0 - 0.1 * theta) * norm(r_) && refreshes_ < kRefreshes;
        if (!coarse_ && keep_J_ && !(r_next <= 0.5 * norm(r_))) keep_J_ = false;
        const Vec dzs = dz.cwiseQuotient(scale_);
        if (stalled) {
            ++refreshes_;
            // The cycle from z + dz again, with its variational equations (the same cycle
            // to the last bit), or else finite differences there.
            Cycle cv{m_};
            if (!return_map(m_, in_, budget_, z_ + dz, cv, {Sampling::none, kInf, true}) && cv.has_J) J_ = cv.J;
            else if (auto bad = fd_jacobian(z_ + dz, cn_))
                return Attempt::failed("a finite-difference cycle failed: " + bad->message, iterations_);
        } else if (!(keep_J_ && !coarse_) && dzs.cwiseAbs().maxCoeff() > 0.1 * (coarse_ ? kCoarseTol : p_.ode_rtol)) {
            // In scaled coordinates: J_s += (dG_s - J_s dz_s) dz_s^T / |dz_s|^2.
            const Vec dPs = (cn_.z1 - c_.z1).cwiseQuotient(scale_);
            Mat Js = scale_.cwiseInverse().asDiagonal() * J_ * scale_.asDiagonal();
            Js += (dPs - Js * dzs) * dzs.transpose() / dzs.squaredNorm();
            J_ = scale_.asDiagonal() * Js * scale_.cwiseInverse().asDiagonal();
        }
        return std::nullopt;
    }

    // The Jacobian of the map at z0 by forward differences, P(z0) being c0.z1. Returns
    // the failure of a perturbed cycle, if any. A coordinate the map returns bit for bit
    // is pinned by the mode (a shift that is over, or one that started from a fully
    // reached alpha_dsc): its row of J is zero, so the Newton step never moves it and its
    // column is never used.
    std::optional<Failure> fd_jacobian(const Vec& z0, const Cycle& c0) {
        // Relative step: large against the integrator's error (ode_rtol), small against
        // the map's curvature.
        const double fd_step = std::clamp(std::sqrt(p_.ode_rtol) * 1e-1, 1e-7, 1e-4);
        J_.setZero();
        for (int j = 0; j < kDim; ++j) {
            if (c0.z1[j] == z0[j]) continue;
            Vec zj = z0;
            const double dz = fd_step * scale_[j];
            zj[j] += dz;
            if (auto bad = return_map(m_, in_, budget_, zj, cj_, {Sampling::none, kCycleLimit * c0.sums.T}))
                return bad;
            J_.col(j) = (cj_.z1 - c0.z1) / dz;
        }
        return std::nullopt;
    }

    // ---- Helpers --------------------------------------------------------------------

    const typename In::System& sys() const { return in_.system(); }
    // The estimated distance in the scaled norm: each coordinate's own magnitude at the
    // start, or its unit.
    double norm(const Vec& v) const { return v.cwiseQuotient(scale_).cwiseAbs().maxCoeff(); }
    double largest_multiplier() const { return Eigen::EigenSolver<Mat>(J_, false).eigenvalues().cwiseAbs().maxCoeff(); }
    OrbitFigures figures() const { return {residual_, iterations_, multiplier_}; }
    void set_coarse() { in_.set_tolerances(kCoarseTol, std::max(p_.ode_atol, kCoarseTol)); }
    void set_fine() { in_.set_tolerances(p_.ode_rtol, p_.ode_atol); }

    const Model& m_;
    const Params& p_;
    In& in_;
    Budget& budget_;
    std::vector<TraceRow>* trace_;
    OrbitSeed* out_;
    const Kind kind_;
    // A start away from the orbit first converges on the map integrated at a coarse
    // tolerance (a cycle costs about half as much), Jacobian included; the last few
    // iterations then run at ode_rtol (inexact Newton: the coarse phase only has to bring
    // z close, so its integration error does not reach the answer).
    bool coarse_ = In::kAdaptive && p_.ode_rtol < kCoarseTol;
    Vec z_ = Vec::Zero();
    Vec scale_ = Vec::Ones();
    Vec r_ = Vec::Zero();  // P(z) - z
    Mat J_ = Mat::Zero();
    bool have_J_ = false;
    // Whether the fine phase still solves with the J it started on, without Broyden's
    // updates (they spoiled an accurate J along the first fine step's direction).
    bool keep_J_ = false;
    bool fine_started_ = false;  // a warm start that skipped the coarse phase
    double trust_ = kTrustFirst;
    double residual_ = kInf;
    double multiplier_ = kInf;
    int iterations_ = 0;
    int refreshes_ = 0;
    Cycle c_, cn_, cj_;  // the current iterate's cycle, the next one's, a perturbation's
};

}  // namespace kite::detail
