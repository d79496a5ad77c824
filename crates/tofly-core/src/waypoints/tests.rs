//! Unit tests of the waypoint optimiser: its gradient against finite differences, descent
//! and caps, the cheap starts, cancellation, the work bounds and the problem's validation.

use super::starts::cautious_start;
use super::*;
use std::sync::atomic::Ordering;

fn never() -> AtomicBool {
    AtomicBool::new(false)
}

/// A seeded stream of uniform numbers in [−½, ½) (a 64-bit linear congruential generator).
pub(super) fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

pub(super) fn zigzag() -> WaypointProblem {
    let mut w = Vec::new();
    for j in 0..3 {
        for k in 0..4 {
            let x = if j % 2 == 0 { k } else { 3 - k } as f64 * 10.0;
            w.push(Vec3::new(x, j as f64 * 8.0, 10.0));
        }
    }
    rest_to_rest(w, 10.5, Vec3::new(0.0, 0.0, -9.8))
}

/// The problem through `waypoints` from rest to rest, without caps.
fn rest_to_rest(waypoints: Vec<Vec3>, accel_max: f64, gravity: Vec3) -> WaypointProblem {
    let n = waypoints.len();
    WaypointProblem {
        waypoints,
        start_velocity: Vec3::zeros(),
        end_velocity: Vec3::zeros(),
        accel_max,
        gravity,
        speed_caps: vec![f64::INFINITY; n],
    }
}

#[test]
fn gradient_matches_finite_differences_of_the_total_time() {
    let p = zigzag();
    let v = cautious_start(&p);
    let (_, segs) = p.evaluate(&v, None, Halt::caller(&never())).unwrap();
    let h = 1e-6;
    for i in [1, 4, 7] {
        let g = segs[i - 1].sensitivities().end_velocity + segs[i].sensitivities().start_velocity;
        for k in 0..3 {
            let (mut vp, mut vm) = (v.clone(), v.clone());
            vp[i][k] += h;
            vm[i][k] -= h;
            let fd = (p.evaluate(&vp, None, Halt::caller(&never())).unwrap().0
                - p.evaluate(&vm, None, Halt::caller(&never())).unwrap().0)
                / (2.0 * h);
            // T to ~1e-13 s over h = 1e-6: ~1e-7 of rounding; h² truncation is smaller.
            assert!(
                (fd - g[k]).abs() <= 1e-6,
                "waypoint {i}, axis {k}: {fd} vs {}",
                g[k]
            );
        }
    }
}

#[test]
fn the_optimiser_only_descends_and_respects_caps() {
    let mut p = zigzag();
    let v0 = cautious_start(&p);
    let (t0, _) = p.evaluate(&v0, None, Halt::caller(&never())).unwrap();
    let plan = optimize_velocities(&p, &v0, &OptimizerSettings::default()).unwrap();
    let t1: f64 = plan.segments.iter().map(|s| s.duration()).sum();
    assert!(t1 <= t0, "{t1} > {t0}");
    p.speed_caps = vec![3.0; p.waypoints.len()];
    let capped = optimize_velocities(&p, &v0, &OptimizerSettings::default()).unwrap();
    // The projection clips to the cap exactly; 1e-12 for rounding of the rescale.
    assert!(capped
        .velocities
        .iter()
        .all(|v| v.norm() <= 3.0 * (1.0 + 1e-12)));
    let t2: f64 = capped.segments.iter().map(|s| s.duration()).sum();
    assert!(t2 >= t1);
}

#[test]
fn both_cheap_starts_converge_and_bad_settings_are_errors() {
    let p = zigzag();
    let plan = optimize_velocities_from_cheap_starts(&p, &OptimizerSettings::default()).unwrap();
    assert_eq!(plan.stop, StopReason::Converged);
    // The end velocities are the user's, never rescaled.
    assert_eq!(plan.velocities[0], p.start_velocity);
    for tolerance in [f64::NAN, 0.0, -1.0] {
        let settings = OptimizerSettings {
            tolerance,
            ..OptimizerSettings::default()
        };
        assert!(matches!(
            optimize_velocities_from_cheap_starts(&p, &settings),
            Err(Error::InvalidInput(_))
        ));
    }
    let mut bad = zigzag();
    bad.accel_max = f64::NAN;
    assert!(matches!(
        optimize_velocities_from_cheap_starts(&bad, &OptimizerSettings::default()),
        Err(Error::InvalidInput(m)) if m.contains("accel_max")
    ));
    bad = zigzag();
    bad.speed_caps.pop();
    assert!(matches!(
        optimize_velocities_from_cheap_starts(&bad, &OptimizerSettings::default()),
        Err(Error::InvalidInput(m)) if m.contains("speed_caps")
    ));
}

