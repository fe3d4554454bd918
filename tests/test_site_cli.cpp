// `kite power-curve` and `kite aep` end to end: the outputs, the summary lines, and bad
// input exiting 2 with one line naming the culprit.
#include "support.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <fstream>
#include <string>

using namespace kite_test;

namespace {

void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

const char* kStudy = R"({"name": "tiny_power_curve", "base": {"dt": 0.008},
  "wind_speeds": {"from": 5, "to": 7, "step": 1}, "efficiency": 0.6,
  "variables": [{"name": "WLOAD", "lower": 20, "upper": 250, "start": 80}],
  "local": {"algorithm": "LN_BOBYQA", "max_evaluations": 25, "xtol": 1e-4, "initial_step": 0.05}})";

}  // namespace

TEST_CASE("kite power-curve writes the grid and its CSV; kite aep integrates it", "[site][cli]") {
    const auto d = scratch("power_curve");
    write(d / "tiny.json", kStudy);
    const Run r = run_kite("power-curve tiny.json --threads 2", d);
    REQUIRE(r.status == 0);
    CHECK(r.out.empty());
    CHECK_THAT(r.err, Catch::StartsWith("kite power-curve tiny_power_curve: 3 wind speeds, cut-in 5 m/s, cut-out 7 m/s"));
    const auto g = nlohmann::ordered_json::parse(slurp(d / "tiny_power_curve.grid.json"));
    CHECK(g.begin().key() == "kite_version");
    REQUIRE(g["points"].size() == 3);
    CHECK(g["power_curve"]["cut_in_mps"] == 5.0);
    const double p6 = g["points"][1]["metrics"]["power_electrical_W"].get<double>();
    CHECK(p6 == Approx(0.6 * g["points"][1]["metrics"]["power_W"].get<double>()));
    const std::string csv = slurp(d / "tiny_power_curve.grid.csv");
    CHECK(lines(csv) == 4);
    CHECK(csv.rfind("index,V0,WLOAD,status,", 0) == 0);

    const Run a = run_kite("aep tiny_power_curve.grid.json --rayleigh mean=6 --height 10", d);
    REQUIRE(a.status == 0);
    const auto j = nlohmann::ordered_json::parse(a.out);
    CHECK(j.begin().key() == "kite_version");
    CHECK(j["curve"]["power"] == "electrical");
    CHECK(j["distribution"]["carry_factor"] == 1.0);
    CHECK(j["aep_MWh"].get<double>() > 0.0);
    CHECK(j["bins"].size() == 2);
    CHECK(j["rated_power_W"].get<double>() == Approx(g["power_curve"]["max_power_electrical_W"].get<double>()));
    CHECK_THAT(a.err, Catch::StartsWith("kite aep tiny_power_curve.grid.json: "));
    // Stated higher up, the same mean wind is weaker at the reference height: less energy.
    const Run high = run_kite("aep tiny_power_curve.grid.json --rayleigh mean=6 --height 80 --output high.json --quiet", d);
    REQUIRE(high.status == 0);
    CHECK(high.out.empty());
    CHECK(high.err.empty());
    const auto jh = nlohmann::json::parse(slurp(d / "high.json"));
    CHECK(jh["distribution"]["carry_factor"].get<double>() < 1.0);
    CHECK(jh["aep_MWh"].get<double>() != j["aep_MWh"].get<double>());
}

