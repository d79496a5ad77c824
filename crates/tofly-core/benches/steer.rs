//! Benchmarks of `steer` on seeded random problems.
//!
//! 1. criterion: mean time of one solve, cycling through 1024 problems of the
//!    paper-drone and agile regimes;
//! 2. latency: every one of 100 000 solves per regime timed on its own with
//!    `Instant`, reported as median, p99, p99.9 and worst case (µs);
//! 3. warm latency: the same timing for `steer_with_hint`, hinted with the solution of
//!    the previous cycle of a 100 Hz planning loop (start state 10 ms earlier along the
//!    start velocity, start velocity off by up to 0.05 m/s, same goal);
//! 4. throughput: `steer_many` over all cores, in solves per second, against a
//!    serial loop over the same problems: median, worst and best of 7 passes.
//!
//! `cargo bench -p tofly-core --bench steer` runs everything; under
//! `cargo test --benches` criterion runs each benchmark once and parts 2–4 use
//! 1 000 problems, so that the check stays quick.

use criterion::{Criterion, Throughput};
use std::hint::black_box;
use std::time::{Duration, Instant};
use tofly_core::{steer, steer_many, steer_with_hint, Problem, Vec3};

#[path = "../tests/common/mod.rs"]
mod common;
use common::{Rng, AGILE_G, PAPER_ACCEL, PAPER_G};

/// Uniform in the ball of radius `r` by rejection from the cube (the bench's
/// own draw, unlike `Rng::ball`, so that its problem sets stay as they were).
fn ball(rng: &mut Rng, r: f64) -> Vec3 {
    loop {
        let v = rng.cube(1.0);
        if v.norm_squared() <= 1.0 {
            return v * r;
        }
    }
}

#[derive(Clone, Copy)]
enum Regime {
    /// accel_max 10.5 m/s², g = 9.8 m/s² (thrust/weight 1.07); boxes of ±10 m
    /// (height 0–10 m), speeds up to 5 m/s.
    PaperDrone,
    /// accel_max = 3 g; boxes of ±20 m, speeds up to 15 m/s.
    Agile,
}

impl Regime {
    fn name(self) -> &'static str {
        match self {
            Regime::PaperDrone => "paper_drone",
            Regime::Agile => "agile",
        }
    }

    fn problems(self, n: usize, seed: u64) -> Vec<Problem> {
        let mut rng = Rng::new(seed);
        (0..n)
            .map(|_| match self {
                Regime::PaperDrone => {
                    let mut p = Problem {
                        start_position: rng.cube(10.0),
                        start_velocity: ball(&mut rng, 5.0),
                        end_position: rng.cube(10.0),
                        end_velocity: ball(&mut rng, 5.0),
                        accel_max: PAPER_ACCEL,
                        gravity: Vec3::new(0.0, 0.0, -PAPER_G),
                    };
                    p.start_position.z = rng.range(0.0, 10.0);
                    p.end_position.z = rng.range(0.0, 10.0);
                    p
                }
                Regime::Agile => Problem {
                    start_position: rng.cube(20.0),
                    start_velocity: ball(&mut rng, 15.0),
                    end_position: rng.cube(20.0),
                    end_velocity: ball(&mut rng, 15.0),
                    accel_max: 3.0 * AGILE_G,
                    gravity: Vec3::new(0.0, 0.0, -AGILE_G),
                },
            })
            .collect()
    }
}

const REGIMES: [Regime; 2] = [Regime::PaperDrone, Regime::Agile];
const SEED: u64 = 0xBE7C_4000;

fn criterion_steer(c: &mut Criterion) {
    for regime in REGIMES {
        let problems = regime.problems(1024, SEED);
        let mut group = c.benchmark_group(format!("steer/{}", regime.name()));
        group.throughput(Throughput::Elements(1));
        group.measurement_time(Duration::from_secs(5));
        group.bench_function("one_solve", |b| {
            let mut i = 0;
            b.iter(|| {
                let p = &problems[i & 1023];
                i += 1;
                black_box(steer(black_box(p)))
            })
        });
        group.finish();
    }
}

/// `q`-quantile of sorted data (nearest rank).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let k = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[k - 1]
}

