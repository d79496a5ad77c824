//! Integrals of the navigation formula.
//!
//! Along an optimal arc the thrust direction is the unit vector of a line in
//! costate space (paper, eq. "optimal input"; math.md, "Form of the optimal
//! control"). Every quantity tofly needs — velocity and position gained from the
//! thrust, the support function of the reachable set and its Hessian — is an
//! integral over a line `w(σ) = w0 + σ w1`, `σ ∈ [0, len]`:
//!
//! * `m0 = ∫ w/‖w‖ dσ`, `m1 = ∫ σ w/‖w‖ dσ`, `norm = ∫ ‖w‖ dσ` ([`line_moments`]);
//! * `Q_k = ∫ σ^k u⊥u⊥ᵀ/‖w‖ dσ` in a plane, with the support function's moments
//!   ([`plane_support_moments`]).
//!
//! Write `w = w_c + y ê/…` about the point of closest approach: `ê = w1/A` with
//! `A = ‖w1‖`, `y = w·ê`, `δ = ‖w_c‖`, `ρ = ‖w‖ = √(δ² + y²)`. In these variables
//! the integrals have closed forms in `ρ` and `asinh(y/δ)`; they replace the
//! paper's `S`, `V_ξ`, `X_ξ` (eq. "optim integrals") and stay accurate in the
//! regimes where those break: a line through the origin (`δ → 0`, the 1D
//! bang-bang limit, σ → 1 in the paper's variables) and a line far from it.
//! When the line is far from the origin compared with the interval (the
//! `μ → 0` regime), the integrand is analytic on a large ellipse around the
//! interval and 16-point Gauss–Legendre is exact to rounding; the closed forms
//! would cancel catastrophically there, so the two are switched by a Bernstein
//! ellipse test.

use nalgebra::{Matrix2, SVector, Vector2};

/// Positive Gauss–Legendre nodes on `[-1, 1]` and their weights (16 points).
const GAUSS_LEGENDRE_16: [(f64, f64); 8] = [
    (0.09501250983763744, 0.18945061045506864),
    (0.2816035507792589, 0.18260341504492364),
    (0.45801677765722737, 0.16915651939500265),
    (0.6178762444026438, 0.1495959888165767),
    (0.755404408355003, 0.12462897125553407),
    (0.8656312023878318, 0.0951585116824926),
    (0.9445750230732326, 0.062253523938647456),
    (0.9894009349916499, 0.027152459411754176),
];

/// Bernstein-ellipse parameter above which 16-point Gauss–Legendre is used.
/// The quadrature error decays like `ρ^(−32)`; at `ρ = 4` that is below 1e-18
/// relative, far under rounding.
const BERNSTEIN_RHO: f64 = 4.0;

/// `m0 = ∫ u`, `m1 = ∫ σ u` and `norm = ∫ ‖w‖` over `σ ∈ [0, len]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineMoments<const D: usize> {
    /// `∫₀^len w/‖w‖ dσ`.
    pub m0: SVector<f64, D>,
    /// `∫₀^len σ w/‖w‖ dσ`.
    pub m1: SVector<f64, D>,
    /// `∫₀^len ‖w‖ dσ`.
    pub norm: f64,
}

/// The line in closest-approach coordinates.
#[derive(Clone, Copy)]
struct Closest<const D: usize> {
    /// `‖w1‖`.
    a: f64,
    /// `1/‖w1‖`.
    inv_a: f64,
    /// `w1/‖w1‖`.
    e: SVector<f64, D>,
    /// Parameter of the closest approach, `σ_c = −(w0·w1)/A²`.
    sc: f64,
    /// Closest point `w_c = w0 + σ_c w1`, orthogonal to `ê`.
    wc: SVector<f64, D>,
    /// `δ = ‖w_c‖` and `δ²`.
    delta: f64,
    delta2: f64,
    /// `y` at both ends, `y = A (σ − σ_c)`.
    y0: f64,
    y1: f64,
    /// `ρ = ‖w‖` at both ends.
    r0: f64,
    r1: f64,
}

