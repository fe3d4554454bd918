// Sweeps past one process and sampling designs: shards and their merge, the checkpoint's
// shard, Latin hypercube and Sobol' designs, sampled axes in studies, and the Sobol'
// indices checked against the Ishigami function's analytic values.
#include "support.hpp"

#include "kite/design.hpp"
#include "kite/sensitivity.hpp"
#include "kite/shard.hpp"
#include "kite/sweep.hpp"
#include "kite/version.hpp"

#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <fstream>
#include <set>
#include <string>
#include <vector>

using namespace kite_test;
using Json = nlohmann::ordered_json;

namespace {

kite::Study study(const std::string& text) { return kite::parse_study(Json::parse(text), "test.json"); }

// 3 x 11 points: rows of 11 in chains of 8 and 3, so the shards' chains differ in length.
const char* kStudy = R"({"name": "s", "axes": [{"parameter": "V0", "values": [5, 6, 7]},
    {"parameter": "WLOAD", "range": {"from": 40, "to": 140, "count": 11}}]})";

void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

// Whether the stratum counts are all exactly one.
bool one_each(const std::vector<int>& counts) {
    return std::all_of(counts.begin(), counts.end(), [](int c) { return c == 1; });
}

// Points per stratum of one coordinate, `n` equal strata.
std::vector<int> strata(const kite::UnitPoints& u, std::size_t k, std::size_t n) {
    std::vector<int> c(n, 0);
    for (const auto& row : u) ++c[static_cast<std::size_t>(row[k] * static_cast<double>(n))];
    return c;
}

}  // namespace

TEST_CASE("Shards: every chain in exactly one shard, the shares balanced", "[scale]") {
    const auto s = study(kStudy);
    const auto all = kite::chain_ranges(s);
    REQUIRE(all.size() == 6);
    for (std::size_t n : {1, 2, 3, 5, 7}) {
        INFO("shards: " << n);
        std::vector<int> seen(s.size(), 0);
        std::size_t lo = s.size(), hi = 0;
        for (std::size_t k = 1; k <= n; ++k) {
            std::size_t pts = 0;
            for (const auto& c : kite::shard_chains(s, {k, n})) {
                pts += c.size();
                for (std::size_t i = c.begin; i < c.end; ++i) ++seen[i];
            }
            lo = std::min(lo, pts);
            hi = std::max(hi, pts);
        }
        CHECK(std::all_of(seen.begin(), seen.end(), [](int c) { return c == 1; }));
        if (n <= all.size()) CHECK(hi - lo < kite::kWarmChain);  // within one chain's length
    }
    CHECK(kite::parse_shard("2/3", "--shard").index == 2);
    for (const char* bad : {"0/3", "4/3", "3", "a/b", "1/0", "-1/3", "1/3/4"}) {
        INFO(bad);
        CHECK_THROWS_WITH(kite::parse_shard(bad, "--shard"), Catch::StartsWith(std::string("--shard: '") + bad));
    }
}

