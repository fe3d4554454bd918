// Power curves and annual energy: the exact integral against Weibull, Rayleigh and
// histogram distributions, the incomplete gamma function under it, the carry to the
// reference height, bad input, the optimiser's warm starts, and the optimal power curve
// (the same answers as the optimisation's continuation, every point re-simulating to its
// power, the statuses of speeds without a feasible design, the same curve on any number of
// threads).
#include <catch2/catch.hpp>

#include "kite/aep.hpp"
#include "kite/optimize.hpp"
#include "kite/power_curve.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <string>
#include <vector>

using namespace kite;
using nlohmann::ordered_json;

namespace {

constexpr double kPi = 3.14159265358979323846;

site::Curve curve_of(std::vector<double> v, std::vector<double> p) {
    site::Curve c;
    c.wind_speed = std::move(v);
    c.power = std::move(p);
    c.source = "test";
    finalize(c.params, "test");
    return c;
}

double weibull_cdf(double v, double k, double A) { return 1.0 - std::exp(-std::pow(v / A, k)); }

// The curve's power at v: linear between its points, zero outside.
double power_at(const site::Curve& c, double v) {
    if (v < c.wind_speed.front() || v > c.wind_speed.back()) return 0.0;
    for (std::size_t i = 0; i + 1 < c.wind_speed.size(); ++i)
        if (v <= c.wind_speed[i + 1])
            return c.power[i] + (c.power[i + 1] - c.power[i]) * (v - c.wind_speed[i]) / (c.wind_speed[i + 1] - c.wind_speed[i]);
    return c.power.back();
}

// The integral of P(v) f(v) over each interval of the curve by 20-point Gauss-Legendre on
// 200 sub-intervals each: independent of the partial moments the code uses.
double numerical_mean_power(const site::Curve& c, double k, double A) {
    static const double x[10] = {0.0765265211334973, 0.2277858511416451, 0.3737060887154195, 0.5108670019508271,
                                 0.6360536807265150, 0.7463319064601508, 0.8391169718222188, 0.9122344282513259,
                                 0.9639719272779138, 0.9931285991850949};
    static const double w[10] = {0.1527533871307258, 0.1491729864726037, 0.1420961093183820, 0.1316886384491766,
                                 0.1181945319615184, 0.1019301198172404, 0.0832767415767048, 0.0626720483341091,
                                 0.0406014298003869, 0.0176140071391521};
    const auto f = [&](double v) { return k / A * std::pow(v / A, k - 1.0) * std::exp(-std::pow(v / A, k)); };
    double sum = 0.0;
    for (std::size_t i = 0; i + 1 < c.wind_speed.size(); ++i) {
        const int n = 200;
        const double h = (c.wind_speed[i + 1] - c.wind_speed[i]) / n;
        for (int j = 0; j < n; ++j) {
            const double mid = c.wind_speed[i] + (j + 0.5) * h;
            for (int q = 0; q < 10; ++q)
                for (const double s : {-1.0, 1.0}) {
                    const double v = mid + s * x[q] * h / 2;
                    sum += w[q] * h / 2 * power_at(c, v) * f(v);
                }
        }
    }
    return sum;
}

std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const InputError& e) {
        return e.what();
    }
    return "(no error)";
}

}  // namespace

TEST_CASE("The regularised incomplete gamma function against its closed forms", "[site][aep]") {
    for (const double xv : {1e-6, 0.01, 0.3, 1.0, 1.7, 2.5, 4.0, 9.0, 25.0, 60.0}) {
        INFO("x = " << xv);
        CHECK(site::gamma_p(1.0, xv) == Approx(-std::expm1(-xv)).epsilon(1e-14));
        CHECK(site::gamma_p(0.5, xv) == Approx(std::erf(std::sqrt(xv))).epsilon(1e-14));
        const double p15 = std::erf(std::sqrt(xv)) - 2.0 * std::sqrt(xv / kPi) * std::exp(-xv);
        CHECK(site::gamma_p(1.5, xv) == Approx(p15).epsilon(1e-13).margin(1e-16));
        const double q15 = std::erfc(std::sqrt(xv)) + 2.0 * std::sqrt(xv / kPi) * std::exp(-xv);  // no cancellation
        CHECK(site::gamma_q(1.5, xv) == Approx(q15).epsilon(1e-13));
        CHECK(site::gamma_p(3.0, xv) + site::gamma_q(3.0, xv) == Approx(1.0).epsilon(1e-15));
    }
    CHECK(site::gamma_p(2.0, 0.0) == 0.0);
    CHECK(site::gamma_q(2.0, 0.0) == 1.0);
}

