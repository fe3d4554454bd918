// The documents an optimisation writes: the outcome (best, result, history), and the
// best points as a result grid in the sweep's format (JSON and CSV).
#include "kite/optimize.hpp"

#include <cmath>
#include <sstream>

namespace kite::opt {

namespace {

using ojson = nlohmann::ordered_json;

constexpr const char* kNoFeasible = "no feasible design was found at this step";

ojson variables_json(const Study& s, const std::vector<double>& x) {
    ojson j = ojson::object();
    for (std::size_t i = 0; i < s.variables.size() && i < x.size(); ++i) j[s.variables[i].name] = x[i];
    return j;
}

ojson constraints_json(const Study& s, const Evaluation& e) {
    ojson arr = ojson::array();
    for (const auto& c : s.constraints) {
        ojson j;
        j["constraint"] = c.text;
        const auto v = e.metrics.get(c.metric);
        if (v) {
            j["value"] = *v;
            j["margin"] = c.margin(*v);
            j["met"] = c.excess(*v) <= 0.0;
        } else {
            j["value"] = nullptr;
            j["met"] = false;
        }
        arr.push_back(j);
    }
    return arr;
}

ojson evaluation_json(const Study& s, const Evaluation& e) {
    ojson j;
    j["parameters"] = to_json(e.params);
    j["variables"] = variables_json(s, e.x);
    j["status"] = e.status_text;
    if (!e.message.empty()) j["message"] = e.message;
    j["objective"] = e.objective ? ojson(*e.objective) : ojson(nullptr);
    j["feasible"] = e.feasible;
    j["constraints"] = constraints_json(s, e);
    j["metrics"] = e.metrics.to_json();
    return j;
}

ojson phase_json(const Study& s, const PhaseReport& r) {
    ojson j;
    j["phase"] = r.phase;
    if (r.phase == "local") j["start"] = r.start;
    j["algorithm"] = r.algorithm;
    j["result"] = r.result;
    j["evaluations"] = r.evaluations;
    j["from"] = variables_json(s, r.x0);
    j["best_objective"] = r.best_objective ? ojson(*r.best_objective) : ojson(nullptr);
    return j;
}

}  // namespace

ojson outcome_to_json(const Study& s, const Outcome& o, bool with_study) {
    ojson j;
    if (with_study) j["study"] = s.source;
    if (o.best) {
        const Evaluation& b = o.history[*o.best];
        ojson best;
        best["parameters"] = to_json(b.params);
        best["variables"] = variables_json(s, b.x);
        best["objective"] = *b.objective;
        best["status"] = b.status_text;
        best["constraints"] = constraints_json(s, b);
        best["metrics"] = b.metrics.to_json();
        best["evaluation"] = *o.best;  // its index in history
        best["phase"] = b.phase;
        if (b.phase == "local") best["start"] = b.start;
        j["best"] = best;
    } else {
        j["best"] = nullptr;
    }
    j["result"] = o.result;
    j["evaluations"] = o.history.size();
    j["seconds"] = o.seconds;
    j["baseline"] = evaluation_json(s, o.baseline);
    ojson phases = ojson::array();
    for (const auto& r : o.phases) phases.push_back(phase_json(s, r));
    j["phases"] = phases;
    ojson hist = ojson::array();
    for (const auto& e : o.history) {
        ojson h;
        h["parameters"] = variables_json(s, e.x);
        h["objective"] = e.objective ? ojson(*e.objective) : ojson(nullptr);
        h["feasible"] = e.feasible;
        h["status"] = e.status_text;
        if (!e.succeeded && !e.message.empty()) h["message"] = e.message;
        if (e.succeeded && !e.feasible) h["violation"] = e.violation;
        h["phase"] = e.phase;
        if (e.phase == "local") h["start"] = e.start;
        hist.push_back(h);
    }
    j["history"] = hist;
    return j;
}

ojson continuation_to_json(const Study& s, const std::vector<StepOutcome>& steps) {
    ojson j;
    j["study"] = s.source;
    j["continuation"] = s.continuation ? s.continuation->parameter : std::string();
    std::size_t evaluations = 0;
    double seconds = 0.0;
    ojson arr = ojson::array();
    for (const auto& st : steps) {
        ojson one;
        one[s.continuation ? s.continuation->parameter : std::string("value")] = st.value;
        const ojson body = outcome_to_json(s, st.outcome, false);
        for (const auto& [k, v] : body.items()) one[k] = v;
        arr.push_back(one);
        evaluations += st.outcome.history.size();
        seconds += st.outcome.seconds;
    }
    j["evaluations"] = evaluations;
    j["seconds"] = seconds;
    j["steps"] = arr;
    return j;
}

// The parameters of a step's grid point: its best design, or (none feasible) the base
// design with the step's value.
static Params step_params(const Study& s, const StepOutcome& st) {
    if (st.outcome.best) return st.outcome.history[*st.outcome.best].params;
    Params base = s.base;
    if (s.continuation) set_user(base, *s.continuation->info, st.value, "continuation");
    finalize(base, "continuation");
    return base;
}

ojson grid_json(const Study& s, const std::vector<StepOutcome>& steps) {
    ojson j;
    j["study"] = s.source;
    ojson points = ojson::array();
    int converged = 0, failed = 0;
    double seconds = 0.0;
    for (const auto& st : steps) {
        const Outcome& o = st.outcome;
        ojson p;
        p["parameters"] = to_json(step_params(s, st));
        if (o.best) {
            const Evaluation& b = o.history[*o.best];
            p["status"] = b.status_text;
            p["metrics"] = b.metrics.to_json();
            ++converged;
        } else {
            p["status"] = "infeasible";
            p["message"] = kNoFeasible;
            p["metrics"] = ojson::object();
            ++failed;
        }
        points.push_back(p);
        seconds += o.seconds;
    }
    j["points"] = points;
    j["summary"] = {{"points", steps.size()}, {"converged", converged}, {"failed", failed}, {"seconds", seconds}};
    return j;
}

std::string grid_csv(const Study& s, const std::vector<StepOutcome>& steps) {
    // The sweep's CSV layout: index, the parameters that vary (the continuation's, then the
    // decision variables), status, every metric, message.
    std::vector<const ParamInfo*> varying;
    if (s.continuation) varying.push_back(s.continuation->info);
    for (const auto& v : s.variables) varying.push_back(v.info);
    const auto number = [](double v) { return ojson(v).dump(); };
    std::ostringstream out;
    out << "index";
    for (const auto* p : varying) out << ',' << p->name;
    out << ",status";
    for (const auto m : metric_names()) out << ',' << m;
    out << ",message\n";
    for (std::size_t i = 0; i < steps.size(); ++i) {
        const StepOutcome& st = steps[i];
        const Params p = step_params(s, st);
        out << i;
        for (const auto* info : varying) out << ',' << number(get_user(p, *info));
        if (!st.outcome.best) {
            out << ",infeasible" << std::string(metric_names().size(), ',') << ",\"" << kNoFeasible << "\"\n";
            continue;
        }
        const Evaluation& b = st.outcome.history[*st.outcome.best];
        out << ',' << b.status_text;
        for (const auto m : metric_names()) {
            out << ',';
            if (const auto v = b.metrics.get(m)) out << number(*v);
        }
        out << ",\n";
    }
    return out.str();
}

}  // namespace kite::opt
