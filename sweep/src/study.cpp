#include "kite/study.hpp"

#include "kite/io.hpp"
#include "kite/reader.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

namespace kite {

namespace {

using Json = nlohmann::ordered_json;
using reader::Where;

std::string num(double v) {
    std::ostringstream s;
    s.precision(10);
    s << v;
    return s.str();
}

std::vector<double> axis_values(const Json& vals, const Where& wv, const ParamInfo& info) {
    if (!vals.is_array()) wv.fail("expected a list of numbers, got " + std::string(vals.type_name()));
    if (vals.empty()) wv.fail("the axis is empty; give at least one value");
    std::vector<double> out;
    for (std::size_t i = 0; i < vals.size(); ++i) out.push_back(reader::parameter_value(vals[i], wv.at(i), info));
    return out;
}

std::vector<double> range_values(const Json& r, const Where& wr, const ParamInfo& info) {
    reader::object(r, wr, "{\"from\": number, \"to\": number, \"count\": whole number}");
    reader::only_keys(r, wr, {"from", "to", "count"});
    const double from = reader::number(reader::require(r, wr, "from", "a number"), wr.at("from"));
    const double to = reader::number(reader::require(r, wr, "to", "a number"), wr.at("to"));
    const Json& jc = reader::require(r, wr, "count", "a whole number of values");
    const double count = reader::number(jc, wr.at("count"), "a whole number of values");
    if (count != std::floor(count) || count < 1)
        wr.at("count").fail("expected a whole number of values, at least 1; got " + num(count));
    if (count > static_cast<double>(kMaxStudyPoints))
        wr.at("count").fail("at most " + std::to_string(kMaxStudyPoints) + " values");
    if (count == 1 && from != to) wr.fail("count 1 needs from == to; use count >= 2 for a range");
    // Ends are in range iff every value is (linear): checking both names the bad end.
    reader::parameter_value(r.at("from"), wr.at("from"), info);
    reader::parameter_value(r.at("to"), wr.at("to"), info);
    const auto n = static_cast<std::size_t>(count);
    std::vector<double> out;
    for (std::size_t i = 0; i < n; ++i)  // linear, with both ends exact
        out.push_back(i + 1 == n ? to : from + (to - from) * static_cast<double>(i) / static_cast<double>(n - 1));
    return out;
}

// {"parameter": "polar", "values": [FILE or null, ...]}: each file read and checked now,
// relative to the study file's directory.
Axis polar_axis(const Json& j, const Where& w) {
    if (j.contains("range"))
        w.at("range").fail("polar takes polar files, not numbers, so it has no range; give \"values\": "
                           "[FILE, ...] (null: the built-in laws, Eqs. 5-6)");
    const Where wv = w.at("values");
    const Json& vals = reader::require(j, w, "values", "a list of polar files (paths, or null for Eqs. 5-6)");
    if (!vals.is_array())
        wv.fail("expected a list of polar files (paths, or null for Eqs. 5-6), got " + std::string(vals.type_name()));
    if (vals.empty()) wv.fail("the axis is empty; give at least one polar file (or null for Eqs. 5-6)");
    const std::string dir = std::filesystem::path(w.source()).parent_path().string();
    Axis a;
    for (std::size_t i = 0; i < vals.size(); ++i) {
        const Json& v = vals[i];
        if (!v.is_string() && !v.is_null())
            wv.at(i).fail("expected a polar file's path (a string) or null (the built-in laws, Eqs. 5-6), got " +
                          std::string(v.type_name()) + " " + reader::shown(v));
        for (std::size_t k = 0; k < i; ++k)
            if (vals[k] == v)
                wv.at(i).fail(reader::shown(v) + " is values[" + std::to_string(k) + "] already; list each polar once");
        Params scratch;
        if (v.is_string()) {
            if (v.get<std::string>().empty()) wv.at(i).fail("expected a polar file's path, got an empty string");
            set_polar(scratch, v.get<std::string>(), wv.at(i).text(), dir);
        }
        a.values.push_back(static_cast<double>(i));
        a.labels.push_back(v);
        a.polars.push_back(scratch.polar);
    }
    return a;
}

Axis parse_axis(const Json& j, const Where& w) {
    reader::object(j, w, "an axis {\"parameter\": NAME, \"values\": [...]} or "
                         "{\"parameter\": NAME, \"range\": {\"from\", \"to\", \"count\"}}");
    reader::only_keys(j, w, {"parameter", "values", "range"});
    if (const auto it = j.find("parameter"); it != j.end() && *it == kPolarKey) return polar_axis(j, w);
    Axis a;
    a.param = &reader::parameter(reader::require(j, w, "parameter", "a parameter name"), w.at("parameter"));
    const bool has_values = j.contains("values"), has_range = j.contains("range");
    if (has_values == has_range) w.fail("give exactly one of \"values\" (a list) or \"range\" ({from, to, count})");
    a.values = has_values ? axis_values(j.at("values"), w.at("values"), *a.param)
                          : range_values(j.at("range"), w.at("range"), *a.param);
    return a;
}

// Axis and link parameters, each varied once only.
class Claims {
public:
    void claim(const Axis& a, const Where& w) { claim(a.name(), w); }
    void claim(const ParamInfo* p, const Where& w) { claim(p->name, w); }

private:
    void claim(std::string_view name, const Where& w) {
        if (std::find(seen_.begin(), seen_.end(), name) != seen_.end())
            w.fail("parameter " + std::string(name) + " is already varied by another axis or link");
        seen_.push_back(name);
    }
    std::vector<std::string_view> seen_;
};

// {"parameter": NAME, "from": a, "to": b}: a sampled parameter's range.
Axis sample_parameter(const Json& j, const Where& w) {
    reader::object(j, w, "{\"parameter\": NAME, \"from\": number, \"to\": number}");
    reader::only_keys(j, w, {"parameter", "from", "to"});
    if (const auto it = j.find("parameter"); it != j.end() && *it == kPolarKey)
        w.at("parameter").fail("polar takes polar files, not numbers, so it cannot be sampled; give it an axis of "
                               "its own, {\"parameter\": \"polar\", \"values\": [FILE, ...]}, beside the sample");
    Axis a;
    a.param = &reader::parameter(reader::require(j, w, "parameter", "a parameter name"), w.at("parameter"));
    if (a.param->kind == Kind::integer)
        w.at("parameter").fail(std::string(a.param->name) + " takes whole numbers; vary it with a \"values\" axis");
    const double from = reader::parameter_value(reader::require(j, w, "from", "a number"), w.at("from"), *a.param);
    const double to = reader::parameter_value(reader::require(j, w, "to", "a number"), w.at("to"), *a.param);
    if (!(from < to)) w.at("to").fail("expected a number above from = " + num(from) + ", got " + num(to));
    a.values = {from, to};  // the range; sample_group() replaces it by the drawn values
    return a;
}

AxisGroup sample_group(const Json& j, const Where& w, Claims& claims) {
    reader::only_keys(j, w, {"sample"});
    const Where ws = w.at("sample");
    const Json& sj = reader::object(j.at("sample"), ws,
                                    "a sample {\"design\", \"points\", \"seed\"?, \"scramble\"?, \"parameters\"}");
    reader::only_keys(sj, ws, {"design", "points", "seed", "scramble", "parameters"});
    AxisGroup g;
    const std::string name =
        reader::choice(reader::require(sj, ws, "design", "one of " + reader::join(design_names())),
                       ws.at("design"), design_names(), "design");
    g.design = *parse_design(name);
    g.sample_points = static_cast<std::size_t>(reader::integer_in(
        reader::require(sj, ws, "points", "a whole number of points"), ws.at("points"), 1,
        static_cast<long long>(kMaxStudyPoints)));
    const std::uint64_t seed =
        sj.contains("seed") ? static_cast<std::uint64_t>(reader::integer_in(sj.at("seed"), ws.at("seed"), 0,
                                                                            (1LL << 53)))
                            : 1;
    bool scramble = false;
    if (sj.contains("scramble")) {
        if (*g.design == Design::latin_hypercube)
            ws.at("scramble").fail("a Latin hypercube is not scrambled; \"scramble\" is for sobol and saltelli");
        scramble = reader::boolean(sj.at("scramble"), ws.at("scramble"));
    }
    const Where wp = ws.at("parameters");
    const Json& params = reader::require(sj, ws, "parameters", "a list of {\"parameter\", \"from\", \"to\"}");
    if (!params.is_array() || params.empty())
        wp.fail("expected a non-empty list of {\"parameter\", \"from\", \"to\"}");
    const std::size_t dims = params.size() * (*g.design == Design::saltelli ? 2 : 1);
    if (*g.design != Design::latin_hypercube && dims > max_sobol_dimension())
        wp.fail("at most " + std::to_string(max_sobol_dimension()) + " dimensions for Sobol' points; " +
                std::to_string(dims) + " asked");
    const std::size_t d = params.size();
    if (design_size(*g.design, g.sample_points, d) > kMaxStudyPoints)
        ws.at("points").fail("the sample would have more than " + std::to_string(kMaxStudyPoints) + " points");
    constexpr std::size_t kMaxSampleValues = std::size_t{1} << 24;  // 128 MB of doubles
    if (design_size(*g.design, g.sample_points, d) * d > kMaxSampleValues)
        ws.at("points").fail("the sample would hold more than " + std::to_string(kMaxSampleValues) +
                             " values (points x parameters)");
    for (std::size_t k = 0; k < d; ++k) {
        g.axes.push_back(sample_parameter(params[k], wp.at(k)));
        claims.claim(g.axes.back(), wp.at(k).at("parameter"));
    }
    const UnitPoints u = design_points(*g.design, g.sample_points, d, scramble, seed);
    for (std::size_t k = 0; k < d; ++k) {
        Axis& a = g.axes[k];
        const double from = a.values[0], to = a.values[1];
        g.ranges.emplace_back(from, to);
        a.values.clear();
        for (const auto& row : u) a.values.push_back(from + (to - from) * row[k]);
    }
    return g;
}

AxisGroup parse_group(const Json& j, const Where& w, Claims& claims) {
    AxisGroup g;
    if (j.is_object() && j.contains("sample")) return sample_group(j, w, claims);
    if (!(j.is_object() && j.contains("zip"))) {
        g.axes.push_back(parse_axis(j, w));
        claims.claim(g.axes.back(), w.at("parameter"));
        return g;
    }
    reader::only_keys(j, w, {"zip"});
    const Where wz = w.at("zip");
    const Json& zip = j.at("zip");
    if (!zip.is_array() || zip.empty()) wz.fail("expected a non-empty list of axes that advance together");
    for (std::size_t k = 0; k < zip.size(); ++k) {
        g.axes.push_back(parse_axis(zip[k], wz.at(k)));
        claims.claim(g.axes.back(), wz.at(k).at("parameter"));
        if (g.axes.back().values.size() != g.axes.front().values.size())
            wz.at(k).fail("zipped axes must have the same length: " + std::to_string(g.axes.back().values.size()) +
                          " values here, " + std::to_string(g.axes.front().values.size()) + " in zip[0]");
    }
    return g;
}

void parse_axes(Study& s, const Json& j, const Where& top, Claims& claims) {
    const Where wa = top.at("axes");
    const Json& axes = reader::require(j, top, "axes", "a list of axes");
    if (!axes.is_array()) wa.fail("expected a list of axes, got " + std::string(axes.type_name()));
    if (axes.empty()) wa.fail("give at least one axis");
    std::size_t total = 1;
    for (std::size_t i = 0; i < axes.size(); ++i) {
        s.groups.push_back(parse_group(axes[i], wa.at(i), claims));
        total *= s.groups.back().size();
        if (total > kMaxStudyPoints)
            wa.at(i).fail("the study would have more than " + std::to_string(kMaxStudyPoints) + " points");
    }
}

Link parse_link(const Study& s, const Json& l, const Where& w, Claims& claims) {
    reader::object(l, w, "a link {\"parameter\": NAME, \"proportional_to\": NAME, \"factor\": number}");
    reader::only_keys(l, w, {"parameter", "proportional_to", "factor"});
    Link link;
    link.param = &reader::parameter(reader::require(l, w, "parameter", "a parameter name"), w.at("parameter"));
    link.source =
        &reader::parameter(reader::require(l, w, "proportional_to", "a parameter name"), w.at("proportional_to"));
    if (link.source == link.param) w.fail("a parameter cannot be linked to itself");
    claims.claim(link.param, w.at("parameter"));
    if (l.contains("factor")) {
        link.factor = reader::number(l.at("factor"), w.at("factor"));
        return link;
    }
    // Keep the base ratio: the linked parameter scales with its source.
    const double src = get_user(s.base, *link.source);
    if (src == 0.0)
        w.fail("no \"factor\" and the base value of " + std::string(link.source->name) +
               " is 0, so the base ratio is undefined; give a factor");
    link.factor = get_user(s.base, *link.param) / src;
    return link;
}

void parse_links(Study& s, const Json& j, const Where& top, Claims& claims) {
    if (!j.contains("links")) return;
    const Where wl = top.at("links");
    const Json& links = j.at("links");
    if (!links.is_array()) wl.fail("expected a list of links {\"parameter\", \"proportional_to\", \"factor\"}");
    for (std::size_t i = 0; i < links.size(); ++i) s.links.push_back(parse_link(s, links[i], wl.at(i), claims));
}

void parse_sensitivity(Study& s, const Json& j, const Where& top) {
    if (!j.contains("sensitivity")) return;
    const Where w = top.at("sensitivity");
    const Json& o = reader::object(j.at("sensitivity"), w,
                                   "{\"metrics\": [NAME, ...], \"bootstrap\"?, \"confidence\"?, \"seed\"?}");
    reader::only_keys(o, w, {"metrics", "bootstrap", "confidence", "seed"});
    if (o.contains("metrics")) {
        const Json& m = o.at("metrics");
        const Where wm = w.at("metrics");
        if (!m.is_array() || m.empty()) wm.fail("expected a non-empty list of metric names");
        std::vector<std::string> names;
        for (const auto n : metric_names()) names.emplace_back(n);
        for (const auto n : tether_metric_names()) names.emplace_back(n);
        s.sensitivity.metrics.clear();
        for (std::size_t k = 0; k < m.size(); ++k)
            s.sensitivity.metrics.push_back(reader::choice(m[k], wm.at(k), names, "metric"));
    }
    if (o.contains("bootstrap"))
        s.sensitivity.bootstrap = static_cast<std::size_t>(reader::integer_in(o.at("bootstrap"), w.at("bootstrap"), 0, 100000));
    if (o.contains("confidence"))
        s.sensitivity.confidence = reader::number_in(o.at("confidence"), w.at("confidence"), 0.0, 0.999, true);
    if (o.contains("seed"))
        s.sensitivity.seed = static_cast<std::uint64_t>(reader::integer_in(o.at("seed"), w.at("seed"), 0, (1LL << 53)));
}

std::string study_name(const Json& j, const Where& top) {
    const std::string name = reader::text(reader::require(j, top, "name", "a name (a string)"), top.at("name"));
    // The name becomes the default output file name: keep it to a safe file name.
    if (name.empty() || name.front() == '.' ||
        name.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_.-") != std::string::npos)
        top.at("name").fail("'" + name + "' is not a valid name; use letters, digits, '_', '-' and '.', "
                            "not starting with '.'");
    return name;
}

}  // namespace

double linked_value(double factor, double source) {
    // The product as a person reads it: 2.2 x 25 is 55.00000000000001 in binary, but 55 to
    // any precision a study is written with. When the product's 15-significant-digit
    // decimal rounding, read back, lies within 4 ulp of the product (relative 2^-50), that
    // rounding is taken; otherwise (a product that needs all 17 digits) the product is.
    const double x = factor * source;
    if (!std::isfinite(x) || x == 0.0) return x;
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.15g", x);
    const double y = std::strtod(buf, nullptr);
    return std::abs(y - x) <= 0x1.0p-50 * std::abs(x) ? y : x;
}

std::size_t Study::size() const {
    std::size_t n = 1;
    for (const auto& g : groups) n *= g.size();
    return n;
}

std::size_t Study::chain_length() const {
    // The paper method always starts from rest (its procedure), so a seed has no use there.
    if (!warm_start || method == Method::paper || groups.empty()) return 1;
    // Consecutive points of a sampled axis are far apart: a warm start would not help.
    if (groups.back().design) return 1;
    // Neither are the orbits of different polars: an axis of files is not a line to
    // extrapolate along.
    for (const auto& a : groups.back().axes)
        if (a.is_polar()) return 1;
    return std::min(kWarmChain, groups.back().size());
}

std::vector<const ParamInfo*> Study::varying() const {
    std::vector<const ParamInfo*> out;
    for (const auto* p : columns())
        if (p) out.push_back(p);
    return out;
}

std::vector<const ParamInfo*> Study::columns() const {
    std::vector<const ParamInfo*> out;
    for (const auto& g : groups)
        for (const auto& a : g.axes) out.push_back(a.param);
    for (const auto& l : links) out.push_back(l.param);
    return out;
}

const Axis* Study::polar_axis() const {
    for (const auto& g : groups)
        for (const auto& a : g.axes)
            if (a.is_polar()) return &a;
    return nullptr;
}

std::vector<std::size_t> Study::position(std::size_t i) const {
    std::vector<std::size_t> idx(groups.size(), 0);
    for (std::size_t g = groups.size(); g-- > 0;) {
        idx[g] = i % groups[g].size();
        i /= groups[g].size();
    }
    return idx;
}

Json Study::polar_label(std::size_t i) const {
    const auto idx = position(i);
    for (std::size_t g = 0; g < groups.size(); ++g)
        for (const auto& a : groups[g].axes)
            if (a.is_polar()) return a.labels[idx[g]];
    return Json();
}

Study parse_study(const Json& j, const std::string& source) {
    const Where top{source};
    reader::object(j, top, "a study: a JSON object with \"name\", \"axes\" and optional \"description\", "
                           "\"method\", \"warm_start\", \"base\", \"links\", \"sensitivity\"");
    reader::only_keys(j, top, {"name", "description", "method", "warm_start", "base", "axes", "links", "sensitivity"});
    Study s;
    s.json = j;
    s.source = source;
    s.name = study_name(j, top);
    if (j.contains("description")) s.description = reader::text(j.at("description"), top.at("description"));
    s.method = reader::method(j, top);
    if (j.contains("warm_start")) s.warm_start = reader::boolean(j.at("warm_start"), top.at("warm_start"));
    if (j.contains("base")) reader::apply_parameters(s.base, j.at("base"), top.at("base"));
    Claims claims;
    parse_axes(s, j, top, claims);
    parse_links(s, j, top, claims);
    parse_sensitivity(s, j, top);
    return s;
}

Study load_study(const std::string& path) {
    return parse_study(parse_json_text_ordered(read_text_file(path, "study file"), path), path);
}

std::vector<Params> expand(const Study& s) {
    const std::size_t n = s.size();
    std::vector<Params> out;
    out.reserve(n);
    std::vector<std::size_t> idx(s.groups.size(), 0);
    for (std::size_t k = 0; k < n; ++k) {
        Params p = s.base;
        std::string at;
        for (std::size_t g = 0; g < s.groups.size(); ++g)
            for (const auto& a : s.groups[g].axes) {
                at += (at.empty() ? "" : ", ") + std::string(a.name()) + " = ";
                if (a.is_polar()) {
                    p.polar = a.polars[idx[g]];
                    at += a.labels[idx[g]].dump();
                    continue;
                }
                const double v = a.values[idx[g]];
                set_user(p, *a.param, v, s.source);
                at += num(v);
            }
        const std::string where = s.source + ": point " + std::to_string(k) + " (" + at + ")";
        for (const auto& l : s.links)
            set_user(p, *l.param, linked_value(l.factor, get_user(p, *l.source)),
                     where + ", links: " + std::string(l.param->name) + " = " + num(l.factor) + " x " +
                         std::string(l.source->name));
        finalize(p, where);
        out.push_back(p);
        // Odometer: the last group advances fastest.
        for (std::size_t g = s.groups.size(); g-- > 0;) {
            if (++idx[g] < s.groups[g].size()) break;
            idx[g] = 0;
        }
    }
    return out;
}

}  // namespace kite
