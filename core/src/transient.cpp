// Transients: a time-varying reference wind, marched from the periodic orbit until the
// orbit is regained (docs/methods.md, "Transients").
#include "kite/transient.hpp"

#include "kite/io.hpp"

#include "cycle.hpp"
#include "hybrid.hpp"
#include "integrators.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numbers>
#include <sstream>

namespace kite {

using detail::Dopri5;
using detail::Failure;
using detail::GustySystem;
using detail::Recorder;
using detail::StepLog;
using detail::StepRequest;
using detail::Sums;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = std::numbers::pi;

std::string num(double v) {
    std::ostringstream s;
    s.precision(12);
    s << v;
    return s.str();
}

}  // namespace

// ---- The wind -----------------------------------------------------------------------

WindHistory WindHistory::constant(double V0) {
    WindHistory w;
    w.V0_ = V0;
    return w;
}

WindHistory WindHistory::gust(double V0, GustShape shape, double amplitude, double duration, double start) {
    WindHistory w = constant(V0);
    if (amplitude == 0.0) return w;  // no gust: the wind never changes
    w.A_ = amplitude;
    w.T_ = duration;
    w.start_ = start;
    switch (shape) {
        case GustShape::one_minus_cos: w.kind_ = Kind::one_minus_cos; break;
        case GustShape::eog: w.kind_ = Kind::eog; break;
        case GustShape::step:
            w.kind_ = Kind::step;
            w.jump_ = start;
            break;
    }
    return w;
}

WindHistory WindHistory::of(const Params& p) {
    return gust(p.V0, static_cast<GustShape>(p.gust_shape), p.gust_amplitude, p.gust_duration, p.gust_start);
}

WindHistory WindHistory::table(std::vector<double> t, std::vector<double> V0, std::string_view source) {
    const std::string src(source);
    if (t.empty() || t.size() != V0.size()) throw InputError(src + ": the wind record has no rows");
    for (std::size_t i = 0; i < t.size(); ++i) {
        const std::string row = src + ": row " + std::to_string(i + 1) + " (t_s = " + num(t[i]) + ")";
        if (!std::isfinite(t[i])) throw InputError(row + ": t_s is not a finite number");
        if (!std::isfinite(V0[i]) || V0[i] < 0.0)
            throw InputError(row + ": V0_mps = " + num(V0[i]) + " must be a finite speed >= 0");
        if (i > 0 && !(t[i] > t[i - 1]))
            throw InputError(row + ": the times must increase (the row before has t_s = " + num(t[i - 1]) + ")");
    }
    if (t.front() < 0.0) throw InputError(src + ": row 1: t_s = " + num(t.front()) + " is negative");
    WindHistory w = constant(V0.front());
    w.kind_ = Kind::table;
    w.t_ = std::move(t);
    w.v_ = std::move(V0);
    return w;
}

WindHistory WindHistory::read_csv(const std::string& path) {
    const std::string text = read_text_file(path, "wind file");
    std::istringstream in(text);
    std::string line;
    const auto split = [](const std::string& l) {
        std::vector<std::string> cells;
        std::string cell;
        std::istringstream s(l);
        while (std::getline(s, cell, ',')) {
            const auto b = cell.find_first_not_of(" \t\r"), e = cell.find_last_not_of(" \t\r");
            cells.push_back(b == std::string::npos ? std::string() : cell.substr(b, e - b + 1));
        }
        return cells;
    };
    if (!std::getline(in, line)) throw InputError(path + ": the wind file is empty; expected a header t_s,V0_mps");
    const auto header = split(line);
    std::size_t ct = header.size(), cv = header.size();
    for (std::size_t i = 0; i < header.size(); ++i) {
        if (header[i] == "t_s") ct = i;
        if (header[i] == "V0_mps") cv = i;
    }
    if (ct == header.size() || cv == header.size())
        throw InputError(path + ": the header needs the columns t_s and V0_mps (missing " +
                         std::string(ct == header.size() ? "t_s" : "V0_mps") + ")");
    std::vector<double> t, v;
    std::size_t row = 0;
    while (std::getline(in, line)) {
        ++row;
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        const auto cells = split(line);
        const auto number = [&](std::size_t c, const char* name) {
            const std::string where = path + ": row " + std::to_string(row) + ", column " + name;
            if (c >= cells.size()) throw InputError(where + " is missing");
            double value = 0.0;
            const std::string& s = cells[c];
            const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
            if (s.empty() || ec != std::errc() || ptr != s.data() + s.size())
                throw InputError(where + ": '" + s + "' is not a number");
            return value;
        };
        t.push_back(number(ct, "t_s"));
        v.push_back(number(cv, "V0_mps"));
    }
    return table(std::move(t), std::move(v), path);
}

