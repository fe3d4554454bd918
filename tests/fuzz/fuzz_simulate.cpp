// libFuzzer target: a whole evaluation of a random design inside the registry's ranges.
// The input bytes choose, for each physical parameter, whether it moves from its default
// and where to (near the default, or anywhere in its range). Every evaluation must end
// with a status: success with finite metrics, or a failure status with a message.
// libFuzzer's -timeout flags any evaluation that runs too long.
#include "kite/params.hpp"
#include "kite/simulate.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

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
        if (info.kind == kite::Kind::integer) v = std::round(v);
        kite::set_user(p, info, v, "fuzz");
    }
    try {
        kite::finalize(p, "fuzz");
    } catch (const kite::InputError&) {
        return 0;  // a contradictory combination is rejected at the boundary
    }
    const kite::Method method = in.next() < 0.5 ? kite::Method::converged : kite::Method::paper;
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
