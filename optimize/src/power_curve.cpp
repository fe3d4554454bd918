// The optimal power curve: reading its study, running the two warm-started chains of wind
// speeds, saying why a speed has no feasible design, and writing the result grid.
#include "kite/power_curve.hpp"

#include "kite/batch.hpp"
#include "kite/grid.hpp"
#include "kite/io.hpp"
#include "kite/reader.hpp"
#include "kite/version.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <sstream>

namespace kite::site {

namespace {

using json = nlohmann::ordered_json;
using reader::Where;

constexpr std::size_t kMaxSpeeds = 10000;
constexpr const char* kElectrical = "power_electrical_W";

std::string num(double v, int precision = 12) {
    std::ostringstream s;
    s.precision(precision);
    s << v;
    return s.str();
}

const ParamInfo& wind_speed_info() {
    const ParamInfo* info = find_param("V0");
    if (!info) throw std::logic_error("the registry has no V0");
    return *info;
}

// "wind_speeds": a list of values, or {"from", "to", "step"} or {"from", "to", "count"};
// every value in V0's range, strictly increasing.
std::vector<double> read_wind_speeds(const json& j, const Where& w) {
    const ParamInfo& v0 = wind_speed_info();
    const std::string expected = "a list of wind speeds, {\"from\", \"to\", \"step\"} or {\"from\", \"to\", \"count\"}";
    std::vector<double> out;
    if (j.is_array()) {
        if (j.empty()) w.fail("expected a non-empty list of wind speeds (m/s)");
        if (j.size() > kMaxSpeeds) w.fail("at most " + std::to_string(kMaxSpeeds) + " wind speeds");
        for (std::size_t i = 0; i < j.size(); ++i) out.push_back(reader::parameter_value(j[i], w.at(i), v0));
    } else {
        reader::object(j, w, expected);
        reader::only_keys(j, w, {"from", "to", "step", "count"});
        const double from = reader::parameter_value(reader::require(j, w, "from", "a wind speed (m/s)"), w.at("from"), v0);
        const double to = reader::parameter_value(reader::require(j, w, "to", "a wind speed (m/s)"), w.at("to"), v0);
        if (!(from < to)) w.at("to").fail(num(to) + " must be above from = " + num(from));
        if (j.contains("step") == j.contains("count")) w.fail("give exactly one of \"step\" (m/s) or \"count\"");
        if (j.contains("step")) {
            const double step = reader::number_in(j["step"], w.at("step"), 0.0, 1000.0, true);
            const double n = std::floor((to - from) / step + 1e-9);
            if (n + 1 > static_cast<double>(kMaxSpeeds))
                w.at("step").fail("gives more than " + std::to_string(kMaxSpeeds) + " wind speeds");
            // from + i step, rounded to 1e-12 m/s so that 0.1 steps print as written.
            for (int i = 0; i <= static_cast<int>(n); ++i)
                out.push_back(std::round((from + static_cast<double>(i) * step) * 1e12) / 1e12);
        } else {
            const long long count = reader::integer_in(j["count"], w.at("count"), 2, static_cast<long long>(kMaxSpeeds));
            for (long long i = 0; i < count; ++i)
                out.push_back(i + 1 == count ? to : from + (to - from) * static_cast<double>(i) / static_cast<double>(count - 1));
        }
    }
    for (std::size_t i = 1; i < out.size(); ++i)
        if (!(out[i] > out[i - 1]))
            (j.is_array() ? w.at(i) : w).fail("the wind speeds must increase: " + num(out[i]) + " follows " + num(out[i - 1]));
    return out;
}

// The index of the speed the chains start from: "start_speed" (one of the wind speeds), else
// the speed nearest the base design's V0 (the lower of two as near).
std::size_t read_start(const json& j, const Where& top, const std::vector<double>& speeds, double base_v0) {
    if (j.contains("start_speed")) {
        const Where w = top.at("start_speed");
        const double v = reader::parameter_value(j["start_speed"], w, wind_speed_info());
        for (std::size_t i = 0; i < speeds.size(); ++i)
            if (std::abs(speeds[i] - v) <= 1e-9 * std::max(1.0, v)) return i;
        w.fail(num(v) + " is not one of the wind speeds; allowed: one of them, from " + num(speeds.front()) + " to " +
               num(speeds.back()) + " m/s");
    }
    std::size_t best = 0;
    for (std::size_t i = 1; i < speeds.size(); ++i)
        if (std::abs(speeds[i] - base_v0) < std::abs(speeds[best] - base_v0)) best = i;
    return best;
}

std::string variables_text(const opt::Study& s, const std::vector<double>& x) {
    std::string out;
    for (std::size_t i = 0; i < s.variables.size() && i < x.size(); ++i)
        out += (i ? ", " : "") + s.variables[i].name + " = " + num(x[i], 5);
    return out;
}

// Why a speed has no feasible design, from its evaluations: the constraints the least
// violating one breaks, or (none has an orbit) the failure that most of them share.
void explain(const opt::Study& s, SpeedOutcome& so) {
    const auto& history = so.outcome.history;
    const opt::Evaluation* least = nullptr;
    for (const auto& e : history)
        if (e.succeeded && (!least || e.violation < least->violation)) least = &e;
    if (least) {
        std::string broken;
        for (const auto& c : s.constraints) {
            const double v = *least->metrics.get(c.metric);
            if (c.excess(v) > 0.0) broken += (broken.empty() ? "" : ", ") + c.metric + " = " + num(v, 6) + " against " + c.text;
        }
        so.status = "infeasible";
        so.message = "no design within the bounds meets the constraints; the least violating (" +
                     variables_text(s, least->x) + ") has " + broken;
        return;
    }
    std::map<std::string, std::size_t> count;
    std::string common;
    for (const auto& e : history)
        if (++count[e.status_text] > (common.empty() ? 0 : count[common])) common = e.status_text;
    if (common.empty()) {
        so.status = "infeasible";
        so.message = "no design was evaluated";
        return;
    }
    std::string example;
    for (const auto& e : history)
        if (e.status_text == common && !e.message.empty()) {
            example = e.message;
            break;
        }
    so.status = common;
    so.message = "no design within the bounds has a periodic orbit: " + std::to_string(count[common]) + " of " +
                 std::to_string(history.size()) + " evaluations " + common + (example.empty() ? "" : " (" + example + ")");
}

// Feasible evaluations tried by confirm(), best first, before a speed is given up.
constexpr int kConfirmTries = 8;

// Warm starts find orbits that a start from rest may not reach (the start-up transient of
// a design tuned for a strong wind can throw the arm past vertical). The design reported
// is the best feasible one whose cold evaluation is feasible with the same objective to
// 1e-6, and its metrics are the cold ones: what `kite simulate` gives for its parameters.
void confirm(const opt::Study& st, SpeedOutcome& so, const PowerCurveOptions& options) {
    const auto& history = so.outcome.history;
    std::vector<std::size_t> order;
    for (std::size_t i = 0; i < history.size(); ++i)
        if (history[i].feasible) order.push_back(i);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return *history[a].objective > *history[b].objective; });
    const opt::Evaluation* first_failure = nullptr;
    opt::Evaluation failed;
    int tries = 0;
    for (const std::size_t i : order) {
        if (tries++ >= kConfirmTries) break;
        const opt::Evaluation& e = history[i];
        if (!st.warm_start || !e.warm) {  // evaluated cold already
            so.reported = e;
            so.outcome.best = i;
            break;
        }
        opt::Evaluation cold = opt::evaluate_point(st, e.x, options.evaluate);
        if (cold.feasible && std::abs(*cold.objective - *e.objective) <= 1e-6 * std::abs(*e.objective)) {
            cold.phase = e.phase;
            cold.start = e.start;
            so.reported = std::move(cold);
            so.outcome.best = i;
            break;
        }
        if (!first_failure) {
            failed = std::move(cold);
            first_failure = &e;
        }
    }
    if (!first_failure) return;
    const std::string why = failed.succeeded ? (failed.feasible ? "another orbit" : "an infeasible orbit")
                                             : failed.status_text + (failed.message.empty() ? "" : ": " + failed.message);
    const std::string what = "the best design found from a neighbouring orbit (" + variables_text(st, first_failure->x) +
                             ", " + st.objective + " " + num(*first_failure->objective, 6) +
                             ") is not reached from the initial state (a cold start gives " + why + ")";
    if (so.reported) {
        so.message = what + "; reported: the best that is";
    } else {
        so.outcome.best.reset();
        so.status = failed.succeeded ? "infeasible" : failed.status_text;
        so.message = what + (static_cast<int>(order.size()) > kConfirmTries ? "; nor are the next ones" : "");
    }
}

