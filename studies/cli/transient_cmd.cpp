// `kite transient`: a design's response to a gust or a wind record, from its periodic orbit
// until the orbit is regained.
#include "command.hpp"
#include "progress.hpp"

#include "kite/io.hpp"
#include "kite/params.hpp"
#include "kite/simulate.hpp"
#include "kite/transient.hpp"
#include "kite/version.hpp"

#include <charconv>
#include <chrono>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

namespace kite::cli {

namespace {

struct TransientOptions {
    std::string params_file;
    std::vector<std::string> sets;
    std::string gust;
    std::string gust_shape;
    std::string wind_file;
    double duration = 0.0;
    std::string trace_file;
    std::string output_file;
    bool quiet = false;
};

// --gust AMPLITUDE,DURATION[,START] into the gust parameters, each checked by the registry.
void apply_gust(Params& p, const std::string& text) {
    std::vector<double> v;
    std::size_t pos = 0;
    while (pos <= text.size()) {
        const std::size_t comma = std::min(text.find(',', pos), text.size());
        const std::string cell = text.substr(pos, comma - pos);
        double x = 0.0;
        const auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), x);
        if (cell.empty() || ec != std::errc() || ptr != cell.data() + cell.size())
            throw InputError("--gust " + text + ": '" + cell +
                             "' is not a number; expected AMPLITUDE,DURATION[,START] in m/s and s, e.g. --gust 2,10,5");
        v.push_back(x);
        pos = comma + 1;
    }
    if (v.size() < 2 || v.size() > 3)
        throw InputError("--gust " + text + ": expected AMPLITUDE,DURATION[,START] (two or three numbers), got " +
                         std::to_string(v.size()));
    set_user(p, "gust_amplitude", v[0], "--gust");
    set_user(p, "gust_duration", v[1], "--gust");
    if (v.size() == 3) set_user(p, "gust_start", v[2], "--gust");
}

// The design, with --gust and --gust-shape applied after the file and --set.
Params read_params(const TransientOptions& o) {
    return read_design(o.params_file, o.sets, [&](Params& p) {
        if (!o.gust.empty()) apply_gust(p, o.gust);
        if (!o.gust_shape.empty()) {
            const ParamInfo& shape = *find_param("gust_shape");
            set_user(p, shape, choice_index(shape, o.gust_shape, "--gust-shape"), "--gust-shape");
        }
    });
}

nlohmann::ordered_json part(const Result& r) {
    nlohmann::ordered_json j;
    j["status"] = status_name(r.status);
    if (!r.message.empty()) j["message"] = r.message;
    j["metrics"] = r.metrics.to_json();
    return j;
}

std::string result_text(const Params& p, const TransientOptions& o, const WindHistory& wind, const TransientResult& r) {
    nlohmann::ordered_json j;
    j["kite_version"] = kVersion;
    j["parameters"] = to_json(p);
    j["method"] = "transient";
    if (!o.wind_file.empty())
        j["wind"] = {{"file", o.wind_file}};
    else
        j["wind"] = {{"gust_shape", value_json(*find_param("gust_shape"), p.gust_shape)},
                     {"gust_amplitude", p.gust_amplitude},
                     {"gust_duration", p.gust_duration},
                     {"gust_start", p.gust_start}};
    j["status"] = status_name(r.status);
    if (!r.message.empty()) j["message"] = r.message;
    j["metrics"] = r.metrics.to_json();
    j["steady"] = part(r.steady);
    if (wind.final_speed() != p.V0) j["target"] = part(r.target);
    if (!r.last_cycle.metrics.items().empty()) j["last_cycle"] = r.last_cycle.metrics.to_json();
    return j.dump(2) + "\n";
}

// The trace CSV's columns plus V0_mps, the reference wind at each row.
std::string trace_text(const std::vector<TraceRow>& rows, const std::vector<double>& V0) {
    std::ostringstream csv;
    write_trace_csv(csv, rows);
    std::istringstream in(csv.str());
    std::ostringstream out;
    out.precision(10);
    std::string line;
    std::size_t i = 0;
    bool header = true;
    while (std::getline(in, line)) {
        out << line;
        if (header)
            out << ",V0_mps";
        else
            out << ',' << (i < V0.size() ? V0[i++] : 0.0);
        out << '\n';
        header = false;
    }
    return out.str();
}

