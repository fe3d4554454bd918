// The sweep engine: study files, point order, determinism, checkpoint and resume, failed
// points, bad study files, and the paper's trends over a small grid.
#include "support.hpp"

#include "kite/sweep.hpp"

#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <fstream>
#include <string>

using namespace kite_test;
using kite::InputError;
using Json = nlohmann::ordered_json;

namespace {

kite::Study study(const std::string& text) { return kite::parse_study(Json::parse(text), "test.json"); }

double user(const kite::Params& p, const char* name) { return kite::get_user(p, *kite::find_param(name)); }


std::string grid_text(const kite::Study& s, const std::vector<kite::Params>& pts, const kite::SweepRun& run) {
    return without_seconds(kite::grid_json(s, pts, run).dump(2));
}

}  // namespace

TEST_CASE("Axes combine as a product, the first axis slowest") {
    const auto s = study(R"({"name": "p", "axes": [{"parameter": "V0", "values": [5, 6]},
                              {"parameter": "WLOAD", "values": [40, 60, 80]}]})");
    const auto pts = kite::expand(s);
    REQUIRE(pts.size() == 6);
    const double v0[] = {5, 5, 5, 6, 6, 6}, w[] = {40, 60, 80, 40, 60, 80};
    for (std::size_t i = 0; i < 6; ++i) {
        CHECK(user(pts[i], "V0") == v0[i]);
        CHECK(user(pts[i], "WLOAD") == w[i]);
        CHECK(user(pts[i], "AK") == 25.0);  // untouched parameters keep their defaults
    }
}

TEST_CASE("Zipped axes advance together; ranges are linear with exact ends") {
    const auto s = study(R"({"name": "z", "base": {"WCTR": 250},
        "axes": [{"zip": [{"parameter": "V0", "values": [5, 6, 7]},
                          {"parameter": "WLOAD", "range": {"from": 50, "to": 150, "count": 3}}]},
                 {"parameter": "alpha_asc", "range": {"from": 10, "to": 20, "count": 4}}]})");
    const auto pts = kite::expand(s);
    REQUIRE(pts.size() == 12);
    CHECK(user(pts[0], "V0") == 5.0);
    CHECK(user(pts[0], "WLOAD") == 50.0);
    CHECK(user(pts[4], "V0") == 6.0);
    CHECK(user(pts[4], "WLOAD") == 100.0);
    CHECK(user(pts[11], "WLOAD") == 150.0);
    CHECK(user(pts[1], "alpha_asc") == Approx(10.0 + 10.0 / 3.0));
    CHECK(user(pts[3], "alpha_asc") == Approx(20.0));
    CHECK(pts[3].alpha_asc == Approx(20.0 * kite::deg));  // degrees in the file, radians inside
    CHECK(user(pts[7], "WCTR") == 250.0);
    const auto one = study(R"({"name": "o", "axes": [{"parameter": "V0", "range": {"from": 6, "to": 6, "count": 1}}]})");
    CHECK(kite::expand(one).size() == 1);
}

TEST_CASE("A linked parameter follows its source at every point") {
    const auto s = study(R"({"name": "l", "axes": [{"parameter": "AK", "values": [10, 20, 40]}],
                              "links": [{"parameter": "WK", "proportional_to": "AK", "factor": 2.2}]})");
    const auto pts = kite::expand(s);
    for (const auto& p : pts) CHECK(user(p, "WK") == Approx(2.2 * user(p, "AK")));
    // Without a factor the base ratio is kept: WK/AK = 55/25 = 2.2.
    const auto r = study(R"({"name": "r", "axes": [{"parameter": "AK", "values": [30]}],
                              "links": [{"parameter": "WK", "proportional_to": "AK"}]})");
    CHECK(user(kite::expand(r)[0], "WK") == Approx(66.0));
    // The varying parameters are the axes, then the links.
    const auto v = s.varying();
    REQUIRE(v.size() == 2);
    CHECK(v[0]->name == "AK");
    CHECK(v[1]->name == "WK");
}