impl<const D: usize> Closest<D> {
    /// `None` when Gauss–Legendre is accurate (line far from the origin or constant).
    #[inline]
    fn new(w0: &SVector<f64, D>, w1: &SVector<f64, D>, len: f64) -> Option<Self> {
        let a2 = w1.norm_squared();
        // An overflowing `A²` goes to the quadrature, as an infinite `A` would through
        // the ellipse test. (`w0·w1` may still overflow for huge lines; the solver only
        // passes lines of order one, in scaled units.)
        if a2 == 0.0 || a2 == f64::INFINITY || len <= 0.0 {
            return None;
        }
        // `σ_c = −(w0·w1)/A²` needs no square root, so `w_c` and `δ` do not wait
        // for `A`, nor do the norms at the ends; then `y₀ = −A σ_c`.
        let sc = -w0.dot(w1) / a2;
        let wc = w0 + w1 * sc;
        let delta2 = wc.norm_squared();
        let a = a2.sqrt();
        let delta = delta2.sqrt();
        let y0 = -a * sc;
        // Singularities of the integrand at σ = σ_c ± iδ/A, mapped to [-1, 1]:
        // `z = ((σ_c − ½len) ± iδ/A)/(½len)`. Outside the ellipse of semi-axes
        // `big` and `small` when `(Re z/big)² + (Im z/small)² ≥ 1`, tested here
        // multiplied through by `(A · ½len · big · small)²`, free of divisions
        // (`A (σ_c − ½len) = −(y₀ + A ½len)`).
        let half = 0.5 * len;
        let big = 0.5 * (BERNSTEIN_RHO + 1.0 / BERNSTEIN_RHO);
        let small = 0.5 * (BERNSTEIN_RHO - 1.0 / BERNSTEIN_RHO);
        let ah = a * half;
        let re = (y0 + ah) * small;
        let im = delta * big;
        let radius = ah * (big * small);
        if re * re + im * im >= radius * radius {
            return None;
        }
        let inv_a = 1.0 / a;
        Some(Self {
            a,
            inv_a,
            e: w1 * inv_a,
            sc,
            wc,
            delta,
            delta2,
            y0,
            y1: y0 + a * len,
            r0: w0.norm(),
            r1: (w0 + w1 * len).norm(),
        })
    }

    /// `[ρ]` without cancellation.
    #[inline]
    fn d_rho(&self) -> f64 {
        let s = self.r0 + self.r1;
        if s > 0.0 {
            (self.y1 - self.y0) * (self.y1 + self.y0) / s
        } else {
            0.0
        }
    }

    /// `[asinh(y/δ)]`, for `δ > 0`, without cancellation when both ends lie on one side.
    ///
    /// `asinh(y/δ) = ln((y + ρ)/δ)`; with both ends at `y ≥ 0` the difference is
    /// `ln_1p(([y] + [ρ])/(y₀ + ρ₀))`, and its mirror image for `y ≤ 0`. The
    /// numerator is `≥ 0` however `ρ` rounds. The denominator is `≥ δ` in exact
    /// arithmetic and is held there: `ρ` is the norm of the vector, which is zero
    /// at an end on the origin, while `y` and `δ` there are rounding noise.
    #[inline]
    fn d_asinh(&self) -> f64 {
        let (y0, y1, r0, r1) = (self.y0, self.y1, self.r0, self.r1);
        if y0 >= 0.0 {
            ((y1 - y0 + self.d_rho()) / (y0 + r0).max(self.delta)).ln_1p()
        } else if y1 <= 0.0 {
            ((y1 - y0 - self.d_rho()) / (r1 - y1).max(self.delta)).ln_1p()
        } else if self.delta > 1e-150 {
            // One logarithm: ln((y₁ + ρ₁)(ρ₀ − y₀)/δ²), safe from underflow at this δ.
            ((y1 + r1) * (r0 - y0) / self.delta2).ln()
        } else {
            let ld = self.delta.ln();
            ((y1 + r1).ln() - ld) + ((r0 - y0).ln() - ld)
        }
    }

    /// `[y ρ]`.
    #[inline]
    fn d_y_rho(&self) -> f64 {
        self.y1 * self.r1 - self.y0 * self.r0
    }
}

