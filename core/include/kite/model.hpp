// The equations of motion (docs/model.md, Eqs. 1-23 of the paper), as pure functions of
// the parameters, the continuous state and the discrete mode. Nothing here changes the
// mode: the hybrid system does (core/src/hybrid.hpp: events, mode changes, resets).
#pragma once

#include "kite/fastmath.hpp"
#include "kite/params.hpp"
#include "kite/polar.hpp"
#include "kite/wind.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace kite {

// Continuous state: the five states of the paper (Eqs. 3, 9, 10/11, 16, 17), the kite's
// distance from A and its rate (the elastic tether's; the rigid tether holds them at
// zero and never integrates them), followed by the running integrals that the cycle
// averages are taken from. Integrating the averages with the same RK4 steps as the state
// makes them as accurate as the state (fourth order), which the energy check of
// Eqs. 25-27 needs.
enum StateIndex : int {
    TH = 0,   // theta, arm angle, rad
    OM,       // omega, arm angular velocity, rad/s
    PHI,      // phi, tether angle, rad
    V2A,      // kite velocity normal to the tether relative to A, m/s
    OMF,      // omegaF, flywheel angular velocity, rad/s
    RT,       // elastic tether: r, the kite's distance from A, m (0 with the rigid tether)
    V1A,      // elastic tether: dr/dt, the kite's velocity along the tether relative to A, m/s
    Q_OMF,    // integral of omegaF dt
    Q_V,      // integral of the wind at the kite dt
    Q_PK,     // integral of the tether power at A dt
    Q_PHI,    // integral of phi dt
    Q_ENG,    // integral of the engaged indicator dt (time engaged)
    Q_LOSS,   // elastic tether: integral of the power into the line, Ft dr/dt, dt (0 with the rigid tether)
    Q_AERO,   // elastic tether: integral of the aerodynamic force's power on the kite's velocity relative to A dt
    Q_SLACK,  // elastic tether: integral of the slack indicator dt (time slack)
    // Unused, always zero: an even count of components keeps every state operation in
    // whole SSE2 packets (with 15, Eigen ran them as out-of-line loops with a scalar tail).
    PAD,
    N_STATE
};
// The rigid tether's dynamic states (theta to omegaF), and where the integrals start.
inline constexpr int kDynamicStates = 5;
inline constexpr int kFirstIntegral = Q_OMF;
using State = Eigen::Matrix<double, N_STATE, 1>;

// Simulated time as an unevaluated sum hi + lo (two-sum), so that a long run of small
// steps keeps its clock exact: a plain `t += h` at t ~ 1000 s rounds every step and
// drifts by about 1e-9 s per cycle, which shows up in the period and the cycle averages.
struct Clock {
    double hi = 0.0;
    double lo = 0.0;
    void advance(double h) {
        const double s = hi + h;
        const double b = s - hi;
        lo += (hi - (s - b)) + (h - b);
        hi = s + lo;
        lo -= hi - s;
    }
    double value() const { return hi + lo; }
    // Seconds from `earlier` to this clock, to full precision.
    double since(const Clock& earlier) const { return (hi - earlier.hi) + (lo - earlier.lo); }
};

// Discrete mode: the sprag clutch and the angle-of-attack schedule (Table 1).
struct Mode {
    bool engaged = true;         // power configuration: omegaF = n omega
    // The flywheel stopped at omegaF = 0 and held there (it never turns backwards). With
    // `engaged`, it holds the arm at rest too (omega = 0), through the clutch: the arm's
    // moment M presses it forward but cannot lift the load, 0 < M < n WLOAD RF.
    bool flywheel_held = false;
    // Whether the arm is held at rest by the clutch on the held flywheel.
    bool arm_held() const { return engaged && flywheel_held; }
    bool slack = false;          // elastic tether: the line carries no tension
    bool descent_target = false; // schedule target: alpha_dsc (true) or alpha_asc (false)
    Clock ramp_start;            // when the current linear shift started
    double ramp_from = 0.0;      // alpha at ramp_start, rad
    double ramp_to = 0.0;        // target alpha, rad
    // Whether alpha has a kink at ramp_start + tAOA (the shift may already be over).
    bool has_shift() const { return ramp_from != ramp_to; }
};

