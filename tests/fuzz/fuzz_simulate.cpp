// libFuzzer target: a whole evaluation of a random design inside the registry's ranges.
// The input bytes choose, for each physical parameter, whether it moves from its default
// and where to (near the default, or anywhere in its range). Every evaluation must end
// with a status: success with finite metrics, or a failure status with a message.
// libFuzzer's -timeout flags any evaluation that runs too long (make fuzz: one second).
// The methods are the orbit method (what sweeps and optimisations use) and the paper's
// procedure; the time-marching converged method is bounded by t_max of simulated time
// rather than by work, so it is left to the tests. The step budget max_steps is 5e4
// here (the default is 2e6), which bounds each evaluation's work, the orbit method's
// fallback march included, well within the one second under the fuzzer's
// instrumentation: a corpus input that marches until the budget is used up took 0.65 s
// with 1e5 on an idle machine, and more than a second on a busy one.
#include "kite/params.hpp"
#include "kite/simulate.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace {

// Reads the next 16 bits as a fraction in [0, 1); zeros once the input is used up.
struct Bytes {
    const std::uint8_t* data;
    std::size_t size;
    double next() {
        std::uint16_t v = 0;
        if (size >= 2) {
            std::memcpy(&v, data, 2);
            data += 2;
            size -= 2;
        } else {
            size = 0;
        }
        return v / 65536.0;
    }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    Bytes in{data, size};
    kite::Params p;
    for (const auto& info : kite::registry()) {
        if (info.group == "solver") continue;  // the solver settings bound the work
        const double choose = in.next(), where = in.next();
        if (choose < 0.5) continue;
        const double d = kite::get_user(p, info);
        double v = choose < 0.85 ? d * (0.5 + where) : info.min + where * (info.max - info.min);
        v = std::clamp(v, info.min, info.max);
        if (info.min_open && v <= info.min) v = info.min + 1e-3 * (info.max - info.min);
        if (info.kind == kite::Kind::integer || info.kind == kite::Kind::choice) v = std::round(v);
        kite::set_user(p, info, v, "fuzz");
    }
    p.max_steps = 5e4;
    try {
        kite::finalize(p, "fuzz");
    } catch (const kite::InputError&) {
        return 0;  // a contradictory combination is rejected at the boundary
    }
    const kite::Method method = in.next() < 0.75 ? kite::Method::orbit : kite::Method::paper;
    // To triage a finding: KITE_FUZZ_PRINT=1 fuzz_simulate FILE prints the design.
    if (std::getenv("KITE_FUZZ_PRINT"))
        std::fprintf(stderr, "method %s, design %s\n", std::string(kite::method_name(method)).c_str(),
                     kite::to_json(p).dump().c_str());
    const kite::Result r = kite::simulate(p, method);
    if (kite::is_success(r.status)) {
        if (!r.metrics.get("cp")) __builtin_trap();
    } else if (r.message.empty() || r.metrics.get("cp")) {
        __builtin_trap();
    }
    for (const auto& [name, value] : r.metrics.items())
        if (!std::isfinite(value)) __builtin_trap();
    return 0;
}