/// A long zig-zag survey: `lanes` lines of 20 waypoints, 10 m apart along and 8 m across.
fn long_zigzag(lanes: usize) -> WaypointProblem {
    let mut p = zigzag();
    p.waypoints = (0..lanes)
        .flat_map(|j| {
            (0..20).map(move |k| {
                let x = if j % 2 == 0 { k } else { 19 - k } as f64 * 10.0;
                Vec3::new(x, j as f64 * 8.0, 10.0)
            })
        })
        .collect();
    p.speed_caps = vec![f64::INFINITY; p.waypoints.len()];
    p
}

#[test]
fn a_cancelled_run_returns_no_plan() {
    let p = zigzag();
    let settings = OptimizerSettings::default();
    let set = AtomicBool::new(true);
    assert!(optimize_velocities_from_cheap_starts_cancellable(&p, &settings, &set).is_none());
    assert!(optimize_velocities_cancellable(&p, &cautious_start(&p), &settings, &set).is_none());
    // Invalid input is still reported as such, before any work.
    let mut bad = zigzag();
    bad.accel_max = -1.0;
    assert!(matches!(
        optimize_velocities_from_cheap_starts_cancellable(&bad, &settings, &set),
        Some(Err(Error::InvalidInput(_)))
    ));
    // Never set: the same plan as the plain call.
    let plain = optimize_velocities_from_cheap_starts(&p, &settings).unwrap();
    let run = optimize_velocities_from_cheap_starts_cancellable(&p, &settings, &never());
    assert_eq!(run.unwrap().unwrap().velocities, plain.velocities);
}

#[test]
fn a_run_stops_soon_after_cancel_is_set_from_another_thread() {
    use std::time::{Duration, Instant};
    // 2,000 waypoints of a weak drone: the plan takes ~2 s (200 iterations, 363
    // evaluations of 1,999 segments), 40 times the 50 ms before the request.
    let p = long_zigzag(100);
    let cancel = AtomicBool::new(false);
    let (result, stopped_after) = std::thread::scope(|s| {
        let setter = s.spawn(|| {
            std::thread::sleep(Duration::from_millis(50));
            cancel.store(true, Ordering::Relaxed);
            Instant::now()
        });
        let r = optimize_velocities_from_cheap_starts_cancellable(
            &p,
            &OptimizerSettings::default(),
            &cancel,
        );
        let done = Instant::now();
        let set_at = setter.join().expect("the setter thread does not panic");
        (r, done.saturating_duration_since(set_at))
    });
    assert!(result.is_none(), "a cancelled run returned a result");
    // Polled before every segment solve and Hessian (~2 µs each): 0.5 s is a quarter of
    // the whole plan, and leaves room for a loaded test machine.
    assert!(
        stopped_after < Duration::from_millis(500),
        "stopped {stopped_after:?} after the request"
    );
}

#[test]
fn work_beyond_the_bounds_is_refused() {
    let mut p = zigzag();
    p.waypoints = (0..=MAX_WAYPOINTS)
        .map(|i| Vec3::new(i as f64, 0.0, 0.0))
        .collect();
    p.speed_caps = vec![f64::INFINITY; p.waypoints.len()];
    assert!(matches!(
        optimize_velocities_from_cheap_starts(&p, &OptimizerSettings::default()),
        Err(Error::InvalidInput(m)) if m.contains("10000")
    ));
    let settings = OptimizerSettings {
        max_iterations: MAX_ITERATIONS + 1,
        ..OptimizerSettings::default()
    };
    assert!(matches!(
        optimize_velocities_from_cheap_starts(&zigzag(), &settings),
        Err(Error::InvalidInput(m)) if m.contains("max_iterations")
    ));
}

