// Parameters of the kite-powered system and the one registry that names them.
//
// Every parameter a user can set lives in `Params` and has exactly one entry in
// `registry()`: its Table 2 symbol, unit, valid range and description. The registry
// serves JSON input and output, `--set NAME=VALUE`, validation and (later) sweep axes
// and optimiser bounds. Angles are degrees at every interface and radians inside.
#pragma once

#include <nlohmann/json.hpp>

#include <memory>
#include <numbers>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace kite {

inline constexpr double deg = std::numbers::pi / 180.0;  // one degree in radians

class Polar;  // polar.hpp
// The one parameter that is not a number: the path of a polar file (polar.hpp), whose table
// of CL and CD against alpha_eff replaces Eqs. 5-6. Not in registry(): files, --set and
// `kite params` name it with this key.
inline constexpr std::string_view kPolarKey = "polar";

// Defaults are the paper's baseline (Table 2, with the signs restored as docs/model.md explains).
// Angles are stored in radians.
struct Params {
    // Kite and its aerodynamics (Eqs. 5-8)
    double AK = 25.0;               // kite planform area, m^2
    double AR = 4.0;                // aspect ratio
    double a0 = 2.0 * std::numbers::pi;  // airfoil lift slope, 1/rad
    double alpha_L0 = -4.0 * deg;   // zero-lift angle of attack
    double CD0 = 0.1;               // parasitic drag coefficient
    double e0 = 0.9;                // Oswald efficiency
    double WK = 55.0;               // kite weight, N
    double Re = 1.0e6;              // Reynolds number (informative; the model does not use it)
    // Tether, wind and air
    double Lt = 375.0;              // tether length, m
    double tether_EA = 0.0;         // elastic tether's axial stiffness EA, N (0: rigid, the paper's)
    double tether_damping = 0.05;   // elastic tether: damping ratio of its axial mode
    double V0 = 6.0;                // reference wind speed at z0, m/s
    double z0 = 10.0;               // reference height, m
    double rho = 1.21;              // air density, kg/m^3 (rho_model constant)
    double wind_profile = 0;        // WindProfile: 0 power law (Eq. 2), 1 logarithmic, 2 uniform
    double wind_exponent = 1.0 / 7.0;  // power law: V = V0 (z/z0)^wind_exponent
    double z_rough = 0.03;          // logarithmic law: roughness length, m
    double rho_model = 0;           // DensityModel: 0 constant rho, 1 standard atmosphere at the kite
    double site_altitude = 0.0;     // standard atmosphere: ground elevation above sea level, m
    double g = 9.81;                // gravity, m/s^2
    // Rocking arm (Eqs. 10, 14)
    double RA = 2.5;                // pivot B to tether point A, m
    double RD = 2.5;                // pivot B to end D, m
    double RC = 2.5;                // radius of the chain arc C, m
    double RCTR = 2.5;              // counterweight radius, m
    double WBA = 125.0;             // weight of arm half BA, N
    double WDB = 125.0;             // weight of arm half DB, N
    double WCTR = 300.0;            // counterweight, N
    double K = 10.0;                // retraction spring stiffness, N/m
    double theta_K0 = 0.0;          // arm angle at which the spring is relaxed
    double IAD = 0.0;               // arm moment of inertia, kg m^2 (Eq. 14 unless set)
    // Gears, flywheel and load (Eqs. 11-13, 15-16)
    double RG = 0.05;               // gear G radius, m
    double RG2 = 0.05;              // gear G2 radius, m
    double RFG = 0.025;             // flywheel gear FG radius, m
    double RF = 0.2;                // load rope radius on the flywheel, m
    double IF = 0.924;              // flywheel moment of inertia, kg m^2
    double WF = 462.0;              // flywheel weight, N (informative; IF is used)
    double WLOAD = 80.0;            // load weight, N
    // Angle-of-attack schedule (Table 1)
    double alpha_asc = 20.0 * deg;  // geometric angle of attack in ascent
    double alpha_dsc = -20.0 * deg; // geometric angle of attack in descent
    double theta_asc = -25.0 * deg; // arm angle (falling) that starts the shift to alpha_asc
    double theta_dsc = 25.0 * deg;  // arm angle (rising) that starts the shift to alpha_dsc
    double tAOA = 0.25;             // duration of each linear shift, s
    // Initial state (paper: theta = -25 deg, phi = 70 deg, at rest)
    double theta0 = -25.0 * deg;
    double omega0 = 0.0;            // rad/s
    double phi0 = 70.0 * deg;
    double V2A0 = 0.0;              // m/s
    double omegaF0 = 0.0;           // rad/s
    // Solver settings
    double dt = 0.002;              // RK4 time step, s
    double t_discard = 15.0;        // paper method: transient discarded, s
    double paper_cycles = 15.0;     // paper method: whole cycles averaged
    double orbit_rtol = 1e-9;       // converged method: relative tolerance on the orbit
    double t_max = 2000.0;          // simulated time limit, s
    double integrator = 0;          // 0: the method's own, 1: rk4, 2: dopri5 (IntegratorKind)
    double ode_rtol = 1e-6;         // dopri5: relative error tolerance per step
    double ode_atol = 1e-6;         // dopri5: absolute error tolerance per step (rad, rad/s, m/s)
    double orbit_max_iter = 40;     // orbit method: Newton iterations before falling back to marching
    double max_steps = 2e6;         // integration steps allowed per evaluation
    // The transient method (kite transient; docs/methods.md, "Transients")
    double gust_amplitude = 0.0;    // m/s added to V0 at the gust's height (see GustShape)
    double gust_duration = 10.0;    // s
    double gust_start = 0.0;        // s after the transient starts on the orbit
    double gust_shape = 0;          // GustShape: 0 one-minus-cos, 1 eog, 2 step
    double transient_tolerance = 1e-3;  // recovery: the arm-minimum state's scaled distance from the orbit's
    double transient_limit = 600.0; // s marched after the wind settles before not_recovered
    double wohler_m = 4.0;          // Woehler exponent of the tension's damage-equivalent load

