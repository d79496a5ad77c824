//! Small linear algebra and plane geometry, below every solver of the crate.
//!
//! Nothing here knows the problem: an orthonormal basis of the plane of two vectors (the
//! plane of `Δr` and `Δv` in which the gauge is solved, math.md "A certificate of
//! minimality"), the unrolled 4×4 `L D Lᵀ` solve of the gauge's Newton steps, the block
//! tridiagonal Cholesky solve of the waypoint Newton steps (math.md "Through many
//! waypoints"), and the Levenberg–Marquardt shift schedule that both Newton methods use.

use crate::Vec3;
use nalgebra::{Cholesky, Const, Matrix3, Matrix4, Vector4};

/// Below this ratio `‖x × y‖² / (‖x‖² ‖y‖²)` (an angle of 1e-12 rad) two vectors are
/// collinear to rounding for [`plane_basis`].
const COLLINEAR: f64 = 1e-24;

/// An orthonormal basis `(e1, e2)` of a plane holding `x` and `y`.
pub(crate) fn plane_basis(x: &Vec3, y: &Vec3) -> (Vec3, Vec3) {
    let (nx2, ny2) = (x.norm_squared(), y.norm_squared());
    let (p, q, np2, nq2) = if nx2 >= ny2 {
        (x, y, nx2, ny2)
    } else {
        (y, x, ny2, nx2)
    };
    let n = p.cross(q);
    let n2 = n.norm_squared();
    let np = np2.sqrt();
    // `n = p × q` is normal to the plane; `‖n‖ > 1e-12 ‖p‖ ‖q‖` unless collinear.
    if n2 > COLLINEAR * np2 * nq2 {
        // `n × p` lies in the plane, orthogonal to p to rounding however nearly collinear
        // the data are; it needs no square root of p's, so both run side by side.
        let m = n.cross(p);
        (p / np, m / m.norm())
    } else {
        // Collinear to rounding: any plane through the line will do. Dropping an
        // out-of-line part below 1e-12 moves the goal by less than verification allows.
        let e1 = p / np;
        let helper = if e1.x.abs() < 0.9 {
            Vec3::x()
        } else {
            Vec3::y()
        };
        (e1, (helper - e1 * helper.dot(&e1)).normalize())
    }
}

/// Solves `m x = g` by the square-root-free Cholesky factorisation `m = L D Lᵀ`
/// (unit lower `L`), reading the lower triangle of the symmetric `m`; `None` unless
/// `m` is positive definite (every pivot of `D` positive). Unrolled for 4×4: the
/// Newton steps of the gauge ([`crate::reachable`]) take one or more per iteration.
pub(crate) fn ldl_solve(m: &Matrix4<f64>, g: &Vector4<f64>) -> Option<Vector4<f64>> {
    // Written out: `v_ij = l_ij d_j` before the division, `i_j = 1/d_j`.
    let pivot = |d: f64| (d > 0.0).then(|| 1.0 / d); // also refuses NaN
    let i0 = pivot(m[(0, 0)])?;
    let (v10, v20, v30) = (m[(1, 0)], m[(2, 0)], m[(3, 0)]);
    let (l10, l20, l30) = (v10 * i0, v20 * i0, v30 * i0);
    let i1 = pivot(m[(1, 1)] - v10 * l10)?;
    let (v21, v31) = (m[(2, 1)] - v20 * l10, m[(3, 1)] - v30 * l10);
    let (l21, l31) = (v21 * i1, v31 * i1);
    let i2 = pivot(m[(2, 2)] - v20 * l20 - v21 * l21)?;
    let v32 = m[(3, 2)] - v30 * l20 - v31 * l21;
    let l32 = v32 * i2;
    let i3 = pivot(m[(3, 3)] - v30 * l30 - v31 * l31 - v32 * l32)?;
    // L y = g, then Lᵀ x = D⁻¹ y.
    let y0 = g[0];
    let y1 = g[1] - l10 * y0;
    let y2 = g[2] - l20 * y0 - l21 * y1;
    let y3 = g[3] - l30 * y0 - l31 * y1 - l32 * y2;
    let x3 = y3 * i3;
    let x2 = y2 * i2 - l32 * x3;
    let x1 = y1 * i1 - l21 * x2 - l31 * x3;
    let x0 = y0 * i0 - l10 * x1 - l20 * x2 - l30 * x3;
    Some(Vector4::new(x0, x1, x2, x3))
}

