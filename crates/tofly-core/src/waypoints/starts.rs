//! The cheap starts of the optimiser and the multistart that runs from both at once.
//!
//! Neither guess needs a solve: a cautious one (rest-to-rest speeds, shrunk by the turn)
//! that suits weak drones and dense surveys, and a racing line (turn-radius speeds with
//! forward and backward passes, as in lap-time planners) that suits agile drones on open
//! tracks. Where a flying start cannot stop within the first leg, both take as the first
//! velocity the one the fastest flight to that waypoint arrives with ([`carry_the_start`]).
//! [`from_cheap_starts`] races a Newton run from each.

use super::newton::{total_time, Newton};
use super::{Cancel, Halt, OptimizedPlan, OptimizerSettings, StopReason, WaypointProblem};
use crate::parallel::MIN_PER_TASK;
use crate::{steer, Error, Segment, Vec3};
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

/// A turn within this of a reversal (in `1 + cos θ`, or in the length of the bisector of
/// the unit legs, which is at most two) is a reversal: the drone stops there.
const REVERSAL: f64 = 1e-12;
/// The racing line's thrust left over from gravity is at least this fraction of
/// `accel_max²` under the square root (a tenth of `accel_max`), so that a drone which can
/// barely hover still gets a moving guess.
const MIN_SPARE_THRUST: f64 = 0.01;

/// A cautious start: each interior velocity along the bisector of the neighbouring legs,
/// with the speed of a rest-to-rest move over the shorter leg, shrunk by the turn (zero for
/// a reversal), and clipped to the cap.
pub(super) fn cautious_start(p: &WaypointProblem) -> Vec<Vec3> {
    let n = p.waypoints.len();
    let mut v = vec![Vec3::zeros(); n];
    v[0] = p.start_velocity;
    v[n - 1] = p.end_velocity;
    for (i, vi) in v.iter_mut().enumerate().take(n.saturating_sub(1)).skip(1) {
        let a = p.waypoints[i] - p.waypoints[i - 1];
        let b = p.waypoints[i + 1] - p.waypoints[i];
        let (la, lb) = (a.norm(), b.norm());
        let dir = a / la + b / lb;
        let cos_turn = (a.dot(&b) / (la * lb)).clamp(-1.0, 1.0);
        let speed = 0.5 * (p.accel_max * la.min(lb)).sqrt() * 0.5 * (1.0 + cos_turn);
        let d = dir.norm();
        *vi = if d > REVERSAL {
            dir * (speed.min(p.speed_caps[i]) / d)
        } else {
            Vec3::zeros()
        };
    }
    carry_the_start(p, &mut v);
    v
}

/// A racing-line guess: each interior velocity along the bisector of the legs, with the
/// speed at which the thrust left over from gravity, `a_e = √(accel_max² − ‖g‖²)`, holds a
/// circle that turns by the waypoint's angle within its shorter leg, limited by what `a_e`
/// can gain or lose over the legs from the neighbouring speeds (a forward and a backward
/// pass, as in lap-time planners), and by the caps.
pub(super) fn racing_line_start(p: &WaypointProblem) -> Vec<Vec3> {
    let n = p.waypoints.len();
    let mut v = vec![Vec3::zeros(); n];
    v[0] = p.start_velocity;
    v[n - 1] = p.end_velocity;
    if n <= 2 {
        return v;
    }
    let am = p.accel_max;
    let a_e = (am * am - p.gravity.norm_squared())
        .max(MIN_SPARE_THRUST * am * am)
        .sqrt();
    let mut speed = vec![0.0; n];
    let mut dir = vec![Vec3::zeros(); n];
    speed[0] = p.start_velocity.norm();
    speed[n - 1] = p.end_velocity.norm();
    for i in 1..n - 1 {
        let a = p.waypoints[i] - p.waypoints[i - 1];
        let b = p.waypoints[i + 1] - p.waypoints[i];
        let (la, lb) = (a.norm(), b.norm());
        let d = a / la + b / lb;
        // The radius of the turn: the circle tangent to both legs within the shorter one,
        // min(|a|, |b|) / (2 sin(θ/2)) for a turn by θ (a U-turn over two corners then gets
        // half the spacing, not the circumradius of a long leg).
        let cos_turn = (a.dot(&b) / (la * lb)).clamp(-1.0, 1.0);
        let sin_half = (0.5 * (1.0 - cos_turn)).sqrt();
        let radius = if cos_turn <= -1.0 + REVERSAL {
            0.0 // a reversal: stop there
        } else if sin_half > 0.0 {
            la.min(lb) / (2.0 * sin_half)
        } else {
            f64::INFINITY
        };
        speed[i] = (a_e * radius).sqrt().min(p.speed_caps[i]);
        dir[i] = if d.norm() > REVERSAL {
            d.normalize()
        } else {
            Vec3::zeros()
        };
    }
    let leg = |i: usize| (p.waypoints[i + 1] - p.waypoints[i]).norm();
    for i in 1..n {
        let reach = (speed[i - 1] * speed[i - 1] + 2.0 * a_e * leg(i - 1)).sqrt();
        speed[i] = speed[i].min(reach);
    }
    for i in (0..n - 1).rev() {
        let reach = (speed[i + 1] * speed[i + 1] + 2.0 * a_e * leg(i)).sqrt();
        speed[i] = speed[i].min(reach);
    }
    for i in 1..n - 1 {
        v[i] = dir[i] * speed[i];
    }
    carry_the_start(p, &mut v);
    v
}