TEST_CASE("A constant-power curve's AEP is P x 8760 h x (F(last) - F(first))", "[site][aep]") {
    for (const double k : {1.3, 2.0, 3.1}) {
        const double A = 7.4, P = 1234.5;
        const site::Curve c = curve_of({3.0, 3.5, 6.0, 11.0, 25.0}, {P, P, P, P, P});
        const site::Aep aep = site::annual_energy(c, site::weibull(k, A, "test"));
        const double expected_MWh = P * 8760.0 * (weibull_cdf(25.0, k, A) - weibull_cdf(3.0, k, A)) * 1e-6;
        INFO("k = " << k);
        CHECK(aep.aep_MWh == Approx(expected_MWh).epsilon(1e-9));
        CHECK(aep.mean_power_W == Approx(expected_MWh * 1e6 / 8760.0).epsilon(1e-9));
        CHECK(aep.rated_power_W == P);
        CHECK(aep.capacity_factor == Approx(aep.mean_power_W / P).epsilon(1e-15));
        CHECK(aep.hours_below == Approx(8760.0 * weibull_cdf(3.0, k, A)).epsilon(1e-12));
        CHECK(aep.hours_above == Approx(8760.0 * (1.0 - weibull_cdf(25.0, k, A))).epsilon(1e-9));
        REQUIRE(aep.bins.size() == 4);
        double sum = 0.0, hours = aep.hours_below + aep.hours_above;
        for (const auto& b : aep.bins) {
            sum += b.energy_MWh;
            hours += b.hours;
        }
        CHECK(sum == Approx(aep.aep_MWh).epsilon(1e-14));
        CHECK(hours == Approx(8760.0).epsilon(1e-12));
    }
}

TEST_CASE("A ramp curve's AEP agrees with a numerical integral; Rayleigh is Weibull with k = 2", "[site][aep]") {
    // Cut-in at 3 m/s with no power, a cubic-looking rise, a plateau, cut-out at 20 m/s.
    const site::Curve c = curve_of({3.0, 4.0, 5.5, 7.0, 9.0, 11.0, 14.0, 20.0}, {0.0, 80.0, 300.0, 700.0, 1400.0, 2000.0, 2000.0, 1800.0});
    for (const double k : {1.5, 2.0, 2.7}) {
        const double A = 6.8;
        const site::Aep aep = site::annual_energy(c, site::weibull(k, A, "test"));
        INFO("k = " << k);
        CHECK(aep.mean_power_W == Approx(numerical_mean_power(c, k, A)).epsilon(1e-9));
    }
    const double mean = 6.0;
    const site::Aep r = site::annual_energy(c, site::rayleigh(mean, "test"));
    const site::Aep w = site::annual_energy(c, site::weibull(2.0, 2.0 * mean / std::sqrt(kPi), "test"));
    const site::Aep wm = site::annual_energy(c, site::weibull_mean(2.0, mean, "test"));
    CHECK(r.aep_MWh == Approx(w.aep_MWh).epsilon(1e-14));
    CHECK(r.aep_MWh == wm.aep_MWh);
    CHECK(site::rayleigh(mean, "test").mean() == Approx(mean).epsilon(1e-15));
    CHECK(site::parse_rayleigh("mean=6").A == site::rayleigh(6.0, "test").A);
    CHECK(site::parse_weibull("k=2,mean=6").A == site::rayleigh(6.0, "test").A);
    CHECK(site::parse_weibull("k=2.5,A=7").A == 7.0);
}

