#include "kite/io.hpp"

#include "kite/params.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include <unistd.h>

namespace kite {

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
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
    if (!committed_) std::remove(tmp_.c_str());
}

void AtomicFile::commit(const std::string& content) {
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
