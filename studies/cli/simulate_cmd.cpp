// `kite simulate`: one design, its result as JSON and optionally its time trace.
#include "command.hpp"
#include "progress.hpp"

#include "kite/io.hpp"
#include "kite/params.hpp"
#include "kite/reader.hpp"
#include "kite/simulate.hpp"
#include "kite/version.hpp"

#include <chrono>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

namespace kite::cli {

std::string statuses_and_metrics_text() {
    std::string text = "Statuses:";
    for (int s = 0; s <= static_cast<int>(Status::non_finite); ++s)
        text += " " + std::string(status_name(static_cast<Status>(s)));
    text += " (completed: the paper method ran to its end).\nMetrics on success:";
    for (const auto name : metric_names()) text += " " + std::string(name);
    text += "\norbit_residual, orbit_iterations and orbit_multiplier come with the converged and orbit methods.\n"
            "With an elastic tether (tether_EA > 0), after tether_power_W:";
    for (const auto name : tether_metric_names()) text += " " + std::string(name);
    text += ".\n"
            "A metric that was not computed is absent; a failed run reports only simulated_s and\n"
            "rhs_evaluations (and the orbit_ metrics when it has them).";
    return text;
}

void add_design_options(CLI::App& app, std::string& params_file, std::vector<std::string>& sets,
                        const std::string& set_more) {
    app.add_option("PARAMS", params_file,
                   "JSON file of parameters {\"NAME\": value, ...}; anything not given keeps its default (Table 2).")
        ->type_name("FILE.json");
    app.add_option("--set", sets,
                   "Set one parameter, NAME=VALUE, in the units 'kite params' lists (angles in degrees). "
                   "Repeatable; applied after the file, the last one wins." +
                       (set_more.empty() ? std::string() : " " + set_more))
        ->type_name("NAME=VALUE")
        ->allow_extra_args(false)
        ->take_all();
    // After --set, so that its values join the list --set has filled.
    app.add_option_function<std::string>(
           "--polar", [&sets](const std::string& file) { sets.push_back(std::string(kPolarKey) + "=" + file); },
           "CSV file of the kite's CL and CD against its effective angle of attack (columns alpha_deg, CL, CD; "
           "docs/formats.md), in place of Eqs. 5-6; the same as --set polar=FILE after the other --set options.")
        ->type_name("FILE.csv");
}

Params read_design(const std::string& params_file, const std::vector<std::string>& sets,
                   const std::function<void(Params&)>& more) {
    Params p;
    std::string source = "parameters";
    if (!params_file.empty()) {
        apply_file(p, params_file);
        source = params_file;
    }
    for (const auto& s : sets) apply_assignment(p, s);
    if (more) more(p);
    if (!sets.empty()) source += " with --set";
    finalize(p, source);
    return p;
}

namespace {

struct SimulateOptions {
    std::string params_file;
    std::vector<std::string> sets;
    std::string method = "orbit";
    std::string trace_file;
    std::string output_file;
    bool quiet = false;
};

std::string result_text(const Params& p, Method method, const Result& r) {
    nlohmann::ordered_json j;
    j["kite_version"] = kVersion;
    j["parameters"] = to_json(p);
    j["method"] = method_name(method);
    j["status"] = status_name(r.status);
    if (!r.message.empty()) j["message"] = r.message;
    j["metrics"] = r.metrics.to_json();
    return j.dump(2) + "\n";
}

std::string summary_text(Method method, const Result& r, double seconds) {
    std::ostringstream s;
    s.precision(6);
    s << "kite simulate: " << status_name(r.status) << " (method " << method_name(method) << ")";
    if (const auto p = r.metrics.get("power_W")) s << ", power_W " << *p;
    if (const auto c = r.metrics.get("cp")) s << ", cp " << *c;
    s << ", in " << Progress::fixed(seconds, 3) << " s";
    return s.str();
}

int run_simulate(const SimulateOptions& o) {
    const Params p = read_design(o.params_file, o.sets);
    const auto method = parse_method(o.method);
    if (!method) {
        const auto names = reader::method_names();
        const std::vector<std::string_view> views(names.begin(), names.end());
        throw InputError("--method: " + unknown_name_message("method", o.method, close_matches(o.method, views),
                                                             "allowed: " + method_list()));
    }

    // Open the outputs first, so an unwritable path is an input error before any work.
    std::optional<AtomicFile> output, trace_out;
    if (!o.output_file.empty()) output.emplace(o.output_file);
    if (!o.trace_file.empty()) trace_out.emplace(o.trace_file);

    std::vector<TraceRow> trace;
    const auto t0 = std::chrono::steady_clock::now();
    const Result r = simulate(p, *method, trace_out ? &trace : nullptr);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    const std::string text = result_text(p, *method, r);
    if (output)
        output->commit(text);
    else
        std::cout << text;
    if (trace_out && is_success(r.status)) {
        std::ostringstream csv;
        write_trace_csv(csv, trace);
        trace_out->commit(csv.str());
    }
    if (!is_success(r.status)) {  // an error: printed even with --quiet
        std::cerr << "kite simulate: status " << status_name(r.status) << ": " << r.message
                  << (trace_out ? " (no trace written)" : "") << '\n';
        return kExitFailedRun;
    }
    summary_line(o.quiet, summary_text(*method, r, seconds));
    return kExitOk;
}

}  // namespace

Command add_simulate(CLI::App& parent) {
    auto o = std::make_shared<SimulateOptions>();
    CLI::App* sim = parent.add_subcommand(
        "simulate",
        "Simulate one design and print its result as JSON: {kite_version, parameters, method, status, message?, "
        "metrics}.");
    add_design_options(*sim, o->params_file, o->sets);
    sim->add_option("--method", o->method,
                    "orbit (default): find the periodic orbit directly by Newton's method on the return map at "
                    "the arm minimum (adaptive Dormand-Prince 5(4) by default), marching only if Newton fails; "
                    "fast, and it reports the orbit's stability. converged: the reference; march until the "
                    "periodic orbit agrees to orbit_rtol between arm minima, then report that cycle (slow). "
                    "paper: the paper's procedure, discard t_discard s, average paper_cycles cycles. "
                    "transient: from the orbit through the parameters' gust (gust_*) until the orbit is regained "
                    "(kite transient has its options and output). The integrator parameter picks rk4 or dopri5 "
                    "for any method.")
        ->type_name(method_list("|"))
        ->capture_default_str();
    sim->add_option("--trace", o->trace_file,
                    "Write the time series of the reported cycles to this CSV file (Figs. 3-5); "
                    "not written when the run fails.")
        ->type_name("FILE.csv");
    add_output_option(*sim, o->output_file, "Write the result JSON to this file instead of stdout");
    add_quiet_flag(*sim, o->quiet);
    sim->footer(statuses_and_metrics_text() + "\n\n" + kExitFooter);
    return {sim, [o] { return run_simulate(*o); }};
}

}  // namespace kite::cli
