//! The optimality measure of [`super::optimize_velocities`] at nonsmooth points.
//!
//! `Σ T_i` is not differentiable where a segment flies at full thrust in one fixed direction
//! `d` (a *saturated* segment: the first legs of a row of collinear waypoints, accelerating
//! as hard as it can, and the last ones, braking). Its trajectory is then the same for a
//! whole line of costates: with the thrust direction `w(t)/‖w(t)‖ = d` the costate line is
//! `w(t) = ρ(t) d` for any linear `ρ ≥ 0` on `[0, T]`. Normalised by `H = 0`, the limiting
//! gradients of `T` with respect to `(v_0, v_f)` are `(−α d, β d)` with
//!
//! ```text
//! α (d·v_f) − β (d·v_0) = T,    α ≥ 0,  β ≥ 0
//! ```
//!
//! (from `H(0) = 1 + p·v_0 + q(0)·(A d + g) = 0` with `q(0) = −α d`, `p = (β − α) d / T`, and
//! `d·v_f = d·v_0 + T (A + d·g)`). A solve returns a costate on that line, whichever its
//! iteration met (not always with `α, β ≥ 0`); the costate jump computed from it can be large
//! at a plan that is optimal (a row of collinear waypoints, rest to rest, has jumps of `0.32`
//! there). One-sided differences around such a segment show the rest of the local picture:
//! every direction with `e·d > 0` at its end leaves the fast branch's domain (a cliff, or a
//! `√δ` wall from rest), and along the edge `T` changes only at second order, so the family's
//! unbounded ray is the normal cone and a residual across `d` is a true descent direction.
//!
//! The measure is `accel_max · max_j ‖r_j‖` for the residuals `r_j` at the interior waypoints
//! that minimise `Σ ‖r_j‖²` over the members of every saturated segment's family and the
//! normal cones of the active speed caps (`r_j = ∇_j + μ_j v̂_j`, `μ_j ≥ 0`): the norm of one
//! element of the generalised gradient plus normal cone, so an upper bound on the distance
//! from zero to that set. It is a bound-constrained linear least-squares problem in one
//! parameter per saturated segment and one per capped waypoint, banded along the path, and is
//! solved exactly by a primal active-set method on block-tridiagonal normal equations.
//!
//! Which segments count as saturated: the mean acceleration `(v_f − v_0)/T − g` has norm
//! `accel_max (1 − δ)` with `δ ≤` [`SATURATION`]. The mean of thrusts within the ball has
//! norm `accel_max` only if the thrust is that constant vector almost everywhere (the ball is
//! strictly convex), so `δ` measures how far the segment is from flying one constant thrust.

use super::{WaypointProblem, CAP_ROUNDING};
use crate::linalg::solve_block_tridiagonal;
use crate::{Segment, Vec3};
use nalgebra::Matrix3;

/// Largest deficit `δ = 1 − ‖(v_f − v_0)/T − g‖ / accel_max` of a saturated segment: 100
/// times the gauge tolerance (1e-13) to which every segment time is certified, so that
/// segments at full thrust count whatever the rounding of their solve. A thrust direction
/// sweeping an angle θ evenly has `δ ≈ θ²/24`: this admits sweeps below ~1.5e-5 rad (a
/// deficit of 1e-7 is ~1.5e-3 rad, and does not count).
pub(crate) const SATURATION: f64 = 1e-11;

/// Active-set passes at most, per variable: each pass fixes or frees one variable.
const PASSES_PER_VARIABLE: usize = 3;

/// Tikhonov weight of the normal equations, relative to their largest diagonal entry: far
/// below the rounding of the residuals, enough to keep a variable without influence (a
/// family parallel to a fixed velocity) from making them singular.
const REGULARISATION: f64 = 1e-14;

/// A bounded scalar variable of the least-squares problem.
#[derive(Clone, Copy)]
struct Var {
    lo: f64,
    hi: f64,
}

/// One saturated segment's family: gradient at its start `c_start + s·b`, at its end
/// `c_end + s·a`, for `s ∈ [lo, hi]`.
struct Family {
    c_start: Vec3,
    b: Vec3,
    c_end: Vec3,
    a: Vec3,
    var: Var,
}

