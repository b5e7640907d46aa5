//! `optimize --target X`: the fewest landmarks whose returned placement
//! reaches X. Which n a sweep runs next (`next_step`): without a target
//! every n of the range in turn; with one, a bracketing of n (grown
//! geometrically from the range's start until X is reached, then bisected
//! between the last miss and the first hit), where with the search over
//! candidates every n is first checked against the bound of those
//! candidates ([`BoundCheck`]): an n whose bound is below X in every mode is
//! ruled out without a search. Once the bracket is closed the bound alone
//! is bisected, so that `lower_bound_n` is as high as the checks prove.
//! This module also says what was found ([`target_outcome`]). It never runs
//! a search itself: the next step is a function of the runs finished and
//! the checks made (state.json holds both), so a resumed sweep takes the
//! steps an uninterrupted one takes.

use super::record::RunResult;
use super::saved::{BoundCheck, SweepConfig};
use crate::optimize::score::evaluator::Objective;
use crate::scene::PlacementMode;
use serde::{Deserialize, Serialize};

/// What a `--target` sweep found (results.json's `target`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetOutcome {
    pub objective: Objective,
    /// The value asked for.
    pub value: f64,
    /// The fewest landmarks whose best placement reaches it (`None`: no n
    /// of the range tried does).
    pub fewest: Option<usize>,
    /// The best value reached, by the run `best_n` / `best_mode`
    /// (with `fewest`, its run; else the best of all runs).
    pub best_value: f64,
    pub best_n: usize,
    #[serde(rename = "best_placement")]
    pub best_mode: PlacementMode,
    /// The scene file of that placement.
    pub scene_file: String,
    /// With the search over candidates: the fewest n of the range that the
    /// rows' bounds and the checks' leave possible ([`fewest_by_bounds`]):
    /// no placement of fewer of those candidates reaches the target on the
    /// scene's grid; `None`: no n of the range can, or no bound.
    pub lower_bound_n: Option<usize>,
    /// Whether the bound was computed (the search over candidates ran).
    pub bounded: bool,
    /// The bounds checked without a search, by n then placement.
    pub bound_checks: Vec<BoundCheck>,
}

/// What a sweep does next.
#[derive(Clone, Debug, PartialEq)]
pub enum Step {
    /// Search n in these modes (in the configuration's order).
    Search(usize, Vec<PlacementMode>),
    /// Check the bound of n in these modes.
    Check(usize, Vec<PlacementMode>),
    Done,
}

/// The outcome of a `--target` sweep from its results and bound checks
/// (`None` without a target or results). Interrupted runs do not count as
/// reaching it.
pub fn target_outcome(
    results: &[RunResult],
    checks: &[BoundCheck],
    config: &SweepConfig,
) -> Option<TargetOutcome> {
    let x = config.target?;
    let whole = || results.iter().filter(|r| !r.interrupted);
    let reached = whole()
        .filter(|r| r.value >= x)
        .min_by(|a, b| a.n.cmp(&b.n).then(b.value.total_cmp(&a.value)));
    let pick = reached.or_else(|| {
        results
            .iter()
            .max_by(|a, b| a.value.total_cmp(&b.value).then(b.n.cmp(&a.n)))
    })?;
    let mut checks = checks.to_vec();
    checks.sort_by_key(|c| (c.n, c.placement as u8));
    Some(TargetOutcome {
        objective: config.objective,
        value: x,
        fewest: reached.map(|r| r.n),
        best_value: pick.value,
        best_n: pick.n,
        best_mode: pick.placement,
        scene_file: pick.scene_file.clone(),
        lower_bound_n: fewest_by_bounds(
            &known_bounds(results, &checks),
            &config.landmarks,
            &config.modes,
            x,
        ),
        bounded: results.iter().any(|r| r.lattice.is_some()),
        bound_checks: checks,
    })
}

