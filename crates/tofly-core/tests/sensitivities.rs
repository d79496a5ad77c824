//! `Segment::sensitivities()` against central finite differences of
//! `steer(…).duration()` on random feasible problems.
//!
//! Choice of step and tolerance. Measure each datum `x` in its natural unit
//! `X` (the position scale `L` for positions, the velocity scale `V` for
//! velocities, `accel_max` for gravity and `accel_max`; see `scales`), so that
//! the natural size of `∂T/∂x` is `T/X`, and step by `h = ε X`.
//!
//! * Rounding: the solved duration is not a smooth function of the data at the
//!   last few ulps. Second differences of `T` along tiny steps put that noise
//!   at `η ≈ 2e-15` relative typically and up to `≈ 5e-13` (the solve stops at
//!   a gauge of 1 ± 1e-13, and where the iteration count changes `T` jumps by
//!   that much). A central difference turns it into `η/ε · T/X`.
//! * Truncation: `h² T'''/6`, i.e. `ε² · T/X` times a dimensionless third
//!   derivative, which is large where the step in `L` units is coarse (the
//!   paper's drone: `L ≈ accel_max T²` is far larger than the move). Richardson
//!   extrapolation `(4 FD(h) − FD(2h))/3` cancels the `h²` term, leaving `h⁴`.
//!
//! `ε = 1e-5` keeps the worst rounding at about 1e-7 of `T/X` (measured:
//! ≤ 2e-7 over 32 000 derivatives; ε = 3e-6 doubles it, ε = 3e-5 halves it but
//! skips seven times more cases). The tolerance is `1e-6 · max(T/X, |FD|)`:
//! five times the worst measured error, a million times below the derivatives.
//!
//! Near a nonsmooth point (a change of the extremal's structure) the difference
//! quotients are not derivatives. `FD(2h) − FD(h) ≈ 3 h² T'''/6` exposes that: a
//! derivative whose two quotients differ by more than the tolerance is skipped
//! and counted (about 0.4 %, nearly all on the paper's drone), and at least
//! 95 % must be checked.

use tofly_core::{steer, Problem, Vec3};

mod common;
use common::{
    assert_no_failures, random_problem, scales, within, Rng, AGILE_G, PAPER_ACCEL, PAPER_G,
};

/// A feasible problem: the paper's drone, an agile one, zero gravity, or
/// gravity of random direction below `accel_max`; rest-to-rest one time in eight.
fn draw(rng: &mut Rng) -> Problem {
    let (a, g, pos, vel) = match rng.next_u64() % 4 {
        0 => (PAPER_ACCEL, Vec3::new(0.0, 0.0, -PAPER_G), 10.0, 5.0),
        1 => (3.0 * AGILE_G, Vec3::new(0.0, 0.0, -AGILE_G), 20.0, 15.0),
        2 => (rng.range(0.5, 30.0), Vec3::zeros(), 10.0, 8.0),
        _ => {
            let a = rng.range(0.5, 30.0);
            (a, rng.unit() * (a * rng.range(0.0, 0.9)), 10.0, 8.0)
        }
    };
    let mut p = random_problem(rng, a, g, pos, vel);
    if rng.next_u64().is_multiple_of(8) {
        p.start_velocity = Vec3::zeros();
        p.end_velocity = Vec3::zeros();
    }
    p
}

/// The 16 scalar data of a problem, in a fixed order.
const NAMES: [&str; 16] = [
    "r0.x",
    "r0.y",
    "r0.z",
    "v0.x",
    "v0.y",
    "v0.z",
    "rf.x",
    "rf.y",
    "rf.z",
    "vf.x",
    "vf.y",
    "vf.z",
    "g.x",
    "g.y",
    "g.z",
    "accel_max",
];

fn datum(p: &mut Problem, i: usize) -> &mut f64 {
    match i {
        0..=2 => &mut p.start_position[i],
        3..=5 => &mut p.start_velocity[i - 3],
        6..=8 => &mut p.end_position[i - 6],
        9..=11 => &mut p.end_velocity[i - 9],
        12..=14 => &mut p.gravity[i - 12],
        _ => &mut p.accel_max,
    }
}

const EPS: f64 = 1e-5;
const TOL: f64 = 1e-6;
const CASES: usize = 2000;

/// Central difference of `T` in datum `i` with step `h`; `None` if a solve fails.
fn central(p: &Problem, i: usize, h: f64) -> Option<f64> {
    let at = |s: f64| {
        let mut q = *p;
        *datum(&mut q, i) += s;
        steer(&q).ok().map(|seg| seg.duration())
    };
    Some((at(h)? - at(-h)?) / (2.0 * h))
}

