#include "kite/params.hpp"

#include "kite/io.hpp"
#include "kite/polar.hpp"
#include "kite/wind.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cstdint>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace kite {

namespace {

// The one list of parameters. Ranges are in interface units (degrees for angles). They
// bound what the model can be trusted with, not what the paper used: a sweep or an
// optimiser may go well past the baseline, but not to values that make no physical
// sense (negative lengths, zero masses).
constexpr std::array kRegistry{
    // Kite and aerodynamics
    ParamInfo{"AK", &Params::AK, Kind::real, "m^2", 0, 1000, true, "kite", "kite planform area"},
    ParamInfo{"AR", &Params::AR, Kind::real, "-", 0.5, 30, false, "kite", "kite aspect ratio b/c"},
    ParamInfo{"a0", &Params::a0, Kind::real, "1/rad", 0, 10, true, "kite", "airfoil lift-curve slope (thin airfoil: 2 pi)"},
    ParamInfo{"alpha_L0", &Params::alpha_L0, Kind::angle, "deg", -30, 30, false, "kite", "zero-lift angle of attack (negative: cambered)"},
    ParamInfo{"CD0", &Params::CD0, Kind::real, "-", 0, 2, false, "kite", "parasitic drag coefficient"},
    ParamInfo{"e0", &Params::e0, Kind::real, "-", 0, 1, true, "kite", "Oswald efficiency factor"},
    ParamInfo{"WK", &Params::WK, Kind::real, "N", 0, 1e5, true, "kite", "kite weight"},
    ParamInfo{"Re", &Params::Re, Kind::real, "-", 0, 1e9, true, "kite", "Reynolds number (informative: not used by the model)"},
    // Tether, wind, air
    ParamInfo{"Lt", &Params::Lt, Kind::real, "m", 1, 1e4, false, "tether", "tether length (straight, rigid)"},
    ParamInfo{"tether_EA", &Params::tether_EA, Kind::real, "N", 0, 1e12, false, "tether", "axial stiffness EA of an elastic tether that can go slack (unstretched length Lt); 0: the paper's rigid tether"},
    ParamInfo{"tether_damping", &Params::tether_damping, Kind::real, "-", 0, 10, false, "tether", "elastic tether: damping ratio of the line's axial mode with the kite on it"},
    ParamInfo{"V0", &Params::V0, Kind::real, "m/s", 0, 40, true, "wind", "wind speed at the reference height z0"},
    ParamInfo{"z0", &Params::z0, Kind::real, "m", 0, 1000, true, "wind", "reference height of V0"},
    ParamInfo{"wind_profile", &Params::wind_profile, Kind::choice, "-", 0, 2, false, "wind", "wind speed against height: power (V0 (z/z0)^wind_exponent, Eq. 2), log (V0 ln(z/z_rough)/ln(z0/z_rough)) or uniform (V0)"},
    ParamInfo{"wind_exponent", &Params::wind_exponent, Kind::real, "-", 0, 1, false, "wind", "power-law exponent (1/7: Eq. 2)"},
    ParamInfo{"z_rough", &Params::z_rough, Kind::real, "m", 0, 10, true, "wind", "roughness length of the log law (0.0002 sea, 0.03 open grass, 0.1 farmland, 1 suburbs)"},
    ParamInfo{"rho", &Params::rho, Kind::real, "kg/m^3", 0, 10, true, "wind", "air density (rho_model constant)"},
    ParamInfo{"rho_model", &Params::rho_model, Kind::choice, "-", 0, 1, false, "wind", "air density: constant (rho) or isa (the ISA standard atmosphere at the kite's altitude, site_altitude + height)"},
    ParamInfo{"site_altitude", &Params::site_altitude, Kind::real, "m", -500, 5000, false, "wind", "ground elevation above sea level (rho_model isa)"},
    ParamInfo{"g", &Params::g, Kind::real, "m/s^2", 0, 100, true, "wind", "gravitational acceleration"},
    // Rocking arm
    ParamInfo{"RA", &Params::RA, Kind::real, "m", 0, 100, true, "arm", "arm half-length, pivot B to tether point A"},
    ParamInfo{"RD", &Params::RD, Kind::real, "m", 0, 100, true, "arm", "arm half-length, pivot B to end D"},
    ParamInfo{"RC", &Params::RC, Kind::real, "m", 0, 100, true, "arm", "radius of the chain arc C"},
    ParamInfo{"RCTR", &Params::RCTR, Kind::real, "m", 0, 100, false, "arm", "radius of the counterweight (A side)"},
    ParamInfo{"WBA", &Params::WBA, Kind::real, "N", 0, 1e5, false, "arm", "weight of arm half BA"},
    ParamInfo{"WDB", &Params::WDB, Kind::real, "N", 0, 1e5, false, "arm", "weight of arm half DB"},
    ParamInfo{"WCTR", &Params::WCTR, Kind::real, "N", 0, 1e5, false, "arm", "counterweight"},
    ParamInfo{"K", &Params::K, Kind::real, "N/m", 0, 1e6, false, "arm", "retraction spring stiffness"},
    ParamInfo{"theta_K0", &Params::theta_K0, Kind::angle, "deg", -90, 90, false, "arm", "arm angle at which the spring is relaxed"},
    ParamInfo{"IAD", &Params::IAD, Kind::real, "kg m^2", 0, 1e7, true, "arm", "arm moment of inertia about B (Eq. 14 unless set)"},
    // Gears, flywheel, load
    ParamInfo{"RG", &Params::RG, Kind::real, "m", 0, 10, true, "flywheel", "radius of gear G"},
    ParamInfo{"RG2", &Params::RG2, Kind::real, "m", 0, 10, true, "flywheel", "radius of gear G2"},
    ParamInfo{"RFG", &Params::RFG, Kind::real, "m", 0, 10, true, "flywheel", "radius of the flywheel gear FG"},
    ParamInfo{"RF", &Params::RF, Kind::real, "m", 0, 10, true, "flywheel", "radius of the load rope on the flywheel"},
    ParamInfo{"IF", &Params::IF, Kind::real, "kg m^2", 0, 1e5, true, "flywheel", "flywheel moment of inertia"},
    ParamInfo{"WF", &Params::WF, Kind::real, "N", 0, 1e5, false, "flywheel", "flywheel weight (informative: IF is used)"},
    ParamInfo{"WLOAD", &Params::WLOAD, Kind::real, "N", 0, 1e5, false, "flywheel", "load weight (stands in for the generator)"},
    // Angle-of-attack schedule
    ParamInfo{"alpha_asc", &Params::alpha_asc, Kind::angle, "deg", -90, 90, false, "schedule", "geometric angle of attack in ascent"},
    ParamInfo{"alpha_dsc", &Params::alpha_dsc, Kind::angle, "deg", -90, 90, false, "schedule", "geometric angle of attack in descent"},
    ParamInfo{"theta_asc", &Params::theta_asc, Kind::angle, "deg", -89, 89, false, "schedule", "arm angle, falling, that starts the shift to alpha_asc"},
    ParamInfo{"theta_dsc", &Params::theta_dsc, Kind::angle, "deg", -89, 89, false, "schedule", "arm angle, rising, that starts the shift to alpha_dsc"},
    ParamInfo{"tAOA", &Params::tAOA, Kind::real, "s", 0, 100, false, "schedule", "duration of each linear angle-of-attack shift (0: a step)"},
    // Initial state
    ParamInfo{"theta0", &Params::theta0, Kind::angle, "deg", -89, 89, false, "initial", "initial arm angle"},
    ParamInfo{"omega0", &Params::omega0, Kind::real, "rad/s", -100, 100, false, "initial", "initial arm angular velocity"},
    ParamInfo{"phi0", &Params::phi0, Kind::angle, "deg", 0, 179, true, "initial", "initial tether angle"},
    ParamInfo{"V2A0", &Params::V2A0, Kind::real, "m/s", -100, 100, false, "initial", "initial kite velocity normal to the tether, relative to A"},
    ParamInfo{"omegaF0", &Params::omegaF0, Kind::real, "rad/s", 0, 1e4, false, "initial", "initial flywheel angular velocity"},
    // Solver
    ParamInfo{"dt", &Params::dt, Kind::real, "s", 1e-5, 0.05, false, "solver", "RK4 time step"},
    ParamInfo{"t_discard", &Params::t_discard, Kind::real, "s", 0, 1e5, false, "solver", "paper method: initial transient discarded"},
    ParamInfo{"paper_cycles", &Params::paper_cycles, Kind::integer, "-", 1, 1e5, false, "solver", "paper method: number of whole cycles averaged"},
    ParamInfo{"orbit_rtol", &Params::orbit_rtol, Kind::real, "-", 1e-14, 1e-2, false, "solver", "converged and orbit methods: relative tolerance on the periodic orbit"},
    ParamInfo{"t_max", &Params::t_max, Kind::real, "s", 0, 1e6, true, "solver", "simulated time limit"},
    ParamInfo{"integrator", &Params::integrator, Kind::integer, "-", 0, 2, false, "solver", "0: the method's own (rk4 for paper and converged, dopri5 for orbit); 1: rk4; 2: dopri5"},
    ParamInfo{"ode_rtol", &Params::ode_rtol, Kind::real, "-", 1e-14, 1e-2, false, "solver", "dopri5: relative error tolerance per step"},
    ParamInfo{"ode_atol", &Params::ode_atol, Kind::real, "-", 1e-16, 1e-2, false, "solver", "dopri5: absolute error tolerance per step (in rad, rad/s, m/s)"},
    ParamInfo{"orbit_max_iter", &Params::orbit_max_iter, Kind::integer, "-", 1, 1000, false, "solver", "orbit method: Newton iterations before falling back to marching"},
    ParamInfo{"max_steps", &Params::max_steps, Kind::integer, "-", 1000, 1e9, false, "solver", "integration steps allowed per evaluation (bounds a stiff design's work); then not_converged"},
    // Transients (method transient)
    ParamInfo{"gust_amplitude", &Params::gust_amplitude, Kind::real, "m/s", -20, 20, false, "transient", "gust amplitude added to V0 (one-minus-cos: its peak; eog: V_gust, peak 0.74 of it; step: the new V0 minus the old)"},
    ParamInfo{"gust_duration", &Params::gust_duration, Kind::real, "s", 0, 3600, true, "transient", "gust duration (one-minus-cos and eog)"},
    ParamInfo{"gust_start", &Params::gust_start, Kind::real, "s", 0, 1e5, false, "transient", "time of the gust's start after the transient starts on the orbit"},
    ParamInfo{"gust_shape", &Params::gust_shape, Kind::choice, "-", 0, 2, false, "transient", "one-minus-cos, eog (IEC 61400-1 extreme operating gust) or step"},
    ParamInfo{"transient_tolerance", &Params::transient_tolerance, Kind::real, "-", 1e-12, 0.5, false, "transient", "recovered: the state at an arm minimum within this scaled distance of the orbit's"},
    ParamInfo{"transient_limit", &Params::transient_limit, Kind::real, "s", 0, 1e5, true, "transient", "time marched after the wind settles before the status is not_recovered"},
    ParamInfo{"wohler_m", &Params::wohler_m, Kind::real, "-", 1, 20, false, "transient", "Woehler (S-N) exponent of the tension's damage-equivalent load"},
};

// The names of each choice parameter, in index order (the enums of params.hpp).
constexpr std::array<std::string_view, 3> kWindProfiles{"power", "log", "uniform"};
constexpr std::array<std::string_view, 2> kDensityModels{"constant", "isa"};
constexpr std::array<std::string_view, 3> kGustShapes{"one-minus-cos", "eog", "step"};

std::string lower(std::string_view s) {
    std::string out(s);
    std::transform(out.begin(), out.end(), out.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return out;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diag = row[0];
        row[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            const std::size_t up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
            diag = up;
        }
    }
    return row[b.size()];
}

std::string format_number(double v) {
    std::ostringstream s;
    s.precision(12);
    s << v;
    return s.str();
}

[[noreturn]] void unknown_name(std::string_view name, std::string_view source) {
    throw InputError(std::string(source) + ": " +
                     unknown_name_message("parameter", name, close_matches(name), "'kite params' lists them all"));
}

}  // namespace

