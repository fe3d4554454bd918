// The optimisation layer: optima against scans and random sampling, honest handling of
// failures and exceptions, determinism across threads, warm-started continuation, and
// clear errors for bad studies (library and the real `kite optimize`).
//
// The scan and random-sampling benchmarks use the orbit method, the one meant for design
// studies (Newton on the periodic orbit, about 2 ms an evaluation). The other studies use
// the converged method at dt = 8 ms and orbit_rtol = 1e-7 or 1e-6 to keep the suite quick:
// cp then agrees with the default settings (2 ms, 1e-9) to better than 1e-6 relative (the
// core's fourth-order test), far below the 0.1 % these tests ask for. A benchmark always
// uses the same settings as the optimisation it judges.
#include <catch2/catch.hpp>

#include "kite/optimize.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <sys/wait.h>

namespace fs = std::filesystem;
using nlohmann::ordered_json;
using namespace kite;

namespace {

const char* kFastBase = R"({"dt": 0.008, "orbit_rtol": 1e-6})";

opt::Study study_from(const std::string& text) { return opt::parse_study(ordered_json::parse(text), "test.json"); }

std::string error_of(const std::string& text) {
    try {
        study_from(text);
    } catch (const InputError& e) {
        return e.what();
    }
    return "(no error)";
}

// A well-formed study over WLOAD alone, to be modified by the bad-study cases.
std::string load_study(const std::string& global = R"({"algorithm": "GN_DIRECT_L", "max_evaluations": 25})",
                       const std::string& local = R"({"algorithm": "LN_BOBYQA", "max_evaluations": 30, "xtol": 1e-5, "ftol_rel": 1e-9, "initial_step": 0.05})") {
    return std::string(R"({"method": "orbit", "base": )") + kFastBase +
           R"(, "variables": [{"name": "WLOAD", "lower": 20, "upper": 180}], "objective": "cp", "global": )" + global +
           R"(, "local": )" + local + "}";
}

// Four variables and the tether that must never push.
const char* kTensionStudy = R"({
  "method": "orbit",
  "base": {"dt": 0.008, "orbit_rtol": 1e-6},
  "variables": [
    {"name": "WLOAD", "lower": 40, "upper": 200},
    {"name": "WCTR", "lower": 50, "upper": 500},
    {"name": "alpha_asc", "lower": 10, "upper": 30},
    {"name": "alpha_dsc", "lower": -30, "upper": 0}],
  "objective": "cp",
  "constraints": ["tension_min_N >= 0"],
  "global": {"algorithm": "GN_ISRES", "max_evaluations": 200},
  "local": {"algorithm": "LN_COBYLA", "max_evaluations": 80, "initial_step": 0.05},
  "starts": 2,
  "seed": 7
})";

