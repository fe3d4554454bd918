// The sweep engine: study files, point order, determinism, checkpoint and resume, failed
// points, bad study files, and the paper's trends over a small grid.
#include "support.hpp"
#include "sweep_support.hpp"

#include "kite/sweep.hpp"
#include "kite/version.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <vector>
#include <fstream>
#include <stdexcept>
#include <string>

using namespace kite_test;
using kite::InputError;
using Json = nlohmann::ordered_json;

namespace {

kite::Study study(const std::string& text) { return kite::parse_study(Json::parse(text), "test.json"); }

double user(const kite::Params& p, const char* name) { return kite::get_user(p, *kite::find_param(name)); }


// The first n lines of a text, each with its newline.
std::string lines_of(const std::string& text, std::size_t n) {
    std::size_t pos = 0;
    for (std::size_t k = 0; k < n && pos != std::string::npos; ++k) {
        pos = text.find('\n', pos);
        if (pos != std::string::npos) ++pos;
    }
    return text.substr(0, pos);
}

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
        {R"({"name": "x", "axes": [{"parameter": "V0", "values": [5]}], "axis": []})",
         {"test.json: axis: unknown key 'axis'; did you mean 'axes'?", "allowed keys"}},
        {R"({"name": "x", "axes": [{"parameter": "WLAOD", "values": [5]}]})",
         {"test.json: axes[0].parameter: unknown parameter 'WLAOD'; did you mean 'WLOAD'?"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "values": []}]})", {"axes[0].values", "empty"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "values": [5, -1]}]})", {"axes[0].values[1]", "V0", "range"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "range": {"from": 1, "to": 500, "count": 3}}]})",
         {"test.json: axes[0].range.to: V0 = 500 is out of range; allowed (0, 40] m/s"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "range": {"from": 1, "to": 5, "count": 2.5}}]})",
         {"axes[0].range.count", "whole"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "values": [5], "range": {}}]})", {"axes[0]", "exactly one"}},
        {R"({"name": "x", "axes": [{"zip": [{"parameter": "V0", "values": [5, 6]},
                                            {"parameter": "WLOAD", "values": [1]}]}]})",
         {"axes[0].zip[1]", "same length"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "values": [5]}, {"parameter": "V0", "values": [6]}]})",
         {"axes[1].parameter", "already varied"}},
        {R"({"name": "x", "axes": []})", {"axes", "at least one"}},
        {R"({"name": "x"})", {"test.json: axes: missing", "a list of axes"}},
        {R"({"name": "x", "method": "fast", "axes": [{"parameter": "V0", "values": [5]}]})",
         {"test.json: method: unknown method 'fast'", "paper", "converged", "orbit"}},
        {R"({"name": "x", "method": "orbitt", "axes": [{"parameter": "V0", "values": [5]}]})",
         {"did you mean 'orbit'?"}},
        {R"({"name": "x", "base": {"WLOAD": "heavy"}, "axes": [{"parameter": "V0", "values": [5]}]})",
         {"base", "WLOAD", "number"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "values": [5]}],
             "links": [{"parameter": "V0", "proportional_to": "AK"}]})",
         {"links[0].parameter", "already varied"}},
        {R"({"name": "../x", "axes": [{"parameter": "V0", "values": [5]}]})", {"name", "not a valid name"}},
        {R"({"name": "x", "axes": [{"parameter": "V0", "range": {"from": 1, "to": 5, "count": 2000000}}]})",
         {"count", "at most"}},
        {R"({"name": "x", "warm_start": 1, "axes": [{"parameter": "V0", "values": [5]}]})",
         {"test.json", "warm_start", "true or false"}},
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

