// Polar files: the table of CL and CD against alpha_eff that replaces Eqs. 5-6 (polar.hpp):
// the interpolant, the file's checks, the model with a table, and the commands that take one.
#include "support.hpp"

#include "kite/model.hpp"
#include "kite/params.hpp"
#include "kite/polar.hpp"
#include "kite/shard.hpp"
#include "kite/simulate.hpp"
#include "kite/sweep.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

using kite::deg;
using kite::InputError;
using kite::Params;
using kite::Polar;
using namespace kite_test;

namespace {


fs::path polar_dir() {
    static const fs::path d = scratch("polar");
    return d;
}

std::string write_file(const std::string& name, const std::string& text) {
    const fs::path path = polar_dir() / name;
    fs::create_directories(path.parent_path());
    std::ofstream(path) << text;
    return path.string();
}

// The paper's laws (Eqs. 5-6) at the parameters of `p`, as a polar file's text: every
// `step` deg over [from, to].
std::string paper_law_table(const Params& p, double from, double to, double step) {
    const kite::Model m(p);
    std::ostringstream s;
    s.precision(17);
    s << "alpha_deg,CL,CD\n";
    const int n = static_cast<int>(std::lround((to - from) / step));
    for (int k = 0; k <= n; ++k) {
        const double a = from + step * k;
        const double cl = m.cl_slope * (a * deg - p.alpha_L0);
        s << a << ',' << cl << ',' << p.CD0 + cl * cl * m.k_induced << '\n';
    }
    return s.str();
}

double metric(const kite::Result& r, const char* name) { return r.metrics.get(name).value_or(std::nan("")); }

const std::string kStallPolar = std::string(KITE_SOURCE_DIR) + "/studies/polar/stall_example.csv";

}  // namespace

TEST_CASE("PCHIP reproduces straight lines, keeps monotone data monotone and has a continuous slope", "[polar]") {
    // A line: the interpolant is the line, and its slope the line's.
    const auto line = Polar::from_table({-10, -4, 0, 3, 10}, {-0.7, -0.1, 0.3, 0.6, 1.3}, {0.1, 0.1, 0.1, 0.1, 0.1},
                                        "line");
    for (double a = -10.0; a <= 10.0; a += 0.37) {
        double cl, cd, dcl, dcd;
        line->coefficients(a * deg, cl, cd);
        line->slopes(a * deg, dcl, dcd);
        CHECK(cl == Approx(0.3 + 0.1 * a).margin(1e-14));
        CHECK(dcl == Approx(0.1 / deg).epsilon(1e-12));
        CHECK(cd == Approx(0.1).margin(1e-15));
        CHECK(dcd == Approx(0.0).margin(1e-12));
    }
    // A step with a flat top and a peak: no value leaves the range of its two rows (no
    // overshoot), the table's values at the rows, and the slope continuous at every row.
    const std::vector<double> x{0, 1, 2, 3, 4, 6, 7, 9}, y{0, 0, 0.1, 1, 1, 1.2, 0.5, 0.45};
    const auto step = Polar::from_table(x, y, y, "step");
    for (std::size_t i = 0; i + 1 < x.size(); ++i) {
        const double lo = std::min(y[i], y[i + 1]), hi = std::max(y[i], y[i + 1]);
        for (int k = 0; k <= 20; ++k) {
            double cl, cd;
            step->coefficients((x[i] + (x[i + 1] - x[i]) * k / 20.0) * deg, cl, cd);
            CHECK(cl >= lo - 1e-15);
            CHECK(cl <= hi + 1e-15);
        }
        double cl, cd;
        step->coefficients(x[i] * deg, cl, cd);
        CHECK(cl == Approx(y[i]).margin(1e-15));
    }
    for (std::size_t i = 1; i + 1 < x.size(); ++i) {
        const double e = 1e-9;
        double left, right, d;
        step->slopes(x[i] * deg - e, left, d);
        step->slopes(x[i] * deg + e, right, d);
        INFO("row " << i);  // slopes of order 1/h = 57; a jump would be of that order
        CHECK(left == Approx(right).margin(1e-3));
    }
    // The slope is the value's derivative (central differences inside an interval).
    for (double a = 0.3; a < 9.0; a += 0.5) {
        const double h = 1e-6;
        double p, m, d, dcl, dcd;
        step->coefficients(a * deg + h, p, d);
        step->coefficients(a * deg - h, m, d);
        step->slopes(a * deg, dcl, dcd);
        CHECK(dcl == Approx((p - m) / (2 * h)).margin(1e-6));
    }
    // Uneven rows are found by bisection, even ones by division: both the same interpolant.
    std::vector<double> xs, ys, cds;
    for (int k = 0; k <= 40; ++k) {
        xs.push_back(-10 + 0.5 * k);
        ys.push_back(std::sin(0.3 * k));
        cds.push_back(1.0 + ys.back());
    }
    const auto even = Polar::from_table(xs, ys, cds, "even");
    xs.insert(xs.begin() + 1, -9.75);  // one row more, far from 5.1 deg: PCHIP's slopes are local
    ys.insert(ys.begin() + 1, 0.0);
    cds.insert(cds.begin() + 1, 1.0);
    const auto uneven = Polar::from_table(xs, ys, cds, "uneven");
    double c1, c2, d;
    even->coefficients(5.1 * deg, c1, d);
    uneven->coefficients(5.1 * deg, c2, d);
    CHECK(c1 == Approx(c2).margin(1e-15));
}