TEST_CASE("Study errors name the file, the key path and what is allowed") {
    struct Case {
        const char* text;
        std::vector<const char*> says;
    };
    const Case cases[] = {
        {R"({"name": "x", "axes": [{"parameter": "V0", "values": [5]}], "axis": []})", {"test.json", "axis", "allowed keys"}},
        {R"({"name": "x", "axes": [{"parameter": "WLAOD", "values": [5]}]})", {"axes[0].parameter", "WLAOD", "WLOAD"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "values": []}]})", {"axes[0].values", "empty"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "values": [5, -1]}]})", {"axes[0].values[1]", "V0", "range"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "range": {"from": 1, "to": 500, "count": 3}}]})",
         {"axes[0].range.to", "500", "range"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "range": {"from": 1, "to": 5, "count": 2.5}}]})",
         {"axes[0].range.count", "whole"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "values": [5], "range": {}}]})", {"axes[0]", "exactly one"}},
        {R"({"name": "x", "axes": [{"zip": [{"parameter": "V0", "values": [5, 6]},
                                            {"parameter": "WLOAD", "values": [1]}]}]})",
         {"axes[0].zip[1]", "same length"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "values": [5]}, {"parameter": "V0", "values": [6]}]})",
         {"axes[1].parameter", "already varied"}},
        {R"({"name": "x", "axes": []})", {"axes", "at least one"}},
        {R"({"name": "x"})", {"missing key \"axes\""}},
        {R"({"name": "x", "method": "fast", "axes": [{"parameter": "V0", "values": [5]}]})",
         {"method", "fast", "paper", "converged"}},
        {R"({"name": "x", "base": {"WLOAD": "heavy"}, "axes": [{"parameter": "V0", "values": [5]}]})",
         {"base", "WLOAD", "number"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "values": [5]}],
             "links": [{"parameter": "V0", "proportional_to": "AK"}]})",
         {"links[0].parameter", "already varied"}},
        {R"({"name": "../x", "axes": [{"parameter": "V0", "values": [5]}]})", {"name", "not a valid name"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "range": {"from": 1, "to": 5, "count": 2000000}}]})",
         {"count", "at most"}},
    };
    for (const auto& c : cases) {
        INFO(c.text);
        try {
            study(c.text);
            FAIL("no error");
        } catch (const InputError& e) {
            for (const char* s : c.says) CHECK_THAT(e.what(), Catch::Contains(s));
        }
    }
    // A combination that is invalid only at one point names that point.
    const auto s = study(R"({"name": "x", "axes": [{"parameter": "theta_asc", "values": [-25, 30]}]})");
    CHECK_THROWS_WITH(kite::expand(s), Catch::Contains("point 1") && Catch::Contains("theta_asc = 30"));
}

TEST_CASE("The grid is the same on 1 and 2 threads") {
    const auto s = study(R"({"name": "d", "axes": [{"parameter": "WLOAD", "values": [50, 70, 90, 110, 130, 150]}]})");
    const auto pts = kite::expand(s);
    kite::SweepOptions one, two;
    one.threads = 1;
    two.threads = 2;
    const auto a = kite::run_sweep(s, pts, one);
    const auto b = kite::run_sweep(s, pts, two);
    CHECK(a.complete);
    CHECK(grid_text(s, pts, a) == grid_text(s, pts, b));
    CHECK(kite::grid_csv(s, pts, a) == kite::grid_csv(s, pts, b));
    const Json g = kite::grid_json(s, pts, a);
    REQUIRE(g["points"].size() == 6);
    CHECK(g["points"][2]["parameters"]["WLOAD"] == 90.0);
    CHECK(g["points"][2]["status"] == "converged");
    CHECK(g["summary"]["converged"] == 6);
    CHECK(g["study"] == s.json);
}

TEST_CASE("A sweep stopped part way and resumed gives the uninterrupted grid") {
    const auto d = scratch("resume");
    const auto s = study(R"({"name": "r", "axes": [{"parameter": "V0", "values": [5.5, 6.5]},
                              {"parameter": "WLOAD", "values": [60, 80, 100, 120]}]})");
    const auto pts = kite::expand(s);
    const auto whole = kite::run_sweep(s, pts, {});

    kite::SweepOptions o;
    o.threads = 2;
    o.checkpoint = (d / "r.checkpoint").string();
    std::atomic<bool> stop{false};
    o.cancel = &stop;
    o.progress = [&](std::size_t done, std::size_t) {
        if (done >= 3) stop = true;
    };
    const auto part = kite::run_sweep(s, pts, o);
    CHECK_FALSE(part.complete);
    CHECK(part.evaluated >= 3);
    CHECK(part.evaluated < pts.size());
    // A kill during a write leaves a partial last line; resuming drops it.
    std::ofstream(o.checkpoint, std::ios::app) << R"({"index": 7, "status": "conv)";

    // Without --resume an existing checkpoint is not overwritten.
    o.cancel = nullptr;
    o.progress = {};
    CHECK_THROWS_WITH(kite::run_sweep(s, pts, o), Catch::Contains("--resume"));
    o.resume = true;
    const auto rest = kite::run_sweep(s, pts, o);
    CHECK(rest.complete);
    CHECK(rest.resumed == part.evaluated);
    CHECK(rest.evaluated == pts.size() - part.evaluated);
    CHECK(grid_text(s, pts, rest) == grid_text(s, pts, whole));
    CHECK(kite::grid_csv(s, pts, rest) == kite::grid_csv(s, pts, whole));

    // A checkpoint of another study is refused.
    const auto other = study(R"({"name": "r", "axes": [{"parameter": "V0", "values": [5.5, 6.5]},
                                  {"parameter": "WLOAD", "values": [60, 80, 100, 121]}]})");
    CHECK_THROWS_WITH(kite::run_sweep(other, kite::expand(other), o), Catch::Contains("different study"));
    // So is a damaged line that is not the last.
    std::ofstream(o.checkpoint, std::ios::app) << "garbage\n" << R"({"index": 0})" << "\n";
    CHECK_THROWS_WITH(kite::run_sweep(s, pts, o), Catch::Contains("damaged"));
}