// Parameters plus the constants derived from them, computed once per evaluation so that
// the right-hand side does no repeated work and no checks.
struct Model {
    Params p;
    double n;           // gear ratio omegaF/omega when engaged
    double IAD;         // arm inertia in use
    double mK;          // kite mass WK/g
    double cl_slope;    // a0 / (1 + a0/(pi AR)), Eq. 5
    double k_induced;   // 1/(pi AR e0), Eq. 6
    const Polar* polar; // the polar table in place of Eqs. 5-6, or nullptr (p.polar keeps it)
    double inv_I_idle;  // 1/IAD
    double inv_I_eng;   // 1/(IAD + n^2 IF)
    double load_torque; // WLOAD RF
    double weight_moment; // (RD/2) WDB - (RA/2) WBA - WCTR RCTR, times cos(theta) in Eq. 10
    double spring;      // K RC^2: spring moment per radian, x = RC (theta - theta_K0)
    double half_rho_A;  // 0.5 rho AK (rho_model constant)
    WindShape wind_shape;  // V(z) / V0 (wind.hpp)
    bool standard_atmosphere;  // rho_model isa: the density follows the kite's altitude
    // Reciprocals, so that the right-hand side multiplies instead of dividing.
    double inv_mK, inv_Lt, inv_tAOA;
    double idle_flywheel_decel;  // WLOAD RF / IF, Eq. 16
    // The elastic tether (tether_EA > 0): its stiffness EA / Lt and its damping
    // coefficient 2 zeta sqrt((EA / Lt) mK), zeta the damping ratio of the line's axial
    // mode with the kite on it.
    bool elastic;
    double line_k, line_c;

    explicit Model(const Params& params)
        : p(params),
          n(gear_ratio(params)),
          IAD(params.IAD_from_eq14 ? iad_eq14(params) : params.IAD),
          mK(params.WK / params.g),
          cl_slope(params.a0 / (1.0 + params.a0 / (std::numbers::pi * params.AR))),
          k_induced(1.0 / (std::numbers::pi * params.AR * params.e0)),
          polar(p.polar.get()),
          inv_I_idle(1.0 / IAD),
          inv_I_eng(1.0 / (IAD + n * n * params.IF)),
          load_torque(params.WLOAD * params.RF),
          weight_moment(0.5 * params.RD * params.WDB - 0.5 * params.RA * params.WBA - params.WCTR * params.RCTR),
          spring(params.K * params.RC * params.RC),
          half_rho_A(0.5 * params.rho * params.AK),
          wind_shape(params),
          standard_atmosphere(static_cast<DensityModel>(params.rho_model) == DensityModel::standard_atmosphere),
          inv_mK(1.0 / mK),
          inv_Lt(1.0 / params.Lt),
          inv_tAOA(params.tAOA > 0.0 ? 1.0 / params.tAOA : 0.0),  // tAOA = 0: a step, never interpolated
          idle_flywheel_decel(load_torque / params.IF),
          elastic(params.tether_EA > 0.0),
          line_k(params.tether_EA / params.Lt),
          line_c(2.0 * params.tether_damping * std::sqrt(params.tether_EA / params.Lt * (params.WK / params.g))) {}

    // The elastic line's tension function: min(k s, k s + c ds/dt) for the stretch s =
    // r - Lt. The line is taut where it is positive (stretched, and the tension k s + c
    // ds/dt it would carry positive) and slack elsewhere; its zeros are the slack and
    // taut events.
    double line_tension_function(double r, double v1a) const {
        const double ks = line_k * (r - p.Lt);
        return std::min(ks, ks + line_c * v1a);
    }

    // Geometric angle of attack `s` seconds after the current shift started: linear over
    // tAOA from ramp_from to ramp_to, then constant. The ramp's ends are stop times of
    // the integrator, so no step straddles the kink.
    double alpha(const Mode& m, double s) const {
        if (s >= p.tAOA) return m.ramp_to;
        return m.ramp_from + (m.ramp_to - m.ramp_from) * (s * inv_tAOA);
    }

