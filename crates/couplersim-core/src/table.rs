//! Piecewise-linear lookup tables (the paper's "lookup table" form of the characteristic curves)
//! and the 2-D force map of the hydraulic buffer.
use crate::error::{Result, SimError};

/// `xs.partition_point(pred)` for a predicate that holds on a leading run of `xs` (`k <= x` or
/// `k < x` on sorted knots), found by walking from where the knot for `x` would sit on an even
/// grid of step `1 / inv_step`. On the usual evenly spaced tables that is the answer or next
/// to it; the walk keeps it exact on any grid.
#[inline]
fn walk_partition(xs: &[f64], inv_step: f64, x: f64, pred: impl Fn(f64) -> bool) -> usize {
    let n = xs.len();
    // `as` saturates and maps NaN to 0
    let mut g = ((x - xs[0]) * inv_step + 1.0).clamp(0.0, n as f64) as usize;
    while g < n && pred(xs[g]) {
        g += 1;
    }
    while g > 0 && !pred(xs[g - 1]) {
        g -= 1;
    }
    g
}

/// 1 / (mean step) of a grid, 0 when it does not rise (the walk then starts at the front).
fn inv_mean_step(v: &[f64]) -> f64 {
    let span = v[v.len() - 1] - v[0];
    if span > 0.0 {
        (v.len() - 1) as f64 / span
    } else {
        0.0
    }
}

/// y(x), piecewise linear between knots, linear extrapolation with the end slopes.
/// Knots are strictly increasing in x. `cum` holds the exact integral of y from x[0] to each knot,
/// so integrals and stored-energy figures are exact for the interpolated curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    x: Vec<f64>,
    y: Vec<f64>,
    cum: Vec<f64>,
    /// slope of each segment (no division per evaluation)
    k: Vec<f64>,
    /// search hints: 1 / mean knot step in x and in y
    inv_dx: f64,
    inv_dy: f64,
    /// relative change of slope at each knot (0 at the two ends, whose segments extrapolate),
    /// and the largest of them
    bend: Vec<f64>,
    max_bend: f64,
    /// every segment rises ([`Table::is_increasing`])
    increasing: bool,
    /// where the last falling segment ends ([`Table::falls_until`])
    falls_until: f64,
}

/// Relative change between two slopes: |b − a| / max(|a|, |b|) (0 when equal).
pub fn slope_change(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (b - a).abs() / a.abs().max(b.abs())
    }
}

/// How many of the knots `bend[..upto]` change the slope by more than `min_change`: the index
/// of the piece between two kinks that holds a point past those knots.
#[inline]
pub fn kinks_before(bend: &[f64], upto: usize, min_change: f64) -> u32 {
    bend[..upto.min(bend.len())].iter().filter(|&&b| b > min_change).count() as u32
}

/// The knots (lo, hi) that bound the piece between kinks (the knots of `bend` above
/// `min_change`) holding segment `seg`: the nearest kink at or below knot `seg` and the
/// nearest above it, else the ends.
#[inline]
pub fn kink_piece(bend: &[f64], seg: usize, min_change: f64) -> (usize, usize) {
    let n = bend.len();
    let lo = (1..=seg).rev().find(|&i| bend[i] > min_change).unwrap_or(0);
    let hi = (seg + 1..n - 1).find(|&i| bend[i] > min_change).unwrap_or(n - 1);
    (lo, hi)
}