double WindHistory::at(double t, bool after_jump) const {
    switch (kind_) {
        case Kind::constant: return V0_;
        case Kind::one_minus_cos: {
            const double tau = t - start_;
            if (tau <= 0.0 || tau >= T_) return V0_;
            return V0_ + 0.5 * A_ * (1.0 - std::cos(2.0 * kPi * tau / T_));
        }
        case Kind::eog: {
            const double tau = t - start_;
            if (tau <= 0.0 || tau >= T_) return V0_;
            return V0_ - 0.37 * A_ * std::sin(3.0 * kPi * tau / T_) * (1.0 - std::cos(2.0 * kPi * tau / T_));
        }
        case Kind::step: return after_jump ? V0_ + A_ : V0_;
        case Kind::table: {
            if (t <= t_.front()) return v_.front();
            if (t >= t_.back()) return v_.back();
            const auto k = static_cast<std::size_t>(std::upper_bound(t_.begin(), t_.end(), t) - t_.begin());
            const double f = (t - t_[k - 1]) / (t_[k] - t_[k - 1]);
            return v_[k - 1] + f * (v_[k] - v_[k - 1]);
        }
    }
    return V0_;
}

double WindHistory::next_boundary(double t) const {
    switch (kind_) {
        case Kind::constant: return kInf;
        case Kind::one_minus_cos:
        case Kind::eog: return t < start_ ? start_ : t < start_ + T_ ? start_ + T_ : kInf;
        case Kind::step: return t < start_ ? start_ : kInf;
        case Kind::table: {
            const auto it = std::upper_bound(t_.begin(), t_.end(), t);
            return it == t_.end() ? kInf : *it;
        }
    }
    return kInf;
}

double WindHistory::settled_at() const {
    switch (kind_) {
        case Kind::constant: return 0.0;
        case Kind::one_minus_cos:
        case Kind::eog: return start_ + T_;
        case Kind::step: return start_;
        case Kind::table:
            for (std::size_t k = v_.size() - 1; k > 0; --k)
                if (v_[k] != v_[k - 1]) return t_[k];
            return 0.0;
    }
    return 0.0;
}

double WindHistory::final_speed() const {
    switch (kind_) {
        case Kind::step: return V0_ + A_;
        case Kind::table: return v_.back();
        default: return V0_;
    }
}

std::pair<double, double> WindHistory::range(double t0, double t1) const {
    double lo = std::min(at(t0, t0 > jump_), at(t1, true)), hi = std::max(at(t0, t0 > jump_), at(t1, true));
    const auto take = [&](double v) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
    };
    switch (kind_) {
        case Kind::constant: break;
        case Kind::one_minus_cos:
        case Kind::eog: {
            const double a = std::max(t0, start_), b = std::min(t1, start_ + T_);
            constexpr int kSamples = 4000;
            for (int i = 0; a < b && i <= kSamples; ++i) take(at(a + (b - a) * i / kSamples));
            break;
        }
        case Kind::step:
            if (t1 >= start_) take(V0_ + A_);
            break;
        case Kind::table:
            for (std::size_t k = 0; k < t_.size(); ++k)
                if (t_[k] >= t0 && t_[k] <= t1) take(v_[k]);
            break;
    }
    return {lo, hi};
}

double WindHistory::disturbance_start() const {
    switch (kind_) {
        case Kind::constant: return 0.0;
        case Kind::table:
            for (std::size_t k = 1; k < v_.size(); ++k)
                if (v_[k] != v_[k - 1]) return t_[k - 1];
            return 0.0;
        default: return start_;
    }
}

