//! The lazy primary-sample vector of PSSMLT / MMLT: a rejected step restores the state bit for
//! bit (the vector alone, and a whole chain on a scene), an accepted one does not (negative
//! control), and coordinates skipped for several iterations receive their pending mutations.

use crate::common;
use mcmc::Rng;
use render::film::Film;
use render::integrators::bdpt::BdptIntegrator;
use render::integrators::mmlt::DepthStrategy;
use render::integrators::pssmlt::{FilmArea, PrimaryEvaluator, PrimarySampleChain};
use render::path::MisHeuristic;
use render::sampler::primary::{PrimarySample, PrimarySampleVector, STREAMS};

/// The observable state: each coordinate's value bits and last-modified iteration.
fn state(v: &PrimarySampleVector) -> Vec<(u64, u64)> {
    v.coordinates()
        .iter()
        .map(|c: &PrimarySample| (c.value.to_bits(), c.modified))
        .collect()
}

/// Reads `n` values from each stream.
fn read(v: &mut PrimarySampleVector, n: [usize; 3]) {
    for (k, &n) in n.iter().enumerate() {
        v.start_stream(k as u32);
        for _ in 0..n {
            let u = v.get_1d();
            assert!((0.0..1.0).contains(&u));
        }
    }
}

#[test]
fn rejected_steps_restore_the_vector_exactly() {
    let mut v = PrimarySampleVector::new(Rng::new(9, 1), 0.01, STREAMS);
    read(&mut v, [5, 7, 3]);
    for step in 0..200u32 {
        let large = step % 5 == 0;
        // Alternate: accept some steps reading few coordinates, then reject ones reading more
        // (new coordinates created) or fewer (lazy ones left untouched).
        let before = state(&v);
        let len_before = v.coordinates().len();
        v.start_iteration(large);
        let n = [(step % 4 + 2) as usize, (step % 9 + 1) as usize, (step % 3) as usize];
        read(&mut v, n);
        if step % 3 == 0 {
            v.accept();
            continue;
        }
        v.reject();
        let after = state(&v);
        assert_eq!(
            &after[..len_before],
            &before[..],
            "step {step}: old coordinates changed"
        );
        assert!(
            after[len_before..].iter().all(|&(_, m)| m == u64::MAX),
            "step {step}: coordinates created by a rejected step must be unread again"
        );
    }
}

#[test]
fn accepted_steps_change_the_vector_and_skipped_coordinates_catch_up() {
    let mut v = PrimarySampleVector::new(Rng::new(2, 3), 0.01, 1);
    read(&mut v, [4, 0, 0]);
    let before = state(&v);
    v.start_iteration(false);
    read(&mut v, [4, 0, 0]);
    v.accept();
    assert_ne!(
        state(&v),
        before,
        "negative control: an accepted small step moves the state"
    );
    // Coordinate 3 is skipped for 99 small steps (only 0..3 read), then read: it has moved by
    // about σ√100 = 0.1 (wrapped), far more than one step's σ would move it.
    let x3 = v.coordinates()[3].value;
    let mut moved = Vec::new();
    for trial in 0..64u64 {
        let mut w = v.clone();
        w.set_rng(Rng::new(trial, 77));
        for _ in 0..99 {
            w.start_iteration(false);
            read(&mut w, [3, 0, 0]);
            w.accept();
        }
        w.start_iteration(false);
        read(&mut w, [4, 0, 0]);
        let mut d = w.coordinates()[3].value - x3;
        d -= d.round();
        moved.push(d * d);
    }
    let rms = (moved.iter().sum::<f64>() / moved.len() as f64).sqrt();
    // 64 normal offsets of σ = 0.1: the RMS has relative standard error 1/√128 ≈ 9 %.
    assert!((rms - 0.1).abs() < 0.04, "pending small steps: rms {rms}, expected 0.1");
}

fn chain_rejection_restores<E: PrimaryEvaluator + Clone>(evaluator: E) {
    let scene = common::cornell();
    let s = &scene.settings;
    let film = Film::new(s.resolution, s.crop_window, s.filter, s.film_scale);
    let area = FilmArea::of(&film);
    // Find a starting vector that sees light, then make many steps, rejecting all of them.
    let mut seed = 0;
    let mut chain = loop {
        let v = PrimarySampleVector::new(Rng::new(5, seed), 0.01, STREAMS);
        let c = PrimarySampleChain::new(&scene, evaluator.clone(), area, v, 0.3);
        if c.current_f() > 0.0 {
            break c;
        }
        seed += 1;
    };
    let vector = state(chain.vector());
    let f = chain.current_f();
    let splats: Vec<_> = chain.current().splats.clone();
    let mut accepted_somewhere = false;
    for i in 0..300 {
        let a = chain.propose(&scene, i % 4 == 0);
        accepted_somewhere |= a > 0.0;
        chain.decide(false);
        assert_eq!(&state(chain.vector())[..vector.len()], &vector[..], "step {i}");
        assert_eq!(chain.current_f().to_bits(), f.to_bits());
        assert_eq!(chain.current().splats.len(), splats.len());
    }
    assert!(accepted_somewhere, "some proposals had a positive acceptance");
}

#[test]
fn rejected_chain_steps_restore_the_pssmlt_and_mmlt_state() {
    chain_rejection_restores(BdptIntegrator::new(5));
    chain_rejection_restores(DepthStrategy {
        depth: 2,
        heuristic: MisHeuristic::Power,
    });
}
