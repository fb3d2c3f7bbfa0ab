//! Safeguarded Newton iteration for the monotone scalar equations of the series equilibrium.

/// Outcome of [`solve_increasing`].
#[derive(Debug, Clone, Copy)]
pub struct Root {
    pub x: f64,
    /// final bracket: r(lo) <= 0 <= r(hi); lo == hi when an exact root was hit
    pub lo: f64,
    pub hi: f64,
    /// slope of r at the last evaluation (at x when an exact root was hit)
    pub slope: f64,
    pub converged: bool,
}

/// Solve r(x) = 0 for a non-decreasing r (possibly with jumps and flat parts). `r` returns the
/// residual and its slope (may be 0 or huge). Starts at `x0` with a typical scale `scale`.
/// Stops when |r| <= `tol_r` or the bracket is narrower than `tol_x`. At a jump the root is the
/// jump location: the caller distributes what is left of the residual.
///
/// `bracket`: a narrow interval that probably holds the root (the final bracket of the last
/// solve, at a jump). The iteration then starts at its lower end, and a step that would go
/// beyond its upper end tries that end first: at a jump that has not moved, Newton would
/// otherwise bisect its way back to it from far away.
pub fn solve_increasing(mut r: impl FnMut(f64) -> (f64, f64), x0: f64, scale: f64, tol_r: f64, tol_x: f64, bracket: Option<(f64, f64)>) -> Root {
    let (mut x, mut cap) = match bracket {
        Some((a, b)) if a < b => (a, b),
        _ => (x0, f64::INFINITY),
    };
    let (mut f, mut df) = r(x);
    if f.abs() <= tol_r {
        return Root { x, lo: x, hi: x, slope: df, converged: true };
    }
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let (mut f_lo, mut f_hi) = (f64::NAN, f64::NAN); // residuals at the bracket ends
    if f < 0.0 {
        lo = x;
        f_lo = f;
    } else {
        hi = x;
        f_hi = f;
    }
    let mut step = scale.max(1e-300);
    // the last step did not halve the residual: where the slope is far steeper than the
    // secant (a compliance near a plateau's end), Newton would creep; bisect or expand instead
    let mut slow = false;
    for _ in 0..200 {
        let bracketed = lo.is_finite() && hi.is_finite();
        // Newton proposal
        let mut xn = if df > 0.0 && df.is_finite() && !slow { x - f / df } else { f64::NAN };
        if !(xn.is_finite() && xn > lo && xn < hi) {
            // Newton left the bracket (a jump or a kink): bisect, or expand until bracketed
            xn = if bracketed {
                0.5 * (lo + hi)
            } else if f < 0.0 {
                x + step
            } else {
                x - step
            };
            if !bracketed {
                step *= 4.0;
            }
        }
        if xn >= cap && cap < hi {
            // the hinted upper end, once
            xn = cap;
            cap = f64::INFINITY;
        }
        let before = f.abs();
        x = xn;
        (f, df) = r(x);
        slow = f.abs() > 0.5 * before;
        if f.abs() <= tol_r {
            return Root { x, lo: x, hi: x, slope: df, converged: true };
        }
        if f < 0.0 {
            lo = x;
            f_lo = f;
        } else {
            hi = x;
            f_hi = f;
        }
        if lo.is_finite() && hi.is_finite() && hi - lo <= tol_x {
            // a jump: report the end whose residual is smaller
            let x = if f_lo.abs() <= f_hi.abs() { lo } else { hi };
            return Root { x, lo, hi, slope: df, converged: true };
        }
    }
    Root { x, lo, hi, slope: df, converged: false }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smooth_root() {
        let r = solve_increasing(|x| (x * x * x + x - 10.0, 3.0 * x * x + 1.0), 0.0, 1.0, 1e-13, 1e-15, None);
        assert!(r.converged);
        assert!((r.x.powi(3) + r.x - 10.0).abs() < 1e-12);
    }

    #[test]
    fn a_slope_far_too_steep_does_not_make_newton_creep() {
        // the slope reported is 1e6 times the true one (a compliance near a plateau's end):
        // Newton's steps would shrink the residual by a millionth each, never bracketing the
        // root in 200 rounds; the solve goes over to expanding steps instead
        let mut calls = 0;
        let r = solve_increasing(
            |x| {
                calls += 1;
                (x - 10.0, 1e6)
            },
            0.0,
            1.0,
            1e-12,
            1e-12,
            None,
        );
        assert!(r.converged && (r.x - 10.0).abs() < 1e-11, "{r:?}");
        assert!(calls < 100, "{calls} evaluations");
    }

    #[test]
    fn root_at_a_jump() {
        // r jumps from -1 to +1 at x = 3
        let r = solve_increasing(|x| (if x < 3.0 { -1.0 } else { 1.0 }, 0.0), 0.0, 1.0, 1e-12, 1e-10, None);
        assert!(r.converged);
        assert!((r.x - 3.0).abs() < 1e-9);
        assert!(r.lo < 3.0 && r.hi >= 3.0);
    }

    #[test]
    fn flat_part_then_slope() {
        let r = solve_increasing(|x| (if x < 1.0 { -2.0 } else { x - 3.0 }, if x < 1.0 { 0.0 } else { 1.0 }), -5.0, 0.5, 1e-12, 1e-12, None);
        assert!((r.x - 3.0).abs() < 1e-10);
    }

    #[test]
    fn hinted_bracket_finds_the_jump_at_once() {
        // r jumps from -1 to +1 at x = 3; the last solve's bracket is handed over
        let jump = |x: f64| (if x < 3.0 { -1.0 } else { 1.0 }, 0.0);
        let cold = solve_increasing(jump, 0.0, 1.0, 1e-12, 1e-10, None);
        let mut n = 0;
        let warm = solve_increasing(
            |x| {
                n += 1;
                jump(x)
            },
            0.0,
            1.0,
            1e-12,
            1e-10,
            Some((cold.lo, cold.hi)),
        );
        assert!(warm.converged && n == 2, "{n} evaluations");
        assert_eq!((warm.lo, warm.hi), (cold.lo, cold.hi));
        // a smooth root inside the hinted bracket's reach is still found by Newton
        let r = solve_increasing(|x| (x - 2.5, 1.0), 0.0, 1.0, 1e-12, 1e-12, Some((2.0, 2.0 + 1e-10)));
        assert!((r.x - 2.5).abs() < 1e-12);
    }
}
