// Reading and validating optimisation studies: every check happens here, once, through the
// shared study reader (reader.hpp), so every error is one line naming the file, the key
// path, the value and what is allowed.
#include "kite/optimize.hpp"

#include "kite/io.hpp"
#include "kite/reader.hpp"

#include <nlopt.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <sstream>

namespace kite::opt {

namespace {

using json = nlohmann::ordered_json;
using reader::join;
using reader::Where;

std::string num(double v) {
    std::ostringstream s;
    s.precision(12);
    s << v;
    return s.str();
}

// Algorithms that need a subsidiary optimiser or that do not respect bounds.
bool excluded(std::string_view name) {
    return name.find("AUGLAG") != std::string_view::npos || name.find("MLSL") != std::string_view::npos ||
           name == "LN_NEWUOA";
}

bool derivative_free(std::string_view name) { return name.starts_with("GN_") || name.starts_with("LN_"); }

std::string read_algorithm(const json& j, const Where& w) {
    std::string name = reader::text(reader::require(j, w, "algorithm", "an NLopt algorithm: " + join(algorithm_names())),
                                    w.at("algorithm"), "an NLopt algorithm name");
    if (name.starts_with("NLOPT_")) name = name.substr(6);
    const Where wa = w.at("algorithm");
    if (static_cast<int>(nlopt_algorithm_from_string(name.c_str())) < 0) {
        const auto all = algorithm_names();
        const std::vector<std::string_view> views(all.begin(), all.end());
        wa.fail(unknown_name_message("algorithm", name, close_matches(name, views), "allowed: " + join(all)));
    }
    if (!derivative_free(name))
        wa.fail("'" + name + "' needs derivatives, which the simulator does not give; allowed: " + join(algorithm_names()));
    if (excluded(name))
        wa.fail("'" + name + "' needs a subsidiary optimiser or ignores bounds (constraints are handled without "
                "AUGLAG, by ranking infeasible points below feasible ones); allowed: " + join(algorithm_names()));
    return name;
}

Phase read_phase(const json& j, const Where& w, bool constrained) {
    reader::object(j, w, "a phase {\"algorithm\", \"max_evaluations\"?, ...}");
    reader::only_keys(j, w, {"algorithm", "max_evaluations", "xtol", "ftol_rel", "ftol_abs", "initial_step", "stop_value"});
    Phase ph;
    ph.algorithm = read_algorithm(j, w);
    ph.code = static_cast<int>(nlopt_algorithm_from_string(ph.algorithm.c_str()));
    ph.native_constraints = constrained && supports_constraints(ph.algorithm);
    if (j.contains("max_evaluations"))
        ph.max_evaluations =
            static_cast<int>(reader::integer_in(j["max_evaluations"], w.at("max_evaluations"), 1, 1000000));
    if (j.contains("xtol")) ph.xtol = reader::number_in(j["xtol"], w.at("xtol"), 0.0, 1.0);
    if (j.contains("ftol_rel")) ph.ftol_rel = reader::number_in(j["ftol_rel"], w.at("ftol_rel"), 0.0, 1.0);
    if (j.contains("ftol_abs")) ph.ftol_abs = reader::number_in(j["ftol_abs"], w.at("ftol_abs"), 0.0, 1e12);
    if (j.contains("initial_step"))
        ph.initial_step = reader::number_in(j["initial_step"], w.at("initial_step"), 0.0, 1.0, true);
    if (j.contains("stop_value")) ph.stop_value = reader::number(j["stop_value"], w.at("stop_value"));
    return ph;
}

std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t");
    const auto e = s.find_last_not_of(" \t");
    return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

Constraint read_constraint(const json& j, const Where& w) {
    const std::string usage = "expected \"METRIC >= NUMBER\" or \"METRIC <= NUMBER\", for example \"tension_min_N >= 0\"";
    const std::string text = reader::text(j, w, "\"METRIC >= NUMBER\" or \"METRIC <= NUMBER\"");
    Constraint c;
    c.text = text;
    std::size_t op = text.find(">=");
    c.at_least = op != std::string::npos;
    if (!c.at_least) op = text.find("<=");
    if (op == std::string::npos) w.fail("'" + text + "': " + usage);
    c.metric = trim(text.substr(0, op));
    const std::string bound = trim(text.substr(op + 2));
    std::vector<std::string_view> names = metric_names();
    names.insert(names.end(), tether_metric_names().begin(), tether_metric_names().end());
    if (std::find(names.begin(), names.end(), c.metric) == names.end()) {
        const std::vector<std::string> all(names.begin(), names.end());
        w.fail("'" + text + "': " + unknown_name_message("metric", c.metric, close_matches(c.metric, names),
                                                          "allowed: " + join(all)));
    }
    double v = 0.0;
    const auto [ptr, ec] = std::from_chars(bound.data(), bound.data() + bound.size(), v);
    if (bound.empty() || ec != std::errc() || ptr != bound.data() + bound.size() || !std::isfinite(v))
        w.fail("'" + text + "': '" + bound + "' is not a number; " + usage);
    c.bound = v;
    c.scale = std::max(std::abs(v), 1.0);
    return c;
}

// Base parameters: an object, or the name of a parameter file (relative to the study).
void read_base(Study& s, const json& b, const Where& w, const std::string& base_dir) {
    if (!b.is_string()) return reader::apply_parameters(s.base, b, w);
    const std::filesystem::path path = std::filesystem::path(base_dir) / b.get<std::string>();
    try {
        apply_file(s.base, path.string());
    } catch (const InputError& e) {
        w.fail(e.what());
    }
}

Continuation read_continuation(const json& c, const Where& w) {
    reader::object(c, w, "{\"parameter\": NAME, \"values\": [...]}");
    reader::only_keys(c, w, {"parameter", "values"});
    Continuation cont;
    cont.info = &reader::parameter(reader::require(c, w, "parameter", "a parameter name, e.g. \"V0\""), w.at("parameter"));
    cont.parameter = std::string(cont.info->name);
    const Where wv = w.at("values");
    if (!c.contains("values") || !c["values"].is_array() || c["values"].empty())
        wv.fail("expected a non-empty array of values of " + cont.parameter);
    for (std::size_t i = 0; i < c["values"].size(); ++i)
        cont.values.push_back(reader::parameter_value(c["values"][i], wv.at(i), *cont.info));
    return cont;
}

Variable read_variable(const Study& s, const json& v, const Where& w) {
    reader::object(v, w, "a variable {\"name\", \"lower\", \"upper\", \"start\"?}");
    reader::only_keys(v, w, {"name", "lower", "upper", "start"});
    Variable var;
    var.info = &reader::parameter(reader::require(v, w, "name", "a parameter name"), w.at("name"));
    var.name = std::string(var.info->name);
    for (const auto& other : s.variables)
        if (other.name == var.name) w.at("name").fail("'" + var.name + "' is already a variable");
    if (s.continuation && s.continuation->parameter == var.name)
        w.at("name").fail("'" + var.name + "' is the continuation parameter; it cannot also be a variable");
    var.lower = reader::parameter_value(reader::require(v, w, "lower", "a number"), w.at("lower"), *var.info);
    var.upper = reader::parameter_value(reader::require(v, w, "upper", "a number"), w.at("upper"), *var.info);
    if (!(var.lower < var.upper)) w.at("lower").fail(num(var.lower) + " must be below upper = " + num(var.upper));
    if (v.contains("start")) {
        var.start = reader::parameter_value(v["start"], w.at("start"), *var.info);
        if (var.start < var.lower || var.start > var.upper)
            w.at("start").fail(num(var.start) + " is outside the bounds; allowed [" + num(var.lower) + ", " +
                               num(var.upper) + "]");
    } else {
        const double b = get_user(s.base, *var.info);
        var.start = (b >= var.lower && b <= var.upper) ? b : 0.5 * (var.lower + var.upper);
    }
    return var;
}

void read_variables(Study& s, const json& j, const Where& top) {
    const Where w = top.at("variables");
    if (!j.contains("variables") || !j["variables"].is_array() || j["variables"].empty())
        w.fail("expected a non-empty array of {\"name\", \"lower\", \"upper\", \"start\"?}");
    for (std::size_t i = 0; i < j["variables"].size(); ++i)
        s.variables.push_back(read_variable(s, j["variables"][i], w.at(i)));
}

void read_constraints(Study& s, const json& j, const Where& top) {
    if (!j.contains("constraints")) return;
    const Where w = top.at("constraints");
    if (!j["constraints"].is_array()) w.fail("expected an array of \"METRIC >= NUMBER\" / \"METRIC <= NUMBER\"");
    for (std::size_t i = 0; i < j["constraints"].size(); ++i)
        s.constraints.push_back(read_constraint(j["constraints"][i], w.at(i)));
}

// Dimension limits NLopt enforces only once running: refuse them here, with the reason.
void check_dimensions(const Phase& ph, const Where& w, std::size_t n) {
    if (ph.algorithm == "GN_AGS" && n > 10)
        w.fail("GN_AGS takes at most 10 variables, the study has " + std::to_string(n));
    if (ph.algorithm == "LN_NEWUOA_BOUND" && n < 2)
        w.fail("LN_NEWUOA_BOUND needs at least 2 variables; with one, use LN_BOBYQA or LN_COBYLA");
}

void read_phases(Study& s, const json& j, const Where& top) {
    const bool constrained = !s.constraints.empty();
    if (j.contains("global")) s.global = read_phase(j["global"], top.at("global"), constrained);
    if (j.contains("local")) s.local = read_phase(j["local"], top.at("local"), constrained);
    if (!s.global && !s.local) top.at("global").fail("missing: a study needs a global phase, a local phase or both");
    if (s.global) check_dimensions(*s.global, top.at("global").at("algorithm"), s.variables.size());
    if (s.local) check_dimensions(*s.local, top.at("local").at("algorithm"), s.variables.size());
    if (j.contains("starts")) s.starts = static_cast<int>(reader::integer_in(j["starts"], top.at("starts"), 1, 10000));
    if (s.starts > 1 && !s.local)
        top.at("starts").fail(std::to_string(s.starts) + " starts need a local phase; add \"local\" or set starts to 1");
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
    const Where top{std::string(source)};
    reader::object(j, top, "a JSON object (an optimisation study)");
    reader::only_keys(j, top, {"description", "base", "method", "variables", "objective", "constraints", "global",
                               "local", "starts", "seed", "continuation", "warm_start"});
    Study s;
    s.source = j;
    s.file = std::string(source);
    if (j.contains("base")) read_base(s, j["base"], top.at("base"), base_dir);
    s.method = reader::method(j, top);
    s.objective = reader::choice(reader::require(j, top, "objective", "one of " + join(objective_names()) + " (maximised)"),
                                 top.at("objective"), objective_names(), "objective");
    if (j.contains("continuation")) s.continuation = read_continuation(j["continuation"], top.at("continuation"));
    read_variables(s, j, top);
    read_constraints(s, j, top);
    read_phases(s, j, top);
    if (j.contains("seed"))
        s.seed = static_cast<std::uint64_t>(reader::integer_in(j["seed"], top.at("seed"), 0, 4294967295LL));
    if (j.contains("warm_start")) s.warm_start = reader::boolean(j["warm_start"], top.at("warm_start"));
    // The base design itself must be a valid one (the variables then move within it).
    finalize(s.base, s.file + ": base");
    return s;
}

Study load_study(const std::string& path) {
    const json j = parse_json_text_ordered(read_text_file(path, "study file"), path);
    const auto dir = std::filesystem::path(path).parent_path();
    return parse_study(j, path, dir.empty() ? "." : dir.string());
}

}  // namespace kite::opt
