// Reading and validating optimisation studies: every check happens here, once, and every
// error is one line naming the file, the key path, the value and what is allowed.
#include "kite/optimize.hpp"

#include <nlopt.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace kite::opt {

namespace {

using json = nlohmann::ordered_json;

std::string num(double v) {
    std::ostringstream s;
    s.precision(12);
    s << v;
    return s.str();
}

std::string join(const std::vector<std::string>& names) {
    std::string out;
    for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
    return out;
}

// Algorithms that need a subsidiary optimiser or that do not respect bounds.
bool excluded(std::string_view name) {
    return name.find("AUGLAG") != std::string_view::npos || name.find("MLSL") != std::string_view::npos ||
           name == "LN_NEWUOA";
}

bool derivative_free(std::string_view name) { return name.starts_with("GN_") || name.starts_with("LN_"); }

class Reader {
public:
    explicit Reader(std::string source) : source_(std::move(source)) {}

    [[noreturn]] void fail(const std::string& key, const std::string& what) const {
        throw InputError(source_ + ": " + key + ": " + what);
    }

    static std::string shown(const json& v) {
        std::string s = v.dump();
        if (s.size() > 60) s = s.substr(0, 57) + "...";
        return s;
    }

    void only_keys(const json& obj, const std::string& key, const std::vector<std::string>& allowed) const {
        for (const auto& [k, v] : obj.items())
            if (std::find(allowed.begin(), allowed.end(), k) == allowed.end())
                fail(key.empty() ? k : key + "." + k, "unknown key; allowed keys: " + join(allowed));
    }

    const json& object(const json& j, const std::string& key) const {
        if (!j.is_object()) fail(key, "expected a JSON object, got " + std::string(j.type_name()) + " " + shown(j));
        return j;
    }

    double number(const json& j, const std::string& key, const std::string& allowed) const {
        if (!j.is_number()) fail(key, "expected a number (" + allowed + "), got " + std::string(j.type_name()) + " " + shown(j));
        const double v = j.get<double>();
        if (!std::isfinite(v)) fail(key, "must be finite");
        return v;
    }

    double number_in(const json& j, const std::string& key, double lo, double hi, bool lo_open) const {
        const std::string allowed = std::string(lo_open ? "(" : "[") + num(lo) + ", " + num(hi) + "]";
        const double v = number(j, key, allowed);
        if (lo_open ? v <= lo : v < lo) fail(key, num(v) + " is out of range; allowed " + allowed);
        if (v > hi) fail(key, num(v) + " is out of range; allowed " + allowed);
        return v;
    }

    long long integer_in(const json& j, const std::string& key, long long lo, long long hi) const {
        const std::string allowed = "a whole number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
        if (!j.is_number_integer() && !(j.is_number_float() && std::floor(j.get<double>()) == j.get<double>()))
            fail(key, "expected " + allowed + ", got " + shown(j));
        const double d = j.get<double>();
        if (d < static_cast<double>(lo) || d > static_cast<double>(hi)) fail(key, shown(j) + " is out of range; allowed " + allowed);
        return static_cast<long long>(d);
    }

    std::string string(const json& j, const std::string& key, const std::string& allowed) const {
        if (!j.is_string()) fail(key, "expected a string (" + allowed + "), got " + std::string(j.type_name()) + " " + shown(j));
        return j.get<std::string>();
    }

    const ParamInfo& param(const json& j, const std::string& key) const {
        const std::string name = string(j, key, "a parameter name, as 'kite params' lists them");
        const ParamInfo* info = find_param(name);
        if (!info) {
            std::string msg = "unknown parameter '" + name + "'";
            const auto near = close_matches(name);
            if (!near.empty()) msg += "; did you mean " + join(near) + "?";
            fail(key, msg + " ('kite params' lists them all)");
        }
        return *info;
    }

    // A value for `info` in interface units, checked against the registry's range.
    double param_value(const json& j, const std::string& key, const ParamInfo& info) const {
        const std::string allowed = range_text(info) + " " + std::string(info.unit);
        const double v = number(j, key, std::string(info.name) + " in " + allowed);
        Params scratch;
        try {
            set_user(scratch, info, v, source_ + ": " + key);
        } catch (const InputError&) {
            fail(key, num(v) + " is outside " + std::string(info.name) + "'s range; allowed " + allowed);
        }
        return v;
    }