/// A first leg shorter than this many braking distances `‖v₀‖² / (2 a_e)` has its end velocity
/// carried from the start ([`carry_the_start`]). Replans along a plan that brakes into its next
/// waypoint have legs of 1.03–1.14 of it (the plan brakes at less than `a_e`, turning): with 1,
/// 20 of 174 replans along the pmm tracks stopped slower than the rest of the previous plan, with
/// 1.3, 2 or 4 only 1. With no bound (every flying start), 2 of the 600 random plans of
/// `benches/bench_random_plans.py` no longer converged.
const CARRY_LEG: f64 = 2.0;

/// A flying start's first interior velocity: where the first leg is short against the braking
/// distance ([`CARRY_LEG`]), the velocity with which the fastest flight with a free end
/// velocity reaches the first waypoint, clipped to its cap.
///
/// A replan from a state along a previous plan has such a leg. The reachable end velocities
/// that arrive there soon form a thin sliver around `v₀`; elsewhere the segment loops round, and
/// the total time has another valley there. With a bisector and turn-radius speed, both cheap
/// starts began outside the sliver: of 174 replans along the pmm tracks, 62 converged to a
/// slower stationary point than the rest of the previous plan (by up to 89 %); with this
/// velocity 1 (by 2.2 %), and against the previous starts 62 plans are faster and 1 slower
/// (docs/benchmarks.md, "Session 12").
///
/// That fastest flight holds one constant full thrust (the costate's velocity part vanishes at
/// a free end, so the thrust direction is constant), and it arrives at the earliest `t` with
/// `‖d − v₀ t − g t²/2‖ = A t²/2` for the leg `d`: the smallest positive root of a quartic.
/// Both starts then share their first segment (with three waypoints they are the same start):
/// carried in one start only (with a bound of one braking distance), 24 (the cautious) or 65
/// (the racing line) of the 174 replans stopped slower than the rest, against 20 in both.
fn carry_the_start(p: &WaypointProblem, v: &mut [Vec3]) {
    let n = p.waypoints.len();
    let (v0, g, am) = (p.start_velocity, p.gravity, p.accel_max);
    let a_e = (am * am - g.norm_squared())
        .max(MIN_SPARE_THRUST * am * am)
        .sqrt();
    let d = p.waypoints[1] - p.waypoints[0];
    if n < 3 || d.norm() >= CARRY_LEG * v0.norm_squared() / (2.0 * a_e) {
        return;
    }
    // ‖d − v₀ t − g t²/2‖² − A² t⁴/4, lowest power first.
    let quartic = [
        d.dot(&d),
        -2.0 * d.dot(&v0),
        v0.dot(&v0) - d.dot(&g),
        v0.dot(&g),
        0.25 * (g.norm_squared() - am * am),
    ];
    let Some(t) = first_positive_root(&quartic) else {
        return;
    };
    let arrive = v0 + (d - v0 * t) * (2.0 / t);
    if !arrive.iter().all(|x| x.is_finite()) {
        return;
    }
    let cap = p.speed_caps[1];
    v[1] = if arrive.norm() > cap {
        arrive * (cap / arrive.norm())
    } else {
        arrive
    };
}

