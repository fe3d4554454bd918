// Annual energy: reading power curves and histograms, the Weibull distribution and its
// partial moments, the carry to the reference height, and the exact integral.
#include "kite/aep.hpp"

#include "kite/io.hpp"
#include "kite/wind.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <sstream>

namespace kite::site {

namespace {

std::string num(double v, int precision = 10) {
    std::ostringstream s;
    s.precision(precision);
    s << v;
    return s.str();
}

[[noreturn]] void fail(const std::string& what) { throw InputError(what); }

// The prefactor x^a e^-x / Gamma(a), in logarithms.
double gamma_prefactor(double a, double x) { return std::exp(a * std::log(x) - x - std::lgamma(a)); }

// P(a, x) by its series, for x < a + 1.
double series_p(double a, double x) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 10000; ++n) {
        term *= x / (a + n);
        sum += term;
        if (std::abs(term) < std::abs(sum) * 1e-17) break;
    }
    return sum * gamma_prefactor(a, x);
}

// Q(a, x) by its continued fraction (modified Lentz), for x >= a + 1.
double fraction_q(double a, double x) {
    constexpr double tiny = 1e-300;
    double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
    for (int i = 1; i < 10000; ++i) {
        const double an = -i * (i - a);
        b += 2.0;
        d = an * d + b;
        if (std::abs(d) < tiny) d = tiny;
        c = b + an / c;
        if (std::abs(c) < tiny) c = tiny;
        d = 1.0 / d;
        const double delta = d * c;
        h *= delta;
        if (std::abs(delta - 1.0) < 1e-16) break;
    }
    return h * gamma_prefactor(a, x);
}

// P(a, x2) - P(a, x1) for x1 <= x2, from whichever of P and Q keeps the digits.
double gamma_p_difference(double a, double x1, double x2) {
    if (x2 < a + 1.0) return gamma_p(a, x2) - gamma_p(a, x1);
    return gamma_q(a, x1) - gamma_q(a, x2);
}

std::vector<std::string> split(const std::string& line, char sep) {
    std::vector<std::string> out;
    std::string cell;
    for (const char c : line) {
        if (c == sep) {
            out.push_back(cell);
            cell.clear();
        } else if (c != '\r') {
            cell += c;
        }
    }
    out.push_back(cell);
    for (auto& s : out) {
        const auto b = s.find_first_not_of(" \t\"");
        const auto e = s.find_last_not_of(" \t\"");
        s = b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
    }
    return out;
}

// A CSV's rows: the header's columns by name, then each data row's numbers in `wanted`'s
// order. Blank lines are skipped. Every problem names the file, the line and the column.
std::vector<std::vector<double>> read_columns(const std::string& text, const std::string& source,
                                              const std::vector<std::string>& wanted) {
    std::istringstream in(text);
    std::string line;
    int lineno = 0;
    std::vector<std::size_t> index;
    std::vector<std::vector<double>> rows;
    while (std::getline(in, line)) {
        ++lineno;
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        const auto cells = split(line, ',');
        if (index.empty()) {
            for (const auto& w : wanted) {
                const auto it = std::find(cells.begin(), cells.end(), w);
                if (it == cells.end()) {
                    std::string all;
                    for (const auto& x : wanted) all += (all.empty() ? "" : ", ") + x;
                    fail(source + ": line " + std::to_string(lineno) + ": no column '" + w + "'; the header must name " +
                         all);
                }
                index.push_back(static_cast<std::size_t>(it - cells.begin()));
            }
            continue;
        }
        std::vector<double> row;
        for (std::size_t k = 0; k < wanted.size(); ++k) {
            const std::string cell = index[k] < cells.size() ? cells[index[k]] : std::string();
            double v = 0.0;
            const auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
            if (cell.empty() || ec != std::errc() || ptr != cell.data() + cell.size() || !std::isfinite(v))
                fail(source + ": line " + std::to_string(lineno) + ": " + wanted[k] + " = '" + cell +
                     "' is not a finite number");
            row.push_back(v);
        }
        rows.push_back(std::move(row));
    }
    if (index.empty()) fail(source + ": empty; expected a header naming the columns and at least one row");
    return rows;
}

