// The orbit method: Newton's method on the return map with the adaptive integrator. It
// must agree with the time-marching converged method, warm starts must not change its
// answer, and an orbit that does not exist is never reported as converged.
#include "design_support.hpp"

#include "kite/simulate.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>
#include <initializer_list>
#include <limits>
#include <string>
#include <vector>

using kite::Method;
using kite::OrbitSeed;
using kite::Params;
using kite::Result;
using kite::Status;
using kite_test::metric;
using kite_test::with;

namespace {

double rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

// A dozen points across the ranges of the paper's figures (Figs. 6-12), one or two
// parameters away from the baseline each.
const std::vector<std::vector<const char*>>& varied_points() {
    static const std::vector<std::vector<const char*>> points{
        {},
        {"V0=5"},
        {"V0=7"},
        {"WLOAD=50"},
        {"WLOAD=120"},
        {"AK=15", "WK=33"},
        {"AK=35", "WK=77"},
        {"WCTR=200"},
        {"WCTR=400"},
        {"alpha_L0=-8"},
        {"alpha_L0=0", "WLOAD=60"},
        {"AR=6", "V0=6.5"},
        // A heavy load in light wind: the flywheel stops in every idle phase and the
        // clutch catches it at the arm minimum (the solver's second section mode).
        {"V0=5.3", "WLOAD=128"},
        // Other atmospheres: a rough site's log law, and thinner air on high ground.
        {"wind_profile=log", "z_rough=0.1"},
        {"rho_model=isa", "site_altitude=1200", "V0=6.5"},
    };
    return points;
}

Params from(const std::vector<const char*>& sets) {
    Params p;
    for (const char* s : sets) kite::apply_assignment(p, s);
    kite::finalize(p);
    return p;
}

std::string label(const std::vector<const char*>& sets) {
    std::string s;
    for (const char* a : sets) s += std::string(s.empty() ? "" : " ") + a;
    return s.empty() ? "baseline" : s;
}

// The orbit method's result agrees with the march's to `tol` (relative) in each metric.
void check_agree(const Result& orbit, const Result& march, std::initializer_list<const char*> names, double tol) {
    for (const char* name : names) {
        INFO(name << ": orbit " << metric(orbit, name) << ", converged " << metric(march, name));
        CHECK(rel(metric(orbit, name), metric(march, name)) <= tol);
    }
}

// A trace of a converged orbit holds the reported cycle alone: it spans one period.
void check_one_cycle(const std::vector<kite::TraceRow>& trace, const Result& orbit) {
    REQUIRE(trace.size() > 10);
    const double span = trace.back().t - trace.front().t;
    INFO("trace spans " << span << " s");
    CHECK(std::abs(span - metric(orbit, "period_s")) <= 1e-9 * metric(orbit, "period_s"));
}

// Newton converges on each design (no fallback to marching) and agrees with marching by
// the same integrator to 1e-6 in cp, period and flywheel speed, in less than `sim_ratio`
// of the march's simulated time.
void check_newton_converges(const std::vector<std::vector<const char*>>& designs, double sim_ratio) {
    for (const auto& sets : designs) {
        INFO(label(sets));
        const Params p = from(sets);
        std::vector<const char*> dopri = sets;
        dopri.push_back("integrator=2");  // marching with the same integrator as the orbit method
        const Result march = kite::simulate(from(dopri), Method::converged);
        const Result orbit = kite::simulate(p, Method::orbit);
        REQUIRE(march.status == Status::converged);
        REQUIRE(orbit.status == Status::converged);
        INFO("orbit message: " << orbit.message);
        CHECK(orbit.message.empty());
        CHECK(metric(orbit, "orbit_iterations") <= p.orbit_max_iter);
        CHECK(metric(orbit, "orbit_multiplier") < 1.0);
        check_agree(orbit, march, {"cp", "period_s", "flywheel_mean_radps"}, 1e-6);
        CHECK(metric(orbit, "simulated_s") < sim_ratio * metric(march, "simulated_s"));
    }
}

}  // namespace

TEST_CASE("The orbit method agrees with the converged method on a dozen varied points") {
    for (const auto& sets : varied_points()) {
        const Params p = from(sets);
        INFO(label(sets));
        const Result march = kite::simulate(p, Method::converged);
        const Result orbit = kite::simulate(p, Method::orbit);
        REQUIRE(march.status == Status::converged);
        REQUIRE(orbit.status == Status::converged);
        INFO("orbit message: " << orbit.message);
        CHECK(orbit.message.empty());  // Newton converged: no fallback to marching
        check_agree(orbit, march, {"cp", "period_s", "flywheel_mean_radps", "power_W", "wind_mean_mps"}, 1e-6);
        CHECK(metric(orbit, "orbit_residual") <= p.orbit_rtol);
        CHECK(metric(orbit, "orbit_iterations") <= p.orbit_max_iter);
        CHECK(metric(orbit, "cycles") == 1.0);
        const double mu = metric(orbit, "orbit_multiplier");
        CHECK(mu > 0.0);
        CHECK(mu < 1.0);
        // The energy balance holds on the orbit it found (Eqs. 24-27).
        CHECK(rel(metric(orbit, "tether_power_W"), metric(orbit, "power_W")) <= 1e-5);
        // Every documented metric is present on success.
        for (const auto name : kite::metric_names()) {
            INFO(name);
            CHECK(orbit.metrics.get(name).has_value());
        }
        // Far less simulated time than marching.
        CHECK(metric(orbit, "simulated_s") < 0.5 * metric(march, "simulated_s"));
    }
}

TEST_CASE("Newton converges on designs near the optimum of design_v6, where the shifts are long") {
    // Four of the designs that a run of studies/optimize/design_v6.json evaluated near its
    // optimum: the angle-of-attack shifts last a quarter of the cycle and start close to
    // the arm's middle position. Newton's first steps there leave the region where the
    // map is close to linear; with a fixed trust region of 1 and the shortest of four
    // halvings accepted, it failed on 800 of that study's 1170 designs (these four
    // included) and fell back to marching, at five to ten times the cost.
    const std::vector<std::vector<const char*>> designs{
        {"WLOAD=85.0548", "WCTR=281.365", "alpha_asc=41.9432", "alpha_dsc=-40.8079", "theta_asc=-4.4538",
         "theta_dsc=4.02257", "tAOA=0.615371"},
        {"WLOAD=116.317", "WCTR=256.6", "alpha_asc=42.1457", "alpha_dsc=-51.7204", "theta_asc=-5.96158",
         "theta_dsc=1.20152", "tAOA=0.713674"},
        {"WLOAD=118.677", "WCTR=236.177", "alpha_asc=41.2645", "alpha_dsc=-50.1049", "theta_asc=-9.23117",
         "theta_dsc=2.85176", "tAOA=0.702554"},
        {"WLOAD=38.9985", "WCTR=426.917", "alpha_asc=15.6512", "alpha_dsc=-59.0399", "theta_asc=-3.35591",
         "theta_dsc=10.5946", "tAOA=0.400206"},
    };
    check_newton_converges(designs, 0.3);
}