/// Solves `(H + shift I) x = rhs` for a block-tridiagonal symmetric `H` (diagonal blocks
/// `diag`, blocks above the diagonal `upper`) by block Cholesky; `None` if the shifted
/// matrix is not positive definite.
pub(crate) fn solve_block_tridiagonal(
    diag: &[Matrix3<f64>],
    upper: &[Matrix3<f64>],
    shift: f64,
    rhs: &[Vec3],
) -> Option<Vec<Vec3>> {
    let m = diag.len();
    let mut chol = Vec::with_capacity(m);
    let mut y = Vec::with_capacity(m);
    for i in 0..m {
        let mut s = diag[i] + Matrix3::identity() * shift;
        let mut r = rhs[i];
        if i > 0 {
            let c: &Cholesky<f64, Const<3>> = &chol[i - 1];
            let b = &upper[i - 1];
            s -= b.transpose() * c.solve(b);
            r -= b.transpose() * c.solve(&y[i - 1]);
        }
        chol.push(s.cholesky()?);
        y.push(r);
    }
    let mut x = vec![Vec3::zeros(); m];
    for i in (0..m).rev() {
        let r = if i + 1 < m {
            y[i] - upper[i] * x[i + 1]
        } else {
            y[i]
        };
        x[i] = chol[i].solve(&r);
    }
    Some(x)
}

/// Armijo's sufficient-decrease fraction of the backtracking line searches: a step is
/// accepted when it achieves this fraction of the decrease its first-order model predicts.
pub(crate) const ARMIJO_FRACTION: f64 = 1e-4;

/// A Levenberg–Marquardt shift schedule: the shift (in units of the model's own scale) grows
/// tenfold, from at least `floor`, after a shifted model fails (not positive definite, or its
/// step not accepted), and shrinks tenfold after a whole step is accepted, to zero below `cut`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ShiftSchedule {
    /// The first nonzero shift.
    pub floor: f64,
    /// A shift below this after shrinking is dropped: the plain Newton step again.
    pub cut: f64,
}

impl ShiftSchedule {
    /// The shift after a failure.
    pub fn raise(&self, shift: f64) -> f64 {
        (shift * 10.0).max(self.floor)
    }