std::string slurp(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

fs::path scratch(const std::string& name) {
    const fs::path d = fs::temp_directory_path() / ("kite_opt_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

struct Run {
    int status;
    std::string out, err;
};

Run kite_cli(const std::string& args, const fs::path& dir) {
    const std::string cmd = "cd '" + dir.string() + "' && '" KITE_EXE "' " + args + " > out.txt 2> err.txt";
    const int raw = std::system(cmd.c_str());
    return {WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, slurp(dir / "out.txt"), slurp(dir / "err.txt")};
}

opt::RunOptions opts(int threads, opt::Evaluator evaluate = {}) {
    opt::RunOptions o;
    o.threads = threads;
    o.evaluate = std::move(evaluate);
    return o;
}

// The outcome without its timing figures, for comparing runs.
std::string without_timing(ordered_json j) {
    j.erase("seconds");
    return j.dump();
}

}  // namespace

TEST_CASE("Optimum load at the baseline is within 0.1 % of a 200-point scan, in at most 60 evaluations") {
    const opt::Study s = study_from(load_study());
    double scan_best = 0.0;
    for (int i = 0; i < 200; ++i) {
        const double w = 20.0 + (180.0 - 20.0) * i / 199.0;
        const opt::Evaluation e = opt::evaluate_point(s, {w});
        if (e.feasible) scan_best = std::max(scan_best, *e.objective);
    }
    REQUIRE(scan_best > 0.07);

    const opt::Outcome o = opt::optimize(s);
    REQUIRE(o.best);
    INFO("optimum cp " << *o.history[*o.best].objective << " at WLOAD " << o.history[*o.best].x[0] << ", scan best "
                       << scan_best << ", evaluations " << o.history.size());
    CHECK(o.history.size() <= 60);
    CHECK(*o.history[*o.best].objective >= scan_best * (1.0 - 1e-3));
    CHECK(o.history[*o.best].x[0] > 95.0);  // the peak lies near 107 N, well inside the bounds
    CHECK(o.history[*o.best].x[0] < 120.0);
}

TEST_CASE("With four variables and tension_min_N >= 0 the optimum is feasible and beats 300 random points") {
    const opt::Study s = study_from(kTensionStudy);
    std::mt19937_64 rng(12345);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::optional<double> random_best;
    int random_feasible = 0;
    for (int i = 0; i < 300; ++i) {
        std::vector<double> x;
        for (const auto& v : s.variables) x.push_back(v.lower + u(rng) * (v.upper - v.lower));
        const opt::Evaluation e = opt::evaluate_point(s, x);
        if (!e.feasible) continue;
        ++random_feasible;
        if (!random_best || *e.objective > *random_best) random_best = e.objective;
    }
    REQUIRE(random_feasible > 0);

    const opt::Outcome o = opt::optimize(s, opts(2));
    REQUIRE(o.best);
    const opt::Evaluation& b = o.history[*o.best];
    INFO("optimum cp " << *b.objective << ", best of " << random_feasible << " feasible random points " << *random_best
                       << ", evaluations " << o.history.size());
    CHECK(b.feasible);
    CHECK(*b.metrics.get("tension_min_N") >= 0.0);
    CHECK(*b.objective >= *random_best);
    CHECK(!o.baseline.feasible);  // the paper's design lets the rigid tether push (about -200 N)
}

TEST_CASE("A failed evaluation counts as infeasible and never becomes a good objective value") {
    opt::Study s = study_from(load_study());
    // An evaluator that fails above 100 N, but reports a tempting cp with the failure.
    const opt::Evaluator lying = [](const Params& p, Method m) {
        Result r = simulate(p, m);
        if (p.WLOAD > 100.0) {
            r.status = Status::not_converged;
            r.message = "test: pretend the orbit did not converge";
            r.metrics = Metrics();
            r.metrics.set("cp", 10.0);
            r.metrics.set("power_W", 1e6);
        }
        return r;
    };
    const opt::Outcome o = opt::optimize(s, opts(0, lying));
    REQUIRE(o.best);
    CHECK(o.history[*o.best].x[0] <= 100.0);
    CHECK(*o.history[*o.best].objective < 0.08);
    int failed = 0;
    for (const auto& e : o.history)
        if (e.x[0] > 100.0) {
            ++failed;
            CHECK(!e.feasible);
            CHECK(!e.objective);
            CHECK(e.status_text == "not_converged");
        }
    CHECK(failed > 0);
    // The optimum then sits at the edge of what succeeds.
    CHECK(o.history[*o.best].x[0] > 98.0);

    SECTION("also with a native-constraint algorithm and a constraint") {
        s = study_from(R"({"base": {"dt": 0.008, "orbit_rtol": 1e-7},
            "variables": [{"name": "WLOAD", "lower": 20, "upper": 180}], "objective": "cp",
            "constraints": ["tension_min_N <= 0"],
            "local": {"algorithm": "LN_COBYLA", "max_evaluations": 40, "initial_step": 0.1}})");
        const opt::Outcome c = opt::optimize(s, opts(0, lying));
        REQUIRE(c.best);
        CHECK(c.history[*c.best].x[0] <= 100.0);
        for (const auto& e : c.history)
            if (e.x[0] > 100.0) CHECK(!e.feasible);
    }
}

TEST_CASE("A design the core refuses is an infeasible evaluation, not an error") {
    // Overlapping boxes: some points have theta_asc above theta_dsc, which finalize() rejects.
    const opt::Study s = study_from(R"({"base": {"dt": 0.008, "orbit_rtol": 1e-7},
        "variables": [{"name": "theta_asc", "lower": -30, "upper": 20}, {"name": "theta_dsc", "lower": 10, "upper": 30}],
        "objective": "power_W", "global": {"algorithm": "GN_DIRECT_L", "max_evaluations": 30}})");
    const opt::Evaluation bad = opt::evaluate_point(s, {15.0, 12.0});
    CHECK(bad.status_text == "invalid_parameters");
    CHECK(!bad.feasible);
    CHECK(bad.message.find("theta_asc") != std::string::npos);
    const opt::Outcome o = opt::optimize(s);
    REQUIRE(o.best);
    const auto& b = o.history[*o.best];
    CHECK(b.x[0] < b.x[1]);
}

