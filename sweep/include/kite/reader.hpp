// The one reader of study files, for sweep studies and optimisation studies alike.
//
// Every check goes through a `Where`, the file and the key path inside it, so every
// problem is one InputError line of one form:
//   FILE: KEY.PATH: what is wrong, the value given and what is allowed
// for example "fig.json: axes[1].range.to: V0 = 500 is out of range; allowed (0, 40] m/s".
// Names that are not known (keys, parameters, metrics, methods) list the close matches.
#pragma once

#include "kite/params.hpp"
#include "kite/simulate.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

namespace kite::reader {

using Json = nlohmann::ordered_json;

// A place in an input document: its source (a file name) and a key path.
class Where {
public:
    explicit Where(std::string source) : source_(std::move(source)) {}
    Where at(std::string_view key) const;
    Where at(std::size_t index) const;
    const std::string& source() const { return source_; }
    const std::string& path() const { return path_; }
    // "FILE: key.path", or "FILE" at the top level.
    std::string text() const;
    [[noreturn]] void fail(const std::string& what) const;

private:
    std::string source_;
    std::string path_;
};

// A value as a message shows it: its JSON text, cut short past 60 characters.
std::string shown(const Json& v);
// "a, b, c".
std::string join(const std::vector<std::string>& names);

// Fails on the first key of `obj` that is not in `allowed`, naming the close matches.
void only_keys(const Json& obj, const Where& w, std::initializer_list<std::string_view> allowed);
// `j` itself when it is an object; otherwise fails with "expected `expected`".
const Json& object(const Json& j, const Where& w, std::string_view expected);
// obj[key]; a missing key fails at its own path: "KEY.PATH: missing; expected ...".
const Json& require(const Json& obj, const Where& w, std::string_view key, std::string_view expected);

// A finite number. `expected` says what is allowed, for the message.
double number(const Json& j, const Where& w, std::string_view expected = "a number");
// A number in [lo, hi] (or (lo, hi] with lo_open).
double number_in(const Json& j, const Where& w, double lo, double hi, bool lo_open = false);
// A whole number in [lo, hi] (1 and 1.0 alike).
long long integer_in(const Json& j, const Where& w, long long lo, long long hi);
bool boolean(const Json& j, const Where& w);
std::string text(const Json& j, const Where& w, std::string_view expected = "a string");
// A string among `allowed`; `kind` names it in the message ("objective", "algorithm").
std::string choice(const Json& j, const Where& w, const std::vector<std::string>& allowed, std::string_view kind);

// A registry parameter by name ("polar", a file and not a number, is refused with a message
// of its own).
const ParamInfo& parameter(const Json& j, const Where& w);
// A value of `info` in interface units, checked against the registry's range.
double parameter_value(const Json& j, const Where& w, const ParamInfo& info);
// Applies a parameter object {"NAME": number, ...} to `p` (not finalized).
void apply_parameters(Params& p, const Json& j, const Where& w);
// The names of the simulation methods, as parse_method() takes them.
std::vector<std::string> method_names();
// The simulation method named at `w`; Method::orbit when `obj` has no key "method".
Method method(const Json& obj, const Where& w);

}  // namespace kite::reader
