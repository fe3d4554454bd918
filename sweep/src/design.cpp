#include "kite/design.hpp"

#include <boost/random/sobol.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace kite {

namespace {

constexpr std::array<std::string_view, 3> kDesignNames{"latin_hypercube", "sobol", "saltelli"};

// SplitMix64's finaliser: independent-looking 64-bit values from consecutive inputs.
std::uint64_t mix(std::uint64_t x) {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
}

std::uint32_t reverse_bits(std::uint32_t x) {
    x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    x = ((x >> 4) & 0x0f0f0f0fu) | ((x & 0x0f0f0f0fu) << 4);
    x = ((x >> 8) & 0x00ff00ffu) | ((x & 0x00ff00ffu) << 8);
    return (x >> 16) | (x << 16);
}

// Owen's nested uniform scrambling of a 32-bit coordinate, in the hash-based form of
// Burley, "Practical Hash-based Owen Scrambling" (JCGT 9(4), 2020): a Laine-Karras
// permutation of the bit-reversed value, in which each bit is flipped depending only on
// the bits above it, as Owen's scrambling requires.
std::uint32_t owen_scramble(std::uint32_t x, std::uint32_t seed) {
    x = reverse_bits(x);
    x += seed;
    x ^= x * 0x6c50b47cu;
    x ^= x * 0xb82f1e52u;
    x ^= x * 0xc7afe638u;
    x ^= x * 0x8d22f6e6u;
    return reverse_bits(x);
}

constexpr double kTwoTo32 = 4294967296.0;

}  // namespace

std::string_view design_name(Design d) { return kDesignNames[static_cast<std::size_t>(d)]; }

std::optional<Design> parse_design(std::string_view name) {
    for (std::size_t k = 0; k < kDesignNames.size(); ++k)
        if (kDesignNames[k] == name) return static_cast<Design>(k);
    return std::nullopt;
}

std::vector<std::string> design_names() { return {kDesignNames.begin(), kDesignNames.end()}; }

std::size_t max_sobol_dimension() { return boost::random::default_sobol_table::max_dimension; }

double PortableRandom::uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }

std::size_t PortableRandom::below(std::size_t n) {
    if (n <= 1) return 0;
    // Rejection sampling: draws above the largest multiple of n are thrown back.
    const std::uint64_t range = static_cast<std::uint64_t>(n);
    const std::uint64_t limit = std::uint64_t(-1) - std::uint64_t(-1) % range;
    for (;;) {
        const std::uint64_t x = engine_();
        if (x < limit) return static_cast<std::size_t>(x % range);
    }
}

UnitPoints latin_hypercube(std::size_t n, std::size_t d, std::uint64_t seed) {
    UnitPoints out(n, std::vector<double>(d));
    PortableRandom rng(seed);
    std::vector<std::size_t> strata(n);
    for (std::size_t k = 0; k < d; ++k) {
        std::iota(strata.begin(), strata.end(), std::size_t{0});
        for (std::size_t i = n; i > 1; --i) std::swap(strata[i - 1], strata[rng.below(i)]);  // Fisher-Yates
        for (std::size_t i = 0; i < n; ++i) {
            const double u = (static_cast<double>(strata[i]) + rng.uniform()) / static_cast<double>(n);
            // Rounding may carry (s + u) / n up to the next stratum's edge; keep it inside.
            const double hi = std::nextafter((static_cast<double>(strata[i]) + 1.0) / static_cast<double>(n), 0.0);
            out[i][k] = std::min(u, hi);
        }
    }
    return out;
}

UnitPoints sobol_points(std::size_t n, std::size_t d, bool scramble, std::uint64_t seed) {
    if (d == 0 || d > max_sobol_dimension())
        throw std::invalid_argument("a Sobol' sequence has 1 to " + std::to_string(max_sobol_dimension()) +
                                    " dimensions");
    UnitPoints out(n, std::vector<double>(d, 0.0));
    std::vector<std::uint32_t> seeds(d);
    for (std::size_t k = 0; k < d; ++k) seeds[k] = static_cast<std::uint32_t>(mix(seed ^ mix(k)) >> 32);
    boost::random::sobol_engine<std::uint32_t, 32, boost::random::default_sobol_table> engine(d);
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t k = 0; k < d; ++k) {
            // Boost's engine starts at the sequence's second point; the first is the origin.
            const std::uint32_t x = i == 0 ? 0u : engine();
            out[i][k] = static_cast<double>(scramble ? owen_scramble(x, seeds[k]) : x) / kTwoTo32;
        }
    return out;
}

UnitPoints saltelli_points(std::size_t n, std::size_t d, bool scramble, std::uint64_t seed) {
    const UnitPoints ab = sobol_points(n, 2 * d, scramble, seed);
    UnitPoints out;
    out.reserve(n * (d + 2));
    for (const auto& row : ab) {
        const std::vector<double> a(row.begin(), row.begin() + static_cast<long>(d));
        const std::vector<double> b(row.begin() + static_cast<long>(d), row.end());
        out.push_back(a);
        for (std::size_t i = 0; i < d; ++i) {
            std::vector<double> abi = a;
            abi[i] = b[i];
            out.push_back(std::move(abi));
        }
        out.push_back(b);
    }
    return out;
}

std::size_t design_size(Design design, std::size_t n, std::size_t d) {
    return design == Design::saltelli ? n * (d + 2) : n;
}

UnitPoints design_points(Design design, std::size_t n, std::size_t d, bool scramble, std::uint64_t seed) {
    switch (design) {
    case Design::latin_hypercube: return latin_hypercube(n, d, seed);
    case Design::sobol: return sobol_points(n, d, scramble, seed);
    case Design::saltelli: return saltelli_points(n, d, scramble, seed);
    }
    return {};
}

}  // namespace kite