TEST_CASE("A polar file's faults are input errors that name the file, the line and what is allowed", "[polar]") {
    const auto parse = [](const std::string& text) { return error_of([&] { (void)Polar::parse(text, "p.csv"); }); };
    CHECK(parse("# only a comment\n") == "p.csv: no header; a polar file starts with the columns alpha_deg, CL and CD");
    CHECK_THAT(parse("alpha_deg,CL,Cd\n0,0.1,0.1\n1,0.2,0.1\n"),
               Catch::Contains("p.csv: line 1: the header has no column 'CD'; did you mean 'Cd'"));
    CHECK_THAT(parse("alpha_deg,CL\n0,0.1\n"), Catch::Contains("no column 'CD'"));
    CHECK_THAT(parse("alpha_deg,CL,CD,CL\n0,0.1,0.1,0\n"), Catch::Contains("the column 'CL' appears 2 times"));
    CHECK(parse("alpha_deg,CL,CD\n0,0.1,0.1\n2,0.3,0.1\n2,0.4,0.1\n") ==
          "p.csv: line 4: alpha_deg = 2 does not strictly increase (the row before has 2)");
    CHECK(parse("alpha_deg,CL,CD\n0,0.1,0.1\n# a comment\n\n-1,0.3,0.1\n") ==
          "p.csv: line 5: alpha_deg = -1 does not strictly increase (the row before has 0)");
    CHECK(parse("alpha_deg,CL,CD\n0,nan,0.1\n1,0.2,0.1\n") == "p.csv: line 2: CL = 'nan' is not a finite number");
    CHECK(parse("alpha_deg,CL,CD\n0,0.1,inf\n1,0.2,0.1\n") == "p.csv: line 2: CD = 'inf' is not a finite number");
    CHECK(parse("alpha_deg,CL,CD\n0,0.1,\n") == "p.csv: line 2: CD = '' is not a finite number");
    CHECK(parse("alpha_deg,CL,CD\n0,0.1x,0.1\n") == "p.csv: line 2: CL = '0.1x' is not a finite number");
    CHECK(parse("alpha_deg,CL,CD\n0,0.1\n") == "p.csv: line 2: 2 fields, but the header has 3");
    CHECK(parse("alpha_deg,CL,CD\n0,0.1,0.1\n") == "p.csv: 1 row; a polar needs at least 2");
    CHECK(parse("alpha_deg,CL,CD\n") == "p.csv: 0 rows; a polar needs at least 2");
    CHECK(parse("alpha_deg,CL,CD\n0,0.1,0.1\n1,0.2,-0.01\n") ==
          "p.csv: line 3: CD = -0.01 is negative; drag is never below 0");
    CHECK(parse("alpha_deg,CL,CD\n-181,0.1,0.1\n1,0.2,0.1\n") ==
          "p.csv: line 2: alpha_deg = -181 is out of range; allowed [-180, 180] deg");
    // Columns in any order, others ignored, spaces and CRLF line ends allowed.
    const auto p = Polar::parse("CD, note ,alpha_deg, CL\r\n0.1,a,-1,0.0\r\n0.2,b,1,0.5\r\n", "p.csv");
    double cl, cd;
    p->coefficients(1 * deg, cl, cd);
    CHECK(cl == 0.5);
    CHECK(cd == 0.2);

    // Through parameter files, --set and the missing file.
    Params q;
    const std::string missing = (polar_dir() / "missing.csv").string();
    CHECK_THAT(error_of([&] { kite::set_polar(q, missing, "d.json"); }),
               Catch::StartsWith("d.json: polar: " + missing + ": cannot open the polar file"));
    CHECK_THAT(error_of([&] { kite::set_polar(q, "/dev/zero", "d.json"); }),
               Catch::Contains("d.json: polar: /dev/zero: not a regular file"));
    CHECK_THAT(error_of([&] { kite::set_polar(q, polar_dir().string(), "d.json"); }), Catch::Contains("is a directory"));
    CHECK_THAT(error_of([&] { kite::apply_json(q, nlohmann::json::parse(R"({"polar": 3})"), "d.json"); }),
               Catch::Contains("d.json: polar must be the path of a polar file (a string) or null, got number 3"));
    CHECK_THAT(error_of([&] { kite::apply_assignment(q, "polar="); }), Catch::Contains("--set polar: expected the path"));
    CHECK_THAT(error_of([&] { kite::apply_assignment(q, "polr=x.csv"); }), Catch::Contains("did you mean 'polar'?"));
    CHECK(q.polar == nullptr);
}