impl Table {
    pub fn new(x: Vec<f64>, y: Vec<f64>, path: &str) -> Result<Self> {
        if x.len() != y.len() {
            return Err(SimError::invalid(path, format!("x has {} points but y has {}", x.len(), y.len())));
        }
        if x.len() < 2 {
            return Err(SimError::invalid(path, "a curve needs at least 2 points"));
        }
        for (i, (a, b)) in x.iter().zip(&y).enumerate() {
            if !a.is_finite() || !b.is_finite() {
                return Err(SimError::invalid(path, format!("point {i} ({a}, {b}) is not finite")));
            }
        }
        for i in 1..x.len() {
            if x[i] <= x[i - 1] {
                return Err(SimError::invalid(
                    path,
                    format!("x must be strictly increasing, but x[{}] = {} follows x[{}] = {}", i, x[i], i - 1, x[i - 1]),
                ));
            }
        }
        let mut cum = vec![0.0; x.len()];
        for i in 1..x.len() {
            cum[i] = cum[i - 1] + 0.5 * (y[i] + y[i - 1]) * (x[i] - x[i - 1]);
        }
        let k: Vec<f64> = x.windows(2).zip(y.windows(2)).map(|(x, y)| (y[1] - y[0]) / (x[1] - x[0])).collect();
        let mut bend = vec![0.0; x.len()];
        for i in 1..x.len() - 1 {
            bend[i] = slope_change(k[i - 1], k[i]);
        }
        let (inv_dx, inv_dy) = (inv_mean_step(&x), inv_mean_step(&y));
        let max_bend = bend.iter().fold(0.0, |a: f64, &b| a.max(b));
        let increasing = k.iter().all(|&k| k > 0.0);
        // (the last segment extrapolates: falling, it falls for ever)
        let falls_until = match k.iter().rposition(|&k| k < 0.0) {
            Some(i) if i + 2 == x.len() => f64::INFINITY,
            Some(i) => x[i + 1],
            None => f64::NEG_INFINITY,
        };
        Ok(Table { x, y, cum, k, inv_dx, inv_dy, bend, max_bend, increasing, falls_until })
    }

    pub fn xs(&self) -> &[f64] {
        &self.x
    }
    pub fn ys(&self) -> &[f64] {
        &self.y
    }
    pub fn x_min(&self) -> f64 {
        self.x[0]
    }
    pub fn x_max(&self) -> f64 {
        *self.x.last().unwrap()
    }

    /// Relative change of slope at each knot (see [`slope_change`]; 0 at the ends).
    pub fn bends(&self) -> &[f64] {
        &self.bend
    }

    /// The largest of [`Table::bends`]: a curve bent less than a threshold everywhere has no
    /// kink to look for.
    #[inline]
    pub fn max_bend(&self) -> f64 {
        self.max_bend
    }

    /// Index of the piece of the curve holding x between the kinks, the knots where the slope
    /// changes by more than `min_change` (with 0: every knot where it changes at all).
    #[inline]
    pub fn kink_seg(&self, x: f64, min_change: f64) -> u32 {
        kinks_before(&self.bend, self.seg(x) + 1, min_change)
    }

    /// Do x and x2 lie on the same piece of [`Table::kink_seg`] (no kink between them)?
    /// The same answer as comparing the two indices, without counting kinks from the start.
    #[inline]
    pub fn same_piece(&self, x: f64, x2: f64, min_change: f64) -> bool {
        let (a, b) = (self.seg(x), self.seg(x2));
        a == b || !self.bend[a.min(b) + 1..=a.max(b)].iter().any(|&k| k > min_change)
    }

    /// Index i of the segment [x_i, x_{i+1}] used for x (end segments extrapolate).
    #[inline]
    pub fn seg(&self, x: f64) -> usize {
        let n = self.x.len();
        if x <= self.x[1] {
            return 0;
        }
        if x >= self.x[n - 2] {
            return n - 2;
        }
        // first knot > x
        walk_partition(&self.x, self.inv_dx, x, |k| k <= x) - 1
    }

    #[inline]
    pub fn eval(&self, x: f64) -> f64 {
        let i = self.seg(x);
        self.y[i] + (x - self.x[i]) * self.k[i]
    }

    /// Slope of segment i.
    #[inline]
    pub fn seg_slope(&self, i: usize) -> f64 {
        self.k[i]
    }

    #[inline]
    pub fn slope(&self, x: f64) -> f64 {
        self.k[self.seg(x)]
    }

    /// The curve on the piece between knots `piece` (lo, hi), continued beyond it as the
    /// straight lines of its end segments: y(x).
    pub fn piece_eval(&self, piece: (u32, u32), x: f64) -> f64 {
        let (lo, hi) = (piece.0 as usize, piece.1 as usize);
        let (a, b) = (self.x[lo], self.x[hi]);
        if x < a {
            self.eval(a) + self.k[lo] * (x - a)
        } else if x > b {
            self.eval(b) + self.k[hi - 1] * (x - b)
        } else {
            self.eval(x)
        }
    }

    /// The slope of [`Table::piece_eval`] at x (ahead of x at a knot).
    pub fn piece_slope(&self, piece: (u32, u32), x: f64) -> f64 {
        let (lo, hi) = (piece.0 as usize, piece.1 as usize);
        self.k[self.seg(x).clamp(lo, hi - 1)]
    }

