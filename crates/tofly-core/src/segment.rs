//! One solved two-point segment: closed-form state, costates, Hamiltonian and
//! sensitivities (paper, eqs. "solution form" and "costate"; math.md,
//! "Costate, Hamiltonian, sensitivities").

use crate::linalg::plane_basis;
use crate::line_integrals::{line_moments, line_norm_integral};
use crate::reachable::support;
use crate::{Problem, Vec3};
use nalgebra::{Matrix3, SMatrix, SVector, Vector4};

/// `∂²T*/∂(v₀, v_f)²`, ordered `(v₀, v_f)` (s³/m²).
pub type VelocityHessian = SMatrix<f64, 6, 6>;

/// State and thrust at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Position (m).
    pub position: Vec3,
    /// Velocity (m/s).
    pub velocity: Vec3,
    /// Acceleration `thrust + gravity` (m/s²).
    pub acceleration: Vec3,
    /// Specific thrust `u` (m/s²), of norm `accel_max` on a segment of positive duration.
    pub thrust: Vec3,
}

/// Gradients of the minimum time `T*` with respect to the problem data.
///
/// Exact (envelope theorem on the certificate of minimality), checked against
/// finite differences in the tests. Undefined (NaN) for a zero-duration segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensitivities {
    /// `∂T*/∂r₀ = p` (s/m).
    pub start_position: Vec3,
    /// `∂T*/∂v₀ = q(0)` (s²/m).
    pub start_velocity: Vec3,
    /// `∂T*/∂r_f = −p` (s/m).
    pub end_position: Vec3,
    /// `∂T*/∂v_f = −q(T)` (s²/m).
    pub end_velocity: Vec3,
    /// `∂T*/∂g` (s³/m).
    pub gravity: Vec3,
    /// `∂T*/∂accel_max` (s³/m).
    pub accel_max: f64,
}

/// A minimum-time trajectory between two states.
///
/// The thrust is `accel_max · d(t)/‖d(t)‖` with the costate line
/// `d(t) = b + a (T − t)`; in the paper's notation `η ∝ d(0)` and `ξ ∝ a`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub(crate) problem: Problem,
    pub(crate) duration: f64,
    pub(crate) a: Vec3,
    pub(crate) b: Vec3,
    pub(crate) iterations: usize,
}

impl Segment {
    /// The problem this segment solves.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The minimum time `T*` (s). It is also a certified lower bound: every
    /// shorter time was proven unreachable by the solver.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Outer iterations of the certified solve (a diagnostic).
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// The paper's navigation-formula vectors `(η, ξ)` with `‖η‖ = 1`:
    /// the thrust direction is `(η − ξ t)/‖η − ξ t‖`.
    /// `None` for a zero-duration segment or if `d(0) = 0`.
    pub fn navigation_vectors(&self) -> Option<(Vec3, Vec3)> {
        let d0 = self.b + self.a * self.duration;
        let n = d0.norm();
        (self.duration > 0.0 && n > 0.0).then(|| (d0 / n, self.a / n))
    }

    fn direction(&self, t: f64) -> Vec3 {
        self.direction_at_scale(t, self.direction_scale())
    }

    /// The size of `d(t)` below which its direction is rounding noise (relative 1e-12).
    fn direction_scale(&self) -> f64 {
        1e-12 * (self.b.norm() + self.a.norm() * self.duration)
    }

    /// [`Segment::direction`] with its [`Segment::direction_scale`] given.
    fn direction_at_scale(&self, t: f64, small: f64) -> Vec3 {
        let d = self.b + self.a * (self.duration - t);
        let n = d.norm();
        if n > small {
            d / n
        } else {
            // At the switching instant of a bang-bang arc d ≈ 0 and its direction is
            // rounding noise: take the limit from inside the segment, d(t + ε) ∝ −a at
            // its start and d(t − ε) ∝ a elsewhere.
            if t < 0.5 * self.duration {
                -self.a.normalize()
            } else {
                self.a.normalize()
            }
        }
    }

    /// The specific thrust at `t` ∈ [0, T], m/s²: [`Segment::sample`]'s, without the states.
    pub fn thrust(&self, t: f64) -> Vec3 {
        if self.duration <= 0.0 {
            Vec3::zeros()
        } else {
            self.direction(t) * self.problem.accel_max
        }
    }