#[test]
fn the_path_extent_reads_its_sizes_off_the_coordinates() {
    // Worked by hand: coordinates up to |−7| = 7, the ∞-norm distance from the first waypoint
    // up to max(|4 − 1|, |−7 − 2|, |3 − 3|) = 9, so pairs closer than MIN_SEPARATION (1e-5)
    // × 9 = 9e-5 m are close: a gap of 8.9e-5 m between waypoints 2 and 3 is, 9.1e-5 m is not
    // (the gaps to rounding, 1e-15 m).
    let w = |g: f64| {
        vec![
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(4.0, -7.0, 3.0),
            Vec3::new(2.0, 2.0, 3.0),
            Vec3::new(2.0 + g, 2.0, 3.0),
        ]
    };
    let near = PathExtent::of(&w(8.9e-5));
    assert_eq!((near.largest, near.extent), (7.0, 9.0));
    let (i, gap) = near.close.expect("a close pair");
    assert_eq!(i, 2);
    assert!((gap - 8.9e-5).abs() <= 1e-15, "{gap}");
    assert_eq!(PathExtent::of(&w(9.1e-5)).close, None);
    // A NaN anywhere makes the largest coordinate NaN (the caller refuses it first), and a
    // path of one point repeated has no extent: its first pair is the close one.
    let mut bad = w(1.0);
    bad[3][1] = f64::NAN;
    assert!(PathExtent::of(&bad).largest.is_nan());
    let still = PathExtent::of(&[Vec3::new(1.0, 1.0, 1.0); 3]);
    assert_eq!((still.extent, still.close), (0.0, Some((0, 0.0))));
}

#[test]
fn waypoints_closer_than_the_minimum_separation_are_refused() {
    // The zig-zag's extent is 30 m (its largest coordinate difference from the first
    // waypoint), so the least gap allowed is 30 m · MIN_SEPARATION = 3e-4 m, as in Python's
    // `tofly._validate.waypoint_problem`: a gap of 0.9 of that is refused, 1.1 of it passes,
    // and a zero gap is a duplicate.
    let p = zigzag();
    let extent = 30.0;
    assert!(p.validate().is_ok());
    for (fraction, refused) in [(0.9, true), (1.1, false)] {
        let mut q = zigzag();
        let gap = fraction * MIN_SEPARATION * extent;
        q.waypoints[5] = q.waypoints[4] + Vec3::new(0.0, gap, 0.0);
        let result = q.validate();
        if refused {
            assert!(
                matches!(&result, Err(Error::InvalidInput(m))
                    if m.contains("waypoints 4 and 5") && m.contains("merge them")),
                "{result:?}"
            );
        } else {
            assert!(result.is_ok(), "{fraction}: {result:?}");
        }
    }
    let mut q = zigzag();
    q.waypoints[5] = q.waypoints[4];
    assert!(matches!(
        q.validate(),
        Err(Error::InvalidInput(m)) if m.contains("coincide")
    ));
    // The entry points refuse them before any work.
    let mut q = zigzag();
    q.waypoints[1] = q.waypoints[0] + Vec3::new(1e-6, 0.0, 0.0);
    assert!(matches!(
        optimize_velocities_from_cheap_starts(&q, &OptimizerSettings::default()),
        Err(Error::InvalidInput(m)) if m.contains("closer than")
    ));
}

#[test]
fn stop_reasons_are_listed_once_with_their_codes() {
    let codes: Vec<_> = StopReason::ALL.iter().map(|s| s.code()).collect();
    assert_eq!(codes, ["converged", "no_descent", "max_iterations"]);
}

/// Five collinear waypoints 10 m apart across gravity, rest to rest: the optimum accelerates
/// at full thrust to the middle and brakes at full thrust from there, so every segment is
/// saturated and `Σ T` has a kink at the optimum.
fn row() -> WaypointProblem {
    let w: Vec<Vec3> = (0..5)
        .map(|i| Vec3::new(10.0 * i as f64, 0.0, 20.0))
        .collect();
    rest_to_rest(w, 34.32, Vec3::new(0.0, 0.0, -9.8066))
}

/// The largest one-sided decrease rate `−(F(v + h d) − F(v)) / h` of the total time over
/// unit directions `d` (each waypoint's part random) at the interior waypoints.
fn steepest_one_sided_decrease(p: &WaypointProblem, v: &[Vec3], h: f64) -> f64 {
    let (f0, _) = p.evaluate(v, None, Halt::caller(&never())).unwrap();
    let mut next = uniform(12345);
    let mut worst = f64::NEG_INFINITY;
    for _ in 0..200 {
        let mut d: Vec<Vec3> = v
            .iter()
            .map(|_| Vec3::new(next(), next(), next()))
            .collect();
        let (first, last) = (0, d.len() - 1);
        d[first] = Vec3::zeros();
        d[last] = Vec3::zeros();
        let norm = d.iter().map(|x| x.norm_squared()).sum::<f64>().sqrt();
        let trial: Vec<Vec3> = v.iter().zip(&d).map(|(x, e)| x + e * (h / norm)).collect();
        let (f1, _) = p.evaluate(&trial, None, Halt::caller(&never())).unwrap();
        worst = worst.max(-(f1 - f0) / h);
    }
    worst
}