TEST_CASE("Newton converges on designs whose first arm minimum is far from the orbit") {
    // Two designs of a run of studies/optimize/design_v6.json's global search. From rest, the
    // flywheel reaches its first arm minimum at about half its orbit speed, and the
    // estimated distance of that first section state from the orbit is 1.8 and 9 times
    // its own magnitude. The trust region lets Newton cover that in steps of at most
    // the state's magnitude: it converges in 24 and 29 iterations, and with
    // orbit_max_iter = 20 (the earlier default) it fell back to marching.
    const std::vector<std::vector<const char*>> designs{
        {"WLOAD=33.7079", "WCTR=353.898", "alpha_asc=30.7584", "alpha_dsc=-49.4673", "theta_asc=-42.5449",
         "theta_dsc=10.7844", "tAOA=0.113077"},
        {"WLOAD=20", "WCTR=131.878", "alpha_asc=43.7162", "alpha_dsc=-26.3461", "theta_asc=-14.162",
         "theta_dsc=0", "tAOA=0.376539"},
    };
    check_newton_converges(designs, 1.0);
}

TEST_CASE("Where Newton fails from rest, the fallback march hands the orbit back to it near the orbit") {
    // Two designs of a run of studies/optimize/design_v6.json on which Newton's method
    // fails from the cold start (the return map is strongly nonlinear far from the orbit:
    // no step stays in the section mode, or it runs out of iterations) and the fallback
    // march converges slowly (multipliers of 0.9 and 0.7). Once the march's estimated
    // distance from its orbit is 1e-2, Newton has a second attempt from there and
    // converges; the answer is the march's orbit. Without the handover both were marched
    // to the end, in 191 and 99 cycles.
    const std::vector<std::vector<const char*>> designs{
        {"WLOAD=20", "WCTR=133.606", "alpha_asc=17.3518", "alpha_dsc=-13.3401", "theta_asc=-25.0503",
         "theta_dsc=3.12075", "tAOA=0.436333"},
        {"WLOAD=41.6817", "WCTR=276.594", "alpha_asc=47.4382", "alpha_dsc=-60", "theta_asc=-1",
         "theta_dsc=0.610433", "tAOA=0.649838"},
    };
    for (const auto& sets : designs) {
        INFO(label(sets));
        const Params p = from(sets);
        std::vector<const char*> dopri = sets;
        dopri.push_back("integrator=2");
        const Result march = kite::simulate(from(dopri), Method::converged);
        std::vector<kite::TraceRow> trace;
        const Result orbit = kite::simulate(p, Method::orbit, &trace);
        REQUIRE(march.status == Status::converged);
        REQUIRE(orbit.status == Status::converged);
        INFO("orbit message: " << orbit.message);
        const std::string again = "the orbit was found by Newton's method again, from the state a march reached in ";
        const std::size_t at = orbit.message.find(again);
        REQUIRE(at != std::string::npos);
        // The march stopped well before it would have converged by itself.
        const double marched = std::atof(orbit.message.c_str() + at + again.size());
        INFO("marched " << marched << " cycles, the whole march " << metric(march, "orbit_iterations"));
        CHECK(marched >= 5.0);
        CHECK(marched < 0.5 * metric(march, "orbit_iterations"));
        CHECK(metric(orbit, "orbit_residual") <= p.orbit_rtol);
        CHECK(metric(orbit, "orbit_multiplier") < 1.0);
        check_agree(orbit, march, {"cp", "period_s", "flywheel_mean_radps"}, 1e-6);
        // The trace is the reported cycle alone, as on any other converged orbit.
        check_one_cycle(trace, orbit);
    }
}

TEST_CASE("The fallback march has the whole of t_max as a converged run from rest has") {
    // A design of the property test's random draw: an arm of 74 m, a period of 117 s.
    // From the cold start the arm never catches the flywheel in a cycle, so the return map
    // moves omegaF by a constant and Newton's method has no step (a multiplier of 1); its
    // transient and cycles take 361 s, and the march from rest then needs 945 s, which
    // t_max = 1200 s allows. When Newton's time counted against t_max, the orbit method
    // ended not_converged where the converged method converges (with finite differences
    // for the Jacobian, Newton's cycles used up all of t_max = 2000 s here).
    const std::vector<const char*> sets{"alpha_L0=-4.369093330398749", "Lt=387.0931125251819",
                                        "RA=73.87308069173608",         "RCTR=2.776730824738836",
                                        "WBA=104.39026390934153",       "WCTR=284.37346587769923",
                                        "IAD=26723.774456682386",       "RFG=0.6576216723566987",
                                        "theta0=-36.82559531767392",    "V2A0=-0.3608938796754084",
                                        "omegaF0=6996.628852115977", "t_max=1200"};
    std::vector<const char*> dopri = sets;
    dopri.push_back("integrator=2");
    const Params p = from(sets);
    const Result orbit = kite::simulate(p, Method::orbit);
    const Result march = kite::simulate(from(dopri), Method::converged);
    INFO("orbit: " << orbit.message << "; converged: " << march.message);
    REQUIRE(march.status == Status::converged);
    REQUIRE(orbit.status == Status::converged);
    // The answer is the march's own.
    check_agree(orbit, march, {"cp", "period_s", "flywheel_mean_radps"}, 1e-12);
    CHECK(metric(orbit, "simulated_s") > p.t_max);
    CHECK(metric(orbit, "simulated_s") > metric(march, "simulated_s"));
}

TEST_CASE("A second attempt of Newton's method that fails leaves the march to go on") {
    // With orbit_max_iter = 1, Newton fails from the cold start on the baseline and again
    // from the march's state (one step from an estimated distance of 1e-2 does not reach
    // orbit_rtol): the march goes on from where it handed over and converges on the same
    // orbit, and the time of both attempts is counted.
    const Params p = from({"orbit_max_iter=1"});
    const Result march = kite::simulate(from({"integrator=2"}), Method::converged);
    std::vector<kite::TraceRow> trace;
    const Result orbit = kite::simulate(p, Method::orbit, &trace);
    REQUIRE(march.status == Status::converged);
    REQUIRE(orbit.status == Status::converged);
    INFO("orbit message: " << orbit.message);
    CHECK(orbit.message.find("the orbit was found by marching instead; a second attempt of Newton's method, from "
                             "the state the march reached in ") != std::string::npos);
    CHECK(orbit.message.find("failed: Newton's method on the return map did not converge in 1 iterations") !=
          std::string::npos);
    check_agree(orbit, march, {"cp", "period_s", "flywheel_mean_radps"}, 1e-8);
    CHECK(metric(orbit, "simulated_s") > metric(march, "simulated_s") + 5.0 * metric(march, "period_s"));
    // Only the reported cycle is in the trace: nothing of the failed attempt.
    check_one_cycle(trace, orbit);
}