    const std::string& source() const { return source_; }

private:
    std::string source_;
};

Phase read_phase(const Reader& r, const json& j, const std::string& key, bool constrained) {
    r.object(j, key);
    r.only_keys(j, key, {"algorithm", "max_evaluations", "xtol", "ftol_rel", "ftol_abs", "initial_step", "stop_value"});
    Phase ph;
    if (!j.contains("algorithm")) r.fail(key + ".algorithm", "missing; allowed: " + join(algorithm_names()));
    std::string name = r.string(j["algorithm"], key + ".algorithm", "an NLopt algorithm name");
    if (name.starts_with("NLOPT_")) name = name.substr(6);
    const nlopt_algorithm a = nlopt_algorithm_from_string(name.c_str());
    if (static_cast<int>(a) < 0)
        r.fail(key + ".algorithm", "unknown algorithm '" + name + "'; allowed: " + join(algorithm_names()));
    if (!derivative_free(name))
        r.fail(key + ".algorithm", "'" + name + "' needs derivatives, which the simulator does not give; allowed: " +
                                       join(algorithm_names()));
    if (excluded(name))
        r.fail(key + ".algorithm", "'" + name + "' needs a subsidiary optimiser or ignores bounds (constraints are "
                                   "handled without AUGLAG: see README); allowed: " + join(algorithm_names()));
    ph.algorithm = name;
    ph.code = static_cast<int>(a);
    ph.native_constraints = constrained && supports_constraints(name);
    if (j.contains("max_evaluations"))
        ph.max_evaluations = static_cast<int>(r.integer_in(j["max_evaluations"], key + ".max_evaluations", 1, 1000000));
    if (j.contains("xtol")) ph.xtol = r.number_in(j["xtol"], key + ".xtol", 0.0, 1.0, false);
    if (j.contains("ftol_rel")) ph.ftol_rel = r.number_in(j["ftol_rel"], key + ".ftol_rel", 0.0, 1.0, false);
    if (j.contains("ftol_abs")) ph.ftol_abs = r.number_in(j["ftol_abs"], key + ".ftol_abs", 0.0, 1e12, false);
    if (j.contains("initial_step")) ph.initial_step = r.number_in(j["initial_step"], key + ".initial_step", 0.0, 1.0, true);
    if (j.contains("stop_value")) ph.stop_value = r.number(j["stop_value"], key + ".stop_value", "any number");
    return ph;
}

Constraint read_constraint(const Reader& r, const json& j, const std::string& key) {
    const std::string text = r.string(j, key, "\"METRIC >= NUMBER\" or \"METRIC <= NUMBER\"");
    const std::string usage = "expected \"METRIC >= NUMBER\" or \"METRIC <= NUMBER\", for example \"tension_min_N >= 0\"";
    std::size_t op = text.find(">=");
    bool at_least = true;
    if (op == std::string::npos) {
        op = text.find("<=");
        at_least = false;
    }
    if (op == std::string::npos) r.fail(key, "'" + text + "': " + usage);
    auto trim = [](std::string s) {
        const auto b = s.find_first_not_of(" \t");
        const auto e = s.find_last_not_of(" \t");
        return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
    };
    Constraint c;
    c.text = text;
    c.at_least = at_least;
    c.metric = trim(text.substr(0, op));
    const std::string bound = trim(text.substr(op + 2));
    const auto& names = metric_names();
    if (std::find(names.begin(), names.end(), c.metric) == names.end()) {
        std::vector<std::string> all(names.begin(), names.end());
        const auto near = close_matches(c.metric, names);
        r.fail(key, "'" + text + "': unknown metric '" + c.metric + "'" +
                        (near.empty() ? std::string() : " (did you mean " + join(near) + "?)") + "; allowed: " + join(all));
    }
    double v = 0.0;
    const auto [ptr, ec] = std::from_chars(bound.data(), bound.data() + bound.size(), v);
    if (bound.empty() || ec != std::errc() || ptr != bound.data() + bound.size() || !std::isfinite(v))
        r.fail(key, "'" + text + "': '" + bound + "' is not a number; " + usage);
    c.bound = v;
    c.scale = std::max(std::abs(v), 1.0);
    return c;
}

}  // namespace