#[test]
fn a_row_at_full_thrust_converges_at_the_kink_of_the_total_time() {
    let p = row();
    let plan = optimize_velocities_from_cheap_starts(&p, &OptimizerSettings::default()).unwrap();
    assert_eq!(plan.stop, StopReason::Converged);
    assert!(plan.stationarity <= 1e-8, "{}", plan.stationarity);
    // The certified solves at the plan's velocities: their own costates jump at this optimum
    // (the old measure stopped such plans at `no_descent`), and the measure at nonsmooth
    // points still certifies it.
    let (_, solved) = p
        .evaluate(&plan.velocities, None, Halt::caller(&never()))
        .unwrap();
    let largest_jump = (1..solved.len())
        .map(|i| {
            (solved[i - 1].sensitivities().end_velocity + solved[i].sensitivities().start_velocity)
                .norm()
        })
        .fold(0.0, f64::max);
    assert!(largest_jump * p.accel_max > 0.1, "{largest_jump}");
    let measure = super::stationarity::stationarity(&p, &plan.velocities, &solved).unwrap();
    assert!(measure <= 1e-8, "{measure}");
    // The closed form: full thrust a = √(A² − g²) along the row, half the way accelerating
    // from rest and half braking to rest, T = 2 √(L / a) for the length L = 40 m.
    let a = (34.32f64.powi(2) - 9.8066f64.powi(2)).sqrt();
    let total: f64 = plan.segments.iter().map(|s| s.duration()).sum();
    let closed = 2.0 * (40.0 / a).sqrt();
    // Each segment certified to a gauge of 1e-13; 1e-11 s leaves room for four of them.
    assert!((total - closed).abs() <= 1e-11, "{total} vs {closed}");
    // One-sided finite differences find no direction of first-order descent. Off the kink the
    // total grows like √δ in some directions and like δ / ln(1/δ) in others, so the
    // difference quotient at h = 1e-6 is non-negative up to rounding: each evaluation is
    // certified to ~1e-13 s relative, 2.2 s × 1e-13 / 1e-6 ≈ 2e-7.
    let rate = steepest_one_sided_decrease(&p, &plan.velocities, 1e-6);
    assert!(rate <= 1e-6, "a descent direction at rate {rate}");
    // The same at a smaller step, where rounding weighs ten times more (2e-6).
    let rate = steepest_one_sided_decrease(&p, &plan.velocities, 1e-7);
    assert!(rate <= 1e-5, "a descent direction at rate {rate}");
}

#[test]
fn the_measure_at_the_kink_is_not_fooled_by_a_point_off_it() {
    // Negative control: slowing the middle waypoint of the row by 1 m/s leaves every
    // segment at its own (not full-thrust) optimum, and both the measure and one-sided
    // finite differences see the descent.
    let p = row();
    let plan = optimize_velocities_from_cheap_starts(&p, &OptimizerSettings::default()).unwrap();
    let mut v = plan.velocities.clone();
    v[2].x -= 1.0;
    let run = Newton::start(&p, &v, Halt::caller(&never())).unwrap();
    let measure = run.finish().stationarity;
    assert!(measure > 1e-3, "measure {measure}");
    // Speeding the middle waypoint back up descends at first order (in the measure's units,
    // accel_max times the rate).
    let h = 1e-6;
    let mut faster = v.clone();
    faster[2].x += h;
    let rate = (p.evaluate(&v, None, Halt::caller(&never())).unwrap().0
        - p.evaluate(&faster, None, Halt::caller(&never())).unwrap().0)
        / h
        * p.accel_max;
    assert!(rate > 1e-3, "descent rate {rate}");
}

/// The cautious run of the race: its first step a polish alone.
fn cautious_run(p: &WaypointProblem, halt: Halt<'_>) -> Newton {
    Newton::start(p, &cautious_start(p), halt)
        .unwrap()
        .polishing_first(p)
}

#[test]
fn a_run_that_cannot_polish_first_takes_a_newton_step() {
    // An interior waypoint capped at zero speed leaves the shooting system unposed: the
    // cautious run's first step is then a plain Newton step, the same as without the flag (it
    // had been an iteration spent on nothing, the start returned unchanged within a budget of
    // one).
    let mut p = zigzag();
    p.speed_caps[5] = 0.0;
    let one = OptimizerSettings {
        max_iterations: 1,
        ..Default::default()
    };
    let cancel = never();
    let halt = Halt::caller(&cancel);
    let first = cautious_run(&p, halt).run(&p, &one, halt);
    let plain = optimize_velocities(&p, &cautious_start(&p), &one).unwrap();
    assert_eq!(first.velocities, plain.velocities);
    assert_eq!(first.iterations, 1);
    let start = Newton::start(&p, &cautious_start(&p), halt).unwrap();
    assert!(plain.segments.iter().map(|s| s.duration()).sum::<f64>() < start.total_time);
}

