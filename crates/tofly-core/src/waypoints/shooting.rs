//! A polish of a stalled plan by multiple shooting on the minimum principle through every
//! waypoint (math.md, "Through many waypoints").
//!
//! Where Newton on the velocities stops without descent, the plan is usually a hair off a
//! nonsmooth point of `Σ T`: segments flown at nearly one constant full thrust (the legs of a
//! survey row), whose time is a cliff-edged, ill-conditioned function of its boundary
//! velocities. In the costates the same conditions are smooth: on segment `i` the velocity
//! costate is `q(t) = q₀ᵢ − pᵢ t` (`pᵢ` the position costate), the thrust is
//! `−A q/‖q‖`, and the whole plan is an extremal when
//!
//! - each segment, integrated from its start, reaches its waypoint and the next velocity,
//! - its Hamiltonian `1 + p·v + q·(u + g)` is zero (free time),
//! - the velocity costate is continuous through every interior waypoint (the position
//!   costate jumps there: the waypoint's multiplier).
//!
//! With unknowns `(q₀ᵢ, pᵢ, Tᵢ)` per segment and the interior velocities, that is a square
//! system, block banded in segment order. A constant-thrust segment is just `q ∥ d` there,
//! a point like any other, where the velocities see a kink. Levenberg–Marquardt solves it
//! from the stalled plan, with the Jacobian of the closed-form end states ([`Segment::sample`])
//! in closed form too ([`Shooting::jacobian_block`]) and a banded `L D Lᵀ` solve. The caller re-solves every segment
//! with the certified solver, warm-started from these costates, and keeps the result only if
//! it verifies and does not raise the total.

use super::{Halt, WaypointProblem};
use crate::linalg::plane_basis;
use crate::line_integrals::{line_moments, plane_support_moments, LineMoments};
use crate::parallel::MIN_PER_TASK;
use crate::{Problem, Segment, Vec3};
use nalgebra::{Matrix3, Matrix3x2, Vector2};
use rayon::prelude::*;

type Mat3 = Matrix3<f64>;

/// Unknowns (and residuals) per segment but the last: `q₀` (3), `p` (3), `T`, the next
/// waypoint's velocity (3) and its cap's multiplier; the last segment has neither (7).
const BLOCK: usize = 11;
/// Local columns of a block of residuals start this far before its own unknowns: the previous
/// velocity (3) and the previous cap's multiplier (unused).
const OFFSET: usize = 4;
/// Columns a block of residuals depends on, contiguous from `BLOCK·i − OFFSET`: the previous
/// velocity and multiplier, its own segment's seven unknowns, its next velocity and multiplier
/// and the next segment's `q₀` (3).
const SPAN: usize = 18;
/// Half-bandwidth of `JᵀJ`: 11, not `SPAN − 1`. No row of a block couples columns further
/// apart: the end velocity's row `r` reads the previous velocity's component `r` (local
/// column `r`), the costates and the time (4–10) and the next velocity's component `r`
/// (`11 + r`); the jump's row `r` reads `q₀`'s component `r` (`4 + r`) and the next `q₀`'s
/// (`15 + r`); the rest lie between (the test checks it on every block).
const BAND: usize = 11;
/// Levenberg–Marquardt iterations at most (each one Jacobian and a few trial steps): from a
/// stall far from the optimum it converges only linearly at first (a 402-waypoint grid from
/// its cheap start's stall, 15 s slower than the optimum, takes about 30).
pub(super) const MAX_STEPS: usize = 300;
/// The polish gives up when its cost (the residuals' sum of squares) fell by less than
/// [`STALL_DECREASE`] of itself over the last this many iterations: stuck at a local minimum of
/// the cost, not a root, as the slow tail of `benches/bench_random_plans.py` was (weak drones
/// on climbing rows: 300 iterations at one cost to 7 digits, 17–23 ms a polish). The slowest
/// polish that converges there fell by 6 % in its slowest window (random plan 44, 290
/// iterations).
const STALL_WINDOW: usize = 20;
/// See [`STALL_WINDOW`].
const STALL_DECREASE: f64 = 0.01;
/// Trial steps per iteration at most, the damping raised fourfold after each.
const MAX_TRIALS: usize = 12;
/// Fractions of a damped step tried in turn before the damping grows (measured on the
/// lawnmower grids of 22 to 402 waypoints: 120 → 28 steps at 402; a fourth halving was mixed).
const STEP_FRACTIONS: [f64; 3] = [1.0, 0.5, 0.25];
/// A trial step may change a segment's time by this factor at most ([`Shooting::times_near`]).
const TIME_STEP: f64 = 2.0;
/// The system is solved when every scaled residual is below this: the end states then miss
/// by 1e-12 of each leg and the costates jump by 1e-12 of `1/accel_max`, three orders below
/// the segments' verification and the optimiser's tolerance.
const RESIDUAL_TOL: f64 = 1e-12;
/// The tests' difference Jacobian ([`Shooting::jacobian_by_differences`], the reference of the
/// closed form): its central step, relative to each unknown's scale, for the columns that
/// leave the thrust's moments alone (velocities, multipliers, the next costate). The closed
/// forms are accurate to about 1e-15 of their terms, so these derivatives are to about 1e-9.
#[cfg(test)]
const FD_STEP: f64 = 1e-6;
/// The tests' forward step for the costates and the time, which move the moments: about √ε,
/// so truncation and rounding each err by about 1e-8 of a derivative.
#[cfg(test)]
const FORWARD_STEP: f64 = 1e-8;
/// A segment flies one constant full thrust (the tip of its reachable set) when its mean
/// acceleration is within this fraction of `accel_max`; its costate from the certified solve
/// is then one member of a family, often a degenerate one, and the start takes the constant
/// member `q = −d/(A + d·g)` instead.
const TIP_DEFICIT: f64 = 1e-6;
/// A waypoint whose speed is within this fraction of its cap is on it (the optimiser projects
/// onto the caps exactly): its multiplier starts from its costate jump.
const CAP_ACTIVE: f64 = 1e-9;

/// What the shooting found: the velocities at its last iterate and every segment's extremal
/// there (the costates as hints for the certified solver), and whether the system was solved
/// to [`RESIDUAL_TOL`] (else the iterate is only a better start: its segments do not meet).
pub(super) struct Polished {
    pub(super) velocities: Vec<Vec3>,
    pub(super) hints: Vec<Segment>,
    pub(super) solved: bool,
}

