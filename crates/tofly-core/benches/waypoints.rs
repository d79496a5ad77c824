//! Latency of the waypoint optimiser on the public pmm_uav_planner tracks, in Rust alone.
//!
//! For each of the five tracks (`../shared/benchmarks/pmm_tracks/*.yaml`: start, waypoints and end,
//! at rest at both ends; pmm's drone, 34.32 m/s² and g = 9.8066 m/s²):
//!
//! 1. a cold plan, [`optimize_velocities_from_cheap_starts`] (the race of the two cheap starts);
//! 2. a warm replan, as `tofly.plan(..., hint=)` makes it: from the state 10 ms along the cold plan
//!    through the waypoints still ahead, started from the plan's velocities and segments
//!    ([`optimize_velocities_near_cancellable`]).
//!
//! Every planning is timed on its own with `Instant`; the table gives the median and the worst of
//! `RUNS` (after as many warm-up runs), the warm/cold ratio of the medians, and each plan's stop reason
//! and total (the warm total against the cold plan's remaining time: the same optimum, Bellman).
//! Python adds its input checks, verification and objects to these (docs/benchmarks.md).
//!
//! `cargo bench -p tofly-core --bench waypoints`; under `cargo test --benches` each is planned a few
//! times only.

use std::hint::black_box;
use std::sync::atomic::AtomicBool;
use std::time::Instant;
use tofly_core::waypoints::optimize_velocities_near_cancellable;
use tofly_core::{optimize_velocities_from_cheap_starts, OptimizerSettings, Vec3, WaypointProblem};

/// The tracks' waypoints, start and end included (the yaml files' values).
const TRACKS: &[(&str, &[[f64; 3]])] = &[
    (
        "race",
        &[
            [-5.0, 4.5, 1.2],
            [-0.9, -1.27, 3.48],
            [9.09, 6.26, 1.08],
            [9.27, -3.46, 1.17],
            [-4.0, -6.25, 3.4],
            [-4.48, -5.94, 1.05],
            [4.45, -0.8, 1.09],
            [-2.65, 6.51, 1.3],
            [-0.9, -1.27, 3.48],
            [9.09, 6.26, 1.08],
            [9.27, -3.46, 1.17],
            [-4.0, -6.25, 3.4],
            [-4.48, -5.94, 1.05],
            [4.45, -0.8, 1.09],
            [-2.65, 6.51, 1.3],
            [-0.9, -1.27, 3.48],
            [9.09, 6.26, 1.08],
            [9.27, -3.46, 1.17],
            [-2.5, -6.0, 4.0],
        ],
    ),
    (
        "slalom",
        &[
            [0.0, 0.0, 0.0],
            [4.0, 4.0, 0.0],
            [-4.0, 8.0, 0.0],
            [4.0, 12.0, 0.0],
            [-4.0, 16.0, 0.0],
            [4.0, 20.0, 0.0],
            [0.0, 26.0, 4.0],
            [-4.0, 20.0, 0.0],
            [4.0, 16.0, 0.0],
            [-4.0, 12.0, 0.0],
            [4.0, 8.0, 0.0],
            [-4.0, 4.0, 0.0],
            [0.0, 0.0, 0.0],
        ],
    ),
    (
        "eight",
        &[
            [0.0, 0.0, 0.0],
            [15.0, -15.0, 0.0],
            [20.0, 0.0, 0.0],
            [15.0, 15.0, 0.0],
            [0.0, 0.0, 0.0],
            [-15.0, -15.0, 0.0],
            [-20.0, 0.0, 0.0],
            [-15.0, 15.0, 0.0],
            [0.0, 0.0, 0.0],
        ],
    ),
    (
        "cuboid",
        &[
            [0.0, 0.0, 0.0],
            [0.0, 10.0, 0.0],
            [0.0, 10.0, 5.0],
            [10.0, 0.0, 5.0],
            [0.0, 0.0, 0.0],
            [5.0, 5.0, 2.5],
        ],
    ),
    (
        "hypotrochoid",
        &[
            [0.0, 0.0, 0.0],
            [-8.91373940939495, -12.064213598133927, 0.0],
            [-16.989356881873896, -12.343490298141937, 0.0],
            [-14.228245917414611, -4.749422924269266, 0.0],
            [0.12019983214080998, 14.999518392280258, 0.0],
            [6.489356881873895, 19.972186842198226, 0.0],
            [8.719251995549119, 12.205516975454705, 0.0],
            [8.719251995549119, -12.205516975454705, 0.0],
            [6.489356881873898, -19.972186842198226, 0.0],
            [0.12019983214080998, -14.999518392280258, 0.0],
            [-14.228245917414611, 4.749422924269266, 0.0],
            [-16.989356881873896, 12.343490298141933, 0.0],
            [-8.91373940939495, 12.064213598133927, 0.0],
            [14.302533499119654, 4.520789257039099, 0.0],
            [21.0, 0.0, 0.0],
            [14.302533499119654, -4.520789257039099, 0.0],
            [-8.91373940939495, -12.064213598133927, 0.0],
            [-16.989356881873896, -12.343490298141937, 0.0],
            [-14.228245917414611, -4.749422924269266, 0.0],
            [0.12019983214080998, 14.999518392280258, 0.0],
            [6.489356881873895, 19.972186842198226, 0.0],
            [8.719251995549119, 12.205516975454705, 0.0],
        ],
    ),
];