TEST_CASE("kite aep: a CSV curve, a histogram, --rated-power", "[site][cli]") {
    const auto d = scratch("aep_csv");
    write(d / "curve.csv", "wind_speed_mps,power_W\n3,0\n10,1000\n20,1000\n");
    write(d / "hist.csv", "lower_mps,upper_mps,frequency\n0,10,1\n10,20,1\n");
    const Run r = run_kite("aep curve.csv --histogram hist.csv --rated-power 2000 --quiet", d);
    REQUIRE(r.status == 0);
    const auto j = nlohmann::json::parse(r.out);
    // Half the year uniform on [0, 10) (density 0.05 per m/s) under the ramp, whose integral over
    // [3, 10] is 1000 / 7 * 49 / 2 = 3500 W m/s; the other half at 1000 W.
    const double mean_W = 0.05 * 3500.0 + 0.5 * 1000.0;
    CHECK(j["mean_power_W"].get<double>() == Approx(mean_W).epsilon(1e-12));
    CHECK(j["aep_MWh"].get<double>() == Approx(mean_W * 8760e-6).epsilon(1e-12));
    CHECK(j["capacity_factor"].get<double>() == Approx(mean_W / 2000.0).epsilon(1e-12));
    CHECK(j["rated_power_from"] == "--rated-power");
    CHECK(j["curve"]["power"] == "as given");
}

TEST_CASE("kite power-curve and kite aep: bad input exits 2 naming the culprit", "[site][cli]") {
    const auto d = scratch("aep_bad");
    write(d / "curve.csv", "wind_speed_mps,power_W\n3,0\n10,1000\n20,1000\n");
    write(d / "down.csv", "wind_speed_mps,power_W\n3,0\n10,1000\n9,1000\n");
    write(d / "empty.csv", "lower_mps,upper_mps,frequency\n");
    write(d / "negative.csv", "lower_mps,upper_mps,frequency\n0,10,1\n10,20,-1\n");
    std::string bad_study = kStudy;
    bad_study.replace(bad_study.find("\"efficiency\": 0.6"), 17, "\"efficiency\": 0");
    write(d / "bad.json", bad_study);
    struct Case {
        const char* args;
        std::vector<const char*> says;
    };
    const Case cases[] = {
        {"aep curve.csv --weibull k=0,A=6", {"--weibull k=0,A=6", "k = 0", "k > 0"}},
        {"aep curve.csv --weibull k=-2,mean=6", {"k = -2"}},
        {"aep curve.csv --histogram empty.csv", {"empty.csv", "empty"}},
        {"aep curve.csv --histogram negative.csv", {"negative.csv", "row 2", "negative"}},
        {"aep curve.csv --histogram missing.csv", {"missing.csv"}},
        {"aep down.csv --rayleigh mean=6", {"down.csv", "do not increase", "9 m/s follows 10 m/s"}},
        {"aep curve.csv", {"no distribution given"}},
        {"aep curve.csv --rayleigh mean=6 --weibull k=2,A=6", {"more than one distribution"}},
        {"aep curve.csv --rayleigh mean=6 --height 0", {"--height 0", "(0, 10000]"}},
        {"aep curve.csv --rayleigh mean=6 --rated-power -5", {"--rated-power -5"}},
        {"aep curve.csv --rayleih mean=6", {"unknown option '--rayleih'", "--rayleigh"}},
        {"power-curve bad.json", {"bad.json", "efficiency", "(0, 1]"}},
        {"power-curve nothere.json", {"nothere.json"}},
    };
    for (const auto& c : cases) {
        INFO(c.args);
        const Run r = run_kite(c.args, d);
        CHECK(r.status == 2);
        CHECK(lines(r.err) == 1);
        CHECK(r.out.empty());
        for (const char* s : c.says) CHECK_THAT(r.err, Catch::Contains(s));
    }
    CHECK_FALSE(fs::exists(d / "tiny_power_curve.grid.json"));
}

TEST_CASE("kite power-curve --help and kite aep --help", "[site][cli]") {
    const auto d = scratch("site_help");
    const Run h = run_kite("power-curve --help", d);
    CHECK(h.status == 0);
    CHECK_THAT(h.out, Catch::Contains("--threads") && Catch::Contains("--output"));
    const Run a = run_kite("aep --help", d);
    CHECK(a.status == 0);
    CHECK_THAT(a.out, Catch::Contains("--weibull") && Catch::Contains("--histogram") && Catch::Contains("--rated-power"));
}
