// The model's formulas (docs/model.md) against hand calculations.
#include "kite/model.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

using kite::deg;
using kite::Mode;
using kite::Model;
using kite::Params;
using kite::State;

namespace {

State rest_state(double theta, double phi) {
    State x = State::Zero();
    x[kite::TH] = theta;
    x[kite::PHI] = phi;
    return x;
}

}  // namespace

TEST_CASE("Wind profile (Eq. 2) gives the paper's <V> at its tether angle") {
    // The paper's <V> is a cycle average at a mean tether angle near 68 deg (Fig. 7 caption).
    const double z = 375.0 * std::sin(68.0 * deg);
    const double expected[] = {8.31, 9.96, 11.6};
    const double V0[] = {5.0, 6.0, 7.0};
    for (int i = 0; i < 3; ++i) {
        Params p;
        p.V0 = V0[i];
        const Model m(p);
        CHECK(m.wind(z) == Approx(expected[i]).margin(0.03));
    }
    const Model m{Params{}};
    CHECK(m.wind(10.0) == Approx(6.0));  // V0 at z0
    CHECK(m.wind(0.0) == 0.0);
    CHECK(m.wind(-5.0) == 0.0);
}

TEST_CASE("Derived constants of the baseline") {
    const Model m{Params{}};
    CHECK(m.n == Approx(100.0));
    CHECK(m.IAD == Approx(244.2).margin(0.05));
    CHECK(m.mK == Approx(55.0 / 9.81));
    CHECK(m.cl_slope == Approx(2.0 * M_PI / 1.5));  // a0 / (1 + a0/(pi AR)) with AR = 4
}

TEST_CASE("Lift, drag and tension of a kite at rest (Eqs. 4-8)") {
    const Params p;
    const Model m(p);
    Mode mode;
    mode.ramp_from = mode.ramp_to = p.alpha_asc;
    const double phi = 70.0 * deg, theta = -25.0 * deg;
    State dx;
    const auto a = kite::evaluate(m, mode, 0.0, rest_state(theta, phi), dx);

    // At rest the relative wind is the wind: gamma = 0, alpha_eff = alpha = 20 deg.
    const double V = 6.0 * std::pow(375.0 * std::sin(phi) / 10.0, 1.0 / 7.0);
    CHECK(a.VR == Approx(V));
    CHECK(a.gamma == Approx(0.0).margin(1e-15));
    CHECK(a.alpha_eff == Approx(20.0 * deg));
    const double CL = 2.0 * M_PI * (24.0 * deg) / (1.0 + 2.0 * M_PI / (M_PI * 4.0));
    const double CD = 0.1 + CL * CL / (M_PI * 4.0 * 0.9);
    CHECK(a.CL == Approx(CL));
    CHECK(a.CL == Approx(1.7546).margin(1e-4));
    CHECK(a.CD == Approx(CD));
    const double q = 0.5 * 1.21 * V * V * 25.0;
    CHECK(a.FLK == Approx(q * CL));
    CHECK(a.FDK == Approx(q * CD));
    // Tension along the tether: drag and lift components minus weight (no motion).
    CHECK(a.Ft == Approx(q * CD * std::cos(phi) + q * CL * std::sin(phi) - 55.0 * std::sin(phi)));
    // Kite acceleration normal to the tether (Eq. 3).
    CHECK(dx[kite::V2A] == Approx((-q * CD * std::sin(phi) + q * CL * std::cos(phi) - 55.0 * std::cos(phi)) / m.mK));
}

