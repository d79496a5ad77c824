//! Problems whose minimum time is known in closed form, and the TOP-UAV case.
//!
//! Collinear data (the move, both velocities and gravity along one unit vector
//! `e`) have a one-dimensional optimum. The component `x = (r − r₀)·e` of any
//! admissible trajectory obeys `x'' = u·e + g_e` with `|u·e| ≤ accel_max` and
//! `g_e = g·e`, and meets the same boundary values, so no trajectory beats the
//! 1D minimum time; and the 1D optimum flown with `u = ±accel_max e` is
//! admissible in 3D (nothing moves off the line), so it attains it. Since the
//! 1D optimum is unique, `u·e = ±accel_max` almost everywhere, which leaves no
//! room for an off-line component: the 3D optimum *is* the 1D one. Along the
//! line the net acceleration is `+α = accel_max + g_e` or
//! `−β = −(accel_max − g_e)`, and the 1D minimum-time control is bang-bang with
//! at most one switch (Pontryagin). See [`bang_bang_1d`].

use tofly_core::{steer, Problem, Vec3};

mod common;
use common::{assert_no_failures, scales, within, Integrator, State};

/// Minimum time of `x'' ∈ [−β, α]` (α, β > 0) from `(0, v0)` to `(d, vf)`.
///
/// Two one-switch families:
///
/// * `+α` for `t₁`, then `−β` for `t₂`, through a peak speed `vp` with
///   `vp ≥ max(v0, vf)`. With `vp² − v0² = 2α x₁` and `vp² − vf² = 2β x₂`,
///   `d = x₁ + x₂` gives `vp² = (2αβ d + β v0² + α vf²)/(α + β)`, and
///   `T = (vp − v0)/α + (vp − vf)/β`.
/// * `−β` then `+α`, through a trough `vm ≤ min(v0, vf)`: from
///   `v0² − vm² = 2β x₁`, `vf² − vm² = 2α x₂`,
///   `vm² = (α v0² + β vf² − 2αβ d)/(α + β)`, `T = (v0 − vm)/β + (vf − vm)/α`.
///
/// Both signs of each square root are tried; the optimum is the shortest
/// admissible candidate (a zero-length arc covers single-arc moves).
fn bang_bang_1d(d: f64, v0: f64, vf: f64, alpha: f64, beta: f64) -> f64 {
    let mut best = f64::INFINITY;
    let vp2 = (2.0 * alpha * beta * d + beta * v0 * v0 + alpha * vf * vf) / (alpha + beta);
    if vp2 >= 0.0 {
        for vp in [vp2.sqrt(), -vp2.sqrt()] {
            if vp >= v0.max(vf) {
                best = best.min((vp - v0) / alpha + (vp - vf) / beta);
            }
        }
    }
    let vm2 = (alpha * v0 * v0 + beta * vf * vf - 2.0 * alpha * beta * d) / (alpha + beta);
    if vm2 >= 0.0 {
        for vm in [-vm2.sqrt(), vm2.sqrt()] {
            if vm <= v0.min(vf) {
                best = best.min((v0 - vm) / beta + (vf - vm) / alpha);
            }
        }
    }
    best
}

/// A collinear problem along `e` (unit): move `d`, speeds `v0`, `vf`, gravity `g_e` along `e`.
fn line_problem(e: Vec3, offset: Vec3, d: f64, v0: f64, vf: f64, a: f64, g_e: f64) -> Problem {
    Problem {
        start_position: offset,
        start_velocity: e * v0,
        end_position: offset + e * d,
        end_velocity: e * vf,
        accel_max: a,
        gravity: e * g_e,
    }
}

/// Relative closeness.
fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// The duration must match to 1e-12 relative: the solve stops at a gauge of
/// 1 ± 1e-13, which moves `T*` by about that fraction.
const T_TOL: f64 = 1e-12;

/// The 1D optimum as `(first net acceleration, second, switch time)`: both
/// orders of `(+α, −β)` are tried, with the switch time that lands on
/// `(d, vf)` at `total`.
fn switching(d: f64, v0: f64, vf: f64, alpha: f64, beta: f64, total: f64) -> (f64, f64, f64) {
    // Up then down: vf = v0 + α t₁ − β (T − t₁) ⇒ t₁ = (vf − v0 + βT)/(α + β).
    // Down then up: vf = v0 − β t₁ + α (T − t₁) ⇒ t₁ = (v0 − vf + αT)/(α + β).
    let candidates = [
        (alpha, -beta, (vf - v0 + beta * total) / (alpha + beta)),
        (-beta, alpha, (v0 - vf + alpha * total) / (alpha + beta)),
    ];
    let scale = d.abs() + (v0.abs() + vf.abs()) * total + (alpha + beta) * total * total;
    for (acc1, acc2, t1) in candidates {
        if (-1e-12 * total..=total * (1.0 + 1e-12)).contains(&t1) {
            let t1 = t1.clamp(0.0, total);
            let (x, _) = state_1d(v0, (acc1, acc2, t1), total);
            if (x - d).abs() <= 1e-9 * scale {
                return (acc1, acc2, t1);
            }
        }
    }
    panic!("no one-switch 1D trajectory reaches ({d}, {vf}) in {total} s");
}

