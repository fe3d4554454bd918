// The air the kite flies in: the wind profile (speed against height) and the air density.
//
// Every profile is the reference speed V0 at the reference height z0 times a shape of the
// height alone, so a wind-speed distribution stated at one height carries to another by a
// factor (wind_factor). docs/model.md gives the formulas and their sources.
#pragma once

#include "kite/fastmath.hpp"
#include "kite/params.hpp"

#include <cmath>

namespace kite {

// The standard atmosphere (ISA, ISO 2533) in the troposphere: the temperature falls
// linearly with altitude h, T = T0 - L h, and the density is
// rho = rho0 (1 - L h / T0)^(g0 M / (R L) - 1).
inline constexpr double kTroposphereTop = 11000.0;      // m, where the linear lapse ends
inline constexpr double kIsaSeaLevelDensity = 1.225;    // kg/m^3
inline constexpr double kIsaSeaLevelTemperature = 288.15;  // K
inline constexpr double kIsaLapseRate = 0.0065;          // K/m
inline constexpr double kIsaDensityExponent =
    9.80665 * 0.0289644 / (8.3144598 * kIsaLapseRate) - 1.0;  // g0 M / (R L) - 1, about 4.2559

// Air density of the standard atmosphere at `altitude` above sea level, kg/m^3.
inline double isa_density(double altitude) {
    return kIsaSeaLevelDensity * std::pow(1.0 - kIsaLapseRate * altitude / kIsaSeaLevelTemperature, kIsaDensityExponent);
}
// d ln(rho) / d altitude of the standard atmosphere, 1/m.
inline double isa_density_log_slope(double altitude) {
    return -kIsaDensityExponent * kIsaLapseRate / (kIsaSeaLevelTemperature - kIsaLapseRate * altitude);
}

// The shape of the selected wind profile, V(z) / V0 at height z above the ground:
//   power:   (z / z0)^wind_exponent       (Eq. 2 with the paper's exponent 1/7)
//   log:     ln(z / z_rough) / ln(z0 / z_rough)
//   uniform: 1
// Zero at and below the ground, and for the log law at and below the roughness length.
// The model evaluates it at every right-hand side: the paper's exponent 1/7 takes
// fastmath::root7 (within 4e-16 of the power, relative; about half the latency of
// exp(log(z/z0)/7)).
class WindShape {
public:
    explicit WindShape(const Params& p)
        : inv_z0_(1.0 / p.z0), exponent_(p.wind_exponent), z_rough_(p.z_rough),
          inv_log_ratio_(p.z0 > p.z_rough ? 1.0 / std::log(p.z0 / p.z_rough) : 0.0) {
        switch (static_cast<WindProfile>(p.wind_profile)) {
        case WindProfile::log: shape_ = Shape::log; break;
        case WindProfile::uniform: shape_ = Shape::uniform; break;
        case WindProfile::power:
        default: shape_ = p.wind_exponent == 1.0 / 7.0 ? Shape::power7 : Shape::power; break;
        }
    }

    double operator()(double z) const {
        if (shape_ == Shape::power7) [[likely]]
            return z > 0.0 ? fastmath::root7(z * inv_z0_) : 0.0;
        return other(z);
    }

    // d ln V / d ln z where the wind V at height z is positive (and 0 where it is not):
    // the exponent for the power law, 1 / ln(z / z_rough) for the log law, 0 when uniform.
    // For the paper's 1/7 the caller divides by 7 itself (see partials in model.hpp).
    double log_slope(double z) const {
        switch (shape_) {
        case Shape::power7: return 1.0 / 7.0;
        case Shape::power: return exponent_;
        case Shape::log: return z > z_rough_ ? 1.0 / std::log(z / z_rough_) : 0.0;
        case Shape::uniform: return 0.0;
        }
        return 0.0;
    }

    bool paper_law() const { return shape_ == Shape::power7; }

private:
    enum class Shape { power7, power, log, uniform };

    [[gnu::noinline]] double other(double z) const {
        if (!(z > 0.0)) return 0.0;
        switch (shape_) {
        case Shape::power7: return fastmath::root7(z * inv_z0_);
        case Shape::power: return std::pow(z * inv_z0_, exponent_);
        case Shape::log: return z > z_rough_ ? std::log(z / z_rough_) * inv_log_ratio_ : 0.0;
        case Shape::uniform: return 1.0;
        }
        return 0.0;
    }

    Shape shape_ = Shape::power7;
    double inv_z0_, exponent_, z_rough_, inv_log_ratio_;
};

// V(z) / V0 of the parameters' wind profile (WindShape).
inline double wind_factor(const Params& p, double z) { return WindShape(p)(z); }

// The air density at height z above the ground: rho, or with rho_model isa the standard
// atmosphere at site_altitude + z.
inline double air_density(const Params& p, double z) {
    return static_cast<DensityModel>(p.rho_model) == DensityModel::standard_atmosphere ? isa_density(p.site_altitude + z)
                                                                                        : p.rho;
}

}  // namespace kite
