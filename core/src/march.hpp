// The time-marching methods: the paper's procedure and the converged method
// (docs/methods.md, "The converged method" and "The paper method"). Private to core.
#pragma once

#include "cycle.hpp"

#include <deque>

namespace kite::detail {

// Section distances below this are the rounding noise of the integration (a cycle is
// tens of thousands of steps at a small dt), and so are the ratios between them.
inline constexpr double kNoiseDistance = 1e-11;

// Distance between the states at two successive arm minima, relative to each state's
// magnitude or its natural unit (1 rad, 1 rad/s, 1 m/s), whichever is larger; the
// period is compared relative to itself. The elastic tether's r and dr/dt count too (the
// rigid tether's are zero at both).
inline double section_distance(const State& a, const State& b, double Ta, double Tb) {
    double d = std::abs(Ta - Tb) / std::max(std::abs(Ta), 1e-300);
    for (int i = 0; i <= V1A; ++i)
        d = std::max(d, std::abs(a[i] - b[i]) / std::max({std::abs(a[i]), std::abs(b[i]), 1.0}));
    return d;
}

// A march's estimate of its distance from the orbit, from the distances between
// successive arm minima: the error of the latest state is about d lambda / (1 - lambda)
// for a contraction lambda, taken as the largest recent ratio to stay on the safe side.
// Near the noise floor the ratios are rounding noise (often above 1), and the
// contraction is the one last measured above it.
class Contraction {
public:
    double residual = kInf;
    double multiplier = kInf;  // the last ratio measured above the noise floor