TEST_CASE("Warm-start chains run along the innermost axis, fixed by the study alone") {
    const auto s = study(R"({"name": "c", "axes": [{"parameter": "V0", "values": [5, 6]},
                              {"parameter": "WLOAD", "range": {"from": 40, "to": 160, "count": 25}}]})");
    CHECK(s.warm_start);  // the default
    CHECK(s.row_length() == 25);
    CHECK(s.chain_length() == kite::kWarmChain);
    const auto short_rows = study(R"({"name": "c", "axes": [{"parameter": "WLOAD", "values": [60, 80, 100]},
                                       {"parameter": "V0", "values": [5, 6]}]})");
    CHECK(short_rows.chain_length() == 2);
    CHECK(study(R"({"name": "c", "warm_start": false, "axes": [{"parameter": "V0", "values": [5, 6]}]})")
              .chain_length() == 1);
    // The paper's procedure starts from rest by definition.
    CHECK(study(R"({"name": "c", "method": "paper", "axes": [{"parameter": "V0", "values": [5, 6]}]})")
              .chain_length() == 1);

    // On two threads, each point is evaluated after its chain predecessor (chains start at
    // row positions 0, 8, 16 and 24) and hands its orbit on.
    const auto pts = kite::expand(s);
    std::vector<std::size_t> order;
    std::vector<int> warm_started(pts.size(), -1);
    const kite::Chains chains = kite::Chains::of(s);
    kite::evaluate_all(
        pts, kite::Method::orbit, 2,
        [&](std::size_t i, const kite::BatchItem& item) {
            order.push_back(i);
            warm_started[i] = item.seed.valid() ? 1 : 0;
        },
        {}, nullptr, chains);
    REQUIRE(order.size() == pts.size());
    std::vector<std::size_t> position(pts.size());
    for (std::size_t k = 0; k < order.size(); ++k) position[order[k]] = k;
    for (std::size_t i = 0; i < pts.size(); ++i) {
        const std::size_t r = i % 25;
        if (r % 8 != 0) CHECK(position[i - 1] < position[i]);
        CHECK(warm_started[i] == 1);  // every point converged
    }
}

TEST_CASE("Warm starts leave the grid as it is from rest, to the accuracy target") {
    const char* text = R"({"name": "w", "method": "orbit", "warm_start": %s,
        "axes": [{"parameter": "V0", "values": [5, 6.5]},
                 {"parameter": "WLOAD", "range": {"from": 40, "to": 150, "count": 12}}]})";
    const auto runs = run_warm_and_cold(text, "test.json");
    const auto& warm = runs.warm;
    const auto& cold = runs.cold;
    const auto& pts = runs.points;
    const auto& w1 = runs.warm1;
    const auto& w2 = runs.warm2;
    const auto& c2 = runs.cold2;
    CHECK(grid_text(warm, pts, w1) == grid_text(warm, pts, w2));  // still deterministic
    const Json gw = kite::grid_json(warm, pts, w2), gc = kite::grid_json(cold, pts, c2);
    REQUIRE(gw["points"].size() == gc["points"].size());
    double simulated_warm = 0.0, simulated_cold = 0.0;
    int compared = 0;
    for (std::size_t i = 0; i < gw["points"].size(); ++i) {
        const Json& a = gw["points"][i];
        const Json& b = gc["points"][i];
        INFO("point " << i << ": warm " << a["status"] << ", cold " << b["status"]);
        REQUIRE(a["status"] == b["status"]);
        simulated_warm += a["metrics"]["simulated_s"].get<double>();
        simulated_cold += b["metrics"]["simulated_s"].get<double>();
        if (a["status"] != "converged") continue;
        ++compared;
        for (const char* m : {"cp", "period_s", "flywheel_mean_radps", "power_W"}) {
            const double x = a["metrics"][m].get<double>(), y = b["metrics"][m].get<double>();
            INFO(m << ": warm " << x << ", cold " << y);
            CHECK(std::abs(x - y) <= 1e-6 * std::abs(y));
        }
    }
    CHECK(compared >= 20);
    // The warm starts did happen: far less simulated time in all.
    CHECK(simulated_warm < 0.8 * simulated_cold);
}

