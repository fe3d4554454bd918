// Transients: the wind's shapes and records, rainflow counting, and the march from the
// orbit through a gust until the orbit is regained.
#include "design_support.hpp"
#include "support.hpp"

#include "kite/params.hpp"
#include "kite/simulate.hpp"
#include "kite/transient.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <fstream>
#include <map>
#include <numbers>

using kite::Method;
using kite::Params;
using kite::Result;
using kite::Status;
using kite::TransientResult;
using kite::WindHistory;
using kite_test::metric;
using kite_test::with;

namespace {

double tmetric(const TransientResult& r, const char* name) {
    const auto v = r.metrics.get(name);
    INFO("transient metric " << name);
    REQUIRE(v.has_value());
    return *v;
}

std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const kite::InputError& e) {
        return e.what();
    }
    return "(no error)";
}

}  // namespace

TEST_CASE("Gust shapes: one-minus-cos, the extreme operating gust and a step") {
    const double T = 10.0, S = 5.0, A = 2.0, V0 = 6.0;
    const auto cosine = WindHistory::gust(V0, kite::GustShape::one_minus_cos, A, T, S);
    CHECK(cosine.at(0.0) == V0);
    CHECK(cosine.at(S) == V0);
    CHECK(cosine.at(S + T / 2) == Approx(V0 + A).epsilon(1e-15));
    CHECK(cosine.at(S + T / 4) == Approx(V0 + A / 2).epsilon(1e-15));
    CHECK(cosine.at(S + T + 1.0) == V0);
    CHECK(cosine.next_boundary(0.0) == S);
    CHECK(cosine.next_boundary(S + 1.0) == S + T);
    CHECK(std::isinf(cosine.next_boundary(S + T)));
    CHECK(cosine.settled_at() == S + T);
    CHECK(cosine.disturbance_start() == S);
    CHECK(cosine.final_speed() == V0);

    // IEC 61400-1's extreme operating gust: a dip, a rise of 0.74 A at the middle, a dip.
    const auto eog = WindHistory::gust(V0, kite::GustShape::eog, A, T, S);
    CHECK(eog.at(S + T / 2) == Approx(V0 + 0.74 * A).epsilon(1e-15));
    const double tau = T / 6;  // sin(3 pi tau / T) = 1
    CHECK(eog.at(S + tau) == Approx(V0 - 0.37 * A * (1.0 - std::cos(2.0 * std::numbers::pi * tau / T))).epsilon(1e-15));
    CHECK(eog.at(S + tau) < V0);

    const auto step = WindHistory::gust(V0, kite::GustShape::step, 1.0, T, S);
    CHECK(step.at(S, false) == V0);
    CHECK(step.at(S, true) == V0 + 1.0);
    CHECK(step.jump_time() == S);
    CHECK(step.final_speed() == V0 + 1.0);

    // No amplitude: no gust at all.
    const auto none = WindHistory::gust(V0, kite::GustShape::one_minus_cos, 0.0, T, S);
    CHECK(none.settled_at() == 0.0);
    CHECK(std::isinf(none.next_boundary(0.0)));
}

TEST_CASE("A wind record is linear between its rows and held after the last; bad records are refused") {
    const auto w = WindHistory::table({0.0, 10.0, 20.0}, {6.0, 8.0, 7.0}, "w.csv");
    CHECK(w.at(5.0) == Approx(7.0));
    CHECK(w.at(15.0) == Approx(7.5));
    CHECK(w.at(25.0) == 7.0);
    CHECK(w.next_boundary(0.0) == 10.0);
    CHECK(w.settled_at() == 20.0);
    CHECK(w.disturbance_start() == 0.0);
    CHECK(w.final_speed() == 7.0);

    CHECK_THAT(error_of([] { WindHistory::table({0.0, 5.0, 5.0}, {6, 7, 8}, "w.csv"); }),
               Catch::Contains("w.csv: row 3") && Catch::Contains("must increase"));
    CHECK_THAT(error_of([] { WindHistory::table({0.0, 5.0}, {6, NAN}, "w.csv"); }),
               Catch::Contains("row 2") && Catch::Contains("finite"));
    CHECK_THAT(error_of([] { WindHistory::table({0.0, 5.0}, {6, -1}, "w.csv"); }), Catch::Contains(">= 0"));
    CHECK_THAT(error_of([] { WindHistory::table({}, {}, "w.csv"); }), Catch::Contains("no rows"));

    const auto dir = kite_test::scratch("wind_record");
    std::ofstream(dir / "missing.csv") << "t_s,V_mps\n0,6\n";
    CHECK_THAT(error_of([&] { WindHistory::read_csv((dir / "missing.csv").string()); }),
               Catch::Contains("missing V0_mps"));
    std::ofstream(dir / "bad.csv") << "t_s,V0_mps\n0,6\n1,fast\n";
    CHECK_THAT(error_of([&] { WindHistory::read_csv((dir / "bad.csv").string()); }),
               Catch::Contains("row 2, column V0_mps") && Catch::Contains("'fast'"));
    std::ofstream(dir / "good.csv") << "V0_mps, t_s, note\n6, 0, a\n6.5, 2, b\n\n";
    CHECK(WindHistory::read_csv((dir / "good.csv").string()).at(1.0) == Approx(6.25));
}

