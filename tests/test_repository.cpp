// Checks of the repository itself rather than of the program: that it is self-contained
// (no file refers to files outside it, or to how the work on it was organised), that the
// README's tour runs as written, and that every relative link in the documentation
// points at a file (and a heading) that exists.
#include <catch2/catch.hpp>

#include "support.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using kite_test::slurp;

const fs::path kRoot{KITE_SOURCE_DIR};

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s;
}

bool starts_with(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }

std::vector<std::string> split_lines(const std::string& text) {
    std::vector<std::string> out;
    std::string line;
    for (const char c : text) {
        if (c == '\n') {
            out.push_back(line);
            line.clear();
        } else if (c != '\r') {
            line += c;
        }
    }
    if (!line.empty()) out.push_back(line);
    return out;
}

// Paths left out of the walk: build trees, the fuzzing corpus (random bytes), results.
bool skipped(const std::string& rel) {
    static const std::array<std::string, 4> prefixes{".git/", "results/", "tests/fuzz/corpus/", "build"};
    for (const auto& p : prefixes)
        if (starts_with(rel, p)) return true;
    return false;
}

// The tracked files (relative paths), from git when the tree is a git checkout, else by
// walking the directory.
std::vector<std::string> repository_files() {
    std::vector<std::string> files;
    const std::string cmd = "git -C '" + kRoot.string() + "' ls-files 2>/dev/null";
    if (FILE* pipe = ::popen(cmd.c_str(), "r")) {
        std::string out;
        std::array<char, 4096> buf{};
        std::size_t n = 0;
        while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), n);
        const int status = ::pclose(pipe);
        if (status == 0)
            for (const auto& line : split_lines(out))
                if (!line.empty() && !skipped(line) && fs::is_regular_file(kRoot / line)) files.push_back(line);
    }
    if (files.empty()) {
        for (auto it = fs::recursive_directory_iterator(kRoot); it != fs::recursive_directory_iterator(); ++it) {
            const std::string rel = fs::relative(it->path(), kRoot).generic_string();
            if (it->is_directory() && skipped(rel + "/")) {
                it.disable_recursion_pending();
                continue;
            }
            if (it->is_regular_file() && !skipped(rel)) files.push_back(rel);
        }
        std::sort(files.begin(), files.end());
    }
    return files;
}

}  // namespace

TEST_CASE("Nothing in the repository refers to files outside it or to how the work was organised", "[repository]") {
    // Built from pieces, so that this file does not match itself.
    const std::vector<std::pair<std::string, bool>> patterns{
        {std::string("..") + "/shared", false},
        {std::string("MODEL") + ".md", false},
        {std::string("DESIGN") + ".md", false},
        {std::string("the ") + "issue", true},  // case-insensitive
    };
    const std::vector<std::string> files = repository_files();
    REQUIRE(files.size() > 10);
    std::vector<std::string> found;
    for (const auto& rel : files) {
        const std::string text = slurp(kRoot / rel);
        if (text.find('\0') != std::string::npos) continue;  // a binary file (a figure)
        const auto lines = split_lines(text);
        for (std::size_t i = 0; i < lines.size(); ++i) {
            const std::string low = lower(lines[i]);
            for (const auto& [pattern, nocase] : patterns) {
                const bool hit = nocase ? low.find(lower(pattern)) != std::string::npos
                                        : lines[i].find(pattern) != std::string::npos;
                if (hit) found.push_back(rel + ":" + std::to_string(i + 1) + ": '" + pattern + "' in: " + lines[i]);
            }
        }
    }
    std::string report;
    for (const auto& f : found) report += f + "\n";
    INFO(report);
    CHECK(found.empty());
}

namespace {

// The commands of the README's tour: the fenced ```sh block right after `<!-- tour -->`.
std::vector<std::string> tour_commands() {
    const auto lines = split_lines(slurp(kRoot / "README.md"));
    std::vector<std::string> out;
    for (std::size_t i = 0; i < lines.size(); ++i) {
        if (lines[i] != "<!-- tour -->") continue;
        REQUIRE(i + 1 < lines.size());
        REQUIRE(lines[i + 1] == "```sh");
        for (std::size_t j = i + 2; j < lines.size() && lines[j] != "```"; ++j)
            if (!lines[j].empty() && lines[j][0] != '#') out.push_back(lines[j]);
        break;
    }
    return out;
}

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
    for (auto at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size())) s.replace(at, from.size(), to);
    return s;
}

}  // namespace