// ---- Rainflow counting --------------------------------------------------------------

std::vector<double> turning_points(const std::vector<double>& series) {
    std::vector<double> tp;
    for (const double v : series) {
        if (!tp.empty() && v == tp.back()) continue;
        if (tp.size() >= 2 && (tp.back() - tp[tp.size() - 2]) * (v - tp.back()) > 0.0) {
            tp.back() = v;  // still rising (or falling): the turning point moves on
            continue;
        }
        tp.push_back(v);
    }
    return tp;
}

std::vector<RainflowCycle> rainflow(const std::vector<double>& series) {
    // ASTM E1049-85 (reapproved 2017), 5.4.4: read the next peak or valley; with X the
    // range of the last two points and Y the range of the two before, while X >= Y: if Y
    // contains the history's first point, count Y as a half cycle and drop that first
    // point; otherwise count Y as a cycle and drop its two points. What remains at the
    // end counts as half cycles.
    std::vector<RainflowCycle> out;
    std::vector<double> s;
    const auto range = [](double a, double b) { return std::abs(a - b); };
    for (const double p : turning_points(series)) {
        s.push_back(p);
        while (s.size() >= 3) {
            const std::size_t n = s.size();
            const double X = range(s[n - 1], s[n - 2]), Y = range(s[n - 2], s[n - 3]);
            if (X < Y) break;
            if (n == 3) {
                out.push_back({Y, 0.5 * (s[0] + s[1]), 0.5});
                s.erase(s.begin());
            } else {
                out.push_back({Y, 0.5 * (s[n - 2] + s[n - 3]), 1.0});
                s.erase(s.begin() + static_cast<std::ptrdiff_t>(n - 3), s.begin() + static_cast<std::ptrdiff_t>(n - 1));
            }
        }
    }
    for (std::size_t i = 1; i < s.size(); ++i) out.push_back({range(s[i], s[i - 1]), 0.5 * (s[i] + s[i - 1]), 0.5});
    return out;
}

double damage_equivalent_load(const std::vector<RainflowCycle>& cycles, double m, double n_eq) {
    double sum = 0.0;
    for (const auto& c : cycles) sum += c.count * std::pow(c.range, m);
    return n_eq > 0.0 ? std::pow(sum / n_eq, 1.0 / m) : 0.0;
}

// ---- The transient ------------------------------------------------------------------

const std::vector<std::string_view>& transient_metric_names() {
    static const std::vector<std::string_view> names{
        "tension_max_N",     "tension_min_N",     "arm_angle_max_deg", "arm_angle_min_deg", "alpha_eff_max_deg",
        "alpha_eff_min_deg", "recovery_s",        "energy_J",          "mean_power_W",      "duration_s",
        "cycles",            "tension_del_N",     "V0_max_mps",        "V0_min_mps",        "steady_power_W",
        "steady_period_s",   "steady_tension_max_N", "steady_tension_min_N", "rhs_evaluations"};
    return names;
}

namespace {

// The distance of an arm minimum (section z, the cycle's period T) from the orbit's: the
// largest of its period's relative change and each of theta, phi, V2A and omegaF's
// change relative to its magnitude or its natural unit (1 rad, 1 m/s, 1 rad/s), for
// either tether's section.
template <class Vec>
double orbit_distance(const Vec& z, double T, const OrbitSeed& orbit) {
    double d = std::abs(T - orbit.period) / orbit.period;
    for (int i = 0; i < 4; ++i) {
        const double a = z[i], b = orbit.z[static_cast<std::size_t>(i)];
        d = std::max(d, std::abs(a - b) / std::max({std::abs(a), std::abs(b), 1.0}));
    }
    return d;
}

}  // namespace