TEST_CASE("An exception inside one evaluation is an internal_error evaluation, infeasible, and the run goes on") {
    // The batch failure policy (evaluate_guarded), the same as a sweep's: from the sixth
    // evaluation on, every third throws.
    const auto thrower = [] {
        auto calls = std::make_shared<std::atomic<int>>(0);
        return opt::Evaluator([calls](const Params& p, Method m) {
            const int n = ++*calls;
            if (n > 5 && n % 3 == 0) throw std::runtime_error("test: evaluator exploded");
            return simulate(p, m);
        });
    };
    // Global phase (serial), local starts (parallel), and a native constraint callback.
    for (const std::string& text :
         {load_study(), load_study(R"({"algorithm": "GN_DIRECT_L", "max_evaluations": 3})"),
          std::string(R"({"base": {"dt": 0.008, "orbit_rtol": 1e-7}, "variables": [{"name": "WLOAD", "lower": 20, "upper": 180}],
             "objective": "cp", "constraints": ["tension_max_N <= 5000"],
             "local": {"algorithm": "LN_COBYLA", "max_evaluations": 30}, "starts": 3})")}) {
        const opt::Study s = study_from(text);
        opt::Outcome o;
        REQUIRE_NOTHROW(o = opt::optimize(s, opts(2, thrower())));
        int internal = 0;
        for (const auto& e : o.history) {
            if (e.status_text != "internal_error") continue;
            ++internal;
            CHECK_FALSE(e.feasible);
            CHECK_FALSE(e.succeeded);
            CHECK_FALSE(e.objective);
            CHECK(e.message == "the evaluation failed: test: evaluator exploded");
        }
        CHECK(internal > 0);
        CHECK(o.history.size() > 10);  // it went on past the first failure
        REQUIRE(o.best);
        CHECK(o.history[*o.best].status_text == "converged");
        const auto j = opt::outcome_to_json(s, o);
        bool recorded = false;
        for (const auto& h : j["history"])
            recorded = recorded || (h["status"] == "internal_error" && h["feasible"] == false &&
                                    h["message"] == "the evaluation failed: test: evaluator exploded");
        CHECK(recorded);
    }
}

TEST_CASE("The same study and seed give the same outcome on 1 and 2 threads") {
    const opt::Study s = study_from(R"({"method": "orbit", "base": {"orbit_rtol": 1e-7},
        "variables": [{"name": "WLOAD", "lower": 40, "upper": 160}, {"name": "WCTR", "lower": 100, "upper": 500}],
        "objective": "power_W", "constraints": ["arm_angle_max_deg <= 40"],
        "local": {"algorithm": "LN_SBPLX", "max_evaluations": 25}, "starts": 4, "seed": 42})");
    const auto one = opt::outcome_to_json(s, opt::optimize(s, opts(1)));
    const auto two = opt::outcome_to_json(s, opt::optimize(s, opts(2)));
    CHECK(without_timing(one) == without_timing(two));
    CHECK(one["history"].size() > 25);  // the starts really ran
    // The random starts differ from each other and from the study's start.
    CHECK(one["phases"][1]["from"] != one["phases"][2]["from"]);
}