TEST_CASE("A parameter file's polar path is relative to the file, and to_json gives it back absolute", "[polar]") {
    write_file("designs/tables/lin.csv", "alpha_deg,CL,CD\n-60,-1,0.2\n60,1,0.2\n");
    const std::string design = write_file("designs/d.json", R"({"polar": "tables/lin.csv", "WLOAD": 70})");
    Params p;
    kite::apply_file(p, design);
    REQUIRE(p.polar != nullptr);
    CHECK(p.polar->rows() == 2);
    const auto j = kite::to_json(p);
    const fs::path abs = fs::absolute(polar_dir() / "designs" / "tables" / "lin.csv").lexically_normal();
    CHECK(j["polar"] == abs.string());
    // Read back from anywhere, the absolute path finds the same table; null removes it.
    Params q;
    kite::apply_json(q, nlohmann::json::parse(j.dump()), "round trip", "/nonexistent");
    REQUIRE(q.polar != nullptr);
    CHECK(q.polar->source() == abs.string());
    kite::apply_json(q, nlohmann::json::parse(R"({"polar": null})"), "f.json");
    CHECK(q.polar == nullptr);
    CHECK_FALSE(kite::to_json(q).contains("polar"));
}

TEST_CASE("A polar of the paper's own laws gives the built-in model's orbit, Jacobian and cp", "[polar]") {
    Params lin;
    kite::finalize(lin);
    Params tab = lin;
    tab.polar = Polar::parse(paper_law_table(lin, -60.0, 60.0, 0.25), "paper_law.csv");
    for (const char* load : {"WLOAD=40", "WLOAD=80"}) {
        Params a = lin, b = tab;
        kite::apply_assignment(a, load);
        kite::apply_assignment(b, load);
        kite::OrbitSeed sa, sb;
        const auto ra = kite::simulate(a, kite::Method::orbit, nullptr, nullptr, &sa);
        const auto rb = kite::simulate(b, kite::Method::orbit, nullptr, nullptr, &sb);
        INFO(load << ": " << rb.message);
        REQUIRE(ra.status == kite::Status::converged);
        REQUIRE(rb.status == kite::Status::converged);
        CHECK(std::abs(metric(rb, "cp") - metric(ra, "cp")) <= 1e-4 * metric(ra, "cp"));
        CHECK(metric(rb, "period_s") == Approx(metric(ra, "period_s")).epsilon(1e-4));
        // Newton's method took its Jacobian from the variational equations both ways, in as
        // many iterations give or take one.
        CHECK(std::abs(metric(rb, "orbit_iterations") - metric(ra, "orbit_iterations")) <= 1);
        // The variational equations with the table's slopes: the map's Jacobian, as central
        // differences of the map give it (at a tight tolerance, as test_orbit checks it).
        // The table's field is C1 but not C2 (its second derivative jumps at every row), so
        // the adaptive steps, and the map at 1e-10 with them, vary unevenly with the state:
        // the differences carry noise of about 1e-9 / step (docs/model.md), and take a
        // step of 1e-4 where the smooth law's take 1e-5.
        REQUIRE(kite::return_map_jacobian(b, std::span(sb.z).first<kite::OrbitSeed::kDim>(), kite::JacobianBy::variational).has_value());
        b.ode_rtol = b.ode_atol = 1e-10;
        const auto var = kite::return_map_jacobian(b, std::span(sb.z).first<kite::OrbitSeed::kDim>(), kite::JacobianBy::variational);
        const auto fd = kite::return_map_jacobian(b, std::span(sb.z).first<kite::OrbitSeed::kDim>(), kite::JacobianBy::central_differences, 1e-4);
        REQUIRE(var.has_value());
        REQUIRE(fd.has_value());
        double diff = 0.0, size = 1.0;
        for (std::size_t i = 0; i < var->size(); ++i) {
            diff = std::max(diff, std::abs((*var)[i] - (*fd)[i]));
            size = std::max(size, std::abs((*fd)[i]));
        }
        CHECK(diff / size < 1e-5);
    }
}

TEST_CASE("Outside the polar's table the run ends with alpha_out_of_range, naming alpha_eff and the range", "[polar]") {
    Params p;
    kite::set_polar(p, write_file("narrow.csv", "alpha_deg,CL,CD\n-5,-0.1,0.1\n0,0.3,0.11\n5,0.6,0.14\n"), "test");
    kite::finalize(p);
    for (const auto method : {kite::Method::orbit, kite::Method::paper, kite::Method::transient}) {
        const auto r = kite::simulate(p, method);
        INFO(r.message);
        CHECK(r.status == kite::Status::alpha_out_of_range);
        CHECK_THAT(r.message, Catch::Contains("alpha_eff = ") &&
                                  Catch::Contains(" deg is outside the polar's range [-5, 5] deg (") &&
                                  Catch::Contains("narrow.csv) at t = "));
        if (method != kite::Method::transient) CHECK(r.metrics.get("rhs_evaluations").has_value());
        CHECK_FALSE(r.metrics.get("cp").has_value());
    }
    CHECK(kite::status_name(kite::Status::alpha_out_of_range) == "alpha_out_of_range");
    CHECK_FALSE(kite::is_success(kite::Status::alpha_out_of_range));
}