TEST_CASE("A histogram is a piecewise-constant density, integrated exactly", "[site][aep]") {
    // Frequencies in hours; two bins with a gap between them.
    const site::Distribution h = site::histogram_from_csv("lower_mps,upper_mps,frequency\n0,4,1000\n5,9,3000\n", "h.csv");
    CHECK(h.frequency[0] == Approx(0.25));
    CHECK(h.cdf(2.0) == Approx(0.125));
    CHECK(h.cdf(4.5) == Approx(0.25));
    CHECK(h.cdf(7.0) == Approx(0.625));
    // A ramp P = 100 (v - 3) on [3, 8]: the integrals by hand.
    const site::Curve c = curve_of({3.0, 8.0}, {0.0, 500.0});
    const site::Aep aep = site::annual_energy(c, h);
    // Bin 1: density 0.25/4 over [3, 4]: 0.0625 * 100 * 0.5. Bin 2: 0.75/4 over [5, 8]: 0.1875 * 100 * (25 - 4) / 2.
    const double mean_W = 0.0625 * 50.0 + 0.1875 * 100.0 * 10.5;
    CHECK(aep.mean_power_W == Approx(mean_W).epsilon(1e-14));
    // Scaled by 2: every edge doubles, the energy of a constant curve follows the CDF.
    const site::Distribution h2 = h.scaled(2.0);
    CHECK(h2.upper.back() == 18.0);
    CHECK(h2.cdf(14.0) == Approx(h.cdf(7.0)));
}

TEST_CASE("The distribution is carried to the curve's reference height through the wind profile", "[site][aep]") {
    Params p;
    finalize(p);
    Params logp = p;
    set_user(logp, "wind_profile", 1.0, "test");  // logarithmic
    set_user(logp, "z_rough", 0.1, "test");
    Params flat = p;
    set_user(flat, "wind_profile", 2.0, "test");  // uniform
    CHECK(site::carry_factor(p, p.z0) == 1.0);
    CHECK(site::carry_factor(logp, p.z0) == Approx(1.0).epsilon(1e-15));
    // Every profile is linear in V0: the factor is the ratio of the profile's speeds.
    for (const double H : {2.0, 30.0, 80.0}) {
        INFO("H = " << H);
        const double c = site::carry_factor(p, H);
        CHECK(c == Approx(std::pow(p.z0 / H, 1.0 / 7.0)).epsilon(1e-15));
        CHECK(site::carry_factor(logp, H) == Approx(std::log(p.z0 / 0.1) / std::log(H / 0.1)).epsilon(1e-14));
        CHECK(site::carry_factor(flat, H) == 1.0);
        const site::Distribution d = site::rayleigh(6.0, "test").scaled(c);
        CHECK(d.mean() == Approx(6.0 * c).epsilon(1e-14));
        CHECK(d.k == 2.0);
    }
    CHECK_THAT(error_of([&] { site::carry_factor(logp, 0.05); }), Catch::Contains("--height 0.05") && Catch::Contains("z_rough"));
}

