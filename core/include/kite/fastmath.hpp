#pragma once
// Sine and cosine, arctangent and the seventh root for the right-hand side (model.hpp).
//
// The integrators evaluate the right-hand side stage after stage, each stage's state
// waiting for the last one's derivative, so what a right-hand side costs is the latency
// of its chain: sin and cos of the tether angle, the wind's power law at the kite's
// height, the arctangent of the relative wind, and then plain arithmetic. glibc's
// functions are correctly rounded or nearly (0.5 ulp), and that costs latency: 22 ns for
// a sincos, 25 ns for an atan2 and 25 ns for exp(log(x) / 7) on the bench machine (each
// fed its own result). These kernels give up about one ulp for 15, 15 and 14 ns, on the
// arguments the model meets, with glibc's functions as the fallback outside them:
//   - sincos: |x| <= 3 pi/4 (the arm and the tether angles of a valid state), within
//     1.2 ulp for sin and 1.5 ulp for cos;
//   - atan2: finite x > 0 and |y| <= (7/16) x, angles within 23.6 deg of the x axis (the
//     relative wind of the baseline's orbit stays within -20.2 and +11.9 deg), within
//     1.5 ulp;
//   - root7 (x^(1/7)): every positive normal x, within 4e-16 relative (its four
//     roundings; exp(log(x) / 7) is within 1.9e-16 where the model uses it, z/z0 from 1
//     to 1000, and its error grows with log x).
// Fed its own output, the right-hand side takes 74 ns with them and 102 ns with glibc's.
// They are always inlined, so that the compiler can interleave them with the rest of a
// stage (5 % off the cold baseline's time against leaving it the choice). Each is a
// deterministic function of its argument alone (no tables built at run time, no state),
// so a build gives the same bits on every machine (the default build uses no FMA). The
// tests in tests/test_fastmath.cpp hold them to the bounds above against long double.

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