/// The smallest positive `t` at which the polynomial `c[0] + c[1] t + …` changes sign (a root
/// it only touches is not one), or `None` if there is none, the leading coefficient is zero
/// or the bound below is not finite. The sign changes are isolated by the roots of the
/// derivatives (each polynomial is monotone between consecutive ones), each bisected to rounding
/// (at most 200 halvings of the bound: a root below `bound · 2⁻²⁰⁰` is not resolved). With
/// `accel_max ≤ ‖g‖` the quartic of [`carry_the_start`] need not change sign at all; a start
/// then keeps its own velocity.
fn first_positive_root(c: &[f64]) -> Option<f64> {
    let lead = *c.last()?;
    // Cauchy's bound: every root is below 1 + max |c_i / c_n|.
    let bound = 1.0 + c.iter().map(|x| (x / lead).abs()).fold(0.0, f64::max);
    if !bound.is_finite() {
        return None;
    }
    roots_in(c, 0.0, bound).into_iter().find(|&t| t > 0.0)
}

/// The points of `[lo, hi]` where the polynomial `c` changes sign or is exactly zero, in
/// increasing order.
fn roots_in(c: &[f64], lo: f64, hi: f64) -> Vec<f64> {
    let value = |t: f64| c.iter().rev().fold(0.0, |acc, &x| acc * t + x);
    if c.len() < 2 {
        return Vec::new();
    }
    let derivative: Vec<f64> = c
        .iter()
        .enumerate()
        .skip(1)
        .map(|(k, &x)| k as f64 * x)
        .collect();
    let mut ends = vec![lo];
    ends.extend(roots_in(&derivative, lo, hi));
    ends.push(hi);
    let mut roots = Vec::new();
    for w in ends.windows(2) {
        let (mut a, mut b) = (w[0], w[1]);
        let (fa, fb) = (value(a), value(b));
        if fa == 0.0 {
            roots.push(a);
            continue;
        }
        if fa.signum() == fb.signum() {
            continue;
        }
        for _ in 0..200 {
            let mid = 0.5 * (a + b);
            if mid <= a || mid >= b {
                break;
            }
            if value(mid).signum() == fa.signum() {
                a = mid;
            } else {
                b = mid;
            }
        }
        roots.push(b);
    }
    roots.dedup();
    roots
}

/// The race of [`super::optimize_velocities_from_cheap_starts`] on a validated problem;
/// returns early, with a result to be discarded, once `cancel` is set.
///
/// The cautious run's first step is a polish alone ([`Newton::polishing_first`]). On the pmm
/// tracks it converges there, and the plan takes about half the time of the race without it,
/// with the same totals to 2e-13 (docs/benchmarks.md, "Session 12"). Where it does not (rows
/// climbing steeply for a drone that barely hovers), the racing line often wins. The racing
/// line polishing first instead was slower on four of the five tracks, and both polishing
/// first slower on all five.
///
/// The two runs advance on two threads, each at its own pace, and the result is the one that
/// lockstep rounds would give: the run that converges in fewer Newton steps (the cautious one
/// on a tie; a start that is already stationary converges at step 0, so that the cautious
/// run's first polish never holds up a racing line that is optimal from its start), else the
/// smaller total. So it depends on step counts alone, never on timing.
/// A run stops as soon as it can no longer win: before a step that could only converge after
/// the other run did, or, halted mid-step by the other, once that one converged at a step count
/// its own current step cannot beat.
pub(super) fn from_cheap_starts(
    p: &WaypointProblem,
    settings: &OptimizerSettings,
    cancel: &dyn Cancel,
) -> Result<OptimizedPlan, Error> {
    if p.waypoints.len() > MIN_PER_TASK {
        return lockstep(p, settings, cancel);
    }
    // The cautious run on the calling thread, the racing line on the pool: from outside the
    // pool a `join` would hand both to its workers and wait to be woken, 16 µs of the pmm
    // slalom's 174 µs (docs/benchmarks.md, "Session 13"). Neither run ever waits for the
    // other, so they may also run one after the other (a busy pool, a caller on a worker).
    let race = Arc::new(Shared::new(p, settings));
    let fwd = Forward {
        cancel,
        stop: &race.stop,
    };
    let a = if rayon::current_thread_index().is_none() {
        // Detached: the caller never waits for a worker that the system has set aside where the
        // racing line cannot win ([`Shared::settle_alone`]); it is stopped when the call ends.
        let job = Arc::clone(&race);
        rayon::spawn(move || job.racing_line(&job.stop));
        let a = race.cautious_run(p, settings, &fwd);
        let a = match a.map(|run| race.settle_alone(p, settings, run, &fwd)) {
            Ok(Ok(plan)) => {
                race.stop.store(true, Ordering::Relaxed);
                return Ok(plan);
            }
            Ok(Err(run)) => Ok(*run),
            Err(e) => Err(e),
        };
        race.wait(&fwd);
        a
    } else {
        // On a worker of the pool the scope's end runs the racing line itself if no other
        // worker has taken it.
        rayon::in_place_scope(|s| {
            s.spawn(|_| race.racing_line(&fwd));
            race.cautious_run(p, settings, &fwd)
        })
    };
    race.stop.store(true, Ordering::Relaxed);
    let b = race
        .racing
        .lock()
        .map_err(|_| Error::Solver("the racing line panicked".into()))?
        .take()
        .ok_or_else(|| Error::Solver("the racing line ended without a result".into()))?;
    let (a, b) = match (a, b) {
        (Ok(a), Ok(b)) => (a, b),
        (Ok(run), Err(_)) | (Err(_), Ok(run)) => return Ok(run.finish()),
        (Err(e), Err(_)) => return Err(e),
    };
    let [ca, cb] = race
        .race
        .converged_at
        .each_ref()
        .map(|c| c.load(Ordering::SeqCst));
    let a_wins = if ca != NEVER || cb != NEVER {
        ca <= cb
    } else {
        b.total_time.partial_cmp(&a.total_time) != Some(std::cmp::Ordering::Less)
    };
    Ok(if a_wins { a.finish() } else { b.finish() })
}