TEST_CASE("A load the arm cannot lift at once holds it at its lowest point until the kite's pull can") {
    // WLOAD = 200 N: in the idle phase the flywheel stops and is held; at the arm's
    // minimum the clutch catches it (n omega = omegaF = 0), but the arm's moment M is
    // below n WLOAD RF, so the held flywheel, which never turns backwards, holds the arm
    // at rest through the clutch until M has grown to n WLOAD RF. Without that hold the
    // clutch let go and caught again at the same instant; both methods then misread the
    // arm as at rest (no_oscillation), or the orbit method rose with the flywheel standing.
    const Params p = from({"WLOAD=200"});
    std::vector<kite::TraceRow> trace;
    const Result march = kite::simulate(p, Method::converged, &trace);
    const Result orbit = kite::simulate(p, Method::orbit);
    REQUIRE(march.status == Status::converged);
    REQUIRE(orbit.status == Status::converged);
    INFO("orbit message: " << orbit.message);
    CHECK(orbit.message.empty());
    check_agree(orbit, march, {"cp", "period_s", "flywheel_mean_radps", "engaged_s"}, 1e-6);
    CHECK(rel(metric(march, "tether_power_W"), metric(march, "power_W")) <= 1e-6);
    // The reported cycle starts with the hold: engaged, arm and flywheel at rest, the
    // arm angle fixed, while the tension builds up (13 ms, from 1540 to 1920 N).
    REQUIRE(trace.size() > 10);
    std::size_t k = 0;
    while (k < trace.size() && trace[k].omega == 0.0 && trace[k].omegaF == 0.0 && trace[k].engaged) ++k;
    REQUIRE(k > 1);
    const double held_s = trace[k - 1].t - trace.front().t;
    INFO("held for " << held_s << " s");
    CHECK(held_s > 0.005);
    CHECK(trace[k - 1].theta == trace.front().theta);
    CHECK(trace[k - 1].Ft > trace.front().Ft);
    // Then arm and flywheel move off together.
    CHECK(trace[k].engaged);
    CHECK(trace[k].omega > 0.0);
    CHECK(trace[k + 20].omegaF == Approx(kite::gear_ratio(p) * trace[k + 20].omega));
}

TEST_CASE("A dip of the arm at the start of a run is not taken for an arm at rest") {
    // A design of the property test's random draw: the arm starts at -25 deg moving down
    // at 0.0044 rad/s, and the kite's pull turns it within 0.33 ms, 0.7 microradians
    // lower. Every method took that first minimum, with no swing before it, for the arm
    // at rest (no_oscillation); the arm then swings, with a period of 6.8 s.
    const std::vector<const char*> dip{"e0=1",
                                       "WBA=146.59123198281287",
                                       "IAD=248.80887529366566",
                                       "RFG=0.013538879985796693",
                                       "WLOAD=57.29524963946759",
                                       "alpha_asc=10.804742108947764",
                                       "tAOA=0.14019175357065097",
                                       "omega0=-0.004375962178077786"};
    const Result paper = kite::simulate(from(dip), Method::paper);
    const Result march = kite::simulate(from(dip), Method::converged);
    const Result orbit = kite::simulate(from(dip), Method::orbit);
    INFO("paper: " << paper.message << "; converged: " << march.message << "; orbit: " << orbit.message);
    CHECK(paper.status == Status::completed);
    REQUIRE(march.status == Status::converged);
    REQUIRE(orbit.status == Status::converged);
    check_agree(orbit, march, {"cp", "period_s", "flywheel_mean_radps"}, 1e-6);
    CHECK(metric(orbit, "period_s") > 6.0);

    // An arm that does come to rest is still reported so: a spring far too stiff for the
    // kite to swing the arm against.
    for (const Method method : {Method::paper, Method::converged, Method::orbit}) {
        const Result rest = kite::simulate(from({"K=1e6"}), method);
        INFO(kite::method_name(method) << ": " << rest.message);
        CHECK(rest.status == Status::no_oscillation);
        CHECK_THAT(rest.message, Catch::Contains("came to rest"));
    }
}

TEST_CASE("Extremes of the reported cycle are sampled inside the adaptive steps") {
    // The optimum that design_v6 found when extremes were sampled only at the step ends
    // (up to 0.1 s apart): it put the peak tension at 4999.7 N, inside the 5000 N limit,
    // and the minimum at +0.05 N, while marching with RK4 (dt = 2 ms) sees 5006.7 N and
    // -0.41 N. With three samples inside each step of the reported cycle the orbit
    // method sees what marching sees.
    const std::vector<const char*> sets{"WLOAD=120.605", "WCTR=243.466", "alpha_asc=41.6456",
                                        "alpha_dsc=-58.2427", "theta_asc=-1.66157", "theta_dsc=0.344305",
                                        "tAOA=0.768943"};
    const Result orbit = kite::simulate(from(sets), Method::orbit);
    const Result march = kite::simulate(from(sets), Method::converged);  // RK4, dt = 2 ms
    REQUIRE(orbit.status == Status::converged);
    REQUIRE(march.status == Status::converged);
    CHECK(metric(march, "tension_max_N") > 5000.0);
    CHECK(metric(orbit, "tension_max_N") == Approx(metric(march, "tension_max_N")).epsilon(2e-5));
    CHECK(metric(orbit, "tension_min_N") == Approx(metric(march, "tension_min_N")).margin(0.1));
    for (const char* name : {"arm_angle_max_deg", "arm_angle_min_deg", "alpha_eff_max_deg", "alpha_eff_min_deg",
                             "kite_speed_max_mps", "relative_wind_max_mps", "lift_to_drag_max"}) {
        INFO(name << ": orbit " << metric(orbit, name) << ", converged " << metric(march, name));
        CHECK(metric(orbit, name) == Approx(metric(march, name)).epsilon(1e-4).margin(1e-3));
    }
}

