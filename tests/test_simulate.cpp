// Whole evaluations: the paper's baseline, accuracy, energy, statuses and traces.
#include "design_support.hpp"

#include "kite/simulate.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <sstream>
#include <string>

using kite::Method;
using kite::Params;
using kite::Result;
using kite::Status;
using kite_test::metric;
using kite_test::with;

namespace {

const Result& baseline() {
    static const Result r = kite::simulate(with({}), Method::converged);
    return r;
}

}  // namespace

TEST_CASE("The paper's baseline is reproduced (docs/validation.md)") {
    const Result& r = baseline();
    REQUIRE(r.status == Status::converged);
    CHECK(metric(r, "wind_mean_mps") == Approx(9.96).margin(0.03));
    struct Band {
        const char* name;
        double lo, hi;
    };
    const Band bands[] = {
        {"power_W", 1000, 1200},          {"period_s", 2.9, 3.3},
        {"flywheel_mean_radps", 60, 75},  {"tension_max_N", 2200, 2800},
        {"lift_to_drag_max", 4.8, 5.8},   {"lift_to_drag_min", -2.5, -1.5},
        {"tether_angle_mean_deg", 66, 72}, {"kite_speed_max_mps", 4.5, 6},
        {"relative_wind_max_mps", 13, 16}, {"alpha_eff_max_deg", 9, 12},
        {"arm_angle_max_deg", 30, 45},
    };
    for (const auto& b : bands) {
        const double v = metric(r, b.name);
        INFO(b.name << " = " << v << ", paper band [" << b.lo << ", " << b.hi << "]");
        CHECK(v >= b.lo);
        CHECK(v <= b.hi);
    }
    // Consistency of the derived metrics.
    CHECK(metric(r, "engaged_s") + metric(r, "disengaged_s") == Approx(metric(r, "period_s")));
    CHECK(metric(r, "power_W") == Approx(80.0 * 0.2 * metric(r, "flywheel_mean_radps")));
    const double V = metric(r, "wind_mean_mps");
    CHECK(metric(r, "cp") == Approx(metric(r, "power_W") / (0.5 * 1.21 * V * V * V * 25.0)));
    CHECK(metric(r, "load_normalized") == Approx(80.0 / (0.5 * 1.21 * V * V * 25.0)));
    CHECK(metric(r, "cycles") == 1.0);
    CHECK(metric(r, "orbit_residual") <= 1e-9);
    // Every documented metric is present on success.
    for (const auto name : kite::metric_names()) {
        INFO(name);
        CHECK(r.metrics.get(name).has_value());
    }
}

TEST_CASE("Energy balance on the converged orbit (Eqs. 24-27)") {
    const Result& r = baseline();
    REQUIRE(r.status == Status::converged);
    const double P = metric(r, "power_W");
    CHECK(std::abs(metric(r, "tether_power_W") - P) / P <= 1e-4);
}

TEST_CASE("The converged orbit does not depend on the initial state") {
    const Result a = baseline();
    const Result b = kite::simulate(with({"theta0=-10"}), Method::converged);
    REQUIRE(b.status == Status::converged);
    for (const char* name : {"cp", "period_s", "flywheel_mean_radps", "tension_max_N", "arm_angle_max_deg"}) {
        INFO(name);
        CHECK(std::abs(metric(b, name) - metric(a, name)) <= 1e-6 * std::abs(metric(a, name)));
    }
    // The transient from the other start is genuinely different.
    CHECK(std::abs(metric(b, "simulated_s") - metric(a, "simulated_s")) > 1e-3);
}