TEST_CASE("A warm-start sweep resumed mid-chain gives the uninterrupted grid") {
    // One row of 16 loads: two chains of 8. Stopped after 5 points on one thread, the
    // first chain is cut in the middle; its next point must start from the recorded seed.
    const auto d = scratch("resume_warm");
    const auto s = study(R"({"name": "rw", "method": "orbit",
        "axes": [{"parameter": "WLOAD", "range": {"from": 45, "to": 120, "count": 16}}]})");
    const auto pts = kite::expand(s);
    const auto whole = kite::run_sweep(s, pts, {});
    kite::SweepOptions o;
    o.threads = 1;
    o.checkpoint = (d / "rw.checkpoint").string();
    std::atomic<bool> stop{false};
    o.cancel = &stop;
    o.progress = [&](std::size_t done, std::size_t) { stop = done >= 5; };
    const auto part = kite::run_sweep(s, pts, o);
    REQUIRE(part.evaluated == 5);
    // Points 0-4 are in the checkpoint with the seeds of their successors.
    const std::string ck = slurp(o.checkpoint);
    CHECK(lines(ck) == 6);
    CHECK(ck.find("\"seed\"") != std::string::npos);
    o.cancel = nullptr;
    o.progress = {};
    o.resume = true;
    const auto rest = kite::run_sweep(s, pts, o);
    REQUIRE(rest.complete);
    CHECK(grid_text(s, pts, rest) == grid_text(s, pts, whole));

    // A seed that is not a seed makes the line damaged.
    std::ofstream(d / "bad.checkpoint") << lines_of(ck, 1) << R"({"index": 3, "status": "converged", "metrics": {}, "seed": [1, 2]})"
                                        << "\n";
    o.checkpoint = (d / "bad.checkpoint").string();
    CHECK_THROWS_WITH(kite::run_sweep(s, pts, o), Catch::Contains("line 2") && Catch::Contains("damaged"));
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

TEST_CASE("A linked product reads as a person writes it: 2.2 x 25 is 55") {
    CHECK(kite::linked_value(2.2, 25.0) == 55.0);
    CHECK(2.2 * 25.0 != 55.0);  // the binary product the rule corrects
    CHECK(kite::linked_value(0.1, 3.0) == 0.3);
    CHECK(kite::linked_value(2.2, 35.0) == 77.0);
    // A product that needs all 17 digits is left alone.
    CHECK(kite::linked_value(1.0 / 3.0, 1.0) == 1.0 / 3.0);
    CHECK(kite::linked_value(0.0, 5.0) == 0.0);
    const auto s = study(R"({"name": "l", "axes": [{"parameter": "AK", "values": [15, 20, 25, 30, 35]}],
                              "links": [{"parameter": "WK", "proportional_to": "AK", "factor": 2.2}]})");
    const auto pts = kite::expand(s);
    const double wk[] = {33, 44, 55, 66, 77};
    for (std::size_t i = 0; i < pts.size(); ++i) CHECK(user(pts[i], "WK") == wk[i]);
    CHECK(kite::to_json(pts[2]).dump().find("\"WK\":55.0,") != std::string::npos);
}