/// A caller's `cancel`, passed on to the racing line's `stop` whenever it is found set (the
/// racing line polls `stop` alone, so that it needs nothing of the caller's once detached).
struct Forward<'a> {
    cancel: &'a dyn Cancel,
    stop: &'a AtomicBool,
}

impl Cancel for Forward<'_> {
    fn requested(&self) -> bool {
        let asked = self.cancel.requested();
        if asked {
            self.stop.store(true, Ordering::Relaxed);
        }
        asked
    }
}

/// What the two runs of [`from_cheap_starts`] share (run 0 cautious on the calling thread, run 1
/// the racing line on the pool), owned, so that the racing line may outlive the call.
struct Shared {
    p: WaypointProblem,
    settings: OptimizerSettings,
    race: Race,
    cautious: SharedStart,
    /// Made by whichever thread needs it first (the worker, as it begins the racing line).
    racing_start: OnceLock<SharedStart>,
    /// Set once the caller no longer needs the racing line (or cancels).
    stop: AtomicBool,
    /// The racing line's run, once it ended; `done` is set after.
    racing: Mutex<Option<Result<Newton, Error>>>,
    done: AtomicBool,
}

impl Shared {
    fn new(p: &WaypointProblem, settings: &OptimizerSettings) -> Self {
        Self {
            cautious: SharedStart::new(p, Newton::start_velocities(p, &cautious_start(p))),
            racing_start: OnceLock::new(),
            p: p.clone(),
            settings: *settings,
            race: Race::default(),
            stop: AtomicBool::new(false),
            racing: Mutex::new(None),
            done: AtomicBool::new(false),
        }
    }

    /// The cautious run, from its start ([`SharedStart`]).
    fn cautious_run(
        &self,
        p: &WaypointProblem,
        settings: &OptimizerSettings,
        cancel: &dyn Cancel,
    ) -> Result<Newton, Error> {
        let start = self.cautious.finish(p, Halt::caller(cancel));
        self.race.run(0, p, start, true, settings, cancel)
    }

    /// The racing line's start.
    fn racing_start(&self) -> &SharedStart {
        let p = &self.p;
        self.racing_start
            .get_or_init(|| SharedStart::new(p, Newton::start_velocities(p, &racing_line_start(p))))
    }