TEST_CASE("Relative wind of a moving kite matches the vector difference (Eqs. 18-23)") {
    const Params p;
    const Model m(p);
    Mode mode;
    mode.ramp_from = mode.ramp_to = p.alpha_asc;
    const double theta = 10.0 * deg, phi = 65.0 * deg, omega = 0.8, v2a = -2.0;
    State x = rest_state(theta, phi);
    x[kite::OM] = omega;
    x[kite::V2A] = v2a;
    State dx;
    const auto a = kite::evaluate(m, mode, 0.0, x, dx);

    // Kite position r = RA (cos th, sin th) + Lt (cos phi, sin phi); its velocity is the
    // derivative with dtheta/dt = omega and dphi/dt = V2A / Lt.
    const double vx = -p.RA * std::sin(theta) * omega - p.Lt * std::sin(phi) * (v2a / p.Lt);
    const double vz = p.RA * std::cos(theta) * omega + p.Lt * std::cos(phi) * (v2a / p.Lt);
    CHECK(a.VKx == Approx(vx));
    CHECK(a.VKz == Approx(vz));
    const double V = m.wind(p.Lt * std::sin(phi));
    CHECK(a.VR == Approx(std::hypot(V - vx, vz)));
    // gamma: angle of the relative wind below the horizontal.
    CHECK(a.gamma == Approx(std::atan2(vz, V - vx)));
    CHECK(a.alpha_eff == Approx(p.alpha_asc - a.gamma));
    CHECK(dx[kite::PHI] == Approx(v2a / p.Lt));
    CHECK(dx[kite::TH] == omega);
    CHECK(a.PK == Approx(a.Ft * p.RA * omega * std::sin(phi - theta)));
}

TEST_CASE("Engaged dynamics satisfy both moment balances (Eqs. 10-13)") {
    const Params p;
    const Model m(p);
    Mode mode;
    mode.engaged = true;
    mode.ramp_from = mode.ramp_to = p.alpha_asc;
    State x = rest_state(-5.0 * deg, 70.0 * deg);
    x[kite::OM] = 0.7;
    x[kite::OMF] = 70.0;
    State dx;
    const auto a = kite::evaluate(m, mode, 0.0, x, dx);
    const double IAD = m.IAD;
    // Arm: IAD domega/dt = M - FC RC. Flywheel: IF domegaF/dt = FC (RG/RG2) RFG - WLOAD RF.
    CHECK(IAD * dx[kite::OM] == Approx(a.M - a.FC * p.RC));
    CHECK(p.IF * dx[kite::OMF] == Approx(a.FC * (p.RG / p.RG2) * p.RFG - p.WLOAD * p.RF));
    CHECK(dx[kite::OMF] == Approx(m.n * dx[kite::OM]));
    // Eq. 10's moment, term by term.
    const double th = x[kite::TH], ph = x[kite::PHI];
    CHECK(a.M == Approx(a.Ft * p.RA * std::sin(ph - th) - p.K * p.RC * (th - p.theta_K0) * p.RC +
                        0.5 * p.RD * p.WDB * std::cos(th) - 0.5 * p.RA * p.WBA * std::cos(th) -
                        p.WCTR * p.RCTR * std::cos(th)));
}

TEST_CASE("Idle dynamics: the load decelerates the flywheel until it is held (Eq. 16)") {
    const Params p;
    const Model m(p);
    Mode mode;
    mode.engaged = false;
    mode.ramp_from = mode.ramp_to = p.alpha_dsc;
    State x = rest_state(20.0 * deg, 70.0 * deg);
    x[kite::OMF] = 60.0;
    State dx;
    const auto a = kite::evaluate(m, mode, 0.0, x, dx);
    CHECK(dx[kite::OMF] == Approx(-p.WLOAD * p.RF / p.IF));
    CHECK(dx[kite::OM] == Approx(a.M / m.IAD));
    CHECK(a.FC == 0.0);
    CHECK(dx[kite::Q_ENG] == 0.0);
    mode.flywheel_held = true;
    kite::evaluate(m, mode, 0.0, x, dx);
    CHECK(dx[kite::OMF] == 0.0);
}