TEST_CASE("Rainflow counting reproduces the worked example of ASTM E1049") {
    // ASTM E1049-85, Fig. 6 and its table of rainflow counts: ranges 3 (0.5 cycles),
    // 4 (1.5), 6 (0.5), 8 (1.0) and 9 (0.5).
    const auto cycles = kite::rainflow({-2, 1, -3, 5, -1, 3, -4, 4, -2});
    std::map<double, double> counts;
    for (const auto& c : cycles) counts[c.range] += c.count;
    const std::map<double, double> expected{{3, 0.5}, {4, 1.5}, {6, 0.5}, {8, 1.0}, {9, 0.5}};
    CHECK(counts == expected);
    // The turning points drop what lies between peaks and valleys.
    CHECK(kite::turning_points({0, 1, 2, 2, 1, 0, 3}) == std::vector<double>{0, 2, 0, 3});
    // Damage-equivalent load: n cycles of range R over n equivalent cycles is R, for any m.
    const std::vector<kite::RainflowCycle> same(10, {5.0, 0.0, 1.0});
    CHECK(kite::damage_equivalent_load(same, 4.0, 10.0) == Approx(5.0));
    CHECK(kite::damage_equivalent_load(same, 4.0, 160.0) == Approx(2.5));  // (10/160)^(1/4) = 0.5
}

TEST_CASE("No gust, or a record that holds V0, leaves the orbit as it was") {
    const Params p = with({});
    const Result orbit = kite::simulate(p, Method::orbit);
    REQUIRE(orbit.status == Status::converged);
    for (const WindHistory& wind : {WindHistory::of(p), WindHistory::table({0.0, 30.0}, {6.0, 6.0}, "constant")}) {
        const TransientResult r = kite::run_transient(p, wind);
        INFO(r.message);
        REQUIRE(r.status == Status::recovered);
        CHECK(tmetric(r, "recovery_s") <= metric(orbit, "period_s") * (1.0 + 1e-9));
        CHECK(tmetric(r, "tension_max_N") == Approx(metric(orbit, "tension_max_N")).epsilon(1e-6));
        CHECK(tmetric(r, "tension_min_N") == Approx(metric(orbit, "tension_min_N")).epsilon(1e-6));
        CHECK(tmetric(r, "arm_angle_max_deg") == Approx(metric(orbit, "arm_angle_max_deg")).epsilon(1e-6));
    }
}

TEST_CASE("A 2 m/s gust over 10 s raises the peak tension well above the orbit's, and the orbit is regained") {
    const Params p = with({"gust_amplitude=2", "gust_duration=10", "gust_start=2"});
    const TransientResult r = kite::run_transient(p, WindHistory::of(p));
    INFO(r.message);
    CHECK(r.status == Status::recovered);
    const double steady = metric(r.steady, "tension_max_N");
    CHECK(tmetric(r, "tension_max_N") > 1.3 * steady);
    CHECK(tmetric(r, "V0_max_mps") <= 8.0 + 1e-12);
    CHECK(tmetric(r, "recovery_s") > 10.0);  // not before the gust is over
    CHECK(tmetric(r, "recovery_s") < p.transient_limit);
    CHECK(tmetric(r, "tension_del_N") > 0.0);
    // The same through the transient method, as a sweep evaluates it.
    const Result m = kite::simulate(p, Method::transient);
    CHECK(m.status == Status::recovered);
    CHECK(metric(m, "tension_max_N") == tmetric(r, "tension_max_N"));
    CHECK(metric(m, "recovery_s") == tmetric(r, "recovery_s"));
}

