// The parameter registry: defaults, ranges, names, JSON and --set input, derived values.
#include "support.hpp"

#include "kite/params.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <set>
#include <string>

using kite::deg;
using kite::InputError;
using kite::Params;
using kite_test::error_of;

namespace {

// Writes a file into this test's scratch directory (never the working directory).
std::string write_temp(const std::string& name, const std::string& content) {
    static const kite_test::fs::path dir = kite_test::scratch("params");
    const std::string path = (dir / ("kite_test_" + name)).string();
    std::ofstream(path) << content;
    return path;
}

}  // namespace

TEST_CASE("Table 2 defaults come through the registry in interface units") {
    const Params p;
    const auto user = [&](const char* name) { return kite::get_user(p, *kite::find_param(name)); };
    CHECK(user("AK") == 25.0);
    CHECK(user("Lt") == 375.0);
    CHECK(user("WLOAD") == 80.0);
    CHECK(user("WCTR") == 300.0);
    CHECK(user("alpha_asc") == Approx(20.0));
    CHECK(user("alpha_dsc") == Approx(-20.0));
    CHECK(user("alpha_L0") == Approx(-4.0));
    CHECK(user("theta_asc") == Approx(-25.0));
    CHECK(user("theta_dsc") == Approx(25.0));
    CHECK(user("phi0") == Approx(70.0));
    CHECK(user("dt") == 0.002);
    // Angles are radians inside.
    CHECK(p.alpha_asc == Approx(20.0 * M_PI / 180.0));
}

TEST_CASE("Every registry entry is unique, documented and its default is in range") {
    const Params p;
    std::set<std::string> names;
    for (const auto& info : kite::registry()) {
        INFO(info.name);
        CHECK(names.insert(std::string(info.name)).second);
        CHECK(!info.unit.empty());
        CHECK(!info.description.empty());
        const double v = kite::get_user(p, info);
        CHECK(v <= info.max);
        CHECK((info.min_open ? v > info.min : v >= info.min));
        // Setting the default back must be accepted.
        Params q;
        CHECK_NOTHROW(kite::set_user(q, info, v, "test"));
    }
    CHECK(names.size() == kite::registry().size());
}

TEST_CASE("Derived values: Eq. 14 inertia and the gear ratio") {
    Params p;
    CHECK(kite::iad_eq14(p) == Approx(244.2).margin(0.05));
    CHECK(kite::gear_ratio(p) == Approx(100.0));
    kite::finalize(p);
    CHECK(p.IAD == Approx(244.2).margin(0.05));

    SECTION("IAD follows its inputs unless set explicitly") {
        Params q;
        kite::apply_assignment(q, "WCTR=150");
        kite::finalize(q);
        CHECK(q.IAD == Approx((1.0 / 12.0) * (250.0 / 9.81) * 25.0 + (150.0 / 9.81) * 6.25));
        Params r;
        kite::apply_assignment(r, "IAD=500");
        kite::apply_assignment(r, "WCTR=150");
        kite::finalize(r);
        CHECK(r.IAD == 500.0);
    }
}

TEST_CASE("NAME=VALUE assignments, as given to --set") {
    Params p;
    kite::apply_assignment(p, "WLOAD=90");
    CHECK(p.WLOAD == 90.0);
    kite::apply_assignment(p, "theta_dsc=30");
    CHECK(p.theta_dsc == Approx(30.0 * deg));
    kite::apply_assignment(p, "WLOAD=1e2");
    CHECK(p.WLOAD == 100.0);  // later wins

    CHECK_THAT(error_of([&] { kite::apply_assignment(p, "WLOAD"); }), Catch::Contains("NAME=VALUE"));
    CHECK_THAT(error_of([&] { kite::apply_assignment(p, "=5"); }), Catch::Contains("NAME=VALUE"));
    CHECK_THAT(error_of([&] { kite::apply_assignment(p, "WLOAD=80N"); }), Catch::Contains("not a number"));
    CHECK_THAT(error_of([&] { kite::apply_assignment(p, "WLOAD="); }), Catch::Contains("not a number"));
    CHECK_THAT(error_of([&] { kite::apply_assignment(p, "WLOAD=nan"); }), Catch::Contains("finite"));
}