TEST_CASE("kite sweep --shard and kite merge: three shards give the single-process grid byte for byte", "[scale]") {
    // The sweeps once, for every section (Catch runs the test's body again for each).
    static const fs::path d = [] {
        const auto dir = scratch("shards");
        write(dir / "s.json", kStudy);
        REQUIRE(run_kite("sweep s.json --output single.json --quiet", dir).status == 0);
        for (int k = 1; k <= 3; ++k) {
            const Run r = run_kite("sweep s.json --shard " + std::to_string(k) + "/3 --threads 1", dir);
            REQUIRE(r.status == 0);
            CHECK_THAT(r.err, Catch::Contains("shard " + std::to_string(k) + "/3"));
            CHECK_FALSE(fs::exists(dir / ("s.shard-" + std::to_string(k) + "-of-3.json.checkpoint")));
        }
        return dir;
    }();
    const Json shard = Json::parse(slurp(d / "s.shard-2-of-3.json"));
    CHECK(shard["shard"]["index"] == 2);
    CHECK(shard["shard"]["count"] == 3);
    CHECK(shard["points"].size() == shard["summary"]["points"].get<std::size_t>());

    // In any order.
    const Run m = run_kite("merge s.json s.shard-3-of-3.json s.shard-1-of-3.json s.shard-2-of-3.json --output m.json", d);
    REQUIRE(m.status == 0);
    CHECK(without_seconds(slurp(d / "m.json")) == without_seconds(slurp(d / "single.json")));
    CHECK(slurp(d / "m.csv") == slurp(d / "single.csv"));

    SECTION("a missing shard is refused with exit status 2, naming it") {
        const Run r = run_kite("merge s.json s.shard-1-of-3.json s.shard-3-of-3.json --output x.json", d);
        CHECK(r.status == 2);
        CHECK_THAT(r.err, Catch::Contains("shard 2/3 is missing"));
        CHECK(lines(r.err) == 1);
        CHECK_FALSE(fs::exists(d / "x.json"));
    }
    SECTION("a duplicated shard is refused with exit status 2, naming it") {
        fs::copy_file(d / "s.shard-1-of-3.json", d / "copy.json", fs::copy_options::overwrite_existing);
        const Run r = run_kite("merge s.json s.shard-1-of-3.json s.shard-2-of-3.json copy.json s.shard-3-of-3.json "
                               "--output x.json", d);
        CHECK(r.status == 2);
        CHECK_THAT(r.err, Catch::Contains("copy.json: shard 1/3 again; s.shard-1-of-3.json holds it already"));
        CHECK_FALSE(fs::exists(d / "x.json"));
    }
    SECTION("a shard of another study, another version or another count is refused, naming it") {
        write(d / "t.json", std::string(kStudy).replace(std::string(kStudy).find("140"), 3, "150"));
        REQUIRE(run_kite("sweep t.json --shard 2/3 --output t2.json --quiet", d).status == 0);
        Run r = run_kite("merge s.json s.shard-1-of-3.json t2.json s.shard-3-of-3.json", d);
        CHECK(r.status == 2);
        CHECK_THAT(r.err, Catch::Contains("t2.json: a shard of a different study"));
        std::string old = slurp(d / "s.shard-2-of-3.json");
        old.replace(old.find(kite::kVersion), std::string(kite::kVersion).size(), "0.0.1");
        write(d / "old.json", old);
        r = run_kite("merge s.json s.shard-1-of-3.json old.json s.shard-3-of-3.json", d);
        CHECK(r.status == 2);
        CHECK_THAT(r.err, Catch::Contains("old.json: a shard of kite 0.0.1"));
        REQUIRE(run_kite("sweep s.json --shard 1/2 --output h.json --quiet", d).status == 0);
        r = run_kite("merge s.json s.shard-1-of-3.json h.json", d);
        CHECK(r.status == 2);
        CHECK_THAT(r.err, Catch::Contains("h.json: shard 1/2 is one of 2 shards"));
        r = run_kite("merge s.json single.json", d);
        CHECK(r.status == 2);
        CHECK_THAT(r.err, Catch::Contains("single.json: not a kitepower shard file"));
    }
}

TEST_CASE("A shard stopped part way resumes to the same shard, and its checkpoint names the shard", "[scale]") {
    const auto d = scratch("shard_resume");
    const auto s = study(kStudy);
    const auto pts = kite::expand(s);
    kite::SweepOptions o;
    o.shard = {2, 3};
    const auto whole = kite::run_sweep(s, pts, o);
    REQUIRE(whole.complete);
    CHECK(whole.evaluated < pts.size());

    o.checkpoint = (d / "c.checkpoint").string();
    std::atomic<bool> stop{false};
    o.cancel = &stop;
    o.progress = [&](std::size_t done, std::size_t) { stop = done >= 4; };
    const auto part = kite::run_sweep(s, pts, o);
    REQUIRE_FALSE(part.complete);
    CHECK_THAT(slurp(o.checkpoint), Catch::Contains(R"("shard":{"index":2,"count":3})"));
    o.cancel = nullptr;
    o.progress = {};
    o.resume = true;
    // Another shard, or the whole study, does not take this checkpoint.
    kite::SweepOptions other = o;
    other.shard = {1, 3};
    CHECK_THROWS_WITH(kite::run_sweep(s, pts, other), Catch::Contains("the checkpoint is of shard 2/3, not of shard 1/3"));
    other.shard = {};
    CHECK_THROWS_WITH(kite::run_sweep(s, pts, other), Catch::Contains("not of the whole study"));
    const auto rest = kite::run_sweep(s, pts, o);
    CHECK(rest.complete);
    CHECK(rest.resumed + rest.evaluated == whole.evaluated);
    CHECK(kite::shard_json(s, pts, rest, o.shard)["points"] == kite::shard_json(s, pts, whole, o.shard)["points"]);
}