#[test]
fn sensitivities_match_finite_differences() {
    let mut rng = Rng::new(0x5E25_1714);
    let (mut checked, mut skipped, mut solver_errors) = (0usize, 0usize, 0usize);
    let mut skipped_by = [0usize; 16];
    let mut worst = [0.0f64; 16];
    let mut failures = Vec::new();
    for case in 0..CASES {
        let p = draw(&mut rng);
        let seg = steer(&p).unwrap_or_else(|e| panic!("case {case}: {e:?}\n    {p:?}"));
        let t = seg.duration();
        let s = seg.sensitivities();
        let exact = [
            s.start_position[0],
            s.start_position[1],
            s.start_position[2],
            s.start_velocity[0],
            s.start_velocity[1],
            s.start_velocity[2],
            s.end_position[0],
            s.end_position[1],
            s.end_position[2],
            s.end_velocity[0],
            s.end_velocity[1],
            s.end_velocity[2],
            s.gravity[0],
            s.gravity[1],
            s.gravity[2],
            s.accel_max,
        ];
        let (l, v) = scales(&p, t);
        for i in 0..16 {
            let unit = match i {
                0..=2 | 6..=8 => l,
                3..=5 | 9..=11 => v,
                _ => p.accel_max,
            };
            let h = EPS * unit;
            let (Some(d1), Some(d2)) = (central(&p, i, h), central(&p, i, 2.0 * h)) else {
                // A perturbed problem failed to solve: that is the harness's
                // business, not a statement about derivatives.
                solver_errors += 1;
                continue;
            };
            let natural = t / unit;
            let size = natural.max(d1.abs());
            // FD(2h) − FD(h) ≈ 3·(truncation error of FD(h)): a larger gap than
            // the tolerance means the step straddles a nonsmooth point.
            if !within((d1 - d2).abs(), TOL * size) {
                skipped += 1;
                skipped_by[i] += 1;
                continue;
            }
            checked += 1;
            // Richardson: the h² terms cancel, leaving O(h⁴) and the rounding.
            let richardson = (4.0 * d1 - d2) / 3.0;
            let err = (exact[i] - richardson).abs() / size;
            worst[i] = worst[i].max(err);
            if !within(err, TOL) {
                failures.push(format!(
                    "case {case}, ∂T/∂{}: exact {:e}, FD {richardson:e} (h: {d1:e}, 2h: {d2:e}), \
                     relative error {err:e}\n    {p:?}",
                    NAMES[i], exact[i]
                ));
            }
        }
    }
    println!(
        "sensitivities: {CASES} cases, {checked} derivatives checked, {skipped} skipped \
         (FD(h) and FD(2h) disagree), {solver_errors} with a failed perturbed solve"
    );
    for i in 0..16 {
        println!(
            "  ∂T/∂{:<10} worst relative error {:.2e}, skipped {}",
            NAMES[i], worst[i], skipped_by[i]
        );
    }
    assert_no_failures(&failures, 20, "derivatives disagree");
    let total = 16 * CASES;
    assert!(
        checked * 100 >= total * 95,
        "only {checked} of {total} derivatives could be checked"
    );
}

#[test]
fn sensitivity_identities() {
    let mut rng = Rng::new(0x1DE7);
    for _ in 0..200 {
        let p = draw(&mut rng);
        let s = steer(&p).unwrap().sensitivities();
        // ∂T/∂r_f = −∂T/∂r₀ (only the difference r_f − r₀ matters).
        assert_eq!(s.end_position, -s.start_position);
        // Scaling r → λr, v → √λ v leaves the shape and multiplies T by √λ:
        // d/dλ at λ = 1 gives r·∂T/∂r + ½ v·∂T/∂v = T/2.
        let t = steer(&p).unwrap().duration();
        let euler = s.start_position.dot(&p.start_position)
            + s.end_position.dot(&p.end_position)
            + 0.5 * (s.start_velocity.dot(&p.start_velocity) + s.end_velocity.dot(&p.end_velocity));
        let size = t
            + s.start_position.norm() * (p.start_position.norm() + p.end_position.norm())
            + s.start_velocity.norm() * p.start_velocity.norm()
            + s.end_velocity.norm() * p.end_velocity.norm();
        assert!(
            (euler - 0.5 * t).abs() <= 1e-9 * size,
            "Euler identity: {euler} vs T/2 = {}\n    {p:?}",
            0.5 * t
        );
    }
}

#[test]
fn zero_duration_sensitivities_are_nan() {
    let r = Vec3::new(1.0, 2.0, 3.0);
    let v = Vec3::new(0.5, 0.0, -1.0);
    let p = Problem {
        start_position: r,
        start_velocity: v,
        end_position: r,
        end_velocity: v,
        accel_max: 10.5,
        gravity: Vec3::new(0.0, 0.0, -9.8),
    };
    let seg = steer(&p).unwrap();
    assert_eq!(seg.duration(), 0.0);
    let s = seg.sensitivities();
    assert!(s.accel_max.is_nan() && s.gravity.iter().all(|x| x.is_nan()));
}