TEST_CASE("Out-of-range values name the parameter, the value and the range") {
    Params p;
    const std::string e = error_of([&] { kite::apply_assignment(p, "WLOAD=-5"); });
    CHECK_THAT(e, Catch::Contains("WLOAD") && Catch::Contains("-5") && Catch::Contains("[0, 100000]") &&
                      Catch::Contains("N"));
    CHECK_THAT(error_of([&] { kite::apply_assignment(p, "AK=0"); }), Catch::Contains("(0, 1000]"));
    CHECK_THAT(error_of([&] { kite::apply_assignment(p, "paper_cycles=2.5"); }), Catch::Contains("whole number"));
    CHECK(p.WLOAD == 80.0);  // a rejected value changes nothing
}

TEST_CASE("Unknown names list the close matches") {
    Params p;
    CHECK_THAT(error_of([&] { kite::apply_assignment(p, "WLAOD=90"); }),
               Catch::Contains("unknown parameter 'WLAOD'") && Catch::Contains("WLOAD"));
    CHECK_THAT(error_of([&] { kite::apply_assignment(p, "alpha_acs=10"); }), Catch::Contains("alpha_asc"));
    CHECK_THAT(error_of([&] { kite::apply_assignment(p, "wload=10"); }), Catch::Contains("WLOAD"));
    const auto near = kite::close_matches("zzzzzzzz");
    CHECK(near.empty());
}

TEST_CASE("Parameter files") {
    SECTION("a flat object of numbers") {
        Params p;
        kite::apply_file(p, write_temp("ok.json", R"({"WLOAD": 70, "alpha_dsc": -15})"));
        CHECK(p.WLOAD == 70.0);
        CHECK(p.alpha_dsc == Approx(-15.0 * deg));
    }
    SECTION("malformed JSON reports line and column") {
        Params p;
        const auto path = write_temp("bad.json", "{\n  \"WLOAD\": 70,\n  \"WCTR\": \n}");
        CHECK_THAT(error_of([&] { kite::apply_file(p, path); }),
                   Catch::Contains(path) && Catch::Contains("malformed JSON") && Catch::Contains("line 4"));
    }
    SECTION("wrong type, unknown key, not an object, missing file") {
        Params p;
        CHECK_THAT(error_of([&] { kite::apply_file(p, write_temp("type.json", R"({"WLOAD": "80"})")); }),
                   Catch::Contains("WLOAD must be a number") && Catch::Contains("string"));
        CHECK_THAT(error_of([&] { kite::apply_file(p, write_temp("key.json", R"({"WLOADS": 80})")); }),
                   Catch::Contains("kite_test_key.json") && Catch::Contains("WLOAD"));
        CHECK_THAT(error_of([&] { kite::apply_file(p, write_temp("arr.json", "[1, 2]")); }),
                   Catch::Contains("expected a JSON object"));
        CHECK_THAT(error_of([&] { kite::apply_file(p, "no/such/file.json"); }), Catch::Contains("cannot open"));
    }
}

TEST_CASE("to_json round-trips every parameter") {
    Params p;
    kite::apply_assignment(p, "WLOAD=65.5");
    kite::apply_assignment(p, "alpha_L0=-6");
    kite::finalize(p);
    const auto j = kite::to_json(p);
    CHECK(j.size() == kite::registry().size());
    Params q;
    kite::apply_json(q, nlohmann::json::parse(j.dump()), "round-trip");
    kite::finalize(q);
    for (const auto& info : kite::registry()) {
        INFO(info.name);
        CHECK(q.*info.member == Approx(p.*info.member).epsilon(1e-15));
    }
}

TEST_CASE("Cross-parameter checks") {
    Params p;
    kite::apply_assignment(p, "theta_asc=30");
    CHECK_THAT(error_of([&] { kite::finalize(p, "f.json"); }),
               Catch::Contains("f.json") && Catch::Contains("theta_asc") && Catch::Contains("theta_dsc"));
    Params q;
    kite::apply_assignment(q, "omega0=0.5");
    CHECK_THAT(error_of([&] { kite::finalize(q); }), Catch::Contains("overrunning"));
    kite::apply_assignment(q, "omegaF0=60");
    CHECK_NOTHROW(kite::finalize(q));
}