TEST_CASE("A checkpoint of another format version is refused with a message that says so", "[scale]") {
    const auto d = scratch("ckpt_version");
    const auto s = study(kStudy);
    const auto pts = kite::expand(s);
    kite::SweepOptions o;
    o.checkpoint = (d / "c.checkpoint").string();
    o.resume = true;
    write(o.checkpoint, R"({"kite_version":"0.2.0","checkpoint":"kitepower sweep checkpoint","version":5,"points":33})"
                        "\n");
    CHECK_THROWS_WITH(kite::run_sweep(s, pts, o),
                      Catch::Contains("format version 5 (kite 0.2.0)") && Catch::Contains("reads version 6 only") &&
                          Catch::Contains("delete it to start the sweep over"));
}

TEST_CASE("Latin hypercube: deterministic for a seed, one point in each stratum of each parameter", "[scale]") {
    const auto a = kite::latin_hypercube(50, 4, 7);
    CHECK(a == kite::latin_hypercube(50, 4, 7));
    CHECK(a != kite::latin_hypercube(50, 4, 8));
    for (std::size_t k = 0; k < 4; ++k) CHECK(one_each(strata(a, k, 50)));
    // The strata pairings differ between parameters (not the diagonal).
    std::size_t same = 0;
    for (const auto& row : a) same += static_cast<std::size_t>(row[0] * 50) == static_cast<std::size_t>(row[1] * 50);
    CHECK(same < 10);
}

TEST_CASE("Sobol' points: deterministic, a net in every parameter and in pairs, scrambled or not", "[scale]") {
    const std::size_t n = 256;  // 2^8
    const auto plain = kite::sobol_points(n, 5, false, 1);
    CHECK(plain[0] == std::vector<double>(5, 0.0));  // the sequence starts at the origin
    CHECK(plain[1] == std::vector<double>(5, 0.5));
    CHECK(plain == kite::sobol_points(n, 5, false, 99));  // unscrambled: the seed does not matter
    const auto s1 = kite::sobol_points(n, 5, true, 1);
    CHECK(s1 == kite::sobol_points(n, 5, true, 1));
    CHECK(s1 != kite::sobol_points(n, 5, true, 2));
    CHECK(s1 != plain);
    for (const auto* u : {&plain, &s1}) {
        for (std::size_t k = 0; k < 5; ++k) CHECK(one_each(strata(*u, k, n)));
        // The first two coordinates form a (0, 8, 2)-net: one point in each of the 2^a x 2^(8-a) boxes.
        for (std::size_t a = 0; a <= 8; ++a) {
            const std::size_t nx = std::size_t{1} << a, ny = n / nx;
            std::vector<int> c(n, 0);
            for (const auto& row : *u)
                ++c[static_cast<std::size_t>(row[0] * static_cast<double>(nx)) * ny +
                    static_cast<std::size_t>(row[1] * static_cast<double>(ny))];
            INFO("boxes " << nx << " x " << ny);
            CHECK(one_each(c));
        }
    }
    // Saltelli: for each base row, A, A with one coordinate from B (each in turn), then B.
    const auto sal = kite::saltelli_points(8, 3, true, 1);
    const auto ab = kite::sobol_points(8, 6, true, 1);
    REQUIRE(sal.size() == 8 * 5);
    for (std::size_t j = 0; j < 8; ++j) {
        const std::vector<double> A(ab[j].begin(), ab[j].begin() + 3), B(ab[j].begin() + 3, ab[j].end());
        CHECK(sal[j * 5] == A);
        CHECK(sal[j * 5 + 4] == B);
        for (std::size_t i = 0; i < 3; ++i) {
            std::vector<double> abi = A;
            abi[i] = B[i];
            CHECK(sal[j * 5 + 1 + i] == abi);
        }
    }
}