TEST_CASE("The grid and the checkpoint name the kite version first; integer parameters print as integers") {
    const auto d = scratch("version");
    const auto s = study(R"({"name": "v", "axes": [{"parameter": "WLOAD", "values": [70, 90]}]})");
    const auto pts = kite::expand(s);
    kite::SweepOptions o;
    o.checkpoint = (d / "v.checkpoint").string();
    std::atomic<bool> stop{false};
    o.cancel = &stop;
    o.threads = 1;
    o.progress = [&](std::size_t done, std::size_t) { stop = done >= 1; };
    const auto part = kite::run_sweep(s, pts, o);
    REQUIRE_FALSE(part.complete);
    const std::string ck = slurp(o.checkpoint);
    CHECK_THAT(ck, Catch::StartsWith("{\"kite_version\":\"" + std::string(kite::kVersion) + "\","));
    // A checkpoint written by another version is refused.
    std::string other = ck;
    other.replace(other.find(kite::kVersion), std::string(kite::kVersion).size(), "0.0.1");
    std::ofstream(o.checkpoint, std::ios::trunc) << other;
    o.cancel = nullptr;
    o.progress = {};
    o.resume = true;
    CHECK_THROWS_WITH(kite::run_sweep(s, pts, o), Catch::Contains("different study or version"));

    const auto whole = kite::run_sweep(s, pts, {});
    const std::string text = kite::grid_json(s, pts, whole).dump(2);
    CHECK_THAT(text, Catch::StartsWith("{\n  \"kite_version\": \"" + std::string(kite::kVersion) + "\",\n  \"study\""));
    for (const char* integer : {"\"paper_cycles\": 15,", "\"integrator\": 0,", "\"orbit_max_iter\": 40,",
                                "\"max_steps\": 2000000"}) {
        INFO(integer);
        CHECK(text.find(integer) != std::string::npos);
    }
    CHECK(text.find("\"WLOAD\": 70.0,") != std::string::npos);  // a real parameter stays a double
}

TEST_CASE("One evaluation's failure policy and the parallel slots") {
    const kite::PointResult bad = kite::evaluate_guarded([]() -> kite::Result { throw std::runtime_error("boom"); });
    CHECK(bad.status == kite::kInternalErrorStatus);
    CHECK_FALSE(bad.ok);
    CHECK_FALSE(bad.code.has_value());
    CHECK(bad.message == "the evaluation failed: boom");
    const kite::PointResult good = kite::evaluate_guarded([] { return kite::simulate(kite::Params{}, kite::Method::orbit); });
    CHECK(good.ok);
    CHECK(good.status == "converged");
    CHECK(good.code == kite::Status::converged);

    for (const int threads : {0, 1, 2}) {
        std::vector<int> slots(17, -1);
        kite::for_each_slot(slots.size(), threads, [&](std::size_t k) { slots[k] = static_cast<int>(k * k); });
        for (std::size_t k = 0; k < slots.size(); ++k) CHECK(slots[k] == static_cast<int>(k * k));
    }
    // An exception in a task: the other tasks still run, the lowest slot's is rethrown.
    std::vector<int> ran(8, 0);
    CHECK_THROWS_WITH(kite::for_each_slot(ran.size(), 2,
                                          [&](std::size_t k) {
                                              ran[k] = 1;
                                              if (k == 3 || k == 6) throw std::runtime_error("task " + std::to_string(k));
                                          }),
                      "task 3");
    CHECK(std::count(ran.begin(), ran.end(), 1) == 8);
}

TEST_CASE("kite sweep: --threads 0, --quiet, did you mean for a misspelt option, orbit by default") {
    const auto d = scratch("sweep_opts");
    std::ofstream(d / "s.json") << R"({"name": "o", "axes": [{"parameter": "WLOAD", "values": [70, 90]}]})";
    const Run zero = run_kite("sweep s.json --threads 0 --quiet", d);
    CHECK(zero.status == 0);
    CHECK(zero.err.empty());
    CHECK(zero.out.empty());
    CHECK(kite::load_study((d / "s.json").string()).method == kite::Method::orbit);
    const Run loud = run_kite("sweep s.json --threads 2", d);
    CHECK(loud.status == 0);
    CHECK(lines(loud.err) == 1);  // the summary line (no progress line: stderr is not a terminal)
    const Run typo = run_kite("sweep s.json --thread 2", d);
    CHECK(typo.status == 2);
    CHECK(lines(typo.err) == 1);
    CHECK_THAT(typo.err, Catch::Contains("kite sweep: unknown option '--thread'; did you mean '--threads'?"));
    const Run too_many = run_kite("sweep s.json --threads 2000", d);
    CHECK(too_many.status == 2);
    CHECK_THAT(too_many.err, Catch::Contains("--threads"));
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