TEST_CASE("Integer parameters print as integers, the others as doubles") {
    Params p;
    const auto j = kite::to_json(p);
    for (const auto& info : kite::registry()) {
        INFO(info.name);
        if (info.kind == kite::Kind::integer)
            CHECK(j[std::string(info.name)].is_number_integer());
        else if (info.kind == kite::Kind::choice)
            CHECK(j[std::string(info.name)].is_string());
        else
            CHECK(j[std::string(info.name)].is_number_float());
    }
    CHECK(j.dump().find("\"paper_cycles\":15,") != std::string::npos);
    CHECK(j.dump().find("\"max_steps\":2000000,") != std::string::npos);
    const auto* cycles = kite::find_param("paper_cycles");
    CHECK(kite::value_json(*cycles, 2.5).is_number_float());  // not whole: kept as it is
    CHECK(kite::value_json(*kite::find_param("WLOAD"), 80.0).dump() == "80.0");
}

TEST_CASE("One wording for unknown names") {
    CHECK(kite::unknown_name_message("command", "simulat", {"simulate"}) == "unknown command 'simulat'; did you mean 'simulate'?");
    CHECK(kite::unknown_name_message("metric", "x", {}, "allowed: a, b") == "unknown metric 'x' (allowed: a, b)");
    CHECK(kite::quoted_alternatives({"a", "b", "c"}) == "'a', 'b' or 'c'");
    CHECK_THAT(error_of([] {
                   Params p;
                   kite::apply_assignment(p, "WLAOD=90");
               }),
               Catch::Contains("--set: unknown parameter 'WLAOD'; did you mean 'WLOAD'? ('kite params' lists them all)"));
}

TEST_CASE("Choice parameters take and give names, never indices") {
    Params p;
    CHECK(kite::to_json(p)["wind_profile"] == "power");
    CHECK(kite::to_json(p)["rho_model"] == "constant");
    kite::apply_assignment(p, "wind_profile=log");
    CHECK(static_cast<kite::WindProfile>(p.wind_profile) == kite::WindProfile::log);
    kite::apply_json(p, nlohmann::json::parse(R"({"wind_profile": "uniform", "rho_model": "isa"})"), "f.json");
    CHECK(static_cast<kite::WindProfile>(p.wind_profile) == kite::WindProfile::uniform);
    CHECK(static_cast<kite::DensityModel>(p.rho_model) == kite::DensityModel::standard_atmosphere);
    CHECK(kite::to_json(p)["rho_model"] == "isa");
    // Round trip: what to_json writes, apply_json reads back.
    Params q;
    kite::apply_json(q, kite::to_json(p), "round trip");
    CHECK(q.wind_profile == p.wind_profile);
    CHECK(q.rho_model == p.rho_model);

    const auto msg = error_of([&] { kite::apply_assignment(p, "wind_profile=lgo"); });
    CHECK_THAT(msg, Catch::Contains("wind_profile") && Catch::Contains("'lgo'") && Catch::Contains("did you mean 'log'") &&
                        Catch::Contains("'power', 'log' or 'uniform'"));
    CHECK_THAT(error_of([&] { kite::apply_json(p, nlohmann::json::parse(R"({"wind_profile": 1})"), "f.json"); }),
               Catch::Contains("f.json") && Catch::Contains("wind_profile must be one of 'power', 'log' or 'uniform'"));
    CHECK_THAT(error_of([&] { kite::apply_assignment(p, "rho_model=ISA"); }), Catch::Contains("did you mean 'isa'"));
}

TEST_CASE("The wind profile and density options are checked against each other") {
    Params p;
    kite::apply_assignment(p, "wind_profile=log");
    kite::apply_assignment(p, "z_rough=10");
    kite::apply_assignment(p, "z0=10");
    CHECK_THAT(error_of([&] { kite::finalize(p); }), Catch::Contains("z0 = 10 m above the roughness length"));
    kite::apply_assignment(p, "z0=12");
    CHECK_NOTHROW(kite::finalize(p));

    Params q;
    kite::apply_assignment(q, "rho_model=isa");
    kite::apply_assignment(q, "site_altitude=4000");
    kite::apply_assignment(q, "Lt=7500");
    CHECK_THAT(error_of([&] { kite::finalize(q); }), Catch::Contains("troposphere") && Catch::Contains("11500"));
    CHECK_THROWS_AS(kite::apply_assignment(q, "z_rough=0"), kite::InputError);
    CHECK_THROWS_AS(kite::apply_assignment(q, "wind_exponent=-0.1"), kite::InputError);
}
