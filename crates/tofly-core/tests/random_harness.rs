//! Seeded random harness: every returned segment is checked against an
//! independent adaptive integration of `ṙ = v`, `v̇ = u(t) + g`.
//!
//! * `TOFLY_HARNESS_CASES` (default 10 000) sets the number of cases;
//! * `TOFLY_HARNESS_SEED` (decimal or `0x…`) sets the seed;
//! * `TOFLY_HARNESS_SHOW` (default 8) caps the failures printed per regime.
//!
//! Case `i` is drawn from its own generator seeded by `mix(seed, i)`, so the
//! cases do not depend on the number of threads, and a failure prints the exact
//! `Problem` (`{:?}` of `f64` round-trips) to paste into a regression test.

use std::fmt;
use std::time::Instant;
use tofly_core::{steer, steer_many, Error, Problem, Segment, Vec3};

mod common;
use common::{
    assert_no_failures, random_problem, scales, within, Integrator, Rng, State, AGILE_G,
    PAPER_ACCEL, PAPER_G,
};

/// Seed of case `i`: one splitmix64 step of `seed ^ golden·i`.
fn case_seed(seed: u64, i: u64) -> u64 {
    Rng::new(seed ^ i.wrapping_mul(0xD1B5_4A32_D192_ED03)).next_u64()
}

fn env_u64(name: &str, default: u64) -> u64 {
    match std::env::var(name) {
        Ok(s) => {
            let s = s.trim().replace('_', "");
            let parsed = match s.strip_prefix("0x") {
                Some(hex) => u64::from_str_radix(hex, 16),
                None => s.parse(),
            };
            parsed.unwrap_or_else(|_| panic!("{name}={s:?} is not an unsigned integer"))
        }
        Err(_) => default,
    }
}

// ---------------------------------------------------------------------------
// Regimes.
// ---------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Regime {
    /// The paper's drone: accel_max 10.5 m/s², g = 9.8 m/s² down (thrust/weight ≈ 1.07).
    PaperDrone,
    /// Agile racer: accel_max = 3 g.
    Agile,
    /// No gravity, accel_max from 0.5 to 50 m/s².
    ZeroGravity,
    /// Hover to hover: v₀ = v_f = 0.
    HoverToHover,
    /// Positions differ only along g; velocities along g or zero.
    Vertical,
    /// Exact zeros: zeroed components, start == goal, v_f = v₀, r_f = r₀.
    ExactZeros,
    /// Gravity of random direction, |g| up to 0.98 accel_max.
    RandomGravity,
    /// Vertical, then every vector nudged off the line by 1e-12 to 1e-3 of its size.
    NearVertical,
    /// Any of the above with positions ×s, velocities ×√s, s from 1e-3 to 1e3.
    Scaled,
}

const REGIMES: [Regime; 9] = [
    Regime::PaperDrone,
    Regime::Agile,
    Regime::ZeroGravity,
    Regime::HoverToHover,
    Regime::Vertical,
    Regime::ExactZeros,
    Regime::RandomGravity,
    Regime::NearVertical,
    Regime::Scaled,
];

/// The thrust/gravity pair of a random "physical" regime.
fn draw_vehicle(rng: &mut Rng) -> (f64, Vec3) {
    match rng.below(4) {
        0 => (PAPER_ACCEL, Vec3::new(0.0, 0.0, -PAPER_G)),
        1 => (3.0 * AGILE_G, Vec3::new(0.0, 0.0, -AGILE_G)),
        2 => (rng.log_uniform(-0.3, 1.7), Vec3::zeros()),
        _ => {
            let a = rng.log_uniform(-0.3, 1.7);
            (a, rng.unit() * (a * rng.range(0.0, 0.98)))
        }
    }
}

