// Helpers shared by the tests that evaluate designs in process.
#pragma once

#include "kite/params.hpp"
#include "kite/simulate.hpp"

#include <catch2/catch.hpp>

#include <initializer_list>

namespace kite_test {

// The baseline with some `NAME=VALUE` assignments applied, finalized.
inline kite::Params with(std::initializer_list<const char*> sets) {
    kite::Params p;
    for (const char* s : sets) kite::apply_assignment(p, s);
    kite::finalize(p);
    return p;
}

// A metric that must be present.
inline double metric(const kite::Result& r, const char* name) {
    const auto v = r.metrics.get(name);
    INFO("metric " << name);
    REQUIRE(v.has_value());
    return *v;
}

}  // namespace kite_test