namespace kite::fastmath {

namespace detail {

// sin and cos of |y| <= pi/4 by their Taylor polynomials in y^2 (the first term left out
// is y^17 / 17! < 5e-17 sin y), summed by Estrin's scheme for a short chain. The cosine
// adds 1 - y^2/2 last in two parts (as fdlibm's __kernel_cos), so that its rounding
// stays within an ulp.
[[gnu::always_inline]] inline void sincos_kernel(double y, double& s, double& c) {
    constexpr double s1 = -0.16666666666666666, s2 = 0.008333333333333333, s3 = -0.0001984126984126984,
                     s4 = 2.7557319223985893e-06, s5 = -2.505210838544172e-08, s6 = 1.6059043836821613e-10,
                     s7 = -7.647163731819816e-13;
    constexpr double c2 = 0.041666666666666664, c3 = -0.001388888888888889, c4 = 2.48015873015873e-05,
                     c5 = -2.755731922398589e-07, c6 = 2.08767569878681e-09, c7 = -1.1470745597729725e-11,
                     c8 = 4.779477332387385e-14;
    const double z = y * y, z2 = z * z, z4 = z2 * z2;
    const double S = (s1 + s2 * z) + z2 * (s3 + s4 * z) + z4 * ((s5 + s6 * z) + z2 * s7);
    const double C = (c2 + c3 * z) + z2 * (c4 + c5 * z) + z4 * ((c6 + c7 * z) + z2 * c8);
    s = std::copysign(y + (y * z) * S, y);  // the sign of a zero y kept
    const double hz = 0.5 * z, w = 1.0 - hz;
    c = w + (((1.0 - w) - hz) + z2 * C);
}

// Seventh roots of the midpoints c_i = 1 + (i + 1/2)/64 of the 64 intervals of [1, 2),
// and 2^(r/7), r = 0..6, correctly rounded (computed with mpmath at 50 digits).
inline constexpr std::array<double, 64> kRoot7Mid = {
    1.0011123525545684, 1.003315062603727,  1.0054891338627046, 1.007635361053404,  1.0097545054682202,
    1.0118472968408943, 1.0139144350874054, 1.0159565919276343, 1.0179744123975065, 1.0199685162604162,
    1.0219394993259066, 1.023887934682861,  1.0258143738538004, 1.0277193478762896, 1.0296033683169392,
    1.0314669282229987, 1.0333105030161192, 1.0351345513324686, 1.0369395158130372, 1.0387258238476513,
    1.0404938882759236, 1.0422441080481142, 1.043976868848633,  1.0456925436847015, 1.0473914934424926,
    1.049074067412896,  1.0507406037888816, 1.0523914301362947, 1.0540268638397743, 1.0556472125253633,
    1.0572527744612623, 1.0588438389380783, 1.060420686629819,  1.061983589936795,  1.0635328133115167,
    1.0650686135685845, 1.0665912401795206, 1.0681009355534081, 1.0695979353041583, 1.0710824685051623,
    1.072554757932045,  1.074015020294177,  1.0754634664555731, 1.0769003016457566, 1.0783257256611298,
    1.079739933057371,  1.0811431133333236, 1.082535451106838,  1.08391712628298,   1.0852883142150047,
    1.0866491858584675, 1.0879999079188212, 1.0893406429928294, 1.090671549704105,  1.0919927828330669,
    1.093304493441587,  1.0946068289925912, 1.0958999334648547, 1.0971839474632246, 1.0984590083244876,
    1.099725250219088,  1.10098280424889,   1.1022317985411711, 1.1034723583390165,
};
inline constexpr std::array<double, 7> kRoot7Two = {
    1.0, 1.1040895136738123, 1.2190136542044754, 1.3459001926323562, 1.4859942891369484, 1.640670712015276,
    1.8114473285278134,
};
inline constexpr std::array<double, 64> kInvMid = [] {
    std::array<double, 64> a{};
    for (int i = 0; i < 64; ++i) a[static_cast<std::size_t>(i)] = 1.0 / (1.0 + (i + 0.5) / 64.0);
    return a;
}();

}  // namespace detail

// sin x and cos x. For pi/4 < |x| <= 3 pi/4 they are cos and sin of pi/2 - |x|, whose
// first difference is exact (Sterbenz) and whose second adds the rest of pi/2.
[[gnu::always_inline]] inline void sincos(double x, double& s, double& c) {
    constexpr double pio4 = 0.7853981633974483, pio2_hi = 1.5707963267948966, pio2_lo = 6.123233995736766e-17;
    const double ax = std::abs(x);
    if (ax <= pio4) {
        detail::sincos_kernel(x, s, c);
    } else if (ax <= 3.0 * pio4) {
        double sy, cy;
        detail::sincos_kernel((pio2_hi - ax) + pio2_lo, sy, cy);
        s = std::copysign(cy, x);
        c = sy;
    } else {  // larger, or not finite
        s = std::sin(x);
        c = std::cos(x);
    }
}

// atan2(y, x). For finite x > 0 and |y| <= (7/16) x it is atan(t), t = y/x, from fdlibm's
// polynomial for |t| <= 7/16 (s_atan.c, its coefficients to the last bit), summed by
// Estrin's scheme.
[[gnu::always_inline]] inline double atan2(double y, double x) {
    if (!(x > 0.0 && x < std::numeric_limits<double>::infinity()) || !(std::abs(y) <= 0.4375 * x))
        return std::atan2(y, x);
    constexpr double a0 = 3.33333333333329318027e-01, a1 = -1.99999999998764832476e-01,
                     a2 = 1.42857142725034663711e-01, a3 = -1.11111104054623557880e-01,
                     a4 = 9.09088713343650656196e-02, a5 = -7.69187620504482999495e-02,
                     a6 = 6.66107313738753120669e-02, a7 = -5.83357013379057348645e-02,
                     a8 = 4.97687799461593236017e-02, a9 = -3.65315727442169155270e-02,
                     a10 = 1.62858201153657823623e-02;
    const double t = y / x;
    const double z = t * t, w = z * z, w2 = w * w, w4 = w2 * w2;
    const double p03 = (a0 + a1 * z) + w * (a2 + a3 * z);
    const double p47 = (a4 + a5 * z) + w * (a6 + a7 * z);
    const double p8a = (a8 + a9 * z) + w * a10;
    return std::copysign(t - (t * z) * ((p03 + w2 * p47) + w4 * p8a), t);  // the sign of a zero y kept
}

// x^(1/7) for x > 0. With x = m 2^e (m in [1, 2)) and e = 7q + r: x^(1/7) =
// 2^q 2^(r/7) c^(1/7) (m/c)^(1/7), c the midpoint of m's 64th of [1, 2); the last factor is
// (1 + t)^(1/7), |t| <= 1/129, by its binomial series to t^7 (the first term left out is
// below 2e-19). Zero, subnormal, negative and non-finite x go to exp(log(x) / 7).
[[gnu::always_inline]] inline double root7(double x) {
    const auto bits = std::bit_cast<std::uint64_t>(x);
    const int e = static_cast<int>(bits >> 52) - 1023;  // the sign bit makes it >= 1025
    if (e < -1022 || e > 1023) return std::exp(std::log(x) * (1.0 / 7.0));
    const auto i = static_cast<std::size_t>((bits >> 46) & 63);
    const int q = (e + 7007) / 7 - 1001;  // floor(e / 7)
    const auto r = static_cast<std::size_t>(e - 7 * q);
    constexpr double b1 = 0.14285714285714285, b2 = -0.061224489795918366, b3 = 0.037900874635568516,
                     b4 = -0.027072053311120368, b5 = 0.02088415541143571, b6 = -0.016906221047352718,
                     b7 = 0.014146021692682887;
    const double m = std::bit_cast<double>((bits & 0x000fffffffffffffULL) | 0x3ff0000000000000ULL);
    const double t = m * detail::kInvMid[i] - 1.0;
    const double t2 = t * t, t4 = t2 * t2;
    const double p = (b1 + b2 * t) + t2 * (b3 + b4 * t) + t4 * ((b5 + b6 * t) + t2 * b7);
    // 2^q c^(1/7) 2^(r/7): the power of two added to the exponent's bits.
    const double root_c = detail::kRoot7Mid[i] * detail::kRoot7Two[r];
    const double T = std::bit_cast<double>(std::bit_cast<std::uint64_t>(root_c) +
                                           (static_cast<std::uint64_t>(static_cast<std::int64_t>(q)) << 52));
    return T + T * (t * p);
}

}  // namespace kite::fastmath