/// Whether the system can be posed for `p`: not if an interior waypoint is capped at zero speed
/// (or NaN). It must stop there, where the cap's normal cone is all of space, and the system has
/// no multiplier for that.
pub(super) fn can_polish(p: &WaypointProblem) -> bool {
    !p.speed_caps[1..p.speed_caps.len() - 1]
        .iter()
        .any(|c| c.is_nan() || *c <= 0.0)
}

/// Multiple shooting from the plan `(v, segs)`, in at most `max_steps` Levenberg–Marquardt
/// iterations (at most [`MAX_STEPS`]). `None` if `halt` is requested or the first residuals
/// cannot be formed; otherwise the last iterate, [`Polished::solved`] if the system is solved
/// to [`RESIDUAL_TOL`] (every speed then within its cap and every cap's multiplier
/// non-negative, to that tolerance: the caps enter by the complementarity of each multiplier
/// and its cap's slack).
pub(super) fn polish(
    p: &WaypointProblem,
    v: &[Vec3],
    segs: &[Segment],
    max_steps: usize,
    halt: Halt<'_>,
) -> Option<Polished> {
    if !can_polish(p) {
        return None;
    }
    let s = Shooting::new(p, v, segs);
    let mut x = s.start(v, segs);
    let solved = s.levenberg_marquardt(&mut x, max_steps.min(MAX_STEPS), halt)? <= RESIDUAL_TOL;
    if halt.requested() {
        return None;
    }
    s.polished(&x, solved)
}

/// The problem's data for the shooting system and its scales.
struct Shooting<'a> {
    p: &'a WaypointProblem,
    /// Segments.
    m: usize,
    /// Per segment: the scale of the end position (its leg) and of the end velocity
    /// (`accel_max` times its time at the start, plus its speeds).
    scales: Vec<(f64, f64)>,
    /// Per waypoint: whether it is interior with a finite speed cap (its multiplier and the
    /// cap's complementarity enter the system).
    capped: Vec<bool>,
}

impl<'a> Shooting<'a> {
    fn new(p: &'a WaypointProblem, v: &[Vec3], segs: &[Segment]) -> Self {
        let scales = segs
            .iter()
            .map(|s| {
                let q = s.problem();
                let leg = (q.end_position - q.start_position).norm();
                let speed =
                    q.accel_max * s.duration() + q.start_velocity.norm() + q.end_velocity.norm();
                (leg, speed)
            })
            .collect();
        let n = v.len();
        let capped = (0..n)
            .map(|i| i > 0 && i + 1 < n && p.speed_caps[i].is_finite())
            .collect();
        Self {
            p,
            m: segs.len(),
            scales,
            capped,
        }
    }

    /// Number of unknowns (and of residuals).
    fn size(&self) -> usize {
        BLOCK * self.m - OFFSET
    }

    /// The unknowns at the plan: each segment's own costates, or at a tip its constant
    /// member, and the interior velocities.
    fn start(&self, v: &[Vec3], segs: &[Segment]) -> Vec<f64> {
        let (am, g) = (self.p.accel_max, self.p.gravity);
        let mut x = vec![0.0; self.size()];
        for (i, s) in segs.iter().enumerate() {
            let t = s.duration();
            let (pc, q0) = s.costates(0.0);
            let mean = (v[i + 1] - v[i]) / t - g;
            let d = mean / mean.norm();
            // The constant member needs `A + d·g > 0` (H = 0 with q = −d/(A + d·g)); below
            // hover, thrusting against gravity, the certified costate stays.
            let tip = (am - mean.norm()).abs() <= TIP_DEFICIT * am
                || !(q0.iter().chain(pc.iter()).all(|c| c.is_finite()));
            let (q0, pc) = if tip && am + d.dot(&g) > TIP_DEFICIT * am {
                (-d / (am + d.dot(&g)), Vec3::zeros())
            } else {
                (q0, pc)
            };
            let o = BLOCK * i;
            x[o..o + 3].copy_from_slice(q0.as_slice());
            x[o + 3..o + 6].copy_from_slice(pc.as_slice());
            x[o + 6] = t;
            if i + 1 < self.m {
                x[o + 7..o + 10].copy_from_slice(v[i + 1].as_slice());
            }
        }
        // A cap's multiplier from the current jump along the velocity where the plan is on
        // the cap (0 if that pulls inwards, and off the cap: the solve then decides).
        for i in 0..self.m.saturating_sub(1) {
            let on = v[i + 1].norm() >= self.p.speed_caps[i + 1] * (1.0 - CAP_ACTIVE);
            if self.capped[i + 1] && on {
                let o = BLOCK * i;
                let qt = vec3(&x, o) - vec3(&x, o + 3) * x[o + 6];
                let jump = (qt - vec3(&x, o + BLOCK)) * am;
                x[o + 10] = jump.dot(&v[i + 1].normalize()).max(0.0);
            }
        }
        x
    }

    /// Velocity at waypoint `i` (the fixed ends, or an unknown).
    fn velocity(&self, x: &[f64], i: usize) -> Vec3 {
        if i == 0 {
            self.p.start_velocity
        } else if i == self.m {
            self.p.end_velocity
        } else {
            vec3(x, BLOCK * (i - 1) + 7)
        }
    }

    /// The extremal of segment `i` from velocity `v0` with costates `(q0, pc)` over `t`.
    fn segment(&self, i: usize, v0: Vec3, v1: Vec3, q0: Vec3, pc: Vec3, t: f64) -> Segment {
        let w = &self.p.waypoints;
        Segment {
            problem: Problem {
                start_position: w[i],
                start_velocity: v0,
                end_position: w[i + 1],
                end_velocity: v1,
                accel_max: self.p.accel_max,
                gravity: self.p.gravity,
            },
            duration: t,
            // q(τ) = q₀ − p τ is minus the navigation vector b + a (t − τ) in the scaling
            // where κ = 1 (`Segment::costates`).
            a: -pc,
            b: -(q0 - pc * t),
            iterations: 0,
        }
    }

    /// The thrust's moments over segment `i` (`∫ u/A dτ` and `∫ τ u/A dτ`, as in
    /// [`Segment::sample`] at its end): the costly part of [`Shooting::block`], and a function
    /// of the costates and the time alone (local columns 4 to 10). `None` if the time is not
    /// positive.
    fn moments(&self, local: &[f64; SPAN]) -> Option<LineMoments<3>> {
        let (q0, pc, t) = (vec3(local, 4), vec3(local, 7), local[10]);
        if !(t > 0.0 && t.is_finite()) {
            return None;
        }
        // The navigation vector at the end, b = −(q₀ − p t), along a = −p ([`Shooting::segment`]).
        Some(line_moments(&-(q0 - pc * t), &-pc, t))
    }

