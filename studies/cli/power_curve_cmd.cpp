// `kite power-curve`: the optimal power curve of a power-curve study, one optimisation per
// wind speed, written as a result grid (JSON and CSV) with the cut-in and cut-out speeds.
#include "command.hpp"
#include "progress.hpp"

#include "kite/grid.hpp"
#include "kite/io.hpp"
#include "kite/power_curve.hpp"

#include <iostream>
#include <memory>
#include <sstream>
#include <string>

namespace kite::cli {

namespace {

struct PowerCurveCliOptions {
    std::string study_file;
    int threads = 0;
    std::string output;
    bool quiet = false;
};

std::string fmt(double v, int precision = 4) {
    std::ostringstream s;
    s.precision(precision);
    s << v;
    return s.str();
}

int run_power_curve_command(const PowerCurveCliOptions& o) {
    const site::PowerCurveStudy study = site::load_power_curve_study(o.study_file);
    const std::string output = o.output.empty() ? study.name + ".grid.json" : o.output;
    const std::string csv = csv_path(output);
    AtomicFile grid_file(output), csv_file(csv);  // unwritable outputs fail before any work

    site::PowerCurveOptions run;
    run.threads = o.threads;
    Progress progress("kite power-curve " + study.name, o.quiet);
    run.progress = [&](std::size_t done, std::size_t total) { progress.count(done, total, "wind speeds"); };
    const site::PowerCurve curve = site::run_power_curve(study, run);
    progress.finish();

    const auto doc = site::power_curve_json(study, curve);
    grid_file.commit(doc.dump(2) + "\n");
    csv_file.commit(site::power_curve_csv(study, curve));

    const auto& pc = doc.at("power_curve");
    std::string line = "kite power-curve " + study.name + ": " + std::to_string(curve.speeds.size()) + " wind speeds";
    if (curve.cut_in) {
        line += ", cut-in " + fmt(*curve.cut_in) + " m/s, cut-out " + fmt(*curve.cut_out) + " m/s, at most " +
                fmt(pc.at("max_power_electrical_W").get<double>(), 5) + " W electrical (" +
                fmt(pc.at("max_power_W").get<double>(), 5) + " W mechanical) at " +
                fmt(pc.at("max_power_at_mps").get<double>()) + " m/s";
    } else {
        line += ", none with a feasible design";
    }
    line += "; " + std::to_string(pc.at("evaluations").get<std::size_t>()) + " evaluations in " +
            Progress::fixed(curve.seconds, curve.seconds < 10.0 ? 2 : 1) + " s; wrote " + output + " and " + csv;
    summary_line(o.quiet, line);
    if (!curve.cut_in) {  // an error: printed even with --quiet
        std::cerr << "kite power-curve: no wind speed has a feasible design; each point's status and message say why\n";
        return kExitFailedRun;
    }
    return kExitOk;
}

}  // namespace

Command add_power_curve(CLI::App& parent) {
    auto o = std::make_shared<PowerCurveCliOptions>();
    CLI::App* app = parent.add_subcommand(
        "power-curve",
        "The optimal power curve: at each wind speed the study's design variables re-optimised for the largest "
        "power within its constraints, each speed warm-started from its neighbour's optimum. Writes a result grid "
        "(JSON and CSV), one point per wind speed, with the cut-in and cut-out speeds.");
    app->add_option("STUDY", o->study_file,
                    "Power-curve study file: {\"name\", \"wind_speeds\", \"efficiency\", \"variables\", "
                    "\"constraints\"?, \"local\" and/or \"global\", \"objective\"? (default power_W), \"base\"?, "
                    "\"method\"?, \"start_speed\"?, \"starts\"?, \"seed\"?, \"warm_start\"? (default true), "
                    "\"description\"?} (docs/formats.md, Power-curve studies).")
        ->type_name("STUDY.json")
        ->required();
    add_threads_option(*app, o->threads);
    add_output_option(*app, o->output,
                      "Result grid file (default NAME.grid.json in the current directory, NAME from the study); "
                      "the CSV goes beside it (x.json -> x.csv)");
    add_quiet_flag(*app, o->quiet);
    app->footer(
        "Each point is a wind speed V0 (at the reference height z0) with its best design's parameters, status\n"
        "and metrics, power_electrical_W (efficiency x power_W) added; the grid's \"power_curve\" object gives\n"
        "the cut-in and cut-out speeds (the lowest and highest with a feasible design). A speed without one\n"
        "has status \"infeasible\" (designs oscillate, none meets the constraints; the message names the\n"
        "constraints broken) or the evaluations' own failure (no_oscillation below cut-in, say).\n"
        "Exit status: 0 written; 2 bad input (nothing is written); 3 no speed has a feasible design (the\n"
        "grid is still written); 1 internal error.");
    return {app, [o] { return run_power_curve_command(*o); }};
}

}  // namespace kite::cli