/// The moments of the unit vector along `w0 + σ w1` over `σ ∈ [0, len]`.
///
/// The line must not vanish identically (`w0 = w1 = 0`); it may pass through
/// the origin.
pub fn line_moments<const D: usize>(
    w0: &SVector<f64, D>,
    w1: &SVector<f64, D>,
    len: f64,
) -> LineMoments<D> {
    match Closest::new(w0, w1, len) {
        Some(c) => closed_form(&c, &Brackets::new(&c)),
        None => gauss_legendre(w0, w1, len),
    }
}

/// `∫₀^len ‖w0 + σ w1‖ dσ` alone: the support function, without the moments.
pub fn line_norm_integral<const D: usize>(
    w0: &SVector<f64, D>,
    w1: &SVector<f64, D>,
    len: f64,
) -> f64 {
    line_norm_integral_and_end(w0, w1, len).0
}

/// [`line_norm_integral`] and the norm at the end of the interval, `‖w0 + len w1‖`,
/// which the closed form computes on the way (the slope of the support function in `len`).
#[inline]
pub fn line_norm_integral_and_end<const D: usize>(
    w0: &SVector<f64, D>,
    w1: &SVector<f64, D>,
    len: f64,
) -> (f64, f64) {
    match Closest::new(w0, w1, len) {
        Some(c) => {
            let d2_l = if c.delta > 0.0 {
                c.delta2 * c.d_asinh()
            } else {
                0.0
            };
            (0.5 * (c.d_y_rho() + d2_l) * c.inv_a, c.r1)
        }
        None => {
            let half = 0.5 * len;
            let sum: f64 = GAUSS_LEGENDRE_16
                .iter()
                .map(|&(x, wt)| {
                    let lo = (w0 + w1 * (half * (1.0 - x))).norm();
                    let hi = (w0 + w1 * (half * (1.0 + x))).norm();
                    wt * (lo + hi)
                })
                .sum();
            (half * sum, (w0 + w1 * len).norm())
        }
    }
}

/// The bracketed terms the closed forms share: `[ρ]`, `[y ρ]` and `[asinh(y/δ)]`
/// (zero when `δ = 0`, where it only ever appears multiplied by `δ`).
#[derive(Clone, Copy)]
struct Brackets {
    d_rho: f64,
    d_y_rho: f64,
    lam: f64,
}

impl Brackets {
    #[inline]
    fn new<const D: usize>(c: &Closest<D>) -> Self {
        Self {
            d_rho: c.d_rho(),
            d_y_rho: c.d_y_rho(),
            lam: if c.delta > 0.0 { c.d_asinh() } else { 0.0 },
        }
    }
}

fn closed_form<const D: usize>(c: &Closest<D>, br: &Brackets) -> LineMoments<D> {
    let (d_rho, d_y_rho, l) = (br.d_rho, br.d_y_rho, br.lam);
    // δ·[asinh] and δ²·[asinh] tend to zero with δ; `wc` carries the factor δ.
    let wc_l = c.wc * l;
    let d2_l = c.delta2 * l;
    let ia = c.inv_a;
    let m0 = (c.e * d_rho + wc_l) * ia;
    // Twice `· (1/A)`: `1/A²` itself overflows for `A < 1e-154`.
    let m1 = m0 * c.sc + (c.e * (0.5 * (d_y_rho - d2_l)) + c.wc * d_rho) * ia * ia;
    let norm = 0.5 * (d_y_rho + d2_l) * ia;
    LineMoments { m0, m1, norm }
}

fn gauss_legendre<const D: usize>(
    w0: &SVector<f64, D>,
    w1: &SVector<f64, D>,
    len: f64,
) -> LineMoments<D> {
    let half = 0.5 * len;
    let mut out = LineMoments {
        m0: SVector::zeros(),
        m1: SVector::zeros(),
        norm: 0.0,
    };
    for &(x, wt) in &GAUSS_LEGENDRE_16 {
        let k = wt * half;
        for s in [half * (1.0 - x), half * (1.0 + x)] {
            let w = w0 + w1 * s;
            let r = w.norm();
            let u = w * (1.0 / r);
            out.m0 += u * k;
            out.m1 += u * (k * s);
            out.norm += r * k;
        }
    }
    out
}

