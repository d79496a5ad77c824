//! Unit tests of the waypoint optimiser: its gradient against finite differences, descent
//! and caps, the cheap starts, cancellation, the work bounds and the problem's validation.

use super::starts::cautious_start;
use super::*;
use std::sync::atomic::Ordering;

fn never() -> AtomicBool {
    AtomicBool::new(false)
}

fn zigzag() -> WaypointProblem {
    let mut w = Vec::new();
    for j in 0..3 {
        for k in 0..4 {
            let x = if j % 2 == 0 { k } else { 3 - k } as f64 * 10.0;
            w.push(Vec3::new(x, j as f64 * 8.0, 10.0));
        }
    }
    let n = w.len();
    WaypointProblem {
        waypoints: w,
        start_velocity: Vec3::zeros(),
        end_velocity: Vec3::zeros(),
        accel_max: 10.5,
        gravity: Vec3::new(0.0, 0.0, -9.8),
        speed_caps: vec![f64::INFINITY; n],
    }
}

#[test]
fn gradient_matches_finite_differences_of_the_total_time() {
    let p = zigzag();
    let v = cautious_start(&p);
    let (_, segs) = p.evaluate(&v, None, &never()).unwrap();
    let h = 1e-6;
    for i in [1, 4, 7] {
        let g = segs[i - 1].sensitivities().end_velocity + segs[i].sensitivities().start_velocity;
        for k in 0..3 {
            let (mut vp, mut vm) = (v.clone(), v.clone());
            vp[i][k] += h;
            vm[i][k] -= h;
            let fd = (p.evaluate(&vp, None, &never()).unwrap().0
                - p.evaluate(&vm, None, &never()).unwrap().0)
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
    let (t0, _) = p.evaluate(&v0, None, &never()).unwrap();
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