TEST_CASE("Extremes are located between the samples: the orbit method's agree with tight references") {
    // Each reported extreme is found on the steps' interpolant (Recorder::locate), so what
    // is left is the trajectory's own error: on the varied points and design_v6's optimum
    // (whose minimum tension is the constraint it presses on), the orbit method at its
    // default tolerances against itself at ode_rtol = 1e-11, to 1e-3 N and 1e-5 deg. On the
    // heavy load in light wind (V0 = 5.3 m/s, WLOAD = 128 N) the trajectory itself is
    // 1.3e-5 deg off in alpha_eff_min at ode_rtol = 1e-6 (-6.6527453 deg; -6.6527577 at
    // 1e-7, -6.6527586 at 1e-8 and below): that design is checked at ode_rtol = 1e-7
    // (docs/validation.md, "Located extremes").
    std::vector<std::vector<const char*>> designs = varied_points();
    const std::vector<const char*> v6{"WLOAD=116.51126453079686", "WCTR=251.0185267685577",
                                      "alpha_asc=42.086457290793064", "alpha_dsc=-51.4813790595804",
                                      "theta_asc=-6.667081948087926", "theta_dsc=1.0932756261234968",
                                      "tAOA=0.7135456635344539"};
    designs.push_back(v6);
    const struct {
        const char* name;
        double tolerance;
    } extremes[] = {{"tension_max_N", 1e-3},     {"tension_min_N", 1e-3},     {"arm_angle_max_deg", 1e-5},
                    {"arm_angle_min_deg", 1e-5}, {"alpha_eff_max_deg", 1e-5}, {"alpha_eff_min_deg", 1e-5}};
    double worst_N = 0.0, worst_deg = 0.0;
    for (const auto& sets : designs) {
        INFO(label(sets));
        Params p = from(sets);
        if (label(sets) == "V0=5.3 WLOAD=128") p.ode_rtol = p.ode_atol = 1e-7;
        Params tight = p;
        tight.ode_rtol = tight.ode_atol = 1e-11;
        tight.orbit_rtol = 1e-12;
        const Result orbit = kite::simulate(p, Method::orbit);
        const Result ref = kite::simulate(tight, Method::orbit);
        REQUIRE(orbit.status == Status::converged);
        REQUIRE(ref.status == Status::converged);
        for (const auto& e : extremes) {
            const double d = std::abs(metric(orbit, e.name) - metric(ref, e.name));
            INFO(e.name << ": " << metric(orbit, e.name) << " against " << metric(ref, e.name));
            CHECK(d <= e.tolerance);
            (e.tolerance < 1e-4 ? worst_deg : worst_N) = std::max(e.tolerance < 1e-4 ? worst_deg : worst_N, d);
        }
    }
    WARN("largest differences: " << worst_N << " N, " << worst_deg << " deg");

    // design_v6's minimum tension, which its samples put at 0.170 N: the march with RK4
    // at dt = 0.5 ms, started on the orbit and its extremes located on the RK4 steps,
    // sees what the orbit method sees.
    Params fine = from(v6);
    fine.dt = 5e-4;
    kite::OrbitSeed seed;
    Params tight = from(v6);
    tight.ode_rtol = tight.ode_atol = 1e-11;
    tight.orbit_rtol = 1e-12;
    REQUIRE(kite::simulate(tight, Method::orbit, nullptr, nullptr, &seed).status == Status::converged);
    const Result march = kite::simulate(fine, Method::converged, nullptr, &seed, nullptr);
    const Result orbit = kite::simulate(from(v6), Method::orbit);
    REQUIRE(march.status == Status::converged);
    CHECK(metric(march, "tension_min_N") == Approx(metric(orbit, "tension_min_N")).margin(1e-3));
    CHECK(metric(march, "tension_max_N") == Approx(metric(orbit, "tension_max_N")).margin(1e-3));
    CHECK(metric(orbit, "tension_min_N") < 0.1425);
    for (const char* name : {"arm_angle_max_deg", "arm_angle_min_deg", "alpha_eff_max_deg", "alpha_eff_min_deg"}) {
        INFO(name << ": march " << metric(march, name) << ", orbit " << metric(orbit, name));
        CHECK(metric(march, name) == Approx(metric(orbit, name)).margin(1e-5));
    }
}

TEST_CASE("The reported cycle's extremes from its logged steps are those of the cycle sampled as it runs") {
    // Without a trace the orbit method samples the reported cycle afterwards, from the log
    // of its steps; with a trace it runs that cycle again, sampling inside each step as it
    // goes. The two must agree to the last bit, with either integrator.
    const std::vector<std::vector<const char*>> designs{
        {},
        {"WLOAD=120.605", "WCTR=243.466", "alpha_asc=41.6456", "alpha_dsc=-58.2427", "theta_asc=-1.66157",
         "theta_dsc=0.344305", "tAOA=0.768943"},
        {"V0=7", "WLOAD=40", "AK=15", "WK=33"},
        {"integrator=1"},
    };
    for (const auto& sets : designs) {
        INFO(label(sets));
        const Params p = from(sets);
        std::vector<kite::TraceRow> trace;
        const Result logged = kite::simulate(p, Method::orbit);
        const Result live = kite::simulate(p, Method::orbit, &trace);
        REQUIRE(logged.status == Status::converged);
        REQUIRE(live.status == Status::converged);
        for (const char* name : {"cp", "tension_max_N", "tension_min_N", "arm_angle_max_deg", "arm_angle_min_deg",
                                 "alpha_eff_max_deg", "alpha_eff_min_deg", "kite_speed_max_mps",
                                 "relative_wind_max_mps", "lift_to_drag_max", "lift_to_drag_min"}) {
            INFO(name << ": from the log " << metric(logged, name) << ", run again " << metric(live, name));
            CHECK(metric(logged, name) == metric(live, name));
        }
        // The cycle run again costs a cycle's right-hand sides more than its samples.
        CHECK(metric(logged, "rhs_evaluations") < metric(live, "rhs_evaluations"));
    }
}

TEST_CASE("The orbit method's multiplier matches the contraction seen by marching") {
    // Marching estimates the slowest multiplier from the ratio of successive section
    // distances; Newton's Jacobian gives it directly. About 0.87 for the baseline
    // (docs/methods.md: the flywheel's slow mode).
    const Params p = with({});
    const Result march = kite::simulate(p, Method::converged);
    const Result orbit = kite::simulate(p, Method::orbit);
    REQUIRE(march.status == Status::converged);
    REQUIRE(orbit.status == Status::converged);
    CHECK(metric(orbit, "orbit_multiplier") == Approx(metric(march, "orbit_multiplier")).margin(0.02));
    CHECK(metric(orbit, "orbit_multiplier") == Approx(0.87).margin(0.03));
}

TEST_CASE("Either integrator serves either method") {
    const Result rk4_march = kite::simulate(with({}), Method::converged);
    const Result dp_march = kite::simulate(with({"integrator=2"}), Method::converged);
    const Result rk4_orbit = kite::simulate(with({"integrator=1"}), Method::orbit);
    const Result dp_orbit = kite::simulate(with({}), Method::orbit);
    for (const Result* r : {&rk4_march, &dp_march, &rk4_orbit, &dp_orbit}) REQUIRE(r->status == Status::converged);
    for (const char* name : {"cp", "period_s", "flywheel_mean_radps"}) {
        INFO(name);
        CHECK(rel(metric(dp_march, name), metric(rk4_march, name)) <= 1e-6);
        CHECK(rel(metric(rk4_orbit, name), metric(rk4_march, name)) <= 1e-8);  // same integrator, same orbit
        CHECK(rel(metric(dp_orbit, name), metric(rk4_march, name)) <= 1e-6);
    }
    CHECK(kite::integrator_for(with({}), Method::orbit) == kite::IntegratorKind::dopri5);
    CHECK(kite::integrator_for(with({}), Method::converged) == kite::IntegratorKind::rk4);
    CHECK(kite::integrator_for(with({"integrator=2"}), Method::paper) == kite::IntegratorKind::dopri5);
    CHECK(kite::parse_integrator("dopri5") == kite::IntegratorKind::dopri5);
    CHECK(!kite::parse_integrator("euler").has_value());
}