/// The sign of the net acceleration's thrust at `s` (`+1` along `e`).
fn arc_sign(arc: (f64, f64, f64), s: f64) -> f64 {
    let acc = if s < arc.2 { arc.0 } else { arc.1 };
    acc.signum()
}

/// Position (from the start) and velocity at `s` of the bang-bang arc `arc`.
fn state_1d(v0: f64, arc: (f64, f64, f64), s: f64) -> (f64, f64) {
    let (acc1, acc2, t1) = arc;
    if s <= t1 {
        (v0 * s + 0.5 * acc1 * s * s, v0 + acc1 * s)
    } else {
        let (x1, w1) = (v0 * t1 + 0.5 * acc1 * t1 * t1, v0 + acc1 * t1);
        let h = s - t1;
        (x1 + w1 * h + 0.5 * acc2 * h * h, w1 + acc2 * h)
    }
}

/// Checks `steer` on a collinear problem against [`bang_bang_1d`] and [`switching`].
fn check_line(
    e: Vec3,
    d: f64,
    v0: f64,
    vf: f64,
    a: f64,
    g_e: f64,
) -> Result<(f64, f64, f64), String> {
    let offset = Vec3::new(0.3, -1.2, 2.5);
    let p = line_problem(e, offset, d, v0, vf, a, g_e);
    let (alpha, beta) = (a + g_e, a - g_e);
    let expected = bang_bang_1d(d, v0, vf, alpha, beta);
    let seg = steer(&p).map_err(|err| format!("{err:?}\n    {p:?}"))?;
    let t = seg.duration();
    if !within(rel(t, expected), T_TOL) {
        return Err(format!(
            "T = {t}, closed form {expected} (relative {:e})\n    {p:?}",
            rel(t, expected)
        ));
    }
    // The sampled trajectory against the replayed 1D one. Position errors are
    // measured against the size of the numbers involved (as in the harness);
    // the switch time inherits the 1e-13 error of T, so 1e-11 leaves margin.
    let pos_scale = d.abs() + (v0.abs() + vf.abs()) * t + a * t * t;
    let vel_scale = (vf - v0).abs() + a * t;
    let arc = switching(d, v0, vf, alpha, beta, expected);
    let mut worst: f64 = 0.0;
    for k in 0..=40 {
        let tk = t * k as f64 / 40.0;
        let s = seg.sample(tk);
        let (x, v) = state_1d(v0, arc, tk);
        let er = (s.position - (offset + e * x)).norm() / pos_scale;
        let ev = (s.velocity - e * v).norm() / vel_scale;
        worst = worst.max(er).max(ev);
        if !(within(er, 1e-11) && within(ev, 1e-11)) {
            return Err(format!(
                "at t = {tk}: position off by {er:e}, velocity by {ev:e} (relative)\n    {p:?}"
            ));
        }
        // The thrust lies on the line and points the way of the arc. At the
        // switch instant itself the costate vanishes and the direction is
        // whatever its rounding says (a single instant: it does not move the
        // trajectory), so that instant is left out.
        let off_line = (s.thrust - e * (arc_sign(arc, tk) * a)).norm() / a;
        if (tk - arc.2).abs() > 1e-9 * t && !within(off_line, 1e-9) {
            return Err(format!(
                "at t = {tk}: thrust {:?} leaves the line by {off_line:e}\n    {p:?}",
                s.thrust
            ));
        }
    }
    Ok((t, rel(t, expected), worst))
}

fn run_lines(e: Vec3, cases: &[(f64, f64, f64, f64, f64)]) {
    let mut failures = Vec::new();
    for &(d, v0, vf, a, g_e) in cases {
        match check_line(e, d, v0, vf, a, g_e) {
            Ok((t, et, ex)) => println!(
                "e = {:?}: d {d}, v0 {v0}, vf {vf}, a {a}, g {g_e}: \
                 T = {t} (off by {et:.1e}, path by {ex:.1e})",
                e.as_slice()
            ),
            Err(msg) => failures.push(msg),
        }
    }
    assert_no_failures(
        &failures,
        usize::MAX,
        &format!("of {} closed-form cases failed", cases.len()),
    );
}

