// The documents an optimisation writes: the outcome (best, result, history), and the
// best points as a result grid (the sweep's writer, grid.hpp; JSON and CSV).
#include "kite/optimize.hpp"

#include "kite/grid.hpp"
#include "kite/version.hpp"

#include <cmath>

namespace kite::opt {

namespace {

using ojson = nlohmann::ordered_json;

constexpr const char* kNoFeasible = "no feasible design was found at this step";

ojson variables_json(const Study& s, const std::vector<double>& x) {
    ojson j = ojson::object();
    for (std::size_t i = 0; i < s.variables.size() && i < x.size(); ++i)
        j[s.variables[i].name] = value_json(*s.variables[i].info, x[i]);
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

ojson best_json(const Study& s, const Outcome& o) {
    if (!o.best) return nullptr;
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
    return best;
}

ojson history_json(const Study& s, const Outcome& o) {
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
    return hist;
}

}  // namespace

ojson outcome_to_json(const Study& s, const Outcome& o, bool with_study) {
    ojson j;
    if (with_study) {
        j["kite_version"] = kVersion;
        j["study"] = s.source;
    }
    j["best"] = best_json(s, o);
    j["result"] = o.result;
    j["evaluations"] = o.history.size();
    j["seconds"] = o.seconds;
    j["baseline"] = evaluation_json(s, o.baseline);
    ojson phases = ojson::array();
    for (const auto& r : o.phases) phases.push_back(phase_json(s, r));
    j["phases"] = phases;
    j["history"] = history_json(s, o);
    return j;
}

ojson continuation_to_json(const Study& s, const std::vector<StepOutcome>& steps) {
    ojson j;
    j["kite_version"] = kVersion;
    j["study"] = s.source;
    j["continuation"] = s.continuation ? s.continuation->parameter : std::string();
    std::size_t evaluations = 0;
    double seconds = 0.0;
    ojson arr = ojson::array();
    for (const auto& st : steps) {
        ojson one;
        if (s.continuation)
            one[s.continuation->parameter] = value_json(*s.continuation->info, st.value);
        else
            one["value"] = st.value;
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

// The grid's points: each step's best design, or its base design as "infeasible".
static std::vector<GridPoint> step_points(const Study& s, const std::vector<StepOutcome>& steps) {
    std::vector<GridPoint> out;
    for (std::size_t i = 0; i < steps.size(); ++i) {
        const Outcome& o = steps[i].outcome;
        ojson r;
        if (o.best) {
            const Evaluation& b = o.history[*o.best];
            r["status"] = b.status_text;
            r["metrics"] = b.metrics.to_json();
        } else {
            r["status"] = "infeasible";
            r["message"] = kNoFeasible;
            r["metrics"] = ojson::object();
        }
        out.push_back({i, step_params(s, steps[i]), std::move(r)});
    }
    return out;
}

ojson grid_json(const Study& s, const std::vector<StepOutcome>& steps) {
    double seconds = 0.0;
    for (const auto& st : steps) seconds += st.outcome.seconds;
    return grid_json(s.source, step_points(s, steps), steps.size(), seconds);
}

std::string grid_csv(const Study& s, const std::vector<StepOutcome>& steps) {
    // The parameters that vary: the continuation's, then the decision variables.
    std::vector<const ParamInfo*> varying;
    if (s.continuation) varying.push_back(s.continuation->info);
    for (const auto& v : s.variables) varying.push_back(v.info);
    return grid_csv(varying, step_points(s, steps));
}

}  // namespace kite::opt