TEST_CASE("Bad AEP input names the culprit", "[site][aep]") {
    CHECK_THAT(error_of([] { site::parse_weibull("k=0,A=6"); }), Catch::Contains("k = 0") && Catch::Contains("k > 0"));
    CHECK_THAT(error_of([] { site::parse_weibull("k=-1,mean=6"); }), Catch::Contains("k = -1"));
    CHECK_THAT(error_of([] { site::parse_weibull("k=2,A=0"); }), Catch::Contains("A = 0"));
    CHECK_THAT(error_of([] { site::parse_weibull("k=2"); }), Catch::Contains("k=K,A=A or k=K,mean=M"));
    CHECK_THAT(error_of([] { site::parse_weibull("k=2,A=6,mean=6"); }), Catch::Contains("k=K,A=A or k=K,mean=M"));
    CHECK_THAT(error_of([] { site::parse_weibull("k=2,B=6"); }), Catch::Contains("unknown key 'B'"));
    CHECK_THAT(error_of([] { site::parse_weibull("k=two,A=6"); }), Catch::Contains("'two' is not a finite number"));
    CHECK_THAT(error_of([] { site::parse_rayleigh("mean=-6"); }), Catch::Contains("mean = -6"));
    CHECK_THAT(error_of([] { site::histogram_from_csv("lower_mps,upper_mps,frequency\n", "h.csv"); }),
               Catch::Contains("h.csv") && Catch::Contains("empty"));
    CHECK_THAT(error_of([] { site::histogram_from_csv("lower_mps,upper_mps,frequency\n0,1,0\n1,2,0\n", "h.csv"); }),
               Catch::Contains("every frequency is 0"));
    CHECK_THAT(error_of([] { site::histogram_from_csv("lower_mps,upper_mps,frequency\n0,1,5\n1,2,-1\n", "h.csv"); }),
               Catch::Contains("row 2") && Catch::Contains("frequency = -1 is negative"));
    CHECK_THAT(error_of([] { site::histogram_from_csv("lower_mps,upper_mps,frequency\n0,2,5\n1,3,1\n", "h.csv"); }),
               Catch::Contains("row 2") && Catch::Contains("overlapping"));
    CHECK_THAT(error_of([] { site::histogram_from_csv("lower,upper_mps,frequency\n0,2,5\n", "h.csv"); }),
               Catch::Contains("no column 'lower_mps'"));
    CHECK_THAT(error_of([] { site::curve_from_csv("wind_speed_mps,power_W\n3,0\n5,100\n4,200\n", "c.csv"); }),
               Catch::Contains("c.csv") && Catch::Contains("do not increase") && Catch::Contains("4 m/s follows 5 m/s"));
    CHECK_THAT(error_of([] { site::curve_from_csv("wind_speed_mps,power_W\n3,0\n5,-100\n", "c.csv"); }),
               Catch::Contains("the power at 5 m/s is -100"));
    CHECK_THAT(error_of([] { site::curve_from_csv("wind_speed_mps,power_W\n3,0\n", "c.csv"); }),
               Catch::Contains("at least 2"));
    CHECK_THAT(error_of([] { site::curve_from_grid(nlohmann::json::parse(R"({"points": 3})"), "g.json"); }),
               Catch::Contains("not a result grid"));
}

TEST_CASE("A grid's curve: valid points, zero power between cut-in and cut-out where none is feasible", "[site][aep]") {
    const auto g = nlohmann::json::parse(R"({"power_curve": {}, "points": [
        {"parameters": {"V0": 2}, "status": "no_oscillation", "metrics": {}},
        {"parameters": {"V0": 3}, "status": "converged", "metrics": {"power_W": 100, "power_electrical_W": 60}},
        {"parameters": {"V0": 4}, "status": "infeasible", "metrics": {}},
        {"parameters": {"V0": 5}, "status": "converged", "metrics": {"power_W": 500, "power_electrical_W": 300}},
        {"parameters": {"V0": 6}, "status": "infeasible", "metrics": {}}]})");
    const site::Curve c = site::curve_from_grid(g, "g.json");
    CHECK(c.power_kind == "electrical");
    CHECK(c.wind_speed == std::vector<double>{3, 4, 5});
    CHECK(c.power == std::vector<double>{60, 0, 300});
    const auto bad = nlohmann::json::parse(R"({"points": [
        {"parameters": {"V0": 3}, "status": "converged", "metrics": {"power_W": 100}},
        {"parameters": {"V0": 3}, "status": "converged", "metrics": {"power_W": 200}}]})");
    CHECK_THAT(error_of([&] { site::curve_from_grid(bad, "g.json"); }),
               Catch::Contains("points[1]") && Catch::Contains("do not increase"));
}

