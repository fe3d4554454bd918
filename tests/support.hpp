// Helpers shared by the tests that run the real `kite` program.
#pragma once

#include "kite/params.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

namespace kite_test {

namespace fs = std::filesystem;

// True in a build with AddressSanitizer (g++ defines __SANITIZE_ADDRESS__; clang answers
// __has_feature(address_sanitizer)). The slowest tests take a smaller sample there: the
// sanitized build checks the code paths, which the smaller sample runs all the same, and
// the normal build still runs the full sample.
#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif
#else
inline constexpr bool kSanitized = false;
#endif

// The message an InputError carries, or "" if none was thrown.
template <class F>
std::string error_of(F&& f) {
    try {
        f();
    } catch (const kite::InputError& e) {
        return e.what();
    }
    return "";
}

struct Run {
    int status;
    std::string out, err;
};

inline std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

// Runs `kite ARGS` in `dir`, capturing stdout, stderr and the exit status.
inline Run run_kite(const std::string& args, const fs::path& dir) {
    const std::string cmd = "cd '" + dir.string() + "' && '" KITE_EXE "' " + args + " > out.txt 2> err.txt";
    const int raw = std::system(cmd.c_str());
    return {WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, slurp(dir / "out.txt"), slurp(dir / "err.txt")};
}

// A fresh, empty scratch directory for one test.
inline fs::path scratch(const std::string& name) {
    const fs::path d = fs::temp_directory_path() / ("kite_test_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

// A result grid's text without the one figure that may differ between runs: the
// timing, `"seconds": S` in its summary.
inline std::string without_seconds(const std::string& grid) {
    const std::string key = "\"seconds\": ";
    std::string out;
    std::size_t from = 0;
    for (auto at = grid.find(key); at != std::string::npos; at = grid.find(key, from)) {
        out.append(grid, from, at + key.size() - from).append("T");
        from = grid.find_first_of(",}\n", at + key.size());
    }
    return out.append(grid, std::min(from, grid.size()), std::string::npos);
}

inline int lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

}  // namespace kite_test