TEST_CASE("Angle-of-attack shift is linear over tAOA, then holds") {
    const Params p;
    const Model m(p);
    Mode mode;
    mode.ramp_from = 20.0 * deg;
    mode.ramp_to = -20.0 * deg;
    CHECK(m.alpha(mode, 0.0) == Approx(20.0 * deg));
    CHECK(m.alpha(mode, 0.125) == Approx(0.0).margin(1e-15));
    CHECK(m.alpha(mode, 0.25) == Approx(-20.0 * deg));
    CHECK(m.alpha(mode, 10.0) == Approx(-20.0 * deg));
}

TEST_CASE("The two-sum clock does not drift over many small steps") {
    kite::Clock c;
    double naive = 0.0;
    const double h = 0.0003;
    const long n = 4'000'000;  // 1200 s
    for (long i = 0; i < n; ++i) {
        c.advance(h);
        naive += h;
    }
    const double exact = static_cast<double>(n) * h;  // one rounding
    CHECK(std::abs(c.value() - exact) < 1e-12);
    CHECK(std::abs(naive - exact) > 1e-9);  // what the plain sum would have lost
}

TEST_CASE("The partial derivatives of the accelerations agree with central differences") {
    // The orbit solver's variational equations rest on these: domega/dt and dV2A/dt by
    // theta, omega, phi, V2A and alpha, idle and engaged, inside a shift, over states
    // around the baseline's orbit; in the paper's atmosphere and in the other wind
    // profiles and the standard atmosphere.
    for (const auto& sets : std::vector<std::vector<const char*>>{
             {}, {"wind_exponent=0.2"}, {"wind_profile=log", "z_rough=0.1"}, {"wind_profile=uniform"},
             {"rho_model=isa", "site_altitude=1500"}}) {
    Params p;
    for (const char* a : sets) kite::apply_assignment(p, a);
    kite::finalize(p);
    const Model m(p);
    INFO("options: " << (sets.empty() ? "paper" : sets.front()));
    std::uint64_t seed = 12345;
    const auto uniform = [&seed] {  // a small LCG: the same states on every platform
        seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
        return static_cast<double>(seed >> 11) * 0x1.0p-53 * 2.0 - 1.0;
    };
    const int index[4] = {kite::TH, kite::OM, kite::PHI, kite::V2A};
    double worst = 0.0;
    for (int trial = 0; trial < 400; ++trial) {
        Mode mode;
        mode.engaged = trial % 2 == 1;
        mode.ramp_from = -20.0 * deg;
        mode.ramp_to = 20.0 * deg;
        State x = State::Zero();
        x[kite::TH] = 0.6 * uniform();
        x[kite::OM] = 1.5 * uniform();
        x[kite::PHI] = 67.5 * deg + 0.2 * uniform();
        x[kite::V2A] = 5.0 * uniform();
        x[kite::OMF] = 50.0;
        const double s = 0.1 + 0.05 * uniform();  // inside the shift (tAOA = 0.25 s)
        State dx;
        const kite::Angles g = kite::angles(m, x[kite::TH], x[kite::PHI]);
        const kite::Aux a = kite::evaluate(m, mode, s, x, g, dx);
        const kite::Partials d = kite::partials(m, mode, x, g, a);
        for (int u = 0; u < 5; ++u) {
            const double h = 1e-6;
            State fp, fm;
            if (u < 4) {
                State xp = x, xm = x;
                xp[index[u]] += h;
                xm[index[u]] -= h;
                kite::evaluate(m, mode, s, xp, fp);
                kite::evaluate(m, mode, s, xm, fm);
            } else {  // alpha, through both ends of the shift
                Mode mp = mode, mm = mode;
                mp.ramp_from += h;
                mp.ramp_to += h;
                mm.ramp_from -= h;
                mm.ramp_to -= h;
                kite::evaluate(m, mp, s, x, fp);
                kite::evaluate(m, mm, s, x, fm);
            }
            const double fd_om = (fp[kite::OM] - fm[kite::OM]) / (2.0 * h);
            const double fd_v = (fp[kite::V2A] - fm[kite::V2A]) / (2.0 * h);
            const auto u_ = static_cast<std::size_t>(u);
            worst = std::max({worst, std::abs(d.dom[u_] - fd_om) / (1.0 + std::abs(fd_om)),
                              std::abs(d.dv2a[u_] - fd_v) / (1.0 + std::abs(fd_v))});
        }
    }
    INFO("worst relative difference " << worst);
    CHECK(worst < 1e-6);  // central differences at h = 1e-6: about 1e-7 of their own error
    }
}