#[test]
fn formula_sanity() {
    // Rest to rest, zero gravity: T = 2 √(D/a).
    assert!(rel(bang_bang_1d(10.0, 0.0, 0.0, 1.0, 1.0), 2.0 * 10f64.sqrt()) < 1e-15);
    // Overshoot: from 10 m/s with 1 m to go and a = 1, brake through −7 m/s: 17 + 7 s.
    assert!(rel(bang_bang_1d(1.0, 10.0, 0.0, 1.0, 1.0), 24.0) < 1e-15);
    // Reverse in place: 3 → −3 m/s with a = 1 takes 6 s and returns to the start.
    assert!(rel(bang_bang_1d(0.0, 3.0, -3.0, 1.0, 1.0), 6.0) < 1e-15);
}

/// (d, v0, vf, accel_max, g along the line)
const REST_TO_REST_ZERO_G: [(f64, f64, f64, f64, f64); 4] = [
    (10.0, 0.0, 0.0, 1.0, 0.0),
    (-3.0, 0.0, 0.0, 10.5, 0.0),
    (1e-3, 0.0, 0.0, 29.43, 0.0),
    (2500.0, 0.0, 0.0, 4.0, 0.0),
];

/// Vertical rest to rest: going up, thrust up gives α = a − g and the brake
/// β = a + g; going down the roles swap. Either way
/// `T = √(2D(α+β)/(αβ)) = 2 √(D a / (a² − g²))`.
const VERTICAL_REST_TO_REST: [(f64, f64, f64, f64, f64); 6] = [
    (10.0, 0.0, 0.0, 10.5, -9.8),
    (-10.0, 0.0, 0.0, 10.5, -9.8),
    (3.0, 0.0, 0.0, 29.43, -9.81),
    (-3.0, 0.0, 0.0, 29.43, -9.81),
    (50.0, 0.0, 0.0, 15.0, -9.81),
    (-0.02, 0.0, 0.0, 10.0, -9.81),
];

/// Moves along a line with boundary velocities: accelerate-brake, brake-reverse
/// (overshoot), pure braking, in-place reversal, same speed at both ends; with
/// zero gravity and, vertically, with gravity.
const MOVING: [(f64, f64, f64, f64, f64); 12] = [
    (10.0, 2.0, 1.0, 2.0, 0.0),
    (1.0, 10.0, 0.0, 1.0, 0.0),
    (-5.0, 3.0, -2.0, 1.5, 0.0),
    (0.0, 3.0, -3.0, 1.0, 0.0),
    (5.0, 2.0, 2.0, 1.0, 0.0),
    (4.5, 3.0, 0.0, 1.0, 0.0),
    (12.0, -4.0, 6.0, 3.0, 0.0),
    (10.0, 2.0, -1.0, 10.5, -9.8),
    (-10.0, 5.0, 0.0, 10.5, -9.8),
    (2.0, 8.0, 3.0, 29.43, -9.81),
    (0.0, -4.0, 4.0, 15.0, -9.81),
    (6.0, -1.0, -1.0, 12.0, -9.81),
];

#[test]
fn rest_to_rest_zero_gravity_axis_line() {
    for (d, _, _, a, _) in REST_TO_REST_ZERO_G {
        assert!(rel(bang_bang_1d(d, 0.0, 0.0, a, a), 2.0 * (d.abs() / a).sqrt()) < 1e-15);
    }
    run_lines(Vec3::x(), &REST_TO_REST_ZERO_G);
}

#[test]
fn vertical_rest_to_rest_with_gravity() {
    for (d, _, _, a, g) in VERTICAL_REST_TO_REST {
        let closed = 2.0 * (d.abs() * a / (a * a - g * g)).sqrt();
        assert!(rel(bang_bang_1d(d, 0.0, 0.0, a + g, a - g), closed) < 1e-14);
    }
    run_lines(Vec3::z(), &VERTICAL_REST_TO_REST);
}

#[test]
fn line_moves_with_velocity_axis_aligned() {
    // Zero-gravity cases along a horizontal axis, gravity cases along z.
    let (horizontal, vertical): (Vec<_>, Vec<_>) = MOVING.iter().partition(|c| c.4 == 0.0);
    run_lines(Vec3::y(), &horizontal);
    // Gravity along −z: "up" is +z, so flip the line to keep g_e < 0 meaning down.
    run_lines(Vec3::z(), &vertical);
}

