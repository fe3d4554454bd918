#include "kite/reader.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

namespace kite::reader {

namespace {

std::string num(double v) {
    std::ostringstream s;
    s.precision(12);
    s << v;
    return s.str();
}

std::string got(const Json& j) { return std::string(j.type_name()) + " " + shown(j); }

}  // namespace

Where Where::at(std::string_view key) const {
    Where w(source_);
    w.path_ = path_.empty() ? std::string(key) : path_ + "." + std::string(key);
    return w;
}

Where Where::at(std::size_t index) const {
    Where w(source_);
    w.path_ = path_ + "[" + std::to_string(index) + "]";
    return w;
}

std::string Where::text() const { return path_.empty() ? source_ : source_ + ": " + path_; }

void Where::fail(const std::string& what) const { throw InputError(text() + ": " + what); }

std::string shown(const Json& v) {
    std::string s = v.dump();
    if (s.size() > 60) s = s.substr(0, 57) + "...";
    return s;
}

std::string join(const std::vector<std::string>& names) {
    std::string out;
    for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
    return out;
}

void only_keys(const Json& obj, const Where& w, std::initializer_list<std::string_view> allowed) {
    for (auto it = obj.begin(); it != obj.end(); ++it) {
        const std::string& key = it.key();
        if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) continue;
        std::vector<std::string> names(allowed.begin(), allowed.end());
        const std::vector<std::string_view> views(allowed.begin(), allowed.end());
        w.at(key).fail(unknown_name_message("key", key, close_matches(key, views), "allowed keys: " + join(names)));
    }
}

const Json& object(const Json& j, const Where& w, std::string_view expected) {
    if (!j.is_object()) w.fail("expected " + std::string(expected) + ", got " + got(j));
    return j;
}

const Json& require(const Json& obj, const Where& w, std::string_view key, std::string_view expected) {
    const std::string k(key);
    if (!obj.contains(k)) w.at(key).fail("missing; expected " + std::string(expected));
    return obj.at(k);
}

double number(const Json& j, const Where& w, std::string_view expected) {
    if (!j.is_number()) w.fail("expected " + std::string(expected) + ", got " + got(j));
    const double v = j.get<double>();
    if (!std::isfinite(v)) w.fail("expected a finite number, got " + shown(j));
    return v;
}

double number_in(const Json& j, const Where& w, double lo, double hi, bool lo_open) {
    const std::string allowed = std::string(lo_open ? "(" : "[") + num(lo) + ", " + num(hi) + "]";
    const double v = number(j, w, "a number in " + allowed);
    if ((lo_open ? v <= lo : v < lo) || v > hi) w.fail(num(v) + " is out of range; allowed " + allowed);
    return v;
}

long long integer_in(const Json& j, const Where& w, long long lo, long long hi) {
    const std::string allowed = "a whole number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    const double d = number(j, w, allowed);
    if (d != std::floor(d)) w.fail("expected " + allowed + ", got " + shown(j));
    if (d < static_cast<double>(lo) || d > static_cast<double>(hi))
        w.fail(shown(j) + " is out of range; allowed " + allowed);
    return static_cast<long long>(d);
}

bool boolean(const Json& j, const Where& w) {
    if (!j.is_boolean()) w.fail("expected true or false, got " + got(j));
    return j.get<bool>();
}

std::string text(const Json& j, const Where& w, std::string_view expected) {
    if (!j.is_string()) w.fail("expected " + std::string(expected) + ", got " + got(j));
    return j.get<std::string>();
}

std::string choice(const Json& j, const Where& w, const std::vector<std::string>& allowed, std::string_view kind) {
    const std::string name = text(j, w, "one of " + join(allowed));
    if (std::find(allowed.begin(), allowed.end(), name) != allowed.end()) return name;
    const std::vector<std::string_view> views(allowed.begin(), allowed.end());
    w.fail(unknown_name_message(kind, name, close_matches(name, views), "allowed: " + join(allowed)));
}

const ParamInfo& parameter(const Json& j, const Where& w) {
    const std::string name = text(j, w, "a parameter name, as 'kite params' lists them");
    const ParamInfo* info = find_param(name);
    if (!info && name == kPolarKey)
        w.fail("polar takes polar files, not numbers, so it cannot be varied here; a sweep study varies it with "
               "an axis {\"parameter\": \"polar\", \"values\": [FILE, ...]} (docs/formats.md, Sweep studies)");
    if (!info) w.fail(unknown_name_message("parameter", name, close_matches(name), "'kite params' lists them all"));
    return *info;
}

double parameter_value(const Json& j, const Where& w, const ParamInfo& info) {
    const double v = number(j, w, std::string(info.name) + " in " + range_text(info) + " " + std::string(info.unit));
    Params scratch;
    set_user(scratch, info, v, w.text());  // "FILE: path: NAME = V is out of range; allowed ..."
    return v;
}

void apply_parameters(Params& p, const Json& j, const Where& w) {
    object(j, w, "a JSON object of parameters {\"NAME\": number, ...}");
    // A polar path in it is relative to the study file's directory.
    apply_json(p, nlohmann::json::parse(j.dump()), w.text(), std::filesystem::path(w.source()).parent_path().string());
}

std::vector<std::string> method_names() {
    std::vector<std::string> names;
    std::istringstream list(method_list(" "));
    for (std::string m; list >> m;) names.push_back(m);
    return names;
}

Method method(const Json& obj, const Where& w) {
    if (!obj.contains("method")) return Method::orbit;
    return *parse_method(choice(obj.at("method"), w.at("method"), method_names(), "method"));
}

}  // namespace kite::reader
