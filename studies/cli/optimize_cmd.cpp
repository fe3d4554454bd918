// `kite optimize`: run an optimisation study, write its outcome as JSON, print a summary.
#include "command.hpp"

#include "kite/io.hpp"
#include "kite/optimize.hpp"
#include "kite/params.hpp"

#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include <unistd.h>

namespace kite::cli {

namespace {

struct OptimizeOptions {
    std::string study_file;
    int threads = 0;
    std::string output_file;
    std::string grid_file;
};

std::string fmt(double v, int precision = 6) {
    std::ostringstream s;
    s.precision(precision);
    s << v;
    return s.str();
}

std::string csv_beside(const std::string& json_path) {
    const std::string ext = ".json";
    if (json_path.size() > ext.size() && json_path.compare(json_path.size() - ext.size(), ext.size(), ext) == 0)
        return json_path.substr(0, json_path.size() - ext.size()) + ".csv";
    return json_path + ".csv";
}

std::string describe(const opt::Study& s, const opt::Evaluation& e) {
    std::ostringstream out;
    if (!e.succeeded) {
        out << "status " << e.status_text << (e.message.empty() ? "" : ": " + e.message);
        return out.str();
    }
    out << s.objective << ' ' << fmt(*e.objective);
    if (s.objective != "power_W")
        if (const auto p = e.metrics.get("power_W")) out << " (power " << fmt(*p, 5) << " W)";
    if (s.objective != "cp")
        if (const auto c = e.metrics.get("cp")) out << " (cp " << fmt(*c, 5) << ")";
    out << ' ' << (e.feasible ? "feasible" : "INFEASIBLE");
    for (const auto& c : s.constraints)
        if (const auto v = e.metrics.get(c.metric)) out << "; " << c.text << ": " << fmt(*v, 5) << " (margin " << fmt(c.margin(*v), 4) << ")";
    return out.str();
}

std::string variables_text(const opt::Study& s, const std::vector<double>& x) {
    std::string out;
    for (std::size_t i = 0; i < x.size(); ++i)
        out += (i ? ", " : "") + s.variables[i].name + " = " + fmt(x[i]) + " " + std::string(s.variables[i].info->unit);
    return out;
}

// One short block per step on stderr.
void summarise(const opt::Study& s, const opt::Outcome& o, const std::string& label) {
    std::cerr << label << o.history.size() << " evaluations, " << fmt(o.seconds, 3) << " s, result " << o.result << '\n';
    if (o.best) {
        const auto& b = o.history[*o.best];
        std::cerr << "  best:     " << variables_text(s, b.x) << "\n            " << describe(s, b) << '\n';
    } else {
        std::cerr << "  best:     none: no evaluation was feasible\n";
    }
    std::cerr << "  baseline: " << variables_text(s, o.baseline.x) << "\n            " << describe(s, o.baseline) << '\n';
}

int run_optimize(const OptimizeOptions& o) {
    const opt::Study study = opt::load_study(o.study_file);

    // Open the outputs first, so an unwritable path is an input error before any work.
    std::optional<AtomicFile> output, grid, grid_csv;
    if (!o.output_file.empty()) output.emplace(o.output_file);
    if (!o.grid_file.empty()) {
        grid.emplace(o.grid_file);
        grid_csv.emplace(csv_beside(o.grid_file));
    }

    opt::RunOptions run;
    run.threads = o.threads;
    const bool tty = ::isatty(STDERR_FILENO) != 0;
    auto last = std::chrono::steady_clock::now();
    if (tty)
        run.progress = [&](int n, std::optional<double> best) {
            const auto now = std::chrono::steady_clock::now();
            if (now - last < std::chrono::milliseconds(200)) return;
            last = now;
            std::cerr << "\r  evaluations: " << n << ", best " << study.objective << ' '
                      << (best ? fmt(*best) : std::string("(none feasible yet)")) << "   " << std::flush;
        };

    const std::vector<opt::StepOutcome> steps = opt::run_continuation(study, run);
    if (tty) std::cerr << "\r\033[K";

    const auto doc = study.continuation ? opt::continuation_to_json(study, steps)
                                        : opt::outcome_to_json(study, steps.front().outcome);
    const std::string text = doc.dump(2) + "\n";
    if (output)
        output->commit(text);
    else
        std::cout << text;
    if (grid) {
        grid->commit(opt::grid_json(study, steps).dump(2) + "\n");
        grid_csv->commit(opt::grid_csv(study, steps));
    }

    bool all_found = true;
    for (const auto& st : steps) {
        std::string label = "kite optimize " + o.study_file + ": ";
        if (study.continuation) label += study.continuation->parameter + " = " + fmt(st.value) + ": ";
        summarise(study, st.outcome, label);
        all_found = all_found && st.outcome.best.has_value();
    }
    if (!all_found) {
        std::cerr << "kite optimize: no feasible design was found" << (study.continuation ? " at some steps" : "")
                  << "; the output says which evaluations failed or violated which constraint\n";
        return kExitFailedRun;
    }
    return kExitOk;
}

}  // namespace

Command add_optimize(CLI::App& parent) {
    auto o = std::make_shared<OptimizeOptions>();
    CLI::App* cmd = parent.add_subcommand(
        "optimize",
        "Search named parameters for the maximum cp or power_W under constraints on any metric, with NLopt. "
        "Writes {study, best, result, evaluations, seconds, baseline, phases, history} as JSON.");
    cmd->add_option("STUDY", o->study_file, "Optimisation study file (README \"Optimisation\").")
        ->type_name("STUDY.json")
        ->required();
    cmd->add_option("--threads", o->threads,
                    "Threads for the local starts (default: OpenMP's, e.g. OMP_NUM_THREADS). The result does not "
                    "depend on it.")
        ->type_name("N")
        ->check(CLI::Range(1, 1024));
    cmd->add_option("--output", o->output_file,
                    "Write the outcome JSON to this file (whole or not at all) instead of stdout.")
        ->type_name("FILE.json");
    cmd->add_option("--grid", o->grid_file,
                    "Also write the best design of each step (one step unless the study has a continuation) as a "
                    "result grid in the sweep's format, and the same as CSV beside it (FILE.csv).")
        ->type_name("FILE.json");
    cmd->footer(std::string("Algorithms: ") + [] {
        std::string s;
        for (const auto& a : opt::algorithm_names()) s += (s.empty() ? "" : " ") + a;
        return s;
    }() + "\nObjectives: cp power_W (maximised). Constraints: \"METRIC >= NUMBER\" or \"METRIC <= NUMBER\" on any "
          "metric.\nExit status 3: no feasible design was found (the output is still written).\n\n" + kExitFooter);
    return {cmd, [o] { return run_optimize(*o); }};
}

}  // namespace kite::cli