TEST_CASE("A fixed step that blows up is reported as solver_failed and not as the kite reaching the ground") {
    // A design of the property test's random draw: dense air (rho = 6.4 kg/m^3) and a kite
    // released at V2A0 = -64 m/s make the kite's equation stiff. RK4 at dt = 2 ms blows up
    // in its second step (the tether angle to 5e33 deg), which read as the kite reaching
    // the ground; at dt = 0.5 ms it converges, on the orbit the adaptive integrator finds.
    const std::vector<const char*> stiff{"CD0=0.1334059940666725",    "Lt=515.3483096785816",
                                         "V0=4.447371760494363",      "z0=5.308902550893432",
                                         "rho=6.374769729773741",     "g=7.26861031694364",
                                         "RD=2.8033194680716256",     "WBA=174.32004000670588",
                                         "theta_K0=-0.2979300790456725", "IAD=343.74981017434163",
                                         "RFG=9.926457607955168",     "alpha_asc=6.101372971721787",
                                         "theta_asc=-5.520548485669668", "V2A0=-63.87042646749213"};
    for (const Method method : {Method::paper, Method::converged}) {
        const Result r = kite::simulate(from(stiff), method);
        INFO(kite::method_name(method) << ": " << r.message);
        CHECK(r.status == Status::solver_failed);
        CHECK_THAT(r.message, Catch::Contains("diverged") && Catch::Contains("smaller dt"));
        CHECK_FALSE(r.metrics.get("cp").has_value());
    }
    std::vector<const char*> fine = stiff;
    fine.push_back("dt=5e-4");
    const Result march = kite::simulate(from(fine), Method::converged);
    const Result orbit = kite::simulate(from(stiff), Method::orbit);
    INFO("converged at dt = 0.5 ms: " << march.message << "; orbit: " << orbit.message);
    REQUIRE(march.status == Status::converged);
    REQUIRE(orbit.status == Status::converged);
    check_agree(orbit, march, {"cp", "period_s", "flywheel_mean_radps"}, 1e-6);
}

TEST_CASE("The adaptive integrator's accuracy follows its tolerance") {
    // The converged march with dopri5 at three tolerances against fixed-step RK4 at dt =
    // 1 ms (itself accurate to about 1e-11 in cp, test_simulate): the error shrinks with
    // the tolerance and meets 1e-6 at the default.
    const double ref = metric(kite::simulate(with({"dt=0.001", "orbit_rtol=1e-11"}), Method::converged), "cp");
    double err[3];
    const char* tols[][2] = {{"ode_rtol=1e-4", "ode_atol=1e-4"}, {"ode_rtol=1e-6", "ode_atol=1e-6"},
                             {"ode_rtol=1e-8", "ode_atol=1e-8"}};
    for (int i = 0; i < 3; ++i) {
        const Result r = kite::simulate(with({tols[i][0], tols[i][1]}), Method::orbit);
        REQUIRE(r.status == Status::converged);
        err[i] = rel(metric(r, "cp"), ref);
    }
    INFO("errors " << err[0] << " " << err[1] << " " << err[2]);
    CHECK(err[0] < 1e-4);
    CHECK(err[1] < 1e-7);
    CHECK(err[2] < 1e-8);
}

TEST_CASE("Warm starts do not change the answer, and runs are deterministic") {
    const Params base = with({});
    const Result cold = kite::simulate(base, Method::orbit);
    REQUIRE(cold.status == Status::converged);

    SECTION("seeded from a neighbouring design") {
        OrbitSeed seed;
        REQUIRE(kite::simulate(with({"WLOAD=84"}), Method::orbit, nullptr, nullptr, &seed).status ==
                Status::converged);
        REQUIRE(seed.valid());
        OrbitSeed out1, out2;
        const Result warm1 = kite::simulate(base, Method::orbit, nullptr, &seed, &out1);
        const Result warm2 = kite::simulate(base, Method::orbit, nullptr, &seed, &out2);
        REQUIRE(warm1.status == Status::converged);
        CHECK(metric(warm1, "simulated_s") < 0.75 * metric(cold, "simulated_s"));
        for (const char* name : {"cp", "period_s", "flywheel_mean_radps", "tension_max_N", "arm_angle_max_deg"}) {
            INFO(name);
            CHECK(rel(metric(warm1, name), metric(cold, name)) <= 1e-6);
        }
        // The same inputs give bit-identical results and seeds.
        CHECK(warm1.metrics.items() == warm2.metrics.items());
        CHECK(out1.to_array() == out2.to_array());
        // A seed also starts the time-marching method, with the same answer.
        const Result march_cold = kite::simulate(base, Method::converged);
        const Result march_warm = kite::simulate(base, Method::converged, nullptr, &seed, nullptr);
        REQUIRE(march_warm.status == Status::converged);
        CHECK(rel(metric(march_warm, "cp"), metric(march_cold, "cp")) <= 1e-8);
        CHECK(metric(march_warm, "simulated_s") < metric(march_cold, "simulated_s"));
    }
    SECTION("a load sweep passing each point's seed to the next") {
        OrbitSeed seed;
        for (const char* w : {"WLOAD=60", "WLOAD=70", "WLOAD=80", "WLOAD=90", "WLOAD=100"}) {
            INFO(w);
            const Params p = with({w});
            OrbitSeed next;
            const Result warm = kite::simulate(p, Method::orbit, nullptr, seed.valid() ? &seed : nullptr, &next);
            const Result c = kite::simulate(p, Method::orbit);
            REQUIRE(warm.status == Status::converged);
            REQUIRE(c.status == Status::converged);
            CHECK(rel(metric(warm, "cp"), metric(c, "cp")) <= 1e-6);
            CHECK(rel(metric(warm, "period_s"), metric(c, "period_s")) <= 1e-6);
            seed = next;
        }
    }
    SECTION("a seed far from the orbit falls back to a cold start") {
        OrbitSeed bad;
        bad.z = {0.5, 0.3, -20.0, 500.0, 0.25, 20 * kite::deg};
        bad.period = 1.0;
        const Result r = kite::simulate(base, Method::orbit, nullptr, &bad, nullptr);
        REQUIRE(r.status == Status::converged);
        CHECK(rel(metric(r, "cp"), metric(cold, "cp")) <= 1e-6);
    }
    SECTION("a seed is a few doubles, round-tripped exactly") {
        OrbitSeed seed;
        REQUIRE(kite::simulate(base, Method::orbit, nullptr, nullptr, &seed).status == Status::converged);
        const auto a = seed.to_array();
        CHECK(OrbitSeed::from_array(a).to_array() == a);
        CHECK(seed.period == Approx(metric(cold, "period_s")).epsilon(1e-9));
        auto broken = a;
        broken[0] = std::numeric_limits<double>::quiet_NaN();
        CHECK_THROWS_AS(OrbitSeed::from_array(broken), std::invalid_argument);
        CHECK(!OrbitSeed{}.valid());
    }
}