    /// Inverse of [`Table::piece_eval`] on a piece whose slopes are all positive (the rest of
    /// the curve may fall): x at y, and dx/dy there.
    pub fn piece_inverse(&self, piece: (u32, u32), y: f64) -> (f64, f64) {
        let (lo, hi) = (piece.0 as usize, piece.1 as usize);
        // the last segment of the piece that starts at or below y (the first one below it)
        let (mut a, mut b) = (lo, hi - 1);
        while a < b {
            let m = (a + b).div_ceil(2);
            if self.y[m] <= y {
                a = m;
            } else {
                b = m - 1;
            }
        }
        (self.x[a] + (y - self.y[a]) / self.k[a], 1.0 / self.k[a])
    }

    /// Exact integral of the interpolant from x[0] to x.
    pub fn antiderivative(&self, x: f64) -> f64 {
        let i = self.seg(x);
        let xi = self.x[i];
        let yi = self.y[i];
        let s = self.k[i];
        let dx = x - xi;
        self.cum[i] + yi * dx + 0.5 * s * dx * dx
    }

    /// Exact integral of the interpolant over [a, b].
    pub fn integral(&self, a: f64, b: f64) -> f64 {
        self.antiderivative(b) - self.antiderivative(a)
    }

    pub fn is_nondecreasing(&self) -> bool {
        self.y.windows(2).all(|w| w[1] >= w[0])
    }
    /// The end of the last segment whose slope is negative (infinite where that is the last,
    /// extrapolated segment; −infinity where none falls): the curve does not fall beyond it.
    #[inline]
    pub fn falls_until(&self) -> f64 {
        self.falls_until
    }

    /// Where the curve starts to fall at or beyond x0: x0 itself on a falling segment, else
    /// the first knot beyond which a segment falls; None where none falls ahead.
    pub fn fall_start(&self, x0: f64) -> Option<f64> {
        let i = self.seg(x0);
        if self.k[i] < 0.0 {
            return Some(x0);
        }
        (i + 1..self.k.len()).find(|&j| self.k[j] < 0.0).map(|j| self.x[j])
    }

    /// Does every segment rise (a positive slope)?
    #[inline]
    pub fn is_increasing(&self) -> bool {
        self.increasing
    }

    /// Smallest x >= x0 with y(x) >= target, or None when the curve (including the
    /// extrapolated last segment) never reaches it. Works for curves that are not monotone
    /// (a softening plateau), which is what a force-controlled return mapping needs.
    pub fn first_reach(&self, x0: f64, target: f64) -> Option<f64> {
        let y0 = self.eval(x0);
        if y0 >= target {
            return Some(x0);
        }
        let n = self.x.len();
        let mut xa = x0;
        let mut ya = y0;
        let mut i = self.seg(x0);
        loop {
            let (xb, yb) = if i + 1 < n - 1 { (self.x[i + 1], self.y[i + 1]) } else { (f64::INFINITY, f64::NAN) };
            if xb.is_infinite() {
                // last (extrapolated) segment
                let s = self.slope(self.x[n - 1]);
                if s > 0.0 {
                    return Some(xa + (target - ya) / s);
                }
                return None;
            }
            if yb >= target {
                return Some(xa + (target - ya) * (xb - xa) / (yb - ya));
            }
            xa = xb;
            ya = yb;
            i += 1;
        }
    }

    /// Inverse of a non-decreasing curve: smallest x with y(x) >= target, extrapolating the end
    /// segments. For a flat end segment that never reaches the target, returns +inf / -inf.
    pub fn inverse(&self, target: f64) -> f64 {
        let n = self.y.len();
        if target <= self.y[0] {
            let s = (self.y[1] - self.y[0]) / (self.x[1] - self.x[0]);
            return if s > 0.0 { self.x[0] + (target - self.y[0]) / s } else if target == self.y[0] { self.x[0] } else { f64::NEG_INFINITY };
        }
        if target > self.y[n - 1] {
            let s = (self.y[n - 1] - self.y[n - 2]) / (self.x[n - 1] - self.x[n - 2]);
            return if s > 0.0 { self.x[n - 1] + (target - self.y[n - 1]) / s } else { f64::INFINITY };
        }
        let j = walk_partition(&self.y, self.inv_dy, target, |v| v < target); // first y >= target, j >= 1
        let (x0, x1, y0, y1) = (self.x[j - 1], self.x[j], self.y[j - 1], self.y[j]);
        if y1 == y0 {
            x1
        } else {
            x0 + (target - y0) * (x1 - x0) / (y1 - y0)
        }
    }
}

