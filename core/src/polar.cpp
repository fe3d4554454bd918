#include "kite/polar.hpp"

#include "kite/io.hpp"
#include "kite/params.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <string_view>

namespace kite {

namespace {

constexpr std::array<std::string_view, 3> kColumns{"alpha_deg", "CL", "CD"};
constexpr double kMaxAbsAlphaDeg = 180.0;

std::string num(double v) {
    std::ostringstream s;
    s.precision(10);
    s << v;
    return s.str();
}

std::string_view trim(std::string_view s) {
    const auto first = s.find_first_not_of(" \t\r");
    if (first == std::string_view::npos) return {};
    const auto last = s.find_last_not_of(" \t\r");
    return s.substr(first, last - first + 1);
}

std::vector<std::string_view> split(std::string_view line) {
    std::vector<std::string_view> out;
    for (;;) {
        const auto comma = line.find(',');
        out.push_back(trim(line.substr(0, comma)));
        if (comma == std::string_view::npos) return out;
        line.remove_prefix(comma + 1);
    }
}

// The slope at an end (SciPy's PchipInterpolator): the three-point formula, kept to the
// secant's sign and to three times the secant where the secants change sign.
double end_slope(double h0, double h1, double m0, double m1) {
    const double d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1);
    if ((d > 0.0) != (m0 > 0.0) || d == 0.0 || m0 == 0.0) return 0.0;
    if ((m0 > 0.0) != (m1 > 0.0) && std::abs(d) > 3.0 * std::abs(m0)) return 3.0 * m0;
    return d;
}

}  // namespace

std::vector<double> pchip_slopes(const std::vector<double>& x, const std::vector<double>& y) {
    const std::size_t n = x.size();
    std::vector<double> d(n, 0.0);
    if (n < 2) return d;
    std::vector<double> h(n - 1), m(n - 1);
    for (std::size_t k = 0; k + 1 < n; ++k) {
        h[k] = x[k + 1] - x[k];
        m[k] = (y[k + 1] - y[k]) / h[k];
    }
    if (n == 2) {
        d[0] = d[1] = m[0];
        return d;
    }
    for (std::size_t k = 1; k + 1 < n; ++k) {
        if (m[k - 1] == 0.0 || m[k] == 0.0 || (m[k - 1] > 0.0) != (m[k] > 0.0)) continue;  // an extremum: flat
        const double w1 = 2.0 * h[k] + h[k - 1], w2 = h[k] + 2.0 * h[k - 1];
        d[k] = (w1 + w2) / (w1 / m[k - 1] + w2 / m[k]);
    }
    d[0] = end_slope(h[0], h[1], m[0], m[1]);
    d[n - 1] = end_slope(h[n - 2], h[n - 3], m[n - 2], m[n - 3]);
    return d;
}

std::shared_ptr<const Polar> Polar::read(const std::string& path) {
    // A device or a pipe (/dev/zero, say) is no table: refuse it before reading it.
    std::error_code ec;
    const auto st = std::filesystem::status(path, ec);
    if (!ec && std::filesystem::exists(st) && !std::filesystem::is_regular_file(st) &&
        !std::filesystem::is_directory(st))
        throw InputError(path + ": not a regular file; a polar file is a CSV file");
    return parse(read_text_file(path, "polar file"), path);
}

std::shared_ptr<const Polar> Polar::parse(const std::string& text, const std::string& source) {
    std::vector<double> columns[3];
    std::array<std::size_t, 3> at{};
    std::size_t fields = 0;
    bool have_header = false;
    std::size_t line_no = 0;
    std::vector<std::size_t> lines;  // each row's line in the file
    std::string_view rest(text);
    while (!rest.empty()) {
        const auto nl = rest.find('\n');
        const std::string_view raw = rest.substr(0, nl);
        rest.remove_prefix(nl == std::string_view::npos ? rest.size() : nl + 1);
        ++line_no;
        const std::string_view line = trim(raw);
        if (line.empty() || line.front() == '#') continue;  // blank lines and comments
        const std::string where = source + ": line " + std::to_string(line_no);
        const auto cells = split(line);
        if (!have_header) {
            have_header = true;
            fields = cells.size();
            std::vector<std::string_view> names(cells.begin(), cells.end());
            for (std::size_t c = 0; c < kColumns.size(); ++c) {
                const auto hits = std::count(names.begin(), names.end(), kColumns[c]);
                if (hits > 1)
                    throw InputError(where + ": the column '" + std::string(kColumns[c]) + "' appears " +
                                     std::to_string(hits) + " times in the header");
                if (hits == 0)
                    throw InputError(where + ": the header has no column '" + std::string(kColumns[c]) + "'" +
                                     [&] {
                                         const auto near = close_matches(kColumns[c], names);
                                         return near.empty() ? std::string()
                                                             : "; did you mean " + quoted_alternatives(near) + "?";
                                     }() +
                                     " (a polar file needs the columns alpha_deg, CL and CD)");
                at[c] = static_cast<std::size_t>(std::find(names.begin(), names.end(), kColumns[c]) - names.begin());
            }
            continue;
        }
        if (cells.size() != fields)
            throw InputError(where + ": " + std::to_string(cells.size()) + " fields, but the header has " +
                             std::to_string(fields));
        for (std::size_t c = 0; c < kColumns.size(); ++c) {
            const std::string_view cell = cells[at[c]];
            double v = 0.0;
            const auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
            if (cell.empty() || ec != std::errc() || ptr != cell.data() + cell.size() || !std::isfinite(v))
                throw InputError(where + ": " + std::string(kColumns[c]) + " = '" + std::string(cell) +
                                 "' is not a finite number");
            columns[c].push_back(v);
        }
        lines.push_back(line_no);
    }
    if (!have_header)
        throw InputError(source + ": no header; a polar file starts with the columns alpha_deg, CL and CD");
    return build(columns[0], columns[1], columns[2], source, lines);
}