// The optimisation at speed i, from the neighbour's optimum `from` (null: from the study's
// start, with its global phase).
SpeedOutcome optimise_at(const PowerCurveStudy& pc, std::size_t i, const SpeedOutcome* from,
                         const PowerCurveOptions& options, int threads) {
    opt::Study st = pc.optimisation;
    const std::string where = pc.file + ": wind_speeds[" + std::to_string(i) + "]";
    set_user(st.base, wind_speed_info(), pc.wind_speeds[i], where);
    finalize(st.base, where);
    opt::RunOptions run;
    run.threads = threads;
    run.evaluate = options.evaluate;
    SpeedOutcome so;
    so.wind_speed = pc.wind_speeds[i];
    if (from) {
        const opt::Evaluation& b = from->outcome.history[*from->outcome.best];  // its orbit is the warm one's
        for (std::size_t k = 0; k < st.variables.size(); ++k) st.variables[k].start = b.x[k];
        if (st.local) {  // the neighbour's optimum replaces the global search and the other starts
            st.global.reset();
            st.starts = 1;
        }
        if (b.seed.valid()) {
            run.warm = b.seed;
            run.warm_x = b.x;
        }
        so.warm = true;
    }
    so.outcome = opt::optimize(st, run);
    if (so.outcome.best) confirm(st, so, options);
    if (so.reported)
        so.status = so.reported->status_text;
    else if (so.status.empty())
        explain(st, so);
    return so;
}