/// Force map F(s, v) of a hydraulic buffer: one stroke table per tabulated velocity v_j >= 0
/// (all on the same stroke grid), bilinear interpolation.
/// Velocities above the last column are extended by `VelocityExtrapolation`.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceMap {
    pub strokes: Vec<f64>,
    pub velocities: Vec<f64>,
    /// forces[j][i] at velocities[j], strokes[i]
    pub forces: Vec<Vec<f64>>,
    pub extrapolation: VelocityExtrapolation,
    /// search hints: 1 / mean step of the stroke and of the velocity grid
    inv_ds: f64,
    inv_dv: f64,
    /// largest relative change of slope across each stroke knot (over all velocity rows) and
    /// each velocity knot (over all strokes); the end knots count as kinks (infinite)
    pub stroke_bend: Vec<f64>,
    pub velocity_bend: Vec<f64>,
}

/// How the map is extended beyond the highest tabulated velocity v_n.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VelocityExtrapolation {
    /// F(s, v) = F(s, v_n) for v > v_n (saturating; the inverse is unbounded above it).
    Clamp,
    /// Linear continuation of the last two velocity columns.
    Linear,
    /// Orifice law: the damping part F(s,v) - F(s,0) grows with (v / v_n)^2.
    Quadratic,
}

impl ForceMap {
    pub fn new(strokes: Vec<f64>, velocities: Vec<f64>, forces: Vec<Vec<f64>>, extrapolation: VelocityExtrapolation, path: &str) -> Result<Self> {
        if strokes.len() < 2 || velocities.len() < 2 {
            return Err(SimError::invalid(path, "the force map needs at least 2 strokes and 2 velocities"));
        }
        if velocities[0] != 0.0 {
            return Err(SimError::invalid(path, format!("the first velocity must be 0 (the static/return force), got {}", velocities[0])));
        }
        for w in strokes.windows(2) {
            if w[1] <= w[0] {
                return Err(SimError::invalid(path, "strokes must be strictly increasing"));
            }
        }
        for w in velocities.windows(2) {
            if w[1] <= w[0] {
                return Err(SimError::invalid(path, "velocities must be strictly increasing"));
            }
        }
        if forces.len() != velocities.len() {
            return Err(SimError::invalid(path, format!("{} force rows for {} velocities", forces.len(), velocities.len())));
        }
        for (j, row) in forces.iter().enumerate() {
            if row.len() != strokes.len() {
                return Err(SimError::invalid(path, format!("force row {j} has {} values for {} strokes", row.len(), strokes.len())));
            }
            if row.iter().any(|f| !f.is_finite()) {
                return Err(SimError::invalid(path, format!("force row {j} has a non-finite value")));
            }
            if j > 0 {
                for i in 0..strokes.len() {
                    if row[i] <= forces[j - 1][i] {
                        return Err(SimError::invalid(
                            path,
                            format!(
                                "force must increase with velocity: at stroke {} the force at v = {} ({}) is not above that at v = {} ({})",
                                strokes[i], velocities[j], row[i], velocities[j - 1], forces[j - 1][i]
                            ),
                        ));
                    }
                }
            }
        }
        let (inv_ds, inv_dv) = (inv_mean_step(&strokes), inv_mean_step(&velocities));
        let (n, m) = (strokes.len(), velocities.len());
        let mut stroke_bend = vec![f64::INFINITY; n];
        for i in 1..n - 1 {
            let at = |j: usize| {
                let r = &forces[j];
                let left = (r[i] - r[i - 1]) / (strokes[i] - strokes[i - 1]);
                let right = (r[i + 1] - r[i]) / (strokes[i + 1] - strokes[i]);
                slope_change(left, right)
            };
            stroke_bend[i] = (0..m).map(at).fold(0.0, f64::max);
        }
        let mut velocity_bend = vec![f64::INFINITY; m];
        for j in 1..m - 1 {
            let at = |i: usize| {
                let left = (forces[j][i] - forces[j - 1][i]) / (velocities[j] - velocities[j - 1]);
                let right = (forces[j + 1][i] - forces[j][i]) / (velocities[j + 1] - velocities[j]);
                slope_change(left, right)
            };
            velocity_bend[j] = (0..n).map(at).fold(0.0, f64::max);
        }
        Ok(ForceMap { strokes, velocities, forces, extrapolation, inv_ds, inv_dv, stroke_bend, velocity_bend })
    }

