// Annual energy from a power curve and a wind-speed distribution.
//
// The power is linear between the curve's points and zero outside them; it is integrated
// against the distribution exactly, interval by interval (a Weibull distribution through
// its CDF and the regularised incomplete gamma function, a histogram as a piecewise-
// constant density), not binned. A distribution stated at a height H is carried to the
// curve's reference height z0 through the wind profile: every profile is linear in V0, so
// its speeds scale by wind_factor(z0) / wind_factor(H).
//
// Inputs are validated here (read_curve, the distribution makers): each problem throws
// kite::InputError with one line naming the culprit.
#pragma once

#include "kite/params.hpp"

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace kite::site {

inline constexpr double kHoursPerYear = 8760.0;

// P(a, x) = gamma(a, x) / Gamma(a) and Q = 1 - P, for a > 0, x >= 0: by the series below
// x = a + 1 and by Lentz's continued fraction above, each to about 1e-15.
double gamma_p(double a, double x);
double gamma_q(double a, double x);

// A power curve: wind speeds (strictly increasing, m/s, at the reference height of
// `params`) and the power at each (W, >= 0).
struct Curve {
    std::vector<double> wind_speed;
    std::vector<double> power;
    std::string power_kind;  // "electrical", "mechanical" or "as given" (a CSV's power_W)
    Params params;           // the wind profile and its reference height z0 (Table 2's by default)
    std::string source;
};

// A power-curve output of `kite power-curve` (its feasible points' power_electrical_W; a
// speed with no feasible design between cut-in and cut-out counts as zero power) or any
// result grid over V0 (power_W of its valid points); or a CSV with the columns
// `wind_speed_mps` and `power_W` (the default profile and z0). By the file's extension.
Curve read_curve(const std::string& path);
Curve curve_from_grid(const nlohmann::json& grid, const std::string& source);
Curve curve_from_csv(const std::string& text, const std::string& source);

// A wind-speed distribution: Weibull (shape k, scale A) or a histogram of bins
// [lower, upper) with relative frequencies (normalised to sum 1).
struct Distribution {
    enum class Kind { weibull, histogram } kind = Kind::weibull;
    double k = 2.0;
    double A = 1.0;
    std::vector<double> lower, upper, frequency;
    std::string description;  // "weibull k=2,A=6.77" as given, for the output

    // The CDF, and the partial first moment, the integral of v f(v) over [a, b].
    double cdf(double v) const;
    double probability(double a, double b) const;
    double first_moment(double a, double b) const;
    // The distribution of c V for this one's V (speeds scaled by c > 0).
    Distribution scaled(double c) const;
    double mean() const;
};

// k > 0, A > 0; k > 0, mean > 0; mean > 0 (Rayleigh: k = 2). `what` names the option.
Distribution weibull(double k, double A, const std::string& what);
Distribution weibull_mean(double k, double mean, const std::string& what);
Distribution rayleigh(double mean, const std::string& what);
// "k=K,A=A" or "k=K,mean=M" (--weibull), "mean=M" (--rayleigh).
Distribution parse_weibull(const std::string& spec);
Distribution parse_rayleigh(const std::string& spec);
// A CSV with the columns `lower_mps`, `upper_mps` and `frequency` (hours, counts or
// fractions); the bins must not overlap, and the frequencies be >= 0 and not all 0.
Distribution histogram_from_csv(const std::string& text, const std::string& source);

// V(z0) / V(H) for the wind profile of `p`: the factor that carries a distribution stated
// at height H to the curve's reference height.
double carry_factor(const Params& p, double height);

struct AepBin {
    double from = 0.0, to = 0.0;  // m/s at the reference height
    double hours = 0.0;           // per year
    double energy_MWh = 0.0;
};

struct Aep {
    double aep_MWh = 0.0;
    double mean_power_W = 0.0;
    double rated_power_W = 0.0;
    bool rated_given = false;       // --rated-power, else the curve's maximum
    double capacity_factor = 0.0;   // mean power / rated power
    double hours_below = 0.0;       // per year below the curve's first speed
    double hours_above = 0.0;       // and above its last
    std::vector<AepBin> bins;       // one per interval between the curve's points
};

// The annual energy of `curve` under `at_reference` (a distribution already at the curve's
// reference height). `rated_power_W`: the capacity factor's reference (else the maximum).
Aep annual_energy(const Curve& curve, const Distribution& at_reference, std::optional<double> rated_power_W = {});

}  // namespace kite::site
