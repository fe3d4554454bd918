// The elastic tether that can go slack (tether_EA > 0; docs/model.md, "The elastic
// tether"): its stiff limit, a real line on the baseline, the energy balance with the
// line's damping, the slack and taut events against a fine fixed step, warm starts and
// sweeps with the larger section, and bad input.
#include "design_support.hpp"
#include "support.hpp"
#include "sweep_support.hpp"

#include "kite/simulate.hpp"
#include "kite/sweep.hpp"
#include "kite/transient.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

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

double rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

// `p` integrated by the given integrator (1 RK4, 2 Dormand-Prince).
Params with_integrator(Params p, int integrator) {
    kite::apply_assignment(p, "integrator=" + std::to_string(integrator));
    kite::finalize(p);
    return p;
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
    for (const double EA : {1e6, 1e7, 3e7, 1e8}) {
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

TEST_CASE("Near the stiff limit the orbit method starts from the rigid tether's orbit", "[tether]") {
    // design_v6's optimum with EA = 1e6 N: from rest, the line's axial oscillation in the
    // start-up throws the arm past vertical, so a march from rest never reaches an orbit.
    const Params p = v6_optimum(1e6);
    const Result from_rest = kite::simulate(with_integrator(p, 2), Method::converged);
    CHECK(from_rest.status == Status::arm_out_of_range);
    // The orbit method starts from the rigid tether's orbit and finds a stable orbit.
    kite::OrbitSeed seed;
    const Result r = kite::simulate(p, Method::orbit, nullptr, nullptr, &seed);
    INFO(r.message);
    REQUIRE(r.status == Status::converged);
    CHECK(metric(r, "orbit_multiplier") < 1.0);
    CHECK(metric(r, "tension_min_N") == 0.0);
    REQUIRE(seed.valid());
    CHECK(seed.dim == kite::OrbitSeed::kElasticDim);
    // It attracts: a march from a state 1 % off it (arm speed and flywheel, the line's
    // stretch) comes back to the same cycle.
    kite::OrbitSeed off = seed;
    off.jacobian = {};
    off.z[2] *= 1.01;
    off.z[3] *= 1.01;
    off.z[kite::OrbitSeed::kDim] *= 1.01;
    const Result march = kite::simulate(with_integrator(p, 2), Method::converged, nullptr, &off, nullptr);
    INFO(march.message);
    REQUIRE(march.status == Status::converged);
    CHECK(metric(march, "orbit_iterations") > 2.0);  // the cycles marched
    CHECK(rel(metric(march, "cp"), metric(r, "cp")) <= 1e-6);
    CHECK(rel(metric(march, "slack_s"), metric(r, "slack_s")) <= 1e-5);
}

TEST_CASE("Warm starts with the elastic tether: its eight-coordinate seed", "[tether]") {
    kite::OrbitSeed seed80;
    const Result at80 = kite::simulate(with({"tether_EA=3e5", "WLOAD=80"}), Method::orbit, nullptr, nullptr, &seed80);
    REQUIRE(at80.status == Status::converged);
    REQUIRE(seed80.valid());
    CHECK(seed80.dim == kite::OrbitSeed::kElasticDim);
    // The stretch at the arm minimum is the section's seventh coordinate.
    CHECK(seed80.z[kite::OrbitSeed::kDim] >= 0.0);
    CHECK(seed80.z[kite::OrbitSeed::kDim] <= metric(at80, "stretch_max_m"));
    const std::vector<double> a = seed80.to_array();
    CHECK(a.size() == kite::OrbitSeed::kElasticSize);
    CHECK(kite::OrbitSeed::from_array(a).to_array() == a);
    CHECK_THROWS_AS(kite::OrbitSeed::from_array(std::vector<double>(a.begin(), a.end() - 1)), std::invalid_argument);

    const Params p82 = with({"tether_EA=3e5", "WLOAD=82"});
    const Result cold = kite::simulate(p82, Method::orbit);
    const Result warm = kite::simulate(p82, Method::orbit, nullptr, &seed80, nullptr);
    REQUIRE(cold.status == Status::converged);
    REQUIRE(warm.status == Status::converged);
    for (const char* name : {"cp", "period_s", "power_W", "slack_s", "stretch_max_m"}) {
        INFO(name);
        CHECK(rel(metric(warm, name), metric(cold, name)) <= 1e-7);
    }
    // The neighbour's orbit and Jacobian spare the start and the finite differences.
    CHECK(metric(warm, "rhs_evaluations") < 0.6 * metric(cold, "rhs_evaluations"));

    // A rigid tether's seed seeds the rigid orbit the elastic one starts from: the same
    // answer.
    kite::OrbitSeed rigid80;
    REQUIRE(kite::simulate(with({"WLOAD=80"}), Method::orbit, nullptr, nullptr, &rigid80).status ==
            Status::converged);
    REQUIRE(rigid80.dim == kite::OrbitSeed::kDim);
    const Result from_rigid = kite::simulate(p82, Method::orbit, nullptr, &rigid80, nullptr);
    REQUIRE(from_rigid.status == Status::converged);
    CHECK(rel(metric(from_rigid, "cp"), metric(cold, "cp")) <= 1e-7);
    // An elastic seed given to the rigid tether is not its section's: a start from rest.
    const Params rigid82 = with({"WLOAD=82"});
    const Result r0 = kite::simulate(rigid82, Method::orbit);
    const Result r1 = kite::simulate(rigid82, Method::orbit, nullptr, &seed80, nullptr);
    CHECK(metric(r1, "rhs_evaluations") == metric(r0, "rhs_evaluations"));
    CHECK(metric(r1, "cp") == metric(r0, "cp"));

    // Predicted along a chain: the line's coordinates are extrapolated like the others;
    // seeds of different sections are not mixed.
    kite::OrbitSeed seed81;
    REQUIRE(kite::simulate(with({"tether_EA=3e5", "WLOAD=81"}), Method::orbit, nullptr, nullptr, &seed81).status ==
            Status::converged);
    const std::vector<kite::OrbitSeed> two{seed80, seed81};
    const std::vector<double> at{80.0, 81.0};
    const kite::OrbitSeed next = kite::predict_seed(two, at, 82.0);
    CHECK(next.dim == kite::OrbitSeed::kElasticDim);
    for (int i : {kite::OrbitSeed::kDim, kite::OrbitSeed::kDim + 1}) {
        const auto u = static_cast<std::size_t>(i);
        CHECK(next.z[u] == Approx(2.0 * seed81.z[u] - seed80.z[u]).margin(1e-12));
    }
    const std::vector<kite::OrbitSeed> mixed{rigid80, seed81};
    CHECK(kite::predict_seed(mixed, at, 82.0).to_array() == seed81.to_array());
}

TEST_CASE("A sweep with an elastic tether: warm chains, the same grid on 1 and 2 threads", "[tether]") {
    const char* text = R"({"name": "e", "method": "orbit", "warm_start": %s, "base": {"tether_EA": 3e6},
        "axes": [{"parameter": "WLOAD", "range": {"from": 60, "to": 100, "count": 9}}]})";
    const auto r = kite_test::run_warm_and_cold(text, "e.json");
    const auto gw = kite::grid_json(r.warm, r.points, r.warm1), gc = kite::grid_json(r.cold, r.points, r.cold2);
    CHECK(kite_test::without_seconds(gw.dump(2)) ==
          kite_test::without_seconds(kite::grid_json(r.warm, r.points, r.warm2).dump(2)));
    std::vector<double> ratios;  // warm over cold, at the points a chain seeds
    for (std::size_t i = 0; i < r.points.size(); ++i) {
        const auto& a = gw["points"][i];
        const auto& b = gc["points"][i];
        INFO("point " << i);
        REQUIRE(a["status"] == "converged");
        REQUIRE(b["status"] == "converged");
        CHECK(rel(a["metrics"]["cp"].get<double>(), b["metrics"]["cp"].get<double>()) <= 1e-7);
        if (i % 8 != 0)
            ratios.push_back(a["metrics"]["rhs_evaluations"].get<double>() /
                             b["metrics"]["rhs_evaluations"].get<double>());
    }
    // The chains of 8 start cold at points 0 and 8; the others start from the orbits
    // before them. A point whose Newton step stalls refreshes its Jacobian by finite
    // differences and can cost more than a cold start: the median is what a chain saves.
    REQUIRE(ratios.size() == 7);
    std::sort(ratios.begin(), ratios.end());
    INFO("median warm / cold right-hand sides " << ratios[3]);
    CHECK(ratios[3] < 0.7);
}