    /// The pool's job: help with the cautious start, then the racing line, polling `cancel`
    /// (`stop` when detached; with the caller's own forwarded when scoped, where nothing else
    /// passes it on once the cautious run is over). A panic becomes the racing line's error:
    /// detached, it would abort the process (rayon's pool has no handler) or, with one, leave
    /// the caller waiting.
    fn racing_line(&self, cancel: &dyn Cancel) {
        let p = &self.p;
        let run = std::panic::catch_unwind(AssertUnwindSafe(|| {
            self.cautious.help(p, Halt::caller(cancel));
            let start = self.racing_start().finish(p, self.race.halt(1, cancel));
            self.race.run(1, p, start, false, &self.settings, cancel)
        }))
        .unwrap_or_else(|_| Err(Error::Solver("the racing line panicked".into())));
        if let Ok(mut slot) = self.racing.lock() {
            *slot = Some(run);
        }
        self.done.store(true, Ordering::Release);
    }

    /// The plan, where the cautious run `a` settles the race whatever the racing line does: it
    /// converged at step 0 (it wins ties), or at step 1 and the racing line's start is not
    /// stationary (its only way to win). The calling thread tests that start itself if the racing
    /// line has not yet ([`SharedStart`]: the same start, bit for bit). Else `a` back.
    fn settle_alone(
        &self,
        p: &WaypointProblem,
        settings: &OptimizerSettings,
        a: Newton,
        cancel: &dyn Cancel,
    ) -> Result<OptimizedPlan, Box<Newton>> {
        let race = &self.race;
        match race.converged_at[0].load(Ordering::SeqCst) {
            0 => return Ok(a.finish()),
            1 => {}
            _ => return Err(Box::new(a)),
        }
        // Past step 0, which it reaches only with a start that is not stationary.
        if race.in_step[1].load(Ordering::SeqCst) >= 1 {
            return Ok(a.finish());
        }
        // The worker's start if it made one, else one made here (the same: never wait for the
        // worker that may be making it).
        let made;
        let start = match self.racing_start.get() {
            Some(start) => start,
            None => {
                made = SharedStart::new(p, Newton::start_velocities(p, &racing_line_start(p)));
                &made
            }
        };
        match start.finish(p, Halt::caller(cancel)) {
            Ok(mut b) => Ok(if b.stop_if_stationary(p, settings) {
                b.finish()
            } else {
                a.finish()
            }),
            Err(_) => Ok(a.finish()),
        }
    }

    /// Waits for the racing line's end, awake for [`END_SPIN`] (it stops within a segment solve
    /// of losing), then in short sleeps, polling `cancel` on this thread meanwhile: where the
    /// cautious run ended without converging, nothing stops the racing line but its own end or
    /// `cancel`, and a caller that checks for signals in its polls (Python's bindings) needs it.
    /// Returns at once when `cancel` is set: the result is then discarded.
    fn wait(&self, cancel: &dyn Cancel) {
        let began = Instant::now();
        while !self.done.load(Ordering::Acquire) {
            if began.elapsed() < END_SPIN {
                std::hint::spin_loop();
            } else if cancel.requested() {
                return;
            } else {
                std::thread::sleep(WAIT_POLL);
            }
        }
    }
}

/// The lockstep rounds of the race for plans long enough that every evaluation already splits
/// its segments across rayon's threads: there a run waiting on its own parallel work can be
/// handed the other run whole (work stealing), and would then run it to its end unhalted. One
/// iteration of each run per round, the two in parallel; the winner as in the race.
///
/// Neither run polishes first here. With the racing line's first step a polish, grids of
/// 202–1000 waypoints took 0.82–0.96 of the time and survey lines 0.53–0.6, but random 3D
/// paths of 300 and 1000 waypoints 4.5× and 2.4× (a first polish that does not converge is
/// 40 iterations of the whole system; with the cautious run's, the grids took 1.1–1.16×). As a
/// job of the pool, that polish could also bury another thread's plan: a worker that took it
/// while waiting in a join could not return before it ended (Ctrl-C came 7.3 s late in
/// `tests/core/test_interrupt.py`).
fn lockstep(
    p: &WaypointProblem,
    settings: &OptimizerSettings,
    cancel: &dyn Cancel,
) -> Result<OptimizedPlan, Error> {
    let halt = Halt::caller(cancel);
    let (a, b) = rayon::join(
        || Newton::start(p, &cautious_start(p), halt),
        || Newton::start(p, &racing_line_start(p), halt),
    );
    let (mut a, mut b) = match (a, b) {
        (Ok(a), Ok(b)) => (a, b),
        (Ok(run), Err(_)) | (Err(_), Ok(run)) => return Ok(run.run(p, settings, halt)),
        (Err(e), Err(_)) => return Err(e),
    };
    // A start that is already stationary is the plan, the cautious one first (as in the race).
    if a.stop_if_stationary(p, settings) {
        return Ok(a.finish());
    }
    if b.stop_if_stationary(p, settings) {
        return Ok(b.finish());
    }
    loop {
        match (a.stop, b.stop) {
            (Some(StopReason::Converged), _) => return Ok(a.finish()),
            (_, Some(StopReason::Converged)) => return Ok(b.finish()),
            (Some(_), Some(_)) => {
                return Ok(if b.total_time < a.total_time {
                    b.finish()
                } else {
                    a.finish()
                })
            }
            _ if halt.requested() => return Ok(a.finish()),
            _ => {}
        }
        let advance = |run: &mut Newton| {
            if run.stop.is_none() {
                run.step(p, settings, halt)
            }
        };
        rayon::join(|| advance(&mut a), || advance(&mut b));
    }
}

