// libFuzzer target: sweep study files. Any input must end in a parsed study (whose
// points expand) or an InputError; never a crash, undefined behaviour or a runaway
// allocation.
#include "kite/io.hpp"
#include "kite/study.hpp"

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        const kite::Study s = kite::parse_study(kite::parse_json_text_ordered(text, "fuzz.json"), "fuzz.json");
        if (s.size() == 0 || s.size() > kite::kMaxStudyPoints) __builtin_trap();
        // Expanding is linear in the points; keep each input quick.
        if (s.size() <= 4096) {
            const auto points = kite::expand(s);
            if (points.size() != s.size()) __builtin_trap();
        }
    } catch (const kite::InputError& e) {
        if (std::string(e.what()).empty()) __builtin_trap();
    }
    return 0;
}