    /// The shift after a whole step.
    pub fn lower(&self, shift: f64) -> f64 {
        let shift = shift * 0.1;
        if shift < self.cut {
            0.0
        } else {
            shift
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_basis_is_orthonormal_and_spans_the_data() {
        // Random pairs, pairs at angles down to 1e-11 rad (above the collinear cut of
        // 1e-12), exactly collinear pairs and a zero vector. Tolerances: orthonormality
        // is set by rounding of a few products (≤ 1e-15 of one, allowed 1e-14); the data
        // lie in the plane to the rounding of the cross product relative to the angle
        // between them, ~1e-16/θ of their length (allowed 1e-5 at θ = 1e-11); for the
        // collinear pair only the longer vector is spanned.
        let mut rng = Vec3::new(0.3, -0.7, 0.2);
        let mut pairs = Vec::new();
        for k in 0..200 {
            rng = Vec3::new(
                (rng.x * 7.1 + 0.13).sin(),
                (rng.y * 5.3 + 0.71).sin(),
                (rng.z * 3.7 + 0.37).sin(),
            );
            let x = rng * (1.0 + k as f64);
            let turn = x.cross(&Vec3::new(0.2, 0.9, -0.4)).normalize() * x.norm();
            let angle = 10f64.powi(-(k % 12));
            pairs.push((x, x * 0.3 + turn * angle));
        }
        pairs.push((Vec3::new(1.0, 2.0, 3.0), Vec3::new(2.0, 4.0, 6.0)));
        pairs.push((Vec3::zeros(), Vec3::new(0.0, 0.0, 2.0)));
        for (x, y) in pairs {
            let (e1, e2) = plane_basis(&x, &y);
            assert!((e1.norm() - 1.0).abs() <= 1e-14 && (e2.norm() - 1.0).abs() <= 1e-14);
            assert!(e1.dot(&e2).abs() <= 1e-14, "{x:?} {y:?}");
            let n = e1.cross(&e2);
            let (nx, ny) = (x.norm(), y.norm());
            let collinear = x.cross(&y).norm() <= 1e-12 * nx * ny;
            for (v, nv) in [(x, nx), (y, ny)] {
                if collinear && nv < nx.max(ny) {
                    continue;
                }
                assert!(
                    n.dot(&v).abs() <= 1e-5 * nv,
                    "{v:?} leaves the plane of {x:?}, {y:?}"
                );
            }
            if !collinear {
                // At θ ≥ 1e-10 the plane is that of the data to ~1e-6 of their length.
                let theta = (x.cross(&y).norm() / (nx * ny)).asin();
                if theta >= 1e-10 {
                    assert!(n.dot(&y).abs() <= 1e-6 * ny);
                }
            }
        }
    }

    /// Uniform numbers in [−1, 1) from a seeded LCG.
    fn lcg(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    #[test]
    fn ldl_solve_matches_nalgebra_and_refuses_indefinite() {
        // Against nalgebra's Cholesky on SPD matrices BᵀB + εI of condition up to ~1e8:
        // both are backward stable, so the solutions agree to ~cond · 1e-16 ≤ 1e-7 relative.
        let mut next = lcg(0x5EED);
        for k in 0..200 {
            let b = Matrix4::from_fn(|_, _| next());
            let m = b.transpose() * b + Matrix4::identity() * 10f64.powi(-(k % 8));
            let g = Vector4::from_fn(|_, _| next());
            let x = ldl_solve(&m, &g).unwrap();
            let reference = m.cholesky().unwrap().solve(&g);
            assert!(
                (x - reference).norm() <= 1e-7 * reference.norm(),
                "{x:?} vs {reference:?}"
            );
        }
        let indefinite = Matrix4::from_diagonal(&Vector4::new(1.0, 2.0, -1e-3, 4.0));
        assert!(ldl_solve(&indefinite, &Vector4::repeat(1.0)).is_none());
        let nan = Matrix4::from_element(f64::NAN);
        assert!(ldl_solve(&nan, &Vector4::repeat(1.0)).is_none());
    }

    #[test]
    fn block_tridiagonal_solve_matches_a_dense_solve() {
        // Five 3×3 blocks of a random SPD block-tridiagonal matrix (diagonally dominant,
        // condition below ~10): block Cholesky and nalgebra's dense LU agree to rounding,
        // a few 1e-16 of the solution, allowed 1e-12. An indefinite shift is refused.
        let mut next = lcg(0xB10C);
        let n = 5;
        let upper: Vec<Matrix3<f64>> = (0..n - 1)
            .map(|_| Matrix3::from_fn(|_, _| next()))
            .collect();
        let diag: Vec<Matrix3<f64>> = (0..n)
            .map(|_| {
                let b = Matrix3::from_fn(|_, _| next());
                b.transpose() * b + Matrix3::identity() * 8.0
            })
            .collect();
        let rhs: Vec<Vec3> = (0..n).map(|_| Vec3::from_fn(|_, _| next())).collect();
        let shift = 0.5;
        let x = solve_block_tridiagonal(&diag, &upper, shift, &rhs).unwrap();
        let mut dense = nalgebra::DMatrix::<f64>::zeros(3 * n, 3 * n);
        for i in 0..n {
            let d = diag[i] + Matrix3::identity() * shift;
            dense.fixed_view_mut::<3, 3>(3 * i, 3 * i).copy_from(&d);
            if i + 1 < n {
                dense
                    .fixed_view_mut::<3, 3>(3 * i, 3 * i + 3)
                    .copy_from(&upper[i]);
                dense
                    .fixed_view_mut::<3, 3>(3 * i + 3, 3 * i)
                    .copy_from(&upper[i].transpose());
            }
        }
        let b = nalgebra::DVector::from_iterator(3 * n, rhs.iter().flat_map(|v| [v.x, v.y, v.z]));
        let reference = dense.lu().solve(&b).unwrap();
        for (i, xi) in x.iter().enumerate() {
            for k in 0..3 {
                assert!((xi[k] - reference[3 * i + k]).abs() <= 1e-12, "{i},{k}");
            }
        }
        assert!(solve_block_tridiagonal(&diag, &upper, -100.0, &rhs).is_none());
    }

    #[test]
    fn shift_schedule_rises_from_its_floor_and_falls_to_zero() {
        let s = ShiftSchedule {
            floor: 1e-8,
            cut: 1e-12,
        };
        // Exact: the schedule is one multiplication and a comparison.
        let bits = |x: f64| x.to_bits();
        assert_eq!(bits(s.raise(0.0)), bits(1e-8));
        assert_eq!(bits(s.raise(1e-3)), bits(1e-3 * 10.0));
        assert_eq!(bits(s.lower(1e-3)), bits(1e-3 * 0.1));
        assert_eq!(bits(s.lower(5e-12)), bits(0.0));
        assert_eq!(bits(s.lower(0.0)), bits(0.0));
    }
}