/// The family of a segment at full thrust, or `None` if it is not saturated (or its family
/// is degenerate, when its velocities are both perpendicular to the thrust).
fn family(p: &WaypointProblem, v0: &Vec3, v1: &Vec3, seg: &Segment) -> Option<Family> {
    let t = seg.duration();
    let mean = (v1 - v0) / t - p.gravity;
    let norm = mean.norm();
    let saturated = t > 0.0 && (1.0 - norm / p.accel_max).is_finite();
    if !saturated || 1.0 - norm / p.accel_max > SATURATION {
        return None;
    }
    let d = mean / norm;
    let (e0, e1) = (d.dot(v0), d.dot(v1));
    let n2 = e0 * e0 + e1 * e1;
    if !(n2 > 0.0 && n2.is_finite()) {
        return None;
    }
    let n = n2.sqrt();
    // (α, β) = P0 + s (e0, e1)/n, with P0 = T (e1, −e0)/n² on the line α e1 − β e0 = T.
    let (pa, pb) = (t * e1 / n2, -t * e0 / n2);
    let (da, db) = (e0 / n, e1 / n);
    let mut var = Var {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };
    for (p0, dp) in [(pa, da), (pb, db)] {
        // p0 + s dp ≥ 0
        if dp > 0.0 {
            var.lo = var.lo.max(-p0 / dp);
        } else if dp < 0.0 {
            var.hi = var.hi.min(-p0 / dp);
        } else if p0 < 0.0 {
            return None;
        }
    }
    (var.lo <= var.hi).then(|| Family {
        c_start: -d * pa,
        b: -d * da,
        c_end: d * pb,
        a: d * db,
        var,
    })
}

/// The measure at velocities `v` with segments `segs`, or `None` if no segment is
/// saturated (the costate jumps are then the gradient, and the projected gradient measures
/// it).
pub(super) fn stationarity(p: &WaypointProblem, v: &[Vec3], segs: &[Segment]) -> Option<f64> {
    let n = p.waypoints.len();
    if n <= 2 {
        return None;
    }
    let fams: Vec<Option<Family>> = segs
        .iter()
        .enumerate()
        .map(|(i, s)| family(p, &v[i], &v[i + 1], s))
        .collect();
    if fams.iter().all(Option::is_none) {
        return None;
    }
    // Residual at waypoint j (1 ≤ j ≤ n − 2): c_j + a_j s_{j−1} + m_j μ_j + b_j s_j, with
    // zero coefficients for the variables that do not exist.
    let mut c = vec![Vec3::zeros(); n];
    let mut a = vec![Vec3::zeros(); n];
    let mut b = vec![Vec3::zeros(); n];
    let mut m = vec![Vec3::zeros(); n];
    // Variables: per segment k, block k = (s_k, μ_{k+1}, unused).
    let mut vars = vec![[None::<Var>; 2]; n - 1];
    for (k, (seg, fam)) in segs.iter().zip(&fams).enumerate() {
        match fam {
            Some(f) => {
                c[k] += f.c_start;
                b[k] = f.b;
                c[k + 1] += f.c_end;
                a[k + 1] = f.a;
                vars[k][0] = Some(f.var);
            }
            None => {
                let sens = seg.sensitivities();
                c[k] += sens.start_velocity;
                c[k + 1] += sens.end_velocity;
            }
        }
    }
    let mut fixed_zero = vec![false; n];
    for j in 1..n - 1 {
        let (cap, s) = (p.speed_caps[j], v[j].norm());
        if cap == 0.0 {
            // The velocity is fixed at zero: nothing to balance there.
            fixed_zero[j] = true;
        } else if s >= cap * (1.0 - CAP_ROUNDING) && s > 0.0 {
            m[j] = v[j] / s;
            vars[j - 1][1] = Some(Var {
                lo: 0.0,
                hi: f64::INFINITY,
            });
        }
    }
    let res = Residuals {
        c,
        a,
        b,
        m,
        skip: fixed_zero,
    };
    let x = res.solve_bounded(&vars);
    let worst = (1..n - 1)
        .filter(|&j| !res.skip[j])
        .map(|j| res.at(j, &x).norm())
        .fold(0.0, f64::max);
    Some(worst * p.accel_max)
}