    /// The scaled residuals of segment `i` from its local unknowns (`local`, [`SPAN`] values
    /// from `BLOCK·i − OFFSET`, the missing ones of the first and last segments ignored): end
    /// position and velocity, Hamiltonian, the jump of `accel_max q` to the next segment (less
    /// the cap's multiplier `μ` along the velocity, where the next waypoint is held on its cap:
    /// the KKT condition on the sphere), and the cap (`‖v‖ = c`, or else `μ = 0`). `None` if
    /// its time is not positive.
    fn block(&self, i: usize, local: &[f64; SPAN]) -> Option<[f64; BLOCK]> {
        Some(self.assemble(i, local, &self.moments(local)?))
    }

    /// [`Shooting::block`] with the segment's [`Shooting::moments`] `m` given.
    fn assemble(&self, i: usize, local: &[f64; SPAN], m: &LineMoments<3>) -> [f64; BLOCK] {
        let am = self.p.accel_max;
        let g = self.p.gravity;
        let v0 = if i == 0 {
            self.p.start_velocity
        } else {
            vec3(local, 0)
        };
        let (q0, pc, t) = (vec3(local, 4), vec3(local, 7), local[10]);
        let last = i + 1 == self.m;
        let v1 = if last {
            self.p.end_velocity
        } else {
            vec3(local, 11)
        };
        // The end state as [`Segment::sample`] forms it.
        let end_position = self.p.waypoints[i] + v0 * t + g * (0.5 * t * t) + m.m1 * am;
        let end_velocity = v0 + g * t + m.m0 * am;
        let (leg, speed) = self.scales[i];
        let dr = (end_position - self.p.waypoints[i + 1]) / leg;
        let dv = (end_velocity - v1) / speed;
        let h = 1.0 + pc.dot(&v0) - am * q0.norm() + q0.dot(&g);
        let mut r = [0.0; BLOCK];
        r[0..3].copy_from_slice(dr.as_slice());
        r[3..6].copy_from_slice(dv.as_slice());
        r[6] = h;
        if !last {
            let mu = local[14];
            let mut jump = (q0 - pc * t - vec3(local, 15)) * am;
            if self.capped[i + 1] {
                // KKT on the ball ‖v‖ ≤ c: the jump is μ v/‖v‖ with μ ≥ 0, c − ‖v‖ ≥ 0 and
                // one of them zero, as the root of Fischer–Burmeister's function.
                let (cap, speed) = (self.p.speed_caps[i + 1], v1.norm());
                if speed > 0.0 {
                    jump -= v1 * (mu / speed);
                }
                // Relative to the cap (positive: zero caps skip the polish).
                let slack = (cap - speed) / cap;
                r[10] = mu + slack - mu.hypot(slack);
            } else {
                r[10] = mu;
            }
            r[7..10].copy_from_slice(jump.as_slice());
        }
        r
    }

    /// The local unknowns of segment `i` ([`Shooting::block`]).
    fn local(&self, x: &[f64], i: usize) -> [f64; SPAN] {
        let mut l = [0.0; SPAN];
        let n = self.size();
        for (c, slot) in l.iter_mut().enumerate() {
            let g = (BLOCK * i + c).wrapping_sub(OFFSET);
            if g < n {
                *slot = x[g];
            }
        }
        l
    }

    /// Rows of segment `i` (11, or 7 for the last).
    fn rows(&self, i: usize) -> usize {
        if i + 1 == self.m {
            7
        } else {
            BLOCK
        }
    }

    /// The local columns of segment `i` that are unknowns of the system (those whose global
    /// index `BLOCK·i + c − OFFSET` lies in `0..size`): a contiguous range.
    fn unknown_columns(&self, i: usize) -> std::ops::Range<usize> {
        let lo = OFFSET.saturating_sub(BLOCK * i);
        let hi = (self.size() + OFFSET - BLOCK * i).min(SPAN);
        lo..hi
    }

    fn residuals(&self, x: &[f64]) -> Option<Vec<f64>> {
        let blocks: Vec<Option<[f64; BLOCK]>> = (0..self.m)
            .into_par_iter()
            .with_min_len(MIN_PER_TASK)
            .map(|i| self.block(i, &self.local(x, i)))
            .collect();
        let mut f = Vec::with_capacity(self.size());
        for (i, b) in blocks.into_iter().enumerate() {
            f.extend_from_slice(&b?[..self.rows(i)]);
        }
        Some(f)
    }

    /// The scale of unknown `c` of segment `i`'s local ones, for its difference step.
    #[cfg(test)]
    fn step_scale(&self, i: usize, c: usize, local: &[f64; SPAN]) -> f64 {
        let speed = self.scales[i].1;
        let (q0, pc, t) = (vec3(local, 4).norm(), vec3(local, 7).norm(), local[10]);
        match c {
            0..=2 | 11..=13 => speed,
            3 | 14 => 1.0,
            7..=9 => q0 / t + pc,
            10 => t,
            _ => q0 + pc * t,
        }
    }

    /// `JᵀJ` (band, lower: `jtj[k][d] = (JᵀJ)[k][k − d]`) and `JᵀF`, with the Jacobian block by
    /// block ([`Shooting::jacobian_block`]). Each task of the pool adds its blocks' products, in
    /// segment order, into a band of its own over the rows they touch ([`Normal`]); the bands
    /// are then added in order. So every sum is the same, term for term, as one pass through
    /// the blocks, and a plan of up to [`MIN_PER_TASK`] segments (one task) builds its band in
    /// place: collecting every block's products first cost a tenth of a polish on slalom.
    fn normal_equations(&self, x: &[f64], f: &[f64]) -> Option<(Vec<[f64; BAND + 1]>, Vec<f64>)> {
        let n = self.size();
        let parts: Vec<Option<Normal>> = (0..self.m)
            .into_par_iter()
            .with_min_len(MIN_PER_TASK)
            .fold(
                || {
                    // Room for every row a task can reach: grown block by block, its band was
                    // copied at each reallocation (3 % of slalom's plan).
                    let rows = n.min(BLOCK * (MIN_PER_TASK + 1));
                    Some(Normal {
                        first: 0,
                        jtj: Vec::with_capacity(rows),
                        jtf: Vec::with_capacity(rows),
                    })
                },
                |part, i| {
                    let mut part = part?;
                    let jb = self.jacobian_block(x, i)?;
                    let rows = &f[BLOCK * i..BLOCK * i + self.rows(i)];
                    part.add(self, i, &block_products(&jb, rows, self.capped[i + 1]));
                    Some(part)
                },
            )
            .collect();
        let mut parts = parts.into_iter().collect::<Option<Vec<_>>>()?;
        if parts.len() == 1 && parts[0].first == 0 && parts[0].jtj.len() == n {
            let whole = parts.pop()?;
            return Some((whole.jtj, whole.jtf));
        }
        let mut jtj = vec![[0.0; BAND + 1]; n];
        let mut jtf = vec![0.0; n];
        for part in parts {
            for (k, (band, grad)) in part.jtj.iter().zip(&part.jtf).enumerate() {
                let (out, g) = (&mut jtj[part.first + k], &mut jtf[part.first + k]);
                *g += grad;
                for (o, b) in out.iter_mut().zip(band) {
                    *o += b;
                }
            }
        }
        Some((jtj, jtf))
    }