// The speed itself when it found a feasible optimum, else null.
const SpeedOutcome* feasible(const SpeedOutcome& s) { return s.outcome.best ? &s : nullptr; }

}  // namespace

PowerCurveStudy parse_power_curve_study(const json& j, std::string_view source, const std::string& base_dir) {
    const Where top{std::string(source)};
    reader::object(j, top, "a JSON object (a power-curve study)");
    reader::only_keys(j, top, {"name", "description", "base", "method", "wind_speeds", "start_speed", "efficiency",
                               "variables", "objective", "constraints", "global", "local", "starts", "seed",
                               "warm_start"});
    PowerCurveStudy pc;
    pc.source = j;
    pc.file = std::string(source);
    pc.name = reader::text(reader::require(j, top, "name", "a name (letters, digits, _, -, .)"), top.at("name"));
    if (pc.name.empty() || !std::all_of(pc.name.begin(), pc.name.end(), [](unsigned char c) {
            return std::isalnum(c) || c == '_' || c == '-' || c == '.';
        }))
        top.at("name").fail("'" + pc.name + "': use letters, digits, _, - and . (it names the output NAME.grid.json)");
    pc.wind_speeds = read_wind_speeds(reader::require(j, top, "wind_speeds", "a list of wind speeds or a range"),
                                      top.at("wind_speeds"));
    pc.efficiency = reader::number_in(reader::require(j, top, "efficiency", "the drivetrain's efficiency in (0, 1]"),
                                      top.at("efficiency"), 0.0, 1.0, true);

    // The rest is an optimisation study; maximise power unless told otherwise.
    json o = json::object();
    for (const auto& [k, v] : j.items())
        if (k != "name" && k != "wind_speeds" && k != "start_speed" && k != "efficiency") o[k] = v;
    if (!o.contains("objective")) o["objective"] = "power_W";
    pc.optimisation = opt::parse_study(o, source, base_dir);
    pc.optimisation.source = j;
    if (!j.contains("warm_start")) pc.optimisation.warm_start = true;
    for (std::size_t i = 0; i < pc.optimisation.variables.size(); ++i)
        if (pc.optimisation.variables[i].name == "V0")
            top.at("variables").at(i).at("name").fail("'V0' is the power curve's wind speed; it cannot also be a variable");
    // Every speed must make a valid design with the base.
    for (std::size_t i = 0; i < pc.wind_speeds.size(); ++i) {
        Params p = pc.optimisation.base;
        const std::string where = pc.file + ": wind_speeds[" + std::to_string(i) + "]";
        set_user(p, wind_speed_info(), pc.wind_speeds[i], where);
        finalize(p, where);
    }
    pc.start = read_start(j, top, pc.wind_speeds, get_user(pc.optimisation.base, wind_speed_info()));
    return pc;
}

PowerCurveStudy load_power_curve_study(const std::string& path) {
    const json j = parse_json_text_ordered(read_text_file(path, "study file"), path);
    const auto dir = std::filesystem::path(path).parent_path();
    return parse_power_curve_study(j, path, dir.empty() ? "." : dir.string());
}