/// The residuals at the interior waypoints as affine functions of the variables: at waypoint
/// `j`, `c_j + a_j s_{j−1} + m_j μ_j + b_j s_j` (`s_k` the family parameter of segment `k`,
/// `μ_j` the cap multiplier of waypoint `j`), with zero coefficients for the variables that do
/// not exist. Variable values are `x[k] = [s_k, μ_{k+1}]`, one block per segment.
struct Residuals {
    c: Vec<Vec3>,
    a: Vec<Vec3>,
    b: Vec<Vec3>,
    m: Vec<Vec3>,
    /// Waypoints without a residual (a velocity fixed at zero by its cap).
    skip: Vec<bool>,
}

impl Residuals {
    /// The residual at waypoint `j` for the variable values `x`.
    fn at(&self, j: usize, x: &[[f64; 2]]) -> Vec3 {
        let mut r = self.c[j] + self.a[j] * x[j - 1][0] + self.m[j] * x[j - 1][1];
        if j < x.len() {
            r += self.b[j] * x[j][0];
        }
        r
    }

    /// Minimises `Σ_j ‖r_j‖²` over the variables within their bounds by a primal active-set
    /// method: from a feasible point, solve for the free variables with the others at their
    /// bounds, step towards that solution until a bound is met (then fix it), and when the
    /// solution is feasible free the fixed variable whose bound the gradient pulls away from.
    fn solve_bounded(&self, vars: &[[Option<Var>; 2]]) -> Vec<[f64; 2]> {
        let blocks = vars.len();
        // Feasible start: every variable at the point of its range closest to zero.
        let mut x: Vec<[f64; 2]> = vars
            .iter()
            .map(|vs| vs.map(|v| v.map_or(0.0, |v| 0.0f64.clamp(v.lo, v.hi))))
            .collect();
        let mut free: Vec<[bool; 2]> = vars
            .iter()
            .map(|vs| vs.map(|v| v.is_some_and(|v| v.lo < v.hi)))
            .collect();
        let count = vars.iter().flatten().filter(|v| v.is_some()).count();
        for _ in 0..PASSES_PER_VARIABLE * count + 2 {
            let Some(target) = self.free_solution(&x, &free) else {
                break;
            };
            // Step from x towards target until the first bound.
            let mut step = 1.0f64;
            let mut blocking = None;
            for k in 0..blocks {
                for i in 0..2 {
                    let (Some(v), true) = (vars[k][i], free[k][i]) else {
                        continue;
                    };
                    let (from, to) = (x[k][i], target[k][i]);
                    let bound = if to < v.lo {
                        v.lo
                    } else if to > v.hi {
                        v.hi
                    } else {
                        continue;
                    };
                    let t = ((bound - from) / (to - from)).clamp(0.0, 1.0);
                    if t < step {
                        step = t;
                        blocking = Some((k, i, bound));
                    }
                }
            }
            for k in 0..blocks {
                for i in 0..2 {
                    if free[k][i] {
                        x[k][i] += step * (target[k][i] - x[k][i]);
                    }
                }
            }
            if let Some((k, i, bound)) = blocking {
                x[k][i] = bound;
                free[k][i] = false;
                continue;
            }
            // Feasible: free the fixed variable whose bound the gradient pulls away from most.
            let mut release = None;
            let mut best = 0.0;
            for k in 0..blocks {
                for i in 0..2 {
                    let Some(v) = vars[k][i] else { continue };
                    if free[k][i] {
                        continue;
                    }
                    let g = self.gradient(k, i, &x);
                    let pull = if x[k][i] <= v.lo && g < 0.0 {
                        -g
                    } else if x[k][i] >= v.hi && g > 0.0 {
                        g
                    } else {
                        0.0
                    };
                    if v.lo < v.hi && pull > best {
                        best = pull;
                        release = Some((k, i));
                    }
                }
            }
            match release {
                Some((k, i)) => free[k][i] = true,
                None => break,
            }
        }
        x
    }

    /// The derivative of `½ Σ ‖r_j‖²` with respect to variable `i` of block `k`.
    fn gradient(&self, k: usize, i: usize, x: &[[f64; 2]]) -> f64 {
        let n = self.c.len();
        let along = |j: usize, coef: &Vec3| {
            if j >= 1 && j + 1 < n && !self.skip[j] {
                coef.dot(&self.at(j, x))
            } else {
                0.0
            }
        };
        if i == 0 {
            // s_k enters r_k through b_k and r_{k+1} through a_{k+1}.
            along(k, &self.b[k]) + along(k + 1, &self.a[k + 1])
        } else {
            along(k + 1, &self.m[k + 1])
        }
    }