TEST_CASE("The README's tour runs as written", "[repository][tour]") {
    const std::vector<std::string> commands = tour_commands();
    REQUIRE(commands.size() >= 4);
    const std::string kite = "kite ";
    const std::string plot = "/usr/bin/python3 studies/plot";  // plot.py, plot_transient.py
    // Each line is one command: no pipes, redirections, variables or command lists.
    for (const auto& c : commands) {
        INFO(c);
        CHECK((starts_with(c, kite) || starts_with(c, plot)));
        CHECK(c.find_first_of("|;&<>$`") == std::string::npos);
    }

    // Run from the repository root (the studies are named relative to it), with every
    // output under results/tour/ redirected into a scratch directory.
    const fs::path dir = kite_test::scratch("tour");
    const fs::path out = dir / "tour";
    fs::create_directories(out);
    const bool have_matplotlib = std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") == 0;
    int n = 0;
    for (const auto& c : commands) {
        std::string cmd = replace_all(c, "results/tour", out.string());
        if (starts_with(cmd, kite)) {
            cmd = "'" KITE_EXE "' " + cmd.substr(kite.size());
        } else if (!have_matplotlib) {
            WARN("skipped (no matplotlib for /usr/bin/python3): " << c);
            continue;
        }
        const std::string err = (dir / ("err" + std::to_string(n))).string();
        const std::string full = "cd '" + kRoot.string() + "' && " + cmd + " > '" + (dir / "stdout").string() +
                                 "' 2> '" + err + "'";
        const int raw = std::system(full.c_str());
        const int status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
        INFO("command: " << c << "\nstderr: " << slurp(err));
        CHECK(status == 0);
        ++n;
    }
    fs::remove_all(dir);
}

namespace {

// GitHub's anchor for a heading: lower case, punctuation dropped, spaces as hyphens.
std::string slug(const std::string& heading) {
    std::string s;
    for (const char ch : heading) {
        const auto c = static_cast<unsigned char>(ch);
        if (std::isalnum(c)) s += static_cast<char>(std::tolower(c));
        else if (ch == ' ' || ch == '-') s += '-';
        else if (ch == '_') s += '_';
        else if (c >= 0x80) s += ch;  // letters outside ASCII are kept
    }
    return s;
}

// The anchors of a Markdown file's headings (outside fenced code), with GitHub's -1, -2
// suffixes for repeated ones.
std::set<std::string> anchors(const fs::path& file) {
    std::set<std::string> out;
    std::map<std::string, int> seen;
    bool fenced = false;
    for (const auto& line : split_lines(slurp(file))) {
        if (starts_with(line, "```")) fenced = !fenced;
        if (fenced || !starts_with(line, "#")) continue;
        const auto text = line.find_first_not_of('#');
        if (text == std::string::npos || line[text] != ' ') continue;
        const std::string base = slug(line.substr(text + 1));
        const int k = seen[base]++;
        out.insert(k == 0 ? base : base + "-" + std::to_string(k));
    }
    return out;
}

struct Link {
    int line;
    std::string target;
};

// The targets of the inline links and images [text](target) outside code.
std::vector<Link> links(const fs::path& file) {
    std::vector<Link> out;
    bool fenced = false;
    int number = 0;
    for (const auto& line : split_lines(slurp(file))) {
        ++number;
        if (starts_with(line, "```")) {
            fenced = !fenced;
            continue;
        }
        if (fenced) continue;
        bool code = false;
        for (std::size_t i = 0; i + 1 < line.size(); ++i) {
            if (line[i] == '`') code = !code;
            if (code || line[i] != ']' || line[i + 1] != '(') continue;
            const auto close = line.find(')', i + 2);
            if (close == std::string::npos) continue;
            std::string target = line.substr(i + 2, close - i - 2);
            if (const auto space = target.find(' '); space != std::string::npos) target.resize(space);  // a title
            out.push_back({number, target});
        }
    }
    return out;
}

}  // namespace

TEST_CASE("Every relative link in the README and docs/ points at something that exists", "[repository]") {
    std::vector<fs::path> pages{kRoot / "README.md"};
    if (fs::is_directory(kRoot / "docs"))
        for (const auto& e : fs::directory_iterator(kRoot / "docs"))
            if (e.path().extension() == ".md") pages.push_back(e.path());
    std::vector<std::string> broken;
    int checked = 0;
    for (const auto& page : pages) {
        for (const auto& [line, target] : links(page)) {
            if (starts_with(target, "http://") || starts_with(target, "https://") || starts_with(target, "mailto:"))
                continue;
            const auto hash = target.find('#');
            const std::string path = target.substr(0, hash);
            const std::string anchor = hash == std::string::npos ? "" : target.substr(hash + 1);
            const fs::path file = path.empty() ? page : (page.parent_path() / path).lexically_normal();
            const std::string where = fs::relative(page, kRoot).generic_string() + ":" + std::to_string(line) + ": ";
            ++checked;
            if (!fs::exists(file)) {
                broken.push_back(where + target + " (no such file)");
                continue;
            }
            if (!anchor.empty() && file.extension() == ".md" && !anchors(file).count(anchor))
                broken.push_back(where + target + " (no such heading)");
        }
    }
    std::string report;
    for (const auto& b : broken) report += b + "\n";
    INFO(report);
    CHECK(checked > 0);
    CHECK(broken.empty());
}
