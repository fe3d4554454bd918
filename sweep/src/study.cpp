#include "kite/study.hpp"

#include "kite/io.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <sstream>

namespace kite {

namespace {

using Json = nlohmann::ordered_json;

std::string num(double v) {
    std::ostringstream s;
    s.precision(10);
    s << v;
    return s.str();
}

// "FILE: key.path"
struct Where {
    const std::string& source;
    std::string path;
    Where at(const std::string& key) const { return {source, path.empty() ? key : path + "." + key}; }
    Where at(std::size_t i) const { return {source, path + "[" + std::to_string(i) + "]"}; }
    [[noreturn]] void fail(const std::string& what) const {
        throw InputError(source + ": " + (path.empty() ? "" : path + ": ") + what);
    }
};

void only_keys(const Json& j, const Where& w, std::initializer_list<const char*> allowed) {
    for (auto it = j.begin(); it != j.end(); ++it) {
        const std::string& key = it.key();
        if (std::find_if(allowed.begin(), allowed.end(), [&](const char* a) { return key == a; }) != allowed.end())
            continue;
        std::string list;
        for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        w.fail("unknown key \"" + key + "\"; allowed keys: " + list);
    }
}

const Json& require(const Json& j, const Where& w, const char* key) {
    if (!j.contains(key)) w.fail(std::string("missing key \"") + key + "\"");
    return j.at(key);
}

double number(const Json& j, const Where& w) {
    if (!j.is_number()) w.fail("expected a number, got " + std::string(j.type_name()) + " " + j.dump());
    const double v = j.get<double>();
    if (!std::isfinite(v)) w.fail("expected a finite number");
    return v;
}

std::string text(const Json& j, const Where& w) {
    if (!j.is_string()) w.fail("expected a string, got " + std::string(j.type_name()) + " " + j.dump());
    return j.get<std::string>();
}

const ParamInfo& parameter(const Json& j, const Where& w) {
    const std::string name = text(j, w);
    const ParamInfo* info = find_param(name);
    if (!info) {
        const auto near = close_matches(name);
        std::string hint;
        for (const auto& m : near) hint += (hint.empty() ? "" : ", ") + m;
        w.fail("unknown parameter \"" + name + "\"" + (hint.empty() ? "" : "; did you mean " + hint + "?") +
               " ('kite params' lists them all)");
    }
    return *info;
}

// Checks one value against the parameter's range, with the key path in the message.
void check_value(const ParamInfo& info, double v, const Where& w) {
    Params scratch;
    set_user(scratch, info, v, w.source + ": " + w.path);
}

Axis parse_axis(const Json& j, const Where& w) {
    if (!j.is_object()) w.fail("an axis must be an object {\"parameter\": NAME, \"values\": [...]} or "
                               "{\"parameter\": NAME, \"range\": {\"from\", \"to\", \"count\"}}");
    only_keys(j, w, {"parameter", "values", "range"});
    Axis a;
    a.param = &parameter(require(j, w, "parameter"), w.at("parameter"));
    const bool has_values = j.contains("values"), has_range = j.contains("range");
    if (has_values == has_range) w.fail("give exactly one of \"values\" (a list) or \"range\" ({from, to, count})");
    if (has_values) {
        const Where wv = w.at("values");
        const Json& vals = j.at("values");
        if (!vals.is_array()) wv.fail("expected a list of numbers, got " + std::string(vals.type_name()));
        if (vals.empty()) wv.fail("the axis is empty; give at least one value");
        for (std::size_t i = 0; i < vals.size(); ++i) {
            a.values.push_back(number(vals[i], wv.at(i)));
            check_value(*a.param, a.values.back(), wv.at(i));
        }
    } else {
        const Where wr = w.at("range");
        const Json& r = j.at("range");
        if (!r.is_object()) wr.fail("expected {\"from\": number, \"to\": number, \"count\": whole number}");
        only_keys(r, wr, {"from", "to", "count"});
        const double from = number(require(r, wr, "from"), wr.at("from"));
        const double to = number(require(r, wr, "to"), wr.at("to"));
        const double count = number(require(r, wr, "count"), wr.at("count"));
        if (count != std::floor(count) || count < 1)
            wr.at("count").fail("expected a whole number of values, at least 1; got " + num(count));
        if (count > static_cast<double>(kMaxStudyPoints))
            wr.at("count").fail("at most " + std::to_string(kMaxStudyPoints) + " values");
        if (count == 1 && from != to) wr.fail("count 1 needs from == to; use count >= 2 for a range");
        const auto n = static_cast<std::size_t>(count);
        for (std::size_t i = 0; i < n; ++i)  // linear, with both ends exact
            a.values.push_back(i + 1 == n ? to : from + (to - from) * static_cast<double>(i) / static_cast<double>(n - 1));
        // Ends are in range iff every value is (linear): checking both names the bad end.
        check_value(*a.param, from, wr.at("from"));
        check_value(*a.param, to, wr.at("to"));
    }
    return a;
}

}  // namespace

std::size_t Study::size() const {
    std::size_t n = 1;
    for (const auto& g : groups) n *= g.size();
    return n;
}

std::size_t Study::chain_length() const {
    // The paper method always starts from rest (its procedure), so a seed has no use there.
    if (!warm_start || method == Method::paper || groups.empty()) return 1;
    return std::min(kWarmChain, groups.back().size());
}

std::vector<const ParamInfo*> Study::varying() const {
    std::vector<const ParamInfo*> out;
    for (const auto& g : groups)
        for (const auto& a : g.axes) out.push_back(a.param);
    for (const auto& l : links) out.push_back(l.param);
    return out;
}

Study parse_study(const Json& j, const std::string& source) {
    const Where top{source, ""};
    if (!j.is_object()) top.fail("a study must be a JSON object with \"name\", \"axes\" and optional \"description\", "
                                 "\"method\", \"warm_start\", \"base\", \"links\"");
    only_keys(j, top, {"name", "description", "method", "warm_start", "base", "axes", "links"});
    Study s;
    s.json = j;
    s.source = source;
    s.name = text(require(j, top, "name"), top.at("name"));
    // The name becomes the default output file name: keep it to a safe file name.
    if (s.name.empty() || s.name.front() == '.' ||
        s.name.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_.-") != std::string::npos)
        top.at("name").fail("\"" + s.name + "\" is not a valid name; use letters, digits, '_', '-' and '.', "
                            "not starting with '.'");
    if (j.contains("description")) s.description = text(j.at("description"), top.at("description"));
    if (j.contains("method")) {
        const std::string m = text(j.at("method"), top.at("method"));
        const auto method = parse_method(m);
        if (!method) top.at("method").fail("unknown method \"" + m + "\"; allowed: " + method_list());
        s.method = *method;
    }
    if (j.contains("warm_start")) {
        if (!j.at("warm_start").is_boolean()) top.at("warm_start").fail("expected true or false");
        s.warm_start = j.at("warm_start").get<bool>();
    }
    if (j.contains("base")) {
        // Parameter-file format; the error names the key inside "base".
        apply_json(s.base, nlohmann::json::parse(j.at("base").dump()), source + ": base");
    }

    const Where wa = top.at("axes");
    const Json& axes = require(j, top, "axes");
    if (!axes.is_array()) wa.fail("expected a list of axes");
    if (axes.empty()) wa.fail("give at least one axis");
    std::vector<const ParamInfo*> seen;
    const auto claim = [&](const ParamInfo* p, const Where& w) {
        if (std::find(seen.begin(), seen.end(), p) != seen.end())
            w.fail("parameter " + std::string(p->name) + " is already varied by another axis or link");
        seen.push_back(p);
    };
    std::size_t total = 1;
    for (std::size_t i = 0; i < axes.size(); ++i) {
        const Where w = wa.at(i);
        AxisGroup g;
        if (axes[i].is_object() && axes[i].contains("zip")) {
            only_keys(axes[i], w, {"zip"});
            const Where wz = w.at("zip");
            const Json& zip = axes[i].at("zip");
            if (!zip.is_array() || zip.empty()) wz.fail("expected a non-empty list of axes that advance together");
            for (std::size_t k = 0; k < zip.size(); ++k) {
                g.axes.push_back(parse_axis(zip[k], wz.at(k)));
                claim(g.axes.back().param, wz.at(k).at("parameter"));
                if (g.axes.back().values.size() != g.axes.front().values.size())
                    wz.at(k).fail("zipped axes must have the same length: " + std::to_string(g.axes.back().values.size()) +
                                  " values here, " + std::to_string(g.axes.front().values.size()) + " in zip[0]");
            }
        } else {
            g.axes.push_back(parse_axis(axes[i], w));
            claim(g.axes.back().param, w.at("parameter"));
        }
        total *= g.size();
        if (total > kMaxStudyPoints)
            w.fail("the study would have more than " + std::to_string(kMaxStudyPoints) + " points");
        s.groups.push_back(std::move(g));
    }

    if (j.contains("links")) {
        const Where wl = top.at("links");
        const Json& links = j.at("links");
        if (!links.is_array()) wl.fail("expected a list of links {\"parameter\", \"proportional_to\", \"factor\"}");
        for (std::size_t i = 0; i < links.size(); ++i) {
            const Where w = wl.at(i);
            const Json& l = links[i];
            if (!l.is_object())
                w.fail("a link must be an object {\"parameter\": NAME, \"proportional_to\": NAME, \"factor\": number}");
            only_keys(l, w, {"parameter", "proportional_to", "factor"});
            Link link;
            link.param = &parameter(require(l, w, "parameter"), w.at("parameter"));
            link.source = &parameter(require(l, w, "proportional_to"), w.at("proportional_to"));
            if (link.source == link.param) w.fail("a parameter cannot be linked to itself");
            claim(link.param, w.at("parameter"));
            if (l.contains("factor")) {
                link.factor = number(l.at("factor"), w.at("factor"));
            } else {
                // Keep the base ratio: the linked parameter scales with its source.
                const double src = get_user(s.base, *link.source);
                if (src == 0.0)
                    w.fail("no \"factor\" and the base value of " + std::string(link.source->name) +
                           " is 0, so the base ratio is undefined; give a factor");
                link.factor = get_user(s.base, *link.param) / src;
            }
            s.links.push_back(link);
        }
    }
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
                const double v = a.values[idx[g]];
                set_user(p, *a.param, v, s.source);
                at += (at.empty() ? "" : ", ") + std::string(a.param->name) + " = " + num(v);
            }
        const std::string where = s.source + ": point " + std::to_string(k) + " (" + at + ")";
        for (const auto& l : s.links)
            set_user(p, *l.param, l.factor * get_user(p, *l.source),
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