void check_curve(const Curve& c) {
    if (c.wind_speed.size() < 2)
        fail(c.source + ": the curve has " + std::to_string(c.wind_speed.size()) +
             " point(s) with power; at least 2 are needed");
    for (std::size_t i = 0; i < c.wind_speed.size(); ++i) {
        if (!(c.wind_speed[i] >= 0.0)) fail(c.source + ": wind speed " + num(c.wind_speed[i]) + " is negative");
        if (!(c.power[i] >= 0.0) || !std::isfinite(c.power[i]))
            fail(c.source + ": the power at " + num(c.wind_speed[i]) + " m/s is " + num(c.power[i]) +
                 "; allowed: a finite number >= 0");
        if (i > 0 && !(c.wind_speed[i] > c.wind_speed[i - 1]))
            fail(c.source + ": the wind speeds do not increase: " + num(c.wind_speed[i]) + " m/s follows " +
                 num(c.wind_speed[i - 1]) + " m/s");
    }
}

}  // namespace

double gamma_p(double a, double x) {
    if (x <= 0.0) return 0.0;
    if (x < a + 1.0) return series_p(a, x);
    return 1.0 - fraction_q(a, x);
}

double gamma_q(double a, double x) {
    if (x <= 0.0) return 1.0;
    if (x < a + 1.0) return 1.0 - series_p(a, x);
    return fraction_q(a, x);
}

Curve curve_from_csv(const std::string& text, const std::string& source) {
    Curve c;
    c.source = source;
    c.power_kind = "as given";
    finalize(c.params, source);
    for (const auto& row : read_columns(text, source, {"wind_speed_mps", "power_W"})) {
        c.wind_speed.push_back(row[0]);
        c.power.push_back(row[1]);
    }
    check_curve(c);
    return c;
}

Curve curve_from_grid(const nlohmann::json& g, const std::string& source) {
    if (!g.is_object() || !g.contains("points") || !g["points"].is_array())
        fail(source + ": not a result grid (no \"points\"); expected the output of kite power-curve or kite sweep, "
                      "or a CSV with the columns wind_speed_mps and power_W");
    const bool optimised = g.contains("power_curve");
    const std::string key = optimised ? "power_electrical_W" : "power_W";
    Curve c;
    c.source = source;
    c.power_kind = optimised ? "electrical" : "mechanical";
    const auto& points = g["points"];
    // Rows: every point's speed; its power when valid, else none (zero inside the curve).
    std::vector<double> speed;
    std::vector<std::optional<double>> power;
    for (std::size_t i = 0; i < points.size(); ++i) {
        const auto& p = points[i];
        const std::string where = source + ": points[" + std::to_string(i) + "]";
        if (!p.is_object() || !p.contains("parameters") || !p["parameters"].is_object() ||
            !p["parameters"].contains("V0") || !p["parameters"]["V0"].is_number())
            fail(where + ": no parameters.V0 (the wind speed)");
        if (i == 0) {
            apply_json(c.params, p["parameters"], where + ".parameters");
            finalize(c.params, where + ".parameters");
        } else {
            for (const char* name : {"z0", "wind_profile", "wind_exponent", "z_rough"})
                if (p["parameters"].contains(name) != points[0]["parameters"].contains(name) ||
                    (p["parameters"].contains(name) && p["parameters"][name] != points[0]["parameters"][name]))
                    fail(where + ": parameters." + name + " differs from points[0]'s; a curve has one wind profile "
                                 "and reference height");
        }
        speed.push_back(p["parameters"]["V0"].get<double>());
        std::optional<double> w;
        const bool valid = p.contains("status") && p["status"].is_string() &&
                           (p["status"] == "converged" || p["status"] == "completed");
        if (valid && p.contains("metrics") && p["metrics"].contains(key) && p["metrics"][key].is_number())
            w = p["metrics"][key].get<double>();
        power.push_back(w);
        if (i > 0 && !(speed[i] > speed[i - 1]))
            fail(where + ": the wind speeds do not increase: V0 = " + num(speed[i]) + " m/s follows " +
                 num(speed[i - 1]) + " m/s");
    }
    std::size_t first = power.size(), last = 0;
    for (std::size_t i = 0; i < power.size(); ++i)
        if (power[i]) {
            first = std::min(first, i);
            last = i;
        }
    for (std::size_t i = first; i <= last && first < power.size(); ++i) {
        c.wind_speed.push_back(speed[i]);
        c.power.push_back(power[i].value_or(0.0));
    }
    check_curve(c);
    return c;
}

Curve read_curve(const std::string& path) {
    const std::string text = read_text_file(path, "power curve");
    const bool csv = path.size() >= 4 && path.compare(path.size() - 4, 4, ".csv") == 0;
    if (csv) return curve_from_csv(text, path);
    return curve_from_grid(parse_json_text(text, path), path);
}

