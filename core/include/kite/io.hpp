// Output files that appear whole or not at all.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <string_view>

namespace kite {

// The whole content of a text file; an InputError naming `what` when it cannot be read.
std::string read_text_file(const std::string& path, std::string_view what);
// Parses JSON text; malformed JSON is an InputError naming `source` with the line and
// column of the fault.
nlohmann::json parse_json_text(const std::string& text, std::string_view source);
nlohmann::ordered_json parse_json_text_ordered(const std::string& text, std::string_view source);

// Writes to a temporary file beside `path` and renames it over `path` on commit(), so a
// reader never sees a partial file and a failed run leaves no file behind. The
// constructor probes the temporary file (and removes it again), so an unwritable
// destination is reported (as an InputError) before any work is done. A destination that
// exists and is not a regular file (/dev/null, /dev/stdout, a pipe) is written directly:
// renaming over it would replace the device with a file.
class AtomicFile {
public:
    explicit AtomicFile(std::string path);
    ~AtomicFile();
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;

    const std::string& path() const { return path_; }
    // Replaces the destination with `content`. Throws std::runtime_error on failure.
    void commit(const std::string& content);

private:
    std::string path_;
    std::string tmp_;
    bool committed_ = false;
    bool direct_ = false;  // written in place: not a regular file
};

}  // namespace kite