    #[inline]
    fn stroke_weights(&self, s: f64) -> (usize, f64) {
        let n = self.strokes.len();
        let s = s.clamp(self.strokes[0], self.strokes[n - 1]);
        let i = walk_partition(&self.strokes, self.inv_ds, s, |k| k <= s).clamp(1, n - 1) - 1;
        let t = (s - self.strokes[i]) / (self.strokes[i + 1] - self.strokes[i]);
        (i, t)
    }

    #[inline]
    fn column(&self, j: usize, i: usize, t: f64) -> f64 {
        let r = &self.forces[j];
        r[i] + t * (r[i + 1] - r[i])
    }

    /// Static (zero-velocity) force at stroke s: preload plus return spring.
    pub fn static_force(&self, s: f64) -> f64 {
        let (i, t) = self.stroke_weights(s);
        self.column(0, i, t)
    }

    /// F(s, v) for v >= 0. Stroke is clamped to the tabulated range.
    pub fn force(&self, s: f64, v: f64) -> f64 {
        let (i, t) = self.stroke_weights(s);
        let m = self.velocities.len();
        let v = v.max(0.0);
        if v <= self.velocities[m - 1] {
            let j = walk_partition(&self.velocities, self.inv_dv, v, |k| k <= v).clamp(1, m - 1) - 1;
            let u = (v - self.velocities[j]) / (self.velocities[j + 1] - self.velocities[j]);
            let a = self.column(j, i, t);
            let b = self.column(j + 1, i, t);
            return a + u * (b - a);
        }
        let vn = self.velocities[m - 1];
        let fn_ = self.column(m - 1, i, t);
        match self.extrapolation {
            VelocityExtrapolation::Clamp => fn_,
            VelocityExtrapolation::Linear => {
                let vp = self.velocities[m - 2];
                let fp = self.column(m - 2, i, t);
                fn_ + (fn_ - fp) / (vn - vp) * (v - vn)
            }
            VelocityExtrapolation::Quadratic => {
                let f0 = self.column(0, i, t);
                f0 + (fn_ - f0) * (v / vn) * (v / vn)
            }
        }
    }

    /// Velocity v >= 0 with F(s, v) = f, for f >= static_force(s). Returns +inf when the
    /// clamped map cannot reach f.
    pub fn velocity_for_force(&self, s: f64, f: f64) -> f64 {
        let (i, t) = self.stroke_weights(s);
        let m = self.velocities.len();
        let f0 = self.column(0, i, t);
        if f <= f0 {
            return 0.0;
        }
        let mut prev = f0;
        for j in 1..m {
            let fj = self.column(j, i, t);
            if f <= fj {
                let (va, vb) = (self.velocities[j - 1], self.velocities[j]);
                return va + (f - prev) / (fj - prev) * (vb - va);
            }
            prev = fj;
        }
        let vn = self.velocities[m - 1];
        let fn_ = prev;
        match self.extrapolation {
            VelocityExtrapolation::Clamp => f64::INFINITY,
            VelocityExtrapolation::Linear => {
                let fp = self.column(m - 2, i, t);
                vn + (f - fn_) * (vn - self.velocities[m - 2]) / (fn_ - fp)
            }
            VelocityExtrapolation::Quadratic => vn * ((f - f0) / (fn_ - f0)).sqrt(),
        }
    }

    /// Exact integral of the static force over [0, s] along the stroke grid.
    pub fn static_energy(&self, s: f64) -> f64 {
        let n = self.strokes.len();
        let s = s.clamp(self.strokes[0], self.strokes[n - 1]);
        let r = &self.forces[0];
        let mut e = 0.0;
        for i in 0..n - 1 {
            let (a, b) = (self.strokes[i], self.strokes[i + 1]);
            if s <= a {
                break;
            }
            let hi = s.min(b);
            let fa = r[i];
            let fh = r[i] + (r[i + 1] - r[i]) * (hi - a) / (b - a);
            e += 0.5 * (fa + fh) * (hi - a);
        }
        e
    }

    /// Indices of the stroke and velocity cells holding (s, v): the kinks of the bilinear map.
    pub fn cell(&self, s: f64, v: f64) -> (usize, usize) {
        let i = walk_partition(&self.strokes, self.inv_ds, s, |k| k <= s);
        let j = walk_partition(&self.velocities, self.inv_dv, v, |k| k <= v);
        (i, j)
    }