TEST_CASE("predict_seed extrapolates the orbits along a chain, and estimates its error from three") {
    // Seeds whose coordinates are polynomials in the chain's parameter x.
    const auto seed_at = [](double x, double curvature) {
        OrbitSeed s;
        s.z = {0.1 * x, 1.0 + 0.02 * x + curvature * x * x, -3.0 + x, 2.0 * x, 0.25, 0.3};
        s.period = 3.0 + 0.01 * x;
        s.jacobian.fill(x);
        return s;
    };
    const std::array<double, 3> at{1.0, 2.0, 4.0};  // unevenly spaced
    SECTION("from three seeds: quadratic, exact on a quadratic, with the distance to the linear as its error") {
        const double c = 0.003;
        const std::array<OrbitSeed, 3> earlier{seed_at(at[0], c), seed_at(at[1], c), seed_at(at[2], c)};
        const OrbitSeed p = kite::predict_seed(earlier, at, 5.0);
        const OrbitSeed truth = seed_at(5.0, c);
        for (std::size_t i = 0; i < 4; ++i) CHECK(p.z[i] == Approx(truth.z[i]).epsilon(1e-12));
        CHECK(p.period == Approx(truth.period).epsilon(1e-12));
        // The shift's coordinates are the same in every seed (a shift that is over): kept to the bit.
        CHECK(p.z[4] == 0.25);
        CHECK(p.z[5] == 0.3);
        CHECK(p.jacobian == earlier[2].jacobian);  // the newest one's
        // The linear extrapolation from x = 2 and 4 misses the curvature by c (5-2)(5-4) = 3c,
        // in phi's coordinate (scaled by its magnitude, about 1.2).
        const double linear_miss = 3.0 * c / std::max(std::abs(earlier[2].z[1]), 1.0);
        CHECK(p.predicted_error == Approx(linear_miss).epsilon(1e-9));
    }
    SECTION("from two seeds: linear, its error unknown") {
        const std::array<OrbitSeed, 2> earlier{seed_at(at[1], 0.0), seed_at(at[2], 0.0)};
        const std::array<double, 2> where{at[1], at[2]};
        const OrbitSeed p = kite::predict_seed(earlier, where, 7.0);
        const OrbitSeed truth = seed_at(7.0, 0.0);
        for (std::size_t i = 0; i < 4; ++i) CHECK(p.z[i] == Approx(truth.z[i]).epsilon(1e-12));
        CHECK(p.predicted_error < 0.0);
    }
    SECTION("one seed, or positions that do not differ: the newest seed itself") {
        const std::array<OrbitSeed, 1> one{seed_at(1.0, 0.0)};
        const std::array<double, 1> where{1.0};
        CHECK(kite::predict_seed(one, where, 2.0).to_array() == one[0].to_array());
        const std::array<OrbitSeed, 2> two{seed_at(1.0, 0.0), seed_at(2.0, 0.0)};
        const std::array<double, 2> same{2.0, 2.0};
        CHECK(kite::predict_seed(two, same, 3.0).to_array() == two[1].to_array());
        CHECK(!kite::predict_seed(std::span<const OrbitSeed>{}, std::span<const double>{}, 1.0).valid());
    }
}

TEST_CASE("A seed predicted along a load chain skips the coarse phase and gives the cold start's orbit") {
    const Params base = with({});
    const Result cold = kite::simulate(base, Method::orbit);
    REQUIRE(cold.status == Status::converged);
    // The orbits of WLOAD = 83, 82 and 81 N, the baseline's predecessors on a 1 N chain.
    std::array<OrbitSeed, 3> earlier;
    const std::array<double, 3> loads{83.0, 82.0, 81.0};
    for (std::size_t k = 0; k < 3; ++k) {
        const std::string set = "WLOAD=" + std::to_string(loads[k]);
        REQUIRE(kite::simulate(with({set.c_str()}), Method::orbit, nullptr, nullptr, &earlier[k]).status ==
                Status::converged);
    }
    const OrbitSeed predicted = kite::predict_seed(earlier, loads, 80.0);
    REQUIRE(predicted.predicted_error >= 0.0);
    CHECK(predicted.predicted_error < 2e-4);  // close enough to start at ode_rtol
    const Result from_prediction = kite::simulate(base, Method::orbit, nullptr, &predicted, nullptr);
    const Result from_neighbour = kite::simulate(base, Method::orbit, nullptr, &earlier[2], nullptr);
    REQUIRE(from_prediction.status == Status::converged);
    REQUIRE(from_neighbour.status == Status::converged);
    for (const char* name : {"cp", "period_s", "power_W", "flywheel_mean_radps"}) {
        INFO(name);
        CHECK(rel(metric(from_prediction, name), metric(cold, name)) <= 1e-8);
    }
    // Two cycles at ode_rtol and one Newton step, where the neighbour's orbit alone takes
    // the coarse phase as well.
    const auto period = kite::return_map_cost(base, earlier[2]);
    REQUIRE(period);
    CHECK(metric(from_prediction, "orbit_iterations") == 1);
    CHECK(metric(from_prediction, "rhs_evaluations") < 2.5 * static_cast<double>(*period));
    CHECK(metric(from_prediction, "rhs_evaluations") < metric(from_neighbour, "rhs_evaluations"));
}

TEST_CASE("Newton seeded across the jump of the map where the flywheel comes to rest finds the march's orbit") {
    // At AR = 5, WLOAD = 170 the flywheel stops in the idle phase and the clutch catches
    // it at rest at the arm minimum (the section's omegaF is 0). From a minimum where it
    // still turns at 6.5e-10 rad/s, the cycle starts with the clutch free and ends caught
    // at rest. With the coarse phase at 1e-3 (an experiment, not the default), Newton
    // stopped at this state on this point of studies/paper/fig12_aspect_ratio.json: its
    // cycle returned within 1e-10 of it, but only across the jump, and its cp was 2.3e-5
    // off. run_orbit now goes on from the flywheel at rest in that case. At the default
    // settings this seed does not meet the orbit tolerance by itself, so this checks the
    // outcome (the march's orbit, the flywheel at rest in the seed it leaves), not that
    // branch of the code.
    const Params p = from({"AR=5", "WLOAD=170", "integrator=2"});
    const Result march = kite::simulate(p, Method::converged);
    REQUIRE(march.status == Status::converged);
    OrbitSeed seed;
    const Result cold = kite::simulate(p, Method::orbit, nullptr, nullptr, &seed);
    REQUIRE(cold.status == Status::converged);
    REQUIRE(seed.valid());
    CHECK(seed.z[3] == 0.0);  // the orbit's flywheel is at rest at the minimum
    check_agree(cold, march, {"cp", "period_s", "flywheel_mean_radps"}, 1e-6);
    OrbitSeed across = seed;
    across.z = {-0.5811495838, 1.281854826, 2.92538573, 6.511852843e-10, 0.1743162971, -0.3490658504};
    OrbitSeed out;
    const Result r = kite::simulate(p, Method::orbit, nullptr, &across, &out);
    INFO(r.message);
    REQUIRE(r.status == Status::converged);
    check_agree(r, march, {"cp", "period_s", "flywheel_mean_radps"}, 1e-6);
    CHECK(out.z[3] == 0.0);
}