namespace {

// A small constrained curve: below cut-in (no oscillation at 2 m/s), two feasible speeds,
// and one where even the lightest load overloads the tether (8 m/s).
const char* kSmallCurve = R"({"name": "small", "base": {"dt": 0.008},
  "wind_speeds": [2, 5, 6, 8], "efficiency": 0.6,
  "variables": [{"name": "WLOAD", "lower": 20, "upper": 250, "start": 80}],
  "constraints": ["tension_max_N <= 1900"],
  "local": {"algorithm": "LN_BOBYQA", "max_evaluations": 30, "xtol": 1e-4, "initial_step": 0.05}})";

site::PowerCurveStudy curve_study(const std::string& text) {
    return site::parse_power_curve_study(ordered_json::parse(text), "curve.json", KITE_SOURCE_DIR "/studies/optimize");
}

}  // namespace

TEST_CASE("A one-variable power curve gives the optimisation continuation's answers", "[site][power_curve]") {
    // studies/optimize/power_curve.json as a power-curve study: the same variable, objective,
    // local phase and speeds, ascending from the first as the continuation does.
    const opt::Study cont = opt::load_study(KITE_SOURCE_DIR "/studies/optimize/power_curve.json");
    const std::vector<opt::StepOutcome> steps = opt::run_continuation(cont);
    ordered_json j = cont.source;
    j.erase("continuation");
    j["name"] = "power_curve";
    j["wind_speeds"] = cont.source["continuation"]["values"];
    j["start_speed"] = 4;
    j["efficiency"] = 1;
    for (const bool warm : {false, true}) {
        j["warm_start"] = warm;
        const site::PowerCurveStudy pc = curve_study(j.dump());
        const site::PowerCurve curve = site::run_power_curve(pc);
        REQUIRE(curve.speeds.size() == steps.size());
        double cold_rhs = 0.0, warm_rhs = 0.0;
        for (std::size_t i = 0; i < steps.size(); ++i) {
            INFO("warm " << warm << ", V0 = " << steps[i].value);
            REQUIRE(steps[i].outcome.best);
            REQUIRE(curve.speeds[i].outcome.best);
            const auto& a = steps[i].outcome.history[*steps[i].outcome.best];
            const auto& b = curve.speeds[i].outcome.history[*curve.speeds[i].outcome.best];
            CHECK(b.params.V0 == a.params.V0);
            if (!warm) {  // the same evaluations, to the bit
                CHECK(b.x == a.x);
                CHECK(*b.metrics.get("power_W") == *a.metrics.get("power_W"));
            }
            CHECK(*b.metrics.get("cp") == Approx(*a.metrics.get("cp")).epsilon(1e-6));
            CHECK(*b.metrics.get("power_W") == Approx(*a.metrics.get("power_W")).epsilon(1e-6));
            CHECK(b.x[0] == Approx(a.x[0]).epsilon(1e-5));
            for (const auto& e : steps[i].outcome.history) cold_rhs += *e.metrics.get("rhs_evaluations");
            for (const auto& e : curve.speeds[i].outcome.history) warm_rhs += *e.metrics.get("rhs_evaluations");
            if (warm && i > 0) CHECK(curve.speeds[i].warm);
        }
        if (warm) CHECK(warm_rhs < 0.8 * cold_rhs);  // the orbits' warm starts save work
        CHECK(curve.cut_in == 4.0);
        CHECK(curve.cut_out == 10.0);
    }
}