/// When to replan from, along the cold plan (s): a 100 Hz loop's step.
const REPLAN_AT: f64 = 0.01;

fn problem(waypoints: Vec<Vec3>, start_velocity: Vec3) -> WaypointProblem {
    let n = waypoints.len();
    WaypointProblem {
        waypoints,
        start_velocity,
        end_velocity: Vec3::zeros(),
        accel_max: 34.32,
        gravity: Vec3::new(0.0, 0.0, -9.8066),
        speed_caps: vec![f64::INFINITY; n],
    }
}

/// Median and worst of `runs` timings of `f` (µs), after `runs` warm-up calls.
fn latency<R>(runs: usize, mut f: impl FnMut() -> R) -> (f64, f64) {
    for _ in 0..runs {
        black_box(f());
    }
    let mut us: Vec<f64> = (0..runs)
        .map(|_| {
            let t0 = Instant::now();
            black_box(f());
            t0.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    us.sort_by(f64::total_cmp);
    (us[us.len() / 2], us[us.len() - 1])
}

fn main() {
    // `cargo test --benches` passes no `--bench`: a quick pass only.
    let runs = if std::env::args().any(|a| a == "--bench") {
        2000
    } else {
        3
    };
    let settings = OptimizerSettings::default();
    println!("{runs} plannings each (µs): median / worst");
    println!(
        "| track | waypoints | cold | warm | warm / cold | cold stop | total (s) | warm − rest (s) |"
    );
    println!("|---|---:|---:|---:|---:|---|---:|---:|");
    for &(name, points) in TRACKS {
        let wp: Vec<Vec3> = points.iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect();
        let cold_problem = problem(wp.clone(), Vec3::zeros());
        let plan = optimize_velocities_from_cheap_starts(&cold_problem, &settings)
            .expect("the pmm tracks plan");
        let total: f64 = plan.segments.iter().map(|s| s.duration()).sum();
        let cold = latency(runs, || {
            optimize_velocities_from_cheap_starts(&cold_problem, &settings)
        });
        // The state 10 ms along the first segment, and the waypoints still ahead.
        let now = plan.segments[0].sample(REPLAN_AT);
        let mut ahead = vec![now.position];
        ahead.extend_from_slice(&wp[1..]);
        let warm_problem = problem(ahead, now.velocity);
        let mut init = plan.velocities.clone();
        init[0] = now.velocity;
        let never = AtomicBool::new(false);
        let replan = || {
            optimize_velocities_near_cancellable(
                &warm_problem,
                &init,
                Some(&plan.segments),
                &settings,
                &never,
            )
        };
        let warm_plan = replan().expect("not cancelled").expect("the replan plans");
        let warm_total: f64 = warm_plan.segments.iter().map(|s| s.duration()).sum();
        let warm = latency(runs, replan);
        println!(
            "| {name} | {} | {:.1} / {:.0} | {:.1} / {:.0} | {:.3} | {:?} | {total:.6} | {:.1e} |",
            wp.len(),
            cold.0,
            cold.1,
            warm.0,
            warm.1,
            warm.0 / cold.0,
            plan.stop,
            warm_total - (total - REPLAN_AT),
        );
    }
}