/// The lockstep rounds the race of the two cheap starts must reproduce, written out here on
/// one thread: one step of each run per round, the cautious run checked first, else the
/// smaller total once both stop.
fn lockstep(p: &WaypointProblem, settings: &OptimizerSettings) -> OptimizedPlan {
    let cancel = never();
    let halt = Halt::caller(&cancel);
    let mut a = cautious_run(p, halt);
    let mut b = Newton::start(p, &super::starts::racing_line_start(p), halt).unwrap();
    // A start already stationary converges at step 0.
    if a.stop_if_stationary(p, settings) {
        return a.finish();
    }
    if b.stop_if_stationary(p, settings) {
        return b.finish();
    }
    loop {
        match (a.stop, b.stop) {
            (Some(StopReason::Converged), _) => return a.finish(),
            (_, Some(StopReason::Converged)) => return b.finish(),
            (Some(_), Some(_)) => {
                return if b.total_time < a.total_time {
                    b.finish()
                } else {
                    a.finish()
                }
            }
            _ => {}
        }
        for run in [&mut a, &mut b] {
            if run.stop.is_none() {
                run.step(p, settings, halt);
            }
        }
    }
}

/// 30 waypoints 10 m apart climbing at 75° for a drone that barely hovers: the cheap starts
/// stall there (`tests/planner/test_optimal.py` falls back to the NLP on it).
fn climbing_row() -> WaypointProblem {
    climbing(30, 75.0)
}

/// Five waypoints 10 m apart in a row without gravity, from rest to rest.
fn zero_g_row() -> WaypointProblem {
    let w = (0..5)
        .map(|i| Vec3::new(10.0 * i as f64, 0.0, 0.0))
        .collect();
    rest_to_rest(w, 34.32, Vec3::zeros())
}

/// `n` waypoints 10 m apart climbing at `degrees` for a drone that barely hovers (10.5 m/s²).
fn climbing(n: usize, degrees: f64) -> WaypointProblem {
    let a = degrees.to_radians();
    let w: Vec<Vec3> = (0..n)
        .map(|i| {
            let s = 10.0 * i as f64;
            Vec3::new(s * a.cos(), 0.0, 20.0 + s * a.sin())
        })
        .collect();
    rest_to_rest(w, 10.5, Vec3::new(0.0, 0.0, -9.8))
}