double Distribution::cdf(double v) const {
    if (v <= 0.0) return 0.0;
    if (kind == Kind::weibull) return -std::expm1(-std::pow(v / A, k));
    double F = 0.0;
    for (std::size_t i = 0; i < lower.size(); ++i) {
        if (v >= upper[i])
            F += frequency[i];
        else if (v > lower[i])
            F += frequency[i] * (v - lower[i]) / (upper[i] - lower[i]);
    }
    return F;
}

double Distribution::probability(double a, double b) const {
    if (kind == Kind::weibull) {
        // exp(-x1) - exp(-x2), without the cancellation of F(b) - F(a) in the tail.
        const double x1 = a > 0.0 ? std::pow(a / A, k) : 0.0, x2 = std::pow(b / A, k);
        return std::exp(-x1) * -std::expm1(x1 - x2);
    }
    return cdf(b) - cdf(a);
}

double Distribution::first_moment(double a, double b) const {
    if (kind == Kind::weibull) {
        // v f(v) dv = A x^(1/k) e^-x dx with x = (v/A)^k: A Gamma(1 + 1/k) (P(1 + 1/k, x)).
        const double s = 1.0 + 1.0 / k;
        const double x1 = a > 0.0 ? std::pow(a / A, k) : 0.0, x2 = std::pow(b / A, k);
        return A * std::tgamma(s) * gamma_p_difference(s, x1, x2);
    }
    double m = 0.0;
    for (std::size_t i = 0; i < lower.size(); ++i) {
        const double lo = std::max(a, lower[i]), hi = std::min(b, upper[i]);
        if (hi > lo) m += frequency[i] / (upper[i] - lower[i]) * 0.5 * (hi * hi - lo * lo);
    }
    return m;
}

Distribution Distribution::scaled(double c) const {
    Distribution d = *this;
    d.A *= c;
    for (auto& v : d.lower) v *= c;
    for (auto& v : d.upper) v *= c;
    return d;
}

double Distribution::mean() const {
    if (kind == Kind::weibull) return A * std::tgamma(1.0 + 1.0 / k);
    return first_moment(0.0, upper.empty() ? 0.0 : upper.back());
}

Distribution weibull(double k, double A, const std::string& what) {
    if (!(k > 0.0) || !std::isfinite(k)) fail(what + ": k = " + num(k) + "; allowed: k > 0 (the shape)");
    if (!(k <= 100.0)) fail(what + ": k = " + num(k) + "; allowed: k <= 100 (the shape)");
    if (!(A > 0.0) || !std::isfinite(A)) fail(what + ": A = " + num(A) + "; allowed: A > 0 m/s (the scale)");
    Distribution d;
    d.kind = Distribution::Kind::weibull;
    d.k = k;
    d.A = A;
    return d;
}

Distribution weibull_mean(double k, double mean, const std::string& what) {
    if (!(mean > 0.0) || !std::isfinite(mean)) fail(what + ": mean = " + num(mean) + "; allowed: mean > 0 m/s");
    (void)weibull(k, 1.0, what);  // checks k
    return weibull(k, mean / std::tgamma(1.0 + 1.0 / k), what);
}

Distribution rayleigh(double mean, const std::string& what) { return weibull_mean(2.0, mean, what); }

namespace {

// "a=1,b=2" into its keys; each key once, each value a finite number.
std::vector<std::pair<std::string, double>> key_values(const std::string& spec, const std::string& what,
                                                       const std::string& usage) {
    std::vector<std::pair<std::string, double>> out;
    for (const auto& item : split(spec, ',')) {
        const auto eq = item.find('=');
        if (eq == std::string::npos) fail(what + ": '" + item + "' is not KEY=VALUE; expected " + usage);
        const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
        double v = 0.0;
        const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), v);
        if (value.empty() || ec != std::errc() || ptr != value.data() + value.size() || !std::isfinite(v))
            fail(what + ": " + key + " = '" + value + "' is not a finite number; expected " + usage);
        for (const auto& [k, _] : out)
            if (k == key) fail(what + ": " + key + " is given twice; expected " + usage);
        out.emplace_back(key, v);
    }
    return out;
}

}  // namespace