TEST_CASE("A step from 6 to 7 m/s ends on the 7 m/s orbit") {
    const Params p = with({"gust_shape=step", "gust_amplitude=1", "gust_start=1", "transient_tolerance=1e-7"});
    const TransientResult r = kite::run_transient(p, WindHistory::of(p));
    INFO(r.message);
    REQUIRE(r.status == Status::recovered);
    const Result at7 = kite::simulate(with({"V0=7"}), Method::orbit);
    REQUIRE(at7.status == Status::converged);
    for (const char* name : {"cp", "period_s", "power_W"}) {
        INFO(name);
        CHECK(metric(r.last_cycle, name) == Approx(metric(at7, name)).epsilon(1e-6));
    }
    CHECK(tmetric(r, "V0_min_mps") == 6.0);
    CHECK(tmetric(r, "V0_max_mps") == 7.0);
}

TEST_CASE("The energy over a long constant record is the orbit's power times its duration") {
    const Params p = with({});
    const Result orbit = kite::simulate(p, Method::orbit);
    const TransientResult r = kite::run_transient(p, WindHistory::constant(p.V0), 120.0);
    REQUIRE(r.status == Status::recovered);
    CHECK(tmetric(r, "duration_s") >= 120.0);
    CHECK(tmetric(r, "cycles") == std::round(tmetric(r, "duration_s") / metric(orbit, "period_s")));
    CHECK(tmetric(r, "energy_J") == Approx(metric(orbit, "power_W") * tmetric(r, "duration_s")).epsilon(1e-6));
    CHECK(tmetric(r, "mean_power_W") == Approx(metric(orbit, "power_W")).epsilon(1e-6));
}

TEST_CASE("kite transient: gusts, wind files, a trace with V0, and bad input exits 2 naming the culprit") {
    const auto dir = kite_test::scratch("transient_cli");
    auto run = kite_test::run_kite("transient --gust 1,8,2 --output out.json --trace trace.csv --quiet", dir);
    CHECK(run.status == 0);
    CHECK(run.err.empty());
    const auto j = nlohmann::json::parse(kite_test::slurp(dir / "out.json"));
    CHECK(j["status"] == "recovered");
    CHECK(j["method"] == "transient");
    CHECK(j["wind"]["gust_shape"] == "one-minus-cos");
    CHECK(j["metrics"]["tension_max_N"].get<double>() > j["steady"]["metrics"]["tension_max_N"].get<double>());
    const std::string trace = kite_test::slurp(dir / "trace.csv");
    CHECK(trace.substr(0, trace.find('\n')).find(",engaged,V0_mps") != std::string::npos);

    std::ofstream(dir / "ramp.csv") << "t_s,V0_mps\n0,6\n5,6.5\n10,6\n";
    run = kite_test::run_kite("transient --wind ramp.csv --quiet", dir);
    CHECK(run.status == 0);
    CHECK(nlohmann::json::parse(run.out)["wind"]["file"] == "ramp.csv");

    std::ofstream(dir / "back.csv") << "t_s,V0_mps\n0,6\n5,6.5\n4,6\n";
    const struct {
        const char* args;
        const char* says;
    } bad[] = {
        {"transient --gust 1,-10", "gust_duration"},
        {"transient --gust 1", "AMPLITUDE,DURATION"},
        {"transient --gust 1,10 --gust-shape cosine", "--gust-shape"},
        {"transient --gust 1,10 --duration -5", "--duration"},
        {"transient --wind back.csv", "row 3"},
        {"transient --wind none.csv", "none.csv"},
        {"transient --wind ramp.csv --gust 1,10", "exclude each other"},
    };
    for (const auto& b : bad) {
        INFO(b.args);
        run = kite_test::run_kite(b.args, dir);
        CHECK(run.status == 2);
        CHECK_THAT(run.err, Catch::Contains(b.says));
        CHECK(run.out.empty());
    }
}