TEST_CASE("With the stalled example polar, CL falls past the stall angle in the trace", "[polar]") {
    // At alpha_asc = 16 deg and a load of 100 N the stalled kite has no periodic orbit
    // (docs/model.md): the paper's procedure, which reports its 15 cycles whatever they
    // are, shows it swinging past the stall into deep stall and back.
    Params p;
    kite::set_polar(p, kStallPolar, "test");
    kite::apply_assignment(p, "alpha_asc=16");
    kite::apply_assignment(p, "WLOAD=100");
    kite::finalize(p);
    std::vector<kite::TraceRow> trace;
    const auto r = kite::simulate(p, kite::Method::paper, &trace);
    INFO(r.message);
    REQUIRE(r.status == kite::Status::completed);
    REQUIRE(trace.size() > 1000);
    const auto top = std::max_element(trace.begin(), trace.end(), [](const auto& a, const auto& b) { return a.CL < b.CL; });
    // The largest CL of the record is the table's maximum (0.861 at 9.5 deg)...
    CHECK(top->CL == Approx(0.861).margin(0.002));
    CHECK(top->alpha_eff / deg == Approx(9.5).margin(0.25));
    // ... and past it, CL falls: rows 3 deg beyond with CL at least 0.2 lower.
    bool fell = false;
    for (const auto& row : trace)
        if (row.alpha_eff > top->alpha_eff + 3 * deg && row.CL < top->CL - 0.2) fell = true;
    CHECK(fell);
    // Every row's coefficients are the table's at its alpha_eff.
    for (const auto& row : trace) {
        double cl, cd;
        p.polar->coefficients(row.alpha_eff, cl, cd);
        CHECK(row.CL == Approx(cl).margin(1e-12));
        CHECK(row.CD == Approx(cd).margin(1e-12));
    }
    // The linear model of the same design, which never stalls, has an orbit with more power.
    Params lin;
    kite::apply_assignment(lin, "alpha_asc=16");
    kite::apply_assignment(lin, "WLOAD=100");
    kite::finalize(lin);
    const auto rl = kite::simulate(lin, kite::Method::orbit);
    REQUIRE(rl.status == kite::Status::converged);
    CHECK(metric(rl, "cp") > 1.5 * metric(r, "cp"));
}

TEST_CASE("kite simulate and kite sweep take a polar, and bad polar input exits 2 naming it", "[polar][cli]") {
    const fs::path d = scratch("polar_cli");
    fs::create_directories(d / "designs");
    fs::copy_file(kStallPolar, d / "designs" / "stall.csv");
    std::ofstream(d / "designs" / "stall.json") << R"({"polar": "stall.csv", "WLOAD": 60, "alpha_asc": 16})";
    // --polar, and a parameter file's polar relative to the file, not the working directory.
    const Run a = run_kite("simulate --polar designs/stall.csv --set WLOAD=60 --set alpha_asc=16 --quiet", d);
    REQUIRE(a.status == 0);
    const Run b = run_kite("simulate designs/stall.json --quiet", d);
    REQUIRE(b.status == 0);
    const auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
    CHECK(ja["metrics"]["cp"] == jb["metrics"]["cp"]);
    CHECK(ja["parameters"]["polar"] == fs::absolute(d / "designs" / "stall.csv").lexically_normal().string());
    const Run lin = run_kite("simulate --set WLOAD=60 --set alpha_asc=16 --quiet", d);
    REQUIRE(lin.status == 0);
    CHECK(nlohmann::json::parse(lin.out)["metrics"]["cp"] != ja["metrics"]["cp"]);
    CHECK_FALSE(nlohmann::json::parse(lin.out)["parameters"].contains("polar"));

    // Bad input: exit 2, one line naming the file and the fault; nothing written.
    std::ofstream(d / "bad.csv") << "alpha_deg,CL,CD\n0,0.1,0.1\n0,0.2,0.1\n";
    const Run e1 = run_kite("simulate --polar bad.csv --output out.json", d);
    CHECK(e1.status == 2);
    CHECK_THAT(e1.err, Catch::Contains("bad.csv: line 3: alpha_deg = 0 does not strictly increase"));
    CHECK_FALSE(fs::exists(d / "out.json"));
    const Run e2 = run_kite("simulate --polar none.csv", d);
    CHECK(e2.status == 2);
    CHECK_THAT(e2.err, Catch::Contains("none.csv: cannot open the polar file"));
    const Run e3 = run_kite("transient --polar none.csv", d);
    CHECK(e3.status == 2);
    CHECK_THAT(e3.err, Catch::Contains("none.csv: cannot open the polar file"));

    // A study's base: its path relative to the study file; a bad one names the study's key.
    std::ofstream(d / "designs" / "sweep.json")
        << R"({"name": "s", "base": {"polar": "stall.csv", "alpha_asc": 16}, "axes": [{"parameter": "WLOAD", "values": [60]}]})";
    const Run s = run_kite("sweep designs/sweep.json --output s.json --quiet", d);
    REQUIRE(s.status == 0);
    CHECK(nlohmann::json::parse(slurp(d / "s.json"))["points"][0]["metrics"]["cp"] == ja["metrics"]["cp"]);
    std::ofstream(d / "designs" / "sweep_bad.json")
        << R"({"name": "s", "base": {"polar": "bad.csv"}, "axes": [{"parameter": "WLOAD", "values": [60]}]})";
    const Run se = run_kite("sweep designs/sweep_bad.json --output s2.json --quiet", d);
    CHECK(se.status == 2);
    CHECK_THAT(se.err, Catch::Contains("designs/sweep_bad.json: base: polar: designs/bad.csv: cannot open"));

    // An optimisation study's base, likewise.
    std::ofstream(d / "designs" / "opt.json")
        << R"({"base": {"polar": "stall.csv", "alpha_asc": 16}, "variables": [{"name": "WLOAD", "lower": 40,)"
           R"( "upper": 100, "start": 60}], "objective": "cp", "local": {"algorithm": "LN_BOBYQA", "max_evaluations": 4}})";
    const Run o = run_kite("optimize designs/opt.json --output o.json --quiet", d);
    REQUIRE(o.status == 0);
    const auto jo = nlohmann::json::parse(slurp(d / "o.json"));
    CHECK(jo["best"]["parameters"]["polar"] == ja["parameters"]["polar"]);
    CHECK(jo["best"]["metrics"]["cp"].get<double>() >= ja["metrics"]["cp"].get<double>());

    // kite params lists it after the registry (whose JSON, numbers only, it is not in).
    const Run pr = run_kite("params", d);
    CHECK_THAT(pr.out, Catch::Contains("[polar table]\n  polar ") && Catch::Contains("a path relative to the file"));
}


