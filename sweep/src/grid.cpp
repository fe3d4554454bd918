#include "kite/grid.hpp"

#include "kite/version.hpp"

#include <algorithm>
#include <sstream>

namespace kite {

namespace {

using Json = nlohmann::ordered_json;

std::string csv_quote(const std::string& s) {
    std::string out = "\"";
    for (const char c : s) {
        if (c == '"') out += '"';
        out += c;
    }
    return out + "\"";
}

// The metric columns: every metric a successful evaluation reports, in output order, then
// any other metric the points carry (a transient's, say), in the order they first appear.
std::vector<std::string> metric_columns(const std::vector<GridPoint>& points, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> cols(metric_names().begin(), metric_names().end());
    for (const auto& k : extra)
        if (std::find(cols.begin(), cols.end(), k) == cols.end()) cols.push_back(k);
    for (const auto& g : points)
        for (const auto& [k, v] : g.result.at("metrics").items())
            if (std::find(cols.begin(), cols.end(), k) == cols.end()) cols.push_back(k);
    return cols;
}

void csv_header(std::ostream& out, const std::vector<const ParamInfo*>& varying, const std::vector<std::string>& cols) {
    out << "index";
    for (const auto* p : varying) out << ',' << (p ? p->name : kPolarKey);
    out << ",status";
    for (const auto& m : cols) out << ',' << m;
    out << ",message\n";
}

void csv_row(std::ostream& out, const std::vector<const ParamInfo*>& varying, const std::vector<std::string>& cols,
             const GridPoint& g) {
    const Json& r = g.result;
    out << g.index;
    for (const auto* p : varying) {
        out << ',';
        if (p)
            out << value_json(*p, get_user(g.params, *p)).dump();
        else if (g.polar && g.polar->is_string())
            out << csv_quote(g.polar->get<std::string>());
    }
    out << ',' << r.at("status").get<std::string>();
    const Json& m = r.at("metrics");
    for (const auto& name : cols) {
        out << ',';
        if (const auto it = m.find(name); it != m.end()) out << it->dump();
    }
    out << ',' << (r.contains("message") ? csv_quote(r.at("message").get<std::string>()) : "") << '\n';
}

}  // namespace

Json result_json(const PointResult& r) {
    Json j;
    j["status"] = r.status;
    if (!r.message.empty()) j["message"] = r.message;
    j["metrics"] = r.metrics.to_json();
    return j;
}

bool is_success_name(const std::string& status) {
    for (int s = 0; s <= static_cast<int>(Status::non_finite); ++s)
        if (status == status_name(static_cast<Status>(s))) return is_success(static_cast<Status>(s));
    return false;
}

Json grid_json(const Json& study, const std::vector<GridPoint>& points, std::size_t total, double seconds) {
    Json g;
    g["kite_version"] = kVersion;
    g["study"] = study;
    Json list = Json::array();
    std::size_t ok = 0, failed = 0;
    for (const auto& pt : points) {
        Json p;
        p["parameters"] = to_json(pt.params);
        if (pt.polar) p["polar"] = *pt.polar;
        for (const auto& [k, v] : pt.result.items()) p[k] = v;
        (is_success_name(pt.result.at("status").get<std::string>()) ? ok : failed) += 1;
        list.push_back(std::move(p));
    }
    g["points"] = std::move(list);
    Json summary;
    summary["points"] = total;
    summary["converged"] = ok;
    summary["failed"] = failed;
    summary["seconds"] = seconds;
    g["summary"] = std::move(summary);
    return g;
}

std::string grid_csv(const std::vector<const ParamInfo*>& varying, const std::vector<GridPoint>& points) {
    std::ostringstream out;
    const auto cols = metric_columns(points);
    csv_header(out, varying, cols);
    for (const auto& g : points) csv_row(out, varying, cols, g);
    return out.str();
}

std::string grid_csv(const std::vector<const ParamInfo*>& varying, const std::vector<GridPoint>& points,
                     const std::vector<std::string>& extra) {
    std::ostringstream out;
    const auto cols = metric_columns(points, extra);
    csv_header(out, varying, cols);
    for (const auto& g : points) csv_row(out, varying, cols, g);
    return out.str();
}

std::string csv_path(const std::string& output) {
    const std::string ext = ".json";
    if (output.size() > ext.size() && output.compare(output.size() - ext.size(), ext.size(), ext) == 0)
        return output.substr(0, output.size() - ext.size()) + ".csv";
    return output + ".csv";
}

}  // namespace kite