TEST_CASE("A continuation warm-starts each step from the previous optimum and writes a sweep-format grid") {
    const opt::Study s = study_from(R"({"base": {"dt": 0.008, "orbit_rtol": 1e-6},
        "variables": [{"name": "WLOAD", "lower": 20, "upper": 250, "start": 80}], "objective": "cp",
        "local": {"algorithm": "LN_BOBYQA", "max_evaluations": 30, "xtol": 1e-4, "initial_step": 0.05},
        "continuation": {"parameter": "V0", "values": [5, 6, 7]}})");
    const auto steps = opt::run_continuation(s);
    REQUIRE(steps.size() == 3);
    for (std::size_t i = 0; i < steps.size(); ++i) {
        REQUIRE(steps[i].outcome.best);
        const auto& best = steps[i].outcome.history[*steps[i].outcome.best];
        CHECK(best.params.V0 == Approx(5.0 + static_cast<double>(i)));
        if (i > 0) {
            const auto& prev = steps[i - 1].outcome.history[*steps[i - 1].outcome.best];
            CHECK(steps[i].outcome.phases.at(0).x0 == prev.x);
            CHECK(best.x[0] > prev.x[0]);  // more wind, more load at the optimum
        }
    }
    const auto grid = opt::grid_json(s, steps);
    CHECK(grid.begin().key() == "kite_version");
    REQUIRE(grid["points"].size() == 3);
    CHECK(grid["summary"]["points"] == 3);
    CHECK(grid["summary"]["converged"] == 3);
    CHECK(grid["summary"]["failed"] == 0);
    CHECK(grid["points"][1]["parameters"]["V0"] == 6.0);
    CHECK(grid["points"][1]["parameters"].size() == registry().size());
    CHECK(grid["points"][1]["status"] == "converged");
    CHECK(grid["points"][1]["metrics"].contains("power_W"));
    const std::string csv = opt::grid_csv(s, steps);
    CHECK(std::count(csv.begin(), csv.end(), '\n') == 4);
    CHECK(csv.rfind("index,V0,WLOAD,status,power_W,cp,", 0) == 0);
    CHECK(csv.find("\n1,6.0,") != std::string::npos);
}