    // Wind at height z (Eq. 2 with the paper's profile), zero at and below the ground.
    double wind(double z) const { return p.V0 * wind_shape(z); }
    // 0.5 rho AK at height z: the constant's, or the standard atmosphere's.
    double half_rho_A_at(double z) const {
        return standard_atmosphere ? 0.5 * isa_density(p.site_altitude + z) * p.AK : half_rho_A;
    }
};

// What the right-hand side computes on the way, for events, metrics and traces.
struct Aux {
    double V;      // wind at the kite, m/s
    double VA;     // speed of point A, m/s
    double V1, V2; // absolute kite velocity along / normal to the tether (Eqs. 18-19)
    double VKx, VKz; // absolute kite velocity, horizontal / vertical
    double VR;     // relative wind speed (Eq. 22)
    double gamma;  // relative wind angle below the horizontal (Eq. 23), rad
    double alpha;  // geometric angle of attack, rad
    double alpha_eff; // alpha - gamma, rad
    double CL, CD; // Eqs. 5-6, or the polar's
    double FLK, FDK; // Eqs. 7-8
    double Ft;     // tether tension (Eq. 4; the elastic line's, 0 when slack), N
    double M;      // moment about B without the chain (Eq. 10), N m
    double FC;     // chain force carried by the clutch when engaged, N (0 when idle)
    double PK;     // tether power at A, Ft VA sin(phi - theta), W
};

// The part of the right-hand side that depends on the angles theta and phi alone: their
// sines and cosines, and the wind at the kite's height. A Runge-Kutta stage's angles are
// known before the previous stage's right-hand side is done (dtheta/dt = omega and
// dphi/dt = V2A/Lt are states of that stage, not results), so the steppers compute this
// ahead and the two overlap (Dopri5::step and Rk4::rk4 in integrators.hpp).
struct Angles {
    double s_th, c_th, s_ph, c_ph;
    double V;  // wind at the kite (Eq. 2), m/s
    double half_rho_A;  // 0.5 rho AK with the density at the kite's height
};
// `r` is the kite's distance from A: Lt, or the elastic tether's state.
[[gnu::always_inline]] inline Angles angles(const Model& m, double th, double ph, double r) {
    // sin and cos of phi - theta from those of phi and theta: two sincos calls, not three
    // (cos theta is needed for the weight moment anyway). The kernels are fastmath's (its
    // header says why and how accurate).
    Angles g;
    fastmath::sincos(th, g.s_th, g.c_th);
    fastmath::sincos(ph, g.s_ph, g.c_ph);
    const double z = r * g.s_ph;
    g.V = m.wind(z);
    g.half_rho_A = m.half_rho_A_at(z);
    return g;
}
[[gnu::always_inline]] inline Angles angles(const Model& m, double th, double ph) { return angles(m, th, ph, m.p.Lt); }

