// `kite optimize`: run an optimisation study, write its outcome as JSON, print a summary.
#include "command.hpp"
#include "progress.hpp"

#include "kite/grid.hpp"
#include "kite/io.hpp"
#include "kite/optimize.hpp"
#include "kite/params.hpp"

#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

namespace kite::cli {

namespace {

struct OptimizeOptions {
    std::string study_file;
    int threads = 0;
    std::string output_file;
    std::string grid_file;
    bool quiet = false;
};

std::string fmt(double v, int precision = 6) {
    std::ostringstream s;
    s.precision(precision);
    s << v;
    return s.str();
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

// One summary line per step: evaluations, time, result, the best design and the baseline.
std::string summary_text(const opt::Study& s, const opt::Outcome& o, const std::string& label) {
    std::string line = label + std::to_string(o.history.size()) + " evaluations, " + fmt(o.seconds, 3) +
                       " s, result " + o.result + "; best: ";
    if (o.best) {
        const auto& b = o.history[*o.best];
        line += variables_text(s, b.x) + ": " + describe(s, b);
    } else {
        line += "none: no evaluation was feasible";
    }
    return line + "; baseline: " + describe(s, o.baseline);
}

void open_outputs(const OptimizeOptions& o, std::optional<AtomicFile>& output, std::optional<AtomicFile>& grid,
                  std::optional<AtomicFile>& grid_csv) {
    if (!o.output_file.empty()) output.emplace(o.output_file);
    if (!o.grid_file.empty()) {
        grid.emplace(o.grid_file);
        grid_csv.emplace(csv_path(o.grid_file));
    }
}

int run_optimize(const OptimizeOptions& o) {
    const opt::Study study = opt::load_study(o.study_file);

    // Open the outputs first, so an unwritable path is an input error before any work.
    std::optional<AtomicFile> output, grid, grid_csv;
    open_outputs(o, output, grid, grid_csv);

    opt::RunOptions run;
    run.threads = o.threads;
    Progress progress("kite optimize " + o.study_file, o.quiet);
    if (progress.enabled())
        run.progress = [&](int n, std::optional<double> best) {
            progress.show(std::to_string(n) + " evaluations, best " + study.objective + " " +
                          (best ? fmt(*best) : std::string("(none feasible yet)")));
        };
    const std::vector<opt::StepOutcome> steps = opt::run_continuation(study, run);
    progress.finish();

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
        summary_line(o.quiet, summary_text(study, st.outcome, label));
        all_found = all_found && st.outcome.best.has_value();
    }
    if (!all_found) {  // an error: printed even with --quiet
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
        "Writes {kite_version, study, best, result, evaluations, seconds, baseline, phases, history} as JSON.");
    cmd->add_option("STUDY", o->study_file,
                    "Optimisation study file: {\"variables\", \"objective\", \"global\"? and/or \"local\"?, "
                    "\"constraints\"?, \"base\"?, \"method\"? (default orbit), \"starts\"?, \"seed\"?, "
                    "\"continuation\"?, \"description\"?} (docs/formats.md, Optimisation studies).")
        ->type_name("STUDY.json")
        ->required();
    add_threads_option(*cmd, o->threads, "for the local starts");
    add_output_option(*cmd, o->output_file, "Write the outcome JSON to this file instead of stdout");
    cmd->add_option("--grid", o->grid_file,
                    "Also write the best design of each step (one step unless the study has a continuation) as a "
                    "result grid in the sweep's format, and the same as CSV beside it (FILE.csv).")
        ->type_name("FILE.json");
    add_quiet_flag(*cmd, o->quiet);
    cmd->footer(std::string("Algorithms: ") + [] {
        std::string s;
        for (const auto& a : opt::algorithm_names()) s += (s.empty() ? "" : " ") + a;
        return s;
    }() + "\nObjectives: cp power_W (maximised). Constraints: \"METRIC >= NUMBER\" or \"METRIC <= NUMBER\" on any "
          "metric.\nExit status 3: no feasible design was found (the output is still written).\n\n" + kExitFooter);
    return {cmd, [o] { return run_optimize(*o); }};
}

}  // namespace kite::cli