TEST_CASE("Bad studies get one clear line naming the file, the key, the value and what is allowed") {
    struct Case {
        std::string text;
        std::vector<std::string> says;
    };
    const std::string ok = load_study();
    auto with = [&](const std::string& from, const std::string& to) {
        std::string t = ok;
        const auto at = t.find(from);
        REQUIRE(at != std::string::npos);
        return t.replace(at, from.size(), to);
    };
    const std::vector<Case> cases{
        {with(R"("name": "WLOAD")", R"("name": "WLAOD")"), {"test.json", "variables[0].name", "WLAOD", "WLOAD"}},
        {with(R"("lower": 20, "upper": 180)", R"("lower": 200, "upper": 180)"),
         {"test.json", "variables[0].lower", "200", "below upper = 180"}},
        {with(R"("lower": 20)", R"("lower": -5)"), {"variables[0].lower", "-5", "[0, 100000]"}},
        {with(R"("algorithm": "GN_DIRECT_L")", R"("algorithm": "GN_DIRECTL")"),
         {"global.algorithm", "GN_DIRECTL", "allowed:", "GN_DIRECT_L", "LN_COBYLA", "LN_BOBYQA"}},
        {with(R"("algorithm": "LN_BOBYQA")", R"("algorithm": "LD_SLSQP")"), {"local.algorithm", "LD_SLSQP", "derivatives"}},
        {with(R"("objective": "cp")", R"("objective": "cp", "constraints": ["tension_minimum_N >= 0"])"),
         {"constraints[0]", "tension_minimum_N", "allowed:", "tension_min_N"}},
        {with(R"("objective": "cp")", R"("objective": "cp", "constraints": ["tension_min_N > 0"])"),
         {"constraints[0]", "METRIC >= NUMBER"}},
        {with(R"("objective": "cp")", R"("objective": "torque")"), {"objective", "torque", "cp, power_W"}},
        {with(R"("objective": "cp")", R"("objective": "cp", "seeds": 3)"),
         {"test.json: seeds: unknown key 'seeds'; did you mean 'seed'?", "allowed keys: description, base,"}},
        {with(R"("method": "orbit")", R"("method": "fast")"), {"test.json: method: unknown method 'fast'", "orbit"}},
        {with(R"("max_evaluations": 25)", R"("max_evaluations": 0)"), {"global.max_evaluations", "0", "[1, 1000000]"}},
        {with(R"("upper": 180})", R"("upper": 180, "start": 190})"), {"variables[0].start", "190", "[20, 180]"}},
        {with(R"({"dt": 0.008,)", R"({"dt": 0.008, "theta_asc": 30,)"), {"base", "theta_asc", "theta_dsc"}},
    };
    for (const auto& c : cases) {
        const std::string msg = error_of(c.text);
        INFO(msg);
        CHECK(msg.find('\n') == std::string::npos);
        for (const auto& s : c.says) CHECK(msg.find(s) != std::string::npos);
    }
}

