#include "kite/sensitivity.hpp"

#include "kite/design.hpp"
#include "kite/version.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace kite {

namespace {

using Json = nlohmann::ordered_json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The base rows' outputs: fa[j], fb[j], fab[i][j].
struct Rows {
    std::vector<double> fa, fb;
    std::vector<std::vector<double>> fab;
};

// Both indices of every parameter from the rows `pick` (a bootstrap resample or all).
void estimate(const Rows& r, const std::vector<std::size_t>& pick, std::vector<double>& first,
              std::vector<double>& total) {
    const std::size_t d = r.fab.size();
    const auto n = static_cast<double>(pick.size());
    double mean = 0.0;
    for (const auto j : pick) mean += r.fa[j] + r.fb[j];
    mean /= 2.0 * n;
    double var = 0.0;
    for (const auto j : pick) var += (r.fa[j] - mean) * (r.fa[j] - mean) + (r.fb[j] - mean) * (r.fb[j] - mean);
    var /= 2.0 * n;
    first.assign(d, kNaN);
    total.assign(d, kNaN);
    if (!(var > 0.0)) return;
    for (std::size_t i = 0; i < d; ++i) {
        double s = 0.0, t = 0.0;
        for (const auto j : pick) {
            // Centred outputs: the same expectation, without the spread a large mean adds.
            s += (r.fb[j] - mean) * (r.fab[i][j] - r.fa[j]);
            t += (r.fa[j] - r.fab[i][j]) * (r.fa[j] - r.fab[i][j]);
        }
        first[i] = s / n / var;
        total[i] = t / n / (2.0 * var);
    }
}

// The q-quantile of sorted values, interpolated linearly between order statistics.
double quantile(const std::vector<double>& sorted, double q) {
    if (sorted.empty()) return kNaN;
    const double at = q * static_cast<double>(sorted.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(at));
    const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
    return sorted[lo] + (sorted[hi] - sorted[lo]) * (at - static_cast<double>(lo));
}

Json number_or_null(double v) { return std::isfinite(v) ? Json(v) : Json(); }

}  // namespace

MetricIndices sobol_indices(const std::vector<double>& y, std::size_t d, const SensitivitySettings& settings) {
    MetricIndices out;
    const std::size_t stride = d + 2, n = y.size() / stride;
    Rows r;
    r.fab.assign(d, {});
    for (std::size_t j = 0; j < n; ++j) {
        const double* row = y.data() + j * stride;
        if (!std::all_of(row, row + stride, [](double v) { return std::isfinite(v); })) {
            ++out.dropped;
            continue;
        }
        r.fa.push_back(row[0]);
        for (std::size_t i = 0; i < d; ++i) r.fab[i].push_back(row[1 + i]);
        r.fb.push_back(row[d + 1]);
    }
    out.rows = r.fa.size();
    std::vector<std::size_t> all(out.rows);
    for (std::size_t j = 0; j < out.rows; ++j) all[j] = j;
    out.first.assign(d, {kNaN, kNaN, kNaN});
    out.total.assign(d, {kNaN, kNaN, kNaN});
    if (out.rows < 2) return out;
    double sum = 0.0, sq = 0.0;
    for (std::size_t j = 0; j < out.rows; ++j) sum += r.fa[j] + r.fb[j];
    out.mean = sum / (2.0 * static_cast<double>(out.rows));
    for (std::size_t j = 0; j < out.rows; ++j)
        sq += (r.fa[j] - out.mean) * (r.fa[j] - out.mean) + (r.fb[j] - out.mean) * (r.fb[j] - out.mean);
    out.variance = sq / (2.0 * static_cast<double>(out.rows));

    std::vector<double> first, total;
    estimate(r, all, first, total);
    for (std::size_t i = 0; i < d; ++i) {
        out.first[i].value = first[i];
        out.total[i].value = total[i];
    }
    if (settings.bootstrap == 0) return out;
    std::vector<std::vector<double>> bf(d), bt(d);
    PortableRandom rng(settings.seed);
    std::vector<std::size_t> pick(out.rows);
    for (std::size_t b = 0; b < settings.bootstrap; ++b) {
        for (auto& p : pick) p = rng.below(out.rows);
        estimate(r, pick, first, total);
        for (std::size_t i = 0; i < d; ++i) {
            if (std::isfinite(first[i])) bf[i].push_back(first[i]);
            if (std::isfinite(total[i])) bt[i].push_back(total[i]);
        }
    }
    const double tail = (1.0 - settings.confidence) / 2.0;
    for (std::size_t i = 0; i < d; ++i) {
        std::sort(bf[i].begin(), bf[i].end());
        std::sort(bt[i].begin(), bt[i].end());
        out.first[i].low = quantile(bf[i], tail);
        out.first[i].high = quantile(bf[i], 1.0 - tail);
        out.total[i].low = quantile(bt[i], tail);
        out.total[i].high = quantile(bt[i], 1.0 - tail);
    }
    return out;
}