double iad_eq14(const Params& p) {
    const double WDA = p.WBA + p.WDB;
    return (1.0 / 12.0) * (WDA / p.g) * (2.0 * p.RA) * (2.0 * p.RA) + (p.WCTR / p.g) * p.RCTR * p.RCTR;
}

double gear_ratio(const Params& p) { return (p.RC / p.RG) * (p.RG2 / p.RFG); }

std::span<const ParamInfo> registry() { return kRegistry; }

const ParamInfo* find_param(std::string_view name) {
    for (const auto& info : kRegistry)
        if (info.name == name) return &info;
    return nullptr;
}

std::vector<std::string> close_matches(std::string_view name) {
    std::vector<std::string_view> names;
    for (const auto& info : kRegistry) names.push_back(info.name);
    names.push_back(kPolarKey);
    return close_matches(name, names);
}

std::vector<std::string> close_matches(std::string_view name, std::span<const std::string_view> candidates) {
    const std::string key = lower(name);
    std::vector<std::pair<std::size_t, std::string>> scored;
    for (const auto candidate : candidates) {
        const std::string cand = lower(candidate);
        std::size_t d = edit_distance(key, cand);
        // A name that contains the other (WLOAD for "LOAD") is as close as one typo.
        if (d > 1 && key.size() >= 2 && (cand.find(key) != std::string::npos || key.find(cand) != std::string::npos))
            d = 1;
        const std::size_t limit = std::max<std::size_t>(1, std::min<std::size_t>(3, key.size() / 3 + 1));
        if (d <= limit) scored.emplace_back(d, std::string(candidate));
    }
    std::stable_sort(scored.begin(), scored.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<std::string> out;
    for (std::size_t i = 0; i < scored.size() && i < 5; ++i) out.push_back(scored[i].second);
    return out;
}

std::string quoted_alternatives(const std::vector<std::string>& names) {
    std::string out;
    for (std::size_t i = 0; i < names.size(); ++i) {
        if (i > 0) out += i + 1 == names.size() ? " or " : ", ";
        out += "'" + names[i] + "'";
    }
    return out;
}

std::string unknown_name_message(std::string_view kind, std::string_view name, const std::vector<std::string>& near,
                                 std::string_view allowed) {
    std::string msg = "unknown " + std::string(kind) + " '" + std::string(name) + "'";
    if (!near.empty()) msg += "; did you mean " + quoted_alternatives(near) + "?";
    if (!allowed.empty()) msg += " (" + std::string(allowed) + ")";
    return msg;
}

std::span<const std::string_view> choices(const ParamInfo& info) {
    if (info.member == &Params::wind_profile) return kWindProfiles;
    if (info.member == &Params::rho_model) return kDensityModels;
    if (info.member == &Params::gust_shape) return kGustShapes;
    return {};
}

double choice_index(const ParamInfo& info, std::string_view name, std::string_view source) {
    const auto names = choices(info);
    for (std::size_t i = 0; i < names.size(); ++i)
        if (names[i] == name) return static_cast<double>(i);
    std::vector<std::string> all(names.begin(), names.end());
    throw InputError(std::string(source) + ": " + std::string(info.name) + " = '" + std::string(name) +
                     "' is not allowed; " + unknown_name_message("choice", name, close_matches(name, names),
                                                                 "one of " + quoted_alternatives(all)));
}

std::string range_text(const ParamInfo& info) {
    if (info.kind == Kind::choice) {
        const auto names = choices(info);
        return quoted_alternatives(std::vector<std::string>(names.begin(), names.end()));
    }
    const auto bound = [](double v) {
        std::ostringstream s;
        s << v;  // 6 significant digits: 1e+09, 100000, 0.05
        return s.str();
    };
    return std::string(info.min_open ? "(" : "[") + bound(info.min) + ", " + bound(info.max) + "]";
}

double get_user(const Params& p, const ParamInfo& info) {
    if (info.member == &Params::IAD && p.IAD_from_eq14) return iad_eq14(p);
    const double v = p.*info.member;
    return info.kind == Kind::angle ? v / deg : v;
}

void set_user(Params& p, const ParamInfo& info, double value, std::string_view source) {
    const std::string where = std::string(source) + ": " + std::string(info.name) + " = " + format_number(value);
    if (!std::isfinite(value))
        throw InputError(std::string(source) + ": " + std::string(info.name) + " must be a finite number in " +
                         range_text(info) + " " + std::string(info.unit));
    const bool below = info.min_open ? value <= info.min : value < info.min;
    if (below || value > info.max)
        throw InputError(where + " is out of range; allowed " + range_text(info) + " " + std::string(info.unit));
    if ((info.kind == Kind::integer || info.kind == Kind::choice) && value != std::floor(value))
        throw InputError(where + " must be a whole number");
    p.*info.member = info.kind == Kind::angle ? value * deg : value;
    if (info.member == &Params::IAD) p.IAD_from_eq14 = false;
}

void set_user(Params& p, std::string_view name, double value, std::string_view source) {
    const ParamInfo* info = find_param(name);
    if (!info) unknown_name(name, source);
    set_user(p, *info, value, source);
}

void apply_assignment(Params& p, std::string_view assignment) {
    const std::string source = "--set " + std::string(assignment);
    const auto eq = assignment.find('=');
    if (eq == std::string_view::npos || eq == 0)
        throw InputError(source + ": expected NAME=VALUE, for example --set WLOAD=90");
    const std::string_view name = assignment.substr(0, eq);
    const std::string value_text(assignment.substr(eq + 1));
    if (name == kPolarKey) {
        if (value_text.empty()) throw InputError("--set polar: expected the path of a polar file (CSV)");
        set_polar(p, value_text, "--set polar");
        return;
    }
    const ParamInfo* info = find_param(name);
    if (!info) unknown_name(name, "--set");
    if (info->kind == Kind::choice) {
        set_user(p, *info, choice_index(*info, value_text, "--set"), "--set");
        return;
    }
    // Whole text must be a number: "80N" or "" is an error, not 80 or 0.
    const char* first = value_text.data();
    const char* last = first + value_text.size();
    double value = 0.0;
    const auto [ptr, ec] = std::from_chars(first, last, value);
    if (value_text.empty() || ec != std::errc() || ptr != last)
        throw InputError("--set " + std::string(name) + ": '" + value_text + "' is not a number; expected a value in " +
                         range_text(*info) + " " + std::string(info->unit));
    set_user(p, *info, value, "--set");
}

void apply_json(Params& p, const nlohmann::json& j, std::string_view source, const std::string& base_dir) {
    if (!j.is_object())
        throw InputError(std::string(source) + ": expected a JSON object of parameters {\"NAME\": number, ...}, got " +
                         j.type_name());
    for (const auto& [key, value] : j.items()) {
        if (key == kPolarKey) {
            if (value.is_null()) {
                p.polar.reset();
                continue;
            }
            if (!value.is_string() || value.get<std::string>().empty())
                throw InputError(std::string(source) + ": polar must be the path of a polar file (a string) or null, got " +
                                 value.type_name() + " " + value.dump());
            set_polar(p, value.get<std::string>(), source, base_dir);
            continue;
        }
        const ParamInfo* info = find_param(key);
        if (!info) unknown_name(key, source);
        if (info->kind == Kind::choice) {
            if (!value.is_string())
                throw InputError(std::string(source) + ": " + key + " must be one of " + range_text(*info) + ", got " +
                                 value.type_name() + " " + value.dump());
            set_user(p, *info, choice_index(*info, value.get<std::string>(), source), source);
            continue;
        }
        if (!value.is_number())
            throw InputError(std::string(source) + ": " + key + " must be a number in " + std::string(info->unit) +
                             ", got " + value.type_name() + " " + value.dump());
        set_user(p, *info, value.get<double>(), source);
    }
}

void apply_file(Params& p, const std::string& path) {
    apply_json(p, parse_json_text(read_text_file(path, "parameter file"), path), path,
               std::filesystem::path(path).parent_path().string());
}

void set_polar(Params& p, const std::string& path, std::string_view source, const std::string& base_dir) {
    const std::filesystem::path file = base_dir.empty() ? std::filesystem::path(path)
                                                        : std::filesystem::path(base_dir) / path;
    try {
        p.polar = Polar::read(file.lexically_normal().string());
    } catch (const InputError& e) {
        throw InputError(std::string(source) + ": polar: " + e.what());
    }
}

void finalize(Params& p, std::string_view source) {
    const std::string src(source);
    if (p.IAD_from_eq14) p.IAD = iad_eq14(p);
    if (!(p.IAD > 0.0)) throw InputError(src + ": IAD from Eq. 14 is not positive; set WBA, WDB, WCTR or IAD");
    if (!(p.theta_asc < p.theta_dsc))
        throw InputError(src + ": theta_asc = " + format_number(p.theta_asc / deg) + " deg must be below theta_dsc = " +
                         format_number(p.theta_dsc / deg) + " deg (the shift to descent is triggered above the shift to ascent)");
    if (static_cast<WindProfile>(p.wind_profile) == WindProfile::log && !(p.z0 > p.z_rough))
        throw InputError(src + ": the log wind profile needs z0 = " + format_number(p.z0) +
                         " m above the roughness length z_rough = " + format_number(p.z_rough) + " m");
    if (static_cast<DensityModel>(p.rho_model) == DensityModel::standard_atmosphere &&
        p.site_altitude + p.Lt > kTroposphereTop)
        throw InputError(src + ": rho_model isa covers the troposphere only (up to " + format_number(kTroposphereTop) +
                         " m); site_altitude + Lt = " + format_number(p.site_altitude + p.Lt) + " m is above it");
    const double n = gear_ratio(p);
    if (n * p.omega0 > p.omegaF0)
        throw InputError(src + ": initial state has gear G overrunning the flywheel (n*omega0 = " +
                         format_number(n * p.omega0) + " > omegaF0 = " + format_number(p.omegaF0) +
                         " rad/s, n = " + format_number(n) + "); the sprag clutch would already have engaged");
}

nlohmann::ordered_json value_json(const ParamInfo& info, double value) {
    if (info.kind == Kind::choice) {
        const auto names = choices(info);
        if (value >= 0.0 && value < static_cast<double>(names.size()) && value == std::floor(value))
            return std::string(names[static_cast<std::size_t>(value)]);
        return value;
    }
    // The registry bounds every integer parameter well inside int64's exact range.
    if (info.kind == Kind::integer && std::isfinite(value) && value == std::floor(value) && std::abs(value) < 9.0e15)
        return static_cast<std::int64_t>(value);
    return value;
}

nlohmann::ordered_json to_json(const Params& p) {
    nlohmann::ordered_json j = nlohmann::ordered_json::object();
    for (const auto& info : kRegistry) j[std::string(info.name)] = value_json(info, get_user(p, info));
    if (p.polar) {
        std::error_code ec;
        const auto abs = std::filesystem::absolute(p.polar->source(), ec);
        j[std::string(kPolarKey)] = ec ? p.polar->source() : abs.lexically_normal().string();
    }
    return j;
}

}  // namespace kite
