// Helpers shared by the tests that run sweeps in process.
#pragma once

#include "kite/sweep.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <string>
#include <vector>

namespace kite_test {

// A study's grid run warm on one thread and on two, and cold on two: the study text has
// one "%s" where its warm_start value goes.
struct WarmAndCold {
    kite::Study warm, cold;
    std::vector<kite::Params> points;
    kite::SweepRun warm1, warm2, cold2;
};

inline WarmAndCold run_warm_and_cold(const char* text, const std::string& source) {
    char warm_text[1024], cold_text[1024];
    std::snprintf(warm_text, sizeof warm_text, text, "true");
    std::snprintf(cold_text, sizeof cold_text, text, "false");
    WarmAndCold r{kite::parse_study(nlohmann::ordered_json::parse(warm_text), source),
                  kite::parse_study(nlohmann::ordered_json::parse(cold_text), source), {}, {}, {}, {}};
    r.points = kite::expand(r.warm);
    kite::SweepOptions one, two;
    one.threads = 1;
    two.threads = 2;
    r.warm1 = kite::run_sweep(r.warm, r.points, one);
    r.warm2 = kite::run_sweep(r.warm, r.points, two);
    r.cold2 = kite::run_sweep(r.cold, r.points, two);
    return r;
}

}  // namespace kite_test