    /// [`ForceMap::cell`] counting only the knots where the slope changes by more than
    /// `min_change` (see [`Table::kink_seg`]).
    pub fn kink_cell(&self, s: f64, v: f64, min_change: f64) -> (u32, u32) {
        let (i, j) = self.cell(s, v);
        (kinks_before(&self.stroke_bend, i, min_change), kinks_before(&self.velocity_bend, j, min_change))
    }

    pub fn max_stroke(&self) -> f64 {
        *self.strokes.last().unwrap()
    }

    /// The piece of the map between kinks (see [`ForceMap::kink_cell`]) that holds (s, v):
    /// the knots that bound it in stroke and in velocity, (lo, hi) each. None outside the
    /// tabulated strokes and velocities (where the map holds or extends its end values).
    pub fn piece(&self, s: f64, v: f64, min_change: f64) -> Option<((usize, usize), (usize, usize))> {
        let (n, m) = (self.strokes.len(), self.velocities.len());
        if !(self.strokes[0] <= s && s <= self.strokes[n - 1] && 0.0 <= v && v <= self.velocities[m - 1]) {
            return None;
        }
        let (i, j) = self.cell(s, v);
        Some((kink_piece(&self.stroke_bend, (i.max(1) - 1).min(n - 2), min_change), kink_piece(&self.velocity_bend, (j.max(1) - 1).min(m - 2), min_change)))
    }

    /// The stroke cell of s among the knots `strokes` (lo, hi), and where s lies in it, as a
    /// fraction not bounded to [0, 1]: the cells at the ends of the piece extend beyond it.
    #[inline]
    fn piece_weights(&self, strokes: (usize, usize), s: f64) -> (usize, f64) {
        let i = (walk_partition(&self.strokes, self.inv_ds, s, |k| k <= s).max(1) - 1).clamp(strokes.0, strokes.1 - 1);
        (i, (s - self.strokes[i]) / (self.strokes[i + 1] - self.strokes[i]))
    }

    /// [`ForceMap::static_force`] on the piece of strokes `strokes` (knots lo, hi), its end
    /// cells continued linearly beyond it.
    pub fn piece_static_force(&self, strokes: (usize, usize), s: f64) -> f64 {
        let (i, t) = self.piece_weights(strokes, s);
        self.column(0, i, t)
    }

    /// [`ForceMap::force`] on the piece `strokes` × `rows` (knots lo, hi of each), continued
    /// beyond it by the cells at its ends (bilinear): the inverse of
    /// [`ForceMap::piece_velocity_for_force`].
    pub fn piece_force(&self, strokes: (usize, usize), rows: (usize, usize), s: f64, v: f64) -> f64 {
        let (i, t) = self.piece_weights(strokes, s);
        let j = (walk_partition(&self.velocities, self.inv_dv, v, |k| k <= v).max(1) - 1).clamp(rows.0, rows.1 - 1);
        let u = (v - self.velocities[j]) / (self.velocities[j + 1] - self.velocities[j]);
        let (a, b) = (self.column(j, i, t), self.column(j + 1, i, t));
        a + u * (b - a)
    }