TEST_CASE("RK4 with located events converges at fourth order as dt halves") {
    // Converged orbits at dt = 8, 4, 2, 1 ms with a tight orbit tolerance; the successive
    // differences e(h) = |cp(h) - cp(h/2)| must shrink by about 2^4 = 16.
    double cp[4];
    const char* dts[] = {"dt=0.008", "dt=0.004", "dt=0.002", "dt=0.001"};
    for (int i = 0; i < 4; ++i) {
        const Result r = kite::simulate(with({dts[i], "orbit_rtol=1e-13"}), Method::converged);
        REQUIRE(r.status == Status::converged);
        cp[i] = metric(r, "cp");
    }
    const double e1 = std::abs(cp[0] - cp[1]), e2 = std::abs(cp[1] - cp[2]), e3 = std::abs(cp[2] - cp[3]);
    INFO("differences " << e1 << " " << e2 << " " << e3);
    const double order1 = std::log2(e1 / e2), order2 = std::log2(e2 / e3);
    CHECK(order1 == Approx(4.0).margin(0.6));
    CHECK(order2 == Approx(4.0).margin(0.6));
}

TEST_CASE("The paper's procedure is close to, but not at, the converged orbit") {
    const Result paper = kite::simulate(with({}), Method::paper);
    REQUIRE(paper.status == Status::completed);
    CHECK(metric(paper, "cycles") == 15.0);
    CHECK(metric(paper, "simulated_s") > 15.0 + 15 * 2.9);
    CHECK(!paper.metrics.get("orbit_residual").has_value());
    const double Pp = metric(paper, "power_W"), Pc = metric(baseline(), "power_W");
    const double rel = (Pp - Pc) / Pc;
    INFO("paper - converged = " << 100.0 * rel << " % of the converged power");
    // 60 s is not long enough for the flywheel's slow mode to settle (docs/methods.md, "The converged method").
    CHECK(std::abs(rel) > 1e-3);
    CHECK(std::abs(rel) < 0.05);
    // Off the orbit, the tether's and the load's average powers differ.
    CHECK(std::abs(metric(paper, "tether_power_W") - Pp) / Pp > 1e-4);
}

TEST_CASE("Runtime failures get a status, a message and no cycle metrics") {
    SECTION("a kite too heavy to fly: the arm is pulled past vertical") {
        const Result r = kite::simulate(with({"WK=5000"}), Method::converged);
        CHECK(r.status == Status::arm_out_of_range);
        CHECK_THAT(r.message, Catch::Contains("vertical"));
    }
    SECTION("the kite reaches the ground") {
        // Starting just above the ground with the kite stalled, it falls.
        const Result r = kite::simulate(with({"phi0=0.5", "alpha_asc=-30", "WK=2000", "RA=0.5"}), Method::converged);
        CHECK(r.status == Status::kite_out_of_range);
        CHECK_THAT(r.message, Catch::Contains("ground"));
    }
    SECTION("no counterweight: the arm stays up and the depowered kite sinks") {
        // Without the counterweight the arm stops high, above theta_dsc, held by the
        // clutch on the stopped flywheel; it never falls back through theta_asc, so the
        // kite keeps its descent angle of attack and sinks to the ground.
        const Result r = kite::simulate(with({"WCTR=0"}), Method::converged);
        CHECK(r.status == Status::kite_out_of_range);
        CHECK_THAT(r.message, Catch::Contains("ground"));
    }
    SECTION("a load the kite can never lift: the arm is held at its lowest point") {
        const Result r = kite::simulate(with({"WLOAD=1000"}), Method::converged);
        CHECK(r.status == Status::no_oscillation);
        CHECK_THAT(r.message, Catch::Contains("held") && Catch::Contains("lift the load"));
    }
    SECTION("too little time to converge") {
        const Result r = kite::simulate(with({"t_max=40"}), Method::converged);
        CHECK(r.status == Status::not_converged);
        CHECK(r.metrics.get("orbit_residual").has_value());
        const Result q = kite::simulate(with({"t_max=40"}), Method::paper);
        CHECK(q.status == Status::not_converged);
    }
    for (const char* bad : {"WK=5000", "WCTR=0", "t_max=40"}) {
        const Result r = kite::simulate(with({bad}), Method::converged);
        INFO(bad);
        CHECK(!kite::is_success(r.status));
        CHECK(!r.metrics.get("power_W").has_value());
        CHECK(!r.metrics.get("cp").has_value());
        CHECK(r.metrics.get("simulated_s").has_value());
    }
}