TEST_CASE("An unstable orbit is reported as unstable_orbit, with its multiplier") {
    // Found among the random designs of test_properties: no profile drag, a low span
    // efficiency and a light, long arm. Newton's method converges on a periodic orbit whose
    // return map has a multiplier of about 2: it exists, but nothing settles on it.
    const Params p = from({"CD0=0", "e0=0.08026104351472364", "WK=40.85184074759293", "RA=3.628879926172469",
                           "RCTR=2.5249196602447825", "WBA=101.88567645365687", "IAD=296.4832667993992",
                           "RFG=0.02494500387202238", "theta0=-31.249700244415436"});
    OrbitSeed out;
    const Result r = kite::simulate(p, Method::orbit, nullptr, nullptr, &out);
    INFO(r.message);
    REQUIRE(r.status == Status::unstable_orbit);
    CHECK(!kite::is_success(r.status));
    CHECK(metric(r, "orbit_multiplier") > 1.5);
    CHECK(metric(r, "orbit_residual") <= p.orbit_rtol);  // the orbit itself was found
    CHECK_THAT(r.message, Catch::Contains("unstable") && Catch::Contains("multiplier"));
    CHECK(!r.metrics.get("cp").has_value());
    CHECK(!out.valid());  // nothing to warm-start a neighbour from
    // Marching from rest does not settle on it either.
    Params q = p;
    q.t_max = 200.0;
    CHECK(kite::simulate(q, Method::converged).status == Status::not_converged);
}

TEST_CASE("An unstable verdict of Broyden's Jacobian is checked by finite differences") {
    // The first point of kite bench's draw (seed 2010), rounded: the Jacobian that
    // Newton's Broyden updates leave behind has a spurious eigenvalue of 1.92 beside the
    // true 0.74, and taken at its word it reported the stable orbit as unstable_orbit.
    const std::vector<const char*> sets{"V0=5.29605", "WLOAD=128.042", "AK=20.7622", "WK=45.6768",
                                        "WCTR=253.309", "alpha_L0=-4.51179", "AR=4.89799"};
    const Result orbit = kite::simulate(from(sets), Method::orbit);
    const Result march = kite::simulate(from(sets), Method::converged);
    REQUIRE(march.status == Status::converged);
    REQUIRE(orbit.status == Status::converged);
    CHECK(orbit.message.empty());
    CHECK(metric(orbit, "orbit_multiplier") == Approx(0.74).margin(0.02));
    CHECK(metric(orbit, "orbit_multiplier") == Approx(metric(march, "orbit_multiplier")).margin(0.03));
    CHECK(rel(metric(orbit, "cp"), metric(march, "cp")) <= 1e-6);
}

TEST_CASE("An orbit that does not exist is reported as such, never as converged") {
    struct Case {
        std::vector<const char*> sets;
        Status expected;
    };
    const Case cases[] = {
        {{"WCTR=0"}, Status::kite_out_of_range},        // the arm stays up, the depowered kite sinks
        {{"WLOAD=1000"}, Status::no_oscillation},       // the load holds the arm at its lowest point
        // Held for good mid-stroke after about a minute. Newton's trial cycles from the
        // first minimum fall into that hold (each cut off at 3 periods); the fallback
        // march then ends as `converged` does.
        {{"V0=5.2885032785870418", "WLOAD=255.53602088001611", "WCTR=356.21590056244179", "AK=19.58426637948326",
          "WK=43.085386034863177", "alpha_asc=34.922038499835246", "alpha_dsc=-36.162327267087633",
          "theta_asc=-22.868484385837348", "theta_dsc=24.807684668699117", "tAOA=0.26761025802293786"},
         Status::no_oscillation},
        {{"WK=5000"}, Status::arm_out_of_range},        // too heavy to fly
        {{"t_max=12"}, Status::not_converged},          // not even one Newton iteration fits
        {{"orbit_max_iter=1", "t_max=40"}, Status::not_converged},  // Newton gives up, marching runs out of time
    };
    for (const auto& c : cases) {
        INFO(label(c.sets));
        OrbitSeed out;
        out.period = 1.0;
        const Result r = kite::simulate(from(c.sets), Method::orbit, nullptr, nullptr, &out);
        CHECK(r.status == c.expected);
        CHECK(!kite::is_success(r.status));
        CHECK(!r.message.empty());
        CHECK(!r.metrics.get("cp").has_value());
        CHECK(!r.metrics.get("power_W").has_value());
        CHECK(r.metrics.get("simulated_s").has_value());
        CHECK(!out.valid());  // no seed from a failed run
    }
}

TEST_CASE("The orbit method's trace is one whole cycle from an arm minimum") {
    std::vector<kite::TraceRow> trace;
    const Result r = kite::simulate(with({}), Method::orbit, &trace);
    REQUIRE(r.status == Status::converged);
    REQUIRE(trace.size() > 50);
    CHECK(trace.back().t - trace.front().t == Approx(metric(r, "period_s")).epsilon(1e-12));
    CHECK(std::abs(trace.front().omega) < 1e-9);
    CHECK(std::abs(trace.back().omega) < 1e-9);
    double ploaddt = 0.0;
    for (std::size_t i = 1; i < trace.size(); ++i)
        ploaddt += 0.5 * (trace[i].PLOAD + trace[i - 1].PLOAD) * (trace[i].t - trace[i - 1].t);
    // The trapezoid rule on the adaptive steps is coarse; the metric is the exact integral.
    CHECK(ploaddt / metric(r, "period_s") == Approx(metric(r, "power_W")).epsilon(1e-3));
}

TEST_CASE("Methods and integrators are known by name") {
    CHECK(kite::parse_method("orbit") == Method::orbit);
    CHECK(kite::method_name(Method::orbit) == "orbit");
    CHECK(kite::method_list() == "paper, converged, orbit, transient");
    CHECK(kite::parse_method("transient") == Method::transient);
    CHECK(kite::is_success(Status::recovered));
    CHECK(!kite::is_success(Status::not_recovered));
    CHECK(!kite::parse_method("newton").has_value());
    CHECK(kite::status_name(Status::unstable_orbit) == "unstable_orbit");
    CHECK(!kite::is_success(Status::unstable_orbit));
}