TEST_CASE("kite optimize writes the documented output and exits 2 on a bad study with nothing written") {
    const auto d = scratch("cli");
    std::ofstream(d / "study.json") << R"({"base": {"dt": 0.008, "orbit_rtol": 1e-7},
        "variables": [{"name": "WLOAD", "lower": 60, "upper": 140}], "objective": "cp",
        "constraints": ["tension_max_N <= 5000"],
        "local": {"algorithm": "LN_BOBYQA", "max_evaluations": 12}})";
    const Run r = kite_cli("optimize study.json --threads 2 --output out.json --grid grid.json", d);
    INFO(r.err);
    REQUIRE(r.status == 0);
    CHECK(r.out.empty());
    const auto j = nlohmann::json::parse(slurp(d / "out.json"));
    for (const char* key : {"study", "best", "result", "evaluations", "history", "baseline", "phases"}) CHECK(j.contains(key));
    CHECK(j["study"]["objective"] == "cp");
    CHECK(j["best"]["parameters"]["WLOAD"].get<double>() >= 60.0);
    CHECK(j["best"]["metrics"]["cp"] == j["best"]["objective"]);
    CHECK(j["evaluations"] == j["history"].size());
    CHECK(j["history"][0].contains("parameters"));
    CHECK(j["history"][0]["parameters"].size() == 1);
    CHECK(j["history"][0].contains("feasible"));
    CHECK(j["history"][0]["status"] == "converged");
    CHECK(nlohmann::json::parse(slurp(d / "grid.json"))["points"].size() == 1);
    CHECK(fs::exists(d / "grid.csv"));
    CHECK(r.err.find("best:") != std::string::npos);
    CHECK(r.err.find("baseline:") != std::string::npos);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);  // one summary line
    // kite_version first; the counters as integers.
    const std::string out_text = slurp(d / "out.json");
    CHECK(out_text.rfind("{\n  \"kite_version\": \"0.2.0\",\n  \"study\"", 0) == 0);
    CHECK(slurp(d / "grid.json").rfind("{\n  \"kite_version\": \"0.2.0\",\n  \"study\"", 0) == 0);
    CHECK(j["evaluations"].is_number_integer());
    CHECK(j["best"]["evaluation"].is_number_integer());
    CHECK(j["phases"][0]["evaluations"].is_number_integer());
    CHECK(j["best"]["parameters"]["paper_cycles"].is_number_integer());
    CHECK(j["best"]["parameters"]["max_steps"].is_number_integer());
    CHECK(j["best"]["parameters"]["WLOAD"].is_number_float());
    CHECK(j["study"].contains("method") == false);  // orbit by default
    CHECK(j["best"]["status"] == "converged");

    // --threads 0 (one per core) and --quiet: nothing on stderr, the outcome on stdout.
    const Run quiet = kite_cli("optimize study.json --threads 0 --quiet", d);
    CHECK(quiet.status == 0);
    CHECK(quiet.err.empty());
    CHECK(nlohmann::json::parse(quiet.out)["kite_version"] == "0.2.0");
    const Run typo = kite_cli("optimize study.json --qiuet", d);
    CHECK(typo.status == 2);
    CHECK(typo.err.find("kite optimize: unknown option '--qiuet'; did you mean '--quiet'?") != std::string::npos);

    std::ofstream(d / "bad.json") << R"({"variables": [{"name": "WLOAD", "lower": 60, "upper": 140}], "objective": "cp",
        "local": {"algorithm": "LN_NOSUCH"}})";
    const Run bad = kite_cli("optimize bad.json --output bad_out.json", d);
    CHECK(bad.status == 2);
    CHECK(bad.err.find("bad.json: local.algorithm: unknown algorithm 'LN_NOSUCH'") != std::string::npos);
    CHECK(bad.err.find("allowed: GN_DIRECT, ") != std::string::npos);
    CHECK(std::count(bad.err.begin(), bad.err.end(), '\n') == 1);
    CHECK(!fs::exists(d / "bad_out.json"));

    // The four kinds of bad study (unknown parameter, bounds, algorithm, metric), end to end.
    const std::vector<std::pair<std::string, std::string>> bad_cases{
        {R"({"variables": [{"name": "WLOADS", "lower": 60, "upper": 140}], "objective": "cp", "local": {"algorithm": "LN_BOBYQA"}})",
         "variables[0].name: unknown parameter 'WLOADS'; did you mean 'WLOAD'?"},
        {R"({"variables": [{"name": "WLOAD", "lower": 160, "upper": 140}], "objective": "cp", "local": {"algorithm": "LN_BOBYQA"}})",
         "variables[0].lower: 160 must be below upper = 140"},
        {R"({"variables": [{"name": "WLOAD", "lower": 60, "upper": 140}], "objective": "cp", "global": {"algorithm": "DIRECT"}})",
         "global.algorithm: unknown algorithm 'DIRECT'; did you mean 'GN_DIRECT'"},
        {R"({"variables": [{"name": "WLOAD", "lower": 60, "upper": 140}], "objective": "cp", "constraints": ["tension_N >= 0"], "local": {"algorithm": "LN_BOBYQA"}})",
         "constraints[0]: 'tension_N >= 0': unknown metric 'tension_N' (allowed: power_W, cp,"},
        {R"({"variables": [{"name": "WLOAD", "lower": 60, "upper": 140}], "objective": "cp", "constraints": ["tension_mim_N >= 0"], "local": {"algorithm": "LN_BOBYQA"}})",
         "constraints[0]: 'tension_mim_N >= 0': unknown metric 'tension_mim_N'; did you mean 'tension_min_N' or "
         "'tension_max_N'? (allowed: power_W, cp,"}};
    for (const auto& [text, says] : bad_cases) {
        std::ofstream(d / "bad2.json") << text;
        const Run b = kite_cli("optimize bad2.json --output bad2_out.json", d);
        INFO(b.err);
        CHECK(b.status == 2);
        CHECK(b.err.find("kite optimize: bad2.json: " + says) != std::string::npos);
        CHECK(std::count(b.err.begin(), b.err.end(), '\n') == 1);
        CHECK(!fs::exists(d / "bad2_out.json"));
    }

    const Run unwritable = kite_cli("optimize study.json --output no/such/dir/out.json", d);
    CHECK(unwritable.status == 2);
    CHECK(unwritable.err.find("no/such/dir/out.json") != std::string::npos);
    CHECK(unwritable.out.empty());

    std::ofstream(d / "huge.json") << R"({"variables": [{"name": "WLOAD", "lower": 1e999, "upper": 140}]})";
    std::ofstream(d / "broken.json") << R"({"variables": [)";
    for (const char* f : {"huge.json", "broken.json"}) {
        const Run b = kite_cli(std::string("optimize ") + f, d);
        INFO(b.err);
        CHECK(b.status == 2);
        CHECK(b.err.find(std::string(f) + ": malformed JSON: ") != std::string::npos);
    }

    const Run missing = kite_cli("optimize nosuch.json", d);
    CHECK(missing.status == 2);
    CHECK(missing.err.find("nosuch.json") != std::string::npos);
}