#[test]
fn the_race_of_the_cheap_starts_gives_the_lockstep_plan_every_time() {
    use rayon::prelude::*;
    // The two runs advance on two threads at their own pace; the plan must not depend on
    // that: the same velocities, bit for bit, as lockstep rounds, on problems where the
    // racing line wins (a row of 6 climbing at 75°, where the cautious run's first polish is
    // not taken and it converges only after 33 iterations), where the cautious start does
    // (the zigzag, the stronger drone, also with a budget of one iteration, and a weak
    // drone's dense survey: its first polish converges), and where both stop without
    // converging (the row of 6 with a budget of one iteration, and a long run: a row of 30
    // climbing at 75° that stalls, where the two runs interleave over many iterations).
    let budget = OptimizerSettings {
        max_iterations: 1,
        ..Default::default()
    };
    let mut stronger = zigzag();
    stronger.accel_max = 20.0;
    let cases = [
        (zigzag(), OptimizerSettings::default()),
        (stronger.clone(), OptimizerSettings::default()),
        (stronger, budget),
        (long_zigzag(3), OptimizerSettings::default()),
        (climbing_row(), OptimizerSettings::default()),
        (climbing(6, 75.0), OptimizerSettings::default()),
        (zero_g_row(), OptimizerSettings::default()),
        (climbing(6, 75.0), budget),
    ];
    let mut winners = Vec::new();
    for (i, (p, settings)) in cases.iter().enumerate() {
        let want = lockstep(p, settings);
        if i == 7 {
            assert_eq!(want.stop, StopReason::MaxIterations);
        }
        if i == 4 {
            assert!(
                want.stop != StopReason::Converged && want.iterations >= 5,
                "{:?} after {}",
                want.stop,
                want.iterations
            );
        }
        let cautious =
            cautious_run(p, Halt::caller(&never())).run(p, settings, Halt::caller(&never()));
        if i == 6 {
            // The racing line's start is the optimum already: accelerating at full thrust to
            // the middle and braking, and the cautious run's first polish does not hold it up.
            assert!(
                want.velocities != cautious.velocities && want.iterations == 0,
                "the racing line's start should win: {:?} after {}",
                want.stop,
                want.iterations
            );
        }
        if i == 5 {
            assert!(
                want.velocities != cautious.velocities && want.stop == StopReason::Converged,
                "the racing line should win: {:?} after {}",
                want.stop,
                want.iterations
            );
        }
        winners.push((want.velocities == cautious.velocities, want.stop));
        for _ in 0..20 {
            let got = optimize_velocities_from_cheap_starts(p, settings).unwrap();
            assert_eq!(got.velocities, want.velocities, "case {i}");
            assert_eq!(
                (got.iterations, got.stop),
                (want.iterations, want.stop),
                "case {i}"
            );
        }
        // From callers on the pool's workers, four at once: the cautious run is then on a
        // worker, and its racing line, spawned onto that worker's queue, is stolen by another or
        // runs after it on the same thread. The same plan.
        let in_pool: Vec<OptimizedPlan> = (0..4)
            .into_par_iter()
            .map(|_| optimize_velocities_from_cheap_starts(p, settings).unwrap())
            .collect();
        for got in in_pool {
            assert_eq!(got.velocities, want.velocities, "case {i}, in the pool");
            assert_eq!(
                (got.iterations, got.stop),
                (want.iterations, want.stop),
                "case {i}, in the pool"
            );
        }
    }
    // The cases cover both winners and a race that nobody wins.
    assert!(winners.iter().any(|&(cautious, _)| !cautious));
    assert!(winners
        .iter()
        .any(|&(cautious, stop)| cautious && stop == StopReason::Converged));
    assert!(winners
        .iter()
        .any(|&(_, stop)| stop != StopReason::Converged));
}

#[test]
fn a_replan_from_a_flying_start_keeps_its_momentum() {
    // Replans from states along three pmm tracks' plans, 5.9 m, 3.9 m and 0.22 m before the
    // next waypoint at 24, 15.5 and 7.5 m/s: the drone cannot stop there, or only just. Before,
    // the race stopped at slower plans, 4.10 s, 2.37 s and 1.36 s. Each witness is a flown plan of certified
    // segments, so the race's optimum must not be slower (1e-9 relative: the totals' rounding).
    let v = |x: f64, y: f64, z: f64| Vec3::new(x, y, z);
    let total = |r: &OptimizedPlan| r.segments.iter().map(|s| s.duration()).sum::<f64>();
    let settings = OptimizerSettings::default();
    let g = Vec3::new(0.0, 0.0, -9.8066);
    // The race from the cheap starts converges no slower than the witness, which is below
    // `bound` (the slower stationary point is above it).
    let reaches = |p: &WaypointProblem, witness: f64, bound: f64| {
        let race = optimize_velocities_from_cheap_starts(p, &settings).unwrap();
        assert_eq!(race.stop, StopReason::Converged);
        assert!(
            total(&race) <= witness * (1.0 + 1e-9),
            "{} against {witness}",
            total(&race)
        );
        assert!(witness < bound, "{witness}");
    };

    // Eight at 70 % and race at 85.5 % (3.9 m before the waypoint, braking into it: 1.07
    // braking distances): the witness is Newton from the previous plan's velocities, rounded to
    // 0.1 m/s (2.61 s) and to 1 mm/s (2.26 s; rounded to 0.1 m/s they too lead to the slower
    // plan), each below the bound given.
    let newton_witnessed = [
        (
            [
                v(
                    -19.550959287056084,
                    -5.884805733201125,
                    -0.048282830971804636,
                ),
                v(-20.0, 0.0, 0.0),
                v(-15.0, 15.0, 0.0),
                v(0.0, 0.0, 0.0),
            ],
            v(-3.427168693087131, 24.06718820222883, 0.03016588214542093),
            [v(-0.2, 30.0, 0.6), v(10.4, 3.4, -1.4)],
            3.0,
        ),
        (
            [
                v(5.797982470789173, 4.211215292637334, 1.6824816451342497),
                v(9.09, 6.26, 1.08),
                v(9.27, -3.46, 1.17),
                v(-2.5, -6.0, 4.0),
            ],
            v(10.377979667861258, 11.356828829499467, -2.037224328091215),
            [v(8.008, -0.054, -1.583), v(-11.719, -11.572, 2.347)],
            2.3,
        ),
    ];
    for (waypoints, start, carried, bound) in newton_witnessed {
        let mut p = rest_to_rest(waypoints.to_vec(), 34.32, g);
        p.start_velocity = start;
        let init = [start, carried[0], carried[1], Vec3::zeros()];
        let witness = total(&optimize_velocities(&p, &init, &settings).unwrap());
        reaches(&p, witness, bound);
    }

    // Cuboid at 80 %: the witness flies the first leg at one constant acceleration, found here
    // by a scan (the first of 200,000 times in (0, 0.1] s at which the ball reachable at full
    // thrust holds the waypoint; inside it, that acceleration is within the thrust bound), and
    // the last leg as the certified solve from the velocity it arrives with (0.90 s).
    let mut p = rest_to_rest(
        vec![
            v(
                0.05287777221983525,
                -0.21599264586958,
                -0.017667212728275317,
            ),
            v(0.0, 0.0, 0.0),
            v(5.0, 5.0, 2.5),
        ],
        34.32,
        g,
    );
    p.start_velocity = v(-2.212821132934026, 7.119051649492235, 0.5011498960905278);
    let (v0, d) = (p.start_velocity, p.waypoints[1] - p.waypoints[0]);
    let t = (1..=200_000)
        .map(|k| 0.1 * k as f64 / 200_000.0)
        .find(|&t| (d - v0 * t - g * (0.5 * t * t)).norm() <= 0.5 * p.accel_max * t * t)
        .unwrap();
    let a = (d - v0 * t) * (2.0 / (t * t));
    assert!((a - g).norm() <= p.accel_max);
    let arrive = v0 + a * t;
    let last = crate::steer(&crate::Problem {
        start_position: p.waypoints[1],
        start_velocity: arrive,
        end_position: p.waypoints[2],
        end_velocity: Vec3::zeros(),
        accel_max: p.accel_max,
        gravity: g,
    })
    .unwrap();
    reaches(&p, t + last.duration(), 1.0);
}