PowerCurve run_power_curve(const PowerCurveStudy& pc, const PowerCurveOptions& options) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::size_t n = pc.wind_speeds.size();
    PowerCurve curve;
    curve.speeds.resize(n);
    std::mutex mutex;
    std::size_t done = 0;
    const auto report = [&] {
        if (!options.progress) return;
        const std::lock_guard lock(mutex);
        options.progress(++done, n);
    };

    curve.speeds[pc.start] = optimise_at(pc, pc.start, nullptr, options, options.threads);
    report();
    // The two chains, upward and downward from the start; each writes only its own speeds.
    const std::size_t up = n - 1 - pc.start, down = pc.start;
    const int inner = (up > 0 && down > 0) ? 1 : options.threads;
    for_each_slot(2, options.threads, [&](std::size_t chain) {
        const SpeedOutcome* from = feasible(curve.speeds[pc.start]);
        const std::size_t steps = chain == 0 ? up : down;
        for (std::size_t k = 1; k <= steps; ++k) {
            const std::size_t i = chain == 0 ? pc.start + k : pc.start - k;
            curve.speeds[i] = optimise_at(pc, i, from, options, inner);
            if (curve.speeds[i].outcome.best) from = &curve.speeds[i];
            report();
        }
    });

    for (const auto& s : curve.speeds)
        if (s.outcome.best) {
            if (!curve.cut_in) curve.cut_in = s.wind_speed;
            curve.cut_out = s.wind_speed;
        }
    for (auto& s : curve.speeds) {
        if (s.outcome.best) continue;
        if (curve.cut_in && s.wind_speed < *curve.cut_in)
            s.message = "below cut-in (" + num(*curve.cut_in) + " m/s): " + s.message;
        else if (curve.cut_out && s.wind_speed > *curve.cut_out)
            s.message = "above cut-out (" + num(*curve.cut_out) + " m/s): " + s.message;
    }
    curve.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return curve;
}

namespace {

std::vector<GridPoint> points_of(const PowerCurveStudy& pc, const PowerCurve& curve) {
    std::vector<GridPoint> out;
    for (std::size_t i = 0; i < curve.speeds.size(); ++i) {
        const SpeedOutcome& s = curve.speeds[i];
        Params p = pc.optimisation.base;
        json r;
        r["status"] = s.status;
        if (!s.message.empty()) r["message"] = s.message;
        if (s.reported) {
            const opt::Evaluation& b = *s.reported;
            p = b.params;
            json m = b.metrics.to_json();
            if (const auto power = b.metrics.get("power_W")) m[kElectrical] = pc.efficiency * *power;
            r["metrics"] = std::move(m);
        } else {
            set_user(p, wind_speed_info(), s.wind_speed, "power curve");
            finalize(p, "power curve");
            r["metrics"] = json::object();
        }
        r["evaluations"] = s.outcome.history.size();
        r["seconds"] = s.outcome.seconds;
        out.push_back({i, p, std::move(r)});
    }
    return out;
}

}  // namespace

json power_curve_json(const PowerCurveStudy& pc, const PowerCurve& curve) {
    json g = grid_json(pc.source, points_of(pc, curve), curve.speeds.size(), curve.seconds);
    json summary;
    summary["efficiency"] = pc.efficiency;
    summary["cut_in_mps"] = curve.cut_in ? json(*curve.cut_in) : json(nullptr);
    summary["cut_out_mps"] = curve.cut_out ? json(*curve.cut_out) : json(nullptr);
    std::optional<double> max_power;
    std::optional<double> at;
    std::size_t evaluations = 0;
    double rhs = 0.0;
    for (const auto& s : curve.speeds) {
        evaluations += s.outcome.history.size();
        for (const auto& e : s.outcome.history)
            if (const auto r = e.metrics.get("rhs_evaluations")) rhs += *r;
        if (!s.reported) continue;
        const auto p = s.reported->metrics.get("power_W");
        if (p && (!max_power || *p > *max_power)) {
            max_power = p;
            at = s.wind_speed;
        }
    }
    summary["max_power_W"] = max_power ? json(*max_power) : json(nullptr);
    summary["max_power_electrical_W"] = max_power ? json(pc.efficiency * *max_power) : json(nullptr);
    summary["max_power_at_mps"] = at ? json(*at) : json(nullptr);
    summary["evaluations"] = evaluations;
    summary["rhs_evaluations"] = static_cast<long long>(rhs);
    g["power_curve"] = std::move(summary);
    return g;
}

std::string power_curve_csv(const PowerCurveStudy& pc, const PowerCurve& curve) {
    std::vector<const ParamInfo*> varying{&wind_speed_info()};
    for (const auto& v : pc.optimisation.variables) varying.push_back(v.info);
    return grid_csv(varying, points_of(pc, curve), {kElectrical});
}

}  // namespace kite::site