    /// The rows of segment `i` differentiated by its local unknowns (`[row][column]`), in
    /// closed form.
    ///
    /// Only the end state depends on the thrust's moments `m₀ = ∫ u/A dτ` and `m₁ = ∫ (t − τ)
    /// u/A dτ`. Along the line `w(σ) = w₀ + σ w₁` of [`Shooting::moments`] (`σ = t − τ`,
    /// `w₀ = p t − q₀`, `w₁ = −p`), `∂û/∂w = (I − ûûᵀ)/‖w‖`, so with
    /// `S_k = ∫₀ᵗ σ^k (I − ûûᵀ)/‖w‖ dσ`:
    /// `∂m₀/∂q₀ = −S₀`, `∂m₀/∂p = t S₀ − S₁`, `∂m₀/∂t = S₀ p + û(t)` and
    /// `∂m₁/∂q₀ = −S₁`, `∂m₁/∂p = t S₁ − S₂`, `∂m₁/∂t = S₁ p + t û(t)`, with
    /// `û(t) = −q₀/‖q₀‖` the thrust at the start. In the plane of the line, `I − ûûᵀ` is
    /// `u⊥u⊥ᵀ` plus the plane's normal `nnᵀ`, so `S_k = B Q_k Bᵀ + nnᵀ tr Q_k` with the plane's
    /// moments `Q_k` ([`plane_support_moments`]). The other rows are linear in the unknowns
    /// but for `‖q₀‖` in `H` and the cap's terms. `None` if the time is not positive.
    ///
    /// Where the line passes exactly through the origin (`q` vanishes in the segment: `q₀ = 0`,
    /// `q(T) = 0`, a switch of the thrust inside it), the moments have no derivative; the
    /// entries are then those of `δ` floored at 1e-14 of the line's size
    /// ([`plane_support_moments`]) and `‖q₀‖`'s derivative at `q₀ = 0` is taken as 0: finite,
    /// a regularised choice rather than a derivative (the difference Jacobian this replaces
    /// regularised by its step instead).
    fn jacobian_block(&self, x: &[f64], i: usize) -> Option<JacobianBlock> {
        let local = self.local(x, i);
        let am = self.p.accel_max;
        let g = self.p.gravity;
        let (q0, pc, t) = (vec3(&local, 4), vec3(&local, 7), local[10]);
        if !(t > 0.0 && t.is_finite()) {
            return None;
        }
        let v0 = if i == 0 {
            self.p.start_velocity
        } else {
            vec3(&local, 0)
        };
        let last = i + 1 == self.m;
        let (leg, speed) = self.scales[i];
        // The moments' derivatives, in the plane of the line.
        let (w0, w1) = (pc * t - q0, -pc);
        let (e1, e2) = plane_basis(&w0, &w1);
        let normal = e1.cross(&e2);
        let to_plane = |w: &Vec3| Vector2::new(w.dot(&e1), w.dot(&e2));
        let (_, q) = plane_support_moments(&to_plane(&w0), &to_plane(&w1), t);
        let s: [Mat3; 3] = std::array::from_fn(|k| {
            let b = Matrix3x2::from_columns(&[e1, e2]);
            b * q[k] * b.transpose() + normal * normal.transpose() * q[k].trace()
        });
        let q0n = q0.norm();
        let u_start = if q0n > 0.0 { -q0 / q0n } else { Vec3::zeros() };
        let dm0 = [-s[0], s[0] * t - s[1]];
        let dm1 = [-s[1], s[1] * t - s[2]];
        let dm0_dt = s[0] * pc + u_start;
        let dm1_dt = s[1] * pc + u_start * t;

        let mut jb = [[0.0; SPAN]; BLOCK];
        // End position (rows 0–2) and velocity (3–5).
        let eye = Mat3::identity();
        put(&mut jb, 0, 0, &eye, t / leg);
        put(&mut jb, 3, 0, &eye, 1.0 / speed);
        for (k, c0) in [4, 7].into_iter().enumerate() {
            put(&mut jb, 0, c0, &dm1[k], am / leg);
            put(&mut jb, 3, c0, &dm0[k], am / speed);
        }
        if !last {
            put(&mut jb, 3, 11, &eye, -1.0 / speed);
        }
        let dr_dt = (v0 + g * t + dm1_dt * am) / leg;
        let dv_dt = (g + dm0_dt * am) / speed;
        for r in 0..3 {
            jb[r][10] = dr_dt[r];
            jb[3 + r][10] = dv_dt[r];
        }
        // H = 1 + p·v₀ − A ‖q₀‖ + q₀·g.
        let dh_dq0 = u_start * am + g;
        for c in 0..3 {
            jb[6][c] = pc[c];
            jb[6][4 + c] = dh_dq0[c];
            jb[6][7 + c] = v0[c];
        }
        if !last {
            // The jump A (q₀ − p t − q₀') − μ v/‖v‖ (capped), and the cap's row.
            put(&mut jb, 7, 4, &eye, am);
            put(&mut jb, 7, 7, &eye, -am * t);
            put(&mut jb, 7, 15, &eye, -am);
            for r in 0..3 {
                jb[7 + r][10] = -am * pc[r];
            }
            if self.capped[i + 1] {
                let (mu, v1) = (local[14], vec3(&local, 11));
                let (cap, vn) = (self.p.speed_caps[i + 1], v1.norm());
                let dir = if vn > 0.0 { v1 / vn } else { Vec3::zeros() };
                if vn > 0.0 {
                    put(
                        &mut jb,
                        7,
                        11,
                        &((eye - dir * dir.transpose()) * (mu / vn)),
                        -1.0,
                    );
                    for r in 0..3 {
                        jb[7 + r][14] = -dir[r];
                    }
                }
                // Fischer–Burmeister's μ + s − ‖(μ, s)‖ with s = (c − ‖v‖)/c; at its kink
                // (μ = s = 0) the element of its generalised Jacobian along (1, 1)/√2.
                let slack = (cap - vn) / cap;
                let root = mu.hypot(slack);
                let (a, b) = if root > 0.0 {
                    (mu / root, slack / root)
                } else {
                    (
                        std::f64::consts::FRAC_1_SQRT_2,
                        std::f64::consts::FRAC_1_SQRT_2,
                    )
                };
                jb[10][14] = 1.0 - a;
                let ds = -dir * ((1.0 - b) / cap);
                for c in 0..3 {
                    jb[10][11 + c] = ds[c];
                }
            } else {
                jb[10][14] = 1.0;
            }
        }
        Some(jb)
    }