fn latency(regime: Regime, n: usize) {
    let problems = regime.problems(n, SEED ^ 0x1A7E);
    // Warm up caches and the branch predictor on a few solves first.
    for p in problems.iter().take(1000) {
        black_box(steer(black_box(p)).ok());
    }
    let mut micros = Vec::with_capacity(n);
    let mut failed = 0usize;
    let mut worst = (0.0, 0usize);
    let mut iterations = 0usize;
    for (i, p) in problems.iter().enumerate() {
        let start = Instant::now();
        let result = steer(black_box(p));
        let us = start.elapsed().as_secs_f64() * 1e6;
        match &result {
            Ok(seg) => iterations += seg.iterations(),
            Err(_) => failed += 1,
        }
        black_box(result.ok());
        if us > worst.0 {
            worst = (us, i);
        }
        micros.push(us);
    }
    let mean = micros.iter().sum::<f64>() / n as f64;
    micros.sort_by(f64::total_cmp);
    println!(
        "latency {:<12} n = {n:>6}: median {:7.2} µs, p99 {:7.2} µs, p99.9 {:7.2} µs, worst {:8.2} µs, \
         mean {:6.2} µs; mean outer iterations {:.2}; {failed} errors",
        regime.name(),
        quantile(&micros, 0.5),
        quantile(&micros, 0.99),
        quantile(&micros, 0.999),
        micros[n - 1],
        mean,
        iterations as f64 / (n - failed).max(1) as f64,
    );
    // Re-time the slowest one: a real outlier, or a hiccup of the machine?
    let p = &problems[worst.1];
    let start = Instant::now();
    let again = steer(black_box(p));
    let retimed = start.elapsed().as_secs_f64() * 1e6;
    println!(
        "    slowest (case {}, {:.2} µs, re-timed {retimed:.2} µs, {} iterations): {p:?}",
        worst.1,
        worst.0,
        again.as_ref().map_or(0, |s| s.iterations()),
    );
}

fn throughput(regime: Regime, n: usize, runs: usize) {
    let problems = regime.problems(n, SEED ^ 0x7409);
    // Rates of `runs` passes of each, in solves per second. The first pass of either
    // also pays the page faults of its fresh output; every pass is counted.
    let rate = |solve: &dyn Fn() -> Vec<Result<tofly_core::Segment, tofly_core::Error>>| {
        let mut rates = Vec::with_capacity(runs);
        let mut last = Vec::new();
        for _ in 0..runs {
            let start = Instant::now();
            last = solve();
            rates.push(n as f64 / start.elapsed().as_secs_f64());
        }
        rates.sort_by(f64::total_cmp);
        (rates, last)
    };
    let (serial, serial_out) = rate(&|| problems.iter().map(steer).collect());
    let (batch, batch_out) = rate(&|| steer_many(black_box(&problems)));
    let solved = batch_out.iter().filter(|r| r.is_ok()).count();
    assert_eq!(batch_out, serial_out, "steer_many and steer disagree");
    println!(
        "throughput {:<12} n = {n:>6} × {runs} runs: steer_many on {} threads median {:9.0} \
         solves/s (worst {:9.0}, best {:9.0}); serial median {:9.0} (worst {:9.0}); \
         speed-up of the medians {:.2}; {solved} solved",
        regime.name(),
        rayon::current_num_threads(),
        quantile(&batch, 0.5),
        batch[0],
        batch[runs - 1],
        quantile(&serial, 0.5),
        serial[0],
        quantile(&batch, 0.5) / quantile(&serial, 0.5),
    );
}

fn warm_latency(regime: Regime, n: usize) {
    let problems = regime.problems(n, SEED ^ 0x3A2E);
    let mut rng = Rng::new(SEED ^ 0x5EED);
    // The previous cycle's problem and its solution, outside the timing.
    let hints: Vec<_> = problems
        .iter()
        .map(|p| {
            let mut previous = *p;
            previous.start_position -= p.start_velocity * 0.01;
            previous.start_velocity += ball(&mut rng, 0.05);
            steer(&previous).ok()
        })
        .collect();
    let mut micros = Vec::with_capacity(n);
    let (mut iterations, mut solved) = (0usize, 0usize);
    for (p, hint) in problems.iter().zip(&hints) {
        let Some(hint) = hint else { continue };
        let start = Instant::now();
        let result = steer_with_hint(black_box(p), black_box(hint));
        micros.push(start.elapsed().as_secs_f64() * 1e6);
        if let Ok(seg) = &result {
            iterations += seg.iterations();
            solved += 1;
        }
        black_box(result.ok());
    }
    let m = micros.len();
    let mean = micros.iter().sum::<f64>() / m.max(1) as f64;
    micros.sort_by(f64::total_cmp);
    println!(
        "warm latency {:<12} n = {m:>6}: median {:7.2} µs, p99 {:7.2} µs, mean {:6.2} µs; \
         mean outer iterations {:.2}; {} errors",
        regime.name(),
        quantile(&micros, 0.5),
        quantile(&micros, 0.99),
        mean,
        iterations as f64 / solved.max(1) as f64,
        m - solved,
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let has = |flag: &str| args.iter().any(|a| a == flag);
    // Same rule as criterion: benchmark only under `cargo bench` (`--bench`
    // without `--test`); a listing runs nothing.
    let bench_mode = has("--bench") && !has("--test");
    let mut c = Criterion::default().configure_from_args();
    criterion_steer(&mut c);
    c.final_summary();
    if has("--list") {
        return;
    }
    let n = if bench_mode { 100_000 } else { 1_000 };
    println!();
    for regime in REGIMES {
        latency(regime, n);
    }
    for regime in REGIMES {
        warm_latency(regime, n);
    }
    for regime in REGIMES {
        throughput(regime, n, if bench_mode { 7 } else { 1 });
    }
}
