// The `kite` program end to end: output, exit statuses and error messages.
#include "support.hpp"

#include "kite/simulate.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <sys/wait.h>

using namespace kite_test;

TEST_CASE("kite simulate writes --output (nothing on stdout) and --trace") {
    const auto d = scratch("ok");
    const Run r = run_kite("simulate --method paper --set WLOAD=75 --output res.json --trace tr.csv", d);
    REQUIRE(r.status == 0);
    CHECK(r.out.empty());
    const std::string text = slurp(d / "res.json");
    CHECK(text.rfind("{\n  \"kite_version\": \"0.2.0\",\n  \"parameters\"", 0) == 0);
    const auto j = nlohmann::json::parse(text);
    CHECK(j["method"] == "paper");
    CHECK(j["status"] == "completed");
    CHECK(j["parameters"]["WLOAD"] == 75.0);
    CHECK(j["parameters"]["alpha_asc"] == Approx(20.0));  // degrees at the interface
    CHECK(j["metrics"]["power_W"].get<double>() > 0.0);
    // Integer parameters print as integers.
    CHECK(text.find("\"paper_cycles\": 15,") != std::string::npos);
    CHECK(text.find("\"max_steps\": 2000000") != std::string::npos);
    const std::string csv = slurp(d / "tr.csv");
    CHECK(csv.rfind("t_s,theta_deg", 0) == 0);
    CHECK(lines(csv) > 15 * 1000);
    CHECK(lines(r.err) == 1);  // the summary line
    CHECK_THAT(r.err, Catch::StartsWith("kite simulate: completed"));
}

TEST_CASE("An output that is a pipe or a device is written to, and stays what it is") {
    // Renaming a temporary file over it would replace it (as root, even /dev/null).
    const fs::path d = scratch("fifo");
    REQUIRE(::mkfifo((d / "pipe").c_str(), 0600) == 0);
    const std::string cmd = "cd '" + d.string() + "' && { timeout 60 cat pipe > got.json & '" KITE_EXE
                            "' simulate --quiet --output pipe 2> err.txt; echo $? > rc.txt; wait; }";
    REQUIRE(std::system(cmd.c_str()) == 0);
    CHECK(slurp(d / "rc.txt") == "0\n");
    CHECK(slurp(d / "err.txt").empty());
    CHECK(fs::is_fifo(d / "pipe"));
    CHECK(nlohmann::json::parse(slurp(d / "got.json"))["status"] == "converged");
}

TEST_CASE("kite simulate: the orbit method by default, the JSON on stdout without --output, --quiet") {
    const auto d = scratch("default");
    const Run r = run_kite("simulate --quiet", d);
    REQUIRE(r.status == 0);
    CHECK(r.err.empty());
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j.begin().key() == "kite_version");
    CHECK(j["method"] == "orbit");
    CHECK(j["status"] == "converged");
    CHECK(j["kite_version"] == "0.2.0");
    // Counts print as integers, measurements as doubles.
    for (const char* count : {"cycles", "orbit_iterations", "rhs_evaluations"}) {
        INFO(count);
        CHECK(j["metrics"][count].is_number_integer());
    }
    CHECK(j["metrics"]["cp"].is_number_float());
    CHECK(j["metrics"]["orbit_residual"].is_number_float());
}

TEST_CASE("kite bench: --quiet and --threads 0 as in every command; plain bench takes the orbit options") {
    const auto d = scratch("bench");
    const Run r = run_kite("bench --points 0 --reps 1 --threads 0 --quiet", d);
    CHECK(r.status == 0);
    CHECK(r.err.empty());
    CHECK_THAT(r.out, Catch::Contains("kite bench orbit") && Catch::Contains("summary:"));
    const Run typo = run_kite("bench --pionts 2", d);
    CHECK(typo.status == 2);
    CHECK_THAT(typo.err, Catch::Contains("kite bench: unknown option '--pionts'; did you mean '--points'?"));
}

