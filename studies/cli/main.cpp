// The `kite` program: the command line over the simulation core.
//
// Exit statuses: 0 success; 2 bad input (nothing written); 3 the evaluation ran but gave
// no valid result (its status says why; the JSON is still written); 1 internal error.
#include "kite/io.hpp"
#include "kite/params.hpp"
#include "kite/simulate.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace {

constexpr int kExitBadInput = 2;
constexpr int kExitFailedRun = 3;

const char* kFooter = R"(Exit status: 0 success; 2 bad input (nothing is written); 3 the model
left its valid range or did not converge (the result's "status" says which); 1 internal error.
See README.md for the parameter file format and the statuses.)";

std::string simulate_footer() {
    std::string text = "Statuses:";
    for (int s = 0; s <= static_cast<int>(kite::Status::non_finite); ++s)
        text += " " + std::string(kite::status_name(static_cast<kite::Status>(s)));
    text += " (completed: the paper method ran to its end).\nMetrics on success:";
    for (const auto name : kite::metric_names()) text += " " + std::string(name);
    text += "\norbit_residual comes with the converged method only. A metric that was not computed is absent;\na failed run reports only simulated_s (and orbit_residual when it has one).\n\n";
    return text + kFooter;
}

struct SimulateOptions {
    std::string params_file;
    std::vector<std::string> sets;
    std::string method = "converged";
    std::string trace_file;
    std::string output_file;
};

int run_params(bool as_json) {
    if (as_json) {
        nlohmann::ordered_json list = nlohmann::ordered_json::array();
        const kite::Params defaults;
        for (const auto& info : kite::registry()) {
            nlohmann::ordered_json e;
            e["name"] = info.name;
            e["unit"] = info.unit;
            e["default"] = kite::get_user(defaults, info);
            e["min"] = info.min;
            e["max"] = info.max;
            e["min_exclusive"] = info.min_open;
            e["integer"] = info.kind == kite::Kind::integer;
            e["group"] = info.group;
            e["description"] = info.description;
            list.push_back(e);
        }
        std::cout << list.dump(2) << '\n';
        return 0;
    }
    const kite::Params defaults;
    std::string_view group;
    std::cout << std::left;
    for (const auto& info : kite::registry()) {
        if (info.group != group) {
            group = info.group;
            std::cout << (group == "kite" ? "" : "\n") << "[" << group << "]\n";
        }
        std::ostringstream def;
        def << std::setprecision(6) << kite::get_user(defaults, info);
        std::cout << "  " << std::setw(13) << info.name << std::setw(9) << info.unit << std::setw(11) << def.str()
                  << std::setw(16) << kite::range_text(info) << info.description << '\n';
    }
    std::cout << "\nColumns: name, unit, default, valid range, description. Angles are in degrees.\n";
    return 0;
}

int run_simulate(const SimulateOptions& o) {
    kite::Params p;
    std::string source = "parameters";
    if (!o.params_file.empty()) {
        kite::apply_file(p, o.params_file);
        source = o.params_file;
    }
    for (const auto& s : o.sets) kite::apply_assignment(p, s);
    if (!o.sets.empty()) source += " with --set";
    kite::finalize(p, source);
    const auto method = kite::parse_method(o.method);
    if (!method) throw kite::InputError("--method " + o.method + ": unknown method; allowed: paper, converged");

    // Open the outputs first, so an unwritable path is an input error before any work.
    std::optional<kite::AtomicFile> output, trace_out;
    if (!o.output_file.empty()) output.emplace(o.output_file);
    if (!o.trace_file.empty()) trace_out.emplace(o.trace_file);

    std::vector<kite::TraceRow> trace;
    const kite::Result r = kite::simulate(p, *method, trace_out ? &trace : nullptr);

    nlohmann::ordered_json j;
    j["parameters"] = kite::to_json(p);
    j["method"] = kite::method_name(*method);
    j["status"] = kite::status_name(r.status);
    if (!r.message.empty()) j["message"] = r.message;
    j["metrics"] = r.metrics.to_json();
    const std::string text = j.dump(2) + "\n";
    std::cout << text;
    if (output) output->commit(text);
    if (trace_out && kite::is_success(r.status)) {
        std::ostringstream csv;
        kite::write_trace_csv(csv, trace);
        trace_out->commit(csv.str());
    }
    if (!kite::is_success(r.status)) {
        std::cerr << "kite simulate: status " << kite::status_name(r.status) << ": " << r.message
                  << (trace_out ? " (no trace written)" : "") << '\n';
        return kExitFailedRun;
    }
    return 0;
}