TEST_CASE("A sampled axis in a study: values over the ranges, combined with other axes, checked", "[scale]") {
    const auto s = study(R"({"name": "mc", "axes": [{"parameter": "V0", "values": [5, 7]},
        {"sample": {"design": "latin_hypercube", "points": 10, "seed": 3,
                    "parameters": [{"parameter": "WLOAD", "from": 50, "to": 150},
                                   {"parameter": "alpha_asc", "from": 15, "to": 25}]}}]})");
    REQUIRE(s.size() == 20);
    CHECK(s.chain_length() == 1);  // a sampled innermost axis is not warm-started
    const auto pts = kite::expand(s);
    std::set<int> strata_w;
    for (std::size_t i = 0; i < 10; ++i) {
        const double w = kite::get_user(pts[i], *kite::find_param("WLOAD"));
        CHECK(w >= 50);
        CHECK(w < 150);
        strata_w.insert(static_cast<int>((w - 50) / 10));
        // The second value of V0 repeats the same sample.
        CHECK(kite::get_user(pts[10 + i], *kite::find_param("WLOAD")) == w);
    }
    CHECK(strata_w.size() == 10);
    CHECK(kite::parse_study(s.json, "again.json").groups[1].axes[0].values == s.groups[1].axes[0].values);

    const auto fails = [](const std::string& sample) {
        return [sample] {
            study(R"({"name": "x", "axes": [{"sample": )" + sample + "}]}");
        };
    };
    CHECK_THROWS_WITH(fails(R"({"design": "sobl", "points": 4, "parameters": [{"parameter": "V0", "from": 4, "to": 8}]})")(),
                      Catch::Contains("axes[0].sample.design: unknown design 'sobl'; did you mean 'sobol'?"));
    CHECK_THROWS_WITH(fails(R"({"design": "sobol", "points": 4, "parameters": [{"parameter": "V0", "from": 8, "to": 4}]})")(),
                      Catch::Contains("parameters[0].to: expected a number above from = 8"));
    CHECK_THROWS_WITH(fails(R"({"design": "sobol", "points": 4, "parameters": [{"parameter": "V0", "from": 4, "to": 80}]})")(),
                      Catch::Contains("parameters[0].to: V0 = 80 is out of range"));
    CHECK_THROWS_WITH(fails(R"({"design": "sobol", "points": 4, "parameters": [{"parameter": "paper_cycles", "from": 4, "to": 8}]})")(),
                      Catch::Contains("paper_cycles takes whole numbers"));
    CHECK_THROWS_WITH(fails(R"({"design": "latin_hypercube", "points": 4, "scramble": true, "parameters": [{"parameter": "V0", "from": 4, "to": 8}]})")(),
                      Catch::Contains("sample.scramble: a Latin hypercube is not scrambled"));
    CHECK_THROWS_WITH(fails(R"({"design": "sobol", "points": 0, "parameters": [{"parameter": "V0", "from": 4, "to": 8}]})")(),
                      Catch::Contains("sample.points"));
}

namespace {

// The Ishigami function, f = sin x1 + a sin^2 x2 + b x3^4 sin x1, x_i uniform on [-pi, pi],
// as the sweep engine's evaluator: each x_i maps linearly from a parameter's sampled range.
constexpr double kA = 7.0, kB = 0.1, kPi = 3.14159265358979323846;
const char* kIshigami = R"({"name": "ishigami", "axes": [{"sample": {"design": "saltelli", "points": 4096,
    "seed": 5, "scramble": true, "parameters": [{"parameter": "alpha_L0", "from": -10, "to": 10},
    {"parameter": "CD0", "from": 0, "to": 1}, {"parameter": "e0", "from": 0.2, "to": 1}]}}],
    "sensitivity": {"metrics": ["cp"], "bootstrap": 500, "confidence": 0.95, "seed": 3}})";

kite::Result ishigami(const kite::Params& p) {
    const auto x = [&](const char* name, double from, double to) {
        return -kPi + 2.0 * kPi * (kite::get_user(p, *kite::find_param(name)) - from) / (to - from);
    };
    const double x1 = x("alpha_L0", -10, 10), x2 = x("CD0", 0, 1), x3 = x("e0", 0.2, 1);
    kite::Result r;
    r.status = kite::Status::converged;
    r.metrics.set("cp", std::sin(x1) + kA * std::sin(x2) * std::sin(x2) + kB * std::pow(x3, 4) * std::sin(x1));
    return r;
}

}  // namespace