TEST_CASE("Every power-curve point re-simulates to its power; infeasible speeds say why", "[site][power_curve]") {
    const site::PowerCurveStudy pc = curve_study(kSmallCurve);
    CHECK(pc.optimisation.warm_start);
    CHECK(pc.optimisation.objective == "power_W");
    CHECK(pc.start == 2);  // 6 m/s, the base's V0
    const site::PowerCurve curve = site::run_power_curve(pc);
    REQUIRE(curve.cut_in == 5.0);
    REQUIRE(curve.cut_out == 6.0);
    const auto doc = site::power_curve_json(pc, curve);
    REQUIRE(doc["points"].size() == 4);
    for (std::size_t i = 1; i <= 2; ++i) {
        const auto& pt = doc["points"][i];
        INFO("V0 = " << pt["parameters"]["V0"]);
        REQUIRE(pt["status"] == "converged");
        Params p;
        apply_json(p, nlohmann::json::parse(pt["parameters"].dump()), "point");
        finalize(p);
        const Result r = simulate(p, Method::orbit);  // cold
        REQUIRE(r.status == Status::converged);
        const double power = pt["metrics"]["power_W"].get<double>();
        CHECK(*r.metrics.get("power_W") == Approx(power).epsilon(1e-6));
        CHECK(pt["metrics"]["power_electrical_W"].get<double>() == Approx(0.6 * power).epsilon(1e-15));
        CHECK(*r.metrics.get("tension_max_N") <= 1900.0 * (1 + 1e-6));
    }
    CHECK(doc["points"][0]["status"] == "no_oscillation");
    CHECK_THAT(doc["points"][0]["message"].get<std::string>(), Catch::StartsWith("below cut-in (5 m/s)"));
    CHECK(doc["points"][3]["status"] == "infeasible");
    CHECK_THAT(doc["points"][3]["message"].get<std::string>(),
               Catch::StartsWith("above cut-out (6 m/s)") && Catch::Contains("tension_max_N = ") &&
                   Catch::Contains("against tension_max_N <= 1900"));
    CHECK(doc["power_curve"]["cut_in_mps"] == 5.0);
    CHECK(doc["power_curve"]["cut_out_mps"] == 6.0);
    CHECK(doc["power_curve"]["efficiency"] == 0.6);
    CHECK(doc["summary"]["converged"] == 2);
    CHECK(doc["summary"]["failed"] == 2);
    const std::string csv = site::power_curve_csv(pc, curve);
    CHECK(csv.rfind("index,V0,WLOAD,status,power_W,cp,", 0) == 0);
    CHECK(csv.find(",rhs_evaluations,power_electrical_W,message\n") != std::string::npos);
    // The same curve on one thread as on two.
    site::PowerCurveOptions one;
    one.threads = 1;
    const site::PowerCurve serial = site::run_power_curve(pc, one);
    CHECK(site::power_curve_csv(pc, serial) == csv);
}

TEST_CASE("Bad power-curve studies name the key", "[site][power_curve]") {
    const std::string ok = kSmallCurve;
    const auto with = [&](const std::string& from, const std::string& to) {
        std::string t = ok;
        const auto at = t.find(from);
        REQUIRE(at != std::string::npos);
        return t.replace(at, from.size(), to);
    };
    const auto err = [&](const std::string& text) { return error_of([&] { curve_study(text); }); };
    CHECK_THAT(err(with("[2, 5, 6, 8]", "[2, 6, 5]")), Catch::Contains("wind_speeds[2]") && Catch::Contains("increase"));
    CHECK_THAT(err(with("[2, 5, 6, 8]", "[2, 50]")), Catch::Contains("wind_speeds[1]") && Catch::Contains("50"));
    CHECK_THAT(err(with("[2, 5, 6, 8]", R"({"from": 3, "to": 9})")), Catch::Contains("\"step\""));
    CHECK(curve_study(with("[2, 5, 6, 8]", R"({"from": 3, "to": 4, "step": 0.5})")).wind_speeds ==
          std::vector<double>{3.0, 3.5, 4.0});
    CHECK(curve_study(with("[2, 5, 6, 8]", R"({"from": 3, "to": 4, "count": 3})")).wind_speeds ==
          std::vector<double>{3.0, 3.5, 4.0});
    CHECK_THAT(err(with("\"efficiency\": 0.6", "\"efficiency\": 1.2")), Catch::Contains("efficiency") && Catch::Contains("1.2"));
    CHECK_THAT(err(with("\"efficiency\": 0.6,", "")), Catch::Contains("efficiency") && Catch::Contains("missing"));
    CHECK_THAT(err(with("\"efficiency\"", "\"efficency\"")), Catch::Contains("efficency") && Catch::Contains("efficiency"));
    CHECK_THAT(err(with(R"("name": "WLOAD", "lower": 20, "upper": 250, "start": 80)", R"("name": "V0", "lower": 4, "upper": 8)")), Catch::Contains("V0") && Catch::Contains("wind speed"));
    CHECK_THAT(err(with("\"efficiency\": 0.6", "\"efficiency\": 0.6, \"start_speed\": 7")),
               Catch::Contains("start_speed") && Catch::Contains("not one of the wind speeds"));
    CHECK_THAT(err(with("\"efficiency\": 0.6", "\"efficiency\": 0.6, \"continuation\": {}")),
               Catch::Contains("continuation"));
}

