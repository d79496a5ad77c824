//! Proven lower bounds on the minimum time, where the certified iteration starts (`T₀`).
//!
//! Each is the exact minimum time of a relaxation of the problem, so no trajectory can be
//! faster: the velocity change alone (`‖Δv₀ − g T‖ ≤ T`), and 1D projections of the
//! dynamics along gravity, the displacement and the velocity change, whose optima are
//! bang-bang with one switch (math.md, "A certificate of minimality"). The tightest 1D
//! optimum also gives the costate that starts a cold solve ([`BangBang::costate`]).

use super::scaling::Scaled;
use crate::{Error, Vec3};

/// The 1D relaxations' times are shrunk by this fraction so that rounding cannot lift
/// them above `T*`.
const RELAXATION_SHRINK: f64 = 1e-12;
/// The switch of a bang-bang costate is kept at least this fraction of the flight from its
/// end: a line through the origin exactly at the end would leave no thrust direction there.
const SWITCH_FLOOR: f64 = 1e-3;
/// A bang-bang costate line is moved off the origin by this (times the unit vector across
/// its axis; `‖b‖ = 1`), so that the gauge's Newton model there is not the degenerate one
/// of an exact bang-bang arc.
const OFF_AXIS: f64 = 1e-3;

/// A 1D relaxation: its unit direction and its bang-bang optimum.
pub(super) type Relaxation = (Vec3, BangBang);

impl Scaled {
    /// `T₀`: the largest of several proven lower bounds on `T*`, and the tightest 1D
    /// relaxation (its direction and bang-bang optimum), whose costate starts a cold solve.
    pub(super) fn lower_bound(&self) -> Result<(f64, Option<Relaxation>), Error> {
        let (dr, dv) = self.delta(0.0);
        let velocity = velocity_lower_bound(&dv, &self.g);
        let mut t = velocity.as_ref().map_or(0.0, |&t| t);
        // The exact minimum times of 1D relaxations along gravity, the displacement and the
        // velocity change, shrunk by `RELAXATION_SHRINK`.
        let mut tightest: Option<Relaxation> = None;
        // The data's own rounding: a displacement is a difference of positions, each rounded
        // to a unit of its size, and the velocities are rounded likewise. A goal that one
        // constant full thrust reaches sits on the edge of each 1D relaxation's reach, where a
        // rounding of the data decides between its single phase and a far slower profile.
        let eps = f64::EPSILON;
        let rounding = Rounding {
            x: 4.0 * eps * (self.r0.amax() + self.rf.amax()),
            u: 4.0 * eps * (self.v0.amax() + self.vf.amax()),
        };
        for e in [self.g, dr, dv] {
            let n = e.norm();
            if n > 0.0 {
                let e = e / n;
                if let Some(bb) = bang_bang_1d(&e, &dr, &self.v0, &self.vf, &self.g, rounding) {
                    t = t.max(bb.time * (1.0 - RELAXATION_SHRINK));
                    if tightest.is_none_or(|(_, best)| bb.time > best.time) {
                        tightest = Some((e, bb));
                    }
                }
            }
        }
        // When the thrust cannot beat gravity, the first root of φ with the normal (Δr₀, Δv₀),
        // searched from the bound so far: no time before `t` works, nor any in `[t, root)`,
        // where φ stays positive; and if φ never returns to zero the goal is unreachable.
        // With thrust to spare it lifts the bound but saves no iteration (docs/benchmarks.md,
        // "Layout of the core"), so it is skipped there.
        if self.thrust_below_gravity() {
            t = self.first_root(&dr, &dv, t, None)?;
        }
        velocity?;
        Ok((t, tightest))
    }
}