/// The bounds known: the rows' (`bound`) and the checks', as (n, mode,
/// bound).
fn known_bounds<'r>(
    results: impl IntoIterator<Item = &'r RunResult>,
    checks: &[BoundCheck],
) -> Vec<(usize, PlacementMode, f64)> {
    let rows = (results.into_iter()).filter_map(|r| r.bound.map(|b| (r.n, r.placement, b)));
    rows.chain(checks.iter().map(|c| (c.n, c.placement, c.bound)))
        .collect()
}

/// [`fewest_by_bounds`] from the rows' own bounds alone.
pub fn fewest_by_bound(
    results: &[RunResult],
    range: &[usize],
    modes: &[PlacementMode],
    x: f64,
) -> Option<usize> {
    fewest_by_bounds(&known_bounds(results, &[]), range, modes, x)
}

/// The fewest n of `range` whose bound may reach `x`, from bounds known
/// as (n, mode, bound). Per mode: the first n of the range above every n
/// whose bound is below `x` (the best value of n' candidates is at most
/// that of n >= n', so a bound below `x` at n rules out every n' <= n);
/// the least over the modes. So every n whose bound is below `x` lies
/// below it. `None`: in every mode the range's last n is ruled out.
pub fn fewest_by_bounds(
    bounds: &[(usize, PlacementMode, f64)],
    range: &[usize],
    modes: &[PlacementMode],
    x: f64,
) -> Option<usize> {
    modes
        .iter()
        .filter_map(|&m| match ruled_through(bounds, m, x) {
            Some(below) => range.iter().copied().filter(|&n| n > below).min(),
            None => range.iter().copied().min(),
        })
        .min()
}

/// The largest n whose bound in mode `m` is below `x` (so every n' <= n
/// is ruled out in that mode).
fn ruled_through(
    bounds: &[(usize, PlacementMode, f64)],
    m: PlacementMode,
    x: f64,
) -> Option<usize> {
    (bounds.iter())
        .filter(|b| b.1 == m && b.2 < x)
        .map(|b| b.0)
        .max()
}

/// What the sweep does next, from the runs finished (`done`, interrupted
/// ones left out) and the bounds checked. Without a target: the first n
/// of the range (in its order) with a mode not run. With a target: the
/// bracket of n ([`Bracket`]).
pub(crate) fn next_step(
    done: &[RunResult],
    checks: &[BoundCheck],
    c: &SweepConfig,
    bounded: bool,
) -> Step {
    let rows: Vec<Row> = (done.iter())
        .filter(|r| !r.interrupted)
        .map(|r| Row {
            n: r.n,
            mode: r.placement,
            value: r.value,
            bound: r.bound,
        })
        .collect();
    step_of(&rows, checks, c, bounded)
}

/// [`next_step`] from the whole runs as rows.
fn step_of(rows: &[Row], checks: &[BoundCheck], c: &SweepConfig, bounded: bool) -> Step {
    let Some(x) = c.target else {
        for &n in &c.landmarks {
            let left = modes_left(rows, &c.modes, n, |_| false);
            if !left.is_empty() {
                return Step::Search(n, left);
            }
        }
        return Step::Done;
    };
    let mut bounds: Vec<(usize, PlacementMode, f64)> = (rows.iter())
        .filter_map(|r| r.bound.map(|b| (r.n, r.mode, b)))
        .collect();
    bounds.extend(checks.iter().map(|c| (c.n, c.placement, c.bound)));
    let mut range = c.landmarks.clone();
    range.sort_unstable();
    range.dedup();
    Bracket {
        rows,
        modes: &c.modes,
        x,
        bounded,
        bounds,
        range,
    }
    .next()
}

/// A whole run, as the bracket sees it.
struct Row {
    n: usize,
    mode: PlacementMode,
    value: f64,
    bound: Option<f64>,
}

/// The modes of `modes` at `n` with no run in `rows` that `ruled` does not
/// rule out.
fn modes_left(
    rows: &[Row],
    modes: &[PlacementMode],
    n: usize,
    ruled: impl Fn(PlacementMode) -> bool,
) -> Vec<PlacementMode> {
    (modes.iter().copied())
        .filter(|&m| !ruled(m) && !rows.iter().any(|r| r.n == n && r.mode == m))
        .collect()
}

