//! Safeguarded Newton iteration for the monotone scalar equations of the series equilibrium.

/// Outcome of [`solve_increasing`].
#[derive(Debug, Clone, Copy)]
pub struct Root {
    pub x: f64,
    /// final bracket: r(lo) <= 0 <= r(hi); lo == hi when an exact root was hit
    pub lo: f64,
    pub hi: f64,
    pub converged: bool,
}

/// Solve r(x) = 0 for a non-decreasing r (possibly with jumps and flat parts). `r` returns the
/// residual and its slope (may be 0 or huge). Starts at `x0` with a typical scale `scale`.
/// Stops when |r| <= `tol_r` or the bracket is narrower than `tol_x`. At a jump the root is the
/// jump location: the caller distributes what is left of the residual.
pub fn solve_increasing(mut r: impl FnMut(f64) -> (f64, f64), x0: f64, scale: f64, tol_r: f64, tol_x: f64) -> Root {
    let (mut f, mut df) = r(x0);
    if f.abs() <= tol_r {
        return Root { x: x0, lo: x0, hi: x0, converged: true };
    }
    let mut x = x0;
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
    for _ in 0..200 {
        // Newton proposal
        let mut xn = if df > 0.0 && df.is_finite() { x - f / df } else { f64::NAN };
        let bracketed = lo.is_finite() && hi.is_finite();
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
        x = xn;
        let (fx, dfx) = r(x);
        f = fx;
        df = dfx;
        if f.abs() <= tol_r {
            return Root { x, lo: x, hi: x, converged: true };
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
            return Root { x, lo, hi, converged: true };
        }
    }
    Root { x, lo, hi, converged: false }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smooth_root() {
        let r = solve_increasing(|x| (x * x * x + x - 10.0, 3.0 * x * x + 1.0), 0.0, 1.0, 1e-13, 1e-15);
        assert!(r.converged);
        assert!((r.x.powi(3) + r.x - 10.0).abs() < 1e-12);
    }

    #[test]
    fn root_at_a_jump() {
        // r jumps from -1 to +1 at x = 3
        let r = solve_increasing(|x| (if x < 3.0 { -1.0 } else { 1.0 }, 0.0), 0.0, 1.0, 1e-12, 1e-10);
        assert!(r.converged);
        assert!((r.x - 3.0).abs() < 1e-9);
        assert!(r.lo < 3.0 && r.hi >= 3.0);
    }

    #[test]
    fn flat_part_then_slope() {
        let r = solve_increasing(|x| (if x < 1.0 { -2.0 } else { x - 3.0 }, if x < 1.0 { 0.0 } else { 1.0 }), -5.0, 0.5, 1e-12, 1e-12);
        assert!((r.x - 3.0).abs() < 1e-10);
    }
}