TEST_CASE("A point that fails is recorded and the sweep goes on") {
    // A kite of 5000 N cannot fly: the arm swings past vertical.
    const auto s = study(R"({"name": "f", "axes": [{"parameter": "WK", "values": [55, 5000, 60]}]})");
    const auto pts = kite::expand(s);
    const auto run = kite::run_sweep(s, pts, {});
    const Json g = kite::grid_json(s, pts, run);
    CHECK(g["points"][0]["status"] == "converged");
    CHECK(g["points"][1]["status"] == "arm_out_of_range");
    CHECK(g["points"][1]["message"].get<std::string>().find("vertical") != std::string::npos);
    CHECK_FALSE(g["points"][1]["metrics"].contains("cp"));
    CHECK(g["points"][2]["status"] == "converged");
    CHECK(g["summary"]["converged"] == 2);
    CHECK(g["summary"]["failed"] == 1);
    const std::string csv = kite::grid_csv(s, pts, run);
    CHECK_THAT(csv, Catch::StartsWith("index,WK,status,power_W,cp,"));
    CHECK_THAT(csv, Catch::Contains("\n1,5000.0,arm_out_of_range,,,"));
}

TEST_CASE("kite sweep writes the grid and CSV, resumes, and rejects bad study files with exit status 2") {
    const auto d = scratch("sweep_cli");
    std::ofstream(d / "s.json") << R"({"name": "cli", "description": "two loads",
        "axes": [{"parameter": "WLOAD", "values": [70, 90]}]})";
    const Run r = run_kite("sweep s.json --threads 2", d);
    REQUIRE(r.status == 0);
    CHECK(r.out.empty());
    CHECK_THAT(r.err, Catch::Contains("2 points") && Catch::Contains("cli.grid.json"));
    const auto g = Json::parse(slurp(d / "cli.grid.json"));
    CHECK(g["study"]["description"] == "two loads");
    CHECK(g["points"].size() == 2);
    CHECK(lines(slurp(d / "cli.grid.csv")) == 3);
    CHECK(!fs::exists(d / "cli.grid.json.checkpoint"));

    // Resume from a checkpoint holding point 1 only: the grid is the uninterrupted one.
    {
        const auto s = kite::load_study((d / "s.json").string());
        const auto pts = kite::expand(s);
        kite::SweepOptions o;
        o.checkpoint = (d / "res.json.checkpoint").string();
        std::atomic<bool> stop{false};
        o.cancel = &stop;
        o.threads = 1;
        o.progress = [&](std::size_t done, std::size_t) { stop = done >= 1; };
        kite::run_sweep(s, pts, o);
    }
    const Run again = run_kite("sweep s.json --output res.json", d);
    CHECK(again.status == 2);
    CHECK_THAT(again.err, Catch::Contains("--resume"));
    const Run res = run_kite("sweep s.json --output res.json --resume --quiet", d);
    REQUIRE(res.status == 0);
    CHECK(res.err.empty());
    CHECK(without_seconds(slurp(d / "res.json")) == without_seconds(slurp(d / "cli.grid.json")));
    CHECK(slurp(d / "res.csv") == slurp(d / "cli.grid.csv"));

    std::ofstream(d / "malformed.json") << R"({"name": "m", "axes": [,]})";
    std::ofstream(d / "unknown_key.json") << R"({"name": "m", "axes": [{"parameter": "V0", "values": [5]}], "bases": {}})";
    std::ofstream(d / "unknown_param.json") << R"({"name": "m", "axes": [{"parameter": "VO", "values": [5]}]})";
    std::ofstream(d / "empty.json") << R"({"name": "m", "axes": [{"parameter": "V0", "values": []}]})";
    std::ofstream(d / "range.json") << R"({"name": "m", "axes": [{"parameter": "V0", "values": [5, 0]}]})";
    struct Case {
        const char* args;
        std::vector<const char*> says;
    };
    const Case cases[] = {
        {"sweep malformed.json", {"malformed.json", "malformed JSON", "line 1"}},
        {"sweep unknown_key.json", {"unknown_key.json", "bases", "allowed keys"}},
        {"sweep unknown_param.json", {"unknown_param.json", "VO", "V0"}},
        {"sweep empty.json", {"empty.json", "axes[0].values", "empty"}},
        {"sweep range.json", {"range.json", "axes[0].values[1]", "out of range"}},
        {"sweep missing.json", {"missing.json", "cannot open"}},
        {"sweep .", {"is a directory", "study file"}},
        {"sweep s.json --output no/such/dir/g.json", {"no/such/dir/g.json", "cannot write"}},
        {"sweep s.json --threads -1", {"--threads"}},
        {"sweep", {"STUDY"}},
    };
    for (const auto& c : cases) {
        INFO(c.args);
        const Run b = run_kite(std::string(c.args) + " --quiet", d);
        CHECK(b.status == 2);
        CHECK(lines(b.err) == 1);
        for (const char* s : c.says) CHECK_THAT(b.err, Catch::Contains(s));
        CHECK(!fs::exists(d / "m.grid.json"));
    }
    for (const auto& e : fs::directory_iterator(d)) CHECK(e.path().string().find(".tmp.") == std::string::npos);
}