    /// [`Shooting::jacobian_block`] by differences of [`Shooting::block`] (forward in the
    /// costates and the time, central in the rest): the tests' reference.
    #[cfg(test)]
    fn jacobian_by_differences(&self, x: &[f64], i: usize) -> Option<JacobianBlock> {
        let local = self.local(x, i);
        // The other columns leave the moments as they are: theirs are reused.
        let base = self.moments(&local)?;
        let block = |l: &[f64; SPAN], c: usize| match c {
            4..=10 => self.block(i, l),
            _ => Some(self.assemble(i, l, &base)),
        };
        let mut jb = [[0.0; SPAN]; BLOCK];
        let at = self.assemble(i, &local, &base);
        for c in self.unknown_columns(i) {
            let costly = (4..=10).contains(&c);
            let step = if costly { FORWARD_STEP } else { FD_STEP };
            let h = step * (local[c].abs() + self.step_scale(i, c, &local)).max(f64::MIN_POSITIVE);
            let mut up = local;
            up[c] += h;
            let ru = block(&up, c)?;
            if costly {
                for r in 0..self.rows(i) {
                    jb[r][c] = (ru[r] - at[r]) / h;
                }
            } else {
                let mut dn = local;
                dn[c] -= h;
                let rd = block(&dn, c)?;
                for r in 0..self.rows(i) {
                    jb[r][c] = (ru[r] - rd[r]) / (2.0 * h);
                }
            }
        }
        Some(jb)
    }

    /// Levenberg–Marquardt on the system from `x` (in place), until it is solved, no trial
    /// step lowers the residual, the cost stalls ([`STALL_WINDOW`]), `max_steps` or `halt`; the
    /// largest residual at the end.
    /// `None` if the residuals at `x` cannot be formed.
    fn levenberg_marquardt(
        &self,
        x: &mut Vec<f64>,
        max_steps: usize,
        halt: Halt<'_>,
    ) -> Option<f64> {
        let mut f = self.residuals(x)?;
        let mut cost = norm2(&f);
        let mut damping = 1e-3_f64;
        let mut work = Vec::new();
        let mut window = cost;
        for step in 0..max_steps {
            if max_abs(&f) <= RESIDUAL_TOL || halt.requested() {
                break;
            }
            if step > 0 && step % STALL_WINDOW == 0 {
                if cost > (1.0 - STALL_DECREASE) * window {
                    break;
                }
                window = cost;
            }
            let Some((jtj, jtf)) = self.normal_equations(x, &f) else {
                break;
            };
            let mut accepted = false;
            // Damped by no more than the residual: near the root the step is Gauss–Newton's, whose
            // convergence is then limited by the Jacobian's accuracy rather than by the damping
            // (slalom: 6 iterations instead of 7, 6.8e-8 to 8.6e-13 in one; the 600 random plans of
            // benches/bench_random_plans.py all converge, to the same totals within 1e-9).
            damping = damping.min(max_abs(&f));
            for _ in 0..MAX_TRIALS {
                let Some(step) = damped_step(&jtj, &jtf, damping, &mut work) else {
                    damping *= 4.0;
                    continue;
                };
                // The step, else a fraction of it, before more damping (which costs a
                // factorisation): on the long grids the full step overshoots every other time
                // while its direction is good, and the damping then cycled without falling.
                let lower = STEP_FRACTIONS.iter().find_map(|&frac| {
                    let trial: Vec<f64> = x.iter().zip(&step).map(|(a, d)| a + frac * d).collect();
                    if !self.times_near(x, &trial) {
                        return None;
                    }
                    let ft = self.residuals(&trial)?;
                    let ct = norm2(&ft);
                    (ct < cost).then_some((trial, ft, ct))
                });
                if let Some(lower) = lower {
                    (*x, f, cost) = lower;
                    damping = (damping / 3.0).max(1e-12);
                    accepted = true;
                    break;
                }
                damping *= 4.0;
            }
            if !accepted {
                break;
            }
        }
        Some(max_abs(&f))
    }

    /// Whether every segment's time at `trial` is within a factor [`TIME_STEP`] of its time at
    /// `x`. The system has other roots, extremals far slower than the plan's, and a step that
    /// long is a jump towards one: from a 12-waypoint climb's stall at 15.43 s the cut-back
    /// steps reached one of 54.5 s, where the damped steps alone had found the minimum.
    fn times_near(&self, x: &[f64], trial: &[f64]) -> bool {
        (0..self.m).all(|i| {
            let (t, u) = (x[BLOCK * i + 6], trial[BLOCK * i + 6]);
            u <= t * TIME_STEP && u * TIME_STEP >= t
        })
    }

    /// The velocities and the segments' extremals at `x`.
    fn polished(&self, x: &[f64], solved: bool) -> Option<Polished> {
        let velocities: Vec<Vec3> = (0..=self.m).map(|i| self.velocity(x, i)).collect();
        let hints = (0..self.m)
            .map(|i| {
                let o = BLOCK * i;
                self.segment(
                    i,
                    velocities[i],
                    velocities[i + 1],
                    vec3(x, o),
                    vec3(x, o + 3),
                    x[o + 6],
                )
            })
            .collect();
        Some(Polished {
            velocities,
            hints,
            solved,
        })
    }
}

/// Segment `i`'s rows differentiated by its local unknowns (`[row][column]`).
type JacobianBlock = [[f64; SPAN]; BLOCK];