/// A [`Cancel`] that asks to stop from its `after`-th poll on, counting its polls.
struct AfterPolls {
    after: usize,
    polls: std::sync::atomic::AtomicUsize,
}

impl Cancel for AfterPolls {
    fn requested(&self) -> bool {
        self.polls.fetch_add(1, Ordering::Relaxed) + 1 >= self.after
    }
}

#[test]
fn a_callers_own_cancel_is_polled_through_the_run_and_stops_it() {
    // The zigzag's race, polled by a caller's own Cancel: never asking, it polls at least once a
    // segment solve of the calling thread's (every evaluation of the winner after its start, whose
    // segments the pool's worker may share, solves every segment there) and gives the plain plan.
    // Asking from the poll after the first evaluation's (any run's, so in every schedule of the
    // two threads before the winner's second evaluation ends), the run returns no plan and stops
    // within a few polls (the two runs each poll once more before a solve or an iteration, and
    // at the end).
    let p = zigzag();
    let settings = OptimizerSettings::default();
    let plain = optimize_velocities_from_cheap_starts(&p, &settings).unwrap();
    let never = AfterPolls {
        after: usize::MAX,
        polls: 0.into(),
    };
    let run = optimize_velocities_from_cheap_starts_cancellable(&p, &settings, &never);
    assert_eq!(run.unwrap().unwrap().velocities, plain.velocities);
    let polls = never.polls.load(Ordering::Relaxed);
    let m = plain.segments.len();
    let solves = (plain.evaluations - 1) * m;
    assert!(
        plain.evaluations >= 2 && polls >= solves,
        "{polls} polls for {solves} segment solves"
    );
    let soon = AfterPolls {
        after: m + 1,
        polls: 0.into(),
    };
    assert!(optimize_velocities_from_cheap_starts_cancellable(&p, &settings, &soon).is_none());
    let polls = soon.polls.load(Ordering::Relaxed);
    assert!((m + 1..m + 20).contains(&polls), "{polls} polls");
}

/// Every worker of rayon's pool held by a job of its own until [`HeldPool::release`] (or drop),
/// or 10 s at most: a guard that turns a caller waiting for the pool into a failed test rather
/// than a hung one. One hold at a time ([`HOLDS`]): two tests holding at once could each get
/// some of the workers and wait for the rest.
struct HeldPool {
    release: std::sync::Arc<AtomicBool>,
    held: std::sync::Arc<std::sync::atomic::AtomicUsize>,
    _one: std::sync::MutexGuard<'static, ()>,
}