/// The cautious start's segments, solved by whichever thread takes each next: the calling
/// thread, and the pool's worker until it starts the racing line. Both are on the calling
/// thread's way to its first polish, and the worker, woken as the scope spawns it, would only
/// begin the racing line's own segments meanwhile. Each segment is claimed once; the calling
/// thread solves again any claimed one still unsolved when it runs out (it never waits for a
/// worker that the system has set aside), and the first result stands: a segment's solve is a
/// function of its problem alone, so the start is the same, bit for bit, whoever solves what.
struct SharedStart {
    velocities: Vec<Vec3>,
    next: AtomicUsize,
    solved: Vec<OnceLock<Result<Segment, Error>>>,
}

impl SharedStart {
    fn new(p: &WaypointProblem, velocities: Vec<Vec3>) -> Self {
        Self {
            velocities,
            next: AtomicUsize::new(0),
            solved: (1..p.waypoints.len()).map(|_| OnceLock::new()).collect(),
        }
    }

    /// Segment `i`'s solve, unless `halt` is requested.
    fn solve(&self, p: &WaypointProblem, i: usize, halt: Halt<'_>) -> Result<Segment, Error> {
        if halt.requested() {
            return Err(Error::Solver("cancelled".into()));
        }
        steer(&p.segment_problem(&self.velocities, i))
    }

    /// Solves the segments no thread has claimed yet, one at a time.
    fn help(&self, p: &WaypointProblem, halt: Halt<'_>) {
        loop {
            let i = self.next.fetch_add(1, Ordering::Relaxed);
            let Some(slot) = self.solved.get(i) else {
                return;
            };
            let _ = slot.set(self.solve(p, i, halt));
        }
    }

    /// The run at the start, once every segment is solved (by this thread where another has not
    /// finished it), or the first error in segment order.
    fn finish(&self, p: &WaypointProblem, halt: Halt<'_>) -> Result<Newton, Error> {
        self.help(p, halt);
        let segs = self
            .solved
            .iter()
            .enumerate()
            .map(|(i, slot)| match slot.get() {
                Some(r) => r.clone(),
                None => self.solve(p, i, halt),
            })
            .collect::<Result<Vec<_>, _>>()?;
        let v = self.velocities.clone();
        Ok(Newton::at(p, v, total_time(&segs), segs))
    }
}

/// How long a caller outside the pool waits awake for the racing line once its own run is over
/// ([`Shared::wait`]), before it waits in short sleeps.
const END_SPIN: Duration = Duration::from_micros(200);

/// How often a caller outside the pool polls its `cancel` while it waits for the racing line
/// past [`END_SPIN`] ([`Shared::wait`]).
const WAIT_POLL: Duration = Duration::from_micros(200);

/// "Not converged" in [`Race::converged_at`].
const NEVER: usize = usize::MAX;

/// The shared state of the two runs of [`from_cheap_starts`] (run 0 cautious, run 1 the
/// racing line).
struct Race {
    /// The step (1-based; 0 for a start already stationary) at which each run found itself
    /// converged, or [`NEVER`].
    converged_at: [AtomicUsize; 2],
    /// The step each run is in (1-based; 0 before its first).
    in_step: [AtomicUsize; 2],
    /// Set by the other run when this one can no longer win.
    lost: [AtomicBool; 2],
}