/// A `--target` sweep's bracket of n: what it knows and what it does next.
///
/// An n fails when it is ruled out (its bound, or a larger n's, is below
/// the target in every mode) or every mode not ruled out ran and none
/// reached the target. `hi`: the least n that reached it; `lo`: the
/// largest failing n below `hi`. While no n has reached it the next n is
/// the range's first, then the first n at or above twice `lo` (else the
/// range's last); once one has, the middle n strictly between `lo` and
/// `hi`. With the search over candidates, an n is checked (the bound of
/// each mode not run nor checked there) before it is searched, and only
/// the modes it does not rule out are searched. When no n is left between
/// `lo` and `hi` (or the range is spent), the bound alone is bisected
/// between the largest n ruled out and the least n with a bound at or
/// above the target; then it is done. When every n is ruled out, the
/// range's last n is still searched once, so that the best placement found
/// is given.
struct Bracket<'a> {
    rows: &'a [Row],
    modes: &'a [PlacementMode],
    x: f64,
    bounded: bool,
    /// Every bound known: (n, mode, bound), the rows' and the checks'.
    bounds: Vec<(usize, PlacementMode, f64)>,
    /// The range, sorted.
    range: Vec<usize>,
}

impl Bracket<'_> {
    /// n is ruled out in mode `m`.
    fn ruled(&self, n: usize, m: PlacementMode) -> bool {
        ruled_through(&self.bounds, m, self.x).is_some_and(|r| n <= r)
    }

    /// The modes of n still to search.
    fn to_search(&self, n: usize) -> Vec<PlacementMode> {
        modes_left(self.rows, self.modes, n, |m| self.ruled(n, m))
    }

    fn hit(&self, n: usize) -> bool {
        (self.rows.iter()).any(|r| r.n == n && r.value >= self.x)
    }

    fn fails(&self, n: usize) -> bool {
        let ruled = self.modes.iter().all(|&m| self.ruled(n, m));
        ruled || (!self.hit(n) && self.to_search(n).is_empty())
    }

    /// The modes of n not ruled out whose bound at n is not known (and that
    /// have not run, with `unrun`).
    fn unchecked(&self, n: usize, unrun: bool) -> Vec<PlacementMode> {
        let known = |m: PlacementMode| self.bounds.iter().any(|b| b.0 == n && b.1 == m);
        let modes = if unrun {
            self.to_search(n)
        } else {
            (self.modes.iter().copied())
                .filter(|&m| !self.ruled(n, m))
                .collect()
        };
        modes.into_iter().filter(|&m| !known(m)).collect()
    }

    /// Check n first where the bound may rule it out; else search it (n =
    /// 0, the markers already installed alone, is one evaluation: searched).
    fn probe(&self, n: usize) -> Step {
        let unchecked = self.unchecked(n, true);
        if self.bounded && n > 0 && !unchecked.is_empty() {
            Step::Check(n, unchecked)
        } else {
            Step::Search(n, self.to_search(n))
        }
    }

    fn next(&self) -> Step {
        let r = &self.range;
        let hi = r.iter().copied().find(|&n| self.hit(n));
        let lo = (r.iter().copied())
            .filter(|&n| hi.is_none_or(|h| n < h) && self.fails(n))
            .max();
        let between: Vec<usize> = (r.iter().copied())
            .filter(|&n| lo.is_none_or(|l| n > l) && hi.is_none_or(|h| n < h))
            .collect();
        let next = match (hi, lo) {
            (Some(_), _) => middle(&between),
            (None, None) => between.first().copied(),
            (None, Some(l)) => (between.iter().copied())
                .find(|&n| n >= 2 * l)
                .or(between.last().copied()),
        };
        if let Some(n) = next {
            return self.probe(n);
        }
        if self.rows.is_empty()
            && let Some(&top) = r.last()
        {
            // Every n ruled out: the best placement of the most markers is
            // still given.
            return Step::Search(top, self.modes.to_vec());
        }
        self.tighten()
    }

    /// The bound alone, bisected between the largest n ruled out in every
    /// mode and the least n some mode's bound does not rule out.
    fn tighten(&self) -> Step {
        if !self.bounded {
            return Step::Done;
        }
        let ruled = (self.modes.iter())
            .map(|&m| ruled_through(&self.bounds, m, self.x))
            .min()
            .flatten();
        let open = (self.bounds.iter())
            .filter(|b| b.2 >= self.x && self.modes.contains(&b.1))
            .map(|b| b.0)
            .min();
        let left: Vec<usize> = (self.range.iter().copied())
            .filter(|&n| ruled.is_none_or(|l| n > l) && open.is_none_or(|u| n < u))
            .collect();
        match middle(&left) {
            Some(n) => {
                let unchecked = self.unchecked(n, false);
                if unchecked.is_empty() {
                    Step::Done
                } else {
                    Step::Check(n, unchecked)
                }
            }
            None => Step::Done,
        }
    }
}