TEST_CASE("The paper's trends hold over a small grid") {
    // The orbit method, as the paper studies use.
    const auto s = study(R"({"name": "t", "method": "orbit", "axes": [{"parameter": "V0", "values": [6, 7]},
                              {"parameter": "WLOAD", "range": {"from": 60, "to": 190, "count": 14}}]})");
    const auto pts = kite::expand(s);
    const Json g = kite::grid_json(s, pts, kite::run_sweep(s, pts, {}));
    for (const double v0 : {6.0, 7.0}) {
        double best_cp = 0, best_w = 0, best_p = 0;
        for (const auto& p : g["points"]) {
            if (p["parameters"]["V0"] != v0 || p["status"] != "converged") continue;
            const double cp = p["metrics"]["cp"];
            if (cp > best_cp) {
                best_cp = cp;
                best_w = p["metrics"]["load_normalized"];
                best_p = p["metrics"]["power_W"];
            }
        }
        INFO("V0 = " << v0 << ": peak Cp " << best_cp << " at W* = " << best_w << ", " << best_p << " W");
        CHECK(best_w > 0.05);
        CHECK(best_w < 0.09);
        if (v0 == 7.0) {
            CHECK(best_p >= 1700.0);
            CHECK(best_p <= 2000.0);
        }
    }
    // One design parameter at a time at the baseline: power must rise along each list.
    const char* trends[] = {
        R"({"name": "ctr", "method": "orbit", "axes": [{"parameter": "WCTR", "values": [400, 300, 200]}]})",      // less counterweight
        R"({"name": "cam", "method": "orbit", "axes": [{"parameter": "alpha_L0", "values": [-2, -4, -6]}]})",  // more camber
        R"({"name": "ar", "method": "orbit", "axes": [{"parameter": "AR", "values": [3, 4, 6]}]})",            // higher aspect ratio
    };
    for (const char* t : trends) {
        const auto ts = study(t);
        const auto tp = kite::expand(ts);
        const Json tg = kite::grid_json(ts, tp, kite::run_sweep(ts, tp, {}));
        INFO(tg.dump());
        for (std::size_t i = 0; i + 1 < tp.size(); ++i)
            CHECK(tg["points"][i]["metrics"]["power_W"].get<double>() <
                  tg["points"][i + 1]["metrics"]["power_W"].get<double>());
    }
}

TEST_CASE("The README's example study is a valid study, and every paper study expands") {
    const std::string readme = slurp(fs::path(KITE_SOURCE_DIR) / "README.md");
    const auto section = readme.find("## Sweep studies");
    REQUIRE(section != std::string::npos);
    const auto start = readme.find("```json\n", section);
    const auto end = readme.find("```", start + 8);
    REQUIRE(start != std::string::npos);
    const auto s = kite::parse_study(Json::parse(readme.substr(start + 8, end - start - 8)), "README.md");
    CHECK(s.size() == 5 * 30 * 2);
    const auto pts = kite::expand(s);
    CHECK(user(pts.back(), "WK") == Approx(2.2 * 35.0));
    CHECK(user(pts[1], "alpha_dsc") == -20.0);
    std::size_t n = 0;
    for (const auto& e : fs::directory_iterator(fs::path(KITE_SOURCE_DIR) / "studies" / "paper")) {
        const std::string name = e.path().filename().string();
        if (name.rfind("fig", 0) != 0) continue;
        INFO(name);
        const auto ps = kite::load_study(e.path().string());
        CHECK(ps.name + ".json" == name);
        CHECK(kite::expand(ps).size() == ps.size());
        ++n;
    }
    CHECK(n == 7);  // Figs. 6-12
}