#[test]
fn line_moves_along_an_oblique_line() {
    // The same 1D problems on a line that is not a coordinate axis, with
    // gravity along it: a rotated copy must have the same minimum time.
    let e = Vec3::new(1.0, 2.0, 2.0) / 3.0;
    let all: Vec<_> = REST_TO_REST_ZERO_G
        .iter()
        .chain(&VERTICAL_REST_TO_REST)
        .chain(&MOVING)
        .copied()
        .collect();
    run_lines(e, &all);
}

#[test]
fn start_equal_to_goal_takes_no_time() {
    let p = line_problem(
        Vec3::x(),
        Vec3::new(1.0, 2.0, 3.0),
        0.0,
        2.5,
        2.5,
        10.5,
        0.0,
    );
    let p = Problem {
        gravity: Vec3::new(0.0, 0.0, -9.8),
        ..p
    };
    let seg = steer(&p).unwrap();
    assert_eq!(seg.duration(), 0.0);
    assert_eq!(seg.sample(0.0).position, p.start_position);
    assert_eq!(seg.sample(0.0).velocity, p.start_velocity);
}

// ---------------------------------------------------------------------------
// TOP-UAV published case.
// ---------------------------------------------------------------------------

fn top_uav() -> Problem {
    Problem {
        start_position: Vec3::new(0.1, 2.0, 4.3),
        start_velocity: Vec3::new(0.1, -1.9, -0.4),
        end_position: Vec3::new(3.6, 0.4, 2.6),
        end_velocity: Vec3::new(0.1, -1.8, 0.6),
        accel_max: 1.0,
        gravity: Vec3::zeros(),
    }
}

#[test]
fn top_uav_case_is_between_the_per_axis_bounds() {
    let p = top_uav();
    let seg = steer(&p).unwrap();
    let t = seg.duration();
    // Upper bound: the per-axis planner pmm_uav_planner (per-axis limits whose
    // vector lies in the ball) flies it in 6.945 s, so the ball optimum is shorter.
    assert!(t < 6.945, "T = {t}");
    // Lower bound: each axis alone with |u_i| ≤ 1 (the ball lies in that box)
    // needs at least its 1D minimum time; the largest (the x axis) is 3.547 s.
    let axis_bound = (0..3)
        .map(|i| {
            let d = p.end_position[i] - p.start_position[i];
            bang_bang_1d(d, p.start_velocity[i], p.end_velocity[i], 1.0, 1.0)
        })
        .fold(0.0, f64::max);
    assert!(
        (axis_bound - 3.547).abs() < 5e-4,
        "per-axis bound {axis_bound}"
    );
    assert!(
        axis_bound < t,
        "T = {t} below the per-axis bound {axis_bound}"
    );
    println!("TOP-UAV: T* = {t} s (per-axis bound {axis_bound} s, per-axis planner 6.945 s)");
}

#[test]
fn top_uav_trajectory_matches_independent_integration() {
    let p = top_uav();
    let seg = steer(&p).unwrap();
    let t = seg.duration();
    let (pos_scale, vel_scale) = scales(&p, t);
    // Integrate (r − r₀, v) between 64 checkpoints with the harness's
    // Dormand–Prince 5(4) and compare with sample() at each.
    let mut y = State {
        dr: Vec3::zeros(),
        v: p.start_velocity,
    };
    let mut ig = Integrator::new(&seg, 1e-13, pos_scale, vel_scale, t / 64.0);
    let mut worst: f64 = 0.0;
    for k in 1..=64 {
        let (t0, t1) = (t * (k - 1) as f64 / 64.0, t * k as f64 / 64.0);
        ig.advance(&mut y, t0, t1)
            .unwrap_or_else(|e| panic!("TOP-UAV integration: {e}"));
        let s = seg.sample(t1);
        let e = ((p.start_position + y.dr - s.position).norm() / pos_scale)
            .max((y.v - s.velocity).norm() / vel_scale);
        worst = worst.max(e);
    }
    let end = ((p.start_position + y.dr - p.end_position).norm() / pos_scale)
        .max((y.v - p.end_velocity).norm() / vel_scale);
    println!(
        "TOP-UAV integration: end {end:e}, path {worst:e}, {} steps",
        ig.steps
    );
    assert!(
        end <= 1e-10 && worst <= 1e-10,
        "end {end:e}, path {worst:e}"
    );
    for k in 0..=64 {
        let tk = t * k as f64 / 64.0;
        assert!(rel(seg.sample(tk).thrust.norm(), 1.0) <= 1e-12);
        assert!(
            seg.hamiltonian(tk).abs() <= 1e-9,
            "H({tk}) = {}",
            seg.hamiltonian(tk)
        );
    }
}