/// The lower middle of `ns` (sorted), if any.
fn middle(ns: &[usize]) -> Option<usize> {
    ns.get(ns.len().saturating_sub(1) / 2).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    const B: PlacementMode = PlacementMode::Border;
    const I: PlacementMode = PlacementMode::Inside;

    /// A sweep of `modes` over `range` to target `x` where n in mode m
    /// scores `value(n, m)` and is bounded by `bound(n, m)` (`bounded`:
    /// the checks run): the steps taken, as ("search" | "check", n), and
    /// what it ended with.
    fn simulate(
        range: std::ops::RangeInclusive<usize>,
        modes: &[PlacementMode],
        x: f64,
        bounded: bool,
        value: impl Fn(usize, PlacementMode) -> f64,
        bound: impl Fn(usize, PlacementMode) -> f64,
    ) -> (Vec<(&'static str, usize)>, Vec<Row>, Vec<BoundCheck>) {
        let c = SweepConfig {
            landmarks: range.collect(),
            modes: modes.to_vec(),
            target: Some(x),
            ..SweepConfig::default()
        };
        let (mut rows, mut checks, mut steps) = (Vec::new(), Vec::new(), Vec::new());
        loop {
            match step_of(&rows, &checks, &c, bounded) {
                Step::Done => break,
                Step::Search(n, ms) => {
                    assert!(!ms.is_empty(), "an empty search at {n}");
                    steps.push(("search", n));
                    for m in ms {
                        assert!(!rows.iter().any(|r: &Row| r.n == n && r.mode == m));
                        let b = bounded.then(|| bound(n, m));
                        rows.push(Row {
                            n,
                            mode: m,
                            value: value(n, m),
                            bound: b,
                        });
                    }
                }
                Step::Check(n, ms) => {
                    assert!(!ms.is_empty(), "an empty check at {n}");
                    steps.push(("check", n));
                    for m in ms {
                        assert!(
                            !checks
                                .iter()
                                .any(|k: &BoundCheck| k.n == n && k.placement == m)
                        );
                        checks.push(BoundCheck {
                            n,
                            placement: m,
                            bound: bound(n, m),
                        });
                    }
                }
            }
            assert!(steps.len() < 200, "no end: {steps:?}");
        }
        (steps, rows, checks)
    }

    fn fewest(rows: &[Row], x: f64) -> Option<usize> {
        rows.iter().filter(|r| r.value >= x).map(|r| r.n).min()
    }

    fn lower_bound(
        rows: &[Row],
        checks: &[BoundCheck],
        range: &[usize],
        modes: &[PlacementMode],
        x: f64,
    ) -> Option<usize> {
        let mut b: Vec<_> = rows
            .iter()
            .filter_map(|r| r.bound.map(|v| (r.n, r.mode, v)))
            .collect();
        b.extend(checks.iter().map(|c| (c.n, c.placement, c.bound)));
        fewest_by_bounds(&b, range, modes, x)
    }

    /// Monotone values: the bracket finds the walk's answer (the first n
    /// reaching x) with far fewer searches, and with bounds the lower
    /// bound is the walk's (the largest n whose bound is below x, plus one).
    #[test]
    fn a_monotone_sweep_finds_the_walks_answer_with_fewer_searches() {
        for answer in [4usize, 5, 9, 17, 29, 40] {
            for bounded in [false, true] {
                let value = |n: usize, _| {
                    if n >= answer {
                        0.9
                    } else {
                        0.5 + n as f64 * 1e-3
                    }
                };
                // The bound rules out every n below 0.8 of the answer.
                let bound = |n: usize, _| {
                    if (n as f64) < 0.8 * answer as f64 {
                        0.85
                    } else {
                        0.95
                    }
                };
                let (steps, rows, checks) = simulate(4..=40, &[B], 0.9, bounded, value, bound);
                assert_eq!(fewest(&rows, 0.9), Some(answer), "{steps:?}");
                let searched = steps.iter().filter(|s| s.0 == "search").count();
                assert!(
                    searched <= 12,
                    "answer {answer}: {searched} searches: {steps:?}"
                );
                // The n below the answer was searched, or ruled out.
                if answer > 4 {
                    let below = answer - 1;
                    assert!(
                        rows.iter().any(|r| r.n == below) || (bounded && bound(below, B) < 0.9),
                        "{steps:?}"
                    );
                }
                if bounded {
                    let walk = (4..=40).find(|&n| bound(n, B) >= 0.9);
                    let range: Vec<usize> = (4..=40).collect();
                    assert_eq!(
                        lower_bound(&rows, &checks, &range, &[B], 0.9),
                        walk,
                        "{steps:?}"
                    );
                    // No n ruled out by its check was searched.
                    for r in &rows {
                        assert!(
                            bound(r.n, B) >= 0.9,
                            "{} searched though ruled out: {steps:?}",
                            r.n
                        );
                    }
                }
            }
        }
    }

    /// Never reached: every n tried fails; with bounds that rule the whole
    /// range out, the range's last n is still searched (its best placement
    /// is given), and nothing else is.
    #[test]
    fn an_unreachable_target_ends_with_the_ranges_last_n() {
        let (steps, rows, _) = simulate(1..=3, &[B], 0.99, true, |_, _| 0.5, |_, _| 0.6);
        assert_eq!(
            steps,
            [("check", 1), ("check", 2), ("check", 3), ("search", 3)]
        );
        assert_eq!(rows.len(), 1);
        let (steps, rows, _) = simulate(4..=40, &[B], 0.99, false, |_, _| 0.5, |_, _| 1.0);
        assert_eq!(fewest(&rows, 0.99), None);
        assert_eq!(steps.last(), Some(&("search", 40)));
        assert!(steps.len() <= 5, "{steps:?}");
    }

    /// Two modes: an n fails only when both fail; a mode ruled out at n is
    /// not searched there.
    #[test]
    fn with_two_modes_a_mode_ruled_out_is_not_searched() {
        let value = |n: usize, m| if m == I && n >= 12 { 0.95 } else { 0.4 };
        let bound = |n: usize, m| if m == B || n < 10 { 0.5 } else { 1.0 };
        let (steps, rows, checks) = simulate(2..=30, &[I, B], 0.9, true, value, bound);
        assert_eq!(fewest(&rows, 0.9), Some(12), "{steps:?}");
        assert!(
            rows.iter().all(|r| r.mode == I),
            "border is ruled out everywhere"
        );
        let range: Vec<usize> = (2..=30).collect();
        assert_eq!(lower_bound(&rows, &checks, &range, &[I, B], 0.9), Some(10));
    }

    /// Without a target every n of the range runs, in its order.
    #[test]
    fn without_a_target_every_n_runs_in_order() {
        let c = SweepConfig {
            landmarks: vec![5, 3, 4],
            modes: vec![I, B],
            ..SweepConfig::default()
        };
        let mut rows = Vec::new();
        let mut order = Vec::new();
        while let Step::Search(n, ms) = step_of(&rows, &[], &c, true) {
            for m in ms {
                order.push((n, m));
                rows.push(Row {
                    n,
                    mode: m,
                    value: 0.0,
                    bound: None,
                });
            }
        }
        assert_eq!(order, [(5, I), (5, B), (3, I), (3, B), (4, I), (4, B)]);
    }
}