impl Default for Race {
    fn default() -> Self {
        Self {
            converged_at: [AtomicUsize::new(NEVER), AtomicUsize::new(NEVER)],
            in_step: [AtomicUsize::new(0), AtomicUsize::new(0)],
            lost: [AtomicBool::new(false), AtomicBool::new(false)],
        }
    }
}

impl Race {
    /// Whether run `k`, converging at step `step`, beats the other run converged at `other`:
    /// strictly fewer steps, or as many for the cautious run (lockstep checks it first).
    fn wins(k: usize, step: usize, other: usize) -> bool {
        step < other || (k == 0 && step == other)
    }

    /// The requests that stop run `k`: the caller's `cancel`, and its loss of the race.
    fn halt<'a>(&'a self, k: usize, cancel: &'a dyn Cancel) -> Halt<'a> {
        Halt {
            caller: cancel,
            lost: Some(&self.lost[k]),
        }
    }

    /// Run `k` from `start` (its first step a polish alone if `polish_first`) until it stops,
    /// is cancelled or can no longer win. A start that is already stationary converges at step
    /// 0. A run that errs at its start leaves the other to go on alone (it never converges, so
    /// it never halts the other).
    fn run(
        &self,
        k: usize,
        p: &WaypointProblem,
        start: Result<Newton, Error>,
        polish_first: bool,
        settings: &OptimizerSettings,
        cancel: &dyn Cancel,
    ) -> Result<Newton, Error> {
        let halt = self.halt(k, cancel);
        let mut run = start?;
        if polish_first {
            run = run.polishing_first(p);
        }
        if run.stop_if_stationary(p, settings) {
            self.converged(k, 0);
            return Ok(run);
        }
        let mut step = 0;
        while run.stop.is_none() && !halt.requested() {
            step += 1;
            // Announce the step before reading the other's result: of this store and the
            // other run's store of its convergence, each run sees at least one (SeqCst).
            self.in_step[k].store(step, Ordering::SeqCst);
            if !Race::wins(k, step, self.converged_at[1 - k].load(Ordering::SeqCst)) {
                break;
            }
            run.step(p, settings, halt);
            if run.stop == Some(StopReason::Converged) && !halt.requested() {
                self.converged(k, step);
            }
        }
        Ok(run)
    }