/// Smallest `T ≥ 0` with `‖Δv₀ − g T‖ ≤ T` (velocity alone, `accel_max = 1`):
/// a proven lower bound on the minimum time.
pub(super) fn velocity_lower_bound(dv0: &Vec3, g: &Vec3) -> Result<f64, Error> {
    let c = dv0.norm_squared();
    if c == 0.0 {
        return Ok(0.0);
    }
    // (‖g‖² − 1) T² − 2 (Δv₀·g) T + ‖Δv₀‖² ≤ 0.
    let qa = g.norm_squared() - 1.0;
    let qb = -2.0 * dv0.dot(g);
    let disc = qb * qb - 4.0 * qa * c;
    let no_root = || {
        Err(Error::Infeasible(
            "the end velocity cannot be reached at any time: accel_max is too small against gravity"
                .into(),
        ))
    };
    if qa < 0.0 {
        // Opens downward: exactly one positive root.
        Ok(2.0 * c / (-qb + disc.sqrt()))
    } else if disc < 0.0 || qb >= 0.0 {
        no_root()
    } else {
        Ok(2.0 * c / (-qb + disc.sqrt()))
    }
}

/// The optimum of a 1D relaxation: its minimum time and its switching structure.
#[derive(Debug, Clone, Copy)]
pub(super) struct BangBang {
    /// Minimum time of the relaxation, a proven lower bound on `T*`.
    time: f64,
    /// `+1` if the thrust along `e` is `+1` first (then `−1`), `−1` for the other order.
    first: f64,
    /// Duration of the first phase (`≤ time`).
    switch: f64,
}

impl BangBang {
    /// A costate `(a, b)` whose navigation formula reproduces this profile over a time
    /// `t`: the line `w(τ) = b + a τ` (τ = t − elapsed) along `e`, crossing zero at the
    /// same fraction of the flight, and moved off the origin by `offset` (unit vector ⊥ e,
    /// times [`OFF_AXIS`] of `‖b‖`) so that the gauge's Newton model there is not the
    /// degenerate one of an exact bang-bang arc.
    pub(super) fn costate(&self, e: &Vec3, offset: &Vec3, t: f64) -> (Vec3, Vec3) {
        // The thrust is `first · e` for τ above the zero τ_s and `−first · e` below it.
        let tau_s = (t * (1.0 - self.switch / self.time)).max(SWITCH_FLOOR * t);
        let b = -e * self.first;
        (e * (self.first / tau_s), b + offset * OFF_AXIS)
    }
}

/// Absolute rounding of the data of a 1D relaxation: of the displacement `x` and of the
/// boundary speeds (scaled units).
#[derive(Debug, Clone, Copy, Default)]
struct Rounding {
    x: f64,
    u: f64,
}