// A polar axis: {"parameter": "polar", "values": [FILE or null, ...]} in a sweep study.
namespace {

kite::Study polar_study(const fs::path& dir, const std::string& axes) {
    const fs::path path = dir / "study.json";
    std::ofstream(path) << R"({"name": "pa", "base": {"alpha_asc": 16}, "axes": )" << axes << "}";
    return kite::load_study(path.string());
}

// The stalled polar copied to DIR/tables/stall.csv, and the paper's laws as DIR/tables/lin.csv.
fs::path polar_axis_dir(const std::string& name) {
    const fs::path d = scratch(name);
    fs::create_directories(d / "tables");
    fs::copy_file(kStallPolar, d / "tables" / "stall.csv");
    Params p;
    kite::finalize(p);
    std::ofstream(d / "tables" / "lin.csv") << paper_law_table(p, -60.0, 60.0, 0.5);
    return d;
}

std::string polar_grid_text(const kite::Study& s, const std::vector<Params>& pts, const kite::SweepRun& run) {
    return without_seconds(kite::grid_json(s, pts, run).dump(2));
}

}  // namespace

TEST_CASE("A polar axis reads each file relative to the study and gives each point its table", "[polar][sweep]") {
    const fs::path d = polar_axis_dir("polar_axis");
    const auto s = polar_study(d, R"([{"parameter": "polar", "values": ["tables/stall.csv", null, "tables/lin.csv"]},
                                      {"parameter": "WLOAD", "values": [40, 60, 80, 100]}])");
    const auto pts = kite::expand(s);
    REQUIRE(pts.size() == 12);
    const auto* axis = s.polar_axis();
    REQUIRE(axis != nullptr);
    CHECK(axis->name() == "polar");
    CHECK(axis->labels == std::vector<nlohmann::ordered_json>{"tables/stall.csv", nullptr, "tables/lin.csv"});
    for (std::size_t i = 0; i < pts.size(); ++i) {
        INFO("point " << i);
        CHECK(pts[i].polar == axis->polars[i / 4]);
        CHECK(kite::get_user(pts[i], *kite::find_param("WLOAD")) == 40.0 + 20.0 * static_cast<double>(i % 4));
        CHECK(s.polar_label(i) == axis->labels[i / 4]);
        CHECK(kite::get_user(pts[i], *kite::find_param("alpha_asc")) == 16.0);
    }
    REQUIRE(pts[0].polar != nullptr);
    CHECK(pts[4].polar == nullptr);  // null: the built-in laws
    CHECK(fs::equivalent(pts[0].polar->source(), d / "tables" / "stall.csv"));
    CHECK(pts[8].polar->rows() == 241);
    // The CSV's columns hold the polar axis in its place; varying() the registry's only.
    CHECK(s.columns() == std::vector<const kite::ParamInfo*>{nullptr, kite::find_param("WLOAD")});
    CHECK(s.varying() == std::vector<const kite::ParamInfo*>{kite::find_param("WLOAD")});
    // Chains run along WLOAD, inside one polar's row, never across files.
    CHECK(s.chain_length() == 4);
    CHECK(kite::Chains::of(s).axis == &Params::WLOAD);
    for (const auto& c : kite::chain_ranges(s)) CHECK(c.begin / 4 == (c.end - 1) / 4);
    // Innermost, or zipped innermost, the polar axis is not a line to warm-start along.
    const auto inner = polar_study(d, R"([{"parameter": "WLOAD", "values": [40, 60]},
                                          {"parameter": "polar", "values": [null, "tables/stall.csv"]}])");
    CHECK(inner.chain_length() == 1);
    CHECK(inner.row_length() == 2);
    const auto zip = polar_study(d, R"([{"zip": [{"parameter": "alpha_asc", "values": [14, 16]},
                                                 {"parameter": "polar", "values": ["tables/lin.csv", "tables/stall.csv"]}]}])");
    CHECK(zip.chain_length() == 1);
    CHECK(kite::expand(zip)[1].polar->rows() == kite::expand(s)[0].polar->rows());
    // An invalid point names its polar file as the study writes it.
    const auto bad = polar_study(d, R"([{"parameter": "polar", "values": [null, "tables/stall.csv"]},
                                        {"parameter": "theta_asc", "values": [30]}])");
    CHECK_THROWS_WITH(kite::expand(bad), Catch::Contains(R"(point 0 (polar = null, theta_asc = 30))"));
}