    // True while IAD follows Eq. 14; setting IAD through the registry clears it.
    bool IAD_from_eq14 = true;
    // The polar table in place of Eqs. 5-6 (kPolarKey), or none: the paper's laws.
    std::shared_ptr<const Polar> polar;
};

// Eq. 14: IAD = (1/12)(WDA/g)(2 RA)^2 + (WCTR/g) RCTR^2, WDA = WBA + WDB.
double iad_eq14(const Params& p);
// Gear ratio n = omegaF/omega when engaged (Eqs. 12-13): (RC/RG)(RG2/RFG).
double gear_ratio(const Params& p);

// A choice parameter (Kind::choice) holds the index of one of its names (`choices`); JSON and
// --set take and give the name ("wind_profile": "log"), never the index.
enum class Kind { real, angle, integer, choice };
enum class WindProfile { power = 0, log = 1, uniform = 2 };
enum class DensityModel { constant = 0, standard_atmosphere = 1 };
enum class GustShape { one_minus_cos = 0, eog = 1, step = 2 };

struct ParamInfo {
    std::string_view name;
    double Params::*member;
    Kind kind;
    std::string_view unit;         // unit at the interface (deg for angles)
    double min;                    // range, in interface units
    double max;
    bool min_open;                 // true: min itself is not allowed
    std::string_view group;
    std::string_view description;
};

// Raised for input a person must correct; `what()` is one complete line that names the
// source (file or option), the key, the value and what is allowed.
class InputError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

std::span<const ParamInfo> registry();
// nullptr when there is no parameter of that name.
const ParamInfo* find_param(std::string_view name);
// Registry names close to `name` (edit distance, case-insensitive), best first.
std::vector<std::string> close_matches(std::string_view name);
// The same among any list of names (metric names, for example).
std::vector<std::string> close_matches(std::string_view name, std::span<const std::string_view> candidates);
// The one wording of an unknown name, for parameters, metrics, keys, commands and options:
// "unknown KIND 'NAME'; did you mean 'A' or 'B'? (ALLOWED)", the question only when `near`
// has names and the parenthesis only when `allowed` is not empty.
std::string unknown_name_message(std::string_view kind, std::string_view name, const std::vector<std::string>& near,
                                 std::string_view allowed = {});
// "'A'", "'A' or 'B'", "'A', 'B' or 'C'".
std::string quoted_alternatives(const std::vector<std::string>& names);
// "(0, 1000]" style text of a parameter's range; a choice parameter's names.
std::string range_text(const ParamInfo& info);
// A choice parameter's names in index order; empty for any other kind.
std::span<const std::string_view> choices(const ParamInfo& info);
// The index of `name` among a choice parameter's names; an InputError naming `source`,
// the parameter and the allowed names (with close matches) when it is not one of them.
double choice_index(const ParamInfo& info, std::string_view name, std::string_view source);

// The value in interface units (degrees for angles).
double get_user(const Params& p, const ParamInfo& info);
// Sets a value given in interface units, after checking it is finite, in range and (for
// integers) whole. `source` names where it came from, for the error message.
void set_user(Params& p, const ParamInfo& info, double value, std::string_view source);
// Same, by name; an unknown name is an InputError listing close matches.
void set_user(Params& p, std::string_view name, double value, std::string_view source);

// Applies "NAME=VALUE" (the `--set` option); polar=FILE reads a polar file.
void apply_assignment(Params& p, std::string_view assignment);
// Applies a flat JSON object {"NAME": number, ...}; `source` names the file. A "polar" key
// holds a polar file's path (or null: none), relative to `base_dir` (empty: the working
// directory).
void apply_json(Params& p, const nlohmann::json& j, std::string_view source, const std::string& base_dir = "");
// Reads and applies a parameter file (a polar path in it is relative to its directory).
void apply_file(Params& p, const std::string& path);
// Reads the polar file at `path` (relative to `base_dir`) into p.polar; InputError names
// `source`, the file and the fault.
void set_polar(Params& p, const std::string& path, std::string_view source, const std::string& base_dir = "");

// Cross-parameter checks and derived values, run once after all inputs are applied:
// recomputes IAD from Eq. 14 unless it was set, checks theta_asc < theta_dsc and that
// the initial state is consistent with the clutch. Throws InputError.
void finalize(Params& p, std::string_view source = "parameters");

// A parameter's value (interface units) as JSON: an integer parameter (Kind::integer)
// holding a whole value prints as an integer (15, not 15.0); a choice parameter as its
// name; anything else as a double.
nlohmann::ordered_json value_json(const ParamInfo& info, double value);

// Every parameter by name, interface units, registry order (integers as integers); then
// "polar" with the polar file's absolute path when there is one.
nlohmann::ordered_json to_json(const Params& p);

}  // namespace kite