TEST_CASE("Transients with the elastic line: the orbit held without a gust, a gust ridden without a push", "[tether]") {
    // No gust: the march from the eight-coordinate orbit stays on it.
    const Params p = with({"tether_EA=3e5"});
    const Result orbit = kite::simulate(p, Method::orbit);
    REQUIRE(orbit.status == Status::converged);
    const kite::TransientResult still = kite::run_transient(p, kite::WindHistory::constant(p.V0), 60.0);
    INFO(still.message);
    REQUIRE(still.status == Status::recovered);
    const auto t = [](const kite::TransientResult& r, const char* name) {
        INFO("transient metric " << name);
        REQUIRE(r.metrics.get(name).has_value());
        return *r.metrics.get(name);
    };
    CHECK(rel(t(still, "mean_power_W"), metric(orbit, "power_W")) <= 1e-6);
    CHECK(rel(t(still, "tension_max_N"), metric(orbit, "tension_max_N")) <= 1e-6);
    CHECK(t(still, "tension_min_N") == 0.0);
    CHECK(metric(still.last_cycle, "slack_s") == Approx(metric(orbit, "slack_s")).epsilon(1e-6));
    // A 2 m/s gust over 10 s: the line never pushes, and the orbit is regained; the soft
    // line takes the gust's peak with less tension than the rigid rod.
    const Params g = with({"tether_EA=3e5", "gust_amplitude=2", "gust_duration=10", "gust_start=2"});
    const kite::TransientResult r = kite::run_transient(g, kite::WindHistory::of(g));
    INFO(r.message);
    REQUIRE(r.status == Status::recovered);
    CHECK(t(r, "tension_min_N") == 0.0);
    CHECK(t(r, "tension_max_N") > 1.2 * metric(orbit, "tension_max_N"));
    CHECK(t(r, "recovery_s") > 10.0);
    const Params rigid = with({"gust_amplitude=2", "gust_duration=10", "gust_start=2"});
    const kite::TransientResult rr = kite::run_transient(rigid, kite::WindHistory::of(rigid));
    REQUIRE(rr.status == Status::recovered);
    CHECK(t(r, "tension_max_N") < t(rr, "tension_max_N"));
    CHECK(t(rr, "tension_min_N") < 0.0);
}