TEST_CASE("The trace covers one whole cycle of the converged orbit") {
    std::vector<kite::TraceRow> trace;
    const Result r = kite::simulate(with({}), Method::converged, &trace);
    REQUIRE(r.status == Status::converged);
    REQUIRE(trace.size() > 1000);
    const double T = metric(r, "period_s");
    CHECK(trace.back().t - trace.front().t == Approx(T).epsilon(1e-12));
    // It starts and ends at the arm minimum.
    CHECK(std::abs(trace.front().omega) < 1e-9);
    CHECK(std::abs(trace.back().omega) < 1e-9);
    bool engaged = false, idle = false, monotonic = true;
    double alpha_max = -1e9, alpha_min = 1e9, ploaddt = 0.0;
    for (std::size_t i = 0; i < trace.size(); ++i) {
        const auto& row = trace[i];
        engaged |= row.engaged;
        idle |= !row.engaged;
        alpha_max = std::max(alpha_max, row.alpha);
        alpha_min = std::min(alpha_min, row.alpha);
        if (i) {
            monotonic &= row.t >= trace[i - 1].t;
            ploaddt += 0.5 * (row.PLOAD + trace[i - 1].PLOAD) * (row.t - trace[i - 1].t);
        }
        if (row.engaged) CHECK(row.omegaF == Approx(100.0 * row.omega).epsilon(1e-9));
    }
    CHECK(monotonic);
    CHECK(engaged);
    CHECK(idle);
    CHECK(alpha_max == Approx(20.0 * kite::deg));
    CHECK(alpha_min == Approx(-20.0 * kite::deg));
    CHECK(ploaddt / T == Approx(metric(r, "power_W")).epsilon(1e-4));

    std::ostringstream csv;
    kite::write_trace_csv(csv, trace);
    const std::string text = csv.str();
    CHECK(text.rfind("t_s,theta_deg,omega_radps,omegaG_radps,omegaF_radps,phi_deg", 0) == 0);
    CHECK(static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')) == trace.size() + 1);
}

TEST_CASE("A failed run leaves no trace rows") {
    std::vector<kite::TraceRow> trace;
    const Result r = kite::simulate(with({"t_max=40"}), Method::paper, &trace);
    CHECK(r.status == Status::not_converged);
    CHECK(trace.empty());
}

TEST_CASE("rhs_evaluations counts the right-hand sides an evaluation used") {
    // RK4 evaluates four per step (its first stage is the previous step's end), plus a
    // few for locating each event and restarting after it.
    const Result paper = kite::simulate(with({}), Method::paper);
    REQUIRE(paper.status == Status::completed);
    const double steps = metric(paper, "simulated_s") / 0.002;
    const double rhs = metric(paper, "rhs_evaluations");
    INFO("paper: " << rhs << " right-hand sides over " << steps << " steps of 2 ms");
    CHECK(rhs >= 4.0 * steps);
    CHECK(rhs <= 1.1 * 4.0 * steps);
    // Half the step, about twice the right-hand sides (the events' share stays the same).
    const Result fine = kite::simulate(with({"dt=0.001"}), Method::paper);
    REQUIRE(fine.status == Status::completed);
    const double ratio = metric(fine, "rhs_evaluations") / rhs;
    INFO("dt = 1 ms against 2 ms: " << ratio);
    CHECK(ratio > 1.9);
    CHECK(ratio < 2.05);
    // The orbit method's cost on the baseline, in a unit that does not depend on the
    // machine: at most a tenth of the paper procedure's (kite bench prints the ratio).
    const Result orbit = kite::simulate(with({}), Method::orbit);
    REQUIRE(orbit.status == Status::converged);
    INFO("orbit: " << metric(orbit, "rhs_evaluations"));
    CHECK(metric(orbit, "rhs_evaluations") > 1000.0);
    CHECK(metric(orbit, "rhs_evaluations") < 0.1 * rhs);
    // A failed evaluation reports what it spent too.
    const Result held = kite::simulate(with({"WLOAD=1000"}), Method::converged);
    REQUIRE(held.status == Status::no_oscillation);
    CHECK(metric(held, "rhs_evaluations") > 0.0);
}
