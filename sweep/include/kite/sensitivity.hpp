// Global sensitivity: first-order and total Sobol' indices of chosen metrics from the
// points of a Saltelli design (design.hpp), evaluated by the sweep engine like any study.
//
// For base rows j = 1..N with outputs f(A_j), f(B_j) and f(AB_ij) (A_j with parameter i
// from B_j), and V the variance of the 2N outputs f(A), f(B):
//   first order  S_i  = mean_j f(B_j) (f(AB_ij) - f(A_j)) / V        (Saltelli et al. 2010)
//   total        ST_i = mean_j (f(A_j) - f(AB_ij))^2 / (2 V)          (Jansen 1999)
// with f(B_j) centred on the mean of the 2N outputs (the same expectation, as
// mean_j (f(AB_ij) - f(A_j)) tends to 0, and a smaller spread when the mean is large
// against the spread of f). Confidence intervals: percentile intervals over bootstrap
// resamples of the base rows.
// A base row in which any of its d + 2 evaluations lacks the metric (a failed point) is
// left out, and counted.
#pragma once

#include "kite/sweep.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>
#include <vector>

namespace kite {

struct IndexEstimate {
    double value = 0.0, low = 0.0, high = 0.0;  // low, high: NaN without bootstrap
};

struct MetricIndices {
    std::string metric;
    std::size_t rows = 0;     // base rows used
    std::size_t dropped = 0;  // base rows left out (a point without the metric)
    double mean = 0.0, variance = 0.0;
    std::vector<IndexEstimate> first, total;  // one per parameter
};

// The indices from the outputs `y` of a Saltelli design over `d` parameters, in its order
// (for each base row: A, AB_1 .. AB_d, B); NaN marks an output that is absent.
MetricIndices sobol_indices(const std::vector<double>& y, std::size_t d, const SensitivitySettings& settings);

// Checks that the study is one `kite sensitivity` takes: one axis, a "saltelli" sample.
void check_sensitivity_study(const Study& s);

struct SensitivityResult {
    std::vector<const ParamInfo*> parameters;
    std::vector<std::pair<double, double>> ranges;
    std::vector<MetricIndices> metrics;
    std::size_t evaluations = 0, failed = 0;
    double seconds = 0.0;
};
// The indices of the study's "sensitivity" metrics from its complete run.
SensitivityResult sensitivity(const Study& s, const SweepRun& run);

// {"kite_version", "study", "design": {"design", "points", "evaluations"}, "settings",
//  "parameters": [{"name", "from", "to"}], "metrics": [{"metric", "rows", "dropped", "mean",
//  "variance", "indices": [{"parameter", "first", "first_low", "first_high", "total",
//  "total_low", "total_high"}]}], "summary": {"evaluations", "failed", "seconds"}}
nlohmann::ordered_json sensitivity_json(const Study& s, const SensitivityResult& r);
// metric,parameter,first,first_low,first_high,total,total_low,total_high
std::string sensitivity_csv(const SensitivityResult& r);

}  // namespace kite
