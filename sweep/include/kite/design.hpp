// Sampling designs: N points in the unit cube [0, 1)^d, seeded and deterministic, which a
// study maps onto parameter ranges (study.hpp, "sample" axes).
//
// - Latin hypercube: each dimension cut into N equal strata, one point in each, the strata
//   paired across dimensions by seeded random permutations.
// - Sobol': the sequence of Boost.Random (boost::random::sobol_engine, Joe and Kuo's
//   direction numbers), starting at the origin, so the first 2^m points form a (t, m, d)-net;
//   optionally Owen-scrambled (nested uniform scrambling, hash-based), seeded.
// - Saltelli: the N x (d + 2) points of the Sobol' indices' estimators (sensitivity.hpp):
//   for each base row j, A_j, then AB_1j ... AB_dj (A_j with coordinate i from B_j), then
//   B_j, where A and B are the two halves of a 2d-dimensional Sobol' sequence.
//
// The random numbers are drawn by hand from std::mt19937_64 (whose output the C++ standard
// fixes) rather than through std::uniform_*_distribution or std::shuffle (whose output each
// standard library defines its own way), so a design is the same with every compiler.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <vector>

namespace kite {

enum class Design { latin_hypercube, sobol, saltelli };

// "latin_hypercube", "sobol", "saltelli".
std::string_view design_name(Design d);
std::optional<Design> parse_design(std::string_view name);
std::vector<std::string> design_names();

// The largest dimension Boost's Sobol' tables serve.
std::size_t max_sobol_dimension();

// Rows of points in [0, 1)^d (each row d coordinates), in the design's order.
using UnitPoints = std::vector<std::vector<double>>;

UnitPoints latin_hypercube(std::size_t n, std::size_t d, std::uint64_t seed);
UnitPoints sobol_points(std::size_t n, std::size_t d, bool scramble, std::uint64_t seed);
// n base rows: n * (d + 2) points.
UnitPoints saltelli_points(std::size_t n, std::size_t d, bool scramble, std::uint64_t seed);

// The number of points a design of `n` (base) points over `d` parameters has.
std::size_t design_size(Design design, std::size_t n, std::size_t d);
UnitPoints design_points(Design design, std::size_t n, std::size_t d, bool scramble, std::uint64_t seed);

// Portable random numbers from std::mt19937_64: a double in [0, 1) from 53 bits, and a
// whole number in [0, n) without modulo bias.
class PortableRandom {
public:
    explicit PortableRandom(std::uint64_t seed) : engine_(seed) {}
    double uniform();
    std::size_t below(std::size_t n);

private:
    std::mt19937_64 engine_;
};

}  // namespace kite