fn draw(regime: Regime, rng: &mut Rng) -> Problem {
    match regime {
        Regime::PaperDrone => {
            let mut p = random_problem(rng, PAPER_ACCEL, Vec3::new(0.0, 0.0, -PAPER_G), 10.0, 5.0);
            p.start_position.z = rng.range(0.0, 10.0);
            p.end_position.z = rng.range(0.0, 10.0);
            p
        }
        Regime::Agile => random_problem(
            rng,
            3.0 * AGILE_G,
            Vec3::new(0.0, 0.0, -AGILE_G),
            20.0,
            15.0,
        ),
        Regime::ZeroGravity => {
            let a = rng.log_uniform(-0.3, 1.7);
            random_problem(rng, a, Vec3::zeros(), 10.0, 10.0)
        }
        Regime::HoverToHover => {
            let (a, g) = draw_vehicle(rng);
            let mut p = random_problem(rng, a, g, 15.0, 0.0);
            p.start_velocity = Vec3::zeros();
            p.end_velocity = Vec3::zeros();
            p
        }
        Regime::Vertical => {
            let (a, mut g) = draw_vehicle(rng);
            if g == Vec3::zeros() {
                // "Vertical" needs a direction; use a random one for the zero-g draw.
                g = rng.unit() * (a * rng.range(0.0, 0.9));
            }
            let e = g.normalize();
            let r0 = rng.cube(10.0);
            let along = |rng: &mut Rng| {
                if rng.chance(1.0 / 3.0) {
                    Vec3::zeros()
                } else {
                    e * rng.range(-10.0, 10.0)
                }
            };
            let (v0, vf) = (along(rng), along(rng));
            Problem {
                start_position: r0,
                start_velocity: v0,
                end_position: r0 + e * rng.range(-20.0, 20.0),
                end_velocity: vf,
                accel_max: a,
                gravity: g,
            }
        }
        Regime::ExactZeros => {
            let (a, g) = draw_vehicle(rng);
            let mut p = random_problem(rng, a, g, 10.0, 8.0);
            match rng.below(4) {
                0 => {
                    // Components exactly zero, independently with probability 1/2.
                    for v in [
                        &mut p.start_position,
                        &mut p.start_velocity,
                        &mut p.end_position,
                        &mut p.end_velocity,
                    ] {
                        for k in 0..3 {
                            if rng.chance(0.5) {
                                v[k] = 0.0;
                            }
                        }
                    }
                }
                1 => {
                    // Start == goal: T = 0.
                    p.end_position = p.start_position;
                    p.end_velocity = p.start_velocity;
                }
                2 => p.end_velocity = p.start_velocity,
                _ => p.end_position = p.start_position,
            }
            p
        }
        Regime::RandomGravity => {
            let a = rng.log_uniform(-0.3, 1.7);
            let g = rng.unit() * (a * rng.range(0.0, 0.98));
            random_problem(rng, a, g, 10.0, 8.0)
        }
        Regime::NearVertical => {
            let mut p = draw(Regime::Vertical, rng);
            let eps = rng.log_uniform(-12.0, -3.0);
            let size = (p.end_position - p.start_position).norm();
            p.end_position += rng.unit() * (eps * size);
            for v in [&mut p.start_velocity, &mut p.end_velocity] {
                let n = v.norm();
                *v += rng.unit() * (eps * n);
            }
            if rng.chance(0.5) {
                let n = p.gravity.norm();
                p.gravity += rng.unit() * (eps * n);
            }
            p
        }
        Regime::Scaled => {
            let base = REGIMES[rng.below(REGIMES.len() - 1)];
            let mut p = draw(base, rng);
            let s = rng.log_uniform(-3.0, 3.0);
            let sv = s.sqrt();
            p.start_position *= s;
            p.end_position *= s;
            p.start_velocity *= sv;
            p.end_velocity *= sv;
            p
        }
    }
}

// ---------------------------------------------------------------------------
// The check of one case.
// ---------------------------------------------------------------------------

/// Tolerances of the check (see `check_segment`).
const END_TOL: f64 = 1e-7;
const THRUST_TOL: f64 = 1e-12;
const HAMILTONIAN_TOL: f64 = 1e-9;
/// Per-step integrator tolerance relative to the scales; the global error is
/// at most about (number of steps) × this, a few hundred times below END_TOL.
const STEP_TOL: f64 = 1e-12;
/// Checkpoints where the integrated state is compared with `Segment::sample`
/// and the Hamiltonian is evaluated.
const CHECKPOINTS: usize = 16;

#[derive(Debug, Default, Clone, Copy)]
struct Measures {
    /// Integrated end state vs the goal, relative to the scales.
    end: f64,
    /// Integrated state vs `sample(t)` at the checkpoints, relative.
    path: f64,
    /// Closed-form `sample(T)` vs the goal, relative.
    closed_end: f64,
    thrust: f64,
    hamiltonian: f64,
    steps: usize,
    evals: usize,
}

