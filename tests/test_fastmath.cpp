// The right-hand side's kernels (core/include/kite/fastmath.hpp) against long double
// references: the accuracy their header states, and glibc's result outside their ranges.
#include "kite/fastmath.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>
#include <algorithm>

namespace {

// |got - ref| in units of the last place of ref rounded to double.
double ulps(double got, long double ref) {
    const double r = std::abs(static_cast<double>(ref));
    const double ulp = std::nextafter(r, std::numeric_limits<double>::infinity()) - r;
    return static_cast<double>(std::abs(static_cast<long double>(got) - ref) / ulp);
}

// The same double, or both NaN.
bool same(double a, double b) {
    return (std::isnan(a) && std::isnan(b)) || (a == b && std::signbit(a) == std::signbit(b));
}

// Arguments near x: x itself and its neighbours up to k ulps away on either side.
void around(std::vector<double>& out, double x, int k = 3) {
    double lo = x, hi = x;
    out.push_back(x);
    for (int i = 0; i < k; ++i) {
        lo = std::nextafter(lo, -std::numeric_limits<double>::infinity());
        hi = std::nextafter(hi, std::numeric_limits<double>::infinity());
        out.push_back(lo);
        out.push_back(hi);
    }
}

}  // namespace

TEST_CASE("fastmath sincos is within 1.2 ulp for sin and 1.5 ulp for cos up to 3 pi/4", "[fastmath]") {
    constexpr double pi = std::numbers::pi;
    std::vector<double> xs;
    std::mt19937_64 gen(20101);
    std::uniform_real_distribution<double> wide(-0.75 * pi, 0.75 * pi), small(-1e-3, 1e-3);
    for (int i = 0; i < 200000; ++i) xs.push_back(wide(gen));
    for (int i = 0; i < 20000; ++i) xs.push_back(small(gen));
    for (double edge : {0.25 * pi, 0.5 * pi, 0.75 * pi, 1e-300, 1e-8}) {
        around(xs, edge);
        around(xs, -edge);
    }
    double worst_s = 0.0, worst_c = 0.0;
    for (double x : xs) {
        if (std::abs(x) > 0.75 * pi) continue;
        double s = 0.0, c = 0.0;
        kite::fastmath::sincos(x, s, c);
        const long double xl = x;
        worst_s = std::max(worst_s, ulps(s, std::sin(xl)));
        worst_c = std::max(worst_c, ulps(c, std::cos(xl)));
    }
    INFO("worst sin " << worst_s << " ulp, worst cos " << worst_c << " ulp over " << xs.size() << " arguments");
    CHECK(worst_s <= 1.2);
    CHECK(worst_c <= 1.5);

    double s = 1.0, c = 0.0;
    kite::fastmath::sincos(-0.0, s, c);
    CHECK(same(s, -0.0));
    CHECK(c == 1.0);
    // Outside 3 pi/4, glibc's own.
    for (double x : {2.4, -2.4, 3.0, -10.0, 1e6, 1e300, std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::quiet_NaN()}) {
        if (std::abs(x) <= 0.75 * pi) continue;
        kite::fastmath::sincos(x, s, c);
        CHECK(same(s, std::sin(x)));
        CHECK(same(c, std::cos(x)));
    }
}

TEST_CASE("fastmath atan2 is within 1.5 ulp for angles up to atan(7/16) and glibc's beyond", "[fastmath]") {
    std::vector<std::pair<double, double>> yx;
    std::mt19937_64 gen(20102);
    std::uniform_real_distribution<double> ratio(-0.4375, 0.4375), log_x(-7.0, 7.0);
    for (int i = 0; i < 200000; ++i) {
        const double x = std::exp(log_x(gen));
        const double u = ratio(gen);
        yx.emplace_back(x * (i % 4 == 0 ? 1e-4 * u : u), x);
    }
    for (double x : {1.0, 3.7, 1e-5, 1e5}) {
        std::vector<double> ys;
        around(ys, 0.4375 * x);
        around(ys, -0.4375 * x);
        for (double y : ys) yx.emplace_back(y, x);
    }
    double worst = 0.0;
    for (const auto& [y, x] : yx) {
        const double got = kite::fastmath::atan2(y, x);
        if (std::abs(y) > 0.4375 * x) {
            CHECK(same(got, std::atan2(y, x)));
            continue;
        }
        worst = std::max(worst, ulps(got, std::atan2(static_cast<long double>(y), static_cast<long double>(x))));
    }
    INFO("worst " << worst << " ulp over " << yx.size() << " pairs");
    CHECK(worst <= 1.5);

    CHECK(same(kite::fastmath::atan2(0.0, 2.0), 0.0));
    CHECK(same(kite::fastmath::atan2(-0.0, 2.0), -0.0));
    const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
    for (const auto& [y, x] : std::vector<std::pair<double, double>>{
             {1.0, -1.0}, {0.0, -1.0}, {-0.0, -1.0}, {1.0, 0.0}, {0.0, 0.0}, {-1.0, 0.5}, {1.0, inf}, {inf, 1.0},
             {inf, inf}, {-inf, inf}, {-1.0, inf}, {nan, 1.0}, {1.0, nan}, {0.5, 1.0}, {1e300, 1e-300}})
        CHECK(same(kite::fastmath::atan2(y, x), std::atan2(y, x)));
}

TEST_CASE("fastmath root7 is within 4e-16 of x^(1/7) relative and exp(log(x)/7) outside its range", "[fastmath]") {
    std::vector<double> xs;
    std::mt19937_64 gen(20103);
    std::uniform_real_distribution<double> log2_x(-1022.0, 1024.0), unit(1.0, 1000.0);
    for (int i = 0; i < 100000; ++i) xs.push_back(std::exp2(log2_x(gen)));
    for (int i = 0; i < 100000; ++i) xs.push_back(unit(gen));  // z/z0 of the model
    // The ends of the 64 intervals of each of the seven octaves of a period of 2^(1/7)'s
    // table, over the whole normal range.
    for (int e = -1022; e <= 1016; e += 1)
        for (int k = 0; k <= 64; ++k) around(xs, std::ldexp(1.0 + k / 64.0, e), 1);
    around(xs, std::numeric_limits<double>::max(), 2);
    std::erase_if(xs, [](double x) { return !std::isnormal(x); });
    double worst = 0.0;
    for (double x : xs) {
        const long double ref = std::pow(static_cast<long double>(x), 1.0L / 7.0L);
        worst = std::max(worst, static_cast<double>(std::abs((kite::fastmath::root7(x) - ref) / ref)));
    }
    INFO("worst relative error " << worst << " over " << xs.size() << " arguments");
    CHECK(worst <= 4e-16);

    const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
    for (double x : {0.0, -0.0, 1e-310, 4.9e-324, 0x1p-1023, inf, -1.0, -1e-300, -inf, nan})
        CHECK(same(kite::fastmath::root7(x), std::exp(std::log(x) * (1.0 / 7.0))));
}