TEST_CASE("A polar axis's faults, and polar where a number belongs, are input errors naming the place", "[polar][sweep]") {
    const fs::path d = polar_axis_dir("polar_axis_errors");
    std::ofstream(d / "tables" / "bad.csv") << "alpha_deg,CL,CD\n0,0.1,0.1\n0,0.2,0.1\n";
    const std::string study = (d / "study.json").string();
    struct Case {
        const char* axes;
        std::vector<std::string> says;
    };
    const Case cases[] = {
        {R"([{"parameter": "polar", "values": [null, "tables/bad.csv"]}])",
         {study + ": axes[0].values[1]: polar: " + (d / "tables" / "bad.csv").string() +
          ": line 3: alpha_deg = 0 does not strictly increase"}},
        {R"([{"parameter": "WLOAD", "values": [50]}, {"parameter": "polar", "values": ["tables/none.csv"]}])",
         {study + ": axes[1].values[0]: polar: ", "none.csv: cannot open the polar file"}},
        {R"([{"parameter": "polar", "range": {"from": 1, "to": 2, "count": 2}}])",
         {study + ": axes[0].range: polar takes polar files, not numbers, so it has no range"}},
        {R"([{"parameter": "polar", "values": [null, 3]}])",
         {"axes[0].values[1]: expected a polar file's path (a string) or null", "got number 3"}},
        {R"([{"parameter": "polar", "values": []}])", {"axes[0].values: the axis is empty"}},
        {R"([{"parameter": "polar"}])", {"axes[0].values: missing"}},
        {R"([{"parameter": "polar", "values": "tables/stall.csv"}])", {"axes[0].values: expected a list of polar files"}},
        {R"([{"parameter": "polar", "values": ["tables/stall.csv", null, "tables/stall.csv"]}])",
         {"axes[0].values[2]: \"tables/stall.csv\" is values[0] already"}},
        {R"([{"parameter": "polar", "values": [null]}, {"parameter": "polar", "values": ["tables/stall.csv"]}])",
         {"axes[1].parameter: parameter polar is already varied"}},
        {R"([{"zip": [{"parameter": "polar", "values": [null, "tables/stall.csv"]}, {"parameter": "V0", "values": [6]}]}])",
         {"axes[0].zip[1]", "same length"}},
        {R"([{"sample": {"design": "sobol", "points": 4, "parameters": [{"parameter": "polar", "from": 0, "to": 1}]}}])",
         {"axes[0].sample.parameters[0].parameter: polar takes polar files, not numbers, so it cannot be sampled"}},
    };
    for (const auto& c : cases) {
        INFO(c.axes);
        const std::string e = error_of([&] { polar_study(d, c.axes); });
        REQUIRE_FALSE(e.empty());
        for (const auto& s : c.says) CHECK_THAT(e, Catch::Contains(s));
    }
    // A link cannot move a file either.
    std::ofstream(d / "link.json") << R"({"name": "l", "axes": [{"parameter": "AK", "values": [20]}],
                                          "links": [{"parameter": "polar", "proportional_to": "AK"}]})";
    CHECK_THAT(error_of([&] { kite::load_study((d / "link.json").string()); }),
               Catch::Contains("links[0].parameter: polar takes polar files, not numbers, so it cannot be varied here"));
    // Nor can an optimiser, as a variable: exit status 2, one line, nothing written.
    std::ofstream(d / "opt.json") << R"({"variables": [{"name": "polar", "lower": 0, "upper": 1, "start": 0}],)"
                                     R"( "objective": "cp", "local": {"algorithm": "LN_BOBYQA", "max_evaluations": 4}})";
    const Run o = run_kite("optimize opt.json --output o.json --quiet", d);
    CHECK(o.status == 2);
    CHECK_THAT(o.err, Catch::Contains("opt.json: variables[0].name: polar takes polar files, not numbers"));
    CHECK(lines(o.err) == 1);
    CHECK_FALSE(fs::exists(d / "o.json"));
    std::ofstream(d / "cont.json") << R"({"variables": [{"name": "WLOAD", "lower": 40, "upper": 100, "start": 60}],)"
                                      R"( "objective": "cp", "local": {"algorithm": "LN_BOBYQA", "max_evaluations": 4},)"
                                      R"( "continuation": {"parameter": "polar", "values": ["tables/stall.csv"]}})";
    const Run c = run_kite("optimize cont.json --output c.json --quiet", d);
    CHECK(c.status == 2);
    CHECK_THAT(c.err, Catch::Contains("cont.json: continuation.parameter: polar takes polar files, not numbers"));
    CHECK_FALSE(fs::exists(d / "c.json"));
    // kite sweep: a bad file exits 2 before any point runs, naming the file, the axis and the index.
    std::ofstream(d / "bad_sweep.json") << R"({"name": "b", "axes": [{"parameter": "WLOAD", "values": [50, 60]},
                                               {"parameter": "polar", "values": [null, "tables/stall.csv", "tables/bad.csv"]}]})";
    const Run r = run_kite("sweep bad_sweep.json --output b.json", d);
    CHECK(r.status == 2);
    CHECK_THAT(r.err, Catch::Contains("bad_sweep.json: axes[1].values[2]: polar: ") &&
                          Catch::Contains("bad.csv: line 3: alpha_deg = 0 does not strictly increase"));
    CHECK(lines(r.err) == 1);
    CHECK_FALSE(fs::exists(d / "b.json"));
    CHECK_FALSE(fs::exists(d / "b.json.checkpoint"));
}