int run(int argc, char** argv) {
    CLI::App app{"kite: simulate the 1 kW kite-powered rocking-arm system of Olinger & Goela (2010)."};
    app.footer(kFooter);
    app.require_subcommand(1);

    bool params_json = false;
    CLI::App* params = app.add_subcommand("params", "List every parameter: name, unit, default, valid range, description.");
    params->add_flag("--json", params_json, "Print the registry as a JSON array instead of a table.");

    SimulateOptions so;
    CLI::App* sim = app.add_subcommand(
        "simulate",
        "Simulate one design and print its result as JSON: {parameters, method, status, message?, metrics}.");
    sim->add_option("PARAMS", so.params_file,
                    "JSON file of parameters {\"NAME\": value, ...}; anything not given keeps its default (Table 2).")
        ->type_name("FILE.json");
    sim->add_option("--set", so.sets,
                    "Set one parameter, NAME=VALUE, in the units 'kite params' lists (angles in degrees). "
                    "Repeatable; applied after the file, the last one wins.")
        ->type_name("NAME=VALUE")
        ->allow_extra_args(false)
        ->take_all();
    sim->add_option("--method", so.method,
                    "converged (default): march until the periodic orbit agrees to orbit_rtol between arm minima, "
                    "then report that cycle. paper: the paper's procedure, discard t_discard s, average "
                    "paper_cycles cycles.")
        ->type_name("paper|converged")
        ->capture_default_str();
    sim->add_option("--trace", so.trace_file,
                    "Write the time series of the reported cycles to this CSV file (Figs. 3-5); "
                    "not written when the run fails.")
        ->type_name("FILE.csv");
    sim->add_option("--output", so.output_file, "Also write the result JSON to this file (written whole or not at all).")
        ->type_name("FILE.json");
    sim->footer(simulate_footer());

    if (argc == 1) {
        std::cerr << "kite: a command is required: simulate or params (see 'kite --help')\n";
        return kExitBadInput;
    }
    if (argv[1][0] != '-' && std::string_view(argv[1]) != "simulate" && std::string_view(argv[1]) != "params") {
        std::cerr << "kite: unknown command '" << argv[1] << "'; commands: simulate, params (see 'kite --help')\n";
        return kExitBadInput;
    }
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        const CLI::App* where = sim->parsed() ? sim : (params->parsed() ? params : &app);
        std::cerr << "kite" << (where == &app ? "" : " " + where->get_name()) << ": " << e.what() << " (see 'kite"
                  << (where == &app ? "" : " " + where->get_name()) << " --help')\n";
        return kExitBadInput;
    }

    try {
        if (params->parsed()) return run_params(params_json);
        return run_simulate(so);
    } catch (const kite::InputError& e) {
        std::cerr << "kite " << (sim->parsed() ? "simulate" : "params") << ": " << e.what() << '\n';
        return kExitBadInput;
    } catch (const std::exception& e) {
        std::cerr << "kite: internal error: " << e.what() << '\n';
        return 1;
    }
}

}  // namespace

int main(int argc, char** argv) {
    try {
        return run(argc, argv);
    } catch (const std::exception& e) {
        std::cerr << "kite: internal error: " << e.what() << '\n';
        return 1;
    }
}