TEST_CASE("kite --version, and did you mean for a misspelt command or option") {
    const auto d = scratch("version");
    const Run v = run_kite("--version", d);
    CHECK(v.status == 0);
    CHECK(v.out == "kite 0.2.0\n");
    struct Case {
        const char* args;
        const char* says;
    };
    const Case cases[] = {
        {"simulat", "kite: unknown command 'simulat'; did you mean 'simulate'?"},
        {"optimise x.json", "kite: unknown command 'optimise'; did you mean 'optimize'?"},
        {"simulate --metod paper", "kite simulate: unknown option '--metod'; did you mean '--method'?"},
        {"simulate --output=x.json --qiet", "kite simulate: unknown option '--qiet'; did you mean '--quiet'"},
        {"--verison", "kite: unknown option '--verison'; did you mean '--version'?"},
        {"bench sweeep", "kite bench: unknown command 'sweeep'; did you mean 'sweep'?"},
        {"simulate --method orbitt", "--method: unknown method 'orbitt'; did you mean 'orbit'?"},
    };
    for (const auto& c : cases) {
        INFO(c.args);
        const Run r = run_kite(c.args, d);
        INFO(r.err);
        CHECK(r.status == 2);
        CHECK(lines(r.err) == 1);
        CHECK_THAT(r.err, Catch::Contains(c.says));
        CHECK(r.out.empty());
    }
}

TEST_CASE("A parameter file and --set combine, the last --set winning") {
    const auto d = scratch("file");
    std::ofstream(d / "p.json") << R"({"WLOAD": 60, "V0": 7})";
    const Run r = run_kite("simulate p.json --set WLOAD=65 --set WLOAD=70 --method paper", d);
    REQUIRE(r.status == 0);
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j["parameters"]["WLOAD"] == 70.0);
    CHECK(j["parameters"]["V0"] == 7.0);
}

TEST_CASE("Bad input: one line on stderr, exit status 2, nothing written") {
    const auto d = scratch("bad");
    std::ofstream(d / "malformed.json") << "{\"WLOAD\": 80,,}";
    std::ofstream(d / "unknown.json") << R"({"WLAOD": 80})";
    std::ofstream(d / "huge.json") << R"({"WLOAD": 1e999})";
    struct Case {
        const char* args;
        std::vector<const char*> says;
    };
    const Case cases[] = {
        {"simulate --set WLAOD=90", {"unknown parameter 'WLAOD'", "WLOAD"}},
        {"simulate --set WLOAD=-5", {"WLOAD", "-5", "[0, 100000]"}},
        {"simulate --set WLOAD=heavy", {"WLOAD", "not a number"}},
        {"simulate malformed.json", {"malformed.json", "malformed JSON", "line 1"}},
        {"simulate unknown.json", {"unknown.json", "WLAOD", "WLOAD"}},
        {"simulate missing.json", {"missing.json", "cannot open"}},
        {"simulate .", {"is a directory", "parameter file"}},
        {"simulate --set WLOAD=nan", {"WLOAD", "finite", "[0, 100000]"}},
        {"simulate huge.json", {"huge.json", "malformed JSON", "1e999"}},
        {"simulate --method fast", {"--method", "paper", "converged"}},
        {"simulate --set theta_asc=40", {"theta_asc", "theta_dsc"}},
        {"simulate --trace no/such/dir/tr.csv", {"no/such/dir/tr.csv", "cannot write"}},
        {"simulate --bogus", {"--bogus"}},
        {"frobnicate", {"unknown command 'frobnicate'", "simulate", "params"}},
    };
    for (const auto& c : cases) {
        INFO(c.args);
        const Run r = run_kite(std::string(c.args) + " --output out.json", d);
        CHECK(r.status == 2);
        CHECK(lines(r.err) == 1);
        for (const char* s : c.says) CHECK_THAT(r.err, Catch::Contains(s));
        CHECK(r.out.empty());
        CHECK(!fs::exists(d / "out.json"));
    }
    const Run r = run_kite("simulate --output no/such/dir/out.json", d);
    CHECK(r.status == 2);
    CHECK_THAT(r.err, Catch::Contains("no/such/dir/out.json") && Catch::Contains("cannot write"));
    // No temporary files are left behind either.
    for (const auto& e : fs::directory_iterator(d)) CHECK(e.path().string().find(".tmp.") == std::string::npos);
}

