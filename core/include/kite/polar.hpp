// A kite's aerodynamic coefficients tabulated against its effective angle of attack (a
// polar file), in place of the lift and drag laws of Eqs. 5-6 (docs/model.md, "A polar
// table in place of Eqs. 5-6"; the file format: docs/formats.md, "Polar files").
//
// CL and CD are interpolated by monotone piecewise cubic Hermite polynomials (Fritsch and
// Carlson's PCHIP, with the slopes SciPy's PchipInterpolator takes): continuous with a
// continuous first derivative, no overshoot between rows, and the exact table values at
// the rows. The derivative the variational equations need is the same interpolant's.
// Outside the table there is no value: an evaluation there throws PolarRangeError, which
// ends the run with status alpha_out_of_range.
#pragma once

#include <cmath>
#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace kite {

// An effective angle of attack outside a polar's table; what() names it and the range.
class PolarRangeError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

class Polar {
public:
    // The smallest table: two rows (a straight line between them).
    static constexpr std::size_t kMinRows = 2;

    // Reads a polar file (CSV with the columns alpha_deg, CL and CD). Every problem is an
    // InputError naming the file, the line or column and what is allowed.
    static std::shared_ptr<const Polar> read(const std::string& path);
    // The same from the table's text; `source` names it in messages.
    static std::shared_ptr<const Polar> parse(const std::string& text, const std::string& source);
    // From columns (angles in degrees), with the same checks.
    static std::shared_ptr<const Polar> from_table(const std::vector<double>& alpha_deg, const std::vector<double>& CL,
                                                   const std::vector<double>& CD, const std::string& source);

    // Where it was read from (the path as opened), for messages and outputs.
    const std::string& source() const { return source_; }
    std::size_t rows() const { return x_.size(); }
    double alpha_min() const { return x_.front(); }  // rad
    double alpha_max() const { return x_.back(); }   // rad

    struct Pair {
        double CL, CD;
    };
    // CL and CD at the effective angle of attack `alpha_eff` (rad). NaN gives NaN (the
    // non-finite state is reported as such); outside the table throws PolarRangeError.
    // Out of line, so that the right-hand side's path without a polar keeps its registers
    // (model.hpp calls it on a branch of its own).
    [[gnu::noinline]] Pair at(double alpha_eff) const;
    // dCL/dalpha_eff and dCD/dalpha_eff (1/rad) there, of the same interpolant.
    [[gnu::noinline]] Pair slopes_at(double alpha_eff) const;
    void coefficients(double alpha_eff, double& CL, double& CD) const {
        const Pair c = at(alpha_eff);
        CL = c.CL;
        CD = c.CD;
    }
    void slopes(double alpha_eff, double& dCL, double& dCD) const {
        const Pair d = slopes_at(alpha_eff);
        dCL = d.CL;
        dCD = d.CD;
    }

    // The message of an evaluation at `alpha_eff` (rad) outside the table.
    std::string range_message(double alpha_eff) const;

private:
    // One coefficient's column: the values at the rows and the interpolant's slopes there.
    struct Column {
        std::vector<double> y, d;
    };
    // The interval [x_i, x_i+1] holding an angle, and where in it (t in [0, 1]).
    struct Cell {
        std::size_t i;
        double t, h;
        // The cubic Hermite polynomial on the interval, and its derivative.
        double value(const Column& c) const {
            const double s = 1.0 - t;
            const double h00 = s * s * (1.0 + 2.0 * t), h01 = t * t * (3.0 - 2.0 * t);
            const double h10 = s * s * t, h11 = -t * t * s;
            return h00 * c.y[i] + h01 * c.y[i + 1] + h * (h10 * c.d[i] + h11 * c.d[i + 1]);
        }
        double slope(const Column& c) const {
            const double dh00 = 6.0 * t * (t - 1.0);  // d h00 / dt = -d h01 / dt
            const double dh10 = (1.0 - t) * (1.0 - 3.0 * t), dh11 = t * (3.0 * t - 2.0);
            return dh00 * (c.y[i] - c.y[i + 1]) / h + dh10 * c.d[i] + dh11 * c.d[i + 1];
        }
    };
    Cell cell(double x) const {
        if (!(x >= x_.front() && x <= x_.back())) [[unlikely]] {
            if (std::isnan(x)) return Cell{0, std::nan(""), x_[1] - x_[0]};
            throw PolarRangeError(range_message(x));
        }
        std::size_t i;
        if (uniform_) {
            // Evenly spaced rows: the interval by division, corrected for rounding.
            const double u = (x - x_.front()) * inv_step_;
            i = u >= static_cast<double>(x_.size() - 2) ? x_.size() - 2 : static_cast<std::size_t>(u);
            while (i > 0 && x < x_[i]) --i;
            while (i + 2 < x_.size() && x >= x_[i + 1]) ++i;
        } else {
            std::size_t lo = 0, hi = x_.size() - 1;  // x_[lo] <= x <= x_[hi]
            while (hi - lo > 1) {
                const std::size_t mid = (lo + hi) / 2;
                (x < x_[mid] ? hi : lo) = mid;
            }
            i = lo;
        }
        const double h = x_[i + 1] - x_[i];
        return Cell{i, (x - x_[i]) / h, h};
    }

    Polar() = default;
    // from_table() with each row's line in the file (`lines`, empty: rows are numbered).
    static std::shared_ptr<const Polar> build(const std::vector<double>& alpha_deg, const std::vector<double>& CL,
                                              const std::vector<double>& CD, const std::string& source,
                                              const std::vector<std::size_t>& lines);
    std::string source_;
    std::vector<double> x_;  // alpha_eff at the rows, rad, strictly increasing
    Column cl_, cd_;
    bool uniform_ = false;
    double inv_step_ = 0.0;
};

// Fritsch-Carlson (PCHIP) slopes of the monotone cubic through (x, y), x strictly increasing:
// the weighted harmonic mean of the neighbouring secants inside (zero where they differ in
// sign or either is zero), the shape-preserving three-point formula at the ends; two points
// give the straight line's slope.
std::vector<double> pchip_slopes(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace kite