int run_transient_cmd(const TransientOptions& o) {
    if (!o.gust.empty() && !o.wind_file.empty())
        throw InputError("--gust and --wind exclude each other: give a gust or a wind record");
    if (!o.gust_shape.empty() && !o.wind_file.empty())
        throw InputError("--gust-shape shapes a gust; with --wind the record gives the wind");
    if (!(o.duration >= 0.0) || !std::isfinite(o.duration)) {
        std::ostringstream s;
        s << "--duration " << o.duration << ": must be a finite number of seconds >= 0";
        throw InputError(s.str());
    }
    const Params p = read_params(o);
    const WindHistory wind = o.wind_file.empty() ? WindHistory::of(p) : WindHistory::read_csv(o.wind_file);

    std::optional<AtomicFile> output, trace_out;
    if (!o.output_file.empty()) output.emplace(o.output_file);
    if (!o.trace_file.empty()) trace_out.emplace(o.trace_file);

    std::vector<TraceRow> trace;
    std::vector<double> trace_V0;
    const auto t0 = std::chrono::steady_clock::now();
    const TransientResult r = run_transient(p, wind, o.duration, trace_out ? &trace : nullptr,
                                            trace_out ? &trace_V0 : nullptr);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    const std::string text = result_text(p, o, wind, r);
    if (output)
        output->commit(text);
    else
        std::cout << text;
    if (trace_out && !trace.empty()) trace_out->commit(trace_text(trace, trace_V0));
    if (r.status != Status::recovered) {
        std::cerr << "kite transient: status " << status_name(r.status) << ": " << r.message << '\n';
        return kExitFailedRun;
    }
    std::ostringstream s;
    s.precision(6);
    s << "kite transient: recovered after " << r.metrics.get("recovery_s").value_or(0.0) << " s, tension_max_N "
      << r.metrics.get("tension_max_N").value_or(0.0) << " (steady "
      << r.steady.metrics.get("tension_max_N").value_or(0.0) << "), in " << Progress::fixed(seconds, 3) << " s";
    summary_line(o.quiet, s.str());
    return kExitOk;
}

}  // namespace

Command add_transient(CLI::App& parent) {
    auto o = std::make_shared<TransientOptions>();
    CLI::App* app = parent.add_subcommand(
        "transient",
        "A design's response to a gust or a wind record: from its periodic orbit (the orbit method), march "
        "through the time-varying wind until the orbit is regained; print the result as JSON: {kite_version, "
        "parameters, method, wind, status, message?, metrics, steady, target?, last_cycle}.");
    add_design_options(*app, o->params_file, o->sets,
                       "The gust parameters (gust_amplitude, gust_duration, gust_start, gust_shape), "
                       "transient_tolerance, transient_limit and wohler_m are parameters too.");
    app->add_option("--gust", o->gust,
                    "A gust on V0: its amplitude (m/s), duration (s) and start (s after the transient starts on "
                    "the orbit; 0 by default). Without --gust or --wind the parameters' gust is used.")
        ->type_name("A,T[,START]");
    app->add_option("--gust-shape", o->gust_shape,
                    "one-minus-cos (default): V0 + A/2 (1 - cos(2 pi t/T)) over T; eog: the IEC 61400-1 extreme "
                    "operating gust, V0 - 0.37 A sin(3 pi t/T) (1 - cos(2 pi t/T)) over T; step: V0 + A from START on.")
        ->type_name("one-minus-cos|eog|step");
    app->add_option("--wind", o->wind_file,
                    "A wind record instead of a gust: CSV with the columns t_s and V0_mps (the reference wind at "
                    "z0), linear between rows, held after the last.")
        ->type_name("FILE.csv");
    app->add_option("--duration", o->duration,
                    "March at least this long (s), even once the orbit is regained (default 0: stop there).")
        ->type_name("S");
    app->add_option("--trace", o->trace_file,
                    "Write the whole record to this CSV file: the trace columns of kite simulate plus V0_mps.")
        ->type_name("FILE.csv");
    add_output_option(*app, o->output_file, "Write the result JSON to this file instead of stdout");
    add_quiet_flag(*app, o->quiet);
    app->footer(
        "Statuses: recovered (the orbit regained at an arm minimum after the wind settled: the state there within "
        "transient_tolerance of the orbit's), not_recovered (not within transient_limit s after the wind "
        "settled), or a failure of the core (arm_out_of_range, kite_out_of_range, no_oscillation, ...).\n"
        "Metrics: tension_max_N, tension_min_N, arm_angle_max_deg, arm_angle_min_deg, alpha_eff_max_deg, "
        "alpha_eff_min_deg, recovery_s (from the wind's first change), energy_J and mean_power_W (the load's), "
        "duration_s, cycles, tension_del_N (the damage-equivalent load of the rainflow-counted tension at 1 Hz "
        "for the Woehler exponent wohler_m), V0_max_mps, V0_min_mps, steady_* (the orbit's), rhs_evaluations.\n\n" +
        std::string(kExitFooter) + "\nkite transient exits 3 unless the status is recovered.");
    return {app, [o] { return run_transient_cmd(*o); }};
}

}  // namespace kite::cli
