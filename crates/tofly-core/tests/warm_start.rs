//! `steer_with_hint` gives the same certified minimum as `steer`, whatever the hint.
//!
//! The hint only adds one more proven lower bound (the first root of `φ_λ` for the hint's
//! costate), so the duration must agree with a cold solve to the solver's own precision, for
//! hints from a slightly perturbed problem (the optimiser's and planning loop's use), from an
//! unrelated problem, and from a problem with the goal mirrored (a hint pointing the wrong way).

use tofly_core::{steer, steer_with_hint, Problem, Vec3};

mod common;
use common::{assert_no_failures, random_problem, Rng, AGILE_G, PAPER_ACCEL, PAPER_G};

fn draw(rng: &mut Rng) -> Problem {
    if rng.chance(0.5) {
        random_problem(rng, PAPER_ACCEL, Vec3::new(0.0, 0.0, -PAPER_G), 10.0, 5.0)
    } else {
        random_problem(
            rng,
            3.0 * AGILE_G,
            Vec3::new(0.0, 0.0, -AGILE_G),
            20.0,
            15.0,
        )
    }
}

#[test]
fn any_hint_gives_the_cold_minimum() {
    let mut rng = Rng::new(0x3A2E_57A1);
    let (mut cold_iters, mut near_iters) = (0usize, 0usize);
    let mut failures = Vec::new();
    for case in 0..3000 {
        let p = draw(&mut rng);
        let cold = steer(&p).unwrap();
        let mut near = p;
        near.end_velocity += rng.ball(1e-3);
        near.start_position += rng.ball(1e-3);
        let mut mirrored = p;
        mirrored.end_position = p.start_position * 2.0 - p.end_position;
        let other = draw(&mut rng);
        for (label, hint_problem) in [("near", near), ("mirrored", mirrored), ("unrelated", other)]
        {
            let hint = steer(&hint_problem).unwrap();
            let warm = steer_with_hint(&p, &hint).unwrap();
            // Both solves stop at a gauge within 1e-13 of one; the durations then agree to
            // ~1e-12 relative. 1e-10 leaves room while a slower extremal (≥ 1e-3 away) fails.
            let gap = (warm.duration() - cold.duration()).abs() / cold.duration();
            if gap > 1e-10 {
                failures.push(format!(
                    "case {case}, {label} hint: warm {} vs cold {} s\n    {p:?}",
                    warm.duration(),
                    cold.duration()
                ));
            }
            if label == "near" {
                cold_iters += cold.iterations();
                near_iters += warm.iterations();
            }
        }
    }
    assert_no_failures(&failures, 10, "warm solves differ from cold ones");
    println!("outer iterations: cold {cold_iters}, warm from a near hint {near_iters}");
    // The point of a hint: a near one must save outer iterations overall. Without it
    // the two counts would be about equal; measured: 39 % fewer (a cold solve takes ~3.5
    // outer iterations here, a warm one ~2.1), so requiring 25 % leaves room for tuning.
    assert!(
        near_iters * 4 < cold_iters * 3,
        "{near_iters} vs {cold_iters}"
    );
}