std::shared_ptr<const Polar> Polar::from_table(const std::vector<double>& alpha_deg, const std::vector<double>& CL,
                                               const std::vector<double>& CD, const std::string& source) {
    return build(alpha_deg, CL, CD, source, {});
}

std::shared_ptr<const Polar> Polar::build(const std::vector<double>& alpha_deg, const std::vector<double>& CL,
                                          const std::vector<double>& CD, const std::string& source,
                                          const std::vector<std::size_t>& lines) {
    const std::size_t n = alpha_deg.size();
    if (CL.size() != n || CD.size() != n)
        throw InputError(source + ": the columns alpha_deg, CL and CD must have the same number of rows");
    if (n < kMinRows)
        throw InputError(source + ": " + std::to_string(n) + (n == 1 ? " row" : " rows") +
                         "; a polar needs at least " + std::to_string(kMinRows));
    for (std::size_t k = 0; k < n; ++k) {
        const std::string row =
            source + (lines.empty() ? ": row " + std::to_string(k + 1) : ": line " + std::to_string(lines[k]));
        if (!std::isfinite(alpha_deg[k]) || !std::isfinite(CL[k]) || !std::isfinite(CD[k]))
            throw InputError(row + ": every value must be a finite number");
        if (std::abs(alpha_deg[k]) > kMaxAbsAlphaDeg)
            throw InputError(row + ": alpha_deg = " + num(alpha_deg[k]) + " is out of range; allowed [-180, 180] deg");
        if (CD[k] < 0.0) throw InputError(row + ": CD = " + num(CD[k]) + " is negative; drag is never below 0");
        if (k > 0 && !(alpha_deg[k] > alpha_deg[k - 1]))
            throw InputError(row + ": alpha_deg = " + num(alpha_deg[k]) +
                             " does not strictly increase (the row before has " + num(alpha_deg[k - 1]) + ")");
    }
    std::shared_ptr<Polar> p(new Polar());
    p->source_ = source;
    p->x_.resize(n);
    for (std::size_t k = 0; k < n; ++k) p->x_[k] = alpha_deg[k] * deg;
    p->cl_.y = CL;
    p->cd_.y = CD;
    p->cl_.d = pchip_slopes(p->x_, CL);
    p->cd_.d = pchip_slopes(p->x_, CD);
    // Evenly spaced (to 1e-9 of the step, as a table written every 0.25 deg is): the
    // interval is found by division; the search in cell() corrects the guess either way.
    const double step = (p->x_.back() - p->x_.front()) / static_cast<double>(n - 1);
    p->uniform_ = true;
    for (std::size_t k = 0; k + 1 < n; ++k)
        if (std::abs((p->x_[k + 1] - p->x_[k]) - step) > 1e-9 * step) p->uniform_ = false;
    p->inv_step_ = 1.0 / step;
    return p;
}

Polar::Pair Polar::at(double alpha_eff) const {
    const Cell c = cell(alpha_eff);
    return {c.value(cl_), c.value(cd_)};
}

Polar::Pair Polar::slopes_at(double alpha_eff) const {
    const Cell c = cell(alpha_eff);
    return {c.slope(cl_), c.slope(cd_)};
}

std::string Polar::range_message(double alpha_eff) const {
    return "alpha_eff = " + num(alpha_eff / deg) + " deg is outside the polar's range [" + num(alpha_min() / deg) +
           ", " + num(alpha_max() / deg) + "] deg (" + source_ + ")";
}

}  // namespace kite