    /// The thrust at `k` equally spaced instants of `[0, T]`, both ends included (`k ≥ 2`; at
    /// the start only for `k = 1`): the values of [`Segment::thrust`] at `T j/(k − 1)`, with the
    /// segment's scale computed once (verification samples every segment).
    pub fn thrust_samples(&self, k: usize) -> impl Iterator<Item = Vec3> + '_ {
        let small = self.direction_scale();
        let last = k.saturating_sub(1).max(1) as f64;
        (0..k).map(move |j| {
            if self.duration <= 0.0 {
                Vec3::zeros()
            } else {
                let t = self.duration * (j as f64 / last);
                self.direction_at_scale(t, small) * self.problem.accel_max
            }
        })
    }

    /// Position, velocity, acceleration and thrust at time `t`, in closed form.
    ///
    /// Meant for `0 ≤ t ≤ duration`; outside, it extends the same extremal.
    pub fn sample(&self, t: f64) -> Sample {
        let p = &self.problem;
        let g = p.gravity;
        if self.duration <= 0.0 {
            return Sample {
                position: p.start_position + p.start_velocity * t + g * (0.5 * t * t),
                velocity: p.start_velocity + g * t,
                acceleration: g,
                thrust: Vec3::zeros(),
            };
        }
        let w0 = self.b + self.a * (self.duration - t);
        let m = line_moments(&w0, &self.a, t);
        let thrust = self.thrust(t);
        Sample {
            position: p.start_position
                + p.start_velocity * t
                + g * (0.5 * t * t)
                + m.m1 * p.accel_max,
            velocity: p.start_velocity + g * t + m.m0 * p.accel_max,
            acceleration: thrust + g,
            thrust,
        }
    }

    /// `κ = 1/(1 + η·g + ξ·v₀)` in the scaling where `H ≡ 0` (math.md); positive for a normal
    /// extremal.
    fn kappa(&self) -> f64 {
        let p = &self.problem;
        let d0 = self.b + self.a * self.duration;
        1.0 / (self.a.dot(&p.start_velocity) + p.accel_max * d0.norm() + d0.dot(&p.gravity))
    }

    /// Costates `(p, q(t))`, normalised so that the Hamiltonian is zero.
    ///
    /// `p` (position costate, constant) and `q(t) = −κ d(t)` (velocity costate).
    pub fn costates(&self, t: f64) -> (Vec3, Vec3) {
        let k = self.kappa();
        (-self.a * k, -(self.b + self.a * (self.duration - t)) * k)
    }

    /// `H = 1 + p·v + q·(u + g)` at time `t`; zero along the whole optimal arc.
    pub fn hamiltonian(&self, t: f64) -> f64 {
        let (p, q) = self.costates(t);
        let s = self.sample(t);
        1.0 + p.dot(&s.velocity) + q.dot(&s.acceleration)
    }

    /// Exact gradients of `T*` with respect to the problem data.
    pub fn sensitivities(&self) -> Sensitivities {
        let t = self.duration;
        if t <= 0.0 {
            let nan = Vec3::repeat(f64::NAN);
            return Sensitivities {
                start_position: nan,
                start_velocity: nan,
                end_position: nan,
                end_velocity: nan,
                gravity: nan,
                accel_max: f64::NAN,
            };
        }
        let k = self.kappa();
        let (p, q0) = self.costates(0.0);
        let norm_integral = line_norm_integral(&self.b, &self.a, t);
        Sensitivities {
            start_position: p,
            start_velocity: q0,
            end_position: -p,
            end_velocity: self.b * k,
            gravity: -(self.a * (0.5 * t * t) + self.b * t) * k,
            accel_max: -k * norm_integral,
        }
    }

    /// The Hessian of `T*` with respect to the boundary velocities `(v₀, v_f)`.
    ///
    /// Implicit differentiation of the optimality conditions. With `w(τ) = b + a τ` and
    /// `u = w/‖w‖`, the segment satisfies `A ∇h(a, b; T) = Δ(T)` (`reachable`, with
    /// `A = accel_max`); linearising in `(a, b, T)` and the velocities, with the scale of
    /// `(a, b)` fixed by `(a, b)·(da, db) = 0`, gives a 7×7 system
    ///
    /// ```text
    /// A ∇²h (da, db) + (A (T u_T, u_T) + (v₀ + g T, g)) dT = (−T dv₀, dv_f − dv₀),
    /// ```
    ///
    /// with `u_T` the thrust direction at `t = 0`. Differentiating the gradient
    /// `(−κ d(0), κ b)` ([`Self::sensitivities`]) along the solution gives the Hessian.
    /// `∇²h` comes from the closed-form moments `Q_k = ∫ τ^k u⊥u⊥ᵀ/‖w‖ dτ` in the plane of
    /// `(a, b)` (`line_integrals.rs`), and its trace out of the plane. Where the costate line
    /// passes through the origin the exact Hessian degenerates (the thrust flips sign there);
    /// the floor on the line's distance from the origin in those moments keeps it finite,
    /// which is what a Newton model needs.
    /// `None` for a zero-duration segment or a singular system.
    pub fn velocity_hessian(&self) -> Option<VelocityHessian> {
        let t = self.duration;
        if t <= 0.0 {
            return None;
        }
        let p = &self.problem;
        let am = p.accel_max;
        let (a, b) = (self.a, self.b);
        let (e1, e2) = plane_basis(&a, &b);
        let e = Matrix3::from_columns(&[e1, e2, e1.cross(&e2)]);
        let lp = Vector4::new(a.dot(&e1), a.dot(&e2), b.dot(&e1), b.dot(&e2));
        let s = support(&lp, t);
        // Blocks of ∇²h in the frame (e1, e2, e3): Q_k in the plane and tr Q_k = ∫ τ^k/‖w‖
        // normal to it (u⊥u⊥ᵀ has unit trace in 2D; I − uuᵀ is e3e3ᵀ + u⊥u⊥ᵀ in 3D).
        let block = |r: usize, c: usize| {
            let q = s.hess.fixed_view::<2, 2>(r, c).into_owned();
            let mut m = Matrix3::zeros();
            m.fixed_view_mut::<2, 2>(0, 0).copy_from(&q);
            m[(2, 2)] = q.trace();
            e * m * e.transpose()
        };
        let d0 = b + a * t;
        let u0 = self.direction(0.0);
        let mut m = SMatrix::<f64, 7, 7>::zeros();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(block(0, 0) * am));
        m.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(block(0, 2) * am));
        m.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(block(2, 0) * am));
        m.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(block(2, 2) * am));
        let c_r = u0 * (am * t) + p.start_velocity + p.gravity * t;
        let c_v = u0 * am + p.gravity;
        m.fixed_view_mut::<3, 1>(0, 6).copy_from(&c_r);
        m.fixed_view_mut::<3, 1>(3, 6).copy_from(&c_v);
        m.fixed_view_mut::<1, 3>(6, 0).copy_from(&a.transpose());
        m.fixed_view_mut::<1, 3>(6, 3).copy_from(&b.transpose());
        let mut rhs = SMatrix::<f64, 7, 6>::zeros();
        for k in 0..3 {
            rhs[(k, k)] = -t;
            rhs[(3 + k, k)] = -1.0;
            rhs[(3 + k, 3 + k)] = 1.0;
        }
        let x = m.lu().solve(&rhs)?;
        let k = self.kappa();
        let mut hess = VelocityHessian::zeros();
        for j in 0..6 {
            let col: SVector<f64, 7> = x.column(j).into_owned();
            let da = Vec3::new(col[0], col[1], col[2]);
            let db = Vec3::new(col[3], col[4], col[5]);
            let dt = col[6];
            let dv0 = if j < 3 {
                Vec3::ith(j, 1.0)
            } else {
                Vec3::zeros()
            };
            let dd0 = db + da * t + a * dt;
            let dden =
                da.dot(&p.start_velocity) + a.dot(&dv0) + am * u0.dot(&dd0) + dd0.dot(&p.gravity);
            let dk = -k * k * dden;
            let dg0 = -(d0 * dk + dd0 * k);
            let dgf = b * dk + db * k;
            hess.fixed_view_mut::<3, 1>(0, j).copy_from(&dg0);
            hess.fixed_view_mut::<3, 1>(3, j).copy_from(&dgf);
        }
        hess.iter().all(|x| x.is_finite()).then_some(hess)
    }
}