/// `Segment::velocity_hessian()` against central differences of the exact gradient
/// `(∂T/∂v₀, ∂T/∂v_f)` from `sensitivities()`, with the same step rule as above.
///
/// The gradient is the converged costate, accurate to about 1e-12 of `T/V`; with
/// `h = 1e-5 V` a central difference of it carries about 1e-7 of `T/V²` of rounding.
/// The tolerance `1e-5 · max(T/V², |FD|)` is a hundred times that; pairs whose FD(h)
/// and FD(2h) differ by more (a nonsmooth point in the step) are skipped, and at least
/// 95 % must be checked. The Hessian must also be symmetric to the same tolerance: a
/// property of any second derivative that the implicit solve does not impose.
///
/// Excluded: segments whose costate line `η − ξ t` passes within 1e-6 of its size of the
/// origin (the 1D bang-bang arcs, here rest to rest without gravity). There `T` is not
/// twice differentiable across the line (its transverse curvature goes like `ln(1/δ)`),
/// and `velocity_hessian` returns a floored model, not a derivative.
#[test]
fn velocity_hessian_matches_finite_differences_of_the_gradient() {
    const HTOL: f64 = 1e-5;
    const HCASES: usize = 1000;
    let grad = |p: &Problem| -> Option<[f64; 6]> {
        let s = steer(p).ok()?.sensitivities();
        let (a, b) = (s.start_velocity, s.end_velocity);
        Some([a[0], a[1], a[2], b[0], b[1], b[2]])
    };
    let mut rng = Rng::new(0x04E5_51A2);
    let (mut checked, mut skipped, mut through_origin) = (0usize, 0usize, 0usize);
    let mut worst = 0.0f64;
    let mut failures = Vec::new();
    for case in 0..HCASES {
        let p = draw(&mut rng);
        let seg = steer(&p).unwrap();
        let t = seg.duration();
        let (eta, xi) = seg.navigation_vectors().unwrap();
        let s_min = (eta.dot(&xi) / xi.norm_squared()).clamp(0.0, t);
        if (eta - xi * s_min).norm() <= 1e-6 * (1.0 + xi.norm() * t) {
            through_origin += 1;
            continue;
        }
        let hess = seg
            .velocity_hessian()
            .unwrap_or_else(|| panic!("case {case}: no Hessian\n    {p:?}"));
        let (_, v) = scales(&p, t);
        let natural = t / (v * v);
        for i in 0..6 {
            for j in 0..i {
                let gap = (hess[(i, j)] - hess[(j, i)]).abs();
                if !within(gap, HTOL * natural.max(hess[(i, j)].abs())) {
                    failures.push(format!(
                        "case {case}: asymmetric ({i},{j}) gap {gap:e}\n    {p:?}"
                    ));
                }
            }
        }
        for j in 0..6 {
            let idx = if j < 3 { 3 + j } else { 6 + j };
            let h = EPS * v;
            let column = |step: f64| -> Option<[f64; 6]> {
                let (mut qp, mut qm) = (p, p);
                *datum(&mut qp, idx) += step;
                *datum(&mut qm, idx) -= step;
                let (gp, gm) = (grad(&qp)?, grad(&qm)?);
                Some(std::array::from_fn(|i| (gp[i] - gm[i]) / (2.0 * step)))
            };
            let (Some(d1), Some(d2)) = (column(h), column(2.0 * h)) else {
                continue;
            };
            for i in 0..6 {
                let size = natural.max(d1[i].abs());
                if !within((d1[i] - d2[i]).abs(), HTOL * size) {
                    skipped += 1;
                    continue;
                }
                checked += 1;
                let fd = (4.0 * d1[i] - d2[i]) / 3.0;
                let err = (hess[(i, j)] - fd).abs() / size;
                worst = worst.max(err);
                if !within(err, HTOL) {
                    failures.push(format!(
                        "case {case}, H[{i},{j}]: exact {:e}, FD {fd:e}, relative error {err:e}\n    {p:?}",
                        hess[(i, j)]
                    ));
                }
            }
        }
    }
    println!(
        "velocity Hessian: {checked} entries checked, {skipped} skipped, {through_origin} \
         bang-bang cases excluded, worst {worst:.2e}"
    );
    assert_no_failures(&failures, 20, "Hessian entries disagree");
    let cases = HCASES - through_origin;
    assert!(
        cases * 10 >= HCASES * 8,
        "{through_origin} of {HCASES} cases excluded"
    );
    assert!(
        checked * 100 >= 36 * cases * 95,
        "only {checked} entries checked"
    );
}