namespace {

struct Run {
    int status;
    std::string out, err;
};

// Runs `kite ARGS` in the system's temporary directory, capturing stdout and stderr.
Run kite_cli(const std::string& args, const std::string& tag) {
    const std::string dir = std::filesystem::temp_directory_path().string();
    const std::string stem = dir + "/kite_orbit_" + tag + "_" + std::to_string(::getpid());
    const std::string cmd = "'" KITE_EXE "' " + args + " > '" + stem + ".out' 2> '" + stem + ".err'";
    const int raw = std::system(cmd.c_str());
    const auto slurp = [](const std::string& p) {
        std::ifstream in(p);
        std::stringstream s;
        s << in.rdbuf();
        return s.str();
    };
    Run r{WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, slurp(stem + ".out"), slurp(stem + ".err")};
    std::filesystem::remove(stem + ".out");
    std::filesystem::remove(stem + ".err");
    return r;
}

}  // namespace

namespace {

// The orbit method's seed of a design: its orbit's section state.
std::array<double, OrbitSeed::kDim> orbit_state(const Params& p) {
    OrbitSeed seed;
    const Result r = kite::simulate(p, Method::orbit, nullptr, nullptr, &seed);
    INFO(r.message);
    REQUIRE(r.status == Status::converged);
    std::array<double, OrbitSeed::kDim> z{};
    std::copy_n(seed.z.begin(), OrbitSeed::kDim, z.begin());
    return z;
}

// The largest difference between two Jacobians, relative to the larger of 1 and the
// reference's largest entry.
double jacobian_difference(const std::array<double, OrbitSeed::kDim * OrbitSeed::kDim>& a,
                           const std::array<double, OrbitSeed::kDim * OrbitSeed::kDim>& b) {
    double diff = 0.0, size = 1.0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        diff = std::max(diff, std::abs(a[i] - b[i]));
        size = std::max(size, std::abs(b[i]));
    }
    return diff / size;
}

}  // namespace

TEST_CASE("The return map's Jacobian from its variational equations agrees with central differences") {
    // At a tight tolerance, so that the differences see the map and not its integration:
    // the baseline, and designs with other loads, winds, kites and shifts, at their orbits.
    for (const Params& design :
         {with({}), with({"WLOAD=120", "V0=5.4"}), with({"AK=18", "WK=39.6", "alpha_L0=-7", "AR=3.5"}),
          with({"tAOA=0.4", "theta_asc=-15", "WCTR=380"}),
          with({"wind_profile=log", "z_rough=0.2", "rho_model=isa", "site_altitude=900"})}) {
        Params p = design;
        const auto z = orbit_state(p);
        // At the default tolerances the orbit method takes it from the same equations.
        REQUIRE(kite::return_map_jacobian(p, z, kite::JacobianBy::variational).has_value());
        p.ode_rtol = p.ode_atol = 1e-10;
        const auto var = kite::return_map_jacobian(p, z, kite::JacobianBy::variational);
        const auto fd = kite::return_map_jacobian(p, z, kite::JacobianBy::central_differences, 1e-5);
        REQUIRE(var.has_value());
        REQUIRE(fd.has_value());
        const double d = jacobian_difference(*var, *fd);
        INFO("WLOAD " << p.WLOAD << " V0 " << p.V0 << ": largest difference " << d);
        CHECK(d < 1e-6);
    }
}

TEST_CASE("Variational equations that grow unstably are refused, and the orbit is still the march's") {
    // A design of the property test's random draw with a kite of 0.57 kg (g = 96.7 m/s^2):
    // V2A's damping and the arm's set steps near the edge of Dormand-Prince's stability
    // region, and there the sensitivities grew a millionfold within a cycle while the
    // state stayed smooth. Taken as they were, the Jacobian made Newton's estimated
    // distance 4e-10 where the map's own residual was 4e-6, and the orbit was 2e-6 off
    // in its period.
    const Params p = with({"AK=33.07935956225154", "e0=1.0", "Lt=428.9521454235945", "g=96.66325667947602",
                           "RCTR=1.530658886746172", "WDB=129.47318707458749", "IAD=12.755906470574853",
                           "RG=0.042071388160899115", "RFG=0.01721258273887329", "IF=1.103363178310983",
                           "theta_asc=-26.21173748526565", "tAOA=0.3645867847957683",
                           "omega0=-0.6243272774064162", "V2A0=-0.11332549018668503"});
    const auto z = orbit_state(p);
    CHECK_FALSE(kite::return_map_jacobian(p, z, kite::JacobianBy::variational).has_value());
    // With steps short enough for them, the same equations hold, and agree with the map.
    Params tight = p;
    tight.ode_rtol = tight.ode_atol = 1e-10;
    const auto var = kite::return_map_jacobian(tight, z, kite::JacobianBy::variational);
    const auto fd = kite::return_map_jacobian(tight, z, kite::JacobianBy::central_differences, 1e-5);
    REQUIRE(var.has_value());
    REQUIRE(fd.has_value());
    CHECK(jacobian_difference(*var, *fd) < 1e-6);
    Params dopri = p;
    dopri.integrator = 2;
    const Result orbit = kite::simulate(p, Method::orbit);
    const Result march = kite::simulate(dopri, Method::converged);
    REQUIRE(march.status == Status::converged);
    REQUIRE(orbit.status == Status::converged);
    check_agree(orbit, march, {"cp", "period_s", "flywheel_mean_radps"}, 1e-6);
}

TEST_CASE("kite simulate --method orbit, and the allowed methods in its messages") {
    const Run ok = kite_cli("simulate --method orbit --set WLOAD=90", "ok");
    REQUIRE(ok.status == 0);
    const auto j = nlohmann::json::parse(ok.out);
    CHECK(j["method"] == "orbit");
    CHECK(j["status"] == "converged");
    CHECK(j["metrics"]["orbit_multiplier"].get<double>() < 1.0);
    CHECK(j["parameters"]["integrator"] == 0.0);
    const Run bad = kite_cli("simulate --method newton", "bad");
    CHECK(bad.status == 2);
    CHECK_THAT(bad.err, Catch::Contains("paper, converged, orbit"));
    const Run help = kite_cli("simulate --help", "help");
    CHECK_THAT(help.out, Catch::Contains("paper|converged|orbit") && Catch::Contains("unstable_orbit"));
}

TEST_CASE("kite bench orbit prints its table and a one-line summary") {
    const Run help = kite_cli("bench --help", "bhelp");
    CHECK(help.status == 0);
    CHECK_THAT(help.out, Catch::Contains("orbit"));
    // The baseline only, with a quick reference, to keep the suite fast.
    const Run r = kite_cli("bench orbit --points 0 --reps 1 --reference-dt 0.002 --reference-rtol 1e-10 --threads 1", "bench");
    REQUIRE(r.status == 0);
    CHECK_THAT(r.out, Catch::Contains("median ms") && Catch::Contains("paper/orbit"));
    CHECK_THAT(r.out, Catch::Contains("median rhs") && Catch::Contains("ratios of median right-hand sides"));
    const auto last = r.out.substr(r.out.rfind("summary:"));
    CHECK(std::count(last.begin(), last.end(), '\n') == 1);
    CHECK_THAT(last, Catch::Contains("faster than paper") && Catch::Contains("worst relative Cp error"));
}