Distribution parse_weibull(const std::string& spec) {
    const std::string what = "--weibull " + spec, usage = "k=K,A=A or k=K,mean=M";
    std::optional<double> k, A, mean;
    for (const auto& [key, v] : key_values(spec, what, usage)) {
        if (key == "k")
            k = v;
        else if (key == "A")
            A = v;
        else if (key == "mean")
            mean = v;
        else
            fail(what + ": " + unknown_name_message("key", key, {}, "allowed: k, A, mean"));
    }
    if (!k || (A.has_value() == mean.has_value())) fail(what + ": expected " + usage);
    Distribution d = A ? weibull(*k, *A, what) : weibull_mean(*k, *mean, what);
    d.description = "weibull " + spec;
    return d;
}

Distribution parse_rayleigh(const std::string& spec) {
    const std::string what = "--rayleigh " + spec, usage = "mean=M";
    std::optional<double> mean;
    for (const auto& [key, v] : key_values(spec, what, usage)) {
        if (key != "mean") fail(what + ": " + unknown_name_message("key", key, {}, "allowed: mean"));
        mean = v;
    }
    if (!mean) fail(what + ": expected " + usage);
    Distribution d = rayleigh(*mean, what);
    d.description = "rayleigh " + spec;
    return d;
}

Distribution histogram_from_csv(const std::string& text, const std::string& source) {
    Distribution d;
    d.kind = Distribution::Kind::histogram;
    d.description = "histogram " + source;
    double total = 0.0;
    const auto rows = read_columns(text, source, {"lower_mps", "upper_mps", "frequency"});
    if (rows.empty()) fail(source + ": the histogram is empty; expected at least one row lower_mps,upper_mps,frequency");
    for (std::size_t i = 0; i < rows.size(); ++i) {
        const double lo = rows[i][0], hi = rows[i][1], f = rows[i][2];
        const std::string where = source + ": row " + std::to_string(i + 1);
        if (!(lo >= 0.0)) fail(where + ": lower_mps = " + num(lo) + "; allowed: >= 0");
        if (!(hi > lo)) fail(where + ": upper_mps = " + num(hi) + " must be above lower_mps = " + num(lo));
        if (i > 0 && lo < d.upper.back())
            fail(where + ": the bin starts at " + num(lo) + " m/s, inside the previous bin (which ends at " +
                 num(d.upper.back()) + " m/s); the bins must increase without overlapping");
        if (!(f >= 0.0)) fail(where + ": frequency = " + num(f) + " is negative; allowed: >= 0");
        d.lower.push_back(lo);
        d.upper.push_back(hi);
        d.frequency.push_back(f);
        total += f;
    }
    if (!(total > 0.0)) fail(source + ": every frequency is 0; the histogram is empty");
    for (auto& f : d.frequency) f /= total;
    return d;
}

double carry_factor(const Params& p, double height) {
    const double at_height = wind_factor(p, height);
    if (!(at_height > 0.0))
        fail("--height " + num(height) + ": the curve's wind profile has no wind there (at or below the ground, or for "
             "the log law at or below z_rough = " + num(p.z_rough) + " m); allowed: a height where it blows");
    return wind_factor(p, p.z0) / at_height;
}

Aep annual_energy(const Curve& c, const Distribution& d, std::optional<double> rated) {
    Aep out;
    double energy_Wh = 0.0;
    for (std::size_t i = 0; i + 1 < c.wind_speed.size(); ++i) {
        const double v1 = c.wind_speed[i], v2 = c.wind_speed[i + 1];
        const double slope = (c.power[i + 1] - c.power[i]) / (v2 - v1);
        // The integral of (P1 + slope (v - v1)) f(v) over [v1, v2], per hour of the year.
        const double mean_W = (c.power[i] - slope * v1) * d.probability(v1, v2) + slope * d.first_moment(v1, v2);
        AepBin b;
        b.from = v1;
        b.to = v2;
        b.hours = kHoursPerYear * d.probability(v1, v2);
        b.energy_MWh = kHoursPerYear * mean_W * 1e-6;
        energy_Wh += kHoursPerYear * mean_W;
        out.bins.push_back(b);
    }
    out.hours_below = kHoursPerYear * d.cdf(c.wind_speed.front());
    out.hours_above = kHoursPerYear * (1.0 - d.cdf(c.wind_speed.back()));
    out.aep_MWh = energy_Wh * 1e-6;
    out.mean_power_W = energy_Wh / kHoursPerYear;
    out.rated_given = rated.has_value();
    out.rated_power_W = rated ? *rated : *std::max_element(c.power.begin(), c.power.end());
    out.capacity_factor = out.rated_power_W > 0.0 ? out.mean_power_W / out.rated_power_W : 0.0;
    return out;
}

}  // namespace kite::site