const std::vector<std::string>& objective_names() {
    static const std::vector<std::string> names{"cp", "power_W"};
    return names;
}

std::vector<std::string> algorithm_names() {
    std::vector<std::string> out;
    for (int a = 0; a < NLOPT_NUM_ALGORITHMS; ++a) {
        const std::string name = nlopt_algorithm_to_string(static_cast<nlopt_algorithm>(a));
        if (derivative_free(name) && !excluded(name)) out.push_back(name);
    }
    return out;
}

bool supports_constraints(std::string_view a) {
    return a == "LN_COBYLA" || a == "GN_ISRES" || a == "GN_ORIG_DIRECT" || a == "GN_ORIG_DIRECT_L" || a == "GN_AGS";
}

Study parse_study(const json& j, std::string_view source, const std::string& base_dir) {
    const Reader r{std::string(source)};
    if (!j.is_object()) r.fail("(top level)", "expected a JSON object (an optimisation study), got " + std::string(j.type_name()));
    r.only_keys(j, "", {"description", "base", "method", "variables", "objective", "constraints", "global", "local",
                        "starts", "seed", "continuation"});
    Study s;
    s.source = j;
    s.file = std::string(source);

    // Base parameters: an object, or the name of a parameter file (relative to the study).
    if (j.contains("base")) {
        const json& b = j["base"];
        if (b.is_string()) {
            const std::filesystem::path path = std::filesystem::path(base_dir) / b.get<std::string>();
            try {
                apply_file(s.base, path.string());
            } catch (const InputError& e) {
                r.fail("base", e.what());
            }
        } else if (b.is_object()) {
            apply_json(s.base, nlohmann::json(b), r.source() + ": base");
        } else {
            r.fail("base", "expected a JSON object of parameters or a parameter file name, got " + std::string(b.type_name()));
        }
    }

    if (j.contains("method")) {
        const std::string m = r.string(j["method"], "method", "a simulation method");
        const auto method = parse_method(m);
        if (!method) r.fail("method", "unknown method '" + m + "'; allowed: " + method_list());
        s.method = *method;
    }

    if (!j.contains("objective")) r.fail("objective", "missing; allowed: " + join(objective_names()));
    s.objective = r.string(j["objective"], "objective", join(objective_names()));
    if (std::find(objective_names().begin(), objective_names().end(), s.objective) == objective_names().end())
        r.fail("objective", "unknown objective '" + s.objective + "' (it is maximised); allowed: " + join(objective_names()));

    if (j.contains("continuation")) {
        const json& c = r.object(j["continuation"], "continuation");
        r.only_keys(c, "continuation", {"parameter", "values"});
        if (!c.contains("parameter")) r.fail("continuation.parameter", "missing; expected a parameter name, e.g. \"V0\"");
        Continuation cont;
        cont.info = &r.param(c["parameter"], "continuation.parameter");
        cont.parameter = std::string(cont.info->name);
        if (!c.contains("values") || !c["values"].is_array() || c["values"].empty())
            r.fail("continuation.values", "expected a non-empty array of values of " + cont.parameter);
        for (std::size_t i = 0; i < c["values"].size(); ++i)
            cont.values.push_back(r.param_value(c["values"][i], "continuation.values[" + std::to_string(i) + "]", *cont.info));
        s.continuation = std::move(cont);
    }

    if (!j.contains("variables") || !j["variables"].is_array() || j["variables"].empty())
        r.fail("variables", "expected a non-empty array of {\"name\", \"lower\", \"upper\", \"start\"?}");
    for (std::size_t i = 0; i < j["variables"].size(); ++i) {
        const std::string key = "variables[" + std::to_string(i) + "]";
        const json& v = r.object(j["variables"][i], key);
        r.only_keys(v, key, {"name", "lower", "upper", "start"});
        for (const char* k : {"name", "lower", "upper"})
            if (!v.contains(k)) r.fail(key + "." + k, "missing");
        Variable var;
        var.info = &r.param(v["name"], key + ".name");
        var.name = std::string(var.info->name);
        for (const auto& other : s.variables)
            if (other.name == var.name) r.fail(key + ".name", "'" + var.name + "' is already a variable");
        if (s.continuation && s.continuation->parameter == var.name)
            r.fail(key + ".name", "'" + var.name + "' is the continuation parameter; it cannot also be a variable");
        var.lower = r.param_value(v["lower"], key + ".lower", *var.info);
        var.upper = r.param_value(v["upper"], key + ".upper", *var.info);
        if (!(var.lower < var.upper))
            r.fail(key + ".lower", num(var.lower) + " must be below upper = " + num(var.upper));
        if (v.contains("start")) {
            var.start = r.param_value(v["start"], key + ".start", *var.info);
            if (var.start < var.lower || var.start > var.upper)
                r.fail(key + ".start", num(var.start) + " is outside the bounds; allowed [" + num(var.lower) + ", " +
                                           num(var.upper) + "]");
        } else {
            const double b = get_user(s.base, *var.info);
            var.start = (b >= var.lower && b <= var.upper) ? b : 0.5 * (var.lower + var.upper);
        }
        s.variables.push_back(var);
    }

    if (j.contains("constraints")) {
        if (!j["constraints"].is_array()) r.fail("constraints", "expected an array of \"METRIC >= NUMBER\" / \"METRIC <= NUMBER\"");
        for (std::size_t i = 0; i < j["constraints"].size(); ++i)
            s.constraints.push_back(read_constraint(r, j["constraints"][i], "constraints[" + std::to_string(i) + "]"));
    }
    const bool constrained = !s.constraints.empty();
    if (j.contains("global")) s.global = read_phase(r, j["global"], "global", constrained);
    if (j.contains("local")) s.local = read_phase(r, j["local"], "local", constrained);
    if (!s.global && !s.local) r.fail("global", "missing: a study needs a global phase, a local phase or both");
    // Dimension limits NLopt enforces only once running: refuse them here, with the reason.
    const std::size_t n = s.variables.size();
    for (const auto* ph : {s.global ? &*s.global : nullptr, s.local ? &*s.local : nullptr}) {
        if (!ph) continue;
        const std::string key = ph == (s.global ? &*s.global : nullptr) ? "global.algorithm" : "local.algorithm";
        if (ph->algorithm == "GN_AGS" && n > 10)
            r.fail(key, "GN_AGS takes at most 10 variables, the study has " + std::to_string(n));
        if (ph->algorithm == "LN_NEWUOA_BOUND" && n < 2)
            r.fail(key, "LN_NEWUOA_BOUND needs at least 2 variables; with one, use LN_BOBYQA or LN_COBYLA");
    }
    if (j.contains("starts")) s.starts = static_cast<int>(r.integer_in(j["starts"], "starts", 1, 10000));
    if (s.starts > 1 && !s.local) r.fail("starts", std::to_string(s.starts) + " starts need a local phase; add \"local\" or set starts to 1");
    if (j.contains("seed")) s.seed = static_cast<std::uint64_t>(r.integer_in(j["seed"], "seed", 0, 4294967295LL));

    // The base design itself must be a valid one (the variables then move within it).
    finalize(s.base, r.source() + ": base");
    return s;
}

Study load_study(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw InputError(path + ": cannot open the study file for reading");
    nlohmann::ordered_json j;
    try {
        j = nlohmann::ordered_json::parse(in);
    } catch (const nlohmann::json::exception& e) {
        // parse_error (malformed) or out_of_range (a number too large for a double):
        // "[json.exception.parse_error.101] parse error at line L, column C: ..."
        std::string what = e.what();
        const auto at = what.find("] ");
        throw InputError(path + ": malformed JSON: " + (at == std::string::npos ? what : what.substr(at + 2)));
    }
    const auto dir = std::filesystem::path(path).parent_path();
    return parse_study(j, path, dir.empty() ? "." : dir.string());
}

}  // namespace kite::opt
