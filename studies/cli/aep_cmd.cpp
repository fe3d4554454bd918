// `kite aep`: the annual energy of a power curve under a wind-speed distribution, exactly
// integrated (optimize/include/kite/aep.hpp), as JSON.
#include "command.hpp"

#include "kite/aep.hpp"
#include "kite/io.hpp"
#include "kite/version.hpp"

#include <cmath>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>

namespace kite::cli {

namespace {

using json = nlohmann::ordered_json;

struct AepCliOptions {
    std::string curve_file;
    std::string weibull, rayleigh, histogram;
    std::optional<double> height;
    std::optional<double> rated;
    std::string output;
    bool quiet = false;
};

std::string fmt(double v, int precision = 4) {
    std::ostringstream s;
    s.precision(precision);
    s << v;
    return s.str();
}

site::Distribution distribution(const AepCliOptions& o) {
    const int given = !o.weibull.empty() + !o.rayleigh.empty() + !o.histogram.empty();
    if (given != 1)
        throw InputError(std::string(given == 0 ? "no" : "more than one") +
                         " distribution given; give exactly one of --weibull k=K,A=A, --weibull k=K,mean=M, "
                         "--rayleigh mean=M or --histogram FILE.csv");
    if (!o.weibull.empty()) return site::parse_weibull(o.weibull);
    if (!o.rayleigh.empty()) return site::parse_rayleigh(o.rayleigh);
    return site::histogram_from_csv(read_text_file(o.histogram, "histogram"), o.histogram);
}

json distribution_json(const site::Distribution& d) {
    json j;
    if (d.kind == site::Distribution::Kind::weibull) {
        j["k"] = d.k;
        j["A_mps"] = d.A;
    } else {
        j["bins"] = d.lower.size();
    }
    j["mean_mps"] = d.mean();
    return j;
}

int run_aep_command(const AepCliOptions& o) {
    const site::Curve curve = site::read_curve(o.curve_file);
    const site::Distribution given = distribution(o);
    const double z0 = curve.params.z0;
    const double height = o.height.value_or(z0);
    if (!(height > 0.0) || !(height <= 10000.0) || !std::isfinite(height))
        throw InputError("--height " + fmt(height, 10) + ": allowed (0, 10000] m");
    if (o.rated && (!(*o.rated > 0.0) || !std::isfinite(*o.rated)))
        throw InputError("--rated-power " + fmt(*o.rated, 10) + ": allowed > 0 W");
    std::optional<AtomicFile> out;
    if (!o.output.empty()) out.emplace(o.output);

    const double carry = site::carry_factor(curve.params, height);
    const site::Distribution at_ref = given.scaled(carry);
    const site::Aep aep = site::annual_energy(curve, at_ref, o.rated);

    json j;
    j["kite_version"] = kVersion;
    json c;
    c["file"] = o.curve_file;
    c["power"] = curve.power_kind;
    c["points"] = curve.wind_speed.size();
    c["from_mps"] = curve.wind_speed.front();
    c["to_mps"] = curve.wind_speed.back();
    c["reference_height_m"] = z0;
    j["curve"] = c;
    json d;
    d["given"] = given.description;
    d["height_m"] = height;
    d["stated"] = distribution_json(given);
    d["carry_factor"] = carry;
    d["at_reference_height"] = distribution_json(at_ref);
    j["distribution"] = d;
    j["aep_MWh"] = aep.aep_MWh;
    j["mean_power_W"] = aep.mean_power_W;
    j["rated_power_W"] = aep.rated_power_W;
    j["rated_power_from"] = aep.rated_given ? "--rated-power" : "the curve's maximum";
    j["capacity_factor"] = aep.capacity_factor;
    j["hours_below_curve"] = aep.hours_below;
    j["hours_above_curve"] = aep.hours_above;
    json bins = json::array();
    for (const auto& b : aep.bins) {
        json x;
        x["from_mps"] = b.from;
        x["to_mps"] = b.to;
        x["hours"] = b.hours;
        x["energy_MWh"] = b.energy_MWh;
        bins.push_back(x);
    }
    j["bins"] = bins;
    const std::string text = j.dump(2) + "\n";
    if (out)
        out->commit(text);
    else
        std::cout << text;
    if (!o.quiet)
        std::cerr << "kite aep " << o.curve_file << ": " << fmt(aep.aep_MWh, 5) << " MWh a year, mean power "
                  << fmt(aep.mean_power_W, 5) << " W, capacity factor " << fmt(aep.capacity_factor, 4) << " (of "
                  << fmt(aep.rated_power_W, 5) << " W)" << (out ? "; wrote " + o.output : std::string()) << '\n';
    return kExitOk;
}

}  // namespace

Command add_aep(CLI::App& parent) {
    auto o = std::make_shared<AepCliOptions>();
    CLI::App* app = parent.add_subcommand(
        "aep",
        "The annual energy of a power curve under a wind-speed distribution: the power linear between the curve's "
        "points and zero outside them, integrated exactly against the distribution (not binned). Prints JSON.");
    app->add_option("CURVE", o->curve_file,
                    "A power curve: the output of kite power-curve (its electrical power) or any result grid over V0 "
                    "(its power_W), or a CSV with the columns wind_speed_mps and power_W.")
        ->type_name("CURVE.json|CURVE.csv")
        ->required();
    app->add_option("--weibull", o->weibull, "Weibull distribution by shape and scale, or shape and mean (m/s).")
        ->type_name("k=K,A=A|k=K,mean=M");
    app->add_option("--rayleigh", o->rayleigh, "Rayleigh distribution (Weibull with k = 2) by its mean (m/s).")
        ->type_name("mean=M");
    app->add_option("--histogram", o->histogram,
                    "Histogram: a CSV with the columns lower_mps, upper_mps and frequency (hours, counts or "
                    "fractions; normalised), a uniform density inside each bin.")
        ->type_name("FILE.csv");
    app->add_option("--height", o->height,
                    "Height (m) at which the distribution is stated; it is carried to the curve's reference height "
                    "z0 through the curve's wind profile. Default: z0.")
        ->type_name("H");
    app->add_option("--rated-power", o->rated,
                    "The power (W) the capacity factor refers to. Default: the curve's maximum.")
        ->type_name("W");
    add_output_option(*app, o->output, "Write the JSON to this file instead of stdout");
    add_quiet_flag(*app, o->quiet);
    app->footer(
        "Output: {\"kite_version\", \"curve\", \"distribution\", \"aep_MWh\", \"mean_power_W\", \"rated_power_W\",\n"
        "\"rated_power_from\", \"capacity_factor\", \"hours_below_curve\", \"hours_above_curve\", \"bins\": [{\"from_mps\",\n"
        "\"to_mps\", \"hours\", \"energy_MWh\"}]}, one bin per interval between the curve's points; a year is 8760 h.\n"
        "Exit status: 0 success; 2 bad input (k <= 0, an empty or negative histogram, wind speeds that do not\n"
        "increase, ...: one line names it; nothing is written); 1 internal error.");
    return {app, [o] { return run_aep_command(*o); }};
}

}  // namespace kite::cli