TEST_CASE("A run that leaves the model's valid range: exit status 3, status and message in the JSON") {
    const auto d = scratch("fail");
    const Run r = run_kite("simulate --set WK=5000 --output res.json --trace tr.csv", d);
    CHECK(r.status == 3);
    CHECK(r.out.empty());
    const auto j = nlohmann::json::parse(slurp(d / "res.json"));
    CHECK(j["status"] == "arm_out_of_range");
    CHECK(j["message"].get<std::string>().find("vertical") != std::string::npos);
    CHECK(!j["metrics"].contains("power_W"));
    CHECK(j["metrics"].contains("simulated_s"));
    CHECK(!fs::exists(d / "tr.csv"));
    CHECK_THAT(r.err, Catch::Contains("arm_out_of_range"));
    // The failure is an error: said even with --quiet.
    const Run q = run_kite("simulate --set WK=5000 --quiet", d);
    CHECK(q.status == 3);
    CHECK(lines(q.err) == 1);
    CHECK(nlohmann::json::parse(q.out)["status"] == "arm_out_of_range");
}

TEST_CASE("Help and the parameter listing") {
    const auto d = scratch("help");
    const Run h = run_kite("--help", d);
    CHECK(h.status == 0);
    CHECK_THAT(h.out, Catch::Contains("simulate") && Catch::Contains("params") && Catch::Contains("Exit status"));
    const Run hs = run_kite("simulate --help", d);
    CHECK(hs.status == 0);
    CHECK_THAT(hs.out, Catch::Contains("--set") && Catch::Contains("--method") && Catch::Contains("--trace") &&
                           Catch::Contains("--output"));
    const Run p = run_kite("params", d);
    CHECK(p.status == 0);
    CHECK_THAT(p.out, Catch::Contains("WLOAD") && Catch::Contains("alpha_L0") && Catch::Contains("deg"));
    const Run pj = run_kite("params --json", d);
    REQUIRE(pj.status == 0);
    const auto j = nlohmann::json::parse(pj.out);
    REQUIRE(j.is_array());
    bool found = false;
    for (const auto& e : j)
        if (e["name"] == "IAD") found = e["default"].get<double>() > 244.1 && e["default"].get<double>() < 244.3;
    CHECK(found);
}

TEST_CASE("docs/parameters.md documents every parameter, the README every metric and status") {
    const std::string readme = slurp(fs::path(KITE_SOURCE_DIR) / "README.md");
    REQUIRE(!readme.empty());
    const std::string parameters = slurp(fs::path(KITE_SOURCE_DIR) / "docs" / "parameters.md");
    const auto pj = nlohmann::json::parse(run_kite("params --json", scratch("readme")).out);
    for (const auto& e : pj) {
        const std::string row = "| `" + e["name"].get<std::string>() + "` | " + e["unit"].get<std::string>() + " |";
        INFO(row);
        CHECK(parameters.find(row) != std::string::npos);
    }
    const std::string help = run_kite("simulate --help", scratch("readme_help")).out;
    for (const char* s : {"converged", "completed", "not_converged", "no_oscillation", "kite_out_of_range",
                          "arm_out_of_range", "unstable_orbit", "solver_failed", "non_finite"}) {
        INFO(s);
        CHECK(readme.find("| `" + std::string(s) + "` |") != std::string::npos);
        CHECK(help.find(s) != std::string::npos);
    }
    // The metric keys, as the program lists them in its help.
    const auto at = help.find("Metrics on success:");
    REQUIRE(at != std::string::npos);
    std::istringstream keys(help.substr(at + 19, help.find('\n', at) - at - 19));
    std::string key;
    int n = 0;
    while (keys >> key) {
        INFO(key);
        CHECK(readme.find("`" + key + "`") != std::string::npos);
        ++n;
    }
    CHECK(n >= 22);
    // And the elastic tether's.
    const auto at_tether = help.find("With an elastic tether (tether_EA > 0), after tether_power_W:");
    REQUIRE(at_tether != std::string::npos);
    const auto from = at_tether + std::string("With an elastic tether (tether_EA > 0), after tether_power_W:").size();
    std::istringstream tether_keys(help.substr(from, help.find('.', from) - from));
    int nt = 0;
    while (tether_keys >> key) {
        INFO(key);
        CHECK(readme.find("`" + key + "`") != std::string::npos);
        ++nt;
    }
    CHECK(nt == static_cast<int>(kite::tether_metric_names().size()));
    // The quick start is the two commands CI runs.
    CHECK(readme.find("make reproduce") != std::string::npos);
    CHECK(readme.find("make test") != std::string::npos);
    CHECK(slurp(fs::path(KITE_SOURCE_DIR) / ".ci" / "run").find("make test") != std::string::npos);
}