// The right-hand side dx/dt = f(t, x; mode). Its only explicit time dependence is the
// angle-of-attack shift, so it takes `t_ramp`, the time since the current shift started.
// `g` is angles(m, x[TH], x[PHI]) (with the elastic tether, angles(m, x[TH], x[PHI],
// x[RT])). Returns the auxiliary quantities. `Elastic`: the kite's distance r from A and
// its rate V1A are states (Eqs. 3-4 with V1A restored, docs/model.md, "The elastic
// tether"); otherwise the tether is the paper's rigid rod, and those states, their
// derivatives and the elastic integrals stay zero.
template <bool Elastic = false>
[[gnu::always_inline]] inline Aux evaluate(const Model& m, const Mode& mode, double t_ramp, const State& x,
                                           const Angles& g, State& dx) {
    const Params& p = m.p;
    Aux a;
    const double th = x[TH], om = x[OM], ph = x[PHI], v2a = x[V2A];
    const double s_th = g.s_th, c_th = g.c_th, s_ph = g.s_ph, c_ph = g.c_ph;
    const double s_pt = s_ph * c_th - c_ph * s_th, c_pt = c_ph * c_th + s_ph * s_th;

    // Kinematics (Eqs. 17-21). Rigid: V1A = 0, the tether has a fixed length.
    a.VA = p.RA * om;
    a.V1 = a.VA * s_pt;
    if constexpr (Elastic) a.V1 += x[V1A];
    a.V2 = a.VA * c_pt + v2a;
    a.VKx = a.V1 * c_ph - a.V2 * s_ph;
    a.VKz = a.V1 * s_ph + a.V2 * c_ph;

    // Wind at the kite (Eq. 2) and the relative wind (Eqs. 22-23).
    a.V = g.V;
    const double wx = a.V - a.VKx;   // relative wind, horizontal (downwind positive)
    const double wz = -a.VKz;        // relative wind, vertical
    a.VR = std::sqrt(wx * wx + wz * wz);
    a.gamma = fastmath::atan2(a.VKz, wx);
    const double inv_VR = a.VR > 0.0 ? 1.0 / a.VR : 0.0;
    const double c_g = a.VR > 0.0 ? wx * inv_VR : 1.0;
    const double s_g = a.VKz * inv_VR;

    // Aerodynamics (Eqs. 5-8; a polar table replaces Eqs. 5-6, and throws PolarRangeError
    // outside its range).
    a.alpha = m.alpha(mode, t_ramp);
    a.alpha_eff = a.alpha - a.gamma;
    if (m.polar) [[unlikely]] {
        const Polar::Pair c = m.polar->at(a.alpha_eff);
        a.CL = c.CL;
        a.CD = c.CD;
    } else {
        a.CL = m.cl_slope * (a.alpha_eff - p.alpha_L0);
        a.CD = p.CD0 + a.CL * a.CL * m.k_induced;
    }
    const double q = g.half_rho_A * a.VR * a.VR;
    a.FLK = q * a.CL;
    a.FDK = q * a.CD;

    // Kite normal to the tether (Eq. 3) and the tension along it (Eq. 4), with V1A = 0.
    const double s_pg = s_ph * c_g + c_ph * s_g;  // sin(phi + gamma)
    const double c_pg = c_ph * c_g - s_ph * s_g;  // cos(phi + gamma)
    double dv2a, dv1a = 0.0, inv_r = m.inv_Lt;
    if constexpr (Elastic) {
        // Eq. 3 with its Coriolis term and Eq. 4 with its inertia term, in the frame
        // relative to A (A's acceleration neglected, as in the paper): the line's tension
        // k (r - Lt) + c dr/dt while taut, none while slack.
        const double r = x[RT], v1a = x[V1A];
        inv_r = 1.0 / r;
        a.Ft = mode.slack ? 0.0 : m.line_k * (r - p.Lt) + m.line_c * v1a;
        const double Pn = -a.FDK * s_pg + a.FLK * c_pg, Qr = a.FDK * c_pg + a.FLK * s_pg;
        dv2a = (Pn - p.WK * c_ph) * m.inv_mK - v1a * v2a * inv_r;
        dv1a = (Qr - p.WK * s_ph - a.Ft) * m.inv_mK + v2a * v2a * inv_r;
        dx[Q_LOSS] = a.Ft * v1a;
        dx[Q_AERO] = Qr * v1a + Pn * v2a;  // on the kite's velocity relative to A
        dx[Q_SLACK] = mode.slack ? 1.0 : 0.0;
    } else {
        dv2a = (-a.FDK * s_pg + a.FLK * c_pg - p.WK * c_ph) * m.inv_mK;
        a.Ft = a.FDK * c_pg + a.FLK * s_pg - p.WK * s_ph + m.mK * v2a * v2a * m.inv_Lt;
        dx[Q_LOSS] = 0.0;
        dx[Q_AERO] = 0.0;
        dx[Q_SLACK] = 0.0;
    }

    // Moment about B (Eq. 10) without the chain force.
    a.M = a.Ft * p.RA * s_pt - m.spring * (th - p.theta_K0) + m.weight_moment * c_th;
    a.PK = a.Ft * a.VA * s_pt;

    double dom, domf;
    if (mode.arm_held()) {
        // Arm and flywheel at rest; the chain carries the arm's moment (IAD domega/dt =
        // M - FC RC = 0), and the flywheel's hold takes the rest.
        dom = 0.0;
        domf = 0.0;
        a.FC = a.M / p.RC;
    } else if (mode.engaged) {
        // Eqs. 10-13 with FC eliminated: (IAD + n^2 IF) domega/dt = M - n WLOAD RF.
        dom = (a.M - m.n * m.load_torque) * m.inv_I_eng;
        domf = m.n * dom;
        a.FC = (m.n / p.RC) * (p.IF * m.n * dom + m.load_torque);
    } else {
        // Idle: IAD domega/dt = M; IF domegaF/dt = -WLOAD RF (Eq. 16) until the flywheel stops.
        dom = a.M * m.inv_I_idle;
        domf = mode.flywheel_held ? 0.0 : -m.idle_flywheel_decel;
        a.FC = 0.0;
    }

    dx[TH] = om;
    dx[OM] = dom;
    dx[PHI] = v2a * inv_r;  // Eq. 9
    dx[V2A] = dv2a;
    dx[OMF] = domf;
    dx[RT] = Elastic ? x[V1A] : 0.0;
    dx[V1A] = dv1a;
    dx[Q_OMF] = x[OMF];
    dx[Q_V] = a.V;
    dx[Q_PK] = a.PK;
    dx[Q_PHI] = ph;
    dx[Q_ENG] = mode.engaged ? 1.0 : 0.0;
    dx[PAD] = 0.0;
    return a;
}

