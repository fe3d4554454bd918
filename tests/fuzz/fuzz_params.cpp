// libFuzzer target: parameter files and --set assignments. Any input must end in a
// result or an InputError (a clear message); never a crash or undefined behaviour.
#include "kite/io.hpp"
#include "kite/params.hpp"

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    kite::Params p;
    try {
        kite::apply_json(p, kite::parse_json_text(text, "fuzz.json"), "fuzz.json");
        kite::finalize(p, "fuzz.json");
        (void)kite::to_json(p).dump();
    } catch (const kite::InputError& e) {
        if (std::string(e.what()).empty()) __builtin_trap();  // every error says something
    }
    kite::Params q;
    try {
        kite::apply_assignment(q, text);
        kite::finalize(q, "--set");
    } catch (const kite::InputError& e) {
        if (std::string(e.what()).empty()) __builtin_trap();
    }
    return 0;
}
