// The variational equations of a cycle, as a payload of Dormand-Prince's step
// (docs/methods.md, "The variational equations and saltation matrices"): while a cycle carries one, each step
// integrates the derivatives of the state with respect to the section coordinates the
// cycle started from through the same stages as the state, with the same step sizes,
// and each event applies its saltation matrix. The orbit method reads the return map's
// Jacobian off them at the next arm minimum.
//
// The system supplies the mathematics (Sys::sens_rhs, saltation, sens_growth: hybrid.hpp);
// this class does the Runge-Kutta bookkeeping: the stage sums, the dense output for an
// event inside a step, and the growth check.
#pragma once

#include "integrators.hpp"

namespace kite::detail {

template <class Sys>
class Variational {
public:
    static constexpr bool kActive = true;
    using Rate = Sensitivities::Rate;
    using Dyn = Sensitivities::Dyn;

    Sensitivities S;

    // Starts at the point place() put the stepper on.
    void start(const Sys& sys, const Point& pt) {
        sys.start_sensitivities(pt, S);
        K0_valid_ = false;
        growth_ = 0.0;
    }
    bool ok() const { return S.ok; }

    // The stepper's hooks, in the order a step calls them.
    void begin_step(const Sys& sys, const Point& pt, double s) {
        mode_ = pt.mode;
        s_ = s;
        ramp_ = sys.inside_shift(pt.mode, s);
        D0_ = Sys::rate_part(S.D);
        if (K0_valid_) K_[0] = K0_;
        else K_[0] = rate(sys, 0.0, pt.x, angles(sys.model(), pt.x[TH], pt.x[PHI]), pt.a, D0_);
    }
    // Stage I's derivative at its state x (angles g, Aux a), tau into a step of length h.
    template <int I>
    [[gnu::always_inline]] void stage(const Sys& sys, double h, double tau, const State& x, const Angles& g,
                                      const Aux& a) {
        using T = DP5;
        if constexpr (I == 1) K_[1] = rate(sys, tau, x, g, a, D0_ + (h * T::a21) * K_[0]);
        if constexpr (I == 2) K_[2] = rate(sys, tau, x, g, a, D0_ + h * (T::a31 * K_[0] + T::a32 * K_[1]));
        if constexpr (I == 3)
            K_[3] = rate(sys, tau, x, g, a, D0_ + h * (T::a41 * K_[0] + T::a42 * K_[1] + T::a43 * K_[2]));
        if constexpr (I == 4)
            K_[4] = rate(sys, tau, x, g, a,
                         D0_ + h * (T::a51 * K_[0] + T::a52 * K_[1] + T::a53 * K_[2] + T::a54 * K_[3]));
        if constexpr (I == 5)
            K_[5] = rate(sys, tau, x, g, a,
                         D0_ + h * (T::a61 * K_[0] + T::a62 * K_[1] + T::a63 * K_[2] + T::a64 * K_[3] +
                                    T::a65 * K_[4]));
    }
    // The step's end (FSAL): the sensitivities there and their derivative.
    [[gnu::always_inline]] void end_stage(const Sys& sys, double h, const State& x1, const Angles& g, const Aux& a1) {
        using T = DP5;
        const Rate R1 = D0_ + h * (T::a71 * K_[0] + T::a73 * K_[2] + T::a74 * K_[3] + T::a75 * K_[4] + T::a76 * K_[5]);
        D1_ = sys.complete(S.D, mode_, R1);
        K_[6] = rate(sys, h, x1, g, a1, Sys::rate_part(D1_), &pd1_);
    }
    void fail() { S.ok = false; }
    // An accepted step: its growth of the fast part, summed over the cycle; beyond
    // Sys::kSensGrowth the derivatives are not trusted.
    void accepted(double h) {
        growth_ += Sys::sens_growth(h, pd1_);  // at the step's end (its start: the last step's end)
        if (growth_ > Sys::kSensGrowth) S.ok = false;
    }
    // The step taken whole: the sensitivities at its end, and their derivative there for
    // the next step (not across a shift's end, where the alpha partials drop to zero).
    void accept_whole(const Sys& sys, double h, double s) {
        S.D = D1_;
        K0_ = K_[6];
        K0_valid_ = !(ramp_ && sys.at_shift_end(s + h));
    }
    // An event inside the step: the dense output's coefficients, then the sensitivities
    // at the located instant and their saltation across the event.
    void dense(double h) { DP5::dense_coefficients(D0_, Sys::rate_part(D1_), K_, h, r_); }
    void across_event(const Sys& sys, const Point& after, EventMask fired, const Mode& mode0, double s, double tau,
                      double h, const State& x0, const State& f0, const Aux& a0) {
        Rate De;
        DP5::dense_at(r_, tau, h, De);
        S.D = sys.complete(S.D, mode0, De);
        K0_valid_ = false;
        sys.saltation(S, fired, mode0, s + tau, ramp_, x0, f0, a0, after);
    }

private:
    // Out of line: seven copies of the partials in each step would crowd the instruction
    // cache (docs/performance.md).
    [[gnu::noinline]] Rate rate(const Sys& sys, double tau, const State& x, const Angles& g, const Aux& a,
                                const Rate& D, Partials* d_out = nullptr) const {
        return sys.sens_rhs(mode_, s_ + tau, ramp_, x, g, a, D, S.C, d_out);
    }

    Mode mode_;           // the step's
    double s_ = 0.0;      // ramp time at the step's start
    bool ramp_ = false;   // the step runs inside a shift
    Rate D0_;             // the rate part at the step's start
    Dyn D1_;              // at the step's end
    std::array<Rate, 7> K_;
    std::array<Rate, 5> r_;
    Partials pd1_{};      // the partials at the step's end
    bool K0_valid_ = false;
    Rate K0_;
    double growth_ = 0.0;  // log of the growth of D's fast part over the cycle
};

}  // namespace kite::detail