TEST_CASE("Sobol' indices of the Ishigami function, through the sweep engine, hold the analytic values", "[scale]") {
    const auto s = study(kIshigami);
    const auto pts = kite::expand(s);
    REQUIRE(pts.size() == 4096 * 5);
    kite::SweepOptions o;
    o.evaluator = [](const kite::Params& p, kite::Method, const kite::OrbitSeed*, kite::OrbitSeed*) {
        return ishigami(p);
    };
    const auto run = kite::run_sweep(s, pts, o);
    REQUIRE(run.complete);
    const auto r = kite::sensitivity(s, run);
    REQUIRE(r.metrics.size() == 1);
    const auto& m = r.metrics[0];
    CHECK(m.rows == 4096);
    CHECK(m.dropped == 0);

    // Analytic values (Sobol' and Levitan 1999): V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2.
    const double pi4 = std::pow(kPi, 4), pi8 = pi4 * pi4;
    const double v1 = 0.5 * std::pow(1.0 + kB * pi4 / 5.0, 2), v2 = kA * kA / 8.0;
    const double v13 = kB * kB * pi8 * (1.0 / 18.0 - 1.0 / 50.0);
    const double v = v1 + v2 + v13;
    const double first[3] = {v1 / v, v2 / v, 0.0}, total[3] = {(v1 + v13) / v, v2 / v, v13 / v};
    CHECK(m.variance == Approx(v).epsilon(0.02));
    for (std::size_t i = 0; i < 3; ++i) {
        INFO("x" << i + 1 << ": S = " << m.first[i].value << " [" << m.first[i].low << ", " << m.first[i].high
                 << "] (analytic " << first[i] << "), ST = " << m.total[i].value << " [" << m.total[i].low << ", "
                 << m.total[i].high << "] (analytic " << total[i] << ")");
        CHECK(m.first[i].low <= first[i]);
        CHECK(first[i] <= m.first[i].high);
        CHECK(m.total[i].low <= total[i]);
        CHECK(total[i] <= m.total[i].high);
        // The intervals are informative: narrower than 0.1.
        CHECK(m.first[i].high - m.first[i].low < 0.1);
        CHECK(m.total[i].high - m.total[i].low < 0.1);
    }
    // The same on two threads and as JSON: deterministic.
    o.threads = 2;
    const auto again = kite::sensitivity(s, kite::run_sweep(s, pts, o));
    CHECK(kite::sensitivity_json(s, again)["metrics"] == kite::sensitivity_json(s, r)["metrics"]);
    CHECK_THAT(kite::sensitivity_csv(r), Catch::StartsWith("metric,parameter,first,first_low,first_high,total,"));
}

TEST_CASE("kite sensitivity: indices from a small Saltelli study, and from its grid", "[scale]") {
    const auto d = scratch("sensitivity");
    write(d / "s.json", R"({"name": "sa", "axes": [{"sample": {"design": "saltelli", "points": 8, "scramble": true,
        "parameters": [{"parameter": "WLOAD", "from": 60, "to": 100}, {"parameter": "V0", "from": 5.5, "to": 6.5}]}}],
        "sensitivity": {"metrics": ["cp", "power_W"], "bootstrap": 50}})");
    const Run r = run_kite("sensitivity s.json --threads 2", d);
    REQUIRE(r.status == 0);
    CHECK_THAT(r.err, Catch::Contains("32 evaluations"));
    const Json j = Json::parse(slurp(d / "sa.sensitivity.json"));
    CHECK(j["design"]["evaluations"] == 32);
    REQUIRE(j["metrics"].size() == 2);
    CHECK(j["metrics"][1]["metric"] == "power_W");
    CHECK(j["metrics"][0]["indices"][0]["parameter"] == "WLOAD");
    CHECK(lines(slurp(d / "sa.sensitivity.csv")) == 5);
    CHECK(fs::exists(d / "sa.grid.json"));
    // From the grid: the same indices.
    const Run again = run_kite("sensitivity s.json --from-grid sa.grid.json --output b.json --quiet", d);
    REQUIRE(again.status == 0);
    CHECK(Json::parse(slurp(d / "b.json"))["metrics"] == j["metrics"]);
    // Only a Saltelli study.
    write(d / "p.json", R"({"name": "p", "axes": [{"parameter": "V0", "values": [5, 6]}]})");
    const Run bad = run_kite("sensitivity p.json", d);
    CHECK(bad.status == 2);
    CHECK_THAT(bad.err, Catch::Contains("p.json: axes: a sensitivity study has one axis, a sample with \"design\": \"saltelli\""));
}