/// Writes `scale · m` into rows `r0..r0 + 3` and columns `c0..c0 + 3` of `jb`.
fn put(jb: &mut JacobianBlock, r0: usize, c0: usize, m: &Mat3, scale: f64) {
    for r in 0..3 {
        for c in 0..3 {
            jb[r0 + r][c0 + c] = m[(r, c)] * scale;
        }
    }
}

/// A block's `JᵀJ` as a lower band over its local columns (`gram[c][d] = (JᵀJ)[c][c − d]`,
/// `d ≤ BAND`) and its `JᵀF`.
type BlockProducts = ([[f64; BAND + 1]; SPAN], [f64; SPAN]);

/// The normal equations' rows `first..first + jtj.len()` (unknowns) summed over a run of
/// consecutive blocks ([`Shooting::normal_equations`]).
struct Normal {
    first: usize,
    jtj: Vec<[f64; BAND + 1]>,
    jtf: Vec<f64>,
}

impl Normal {
    /// Adds block `i`'s products, `i` past every block added before.
    fn add(&mut self, s: &Shooting<'_>, i: usize, (gram, grad): &BlockProducts) {
        // The local columns that are unknowns: a contiguous range (cut at both ends).
        let cols = s.unknown_columns(i);
        let lo = BLOCK * i + cols.start - OFFSET;
        let hi = BLOCK * i + cols.end - OFFSET;
        if self.jtj.is_empty() {
            self.first = lo;
        }
        let rows = hi - self.first;
        if self.jtj.len() < rows {
            self.jtj.resize(rows, [0.0; BAND + 1]);
            self.jtf.resize(rows, 0.0);
        }
        for c1 in cols.clone() {
            let g1 = BLOCK * i + c1 - OFFSET - self.first;
            self.jtf[g1] += grad[c1];
            // Columns c1 − d down to the first unknown one.
            let reach = (c1 - cols.start).min(BAND);
            for (o, g) in self.jtj[g1][..=reach].iter_mut().zip(&gram[c1]) {
                *o += g;
            }
        }
    }
}

/// The local columns where row `r` of a block can be nonzero, ascending, with the next
/// waypoint `capped` ([`Shooting::jacobian_block`]; the test holds the difference Jacobian to
/// it): the end position's row reads its component of the previous velocity, the costates and
/// the time; the end velocity's also its component of the next velocity; the Hamiltonian the
/// previous velocity and the costates; the jump's its components of `q₀`, `p` and the next
/// `q₀`, the time and, capped, the next velocity and its multiplier; the cap's row the
/// multiplier and, capped, the next velocity.
fn row_columns(r: usize, capped: bool) -> &'static [usize] {
    const END_POSITION: [[usize; 8]; 3] = [
        [0, 4, 5, 6, 7, 8, 9, 10],
        [1, 4, 5, 6, 7, 8, 9, 10],
        [2, 4, 5, 6, 7, 8, 9, 10],
    ];
    const END_VELOCITY: [[usize; 9]; 3] = [
        [0, 4, 5, 6, 7, 8, 9, 10, 11],
        [1, 4, 5, 6, 7, 8, 9, 10, 12],
        [2, 4, 5, 6, 7, 8, 9, 10, 13],
    ];
    const HAMILTONIAN: [usize; 9] = [0, 1, 2, 4, 5, 6, 7, 8, 9];
    const JUMP: [[usize; 4]; 3] = [[4, 7, 10, 15], [5, 8, 10, 16], [6, 9, 10, 17]];
    const JUMP_CAPPED: [[usize; 8]; 3] = [
        [4, 7, 10, 11, 12, 13, 14, 15],
        [5, 8, 10, 11, 12, 13, 14, 16],
        [6, 9, 10, 11, 12, 13, 14, 17],
    ];
    const CAP: [usize; 1] = [14];
    const CAP_CAPPED: [usize; 4] = [11, 12, 13, 14];
    match (r, capped) {
        (0..=2, _) => &END_POSITION[r],
        (3..=5, _) => &END_VELOCITY[r - 3],
        (6, _) => &HAMILTONIAN,
        (7..=9, false) => &JUMP[r - 7],
        (7..=9, true) => &JUMP_CAPPED[r - 7],
        (_, false) => &CAP,
        (_, true) => &CAP_CAPPED,
    }
}

/// [`BlockProducts`] of the Jacobian rows `jb` (the first `f.len()` of them) and residuals `f`,
/// the next waypoint `capped`.
///
/// Over each row's [`row_columns`] only: a block is mostly zeros (the identities of the
/// velocities, the jump's diagonal blocks), and the dense products were two thirds of a
/// polish's time on the pmm tracks; finding each row's nonzero entries as it went cost a fifth
/// of slalom's plan. Outside those columns every entry is zero (the test holds both Jacobians
/// to it), so the sums are the dense ones term for term (a zero product adds nothing). A
/// non-finite entry inside them makes its own diagonal non-finite, and the factorisation
/// refuses it.
fn block_products(jb: &JacobianBlock, f: &[f64], capped: bool) -> BlockProducts {
    let mut gram = [[0.0; BAND + 1]; SPAN];
    let mut grad = [0.0; SPAN];
    for (r, (row, &fr)) in jb.iter().zip(f).enumerate() {
        let cols = row_columns(r, capped);
        for (j, &c1) in cols.iter().enumerate() {
            let a = row[c1];
            grad[c1] += a * fr;
            let g = &mut gram[c1];
            for &c2 in &cols[..=j] {
                g[c1 - c2] += a * row[c2];
            }
        }
    }
    (gram, grad)
}

/// The step of `(JᵀJ + μ diag(JᵀJ)) δ = −JᵀF` (Marquardt's scaling, the diagonal floored
/// at `1e-30` of its largest entry), or `None` if the band is not positive definite. `work`
/// holds the factor (kept between calls, so that the trials of a step allocate nothing).
fn damped_step(
    jtj: &[[f64; BAND + 1]],
    jtf: &[f64],
    damping: f64,
    work: &mut Vec<[f64; BAND + 1]>,
) -> Option<Vec<f64>> {
    let top = jtj.iter().map(|r| r[0]).fold(0.0, f64::max);
    columns_of(jtj, work);
    for c in work.iter_mut() {
        c[0] += damping * c[0].max(1e-30 * top);
    }
    let rhs: Vec<f64> = jtf.iter().map(|g| -g).collect();
    banded_ldl_solve(work, rhs)
}

