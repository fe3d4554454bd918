#include "kite/io.hpp"

#include "kite/params.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include <unistd.h>

namespace kite {

std::string read_text_file(const std::string& path, std::string_view what) {
    const std::string kind(what);
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) throw InputError(path + ": is a directory, not a " + kind);
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path + ": cannot open the " + kind + " for reading (" + std::strerror(errno) + ")");
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) throw InputError(path + ": cannot read the " + kind + " (" + std::strerror(errno) + ")");
    return text.str();
}

namespace {

template <class Json>
Json parse_text(const std::string& text, std::string_view source) {
    try {
        return Json::parse(text);
    } catch (const nlohmann::json::parse_error& e) {
        // nlohmann's message is "[json.exception.parse_error.101] parse error at line L, column C: ..."
        const std::string what = e.what();
        const auto at = what.find("parse error");
        throw InputError(std::string(source) + ": malformed JSON: " + (at == std::string::npos ? what : what.substr(at)));
    } catch (const nlohmann::json::exception& e) {
        // A number too large for a double (1e999) is out_of_range.406, not a parse error.
        const std::string what = e.what();
        const auto at = what.find("] ");
        throw InputError(std::string(source) + ": malformed JSON: " + (at == std::string::npos ? what : what.substr(at + 2)));
    }
}

}  // namespace

nlohmann::json parse_json_text(const std::string& text, std::string_view source) {
    return parse_text<nlohmann::json>(text, source);
}

nlohmann::ordered_json parse_json_text_ordered(const std::string& text, std::string_view source) {
    return parse_text<nlohmann::ordered_json>(text, source);
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
    std::error_code ec;
    const auto st = std::filesystem::status(path_, ec);
    if (!ec && std::filesystem::exists(st) && !std::filesystem::is_regular_file(st) &&
        !std::filesystem::is_directory(st)) {
        direct_ = true;
        return;
    }
    tmp_ = path_ + ".tmp." + std::to_string(::getpid());
    // Probe now, so an unwritable destination is an input error before any work; the
    // probe is removed at once, so a process killed during a long run leaves nothing.
    {
        std::ofstream probe(tmp_, std::ios::binary | std::ios::trunc);
        if (!probe) throw InputError(path_ + ": cannot write the output file (" + std::strerror(errno) + ")");
    }
    std::remove(tmp_.c_str());
}

AtomicFile::~AtomicFile() {
    if (!committed_ && !direct_) std::remove(tmp_.c_str());
}

void AtomicFile::commit(const std::string& content) {
    if (direct_) {
        std::ofstream out(path_, std::ios::binary);
        out << content;
        out.flush();
        if (!out) throw std::runtime_error(path_ + ": write failed");
        committed_ = true;
        return;
    }
    {
        std::ofstream out(tmp_, std::ios::binary | std::ios::trunc);
        out << content;
        out.flush();
        if (!out) throw std::runtime_error(tmp_ + ": write failed");
    }
    if (std::rename(tmp_.c_str(), path_.c_str()) != 0)
        throw std::runtime_error(path_ + ": cannot replace the file (" + std::strerror(errno) + ")");
    committed_ = true;
}

}  // namespace kite