/// Minimum time of a vertical move `h` from `(v0 ≥ 0, at rest)` near hover: up at
/// `α = a − g` (tiny), brake at `β = a + g`, or for `h < 0` down at `β` and brake at `α`.
/// [`bang_bang_1d`]'s `(vp − v0)/α` cancels catastrophically when `α → 0`; here the
/// difference is formed from `vp² − v0²` without cancellation. Needs `2 α h ≥ ...` in the
/// climb (a phase of positive length at `α`), which the sweep's cases satisfy.
fn near_hover_time(h: f64, v0: f64, alpha: f64, beta: f64) -> f64 {
    let (up, dn) = if h >= 0.0 {
        (alpha, beta)
    } else {
        (beta, alpha)
    };
    let (d, u) = (h.abs(), if h >= 0.0 { v0 } else { -v0 });
    // Accelerate at `up` to vp, brake at `dn` to rest: vp² (1/up + 1/dn) = 2 d + u²/up.
    let vp2 = (2.0 * up * dn * d + dn * u * u) / (up + dn);
    let vp = vp2.sqrt();
    // (vp − u)/up = (vp² − u²)/(up (vp + u)) with vp² − u² = up (2 d dn − u²)/(up + dn).
    (2.0 * d * dn - u * u) / ((up + dn) * (vp + u)) + vp / dn
}

/// Near hover (`accel_max = |g| (1 + m)`, `m` from 1e-3 down to one rounding unit), a
/// vertical move from rest to rest takes `T ≈ √(2h/(m |g|))` and the end state is a
/// difference of terms `|g| T²` that are `~4/m` times the move. Every solve must either
/// return the closed-form minimum time with the end state within the contract's loosest
/// tolerance (1e-7 of the move), or raise `Error::Precision`, and that only below
/// `PRECISION_MARGIN`. Any other error, or a wrong `T`, fails. Regression cases of
/// issue 13: `accel_max = nextafter(9.81, 10)` returned a `T` 9.7 % short with the end
/// 36 m off, and `9.81 + 1e-12` a `T` 1.3e-4 too long.
#[test]
fn near_hover_sweep_is_exact_or_refused() {
    let g = 9.81;
    let mut accels: Vec<f64> = (6..=31)
        .map(|k| g * (1.0 + 10f64.powf(-k as f64 / 2.0)))
        .collect();
    accels.push(g * (1.0 + f64::EPSILON));
    accels.push(f64::from_bits(g.to_bits() + 1)); // nextafter(9.81, 10)
    accels.push(g + 1e-12);
    let mut failures = Vec::new();
    let (mut solved, mut refused) = (0, 0);
    let mut refused_above = Vec::new();
    for &a in &accels {
        let margin = a / g - 1.0;
        for (h, v0) in [
            (100.0, 0.0),
            (1.0, 0.0),
            (1e4, 0.0),
            (-100.0, 0.0),
            (100.0, 3.0),
        ] {
            let e = Vec3::new(0.0, 0.0, 1.0);
            let p = line_problem(e, Vec3::new(3.0, -2.0, 10.0), h, v0, 0.0, a, -g);
            let expected = near_hover_time(h, v0, a - g, a + g);
            match steer(&p) {
                Ok(seg) => {
                    solved += 1;
                    let t = seg.duration();
                    // The gauge stops within 1e-13 of one; near hover m(T) is flat, with a
                    // slope of about √margin in these units, so T is good to ~1e-13/√margin
                    // (1e-5 relative at one rounding unit of margin).
                    let t_tol = 1e-13 / margin.sqrt() + 1e-12;
                    // The contract's loosest end-state tolerance: 1e-7 of the move.
                    let miss =
                        (seg.sample(t).position - p.end_position).norm() / (h.abs() + v0 * v0 / a);
                    if !(within(rel(t, expected), t_tol) && within(miss, 1e-7)) {
                        failures.push(format!(
                            "margin {margin:e}, h {h}, v0 {v0}: T = {t}, closed form {expected} \
                             (relative {:e}, allowed {t_tol:e}), end off by {miss:e} of the move",
                            rel(t, expected)
                        ));
                    }
                }
                Err(tofly_core::Error::Precision(msg)) => {
                    refused += 1;
                    if margin >= tofly_core::PRECISION_MARGIN {
                        refused_above.push(format!("margin {margin:e}, h {h}, v0 {v0}: {msg}"));
                    }
                }
                Err(err) => failures.push(format!("margin {margin:e}, h {h}, v0 {v0}: {err}")),
            }
        }
    }
    println!("near hover: {solved} solved, {refused} refused as ill-conditioned");
    failures.extend(refused_above);
    assert_no_failures(&failures, 20, "near-hover cases failed");
}