/// The lower band `band[k][d] = M[k][k − d]` by columns: `col[j][d] = M[j + d][j]` (zero
/// past the end), into `col`.
fn columns_of(band: &[[f64; BAND + 1]], col: &mut Vec<[f64; BAND + 1]>) {
    let n = band.len();
    col.clear();
    col.resize(n, [0.0; BAND + 1]);
    for (j, c) in col.iter_mut().enumerate() {
        for (d, slot) in c.iter_mut().enumerate().take(n - j) {
            *slot = band[j + d][d];
        }
    }
}

/// Solves `M x = rhs` for the symmetric positive definite `M` given by its band's columns
/// (`col[j][d] = M[j + d][j]`, `d ≤ BAND`, [`columns_of`]), factorising it in place as
/// `M = L D Lᵀ` (into `col[j][d] = L[j + d][j]` below the unit diagonal and `col[j][0] =
/// 1 / D[j]`, so that the substitutions multiply); `None` if a pivot is not positive and finite
/// (where a Cholesky factorisation fails, up to rounding).
///
/// Column by column, each column of the factor updating the next ones by contiguous
/// multiply-subtracts; both substitutions too, so that the chain from one unknown to the next
/// is one multiply-subtract. The pivots chain through one division each: Cholesky's square
/// root on that chain, and the back substitution's dot products, made the solve a quarter
/// slower on slalom's system.
fn banded_ldl_solve(col: &mut [[f64; BAND + 1]], mut rhs: Vec<f64>) -> Option<Vec<f64>> {
    let n = col.len();
    for j in 0..n {
        let pivot = col[j][0];
        if !(pivot > 0.0 && pivot.is_finite()) {
            return None;
        }
        let inv = 1.0 / pivot;
        let a = col[j];
        // M[j + k + d][j + k] −= L[j + k][j] M[j + k + d][j], for d ≤ BAND − k.
        for (k, target) in col[j + 1..].iter_mut().take(BAND).enumerate() {
            let k = k + 1;
            let l = a[k] * inv;
            for (t, &b) in target.iter_mut().zip(&a[k..]) {
                *t -= l * b;
            }
        }
        let c = &mut col[j];
        c[0] = inv;
        for v in &mut c[1..] {
            *v *= inv;
        }
    }
    // L y = rhs, then D z = y, then Lᵀ x = z: each by columns.
    for j in 0..n {
        let y = rhs[j];
        for (r, &c) in rhs[j + 1..].iter_mut().zip(&col[j][1..]) {
            *r -= c * y;
        }
    }
    for (r, c) in rhs.iter_mut().zip(col.iter()) {
        *r *= c[0];
    }
    for j in (1..n).rev() {
        let x = rhs[j];
        for k in 1..=BAND.min(j) {
            rhs[j - k] -= col[j - k][k] * x;
        }
    }
    Some(rhs)
}

fn vec3(x: &[f64], o: usize) -> Vec3 {
    Vec3::new(x[o], x[o + 1], x[o + 2])
}

fn norm2(f: &[f64]) -> f64 {
    f.iter().map(|r| r * r).sum()
}