TEST_CASE("The shipped studies and the complete example in docs/formats.md are valid studies") {
    const fs::path dir = fs::path(KITE_SOURCE_DIR) / "studies" / "optimize";
    int n = 0;
    for (const auto& f : fs::directory_iterator(dir)) {
        if (f.path().extension() != ".json") continue;
        INFO(f.path().string());
        CHECK_NOTHROW(opt::load_study(f.path().string()));
        ++n;
    }
    CHECK(n >= 3);

    const std::string readme = slurp(fs::path(KITE_SOURCE_DIR) / "docs" / "formats.md");
    const auto section = readme.find("## Optimisation studies");
    REQUIRE(section != std::string::npos);
    const auto open = readme.find("```json\n", section);
    const auto close = readme.find("```\n", open + 8);
    REQUIRE(open != std::string::npos);
    REQUIRE(close != std::string::npos);
    auto example = ordered_json::parse(readme.substr(open + 8, close - open - 8));
    CHECK_NOTHROW(opt::parse_study(example, "formats.md example", dir.string()));
    auto shipped = ordered_json::parse(slurp(dir / "design_v6.json"));
    example.erase("description");
    shipped.erase("description");
    CHECK(example == shipped);
    for (const char* key : {"description", "base", "method", "variables", "objective", "constraints", "global", "local",
                            "starts", "seed", "continuation", "algorithm", "max_evaluations", "xtol", "ftol_rel",
                            "ftol_abs", "stop_value", "initial_step"}) {
        INFO(key);
        CHECK(readme.find(std::string("`") + key + "`") != std::string::npos);
    }
    for (const auto& a : opt::algorithm_names()) {
        INFO(a);
        CHECK((readme.find("`" + a + "`") != std::string::npos || a.find("_NOSCAL") != std::string::npos));
    }
}

