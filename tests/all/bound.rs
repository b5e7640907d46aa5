//! The bound (issue 42, item 2): the first-order solve of the linear
//! relaxation reaches the exact LP optimum (a simplex, microlp) on small
//! cases, its bound is never below it, and its primal never above it.

use locspace::optimize::Rng;
use locspace::optimize::score::lp::{CoverLp, LpParams};
use microlp::{ComparisonOp, OptimizationDirection, Problem};

/// The relaxation solved exactly: max sum w y, need y_i <= sum_{c covers
/// i} x_c, sum x = n, 0 <= x, y <= 1 (items of weight 0 left out).
pub fn exact_lp(weight: &[f64], need: f64, covers: &[Vec<usize>], n: usize) -> f64 {
    exact_lp_each(weight, &|_| need, covers, n)
}

/// [`exact_lp`] with each item's own need (`need(i)`).
pub fn exact_lp_each(
    weight: &[f64],
    need: &dyn Fn(usize) -> f64,
    covers: &[Vec<usize>],
    n: usize,
) -> f64 {
    let mut p = Problem::new(OptimizationDirection::Maximize);
    let x: Vec<_> = covers.iter().map(|_| p.add_var(0.0, (0.0, 1.0))).collect();
    let mut by_item: Vec<Vec<usize>> = vec![Vec::new(); weight.len()];
    for (c, items) in covers.iter().enumerate() {
        for &i in items {
            by_item[i].push(c);
        }
    }
    for (i, &w) in weight.iter().enumerate() {
        if w <= 0.0 {
            continue;
        }
        let y = p.add_var(w, (0.0, 1.0));
        let mut row: Vec<(microlp::Variable, f64)> = vec![(y, need(i))];
        row.extend(by_item[i].iter().map(|&c| (x[c], -1.0)));
        p.add_constraint(row, ComparisonOp::Le, 0.0);
    }
    let all: Vec<(microlp::Variable, f64)> = x.iter().map(|&v| (v, 1.0)).collect();
    p.add_constraint(all, ComparisonOp::Eq, n as f64);
    p.solve()
        .expect("a feasible LP")
        .into_solution()
        .expect("solved")
        .objective()
}

/// Runs of consecutive items from sorted item lists.
pub fn runs_of(covers: &[Vec<usize>]) -> (Vec<usize>, Vec<[u32; 2]>) {
    let mut offsets = vec![0];
    let mut runs: Vec<[u32; 2]> = Vec::new();
    for items in covers {
        let mut cur: Option<[u32; 2]> = None;
        for &i in items {
            let i = i as u32;
            cur = match cur {
                Some([s, e]) if e == i => Some([s, i + 1]),
                Some(r) => {
                    runs.push(r);
                    Some([i, i + 1])
                }
                None => Some([i, i + 1]),
            };
        }
        runs.extend(cur);
        offsets.push(runs.len());
    }
    (offsets, runs)
}

/// Tight enough to meet the exact optimum to 1e-6.
pub const EXACT: LpParams = LpParams {
    tol: 1e-10,
    max_steps: 200_000,
    stop_below: None,
    stop_above: None,
};

#[test]
fn the_first_order_bound_equals_an_exact_lp_solve_on_random_small_cases() {
    let mut rng = Rng::new(42);
    let mut worst: f64 = 0.0;
    for case in 0..60 {
        let items = 5 + rng.below(36);
        let m = 3 + rng.below(10);
        let need = (1 + rng.below(3)) as f64;
        let weight: Vec<f64> = (0..items)
            .map(|_| {
                if rng.chance(0.15) {
                    0.0
                } else {
                    rng.range(0.1, 1.0)
                }
            })
            .collect();
        let covers: Vec<Vec<usize>> = (0..m)
            .map(|_| {
                let mut v: Vec<usize> = (0..items).filter(|_| rng.chance(0.35)).collect();
                v.dedup();
                v
            })
            .collect();
        let (offsets, runs) = runs_of(&covers);
        let lp = CoverLp::new(weight.clone(), need, offsets, runs);
        for n in 1..m {
            let exact = exact_lp(&weight, need, &covers, n);
            let got = lp.solve(n, None, None, &EXACT);
            let scale = exact.abs().max(1.0);
            assert!(
                got.bound >= exact - 1e-9 * scale && got.primal <= exact + 1e-9 * scale,
                "case {case} n {n}: bound {} and primal {} around the exact {exact}",
                got.bound,
                got.primal
            );
            assert!(
                (got.bound - exact).abs() <= 1e-6 * scale,
                "case {case} n {n}: bound {} is not the exact optimum {exact} ({} steps)",
                got.bound,
                got.steps
            );
            worst = worst.max((got.bound - exact).abs() / scale);
        }
    }
    eprintln!("largest relative difference from the exact LP: {worst:.2e}");
}

/// The search's bound (`Bound::bound`, the least of the subgradient's and
/// the LP solve's) on small scenes' candidates, every additive objective
/// with its own items: with the LP solved tight it equals the exact LP
/// optimum (1e-6), and it is never below the exhaustive optimum.
#[test]
fn the_candidates_bound_equals_an_exact_lp_solve_on_small_scenes() {
    use crate::common;
    use locspace::optimize::score::bound::Bound;
    use locspace::optimize::score::candidates::CandidateSet;
    use locspace::optimize::score::coverage::Coverage;
    use locspace::optimize::search::lattice::{Lattice, exhaustive};
    use locspace::optimize::{Objective, PlacementMode, Space};
    use locspace::{BackendChoice, Engine};
    let mut cases = 0;
    for seed in 0..8 {
        let s = if seed % 2 == 0 {
            common::random_scene(500 + seed, 14)
        } else {
            common::random_sensors_scene(500 + seed, 14)
        };
        let engine = Engine::new(&s, BackendChoice::Cpu, None).unwrap();
        let space = Space::new(&s, PlacementMode::Inside);
        let mut rng = Rng::new(seed);
        let genes: Vec<_> = (0..9).map(|_| space.sample(&mut rng).unwrap()).collect();
        let set = CandidateSet {
            genes,
            spacing: 1.0,
            corners: 0,
            inside: 9,
            inside_spacing: None,
        };
        let fp = set.footprints(&engine).unwrap();
        let pos = set.positions();
        let l = engine.min_landmarks();
        let focus = (engine.workspace(), &s.roi[..], None);
        for o in [
            Objective::Volume,
            Objective::Projected,
            Objective::Secure,
            Objective::Accuracy,
        ] {
            let mut b = Bound::new(&fp, engine.grid(), o, l, focus).unwrap();
            b.lp_params = EXACT;
            let (weight, need) = b.lp().weights();
            let covers: Vec<Vec<usize>> = (0..pos.len())
                .map(|c| b.lp().items_of(c).collect())
                .collect();
            for n in 1..=3 {
                let exact = exact_lp(weight, need, &covers, n);
                let got = b.bound(n, 0.0);
                assert!(
                    (got - exact).abs() <= 1e-6 * exact.abs() + 1e-9,
                    "seed {seed} {o:?} n {n}: bound {got}, exact LP {exact}"
                );
                let cov = Coverage::new(&fp, &pos, engine.grid(), o, l, None, n, focus).unwrap();
                let mut all = Lattice::new(cov, &pos, None);
                let (best, _) = exhaustive(&mut all, n, u64::MAX).unwrap();
                let opt = all.cov.unscaled_value(best);
                assert!(
                    got >= opt,
                    "seed {seed} {o:?} n {n}: bound {got} below the optimum {opt}"
                );
                cases += 1;
            }
        }
    }
    assert!(cases >= 90, "{cases} cases");
}