void check_sensitivity_study(const Study& s) {
    if (s.groups.size() != 1 || s.groups.front().design != Design::saltelli)
        throw InputError(s.source + ": axes: a sensitivity study has one axis, a sample with \"design\": "
                         "\"saltelli\" (docs/formats.md, Sensitivity studies)");
}

SensitivityResult sensitivity(const Study& s, const SweepRun& run) {
    check_sensitivity_study(s);
    const AxisGroup& g = s.groups.front();
    SensitivityResult out;
    for (const auto& a : g.axes) out.parameters.push_back(a.param);
    out.ranges = g.ranges;
    out.evaluations = run.results.size();
    out.seconds = run.seconds;
    for (const auto& r : run.results)
        if (r.is_null() || !is_success_name(r.at("status").get<std::string>())) ++out.failed;
    for (const auto& metric : s.sensitivity.metrics) {
        std::vector<double> y(run.results.size(), kNaN);
        for (std::size_t i = 0; i < y.size(); ++i) {
            const Json& r = run.results[i];
            if (r.is_null() || !is_success_name(r.at("status").get<std::string>())) continue;
            const Json& m = r.at("metrics");
            if (const auto it = m.find(metric); it != m.end() && it->is_number()) y[i] = it->get<double>();
        }
        MetricIndices mi = sobol_indices(y, g.axes.size(), s.sensitivity);
        mi.metric = metric;
        out.metrics.push_back(std::move(mi));
    }
    return out;
}

Json sensitivity_json(const Study& s, const SensitivityResult& r) {
    const AxisGroup& g = s.groups.front();
    Json j;
    j["kite_version"] = kVersion;
    j["study"] = s.json;
    Json design;
    design["design"] = std::string(design_name(*g.design));
    design["points"] = g.sample_points;
    design["evaluations"] = r.evaluations;
    j["design"] = design;
    Json settings;
    settings["bootstrap"] = s.sensitivity.bootstrap;
    settings["confidence"] = s.sensitivity.confidence;
    settings["seed"] = s.sensitivity.seed;
    settings["first_order"] = "Saltelli 2010";
    settings["total"] = "Jansen 1999";
    j["settings"] = settings;
    Json params = Json::array();
    for (std::size_t k = 0; k < r.parameters.size(); ++k) {
        Json p;
        p["name"] = std::string(r.parameters[k]->name);
        p["from"] = r.ranges[k].first;
        p["to"] = r.ranges[k].second;
        params.push_back(p);
    }
    j["parameters"] = params;
    Json metrics = Json::array();
    for (const auto& m : r.metrics) {
        Json jm;
        jm["metric"] = m.metric;
        jm["rows"] = m.rows;
        jm["dropped"] = m.dropped;
        jm["mean"] = number_or_null(m.mean);
        jm["variance"] = number_or_null(m.variance);
        Json list = Json::array();
        for (std::size_t k = 0; k < r.parameters.size(); ++k) {
            Json e;
            e["parameter"] = std::string(r.parameters[k]->name);
            e["first"] = number_or_null(m.first[k].value);
            e["first_low"] = number_or_null(m.first[k].low);
            e["first_high"] = number_or_null(m.first[k].high);
            e["total"] = number_or_null(m.total[k].value);
            e["total_low"] = number_or_null(m.total[k].low);
            e["total_high"] = number_or_null(m.total[k].high);
            list.push_back(e);
        }
        jm["indices"] = list;
        metrics.push_back(jm);
    }
    j["metrics"] = metrics;
    Json summary;
    summary["evaluations"] = r.evaluations;
    summary["failed"] = r.failed;
    summary["seconds"] = r.seconds;
    j["summary"] = summary;
    return j;
}

std::string sensitivity_csv(const SensitivityResult& r) {
    std::ostringstream out;
    out << "metric,parameter,first,first_low,first_high,total,total_low,total_high\n";
    const auto cell = [](double v) { return std::isfinite(v) ? Json(v).dump() : std::string(); };
    for (const auto& m : r.metrics)
        for (std::size_t k = 0; k < r.parameters.size(); ++k)
            out << m.metric << ',' << r.parameters[k]->name << ',' << cell(m.first[k].value) << ','
                << cell(m.first[k].low) << ',' << cell(m.first[k].high) << ',' << cell(m.total[k].value) << ','
                << cell(m.total[k].low) << ',' << cell(m.total[k].high) << '\n';
    return out.str();
}

}  // namespace kite