/// `Q_k = ∫₀^len σ^k u⊥u⊥ᵀ/‖w‖ dσ` for `k = 0, 1, 2`, for a line in the plane.
///
/// `u⊥` is the unit vector of `w` turned by 90°; `I − uuᵀ = u⊥u⊥ᵀ` in 2D, so
/// these are the blocks of the Hessian of the support function `∫‖w‖`. Where
/// the line passes exactly through the origin the transverse entries diverge
/// like `ln(1/δ)`; `δ` is floored at `1e-14` of the line's size there, which
/// keeps them finite for a Newton direction.
/// (The solver takes them from [`plane_support_moments`]; the tests check them alone.)
#[cfg(test)]
fn plane_hessian_moments(w0: &Vector2<f64>, w1: &Vector2<f64>, len: f64) -> [Matrix2<f64>; 3] {
    plane_support_moments(w0, w1, len).1
}

/// [`line_moments`] and the Hessian moments `Q_k` of one line in the plane, from one
/// closest-approach setup: the support function with its gradient and Hessian.
pub fn plane_support_moments(
    w0: &Vector2<f64>,
    w1: &Vector2<f64>,
    len: f64,
) -> (LineMoments<2>, [Matrix2<f64>; 3]) {
    match Closest::new(w0, w1, len) {
        Some(c) => {
            let br = Brackets::new(&c);
            // The line's size `‖w0‖ + ‖w1‖ len`, for the floor of δ.
            let size = c.r0 + c.a * len;
            (closed_form(&c, &br), hessian_closed_form(&c, size, &br))
        }
        None => plane_gauss_legendre(w0, w1, len),
    }
}

/// `shared` are the moments' brackets of `c`, reused when `δ` is not floored.
///
/// With `n = ê` turned by 90°, `w = y ê + d n` for the signed offset `d`, so
/// `u⊥u⊥ᵀ = (y² N − y d S + d² E)/ρ²` with `N = nnᵀ`, `S = nêᵀ + ênᵀ`,
/// `E = êêᵀ`. All three are symmetric and, with `p = ê₁²`, `q = ê₂²`, `r = ê₁ê₂`,
/// `N = [q, −r; −r, p]`, `S = [−2r, p − q; p − q, 2r]`, `E = [p, r; r, q]`: the
/// result is built entrywise from its three distinct entries.
fn hessian_closed_form(c: &Closest<2>, size: f64, shared: &Brackets) -> [Matrix2<f64>; 3] {
    let e = c.e;
    // Signed offset along n = (−ê₂, ê₁), floored away from zero (see the doc comment).
    let floor = 1e-14 * size;
    let ds = e[0] * c.wc[1] - e[1] * c.wc[0];
    let (d, cl, br) = if ds.abs() < floor {
        let d = floor.copysign(ds + 0.0);
        let ad = d.abs();
        let cl = Closest {
            delta: ad,
            delta2: ad * ad,
            r0: (ad * ad + c.y0 * c.y0).sqrt(),
            r1: (ad * ad + c.y1 * c.y1).sqrt(),
            ..*c
        };
        (d, cl, Brackets::new(&cl))
    } else {
        // In the plane `w_c = δ n` up to rounding: the moments' δ, ρ and brackets hold.
        (c.delta.copysign(ds), *c, *shared)
    };
    let (y0, y1) = (cl.y0, cl.y1);
    let (ir0, ir1) = (1.0 / cl.r0, 1.0 / cl.r1);
    let lam = br.lam;
    let y_over_r = y1 * ir1 - y0 * ir0;
    let inv_r = ir1 - ir0;
    let d2 = cl.delta2;
    // K_k = ∫ y^k / ρ³ dy, each multiplied by the power of δ it appears with.
    let d2k0 = y_over_r;
    let d2k1 = -d2 * inv_r;
    let d2k2 = d2 * (lam - y_over_r);
    let k1 = -inv_r;
    let k2 = lam - y_over_r;
    let k3 = br.d_rho + d2 * inv_r;
    let k4 = 0.5 * br.d_y_rho - 1.5 * d2 * lam + d2 * y_over_r;
    let (p, q, r) = (e[0] * e[0], e[1] * e[1], e[0] * e[1]);
    let (s00, s01, s11) = (-2.0 * r, p - q, 2.0 * r);
    // C_j = ∫ y^j (y² N − y δ S + δ² E)/ρ³ dy as its entries (00, 01, 11).
    let cj = |kn: f64, ks: f64, ke: f64| {
        [
            q * kn - s00 * ks + p * ke,
            -r * kn - s01 * ks + r * ke,
            p * kn - s11 * ks + q * ke,
        ]
    };
    let c0 = cj(k2, d * k1, d2k0);
    let c1 = cj(k3, d * k2, d2k1);
    let c2 = cj(k4, d * k3, d2k2);
    // Back from y to σ = σ_c + y/A: Q_k = ∫ σ^k … dσ, with dσ = dy/A.
    let (ia, sc) = (cl.inv_a, cl.sc);
    let (t1, t3) = (2.0 * sc * ia, sc * sc);
    let sym = |x: [f64; 3]| Matrix2::new(x[0], x[1], x[1], x[2]);
    let q0 = std::array::from_fn(|i| c0[i] * ia);
    let q1 = std::array::from_fn(|i| (c0[i] * sc + c1[i] * ia) * ia);
    let q2 = std::array::from_fn(|i| (c0[i] * t3 + c1[i] * t1 + c2[i] * ia * ia) * ia);
    [sym(q0), sym(q1), sym(q2)]
}