TEST_CASE("A sweep over a polar axis: grid and CSV name the files as written, on any threads, resumed and sharded",
          "[polar][sweep]") {
    const fs::path d = polar_axis_dir("polar_axis_sweep");
    const auto s = polar_study(d, R"([{"parameter": "polar", "values": ["tables/stall.csv", null, "tables/lin.csv"]},
                                      {"parameter": "WLOAD", "values": [40, 55, 70]}])");
    const auto pts = kite::expand(s);
    std::vector<int> warm(pts.size(), -1);
    kite::SweepOptions one, two;
    one.threads = 1;
    two.threads = 2;
    two.evaluator = [&](const Params& p, kite::Method m, const kite::OrbitSeed* w, kite::OrbitSeed* seed) {
        const auto i = static_cast<std::size_t>(std::find_if(pts.begin(), pts.end(), [&](const Params& q) {
                                                    return q.polar == p.polar && q.WLOAD == p.WLOAD;
                                                }) - pts.begin());
        warm.at(i) = w != nullptr;
        return kite::simulate(p, m, nullptr, w, seed);
    };
    const auto a = kite::run_sweep(s, pts, one);
    const auto b = kite::run_sweep(s, pts, two);
    REQUIRE(b.complete);
    CHECK(polar_grid_text(s, pts, a) == polar_grid_text(s, pts, b));
    CHECK(kite::grid_csv(s, pts, a) == kite::grid_csv(s, pts, b));
    // Each row of loads is one chain from rest; no point starts from another polar's orbit.
    for (std::size_t i = 0; i < pts.size(); ++i) CHECK(warm[i] == (i % 3 != 0 ? 1 : 0));

    const auto g = kite::grid_json(s, pts, b);
    const std::string stall = fs::absolute(d / "tables" / "stall.csv").lexically_normal().string();
    for (std::size_t i = 0; i < pts.size(); ++i) {
        INFO("point " << i);
        const auto& p = g["points"][i];
        REQUIRE(p["status"] == "converged");
        CHECK(p["polar"] == s.polar_axis()->labels[i / 3]);
        CHECK(std::next(p.begin()).key() == "polar");  // after "parameters"
        CHECK(p["parameters"].contains("polar") == (i / 3 != 1));
    }
    CHECK(g["points"][0]["parameters"]["polar"] == stall);
    // The table of Eqs. 5-6 gives the built-in laws' cp; the stalled polar another.
    for (std::size_t k = 0; k < 3; ++k) {
        const double builtin = g["points"][3 + k]["metrics"]["cp"].get<double>();
        CHECK(std::abs(g["points"][6 + k]["metrics"]["cp"].get<double>() - builtin) <= 1e-4 * builtin);
    }
    CHECK(g["points"][2]["metrics"]["cp"] != g["points"][5]["metrics"]["cp"]);
    const std::string csv = kite::grid_csv(s, pts, b);
    CHECK(csv.rfind("index,polar,WLOAD,status,", 0) == 0);
    CHECK_THAT(csv, Catch::Contains("\n0,\"tables/stall.csv\",40.0,converged,") &&
                        Catch::Contains("\n3,,40.0,converged,") && Catch::Contains("\n8,\"tables/lin.csv\",70.0,converged,"));

    // Stopped after 4 points and resumed: the uninterrupted grid.
    kite::SweepOptions o;
    o.threads = 2;
    o.checkpoint = (d / "pa.checkpoint").string();
    std::atomic<bool> stop{false};
    o.cancel = &stop;
    o.progress = [&](std::size_t done, std::size_t) { stop = done >= 4; };
    const auto part = kite::run_sweep(s, pts, o);
    REQUIRE_FALSE(part.complete);
    o.cancel = nullptr;
    o.progress = {};
    o.resume = true;
    const auto rest = kite::run_sweep(s, pts, o);
    REQUIRE(rest.complete);
    CHECK(rest.resumed > 0);
    CHECK(polar_grid_text(s, pts, rest) == polar_grid_text(s, pts, a));
    CHECK(kite::grid_csv(s, pts, rest) == kite::grid_csv(s, pts, a));

    // Two shards, merged: the same grid; each shard file names its points' polars.
    std::vector<std::string> files;
    for (std::size_t k = 1; k <= 2; ++k) {
        kite::SweepOptions so;
        so.shard = {k, 2};
        const auto run = kite::run_sweep(s, pts, so);
        const auto file = kite::shard_json(s, pts, run, so.shard);
        for (const auto& p : file["points"]) CHECK(p["polar"] == s.polar_label(p["index"].get<std::size_t>()));
        files.push_back((d / ("shard" + std::to_string(k) + ".json")).string());
        std::ofstream(files.back()) << file.dump(2);
    }
    const auto merged = kite::merge_shards(s, pts, files);
    CHECK(polar_grid_text(s, pts, merged) == polar_grid_text(s, pts, a));
    CHECK(kite::grid_csv(s, pts, merged) == kite::grid_csv(s, pts, a));

    // Without a polar axis a grid's points have no "polar" (the base's file is in the parameters).
    const auto plain = polar_study(d, R"([{"parameter": "WLOAD", "values": [40]}])");
    const auto pp = kite::expand(plain);
    const auto pg = kite::grid_json(plain, pp, kite::run_sweep(plain, pp, {}));
    CHECK_FALSE(pg["points"][0].contains("polar"));
    CHECK(kite::grid_csv(plain, pp, kite::run_sweep(plain, pp, {})).rfind("index,WLOAD,status,", 0) == 0);
}

