// The one progress line of every command, and its summary line.
//
// The progress line goes to stderr, only when stderr is a terminal and the command is not
// --quiet, redrawn in place at most five times a second; finish() clears it. The summary
// line, one at the end, is printed unless --quiet.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdio>
#include <iostream>
#include <string>

#include <unistd.h>

namespace kite::cli {

class Progress {
public:
    Progress(std::string label, bool quiet) : label_(std::move(label)), on_(!quiet && ::isatty(STDERR_FILENO) != 0) {}
    ~Progress() { finish(); }
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;

    // Whether the line is drawn at all (stderr a terminal, not --quiet).
    bool enabled() const { return on_; }

    // Redraws "LABEL: TEXT"; at most five times a second unless `force`.
    void show(const std::string& text, bool force = false) {
        if (!on_) return;
        const auto now = std::chrono::steady_clock::now();
        if (!force && drawn_ && now - last_ < std::chrono::milliseconds(200)) return;
        last_ = now;
        std::cerr << "\r\033[K" << label_ << ": " << text << std::flush;
        drawn_ = true;
    }

    // "D/T UNIT, R UNIT/s, ETA S s", the rate over this run.
    void count(std::size_t done, std::size_t total, const std::string& unit) {
        if (!on_) return;
        const auto now = std::chrono::steady_clock::now();
        if (first_ == kUnset) {
            first_ = done;
            start_ = now;
        }
        const double secs = std::chrono::duration<double>(now - start_).count();
        const double rate = secs > 0 ? static_cast<double>(done - first_) / secs : 0.0;
        std::string text = std::to_string(done) + "/" + std::to_string(total) + " " + unit;
        if (rate > 0) {
            text += ", " + fixed(rate, 1) + " " + unit + "/s";
            if (done < total) text += ", ETA " + fixed(static_cast<double>(total - done) / rate, 0) + " s";
        }
        show(text, done == total);
    }

    void finish() {
        if (drawn_) std::cerr << "\r\033[K" << std::flush;
        drawn_ = false;
    }

    static std::string fixed(double v, int digits) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.*f", digits, v);
        return buf;
    }

private:
    static constexpr std::size_t kUnset = static_cast<std::size_t>(-1);
    std::string label_;
    bool on_;
    bool drawn_ = false;
    std::size_t first_ = kUnset;
    std::chrono::steady_clock::time_point start_{}, last_{};
};

// The summary line at the end of a command, on stderr unless --quiet.
inline void summary_line(bool quiet, const std::string& line) {
    if (!quiet) std::cerr << line << '\n';
}

}  // namespace kite::cli
