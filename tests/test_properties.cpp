// Invariants over seeded random designs inside the registry's ranges.
#include "support.hpp"

#include "kite/sweep.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <map>
#include <random>

namespace {

// A random design: each physical parameter, with probability 0.3, is moved from its
// default, mostly near it (x0.5 to x1.5), sometimes anywhere in its registry range.
// The solver settings keep their defaults, so each evaluation stays bounded.
kite::Params random_design(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    kite::Params p;
    for (const auto& info : kite::registry()) {
        // The elastic tether keeps its default (rigid): its own tests cover it.
        if (info.group == "solver" || info.name == "Re" || info.name == "WF" || info.name.starts_with("tether_") ||
            u(rng) > 0.3)
            continue;
        const double d = kite::get_user(p, info);
        double v;
        const double r = u(rng);
        if (r < 0.7 && d != 0.0)
            v = d * (0.5 + u(rng));
        else if (r < 0.91)
            v = d + (2.0 * u(rng) - 1.0) * std::max(std::abs(d), 1.0);
        else
            v = info.min + u(rng) * (info.max - info.min);
        v = std::clamp(v, info.min, info.max);
        if (info.min_open && v <= info.min) v = info.min + 1e-3 * (info.max - info.min);
        if (info.kind == kite::Kind::integer || info.kind == kite::Kind::choice) v = std::round(v);
        kite::set_user(p, info, v, "random design");
    }
    return p;
}

}  // namespace

TEST_CASE("Invariants over 300 seeded random designs (100 under the sanitizers) where the march agrees with the orbit method") {
    // Under AddressSanitizer each evaluation is several times slower: there the first 100
    // designs of the same seeded sequence, which reach every status the 300 reach
    // (docs/performance.md, "CI's wall time"); the normal build runs all 300.
    const std::size_t sample = kite_test::kSanitized ? 100 : 300;
    std::mt19937_64 rng(20261213);
    std::vector<kite::Params> designs;
    int rejected = 0;
    while (designs.size() < sample) {
        kite::Params p = random_design(rng);
        try {
            kite::finalize(p, "random design");
        } catch (const kite::InputError&) {
            ++rejected;  // a contradictory combination (theta_asc >= theta_dsc, say)
            continue;
        }
        designs.push_back(p);
    }
    std::vector<kite::BatchItem> out(designs.size());
    kite::evaluate_all(designs, kite::Method::orbit, 0,
                       [&](std::size_t i, const kite::BatchItem& r) { out[i] = r; });
    // The same designs marched by the converged method with the orbit method's
    // integrator, so that the two differ only in how they find the orbit.
    std::vector<kite::Params> marched = designs;
    for (auto& p : marched) p.integrator = 2;
    std::vector<kite::BatchItem> march(designs.size());
    kite::evaluate_all(marched, kite::Method::converged, 0,
                       [&](std::size_t i, const kite::BatchItem& r) { march[i] = r; });
    int both = 0;
    std::map<std::string, int> counts;
    for (std::size_t i = 0; i < designs.size(); ++i) {
        const auto& r = out[i];
        INFO("design " << i << ": " << kite::to_json(designs[i]).dump() << " -> " << r.status << " " << r.message);
        ++counts[r.status];
        for (const auto& [name, value] : r.metrics.items()) {
            INFO(name);
            CHECK(std::isfinite(value));
        }
        const auto& mr = march[i];
        INFO("converged method: " << mr.status << " " << mr.message);
        if (mr.status == "converged") {
            // Where the march converges, the orbit method finds the same orbit, to the 1e-6
            // it promises.
            REQUIRE(r.status == "converged");
            ++both;
            for (const char* name : {"cp", "period_s", "flywheel_mean_radps"}) {
                const double a = *r.metrics.get(name), b = *mr.metrics.get(name);
                INFO(name << ": orbit " << a << ", converged " << b);
                CHECK(std::abs(a - b) <= 1e-6 * std::abs(b));
            }
        } else if (r.ok) {
            // An orbit the march does not reach within t_max (a slow contraction or a long
            // period), never one where the march fails otherwise.
            CHECK(mr.status == "not_converged");
        }
        if (r.ok) {
            CHECK(r.status == "converged");
            const double P = *r.metrics.get("power_W"), Pt = *r.metrics.get("tether_power_W");
            // Over one period of the orbit, the work the tether does on the arm is the
            // work lifting the load (no losses in the model).
            CHECK(std::abs(Pt - P) <= 1e-4 * std::max(std::abs(P), 1.0));
            CHECK(r.metrics.get("cp").has_value());
            CHECK(*r.metrics.get("period_s") > 0.0);
        } else {
            CHECK(r.status != "converged");
            CHECK(r.status != "internal_error");
            CHECK_FALSE(r.metrics.get("cp").has_value());
            CHECK_FALSE(r.message.empty());
        }
    }
    std::string tally;
    for (const auto& [k, v] : counts) tally += k + " " + std::to_string(v) + ", ";
    WARN("statuses over " << sample << " random designs (" << rejected << " rejected as input errors): " << tally);
    // The sample reaches real orbits, not only failures: at least one design in six.
    const int sixth = static_cast<int>(sample / 6);
    CHECK(counts["converged"] >= sixth);
    CHECK(both >= sixth);
}