    /// [`ForceMap::velocity_for_force`] on the piece `strokes` × `rows` (knots lo, hi of each),
    /// continued beyond it by the cells at its ends, linear in force and in stroke: the same
    /// inside the piece, and smooth (no knot, no end stop) outside it.
    pub fn piece_velocity_for_force(&self, strokes: (usize, usize), rows: (usize, usize), s: f64, f: f64) -> f64 {
        let (i, t) = self.piece_weights(strokes, s);
        let mut j = rows.0;
        let mut fa = self.column(j, i, t);
        loop {
            let fb = self.column(j + 1, i, t);
            if f <= fb || j + 1 >= rows.1 {
                let (va, vb) = (self.velocities[j], self.velocities[j + 1]);
                return va + (f - fa) / (fb - fa) * (vb - va);
            }
            (j, fa) = (j + 1, fb);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t() -> Table {
        Table::new(vec![0.0, 1.0, 3.0], vec![0.0, 2.0, 3.0], "t").unwrap()
    }

    #[test]
    fn bends_and_kink_segments() {
        // slopes 2, then 0.5: the middle knot bends the curve by 75 %
        let t = t();
        assert_eq!(t.bends(), &[0.0, 0.75, 0.0]);
        assert_eq!((t.kink_seg(0.5, 0.0), t.kink_seg(2.0, 0.0)), (0, 1));
        assert_eq!((t.kink_seg(0.5, 0.8), t.kink_seg(2.0, 0.8)), (0, 0));
        // same_piece agrees with comparing the pieces, for every pair of points and threshold
        let xs = [-1.0, 0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 9.0];
        for c in [0.0, 0.5, 0.8] {
            for &a in &xs {
                for &b in &xs {
                    assert_eq!(t.same_piece(a, b, c), t.kink_seg(a, c) == t.kink_seg(b, c), "{a} {b} {c}");
                }
            }
        }
        // a straight line sampled at several knots has no kink
        let line = Table::new(vec![0.0, 1.0, 2.0, 4.0], vec![1.0, 3.0, 5.0, 9.0], "line").unwrap();
        assert!(line.bends().iter().all(|&b| b.abs() < 1e-15));
        assert_eq!(line.kink_seg(3.0, 0.0), 0);
        assert_eq!(slope_change(-1.0, 1.0), 2.0);
        assert_eq!(slope_change(0.0, 0.0), 0.0);
    }

    #[test]
    fn force_map_bends() {
        // stroke slopes 10, 10 / 10, 30 / 10, 40 at v = 0 / 1 / 2 (bends 0, 2/3, 3/4); velocity
        // slopes 5, 5 / 5, 5 / 25, 15 at strokes 0 / 1 / 2 (bends 0, 0, 0.4)
        let m = ForceMap::new(
            vec![0.0, 1.0, 2.0],
            vec![0.0, 1.0, 2.0],
            vec![vec![0.0, 10.0, 20.0], vec![5.0, 15.0, 45.0], vec![10.0, 20.0, 60.0]],
            VelocityExtrapolation::Linear,
            "m",
        )
        .unwrap();
        assert!(m.stroke_bend[0].is_infinite() && m.stroke_bend[2].is_infinite());
        assert!((m.stroke_bend[1] - 0.75).abs() < 1e-12, "{:?}", m.stroke_bend);
        assert!((m.velocity_bend[1] - 0.4).abs() < 1e-12, "{:?}", m.velocity_bend);
        assert_eq!(m.kink_cell(1.5, 1.5, 0.0), (2, 2));
        assert_eq!(m.kink_cell(1.5, 1.5, 0.5), (2, 1));
        assert_eq!(m.kink_cell(1.5, 1.5, 0.8), (1, 1));
    }

    #[test]
    fn eval_interpolates_and_extrapolates() {
        let t = t();
        assert_eq!(t.eval(0.5), 1.0);
        assert_eq!(t.eval(2.0), 2.5);
        assert_eq!(t.eval(5.0), 4.0); // slope 0.5 beyond the last knot
        assert_eq!(t.eval(-1.0), -2.0);
    }

    #[test]
    fn integral_is_exact_for_the_interpolant() {
        let t = t();
        // 0..1: triangle area 1; 1..3: trapezoid (2+3)/2*2 = 5
        assert!((t.integral(0.0, 3.0) - 6.0).abs() < 1e-14);
        assert!((t.integral(0.5, 2.0) - (0.75 + 2.25)).abs() < 1e-14);
        assert!((t.integral(2.0, 0.5) + 3.0).abs() < 1e-14);
    }

    #[test]
    fn inverse_round_trips() {
        let t = t();
        for &x in &[-0.5, 0.0, 0.3, 1.0, 2.2, 4.0] {
            assert!((t.inverse(t.eval(x)) - x).abs() < 1e-12, "x = {x}");
        }
    }

    #[test]
    fn first_reach_on_softening_curve() {
        let y = Table::new(vec![0.0, 1.0, 2.0, 3.0], vec![10.0, 8.0, 8.0, 12.0], "y").unwrap();
        assert_eq!(y.first_reach(0.0, 9.0), Some(0.0));
        // y(0.5) = 9 already reaches 9 (smallest x >= x0 with y >= target is x0 itself) …
        assert_eq!(y.first_reach(0.5, 9.0), Some(0.5));
        // … from 0.75 (y = 8.5) the softening curve first climbs back to 9 at 2 + 1/4
        assert!((y.first_reach(0.75, 9.0).unwrap() - 2.25).abs() < 1e-12);
        assert!((y.first_reach(2.5, 20.0).unwrap() - 5.0).abs() < 1e-12);
    }

    #[test]
    fn a_curve_falls_until_the_end_of_its_last_falling_segment() {
        let t = |y: Vec<f64>| Table::new(vec![0.0, 1.0, 2.0, 3.0], y, "y").unwrap().falls_until();
        assert_eq!(t(vec![10.0, 8.0, 8.0, 12.0]), 1.0);
        assert_eq!(t(vec![10.0, 12.0, 8.0, 12.0]), 2.0);
        assert_eq!(t(vec![10.0, 12.0, 12.0, 11.0]), f64::INFINITY);
        assert_eq!(t(vec![10.0, 10.0, 11.0, 12.0]), f64::NEG_INFINITY);
    }

    #[test]
    fn rejects_unsorted_x() {
        let e = Table::new(vec![0.0, 2.0, 1.0], vec![0.0, 1.0, 2.0], "rubber.loading").unwrap_err();
        assert!(e.to_string().contains("rubber.loading"));
        assert!(e.to_string().contains("strictly increasing"));
    }

    #[test]
    fn force_map_round_trip_and_extrapolation() {
        let m = ForceMap::new(
            vec![0.0, 0.1],
            vec![0.0, 1.0, 2.0],
            vec![vec![10.0, 20.0], vec![30.0, 40.0], vec![50.0, 80.0]],
            VelocityExtrapolation::Quadratic,
            "h",
        )
        .unwrap();
        assert_eq!(m.force(0.05, 0.0), 15.0);
        assert_eq!(m.force(0.05, 1.5), 0.5 * 35.0 + 0.5 * 65.0);
        // quadratic beyond v = 2: F0 + (F2 - F0) (v/2)^2
        assert!((m.force(0.0, 4.0) - (10.0 + 40.0 * 4.0)).abs() < 1e-12);
        for &v in &[0.3, 1.0, 1.7, 3.0, 6.0] {
            let f = m.force(0.03, v);
            assert!((m.velocity_for_force(0.03, f) - v).abs() < 1e-12, "v = {v}");
        }
        assert!((m.static_energy(0.1) - 1.5).abs() < 1e-14);
    }

    /// The largest bend and whether the curve rises everywhere, kept with the table, are those
    /// of its knots and segments.
    #[test]
    fn max_bend_and_increasing_are_those_of_the_knots() {
        let t = |x: &[f64], y: &[f64]| Table::new(x.to_vec(), y.to_vec(), "t").unwrap();
        for (tab, bend, rising) in [
            (t(&[0.0, 1.0, 2.0], &[0.0, 1.0, 2.0]), 0.0, true),
            (t(&[0.0, 1.0, 2.0, 3.0], &[0.0, 1.0, 3.0, 4.0]), 0.5, true),
            (t(&[0.0, 1.0, 2.0, 3.0], &[0.0, 1.0, 1.0, 2.0]), 1.0, false),
            (t(&[0.0, 1.0], &[2.0, 1.0]), 0.0, false),
        ] {
            assert_eq!(tab.max_bend(), tab.bends().iter().cloned().fold(0.0, f64::max));
            assert_eq!(tab.max_bend(), bend);
            assert_eq!(tab.is_increasing(), rising);
            assert_eq!(tab.is_increasing(), (0..tab.xs().len() - 1).all(|i| tab.seg_slope(i) > 0.0));
        }
    }

    #[test]
    fn walk_partition_is_partition_point() {
        let grids: [&[f64]; 4] = [&[0.0, 1.0, 2.0, 3.0, 4.0], &[0.0, 0.04, 0.06, 0.14, 0.34], &[0.0, 1.0, 1.0, 1.0, 5.0], &[2.0, 2.0]];
        for g in grids {
            let inv = inv_mean_step(g);
            for k in -20..=140 {
                let x = k as f64 * 0.05 - 0.5;
                assert_eq!(walk_partition(g, inv, x, |v| v <= x), g.partition_point(|&v| v <= x), "{g:?} <= {x}");
                assert_eq!(walk_partition(g, inv, x, |v| v < x), g.partition_point(|&v| v < x), "{g:?} < {x}");
            }
            for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300] {
                assert_eq!(walk_partition(g, inv, x, |v| v <= x), g.partition_point(|&v| v <= x), "{g:?} <= {x}");
            }
        }
    }
}