namespace {

// The march through the wind from the orbit `seed` until `target` is regained, into `r`
// (whose steady and target results are set), by the gusty system of either tether.
template <class Sys>
void ride(const Params& p, const WindHistory& wind, double min_duration, std::vector<TraceRow>* trace,
          std::vector<double>* trace_V0, const OrbitSeed& seed, const OrbitSeed& target, TransientResult& r) {
    const Model m(p);
    Sys sys(m);
    sys.set_wind(&wind);
    const double jump = wind.jump_time();
    sys.after_jump = !(jump > 0.0);  // a step at the start (or none) is in force from t = 0
    Dopri5<Sys> in(sys);
    in.place(detail::to_section<typename Sys::Coords>(seed.z));

    const double t_settled = wind.settled_at();
    const double t_end = t_settled + p.transient_limit;
    const double t_disturbed = wind.disturbance_start();
    double t_last_min = 0.0, th_max = in.x[TH];
    std::vector<double> tension;  // the tension at every sample, for rainflow counting
    Recorder all(&m, nullptr);    // the record's extremes
    Recorder rec(&m, trace);      // the current cycle's
    StepLog log;
    StepRequest req;
    req.interior = StepRequest::kMaxInterior;
    req.log = &log;
    const auto begin_cycle = [&] {
        rec = Recorder(&m, trace);
        rec.keep = true;
        log.clear();
    };
    const auto sample = [&] {
        rec.sample(in);
        if (trace_V0) trace_V0->push_back(wind.at(in.t(), sys.after_jump));
    };
    begin_cycle();
    sample();
    double energy = 0.0;
    int cycles = 0;
    std::optional<double> recovered_at;
    std::optional<Failure> failed;
    Sums last;
    // Keeps the current cycle's tension samples, for rainflow counting.
    const auto keep_tension = [&] {
        for (const auto& q : rec.samples) tension.push_back(q[Recorder::Q_FT]);
    };
    // Merges the current cycle's extremes into the record's.
    const auto merge_cycle = [&] {
        all.Ft_max = std::max(all.Ft_max, rec.Ft_max);
        all.Ft_min = std::min(all.Ft_min, rec.Ft_min);
        all.th_max = std::max(all.th_max, rec.th_max);
        all.th_min = std::min(all.th_min, rec.th_min);
        all.ae_max = std::max(all.ae_max, rec.ae_max);
        all.ae_min = std::min(all.ae_min, rec.ae_min);
    };
    // A finished cycle: its extremes located on its log, then merged.
    const auto end_cycle = [&] {
        keep_tension();
        rec.locate(in, log);
        merge_cycle();
    };
    for (;;) {
        if (in.t() >= t_end) {
            failed = Failure{Status::not_recovered, "the orbit was not regained within transient_limit = " +
                                                        num(p.transient_limit) + " s after the wind settled at t = " +
                                                        num(t_settled) + " s"};
            break;
        }
        if (in.t() - t_last_min > kNoOscillationSeconds) {
            failed = detail::no_new_minimum(in);
            break;
        }
        const double t_stop = sys.after_jump ? t_end : std::min(t_end, jump);
        detail::EventMask fired = 0;
        detail::NoPayload none;
        std::optional<Failure> bad;
        try {
            bad = detail::checked_step(in, t_stop, req, none, fired);
        } catch (const PolarRangeError& e) {
            bad = Failure{Status::alpha_out_of_range, std::string(e.what()) + " at t = " + num(in.t()) + " s"};
        }
        if (bad) {
            failed = bad;
            break;
        }
        sample();
        if (!sys.after_jump && in.t() >= jump - 1e-12) {
            // The wind jumps here: the rate of the state jumps with it.
            sys.after_jump = true;
            sys.refresh(in);
            in.restart_at_section();
        }
        th_max = std::max(th_max, in.x[TH]);
        if (!(fired & detail::bit(detail::EV_ARM_MIN)) || th_max - in.x[TH] < detail::kMinSwing) continue;
        // A whole cycle, from arm minimum to arm minimum.
        const double period = in.t() - t_last_min;
        end_cycle();
        last = Sums{};
        last.add(period, in.x);
        r.last_cycle = detail::cycle_result(Status::converged, m, last, rec, period);
        energy += p.WLOAD * p.RF * in.x[Q_OMF];
        ++cycles;
        detail::reset_integrals(in.x);
        t_last_min = in.t();
        th_max = in.x[TH];
        begin_cycle();
        rec.extremes(in.x, in.a);  // the minimum starts the next cycle's samples (its trace row is written)
        if (!recovered_at && in.t() >= t_settled && sys.in_section_mode(in) &&
            orbit_distance(sys.section_of(in), period, target) <= p.transient_tolerance)
            recovered_at = in.t();
        if (recovered_at && in.t() >= min_duration) break;
    }
    if (failed && rec.samples.size() > 1) {
        // The unfinished cycle's extremes (sampled: it has no whole log to locate them on).
        keep_tension();
        merge_cycle();
        energy += p.WLOAD * p.RF * in.x[Q_OMF];
    }
    const double duration = in.t();
    r.status = failed ? failed->status : Status::recovered;
    if (failed) r.message = failed->message;
    Metrics& mt = r.metrics;
    if (all.Ft_max > -kInf) {
        mt.set("tension_max_N", all.Ft_max);
        mt.set("tension_min_N", all.Ft_min);
        mt.set("arm_angle_max_deg", all.th_max / deg);
        mt.set("arm_angle_min_deg", all.th_min / deg);
        mt.set("alpha_eff_max_deg", all.ae_max / deg);
        mt.set("alpha_eff_min_deg", all.ae_min / deg);
    }
    if (recovered_at) mt.set("recovery_s", std::max(0.0, *recovered_at - t_disturbed));
    mt.set("energy_J", energy);
    if (duration > 0.0) mt.set("mean_power_W", energy / duration);
    mt.set("duration_s", duration);
    mt.set("cycles", cycles);
    // The damage-equivalent load at 1 Hz: the constant-range cycles, one a second over
    // the record, that do the same damage by Miner's rule.
    if (duration > 0.0 && !tension.empty())
        mt.set("tension_del_N", damage_equivalent_load(rainflow(tension), p.wohler_m, duration));
    const auto [V_min, V_max] = wind.range(0.0, duration);
    mt.set("V0_max_mps", V_max);
    mt.set("V0_min_mps", V_min);
    for (const char* k : {"power_W", "period_s", "tension_max_N", "tension_min_N"})
        if (const auto v = r.steady.metrics.get(k)) mt.set("steady_" + std::string(k), *v);
    const double steady_rhs = r.steady.metrics.get("rhs_evaluations").value_or(0.0) +
                              (wind.final_speed() != p.V0 ? r.target.metrics.get("rhs_evaluations").value_or(0.0) : 0.0);
    mt.set("rhs_evaluations", steady_rhs + static_cast<double>(sys.rhs_evaluations));
}

}  // namespace