TEST_CASE("Every offered algorithm runs on one and on two variables, with and without constraints") {
    // An analytic stand-in for the simulator: cp peaks at WLOAD = 110 N, WCTR = 250 N; the
    // "tension" constraint cuts the peak off (feasible for WCTR >= 300 N).
    const opt::Evaluator bowl = [](const Params& p, Method) {
        Result r;
        r.status = Status::converged;
        const double a = (p.WLOAD - 110.0) / 100.0, b = (p.WCTR - 250.0) / 500.0;
        r.metrics.set("power_W", 1000.0 * (1.0 - a * a - b * b));
        r.metrics.set("cp", 0.08 * (1.0 - a * a - b * b));
        r.metrics.set("tension_min_N", p.WCTR - 300.0);
        return r;
    };
    for (const auto& algorithm : opt::algorithm_names()) {
        const bool global = algorithm.starts_with("GN_");
        for (const bool two : {false, true}) {
            for (const bool constrained : {false, true}) {
                if (constrained && !two) continue;
                std::string text = std::string(R"({"variables": [{"name": "WLOAD", "lower": 20, "upper": 200})") +
                                   (two ? R"(, {"name": "WCTR", "lower": 0, "upper": 600})" : "") + R"(], "objective": "cp")" +
                                   (constrained ? R"(, "constraints": ["tension_min_N >= 0"])" : "") + ", \"" +
                                   (global ? "global" : "local") + R"(": {"algorithm": ")" + algorithm +
                                   R"(", "max_evaluations": 300}, "seed": 3})";
                INFO(algorithm << (two ? ", two variables" : ", one variable") << (constrained ? ", constrained" : ""));
                if (algorithm == "LN_NEWUOA_BOUND" && !two) {
                    CHECK(error_of(text).find(" 2 ") != std::string::npos);  // the limit, said up front
                    continue;
                }
                const opt::Study s = study_from(text);
                const opt::Outcome o = opt::optimize(s, opts(1, bowl));
                CHECK(o.history.size() <= 300);
                REQUIRE(o.best);
                const auto& b = o.history[*o.best];
                INFO("result " << o.result << ", best cp " << *b.objective << " at WLOAD " << b.x[0] << ", evaluations "
                               << o.history.size());
                CHECK(o.result.find("FAILURE") == std::string::npos);
                CHECK(o.result != "INVALID_ARGS");
                // Feasible optimum: cp 0.08 at (110, 250) free; at WCTR = 300 N with the constraint.
                const double expected = constrained ? 0.08 * (1.0 - 0.01) : 0.08;
                CHECK(*b.objective <= expected + 1e-12);
                CHECK(*b.objective >= expected - 0.01);
                if (constrained) CHECK(b.x[1] >= 300.0);
            }
        }
    }
}

TEST_CASE("Any registry parameter can be a variable: angles in degrees, integers rounded, IAD following Eq. 14") {
    const opt::Study s = study_from(R"({"variables": [
        {"name": "alpha_asc", "lower": 10, "upper": 30},
        {"name": "paper_cycles", "lower": 1, "upper": 20},
        {"name": "WCTR", "lower": 100, "upper": 500}],
      "objective": "power_W", "method": "paper",
      "local": {"algorithm": "LN_NELDERMEAD", "max_evaluations": 40}})");
    CHECK(s.method == Method::paper);
    std::vector<Params> seen;
    const opt::Evaluator record = [&seen](const Params& p, Method m) {
        CHECK(m == Method::paper);
        seen.push_back(p);
        Result r;
        r.status = Status::completed;
        r.metrics.set("power_W", 1000.0 - (p.alpha_asc / deg - 22.0) * (p.alpha_asc / deg - 22.0) - p.paper_cycles);
        return r;
    };
    const opt::Outcome o = opt::optimize(s, opts(1, record));
    REQUIRE(o.best);
    REQUIRE(seen.size() > 10);
    for (const auto& p : seen) {
        CHECK(p.paper_cycles == std::round(p.paper_cycles));
        CHECK(p.alpha_asc / deg >= 10.0 - 1e-12);
        CHECK(p.alpha_asc / deg <= 30.0 + 1e-12);
        CHECK(p.IAD == Approx(iad_eq14(p)));  // recomputed as WCTR moves
    }
    const auto& b = o.history[*o.best];
    CHECK(b.x[0] == Approx(22.0).margin(0.5));
    CHECK(b.params.alpha_asc == Approx(b.x[0] * deg));
    // The integer variable prints as an integer in every parameters object.
    const auto j = opt::outcome_to_json(s, o);
    CHECK(j["history"][0]["parameters"]["paper_cycles"].is_number_integer());
    CHECK(j["best"]["variables"]["paper_cycles"].is_number_integer());
    CHECK(j["best"]["parameters"]["paper_cycles"].is_number_integer());
    CHECK(j["best"]["variables"]["alpha_asc"].is_number_float());
}

TEST_CASE("Optimisation studies run the orbit method unless they name another") {
    CHECK(study_from(R"({"variables": [{"name": "WLOAD", "lower": 60, "upper": 140}], "objective": "cp",
        "local": {"algorithm": "LN_BOBYQA"}})").method == Method::orbit);
}