    // The distance d between the latest two minima; true once the orbit has converged
    // to `rtol`.
    bool add(double d, double rtol) {
        if (d_prev_ > 0.0) {
            push(ratios_, d / d_prev_);
            if (d > kNoiseDistance && d_prev_ > kNoiseDistance) {
                multiplier = d / d_prev_;
                push(measured_, multiplier);
            }
        }
        d_prev_ = d;
        double lambda = ratios_.empty() ? 1.0 : *std::max_element(ratios_.begin(), ratios_.end());
        if (d <= kNoiseDistance && measured_.size() >= 2) {
            const double m_max = *std::max_element(measured_.begin(), measured_.end());
            if (m_max < 1.0) lambda = m_max;
        }
        residual = lambda < 1.0 ? d / (1.0 - lambda) : kInf;
        const bool converged = (settled() && residual <= rtol) || d <= 1e-3 * rtol;
        if (converged) residual = std::min(residual, d);
        return converged;
    }
    // Whether four ratios back the estimate.
    bool settled() const { return ratios_.size() >= 4; }

private:
    static void push(std::deque<double>& q, double v) {
        q.push_back(v);
        if (q.size() > 4) q.pop_front();
    }
    std::deque<double> ratios_;    // successive distance ratios: the return map's contraction
    std::deque<double> measured_;  // the latest ones above the noise floor
    double d_prev_ = 0.0;
};

// Where a march ended: at the converged orbit, at a failure, or handed over to Newton's
// method near the orbit (`handover` > 0: at that estimated distance, at an arm minimum in
// a section mode).
struct MarchEnd {
    std::optional<Failure> failure;
    int minima = 1;  // arm minima passed
    double residual = kInf;
    double multiplier = kInf;
    bool handed_over = false;
    double period = 0.0;  // the last cycle's, s
};

// Marches until the periodic orbit has converged to orbit_rtol. `at_minimum`: `in`
// already sits at an arm minimum (a warm start, the orbit method's fallback); otherwise
// the first minimum ends the start-up transient's first swing.
template <class In>
MarchEnd march(const Model& m, In& in, bool at_minimum, Budget& budget, double handover = 0.0) {
    const Params& p = m.p;
    MarchEnd e;
    if (!at_minimum) {
        Leg first;
        first.from_start = true;
        if ((e.failure = to_next_minimum(in, budget.limit(p), first))) return e;
    }
    // Each cycle starts the adaptive integrator afresh at its arm minimum, as the orbit
    // method's return map does, so that the march iterates a map of the state alone;
    // otherwise the step sizes carried from cycle to cycle keep it from repeating itself
    // to the orbit tolerance and shift its fixed point by the integration error.
    reset_integrals(in.x);
    in.restart_at_section();
    State prev = in.x;
    Clock t_prev = in.clock;
    double T_prev = 0.0;
    Contraction con;
    for (;;) {
        if ((e.failure = to_next_minimum(in, budget.limit(p)))) break;
        ++e.minima;
        const double T = in.clock.since(t_prev);
        if (e.minima >= 3) {
            if (con.add(section_distance(in.x, prev, T, T_prev), p.orbit_rtol)) break;
            if (handover > 0.0 && con.settled() && con.residual <= handover &&
                in.system().in_section_mode(in)) {
                e.handed_over = true;
                e.period = T;
                break;
            }
        }
        prev = in.x;
        t_prev = in.clock;
        T_prev = T;
        reset_integrals(in.x);
        in.restart_at_section();
    }
    e.residual = con.residual;
    e.multiplier = con.multiplier;
    return e;
}

// The march's end as a result: its failure, or the orbit's next whole cycle reported,
// with its seed into `out` if the minimum is in a section mode. `iterations_before`: the
// Newton iterations and cycles of the orbit method before it fell back to this march,
// which orbit_iterations then counts, failed or not.
template <class In>
Result march_result(const Model& m, In& in, const MarchEnd& e, std::vector<TraceRow>* trace, Budget& budget,
                    OrbitSeed* out, std::optional<int> iterations_before = std::nullopt) {
    OrbitFigures fig;
    fig.iterations = iterations_before;
    if (e.failure) {
        if (std::isfinite(e.residual)) fig.residual = e.residual;
        return failure_result(*e.failure, budget.total(in), fig);
    }
    reset_integrals(in.x);
    in.restart_at_section();
    const auto z0 = in.system().section_of(in);
    const bool seedable = in.system().in_section_mode(in);
    Recorder rec{&m, trace};
    rec.sample(in);
    Sums sums;
    if (auto bad = report_cycle(in, kInf, rec, sums)) return failure_result(*bad, budget.total(in), fig);
    fig.residual = e.residual;
    fig.iterations = iterations_before.value_or(0) + e.minima;
    if (std::isfinite(e.multiplier)) fig.multiplier = e.multiplier;
    if (out && seedable) *out = make_seed(z0, sums.T, nullptr);
    return cycle_result(Status::converged, m, sums, rec, budget.total(in), fig);
}

// The converged method.
template <class In>
Result run_converged(const Model& m, In& in, std::vector<TraceRow>* trace, bool at_minimum, Budget& budget,
                     OrbitSeed* out) {
    return march_result(m, in, march(m, in, at_minimum, budget), trace, budget, out);
}

// The paper's procedure: discard t_discard seconds, then average paper_cycles whole
// cycles from the next arm minimum.
template <class In>
Result run_paper(const Model& m, In& in, std::vector<TraceRow>* trace, Budget& budget) {
    const Params& p = m.p;
    Leg leg;
    leg.from_start = true;
    do {
        if (auto bad = to_next_minimum(in, p.t_max, leg)) return failure_result(*bad, budget.total(in));
        leg.from_start = false;
    } while (in.t() < p.t_discard);
    reset_integrals(in.x);
    Recorder rec{&m, trace};
    rec.sample(in);
    Sums sums;
    for (int k = 0; k < static_cast<int>(p.paper_cycles); ++k)
        if (auto bad = report_cycle(in, p.t_max, rec, sums)) return failure_result(*bad, budget.total(in));
    return cycle_result(Status::completed, m, sums, rec, budget.total(in));
}

}  // namespace kite::detail