/// The largest `|f_i|`, infinite if any is NaN (`f64::max` would drop it).
fn max_abs(f: &[f64]) -> f64 {
    f.iter().fold(0.0, |m, r| {
        if r.is_nan() {
            f64::INFINITY
        } else {
            m.max(r.abs())
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_banded_ldl_solves_against_a_dense_solve() {
        // Random SPD band matrices (B Bᵀ plus the identity, B banded) of 1 to 40 unknowns (a
        // plan of one or two segments has 7 or 18; 11 and 12 are the band and one past it),
        // solved here, reusing one buffer, and by nalgebra's dense Cholesky: they agree to
        // rounding (1e-12 of the solution; the condition numbers are below 1e3).
        let mut rand = crate::waypoints::tests::uniform(12345);
        let mut col = Vec::new();
        for n in [1, 2, 7, 11, 12, 18, 40] {
            let mut b = nalgebra::DMatrix::<f64>::zeros(n, n);
            for i in 0..n {
                for j in i.saturating_sub(BAND)..=i {
                    b[(i, j)] = rand();
                }
            }
            // B Bᵀ keeps the band of the lower-triangular B (its entries (i, i − d), d ≤ BAND,
            // the outermost nonzero): the full band is exercised.
            let m = &b * b.transpose() + nalgebra::DMatrix::<f64>::identity(n, n);
            let rhs: Vec<f64> = (0..n).map(|_| rand()).collect();
            columns_of(&lower_band(&m), &mut col);
            let ours = banded_ldl_solve(&mut col, rhs.clone()).unwrap();
            let dense = m
                .cholesky()
                .unwrap()
                .solve(&nalgebra::DVector::from_vec(rhs));
            for i in 0..n {
                assert!(
                    (ours[i] - dense[i]).abs() <= 1e-12 * dense.amax(),
                    "{n}: {i}"
                );
            }
        }
        // Not positive definite (a negative eigenvalue), and pivots NaN or infinite: refused.
        let indefinite = nalgebra::DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        let mut bad = vec![indefinite];
        for v in [f64::NAN, f64::INFINITY, 0.0, -1.0] {
            bad.push(nalgebra::DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, v]));
        }
        for m in bad {
            columns_of(&lower_band(&m), &mut col);
            assert!(banded_ldl_solve(&mut col, vec![1.0, 1.0]).is_none(), "{m}");
        }
    }

    /// The lower band (`band[k][d] = m[k][k − d]`) of a dense symmetric matrix.
    fn lower_band(m: &nalgebra::DMatrix<f64>) -> Vec<[f64; BAND + 1]> {
        let n = m.nrows();
        let mut band = vec![[0.0; BAND + 1]; n];
        for (i, row) in band.iter_mut().enumerate() {
            for (d, slot) in row.iter_mut().enumerate() {
                if d <= i {
                    *slot = m[(i, i - d)];
                }
            }
        }
        band
    }

    #[test]
    fn the_jacobian_in_closed_form_matches_differences() {
        // Every block of a zigzag, uncapped and with caps of 6 m/s on every other waypoint, at
        // the shooting's start from the certified segments of a cautious start and at five
        // random points around it (each unknown moved by up to 20 % and 0.005; the cap
        // multipliers zero in two of them): the closed form against the differences of the
        // residuals (forward with steps of 1e-8 of each unknown's scale in the costates and the
        // time, central with 1e-6 in the rest). They agree to 8e-8 of the block's largest entry
        // at worst, the differences' truncation error (~1e-8 times the curvature); allowed 1e-6.
        use crate::waypoints::tests::{uniform, zigzag};
        let mut rand = uniform(99);
        for capped in [false, true] {
            let mut p = zigzag();
            if capped {
                for (k, c) in p.speed_caps.iter_mut().enumerate() {
                    if k % 2 == 1 {
                        *c = 6.0;
                    }
                }
            }
            let v = crate::waypoints::starts::cautious_start(&p);
            let never = std::sync::atomic::AtomicBool::new(false);
            let (_, segs) = p.evaluate(&v, None, Halt::caller(&never)).unwrap();
            let s = Shooting::new(&p, &v, &segs);
            let x0 = s.start(&v, &segs);
            for trial in 0..6 {
                let x: Vec<f64> = x0
                    .iter()
                    .enumerate()
                    .map(|(k, &a)| {
                        if trial == 0 {
                            a
                        } else if k % BLOCK == 10 && trial % 2 == 0 {
                            0.0
                        } else {
                            a * (1.0 + 0.4 * rand()) + 0.01 * rand()
                        }
                    })
                    .collect();
                for i in 0..s.m {
                    let (Some(ours), Some(fd)) =
                        (s.jacobian_block(&x, i), s.jacobian_by_differences(&x, i))
                    else {
                        panic!("block {i} not formed");
                    };
                    // Outside its row's columns (the products' pattern) an entry is zero, in
                    // the closed form and in the differences alike (there the residual does not
                    // move at all), and no row's columns are more than BAND apart (JᵀJ's band).
                    for r in 0..s.rows(i) {
                        let cols = row_columns(r, s.capped[i + 1]);
                        assert!(cols[cols.len() - 1] - cols[0] <= BAND, "row {r}");
                        for c in (0..SPAN).filter(|c| !cols.contains(c)) {
                            assert!(
                                ours[r][c] == 0.0 && fd[r][c] == 0.0,
                                "capped {capped} trial {trial} block {i} ({r}, {c}) is outside \
                                 the row's columns: {} and {}",
                                ours[r][c],
                                fd[r][c]
                            );
                        }
                    }
                    let top = fd.iter().flatten().fold(0.0_f64, |m, a| m.max(a.abs()));
                    for r in 0..s.rows(i) {
                        for c in s.unknown_columns(i) {
                            let err = (ours[r][c] - fd[r][c]).abs();
                            assert!(
                                err <= 1e-6 * top,
                                "capped {capped} trial {trial} block {i} ({r}, {c}): {} vs {}",
                                ours[r][c],
                                fd[r][c]
                            );
                        }
                    }
                }
            }
        }
    }

    /// Every entry of the closed form against the differences, on the unknown columns of every
    /// block, within `tol` of each block's largest entry.
    fn assert_jacobian_matches(s: &Shooting<'_>, x: &[f64], tol: f64, what: &str) {
        for i in 0..s.m {
            let (Some(ours), Some(fd)) = (s.jacobian_block(x, i), s.jacobian_by_differences(x, i))
            else {
                panic!("{what}: block {i} not formed");
            };
            let top = fd.iter().flatten().fold(0.0_f64, |m, a| m.max(a.abs()));
            for r in 0..s.rows(i) {
                for c in s.unknown_columns(i) {
                    let err = (ours[r][c] - fd[r][c]).abs();
                    assert!(
                        err <= tol * top,
                        "{what}: block {i} ({r}, {c}): {} vs {}",
                        ours[r][c],
                        fd[r][c]
                    );
                }
            }
        }
    }

    #[test]
    fn the_jacobian_holds_on_active_caps_beyond_them_and_at_the_kink() {
        // The zigzag with caps of 3 m/s on every other waypoint, its system solved by
        // Levenberg–Marquardt: caps active with positive multipliers (asserted), where the cap's
        // row is smooth; then with each capped speed 10 % over its cap. Tolerance as in the
        // test above (the differences' truncation, 1e-8 of the curvature; allowed 1e-6).
        use crate::waypoints::tests::zigzag;
        let mut p = zigzag();
        for (k, c) in p.speed_caps.iter_mut().enumerate() {
            if k % 2 == 1 {
                *c = 3.0;
            }
        }
        let v = crate::waypoints::starts::cautious_start(&p);
        let never = std::sync::atomic::AtomicBool::new(false);
        let halt = Halt::caller(&never);
        let (_, segs) = p.evaluate(&v, None, halt).unwrap();
        let s = Shooting::new(&p, &v, &segs);
        let mut x = s.start(&v, &segs);
        assert!(s.levenberg_marquardt(&mut x, MAX_STEPS, halt).unwrap() <= RESIDUAL_TOL);
        let active: Vec<usize> = (0..s.m - 1)
            .filter(|&i| s.capped[i + 1] && x[BLOCK * i + 10] > 1e-3)
            .collect();
        assert!(active.len() >= 2, "{active:?}");
        assert_jacobian_matches(&s, &x, 1e-6, "solved");
        let mut over = x.clone();
        for i in 0..s.m - 1 {
            if s.capped[i + 1] {
                for k in 7..10 {
                    over[BLOCK * i + k] *= 1.1;
                }
            }
        }
        assert_jacobian_matches(&s, &over, 1e-6, "over the caps");

        // At the kink of Fischer–Burmeister's function (μ = 0 on the cap exactly) the cap's
        // row is the element along (1, 1)/√2 of its generalised Jacobian.
        let i = active[0];
        let mut kink = x.clone();
        kink[BLOCK * i + 7..BLOCK * i + 10].copy_from_slice(&[3.0, 0.0, 0.0]);
        kink[BLOCK * i + 10] = 0.0;
        let jb = s.jacobian_block(&kink, i).unwrap();
        // (The same arithmetic as the code's: equal to rounding, 1e-15.)
        let e = 1.0 - std::f64::consts::FRAC_1_SQRT_2;
        let want = [-e / 3.0, 0.0, 0.0, e];
        for (k, w) in want.iter().enumerate() {
            assert!((jb[10][11 + k] - w).abs() <= 1e-15, "column {}", 11 + k);
        }

        // Where the costate line passes through the origin (q₀ = 0) the entries are a
        // regularised choice, but finite.
        let mut origin = x.clone();
        origin[BLOCK * i..BLOCK * i + 3].copy_from_slice(&[0.0; 3]);
        let jb = s.jacobian_block(&origin, i).unwrap();
        assert!(jb.iter().flatten().all(|a| a.is_finite()));
    }
}