TEST_CASE("cp_load_compare.json is cp_load_linear.json and cp_load_stall.json in one sweep", "[polar][sweep]") {
    const std::string dir = std::string(KITE_SOURCE_DIR) + "/studies/polar/";
    const auto both = kite::load_study(dir + "cp_load_compare.json");
    const kite::Study one[2] = {kite::load_study(dir + "cp_load_linear.json"), kite::load_study(dir + "cp_load_stall.json")};
    const auto pb = kite::expand(both);
    const std::vector<Params> po[2] = {kite::expand(one[0]), kite::expand(one[1])};
    const std::size_t n = po[0].size();
    REQUIRE(po[1].size() == n);
    REQUIRE(pb.size() == 2 * n);
    CHECK(both.method == one[0].method);
    CHECK(both.polar_label(0) == nullptr);
    CHECK(both.polar_label(n) == "stall_example.csv");
    // The same points (every parameter, the polar's absolute path among them) in the same
    // warm-start chains, one row per polar.
    for (std::size_t i = 0; i < 2 * n; ++i)
        CHECK(kite::to_json(pb[i]) == kite::to_json(po[i / n][i % n]));
    std::vector<kite::ChainRange> chains = kite::chain_ranges(one[0]);
    for (const auto& c : kite::chain_ranges(one[1])) chains.push_back({c.begin + n, c.end + n});
    const auto cb = kite::chain_ranges(both);
    REQUIRE(cb.size() == chains.size());
    for (std::size_t k = 0; k < cb.size(); ++k) CHECK((cb[k].begin == chains[k].begin && cb[k].end == chains[k].end));

    // The loads up to 85 N (two chains of each row, every load the stalled polar lifts at
    // all): the same status and metrics, cp among them, point for point.
    const std::size_t upto = 2 * kite::kWarmChain;
    std::vector<nlohmann::ordered_json> rb(2 * n), ro[2] = {std::vector<nlohmann::ordered_json>(n),
                                                            std::vector<nlohmann::ordered_json>(n)};
    kite::evaluate_all(
        pb, both.method, 2, [&](std::size_t i, const kite::BatchItem& r) { rb[i] = kite::result_json(r); },
        [&](std::size_t i) { return i % n >= upto; }, nullptr, kite::Chains::of(both));
    for (int k = 0; k < 2; ++k)
        kite::evaluate_all(
            po[k], one[k].method, 2, [&](std::size_t i, const kite::BatchItem& r) { ro[k][i] = kite::result_json(r); },
            [&](std::size_t i) { return i >= upto; }, nullptr, kite::Chains::of(one[k]));
    std::size_t converged = 0;
    for (std::size_t i = 0; i < 2 * n; ++i) {
        if (i % n >= upto) continue;
        INFO("point " << i << ", WLOAD = " << pb[i].WLOAD << " N");
        REQUIRE(!rb[i].is_null());
        CHECK(rb[i] == ro[i / n][i % n]);
        converged += rb[i]["status"] == "converged";
    }
    CHECK(converged >= 2 * upto - 2);
    CHECK(rb[5]["metrics"]["cp"] != rb[n + 5]["metrics"]["cp"]);  // the polar matters
}