/// The moments and Hessian moments by 16-point Gauss–Legendre, sharing `w` and
/// `‖w‖` at the nodes.
fn plane_gauss_legendre(
    w0: &Vector2<f64>,
    w1: &Vector2<f64>,
    len: f64,
) -> (LineMoments<2>, [Matrix2<f64>; 3]) {
    let half = 0.5 * len;
    let mut out = LineMoments {
        m0: Vector2::zeros(),
        m1: Vector2::zeros(),
        norm: 0.0,
    };
    // The distinct entries (00, 01, 11) of each symmetric Q_k.
    let mut q = [[0.0; 3]; 3];
    for &(x, wt) in &GAUSS_LEGENDRE_16 {
        let k = wt * half;
        for s in [half * (1.0 - x), half * (1.0 + x)] {
            let w = w0 + w1 * s;
            let r = w.norm();
            let ir = 1.0 / r;
            let u = w * ir;
            out.m0 += u * k;
            out.m1 += u * (k * s);
            out.norm += r * k;
            // u⊥u⊥ᵀ/‖w‖ with u⊥ = (−u₂, u₁).
            let b = k * ir;
            let base = [u[1] * u[1] * b, -u[0] * u[1] * b, u[0] * u[0] * b];
            for i in 0..3 {
                q[0][i] += base[i];
                q[1][i] += base[i] * s;
                q[2][i] += base[i] * (s * s);
            }
        }
    }
    let sym = |x: [f64; 3]| Matrix2::new(x[0], x[1], x[1], x[2]);
    (out, [sym(q[0]), sym(q[1]), sym(q[2])])
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::Vector3;

    /// Independent reference: composite Gauss–Legendre on many panels, graded
    /// geometrically towards the closest approach, where the integrand turns fast.
    fn reference(
        w0: Vector3<f64>,
        w1: Vector3<f64>,
        len: f64,
    ) -> (Vector3<f64>, Vector3<f64>, f64) {
        let a2 = w1.norm_squared();
        let sc = if a2 > 0.0 { -(w0.dot(&w1)) / a2 } else { -1.0 };
        let mut cuts = vec![0.0, len];
        if sc > 0.0 && sc < len {
            cuts.push(sc);
            for k in 1..60 {
                let h = len * 0.7f64.powi(k);
                for c in [sc - h, sc + h] {
                    if c > 0.0 && c < len {
                        cuts.push(c);
                    }
                }
            }
        }
        for k in 1..200 {
            cuts.push(len * k as f64 / 200.0);
        }
        cuts.sort_by(|a, b| a.partial_cmp(b).unwrap());
        cuts.dedup();
        let (mut m0, mut m1, mut nr) = (Vector3::zeros(), Vector3::zeros(), 0.0);
        for win in cuts.windows(2) {
            let one = gauss_legendre(&(w0 + w1 * win[0]), &w1, win[1] - win[0]);
            m0 += one.m0;
            m1 += one.m1 + one.m0 * win[0];
            nr += one.norm;
        }
        (m0, m1, nr)
    }

    #[test]
    fn moments_match_graded_quadrature_in_every_regime() {
        // (w0, w1, len): through the origin, near it, far from it, constant, ends at zero.
        let cases = [
            (
                Vector3::new(1.0, 0.0, 0.0),
                Vector3::new(-1.0, 0.0, 0.0),
                2.0,
            ),
            (
                Vector3::new(1.0, 1e-9, 0.0),
                Vector3::new(-1.0, 0.0, 0.0),
                2.0,
            ),
            (
                Vector3::new(1.0, 0.3, -0.2),
                Vector3::new(-0.8, 0.1, 0.4),
                1.7,
            ),
            (
                Vector3::new(5.0, 2.0, 1.0),
                Vector3::new(0.01, -0.02, 0.0),
                1.0,
            ),
            (Vector3::new(0.0, 2.0, 0.0), Vector3::zeros(), 3.0),
            (
                Vector3::new(1.0, 0.0, 0.0),
                Vector3::new(-0.5, 0.0, 0.0),
                2.0,
            ),
            (
                Vector3::new(-3.0, 1e-4, 2.0),
                Vector3::new(2.0, 0.0, -1.0),
                4.0,
            ),
        ];
        for (w0, w1, len) in cases {
            let got = line_moments(&w0, &w1, len);
            let (m0, m1, nr) = reference(w0, w1, len);
            // The reference resolves the turn with ~60 graded panels: 1e-12 absolute
            // on O(1) integrals leaves room for its own rounding.
            assert!(
                (got.m0 - m0).norm() <= 1e-12 * len,
                "{w0:?} {w1:?}: {:?} vs {m0:?}",
                got.m0
            );
            assert!(
                (got.m1 - m1).norm() <= 1e-12 * len * len,
                "{:?} vs {m1:?}",
                got.m1
            );
            assert_relative_eq!(got.norm, nr, max_relative = 1e-12);
        }
    }

    #[test]
    fn norm_integral_alone_matches_the_moments() {
        let cases = [
            (
                Vector3::new(1.0, 1e-9, 0.0),
                Vector3::new(-1.0, 0.0, 0.0),
                2.0,
            ),
            (
                Vector3::new(5.0, 2.0, 1.0),
                Vector3::new(0.01, -0.02, 0.0),
                1.0,
            ),
            (
                Vector3::new(-3.0, 1e-4, 2.0),
                Vector3::new(2.0, 0.0, -1.0),
                4.0,
            ),
        ];
        for (w0, w1, len) in cases {
            let (_, _, nr) = reference(w0, w1, len);
            // Same tolerance as against the graded quadrature above.
            assert_relative_eq!(line_norm_integral(&w0, &w1, len), nr, max_relative = 1e-12);
        }
    }

    #[test]
    fn a_line_ending_on_the_origin_is_finite_and_exact() {
        // w(σ) = w0 (1 − σ/len) on [0, len], with w1 = −w0/len rounded: the end lands on the
        // origin to rounding, where y and δ are rounding noise and ρ may be exactly 0 (these
        // three gave NaN or inf before the one-sided brackets' denominators were held ≥ δ).
        // u = ŵ0 throughout: ∫u = ŵ0 len, ∫σu = ŵ0 len²/2, ∫‖w‖ = ‖w0‖ len/2. 1e-14: rounding.
        for (w0, len) in [
            (
                Vector3::new(0.590895498507064, 0.001022565590008906, 0.10787072262545849),
                0.8925158718454247,
            ),
            (
                Vector3::new(
                    -0.22561210646640695,
                    0.5765589928454418,
                    0.17938593451307838,
                ),
                0.8295201972703332,
            ),
            (
                Vector3::new(0.9295132922669012, 0.7758235044857111, -0.4335690440811617),
                4.341670802416825,
            ),
            (Vector3::new(0.3, 0.7, -0.2), 1.0),
        ] {
            let w1 = -w0 / len;
            let got = line_moments(&w0, &w1, len);
            let u = w0.normalize();
            assert!((got.m0 - u * len).norm() <= 1e-14 * len, "{w0:?}: {got:?}");
            assert!(
                (got.m1 - u * (0.5 * len * len)).norm() <= 1e-14 * len * len,
                "{w0:?}: {got:?}"
            );
            let exact = 0.5 * w0.norm() * len;
            assert_relative_eq!(got.norm, exact, max_relative = 1e-14);
            assert_relative_eq!(
                line_norm_integral(&w0, &w1, len),
                exact,
                max_relative = 1e-14
            );
            // The same line run backwards starts on the origin (the other one-sided
            // bracket): w(σ) = w0 σ/len, so ∫u = ŵ0 len, ∫σu = ŵ0 len²/2 and ∫‖w‖ as above.
            let back = line_moments(&(w0 + w1 * len), &(-w1), len);
            assert!(
                (back.m0 - u * len).norm() <= 1e-14 * len,
                "{w0:?}: {back:?}"
            );
            assert!(
                (back.m1 - u * (0.5 * len * len)).norm() <= 1e-14 * len * len,
                "{w0:?}: {back:?}"
            );
            assert_relative_eq!(back.norm, exact, max_relative = 1e-14);
        }
    }

    #[test]
    fn rest_to_rest_bang_bang_is_exact() {
        // A line through the origin at σ = 1 on [0, 2]: u = +ê then −ê.
        let got = line_moments(
            &Vector3::new(1.0, 0.0, 0.0),
            &Vector3::new(-1.0, 0.0, 0.0),
            2.0,
        );
        // ∫u = 1 − 1 = 0; ∫σu = ½ − (2 − ½) = −1; ∫|w| = ½ + ½ = 1. Rounding only.
        assert!(got.m0.norm() <= 1e-15);
        assert_relative_eq!(got.m1[0], -1.0, max_relative = 1e-15);
        assert_relative_eq!(got.norm, 1.0, max_relative = 1e-15);
    }

    #[test]
    fn hessian_moments_match_finite_differences_of_moments() {
        // ∂m0/∂w0 = ∫ (I − uuᵀ)/‖w‖ = Q_0, ∂m1/∂w0 = Q_1 and ∂m1/∂w1 = Q_2.
        let cases = [
            (Vector2::new(1.0, 0.2), Vector2::new(-1.1, 0.05), 2.0),
            (Vector2::new(3.0, 1.0), Vector2::new(0.1, 0.1), 1.0),
            (Vector2::new(0.4, -0.7), Vector2::new(0.3, 0.9), 1.5),
        ];
        for (w0, w1, len) in cases {
            let q = plane_hessian_moments(&w0, &w1, len);
            let h = 1e-6;
            for j in 0..2 {
                let mut dp = Vector2::zeros();
                dp[j] = h;
                let plus = line_moments(&(w0 + dp), &w1, len);
                let minus = line_moments(&(w0 - dp), &w1, len);
                let plus1 = line_moments(&w0, &(w1 + dp), len);
                let minus1 = line_moments(&w0, &(w1 - dp), len);
                let d0 = (plus.m0 - minus.m0) / (2.0 * h);
                let d1 = (plus.m1 - minus.m1) / (2.0 * h);
                let d2 = (plus1.m1 - minus1.m1) / (2.0 * h);
                // Central differences with h = 1e-6: truncation ~h² and rounding
                // ~1e-16/h, so agreement to 1e-8 is what they can show.
                for i in 0..2 {
                    assert!((q[0][(i, j)] - d0[i]).abs() <= 1e-8, "Q0 {q:?} vs {d0:?}");
                    assert!((q[1][(i, j)] - d1[i]).abs() <= 1e-8, "Q1 {q:?} vs {d1:?}");
                    assert!((q[2][(i, j)] - d2[i]).abs() <= 1e-8, "Q2 {q:?} vs {d2:?}");
                }
            }
        }
    }
}