impl Measures {
    /// Raises every measure of `self` to at least that of `o`.
    fn worst_with(&mut self, o: &Measures) {
        self.end = self.end.max(o.end);
        self.path = self.path.max(o.path);
        self.closed_end = self.closed_end.max(o.closed_end);
        self.thrust = self.thrust.max(o.thrust);
        self.hamiltonian = self.hamiltonian.max(o.hamiltonian);
        self.steps = self.steps.max(o.steps);
        self.evals = self.evals.max(o.evals);
    }
}

/// Checks one solved segment; `Err` carries a description of what failed.
fn check_segment(p: &Problem, seg: &Segment) -> Result<Measures, String> {
    check_segment_with(p, seg, HAMILTONIAN_TOL)
}

/// [`check_segment`] with the tolerance on `|H|` given.
fn check_segment_with(
    p: &Problem,
    seg: &Segment,
    hamiltonian_tol: f64,
) -> Result<Measures, String> {
    let t_end = seg.duration();
    if !t_end.is_finite() || t_end < 0.0 {
        return Err(format!(
            "duration {t_end} is not a finite non-negative number"
        ));
    }
    let start_is_goal = p.start_position == p.end_position && p.start_velocity == p.end_velocity;
    if t_end == 0.0 || start_is_goal {
        // Only the trivial problem has T = 0, and it must have exactly T = 0.
        let s = seg.sample(0.0);
        return if start_is_goal
            && t_end == 0.0
            && s.position == p.start_position
            && s.velocity == p.start_velocity
        {
            Ok(Measures::default())
        } else {
            Err(format!(
                "start == goal is {start_is_goal} but T = {t_end}; sample(0) = {s:?}"
            ))
        };
    }
    let (pos_scale, vel_scale) = scales(p, t_end);
    let mut ig = Integrator::new(seg, STEP_TOL, pos_scale, vel_scale, t_end / 32.0);
    let mut m = Measures::default();
    let mut y = State {
        dr: Vec3::zeros(),
        v: p.start_velocity,
    };
    let mut t = 0.0;
    for k in 0..=CHECKPOINTS {
        let tk = t_end * k as f64 / CHECKPOINTS as f64;
        if k > 0 {
            ig.advance(&mut y, t, tk)?;
            t = tk;
        }
        let s = seg.sample(tk);
        let err = ((s.position - p.start_position - y.dr).norm() / pos_scale)
            .max((s.velocity - y.v).norm() / vel_scale);
        m.path = m.path.max(err);
        // H = 1 + p·v + q·(u + g) sums terms of order one (each is a rate of
        // T* per unit of the state, times the state's rate); 1e-9 absolute on
        // that sum, relative to the size of its terms.
        let (pc, qc) = seg.costates(tk);
        let size = 1.0 + pc.dot(&s.velocity).abs() + qc.dot(&s.acceleration).abs();
        let h = seg.hamiltonian(tk);
        m.hamiltonian = m.hamiltonian.max(if h.is_nan() {
            f64::INFINITY
        } else {
            h.abs() / size
        });
    }
    let e = seg.sample(t_end);
    m.closed_end = ((e.position - p.end_position).norm() / pos_scale)
        .max((e.velocity - p.end_velocity).norm() / vel_scale);
    m.end = ((p.start_position + y.dr - p.end_position).norm() / pos_scale)
        .max((y.v - p.end_velocity).norm() / vel_scale);
    m.thrust = ig.worst_thrust;
    m.steps = ig.steps;
    m.evals = ig.evals;
    // (measure, tolerance, what it measures, unit): each one out of tolerance
    // (or NaN) is reported, in this order.
    let checks = [
        (
            m.end,
            END_TOL,
            "integrated end state misses the goal by",
            " (relative)",
        ),
        (
            m.path,
            END_TOL,
            "integration and sample() differ by",
            " (relative)",
        ),
        (
            m.closed_end,
            END_TOL,
            "sample(T) misses the goal by",
            " (relative)",
        ),
        (
            m.thrust,
            THRUST_TOL,
            "|thrust| deviates from accel_max by",
            " (relative)",
        ),
        (m.hamiltonian, hamiltonian_tol, "|H| reaches", ""),
    ];
    let bad: Vec<String> = checks
        .iter()
        .filter(|&&(x, tol, _, _)| !within(x, tol))
        .map(|(x, _, what, unit)| format!("{what} {x:e}{unit}"))
        .collect();
    if bad.is_empty() {
        Ok(m)
    } else {
        Err(format!("T = {t_end}: {}", bad.join("; ")))
    }
}