/// Serialises [`HeldPool`]s.
static HOLDS: std::sync::Mutex<()> = std::sync::Mutex::new(());

impl HeldPool {
    fn hold() -> Self {
        use std::sync::Arc;
        use std::time::{Duration, Instant};
        let one = HOLDS
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let release = Arc::new(AtomicBool::new(false));
        let held = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let workers = rayon::current_num_threads();
        for _ in 0..workers {
            let (release, held) = (Arc::clone(&release), Arc::clone(&held));
            rayon::spawn(move || {
                held.fetch_add(1, Ordering::SeqCst);
                let began = Instant::now();
                while !release.load(Ordering::SeqCst) && began.elapsed() < Duration::from_secs(10) {
                    std::thread::sleep(Duration::from_micros(200));
                }
                held.fetch_sub(1, Ordering::SeqCst);
            });
        }
        let began = Instant::now();
        while held.load(Ordering::SeqCst) < workers {
            assert!(
                began.elapsed() < Duration::from_secs(10),
                "the pool was never free"
            );
            std::thread::yield_now();
        }
        Self {
            release,
            held,
            _one: one,
        }
    }

    /// Whether every worker is still held.
    fn holding(&self) -> bool {
        self.held.load(Ordering::SeqCst) == rayon::current_num_threads()
    }

    fn release(&self) {
        self.release.store(true, Ordering::SeqCst);
    }
}

impl Drop for HeldPool {
    fn drop(&mut self) {
        self.release();
    }
}

#[test]
fn a_caller_whose_run_settles_the_race_never_waits_for_the_pool() {
    // With every worker of the pool held, so that the racing line cannot even start: the zigzag's
    // cautious run converges at its first step (its polish), where only a racing line stationary
    // from its start could win, and the five-waypoint row's start is stationary itself. The
    // calling thread tests the racing line's start itself and returns the plain plan, bit for
    // bit, while the pool is still held (it had waited for the racing line to stop).
    let settings = OptimizerSettings::default();
    for (p, steps) in [(zigzag(), 1), (zero_g_row(), 0)] {
        let plain = optimize_velocities_from_cheap_starts(&p, &settings).unwrap();
        assert_eq!(plain.iterations, steps);
        let pool = HeldPool::hold();
        let held = optimize_velocities_from_cheap_starts(&p, &settings).unwrap();
        assert!(pool.holding(), "the plan waited for the pool");
        pool.release();
        assert_eq!(held.segments, plain.segments);
        assert_eq!(held.velocities, plain.velocities);
    }
}

/// A [`Cancel`] that never asks to stop and records when it is polled.
struct PollTimes(std::sync::Mutex<Vec<std::time::Instant>>);

impl Cancel for PollTimes {
    fn requested(&self) -> bool {
        if let Ok(mut times) = self.0.lock() {
            times.push(std::time::Instant::now());
        }
        false
    }
}

#[test]
fn a_caller_waiting_for_the_racing_line_goes_on_polling() {
    // A 12-waypoint climb at 60° for a drone that barely hovers, whose winner converges at its
    // sixth step: the racing line's result decides, and the caller waits for it. With every worker
    // of the pool held for 100 ms, the calling thread goes on polling its Cancel meanwhile (a
    // caller that checks for signals there needs it; it had slept in rayon's scope until the
    // racing line ended): in the middle 60 ms of the hold, one poll in every 10 ms at least, where
    // they come every 200 µs. The plan is the plain one.
    use std::time::{Duration, Instant};
    let p = climbing(12, 60.0);
    let settings = OptimizerSettings::default();
    let plain = optimize_velocities_from_cheap_starts(&p, &settings).unwrap();
    assert!(plain.iterations >= 2, "{}", plain.iterations);
    let polls = PollTimes(Vec::new().into());
    let pool = HeldPool::hold();
    let began = Instant::now();
    let run = std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(Duration::from_millis(100));
            pool.release();
        });
        optimize_velocities_from_cheap_starts_cancellable(&p, &settings, &polls)
    });
    assert_eq!(run.unwrap().unwrap().velocities, plain.velocities);
    let (from, to) = (
        began + Duration::from_millis(20),
        began + Duration::from_millis(80),
    );
    let times = polls.0.lock().unwrap();
    let inside = times.iter().filter(|&&t| t > from && t < to).count();
    assert!(
        inside >= 6,
        "{inside} polls by the caller in the middle 60 ms of its wait"
    );
}