TEST_CASE("Warm starts in an optimisation: the same optimum for less work, the same on any number of threads",
          "[site][optimize]") {
    const char* text = R"({"base": {"V0": 7},
        "variables": [{"name": "WLOAD", "lower": 40, "upper": 250}, {"name": "WCTR", "lower": 100, "upper": 500}],
        "objective": "power_W", "constraints": ["tension_max_N <= 4000"],
        "local": {"algorithm": "LN_COBYLA", "max_evaluations": 60, "xtol": 1e-4, "initial_step": 0.05},
        "starts": 2, "seed": 3 WARM})";
    const auto study = [&](const std::string& warm) {
        std::string t = text;
        t.replace(t.find(" WARM"), 5, warm);
        return opt::parse_study(ordered_json::parse(t), "test.json");
    };
    const opt::Study cold = study(""), warm = study(R"(, "warm_start": true)");
    CHECK_FALSE(cold.warm_start);
    CHECK(warm.warm_start);
    const opt::Outcome a = opt::optimize(cold), b = opt::optimize(warm);
    REQUIRE(a.best);
    REQUIRE(b.best);
    double rhs_a = 0.0, rhs_b = 0.0;
    int warmed = 0;
    for (const auto& e : a.history) {
        rhs_a += *e.metrics.get("rhs_evaluations");
        CHECK_FALSE(e.warm);
    }
    for (const auto& e : b.history) {
        rhs_b += *e.metrics.get("rhs_evaluations");
        warmed += e.warm ? 1 : 0;
        if (e.succeeded) CHECK(e.seed.valid());
    }
    CHECK(warmed >= static_cast<int>(b.history.size()) - 2);  // all but each start's first
    CHECK(rhs_b < 0.8 * rhs_a);
    CHECK(*b.history[*b.best].objective == Approx(*a.history[*a.best].objective).epsilon(1e-4));
    opt::RunOptions one;
    one.threads = 1;
    const opt::Outcome c = opt::optimize(warm, one);
    REQUIRE(c.history.size() == b.history.size());
    for (std::size_t i = 0; i < c.history.size(); ++i) CHECK(c.history[i].metrics.items() == b.history[i].metrics.items());
}

TEST_CASE("The shipped site study: four variables, real-hardware constraints, 0.5 m/s steps", "[site][power_curve]") {
    const site::PowerCurveStudy pc = site::load_power_curve_study(KITE_SOURCE_DIR "/studies/site/site_power_curve.json");
    CHECK(pc.name.find("power_curve") != std::string::npos);
    CHECK(pc.optimisation.variables.size() == 4);
    CHECK(pc.optimisation.constraints.size() == 6);
    CHECK(pc.efficiency == 0.6);
    REQUIRE(pc.wind_speeds.size() >= 20);
    for (std::size_t i = 1; i < pc.wind_speeds.size(); ++i) CHECK(pc.wind_speeds[i] - pc.wind_speeds[i - 1] == 0.5);
    CHECK(pc.wind_speeds[pc.start] == 9.0);
    CHECK(pc.optimisation.warm_start);
}
