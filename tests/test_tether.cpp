// The elastic tether that can go slack (tether_EA > 0; docs/model.md, "The elastic
// tether"): its stiff limit, a real line on the baseline, the energy balance with the
// line's damping, the slack and taut events against a fine fixed step, and bad input.
#include "design_support.hpp"
#include "support.hpp"

#include "kite/simulate.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <string>

using kite::Method;
using kite::Params;
using kite::Result;
using kite::Status;
using kite_test::metric;
using kite_test::with;

namespace {

// The optimum of studies/optimize/design_v6.json (kite optimize on it), whose rigid
// tether's tension stays positive: studies/tether/design_v6_optimum.json.
Params v6_optimum(double EA) {
    Params p;
    kite::apply_file(p, std::string(KITE_SOURCE_DIR) + "/studies/tether/design_v6_optimum.json");
    p.tether_EA = EA;
    kite::finalize(p);
    return p;
}

// The baseline with a 2 mm Dyneema line: EA about 3e5 N.
const Result& real_line() {
    static const Result r = kite::simulate(with({"tether_EA=3e5"}), Method::orbit);
    return r;
}

}  // namespace

TEST_CASE("The rigid tether reports none of the elastic tether's metrics", "[tether]") {
    const Result r = kite::simulate(with({}), Method::orbit);
    REQUIRE(r.status == Status::converged);
    for (const auto name : kite::tether_metric_names()) {
        INFO(name);
        CHECK(!r.metrics.get(name).has_value());
    }
    CHECK(metric(r, "tension_min_N") < -150.0);  // the rigid rod pushes in the descent
}

TEST_CASE("Stiff limit: on design_v6's optimum cp approaches the rigid tether's as EA grows", "[tether]") {
    const Result rigid = kite::simulate(v6_optimum(0.0), Method::orbit);
    REQUIRE(rigid.status == Status::converged);
    REQUIRE(metric(rigid, "tension_min_N") > 0.0);
    const double cp0 = metric(rigid, "cp");
    double last = 1.0, last_slack = 1e9;
    for (const double EA : {1e7, 3e7, 1e8}) {
        const Result r = kite::simulate(v6_optimum(EA), Method::orbit);
        INFO("EA " << EA << ": " << r.message);
        REQUIRE(r.status == Status::converged);
        const double d = std::abs(metric(r, "cp") - cp0) / cp0;
        INFO("relative cp difference " << d << ", slack " << metric(r, "slack_s") << " s");
        CHECK(d < last);
        CHECK(metric(r, "slack_s") < last_slack);
        CHECK(metric(r, "tension_min_N") >= 0.0);
        // The stretch falls as 1/EA: the largest tension over EA/Lt.
        CHECK(metric(r, "stretch_max_m") ==
              Approx(metric(r, "tension_max_N") * 375.0 / EA).epsilon(0.05));
        last = d;
        last_slack = metric(r, "slack_s");
    }
    CHECK(last < 1e-3);
}

TEST_CASE("A real line on the baseline: a converged orbit that never pushes, with its slack time", "[tether]") {
    const Result& r = real_line();
    INFO(r.message);
    REQUIRE(r.status == Status::converged);
    CHECK(metric(r, "tension_min_N") == 0.0);  // slack: exactly none
    CHECK(metric(r, "tension_max_N") > 1000.0);
    CHECK(metric(r, "slack_s") > 0.1);
    CHECK(metric(r, "slack_s") < metric(r, "period_s"));
    CHECK(metric(r, "stretch_max_m") > 0.5);
    CHECK(metric(r, "orbit_residual") <= 1e-9);
    // The marched orbit is the same one.
    const Result c = kite::simulate(with({"tether_EA=3e5", "integrator=2"}), Method::converged);
    REQUIRE(c.status == Status::converged);
    CHECK(metric(c, "cp") == Approx(metric(r, "cp")).epsilon(1e-6));
    CHECK(metric(c, "slack_s") == Approx(metric(r, "slack_s")).epsilon(1e-5));
}

TEST_CASE("Energy balance with the elastic line: the arm's side and the kite's, damping included", "[tether]") {
    const Result& r = real_line();
    REQUIRE(r.status == Status::converged);
    // The arm's side (Eqs. 24-27): the tether's power at A is the load's.
    const double P = metric(r, "power_W");
    CHECK(std::abs(metric(r, "tether_power_W") - P) / P <= 1e-6);
    // The kite's side, in the frame relative to A the equations are written in: the
    // aerodynamic force's work on the relative motion goes into the line (the kinetic
    // and potential energies return each cycle), and the line loses it: to its damping,
    // and the strain energy it holds where it goes slack still stretched.
    const double L = metric(r, "tether_loss_W");
    CHECK(L > 1.0);
    CHECK(std::abs(metric(r, "aero_relative_power_W") - L) / L <= 1e-4);
    // An undamped line goes slack unstretched and returns its strain energy: no loss.
    const Result u = kite::simulate(with({"tether_EA=3e5", "tether_damping=0"}), Method::orbit);
    INFO(u.message);
    if (u.status == Status::converged) {
        CHECK(std::abs(metric(u, "tether_loss_W")) <= 1e-4 * L);
        CHECK(std::abs(metric(u, "aero_relative_power_W")) <= 1e-4 * L);
    }
}

TEST_CASE("Slack and taut events are located: adaptive steps agree with a fine fixed step", "[tether]") {
    const Result a = kite::simulate(with({"tether_EA=3e5", "ode_rtol=1e-9", "ode_atol=1e-9"}), Method::orbit);
    const Result b = kite::simulate(with({"tether_EA=3e5", "integrator=1", "dt=0.0005"}), Method::orbit);
    REQUIRE(a.status == Status::converged);
    REQUIRE(b.status == Status::converged);
    // Events stepped over instead of located would be off by a step's fraction (about
    // 1e-4 s at this dt, up to 0.2 s for the adaptive steps).
    CHECK(std::abs(metric(a, "slack_s") - metric(b, "slack_s")) <= 1e-6);
    CHECK(std::abs(metric(a, "period_s") - metric(b, "period_s")) <= 1e-7);
    CHECK(metric(a, "cp") == Approx(metric(b, "cp")).epsilon(1e-7));
}

TEST_CASE("Bad elastic tether input exits 2 naming the parameter", "[tether]") {
    const auto dir = kite_test::scratch("tether_input");
    for (const char* bad : {"tether_EA=-1", "tether_damping=-0.1", "tether_EA=nan", "tether_damping=inf"}) {
        INFO(bad);
        const auto run = kite_test::run_kite(std::string("simulate --set ") + bad, dir);
        CHECK(run.status == 2);
        CHECK(run.err.find(std::string(bad).substr(0, std::string(bad).find('='))) != std::string::npos);
    }
}