/// Minimum time of the 1D relaxation along the unit vector `e` (`accel_max = 1`):
/// `ẍ = u + g·e` with `|u| ≤ 1`, from `(0, v₀·e)` to `(Δr₀·e, v_f·e)`.
///
/// Every 3D trajectory projects onto a feasible 1D one (`|u·e| ≤ ‖u‖`), so this is a
/// proven lower bound on `T*`. The 1D optimum is bang-bang with at most one switch, so
/// it is the least time over the (closed-form) candidates of both switching orders.
/// `None` if `|g·e| ≥ 1` (one side cannot be driven) or no candidate is valid.
fn bang_bang_1d(
    e: &Vec3,
    dr: &Vec3,
    v0: &Vec3,
    vf: &Vec3,
    g: &Vec3,
    rounding: Rounding,
) -> Option<BangBang> {
    let ge = g.dot(e);
    let (x, u0, uf) = (dr.dot(e), v0.dot(e), vf.dot(e));
    // Largest acceleration along +e and largest deceleration (along −e).
    let (up, dn) = (1.0 + ge, 1.0 - ge);
    if !(up > 0.0 && dn > 0.0) {
        return None;
    }
    // Rounding slack on the switching-speed test, on top of the error of vm² (`err`, below):
    // vm's own square root and the comparison, a few units of the speeds. Much more would
    // admit the wrong root when the goal is a hair behind a fast drone (vm ≈ ±u0), and give
    // the useless bound 0. The phase times are clamped at zero.
    let tol = 8.0 * f64::EPSILON * (u0.abs() + uf.abs());
    let mut best = BangBang {
        time: f64::INFINITY,
        first: 0.0,
        switch: 0.0,
    };
    let mut consider = |first: f64, t1: f64, t2: f64| {
        if t1 + t2 < best.time {
            best = BangBang {
                time: t1 + t2,
                first,
                switch: t1,
            };
        }
    };
    // Accelerate to vm, then brake: vm ≥ max(u0, uf), x = (vm² − u0²)/2up + (vm² − uf²)/2dn.
    // vm² = s is computed with absolute error below `err`; the time of each order grows
    // with vm (resp. falls), so the end of the error interval that shortens it is used.
    // The data's rounding widens the interval further: vm² moves by 2 up dn/(up + dn) per
    // unit of x and by 2 dn |u0| (resp. 2 up |uf|)/(up + dn) per unit of u0 (uf). The wider
    // interval only decides whether a root is admitted at all (on the edge below); the time
    // comes from the arithmetic interval whenever that admits the root, as before.
    let data = (2.0 * up * dn * rounding.x + 2.0 * (dn * u0.abs() + up * uf.abs()) * rounding.u)
        / (up + dn);
    let err =
        4.0 * f64::EPSILON * (2.0 * (x * up * dn).abs() + dn * u0 * u0 + up * uf * uf) / (up + dn);
    // The two roots ±√s of vm², each as the interval [vlo, vhi] that the error `e` on s
    // allows.
    let roots = |s: f64, e: f64| -> [Option<(f64, f64)>; 2] {
        if s + e < 0.0 {
            return [None, None];
        }
        let (lo, hi) = ((s - e).max(0.0).sqrt(), (s + e).sqrt());
        [Some((lo, hi)), Some((-hi, -lo))]
    };
    // Accelerate to vm, then brake: vm ≥ m = max(u0, uf), x = (vm² − u0²)/2up + (vm² − uf²)/2dn.
    // The time grows with vm: the smallest admissible vm of the interval is taken, never above
    // the true one, so that a goal on the edge (a single phase, vm = m: a goal that one
    // constant full thrust reaches) is never refused for rounding and the bound stays safe.
    let s1 = (2.0 * x * up * dn + dn * u0 * u0 + up * uf * uf) / (up + dn);
    let m1 = u0.max(uf);
    let rising = |(vlo, vhi): (f64, f64)| (vhi >= m1 - tol).then(|| vlo.max(m1.min(vhi)));
    for (narrow, wide) in roots(s1, err).into_iter().zip(roots(s1, err + data)) {
        if let Some(vm) = narrow.and_then(rising).or_else(|| wide.and_then(rising)) {
            consider(1.0, ((vm - u0) / up).max(0.0), ((vm - uf) / dn).max(0.0));
        }
    }
    // Brake to vm, then accelerate: vm ≤ m = min(u0, uf), x = (u0² − vm²)/2dn + (uf² − vm²)/2up.
    // Here the time falls with vm: the largest admissible vm.
    let s2 = (up * u0 * u0 + dn * uf * uf - 2.0 * x * up * dn) / (up + dn);
    let m2 = u0.min(uf);
    let falling = |(vlo, vhi): (f64, f64)| (vlo <= m2 + tol).then(|| vhi.min(m2.max(vlo)));
    for (narrow, wide) in roots(s2, err).into_iter().zip(roots(s2, err + data)) {
        if let Some(vm) = narrow.and_then(falling).or_else(|| wide.and_then(falling)) {
            consider(-1.0, ((u0 - vm) / dn).max(0.0), ((uf - vm) / up).max(0.0));
        }
    }
    best.time.is_finite().then_some(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: the least T on a fine grid at which some one-switch bang-bang profile
    /// (either order, any switching instant) reaches `(x, uf)` from `(0, u0)` to 1e-3,
    /// with the sign of its first phase and that phase's duration.
    fn brute_force(x: f64, u0: f64, uf: f64, ge: f64) -> (f64, f64, f64) {
        let (up, dn) = (1.0 + ge, -(1.0 - ge));
        let mut best = (f64::INFINITY, 0.0, 0.0);
        for (first, a1, a2) in [(1.0, up, dn), (-1.0, dn, up)] {
            // Phase times t1, t2 from the velocity condition for each t1.
            for k in 0..=40_000 {
                let t1 = k as f64 * 2.5e-4;
                let v1 = u0 + a1 * t1;
                let t2 = (uf - v1) / a2;
                if t2 < 0.0 {
                    continue;
                }
                let xe = u0 * t1 + 0.5 * a1 * t1 * t1 + v1 * t2 + 0.5 * a2 * t2 * t2;
                if (xe - x).abs() < 1e-3 && t1 + t2 < best.0 {
                    best = (t1 + t2, first, t1);
                }
            }
        }
        best
    }

    /// [`bang_bang_1d`] along `x`: from `(0, u0)` to `(x, uf)` with gravity `ge` along it.
    fn along_x(x: f64, u0: f64, uf: f64, ge: f64) -> Option<BangBang> {
        let on_x = |s: f64| Vec3::new(s, 0.0, 0.0);
        bang_bang_1d(
            &Vec3::x(),
            &on_x(x),
            &on_x(u0),
            &on_x(uf),
            &on_x(ge),
            Rounding::default(),
        )
    }

    #[test]
    fn bang_bang_costate_reproduces_the_profile() {
        // The navigation formula of `BangBang::costate` must thrust `first · e` before the
        // switch and `−first · e` after it. Checked away from the switch (2 % of the time,
        // where the 1e-3 offset across e tilts the thrust by at most ~1e-3/0.02 rad) on the
        // brute-force cases above and a single-phase one (no switch).
        let e = Vec3::x();
        let across = Vec3::y();
        for &(x, u0, uf, ge) in &[
            (4.0, 0.0, 0.0, 0.0),
            (3.0, 1.0, -0.5, 0.3),
            (-2.0, 0.5, 0.5, -0.6),
            (0.5, 2.0, 0.0, 0.0),
            (1.0, -1.0, 1.5, 0.2),
            (0.5, 0.0, 1.0, 0.0),
        ] {
            let bb = along_x(x, u0, uf, ge).unwrap();
            let t = bb.time;
            let (a, b) = bb.costate(&e, &across, t);
            for k in 0..=100 {
                let elapsed = t * k as f64 / 100.0;
                if (elapsed - bb.switch).abs() < 0.02 * t {
                    continue;
                }
                // w(τ) = b + a τ with τ = t − elapsed.
                let w = b + a * (t - elapsed);
                let along = w.dot(&e) / w.norm();
                let expected = if elapsed < bb.switch {
                    bb.first
                } else {
                    -bb.first
                };
                assert!(
                    along * expected > 0.99,
                    "{x} {u0} {uf} {ge}: {bb:?} at {elapsed}: {along}"
                );
            }
        }
    }

    #[test]
    fn one_dimensional_bound_is_the_bang_bang_minimum() {
        let e = Vec3::x();
        let z = Vec3::zeros();
        // Rest to rest without gravity: T = 2√x exactly.
        let bb = bang_bang_1d(
            &e,
            &Vec3::new(4.0, 0.0, 0.0),
            &z,
            &z,
            &z,
            Rounding::default(),
        )
        .unwrap();
        assert!((bb.time - 4.0).abs() <= 1e-14, "{bb:?}");
        // Accelerate for half the time, then brake.
        assert!(bb.first > 0.0 && (bb.switch - 2.0).abs() <= 1e-14, "{bb:?}");
        // Against brute force with drift and boundary speeds; the grid (2.5e-4 s, 1e-3 m)
        // limits agreement to ~1e-3 s.
        for &(x, u0, uf, ge) in &[
            (3.0, 1.0, -0.5, 0.3),
            (-2.0, 0.5, 0.5, -0.6),
            (0.5, 2.0, 0.0, 0.0),
            (1.0, -1.0, 1.5, 0.2),
        ] {
            let bb = along_x(x, u0, uf, ge).unwrap();
            let (b, first, switch) = brute_force(x, u0, uf, ge);
            assert!(
                (bb.time - b).abs() <= 2e-3,
                "{x} {u0} {uf} {ge}: {bb:?} vs {b}"
            );
            // The switching structure, which seeds the first normal of a cold solve.
            assert!(
                bb.first * first > 0.0 && (bb.switch - switch).abs() <= 2e-3,
                "{x} {u0} {uf} {ge}: {bb:?} vs ({first}, {switch})"
            );
        }
        // No bound when gravity along e beats the thrust.
        assert!(along_x(1.0, 0.0, 0.0, 1.5).is_none());
    }
}