inline Aux evaluate(const Model& m, const Mode& mode, double t_ramp, const State& x, State& dx) {
    return evaluate(m, mode, t_ramp, x, angles(m, x[TH], x[PHI]), dx);
}

// Partial derivatives of the accelerations domega/dt and dV2A/dt with respect to theta,
// omega, phi, V2A and the angle of attack alpha, in that order, at the state `x` whose
// right-hand side `evaluate` returned `a` (`g` = angles(m, x[TH], x[PHI])). omegaF enters
// neither. For the orbit solver's variational equations.
//
// The aerodynamics depend on the state through the relative wind (wx, VKz) and phi
// alone: VKx = -RA omega sin(theta) - V2A sin(phi) and VKz = RA omega cos(theta) + V2A
// cos(phi) (Eqs. 17-21 with the angle sums expanded). So the derivatives of
// P = -FDK sin(phi + gamma) + FLK cos(phi + gamma) (mK dV2A/dt + WK cos(phi)) and of
// Q = FDK cos(phi + gamma) + FLK sin(phi + gamma) (the tension's aerodynamic part) are
// taken with respect to wx, VKz, alpha and phi once, and then composed with the
// kinematics for each state.
struct Partials {
    std::array<double, 5> dom, dv2a;
};
enum PartialIndex : int { D_TH = 0, D_OM, D_PHI, D_V2A, D_ALPHA };
[[gnu::always_inline]] inline Partials partials(const Model& m, const Mode& mode, const State& x, const Angles& g,
                                                const Aux& a) {
    const Params& p = m.p;
    const double s_th = g.s_th, c_th = g.c_th, s_ph = g.s_ph, c_ph = g.c_ph;
    const double s_pt = s_ph * c_th - c_ph * s_th, c_pt = c_ph * c_th + s_ph * s_th;
    const double om = x[OM], v2a = x[V2A];
    const double wx = a.V - a.VKx, wz = a.VKz;
    const double inv_VR = a.VR > 0.0 ? 1.0 / a.VR : 0.0;
    const double c_g = a.VR > 0.0 ? wx * inv_VR : 1.0, s_g = wz * inv_VR;
    const double s_pg = s_ph * c_g + c_ph * s_g, c_pg = c_ph * c_g - s_ph * s_g;
    const double q = g.half_rho_A * (a.VR * a.VR);
    const double P = -a.FDK * s_pg + a.FLK * c_pg, Q = a.FDK * c_pg + a.FLK * s_pg;
    // d gamma = (wx dVKz - VKz dwx) / VR^2, dq = rho AK (wx dwx + VKz dVKz),
    // dCL = cl_slope (dalpha - dgamma), dCD = 2 CL k dCL, d(phi + gamma) = dphi + dgamma;
    // with a polar, dCL = CL'(alpha_eff) (dalpha - dgamma), dCD = CD'(alpha_eff) (dalpha - dgamma).
    const double inv_VR2 = inv_VR * inv_VR;
    const double gam_wx = -wz * inv_VR2, gam_wz = wx * inv_VR2;
    const double rho_A = 2.0 * g.half_rho_A;
    const double Pq = rho_A * (a.CL * c_pg - a.CD * s_pg), Qq = rho_A * (a.CD * c_pg + a.CL * s_pg);
    double PL, QL;  // dP/dalpha_eff, dQ/dalpha_eff
    if (m.polar) [[unlikely]] {
        const Polar::Pair d = m.polar->slopes_at(a.alpha_eff);
        PL = q * (d.CL * c_pg - d.CD * s_pg);
        QL = q * (d.CL * s_pg + d.CD * c_pg);
    } else {
        const double dCD_dCL = 2.0 * a.CL * m.k_induced;
        PL = m.cl_slope * q * (c_pg - dCD_dCL * s_pg);
        QL = m.cl_slope * q * (s_pg + dCD_dCL * c_pg);
    }
    // By wx, VKz and alpha, and phi through phi + gamma.
    const double P_wx = Pq * wx - (PL + Q) * gam_wx, P_wz = Pq * wz - (PL + Q) * gam_wz;
    const double Q_wx = Qq * wx - (QL - P) * gam_wx, Q_wz = Qq * wz - (QL - P) * gam_wz;
    // The relative wind by each state: wx = V - VKx (V by phi alone), VKz.
    const double RA = p.RA;
    // dV/dphi = V (d ln V / d ln z) cot(phi), z = Lt sin(phi).
    const double dV_dph = !(a.V > 0.0)                ? 0.0
                          : m.wind_shape.paper_law() ? a.V * c_ph / (7.0 * s_ph)
                                                      : a.V * m.wind_shape.log_slope(m.p.Lt * s_ph) * c_ph / s_ph;
    const double wx_th = RA * om * c_th, wx_om = RA * s_th, wx_ph = dV_dph + v2a * c_ph, wx_v = s_ph;
    const double wz_th = -RA * om * s_th, wz_om = RA * c_th, wz_ph = -v2a * s_ph, wz_v = c_ph;
    Partials d;
    d.dv2a[D_TH] = (P_wx * wx_th + P_wz * wz_th) * m.inv_mK;
    d.dv2a[D_OM] = (P_wx * wx_om + P_wz * wz_om) * m.inv_mK;
    // With the standard atmosphere the density, and so P and Q, also change with phi
    // through the kite's altitude: d ln(rho) / d phi = (d ln(rho) / dz) Lt cos(phi).
    const double rho_ph = m.standard_atmosphere ? isa_density_log_slope(p.site_altitude + p.Lt * s_ph) * p.Lt * c_ph : 0.0;
    d.dv2a[D_PHI] = (P_wx * wx_ph + P_wz * wz_ph - Q + p.WK * s_ph + P * rho_ph) * m.inv_mK;
    d.dv2a[D_V2A] = (P_wx * wx_v + P_wz * wz_v) * m.inv_mK;
    d.dv2a[D_ALPHA] = PL * m.inv_mK;
    // M = Ft RA sin(phi - theta) - K RC^2 (theta - theta_K0) + weight_moment cos(theta),
    // Ft = Q - WK sin(phi) + mK V2A^2 / Lt; domega/dt = M / I (0 with the arm held).
    const double inv_I = mode.arm_held() ? 0.0 : mode.engaged ? m.inv_I_eng : m.inv_I_idle;
    const double arm = RA * s_pt * inv_I, Ft_arm = a.Ft * RA * c_pt * inv_I;
    d.dom[D_TH] = (Q_wx * wx_th + Q_wz * wz_th) * arm - Ft_arm - (m.spring + m.weight_moment * s_th) * inv_I;
    d.dom[D_OM] = (Q_wx * wx_om + Q_wz * wz_om) * arm;
    d.dom[D_PHI] = (Q_wx * wx_ph + Q_wz * wz_ph + P - p.WK * c_ph + Q * rho_ph) * arm + Ft_arm;
    d.dom[D_V2A] = (Q_wx * wx_v + Q_wz * wz_v + 2.0 * m.mK * v2a * m.inv_Lt) * arm;
    d.dom[D_ALPHA] = QL * arm;
    return d;
}

}  // namespace kite