    /// The least-squares solution for the free variables with the others held at `x`.
    fn free_solution(&self, x: &[[f64; 2]], free: &[[bool; 2]]) -> Option<Vec<[f64; 2]>> {
        let (c, a, b, m, skip) = (&self.c, &self.a, &self.b, &self.m, &self.skip);
        let n = c.len();
        let blocks = x.len();
        let mut diag = vec![Matrix3::<f64>::zeros(); blocks];
        let mut upper = vec![Matrix3::<f64>::zeros(); blocks.saturating_sub(1)];
        let mut rhs = vec![Vec3::zeros(); blocks];
        let zero = Vec3::zeros();
        for j in 1..n - 1 {
            if skip[j] {
                continue;
            }
            // Entries: (block j−1, 0) = s_{j−1}, (block j−1, 1) = μ_j, (block j, 0) = s_j.
            let mut entries: [(usize, usize, &Vec3); 3] =
                [(j - 1, 0, &a[j]), (j - 1, 1, &m[j]), (j, 0, &zero)];
            if j < blocks {
                entries[2] = (j, 0, &b[j]);
            }
            let mut r0 = c[j];
            for &(k, i, coef) in &entries {
                if k < blocks && !free[k][i] {
                    r0 += coef * x[k][i];
                }
            }
            for &(k1, i1, c1) in &entries {
                if k1 >= blocks || !free[k1][i1] {
                    continue;
                }
                rhs[k1][i1] -= c1.dot(&r0);
                for &(k2, i2, c2) in &entries {
                    if k2 >= blocks || !free[k2][i2] {
                        continue;
                    }
                    let h = c1.dot(c2);
                    if k1 == k2 {
                        diag[k1][(i1, i2)] += h;
                    } else if k2 == k1 + 1 {
                        upper[k1][(i1, i2)] += h;
                    }
                }
            }
        }
        let scale = diag
            .iter()
            .map(|d| d.diagonal().max())
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        for (k, d) in diag.iter_mut().enumerate() {
            for i in 0..3 {
                if i == 2 || !free[k][i] {
                    d[(i, i)] = scale; // not a variable: a unit row with zero right-hand side
                }
            }
        }
        let sol = solve_block_tridiagonal(&diag, &upper, REGULARISATION * scale, &rhs)?;
        Some(
            (0..blocks)
                .map(|k| [0, 1].map(|i| if free[k][i] { sol[k][i] } else { x[k][i] }))
                .collect(),
        )
    }
}

/// Largest deficit `δ` (see [`SATURATION`]) of a segment that [`snap`] puts exactly at full
/// thrust: one whose thrust sweeps ~5e-3 rad at most. Newton's iterates near a full-thrust
/// optimum stop a hair off it (the cliff beyond the edge cuts every step back), with deficits
/// of 1e-9 to 1e-7.
const SNAP: f64 = 1e-6;

/// Newton steps at most on the duration of a constant full thrust.
const SNAP_STEPS: usize = 50;

/// The duration and end velocity of one constant full thrust from velocity `v0` over the
/// displacement `dr` (`‖2 (dr − v0 T)/T² − g‖ = accel_max`), by Newton's method on `T` from
/// `t` (the segment's own duration, so that the nearby root is found); `None` if it does not
/// converge to a positive root.
fn full_thrust(p: &WaypointProblem, v0: &Vec3, dr: &Vec3, mut t: f64) -> Option<(f64, Vec3)> {
    let (am, g) = (p.accel_max, p.gravity);
    for _ in 0..SNAP_STEPS {
        let a = (dr - v0 * t) * (2.0 / (t * t)) - g;
        let da = (dr * -4.0 + v0 * (2.0 * t)) / (t * t * t);
        let step = (a.norm_squared() - am * am) / (2.0 * a.dot(&da));
        let next = t - step;
        if !(next.is_finite() && next > 0.0) {
            return None;
        }
        let done = (next - t).abs() <= 1e-15 * t;
        t = next;
        if done {
            break;
        }
    }
    let a = (dr - v0 * t) * (2.0 / (t * t)) - g;
    ((a.norm() / am - 1.0).abs() <= 1e-12).then(|| (t, dr * (2.0 / t) - v0))
}