    /// Records that run `k` converged at `step`, and halts the other run if its current step
    /// cannot win any more.
    fn converged(&self, k: usize, step: usize) {
        self.converged_at[k].store(step, Ordering::SeqCst);
        let theirs = self.in_step[1 - k].load(Ordering::SeqCst);
        if theirs > 0 && !Race::wins(1 - k, theirs, step) {
            self.lost[1 - k].store(true, Ordering::SeqCst);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `−Π (t − r)` over `roots` (leading coefficient −1), lowest power first.
    fn negated_product(roots: &[f64]) -> Vec<f64> {
        let mut c = vec![-1.0];
        for &r in roots {
            // c · (t − r)
            let mut next = vec![0.0; c.len() + 1];
            for (k, &x) in c.iter().enumerate() {
                next[k + 1] += x;
                next[k] -= r * x;
            }
            c = next;
        }
        c
    }

    #[test]
    fn the_shared_start_is_the_start_whoever_solves_its_segments() {
        // The cautious start of a 12-waypoint zigzag solved by this thread alone, with another
        // thread helping at once, and with its first three segments claimed by a helper that
        // never solves them (a worker the system has set aside): each is the run of
        // `Newton::start`'s own solves, bit for bit (segment solves are functions of their
        // problems alone, so nothing less than equality is right). Once cancelled, it errs.
        let p = crate::waypoints::tests::zigzag();
        let cancel = AtomicBool::new(false);
        let halt = Halt::caller(&cancel);
        let want = Newton::start(&p, &cautious_start(&p), halt)
            .unwrap()
            .finish();
        let v = Newton::start_velocities(&p, &cautious_start(&p));
        let alone = SharedStart::new(&p, v.clone());
        let helped = SharedStart::new(&p, v.clone());
        let stalled = SharedStart::new(&p, v.clone());
        stalled.next.store(3, Ordering::Relaxed);
        let runs = [
            alone.finish(&p, halt),
            std::thread::scope(|s| {
                s.spawn(|| helped.help(&p, halt));
                helped.finish(&p, halt)
            }),
            stalled.finish(&p, halt),
        ];
        for run in runs {
            let got = run.unwrap().finish();
            assert_eq!(got.segments, want.segments);
            assert_eq!(got.velocities, want.velocities);
            assert_eq!(
                got.projected_gradient.to_bits(),
                want.projected_gradient.to_bits()
            );
            assert_eq!(got.stationarity.to_bits(), want.stationarity.to_bits());
        }
        cancel.store(true, Ordering::Relaxed);
        assert!(SharedStart::new(&p, v).finish(&p, halt).is_err());
    }

    #[test]
    fn the_first_positive_root_is_found_between_close_ones() {
        // Roots given, the polynomial built from them: the smallest positive one back to
        // rounding (1e-12 relative: bisection to the last bit, the coefficients a few
        // roundings off). The second case has two roots 5e-4 apart near 0.03, the window in
        // which a fast flying start reaches a near waypoint, and a third far above.
        for roots in [
            vec![0.5, 0.7, 3.0, -1.0],
            vec![0.0295, 0.03, 0.4, -1.0],
            vec![2.0, -0.5, -3.0, -7.0],
        ] {
            let c = negated_product(&roots);
            assert!(c[0] > 0.0, "{c:?}");
            let want = roots
                .iter()
                .copied()
                .filter(|&r| r > 0.0)
                .fold(f64::INFINITY, f64::min);
            let got = first_positive_root(&c).unwrap();
            assert!((got - want).abs() <= 1e-12 * want, "{got} vs {want}");
        }
    }

    #[test]
    fn a_flying_start_reaches_its_near_waypoint_by_the_velocity_it_is_given() {
        // A replan 0.22 m before a waypoint at 7.5 m/s (the cuboid track at 80 % along): the
        // first velocity is that of one constant full thrust reaching the waypoint at the
        // earliest time. Checked independently: the constant acceleration that joins the two
        // velocities lands on the waypoint (by the formula, for any time: a check of its sign),
        // its thrust is `accel_max` (1e-9 relative: the root is bisected to rounding, where the
        // thrust's norm moves by ~1e-4 per 1e-7 of the time), and at 2,000 earlier times the
        // ball of positions reachable at full thrust misses the waypoint. The quartic has two
        // more roots, 0.030222 s (the sliver's far side) and 0.41339 s (a loop round), at
        // which the first two checks hold as well.
        let p = WaypointProblem {
            waypoints: vec![
                Vec3::new(
                    0.05287777221983525,
                    -0.21599264586958,
                    -0.017667212728275317,
                ),
                Vec3::zeros(),
                Vec3::new(5.0, 5.0, 2.5),
            ],
            start_velocity: Vec3::new(-2.212821132934026, 7.119051649492235, 0.5011498960905278),
            end_velocity: Vec3::zeros(),
            accel_max: 34.32,
            gravity: Vec3::new(0.0, 0.0, -9.8066),
            speed_caps: vec![f64::INFINITY; 3],
        };
        for v in [cautious_start(&p), racing_line_start(&p)] {
            let (v0, v1, d) = (p.start_velocity, v[1], p.waypoints[1] - p.waypoints[0]);
            // Constant acceleration a over t: v1 = v0 + a t and d = (v0 + v1) t / 2.
            let t = 2.0 * d.norm() / (v0 + v1).norm();
            let a = (v1 - v0) / t;
            let landed = v0 * t + a * (0.5 * t * t);
            assert!((landed - d).norm() <= 1e-9, "{landed:?} vs {d:?}");
            let thrust = a - p.gravity;
            assert!((thrust.norm() - p.accel_max).abs() <= 1e-9 * p.accel_max);
            for k in 1..2000 {
                let sooner = t * (k as f64 / 2000.0);
                let centre = v0 * sooner + p.gravity * (0.5 * sooner * sooner);
                assert!(
                    (d - centre).norm() > 0.5 * p.accel_max * sooner * sooner,
                    "reachable at {sooner} s, before {t} s"
                );
            }
            // The drone keeps most of its speed: it cannot brake within 0.22 m.
            assert!(v1.norm() > 6.0, "{v1:?}");
        }
    }
}