TransientResult run_transient(const Params& p, const WindHistory& wind, double min_duration, std::vector<TraceRow>* trace,
                              std::vector<double>* trace_V0, const OrbitSeed* warm, OrbitSeed* out) {
    TransientResult r;
    OrbitSeed seed;
    r.steady = simulate(p, Method::orbit, nullptr, warm, &seed);
    if (out) *out = seed;
    if (!is_success(r.steady.status)) {
        r.status = r.steady.status;
        r.message = "no steady orbit to start from: " + r.steady.message;
        return r;
    }
    OrbitSeed target = seed;
    r.target = r.steady;
    const double V_end = wind.final_speed();
    if (V_end != p.V0) {
        Params q = p;
        if (!(V_end > 0.0)) {
            r.status = Status::no_oscillation;
            r.message = "the wind settles at V0 = " + num(V_end) + " m/s: there is no orbit to regain";
            return r;
        }
        q.V0 = V_end;
        r.target = simulate(q, Method::orbit, nullptr, &seed, &target);
        if (!is_success(r.target.status)) {
            r.status = r.target.status;
            r.message = "no orbit at the wind's final V0 = " + num(V_end) + " m/s to regain: " + r.target.message;
            return r;
        }
    }

    if (p.tether_EA > 0.0) ride<detail::GustyElasticSystem>(p, wind, min_duration, trace, trace_V0, seed, target, r);
    else ride<GustySystem>(p, wind, min_duration, trace, trace_V0, seed, target, r);
    return r;
}

}  // namespace kite