TEST_CASE("The wind profiles give their formulas at three heights") {
    const double heights[] = {3.0, 47.0, 350.0};
    for (const double z : heights) {
        INFO("z = " << z);
        Params p;  // the paper's: V0 (z/z0)^(1/7), exactly as before
        CHECK(Model(p).wind(z) == p.V0 * kite::fastmath::root7(z / p.z0));
        CHECK(Model(p).wind(z) == Approx(p.V0 * std::pow(z / 10.0, 1.0 / 7.0)).epsilon(1e-15));
        p.wind_exponent = 0.2;
        CHECK(Model(p).wind(z) == Approx(6.0 * std::pow(z / 10.0, 0.2)).epsilon(1e-15));
        CHECK(kite::wind_factor(p, z) == Approx(std::pow(z / 10.0, 0.2)).epsilon(1e-15));
        kite::apply_assignment(p, "wind_profile=log");
        kite::apply_assignment(p, "z_rough=0.1");
        CHECK(Model(p).wind(z) == Approx(6.0 * std::log(z / 0.1) / std::log(10.0 / 0.1)).epsilon(1e-15));
        kite::apply_assignment(p, "z0=50");
        CHECK(kite::wind_factor(p, z) == Approx(std::log(z / 0.1) / std::log(50.0 / 0.1)).epsilon(1e-15));
        kite::apply_assignment(p, "wind_profile=uniform");
        CHECK(Model(p).wind(z) == 6.0);
    }
    Params p;
    kite::apply_assignment(p, "wind_profile=log");
    CHECK(Model(p).wind(p.z0) == Approx(p.V0).epsilon(1e-15));
    CHECK(Model(p).wind(p.z_rough) == 0.0);  // calm at and below the roughness length
    CHECK(Model(p).wind(-1.0) == 0.0);
}

TEST_CASE("The standard atmosphere's density and its slope") {
    // ISO 2533 at geopotential altitude: 1.2250 kg/m^3 at sea level, 1.1117 at 1 km, 1.0065 at
    // 2 km, 0.7361 at 5 km.
    CHECK(kite::isa_density(0.0) == Approx(1.2250).epsilon(1e-12));
    CHECK(kite::isa_density(1000.0) == Approx(1.1117).epsilon(1e-4));
    CHECK(kite::isa_density(2000.0) == Approx(1.0065).epsilon(1e-4));
    CHECK(kite::isa_density(5000.0) == Approx(0.7361).epsilon(1e-4));
    for (const double h : {0.0, 800.0, 3000.0}) {
        const double d = (std::log(kite::isa_density(h + 1.0)) - std::log(kite::isa_density(h - 1.0))) / 2.0;
        CHECK(kite::isa_density_log_slope(h) == Approx(d).epsilon(1e-8));
    }
    Params p;
    CHECK(kite::air_density(p, 300.0) == p.rho);
    kite::apply_assignment(p, "rho_model=isa");
    kite::apply_assignment(p, "site_altitude=700");
    CHECK(kite::air_density(p, 300.0) == kite::isa_density(1000.0));
    // The model's aerodynamic pressure follows the kite's altitude.
    const Model m(p);
    const kite::Angles g = kite::angles(m, 0.0, std::asin(300.0 / p.Lt));
    CHECK(g.half_rho_A == Approx(0.5 * kite::isa_density(1000.0) * p.AK).epsilon(1e-14));
}