// ---------------------------------------------------------------------------
// The run.
// ---------------------------------------------------------------------------

#[derive(Default, Clone)]
struct Tally {
    cases: usize,
    trivial: usize,
    worst: Measures,
    steps_total: usize,
    evals_total: usize,
    max_duration: f64,
    min_duration: f64,
}

impl Tally {
    fn add(&mut self, m: &Measures, duration: f64) {
        self.cases += 1;
        if duration == 0.0 {
            self.trivial += 1;
        }
        self.worst.worst_with(m);
        self.steps_total += m.steps;
        self.evals_total += m.evals;
        self.max_duration = self.max_duration.max(duration);
        if self.cases == 1 || duration < self.min_duration {
            self.min_duration = duration;
        }
    }

    fn merge(&mut self, o: &Tally) {
        self.cases += o.cases;
        self.trivial += o.trivial;
        self.worst.worst_with(&o.worst);
        self.steps_total += o.steps_total;
        self.evals_total += o.evals_total;
        self.max_duration = self.max_duration.max(o.max_duration);
        if o.cases > 0 && (self.cases == o.cases || o.min_duration < self.min_duration) {
            self.min_duration = o.min_duration;
        }
    }
}

struct Failure {
    index: u64,
    regime: Regime,
    problem: Problem,
    what: String,
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "case {} ({:?}): {}\n    {:?}",
            self.index, self.regime, self.what, self.problem
        )
    }
}

fn regime_of(i: u64) -> Regime {
    REGIMES[(i % REGIMES.len() as u64) as usize]
}

fn problem_of(seed: u64, i: u64) -> Problem {
    draw(regime_of(i), &mut Rng::new(case_seed(seed, i)))
}

fn run_case(seed: u64, i: u64) -> (Regime, Problem, Result<(Measures, f64), String>) {
    let regime = regime_of(i);
    let p = problem_of(seed, i);
    let outcome = match steer(&p) {
        Ok(seg) => check_segment(&p, &seg).map(|m| (m, seg.duration())),
        Err(e) => Err(format!("steer returned Err: {e:?}")),
    };
    (regime, p, outcome)
}