/// The velocities with every nearly saturated segment (deficit below [`SNAP`]) put exactly at
/// full thrust, or `None` if none is: each such segment's end velocity is recomputed from its
/// start in flight order, except the run of them into the last waypoint (whose velocity is the
/// user's), whose start velocities are recomputed from their ends, backwards. A velocity that
/// would exceed its cap is left as it is.
pub(super) fn snap(p: &WaypointProblem, v: &[Vec3], segs: &[Segment]) -> Option<Vec<Vec3>> {
    let n = p.waypoints.len();
    let near: Vec<bool> = segs
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let t = s.duration();
            let mean = (v[i + 1] - v[i]) / t - p.gravity;
            t > 0.0 && 1.0 - mean.norm() / p.accel_max <= SNAP
        })
        .collect();
    let backward = near.iter().rev().take_while(|&&x| x).count();
    let mut out = v.to_vec();
    let mut changed = false;
    let fits = |k: usize, x: &Vec3| x.norm() <= p.speed_caps[k] * (1.0 - CAP_ROUNDING);
    for i in 0..n - 1 - backward {
        if near[i] && i + 1 < n - 1 {
            let dr = p.waypoints[i + 1] - p.waypoints[i];
            if let Some((_, v1)) = full_thrust(p, &out[i], &dr, segs[i].duration()) {
                if fits(i + 1, &v1) {
                    out[i + 1] = v1;
                    changed = true;
                }
            }
        }
    }
    for i in (n - 1 - backward..n - 1).rev() {
        if i >= 1 {
            // Time reversed: from −v_{i+1} over −dr, the end velocity is −v_i.
            let dr = p.waypoints[i] - p.waypoints[i + 1];
            if let Some((_, v0)) = full_thrust(p, &-out[i + 1], &dr, segs[i].duration()) {
                if fits(i, &-v0) {
                    out[i] = -v0;
                    changed = true;
                }
            }
        }
    }
    changed.then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    fn lcg(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// `½ Σ ‖r_j‖²` at `x`.
    fn objective(res: &Residuals, x: &[[f64; 2]]) -> f64 {
        let n = res.c.len();
        (1..n - 1)
            .filter(|&j| !res.skip[j])
            .map(|j| 0.5 * res.at(j, x).norm_squared())
            .sum()
    }

    /// The exact minimum by brute force: every variable free, at its lower or at its upper
    /// bound, each free set solved densely (nalgebra's SVD), the best feasible one kept.
    fn brute_force(res: &Residuals, vars: &[[Option<Var>; 2]]) -> f64 {
        let list: Vec<(usize, usize, Var)> = vars
            .iter()
            .enumerate()
            .flat_map(|(k, vs)| (0..2).filter_map(move |i| vs[i].map(|v| (k, i, v))))
            .collect();
        let mut best = f64::INFINITY;
        for code in 0..3usize.pow(list.len() as u32) {
            let mut x = vec![[0.0; 2]; vars.len()];
            let mut free = Vec::new();
            let mut c = code;
            let mut ok = true;
            for &(k, i, v) in &list {
                match c % 3 {
                    0 => free.push((k, i)),
                    1 if v.lo.is_finite() => x[k][i] = v.lo,
                    2 if v.hi.is_finite() => x[k][i] = v.hi,
                    _ => ok = false,
                }
                c /= 3;
            }
            if !ok {
                continue;
            }
            // Dense least squares for the free variables: columns are the residuals' unit
            // responses, stacked over the waypoints.
            let n = res.c.len();
            let rows = 3 * (n - 2);
            let base: Vec<f64> = (1..n - 1)
                .flat_map(|j| {
                    let r = if res.skip[j] {
                        Vec3::zeros()
                    } else {
                        res.at(j, &x)
                    };
                    [r.x, r.y, r.z]
                })
                .collect();
            let mut m = DMatrix::zeros(rows, free.len());
            for (col, &(k, i)) in free.iter().enumerate() {
                let mut e = x.clone();
                e[k][i] += 1.0;
                for j in 1..n - 1 {
                    if res.skip[j] {
                        continue;
                    }
                    let d = res.at(j, &e) - res.at(j, &x);
                    for r in 0..3 {
                        m[(3 * (j - 1) + r, col)] = d[r];
                    }
                }
            }
            if !free.is_empty() {
                let rhs = -DVector::from_vec(base);
                let sol = m.svd(true, true).solve(&rhs, 1e-12).unwrap();
                for (col, &(k, i)) in free.iter().enumerate() {
                    x[k][i] = sol[col];
                }
            }
            let feasible = list.iter().all(|&(k, i, v)| {
                x[k][i] >= v.lo - 1e-12 * (1.0 + v.lo.abs())
                    && x[k][i] <= v.hi + 1e-12 * (1.0 + v.hi.abs())
            });
            if feasible {
                best = best.min(objective(res, &x));
            }
        }
        best
    }

    #[test]
    fn full_thrust_matches_the_constant_acceleration_closed_form() {
        // Across gravity from 5 m/s along x over 10 m: the acceleration a = √(A² − g²) along x,
        // so v1 = √(v0² + 2 a L) and T = (v1 − v0)/a.
        let (am, g) = (34.32, 9.8066);
        let p = WaypointProblem {
            waypoints: vec![Vec3::zeros(), Vec3::new(10.0, 0.0, 0.0)],
            start_velocity: Vec3::zeros(),
            end_velocity: Vec3::zeros(),
            accel_max: am,
            gravity: Vec3::new(0.0, 0.0, -g),
            speed_caps: vec![f64::INFINITY; 2],
        };
        let a = (am * am - g * g).sqrt();
        let v0 = Vec3::new(5.0, 0.0, 0.0);
        let v1 = (25.0 + 2.0 * a * 10.0).sqrt();
        let (t, end) = full_thrust(&p, &v0, &Vec3::new(10.0, 0.0, 0.0), 0.3).unwrap();
        // Newton to 1e-15 of T; the closed form's own rounding is a few units.
        assert!((t - (v1 - 5.0) / a).abs() <= 1e-14, "{t}");
        assert!(
            (end - Vec3::new(v1, 0.0, 0.0)).norm() <= 1e-12 * v1,
            "{end:?}"
        );
    }

    #[test]
    fn the_active_set_least_squares_reaches_the_brute_force_minimum() {
        let mut next = lcg(7);
        for case in 0..300 {
            let n = 3 + case % 4; // 3 to 6 waypoints: up to 5 segments and 4 caps
            let v3 = |next: &mut dyn FnMut() -> f64| Vec3::new(next(), next(), next());
            let mut vars = vec![[None::<Var>; 2]; n - 1];
            let mut res = Residuals {
                c: (0..n).map(|_| v3(&mut next)).collect(),
                a: vec![Vec3::zeros(); n],
                b: vec![Vec3::zeros(); n],
                m: vec![Vec3::zeros(); n],
                skip: vec![false; n],
            };
            for (k, var) in vars.iter_mut().enumerate() {
                if next() > -0.2 {
                    // A family: a ray or a segment of the line, as the bounds α, β ≥ 0 give.
                    let d = v3(&mut next).normalize();
                    res.b[k] = -d * next();
                    res.a[k + 1] = d * next();
                    let lo = if next() > 0.0 {
                        next()
                    } else {
                        f64::NEG_INFINITY
                    };
                    let hi = if next() > 0.0 {
                        lo.max(-1.0) + 1.0 + next()
                    } else {
                        f64::INFINITY
                    };
                    var[0] = Some(Var { lo, hi });
                }
                if k + 2 < n && next() > 0.2 {
                    res.m[k + 1] = v3(&mut next).normalize();
                    var[1] = Some(Var {
                        lo: 0.0,
                        hi: f64::INFINITY,
                    });
                }
            }
            let x = res.solve_bounded(&vars);
            for (k, vs) in vars.iter().enumerate() {
                for i in 0..2 {
                    if let Some(v) = vs[i] {
                        assert!(
                            x[k][i] >= v.lo && x[k][i] <= v.hi,
                            "case {case}: infeasible"
                        );
                    }
                }
            }
            let (got, want) = (objective(&res, &x), brute_force(&res, &vars));
            // Both solve the same normal equations to rounding (the regularisation weighs
            // 1e-14 of the largest diagonal): agreement to 1e-9 of the objective's scale.
            assert!(
                got <= want + 1e-9 * (1.0 + want),
                "case {case}: active set {got}, brute force {want}"
            );
        }
    }
}