#[test]
fn random_problems_match_independent_integration() {
    let cases = env_u64("TOFLY_HARNESS_CASES", 10_000);
    let seed = env_u64("TOFLY_HARNESS_SEED", 0x70F1_7E57);
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get()) as u64;
    let started = Instant::now();
    let results: Vec<(Vec<Tally>, Vec<Failure>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|k| {
                scope.spawn(move || {
                    let mut tallies = vec![Tally::default(); REGIMES.len()];
                    let mut failures = Vec::new();
                    let mut i = k;
                    while i < cases {
                        let (regime, problem, outcome) = run_case(seed, i);
                        let r = (i % REGIMES.len() as u64) as usize;
                        match outcome {
                            Ok((m, duration)) => tallies[r].add(&m, duration),
                            Err(what) => failures.push(Failure {
                                index: i,
                                regime,
                                problem,
                                what,
                            }),
                        }
                        i += threads;
                    }
                    (tallies, failures)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let elapsed = started.elapsed();

    let mut tallies = vec![Tally::default(); REGIMES.len()];
    let mut failures = Vec::new();
    for (t, f) in results {
        for (a, b) in tallies.iter_mut().zip(&t) {
            a.merge(b);
        }
        failures.extend(f);
    }
    failures.sort_by_key(|f| f.index);

    println!(
        "random harness: {cases} cases, seed {seed:#x}, {threads} threads, {:.2} s",
        elapsed.as_secs_f64()
    );
    println!(
        "{:<14} {:>6} {:>5} {:>5} {:>9} {:>9} {:>9} {:>9} {:>9} {:>6} {:>6} {:>9} {:>9}",
        "regime",
        "ok",
        "fail",
        "T=0",
        "end",
        "path",
        "sample(T)",
        "|u|",
        "H",
        "steps",
        "max",
        "T min",
        "T max"
    );
    for (r, (regime, t)) in REGIMES.iter().zip(&tallies).enumerate() {
        let w = &t.worst;
        let nontrivial = (t.cases - t.trivial).max(1);
        let failed = failures.iter().filter(|f| f.regime == REGIMES[r]).count();
        println!(
            "{:<14} {:>6} {:>5} {:>5} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>6.0} {:>6} {:>9.3e} {:>9.3e}",
            format!("{regime:?}"),
            t.cases,
            failed,
            t.trivial,
            w.end,
            w.path,
            w.closed_end,
            w.thrust,
            w.hamiltonian,
            t.steps_total as f64 / nontrivial as f64,
            w.steps,
            t.min_duration,
            t.max_duration
        );
    }
    println!(
        "(worst relative errors over the passing cases; steps = mean and max accepted DP5 steps)"
    );
    // At most TOFLY_HARNESS_SHOW (default 8) failures of each regime, with the exact problem.
    let shown = env_u64("TOFLY_HARNESS_SHOW", 8) as usize;
    for regime in REGIMES {
        for f in failures.iter().filter(|f| f.regime == regime).take(shown) {
            println!("FAIL {f}");
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {cases} cases failed (seed {seed:#x}); first: {}",
        failures.len(),
        failures[0]
    );
}

#[test]
fn steer_many_matches_steer_one_by_one() {
    let seed = env_u64("TOFLY_HARNESS_SEED", 0x70F1_7E57) ^ 0xBA7C;
    let problems: Vec<Problem> = (0..2000).map(|i| problem_of(seed, i)).collect();
    let batch = steer_many(&problems);
    assert_eq!(batch.len(), problems.len());
    for (p, b) in problems.iter().zip(&batch) {
        assert_eq!(&steer(p), b, "{p:?}");
    }
}

// ---------------------------------------------------------------------------
// Infeasible and invalid input.
// ---------------------------------------------------------------------------

fn rest_to_rest(goal: Vec3, accel_max: f64, gravity: Vec3) -> Problem {
    Problem {
        start_position: Vec3::zeros(),
        start_velocity: Vec3::zeros(),
        end_position: goal,
        end_velocity: Vec3::zeros(),
        accel_max,
        gravity,
    }
}

fn expect_infeasible(p: &Problem) -> Result<(), String> {
    match std::panic::catch_unwind(|| steer(p)) {
        Ok(Err(Error::Infeasible(_))) => Ok(()),
        Ok(other) => Err(format!(
            "expected Err(Infeasible), got {other:?}\n    {p:?}"
        )),
        Err(_) => Err(format!("steer panicked\n    {p:?}")),
    }
}

#[test]
fn weak_thrust_is_infeasible() {
    let down = Vec3::new(0.0, 0.0, -AGILE_G);
    let mut failures = Vec::new();
    let mut record = |r: Result<(), String>| {
        if let Err(e) = r {
            failures.push(e);
        }
    };
    // Hand-picked: with accel_max < |g| the velocity along g strictly
    // increases ((v·ĝ)' = u·ĝ + |g| ≥ |g| − accel_max > 0), so a rest-to-rest
    // move anywhere is impossible; with accel_max = |g| the same holds for
    // any goal that needs the drone to rise or move sideways.
    for goal in [
        Vec3::new(0.0, 0.0, 10.0),
        Vec3::new(0.0, 0.0, -10.0),
        Vec3::new(5.0, 0.0, 0.0),
        Vec3::new(3.0, -4.0, 2.0),
    ] {
        for a in [5.0, 9.0, 9.8] {
            record(expect_infeasible(&rest_to_rest(goal, a, down)));
        }
    }
    record(expect_infeasible(&rest_to_rest(
        Vec3::new(0.0, 0.0, 10.0),
        AGILE_G,
        down,
    )));
    record(expect_infeasible(&rest_to_rest(
        Vec3::new(1.0, 2.0, 0.0),
        AGILE_G,
        down,
    )));

    // Random provably infeasible cases: accel_max < |g| and (v_f − v₀)·ĝ ≤ 0
    // (the velocity along g must grow strictly), start ≠ goal.
    let mut rng = Rng::new(env_u64("TOFLY_HARNESS_SEED", 0x70F1_7E57) ^ 0x1AFE);
    for _ in 0..2000 {
        let gn = rng.log_uniform(-1.0, 1.5);
        let e = rng.unit();
        let a = gn * rng.range(0.01, 0.999);
        let mut p = random_problem(&mut rng, a, e * gn, 10.0, 8.0);
        let dv = (p.end_velocity - p.start_velocity).dot(&e);
        if dv > 0.0 {
            // Reflect the change of velocity along g.
            p.end_velocity -= e * (2.0 * dv);
        }
        if rng.chance(0.25) {
            p.end_velocity = p.start_velocity;
        }
        record(expect_infeasible(&p));
    }
    assert_no_failures(&failures, 20, "infeasible cases misreported");
}

#[test]
fn weak_thrust_feasible_or_infeasible_never_fails() {
    // accel_max ≤ |g| with arbitrary data: feasibility is not known in advance,
    // but the answer must be Ok (then verified like the harness) or Infeasible.
    let mut rng = Rng::new(env_u64("TOFLY_HARNESS_SEED", 0x70F1_7E57) ^ 0x3EA4);
    let (mut ok, mut infeasible) = (0, 0);
    let mut failures = Vec::new();
    for _ in 0..2000 {
        let gn = rng.log_uniform(-1.0, 1.5);
        let g = rng.unit() * gn;
        let a = gn * rng.range(0.3, 1.0);
        let mut p = random_problem(&mut rng, a, g, 10.0, 8.0);
        if rng.chance(0.5) {
            // Start moving against gravity, so that some goals are reachable.
            p.start_velocity -= g.normalize() * rng.range(0.0, 15.0);
        }
        match std::panic::catch_unwind(|| steer(&p)) {
            Ok(Ok(seg)) => match check_segment(&p, &seg) {
                Ok(_) => ok += 1,
                Err(e) => failures.push(format!("{e}\n    {p:?}")),
            },
            Ok(Err(Error::Infeasible(_))) => infeasible += 1,
            Ok(Err(e)) => failures.push(format!("{e:?}\n    {p:?}")),
            Err(_) => failures.push(format!("panic\n    {p:?}")),
        }
    }
    println!(
        "weak thrust: {ok} solved and verified, {infeasible} infeasible, {} failures",
        failures.len()
    );
    assert_no_failures(&failures, 20, "weak-thrust cases failed");
}

/// A fixed, feasible problem for the paper's drone: the valid base that
/// `invalid_input_is_rejected` spoils and `extreme_magnitudes` rescales.
fn paper_drone_problem() -> Problem {
    Problem {
        start_position: Vec3::new(1.0, 2.0, 3.0),
        start_velocity: Vec3::new(0.5, -0.5, 0.0),
        end_position: Vec3::new(-4.0, 0.0, 6.0),
        end_velocity: Vec3::new(0.0, 1.0, -1.0),
        accel_max: PAPER_ACCEL,
        gravity: Vec3::new(0.0, 0.0, -PAPER_G),
    }
}

#[test]
fn invalid_input_is_rejected() {
    let good = paper_drone_problem();
    assert!(steer(&good).is_ok());
    let mut bad = Vec::new();
    for a in [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        -1.0,
        -0.0,
        0.0,
        -f64::MIN_POSITIVE,
    ] {
        bad.push(Problem {
            accel_max: a,
            ..good
        });
    }
    for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for k in 0..3 {
            let mut set = |f: fn(&mut Problem) -> &mut Vec3| {
                let mut p = good;
                f(&mut p)[k] = x;
                bad.push(p);
            };
            set(|p| &mut p.start_position);
            set(|p| &mut p.start_velocity);
            set(|p| &mut p.end_position);
            set(|p| &mut p.end_velocity);
            set(|p| &mut p.gravity);
        }
    }
    // Invalid beats infeasible: NaN with weak thrust is still InvalidInput.
    bad.push(Problem {
        gravity: Vec3::new(0.0, 0.0, f64::NAN),
        accel_max: 1.0,
        ..good
    });
    for p in &bad {
        match std::panic::catch_unwind(|| steer(p)) {
            Ok(Err(Error::InvalidInput(_))) => {}
            other => panic!("expected Err(InvalidInput), got {other:?}\n    {p:?}"),
        }
    }
    let batch = steer_many(&bad);
    assert!(batch
        .iter()
        .all(|r| matches!(r, Err(Error::InvalidInput(_)))));
}

#[test]
fn extreme_magnitudes() {
    // The same problem posed at scales from 1e-300 to 1e300. From 1e-150 to
    // 1e150 every answer must be Ok and pass the full check; beyond that
    // (where squares of the data overflow or underflow) any Err is accepted,
    // but never a panic, nor an Ok with a non-finite duration.
    let base = paper_drone_problem();
    // (problem, must be solved and checked)
    let mut cases = Vec::new();
    for s in [1e-300, 1e-150, 1e-30, 1e30, 1e150, 1e300] {
        let checked = (1e-150..=1e150).contains(&s);
        // Lengths ×s, velocities ×√s: the same flight, time ×√s.
        let mut p = base;
        p.start_position *= s;
        p.end_position *= s;
        p.start_velocity *= s.sqrt();
        p.end_velocity *= s.sqrt();
        cases.push((p, checked));
        // Lengths, velocities and accelerations ×s: time unchanged.
        let mut q = p;
        q.start_velocity = base.start_velocity * s;
        q.end_velocity = base.end_velocity * s;
        q.accel_max = base.accel_max * s;
        q.gravity = base.gravity * s;
        cases.push((q, checked));
        // Only the thrust bound, in zero gravity.
        let r = Problem {
            accel_max: s,
            gravity: Vec3::zeros(),
            ..base
        };
        cases.push((r, checked));
    }
    for p in [
        Problem {
            accel_max: f64::MAX,
            ..base
        },
        Problem {
            accel_max: 5e-324,
            gravity: Vec3::zeros(),
            ..base
        },
        Problem {
            end_position: Vec3::new(f64::MAX, 0.0, 0.0),
            ..base
        },
    ] {
        cases.push((p, false));
    }
    let mut failures = Vec::new();
    let mut summary = Vec::new();
    for (p, checked) in &cases {
        let outcome = std::panic::catch_unwind(|| steer(p));
        summary.push(match &outcome {
            Err(_) => "panic".to_string(),
            Ok(Ok(seg)) => format!("Ok(T = {:e})", seg.duration()),
            Ok(Err(e)) => format!("{e:?}").chars().take(60).collect(),
        });
        match outcome {
            Err(_) => failures.push(format!("panic\n    {p:?}")),
            Ok(Ok(seg)) if !seg.duration().is_finite() => {
                failures.push(format!("Ok with T = {}\n    {p:?}", seg.duration()))
            }
            Ok(Ok(seg)) if *checked => {
                if let Err(e) = check_segment(p, &seg) {
                    failures.push(format!("{e}\n    {p:?}"));
                }
            }
            Ok(Err(e)) if *checked => failures.push(format!("{e:?}\n    {p:?}")),
            _ => {}
        }
    }
    println!("extreme magnitudes:");
    for ((p, checked), s) in cases.iter().zip(&summary) {
        println!(
            "  max|r_f,i| {:8.1e} max|v_f,i| {:8.1e} accel_max {:8.1e} {} -> {s}",
            p.end_position.amax(),
            p.end_velocity.amax(),
            p.accel_max,
            if *checked { "(checked)" } else { "         " }
        );
    }
    assert_no_failures(&failures, usize::MAX, "extreme cases failed");
}

/// Random goals near hover (`accel_max = 9.81 (1 + m)`, `m` = 1e-3 … 1e-9): each solve
/// either passes the independent integration of [`check_segment`] or, only below
/// `PRECISION_MARGIN`, raises `Error::Precision`. Issue 13 found wrong end states (misses
/// of up to 2.3 m at m = 1e-6) returned without an error, and `SolverError` on 0.7–15 %.
#[test]
fn near_hover_random_goals_are_verified_or_refused() {
    let g = Vec3::new(0.0, 0.0, -9.81);
    let mut rng = Rng::new(0x6e68);
    let mut failures = Vec::new();
    let mut counts = Vec::new();
    for k in 3..=9 {
        let margin = 10f64.powi(-k);
        let (mut ok, mut refused) = (0, 0);
        for _ in 0..200 {
            let p = Problem {
                start_position: rng.cube(10.0),
                start_velocity: rng.ball(5.0),
                end_position: rng.cube(10.0),
                end_velocity: rng.ball(5.0),
                accel_max: 9.81 * (1.0 + margin),
                gravity: g,
            };
            // Below PRECISION_MARGIN the costate's normalisation κ = 1/(1 + η·g + ξ·v₀) is a
            // difference of near-equal terms too, so H ≡ 0 holds to 1e-8, not 1e-9.
            let h_tol = if margin < tofly_core::PRECISION_MARGIN {
                1e-8
            } else {
                HAMILTONIAN_TOL
            };
            match steer(&p) {
                Ok(seg) => match check_segment_with(&p, &seg, h_tol) {
                    Ok(_) => ok += 1,
                    Err(e) => failures.push(format!("margin {margin:e}: {e}\n    {p:?}")),
                },
                Err(Error::Precision(_)) if margin < tofly_core::PRECISION_MARGIN => refused += 1,
                Err(e) => failures.push(format!("margin {margin:e}: {e:?}\n    {p:?}")),
            }
        }
        counts.push(format!("{margin:.0e}: {ok} solved, {refused} refused"));
    }
    println!("near hover, random goals: {}", counts.join("; "));
    assert_no_failures(&failures, 10, "near-hover random goals failed");
}

/// Tiny and fast moves (issue 13): a 1e-8 m hover-to-hover move 10 m from the origin (the
/// old tolerance sat below float resolution), a fast drone whose goal is 1e-12 m ahead,
/// behind, beside or above it (the time scale of the data alone misjudged T* by 10⁷).
#[test]
fn tiny_and_fast_moves_are_solved() {
    let g = Vec3::new(0.0, 0.0, -9.81);
    let mut rng = Rng::new(0x7469);
    let mut problems = Vec::new();
    for _ in 0..200 {
        let r = rng.unit() * 10.0;
        problems.push(Problem {
            start_position: r,
            start_velocity: Vec3::zeros(),
            end_position: r + rng.unit() * 1e-8,
            end_velocity: Vec3::zeros(),
            accel_max: PAPER_ACCEL,
            gravity: g,
        });
    }
    let v = Vec3::new(10.0, 0.0, 0.0);
    // The goal 1e-12 m ahead at the same speed: the drone coasts there in 1e-13 s. Within
    // 1e-9 of that (thrusting forward saves ~1e-13 of it); `check_segment`'s scales shrink
    // with T to 3e-12 m, below the resolution of a trajectory that moves at 10 m/s.
    let mut ahead = rest_to_rest(Vec3::new(1e-12, 0.0, 0.0), PAPER_ACCEL, g);
    (ahead.start_velocity, ahead.end_velocity) = (v, v);
    let t = steer(&ahead).map(|s| s.duration());
    assert!(
        t.as_ref().is_ok_and(|t| (t / 1e-13 - 1.0).abs() <= 1e-9),
        "coasting 1e-12 m at 10 m/s: {t:?}"
    );
    for d in [Vec3::x(), -Vec3::x(), Vec3::y(), Vec3::z(), -Vec3::z()] {
        for vf in [v, Vec3::zeros()] {
            if d == Vec3::x() && vf == v {
                continue;
            }
            problems.push(Problem {
                start_position: Vec3::zeros(),
                start_velocity: v,
                end_position: d * 1e-12,
                end_velocity: vf,
                accel_max: PAPER_ACCEL,
                gravity: g,
            });
        }
    }
    let failures: Vec<String> = problems
        .iter()
        .filter_map(|p| match steer(p) {
            Ok(seg) => check_segment(p, &seg)
                .err()
                .map(|e| format!("{e}\n    {p:?}")),
            Err(e) => Some(format!("{e:?}\n    {p:?}")),
        })
        .collect();
    assert_no_failures(&failures, 10, "tiny or fast moves failed");
}

/// Problems whose scales float64 cannot hold (|Δr| = 1e-200 m gave NaN, |v₀| = 1e100 m/s
/// "misses by inf m") are refused as invalid input that names the scales.
#[test]
fn unrepresentable_scales_are_invalid_input() {
    let g = Vec3::new(0.0, 0.0, -9.81);
    let tiny = rest_to_rest(Vec3::new(1e-200, 0.0, 0.0), PAPER_ACCEL, g);
    let mut fast = rest_to_rest(Vec3::zeros(), PAPER_ACCEL, g);
    fast.start_velocity = Vec3::new(1e100, 0.0, 0.0);
    let mut cruise = fast;
    cruise.end_velocity = cruise.start_velocity;
    cruise.end_position = Vec3::new(1.0, 0.0, 0.0);
    for p in [tiny, fast, cruise] {
        match steer(&p) {
            Err(Error::InvalidInput(m)) if m.contains("scales") => {}
            other => {
                panic!("{p:?}: expected an invalid-input error naming the scales, got {other:?}")
            }
        }
    }
}
