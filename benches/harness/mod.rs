//! The benches' timing harness (in place of Criterion, whose build cost
//! every `cargo test`): the cases of a group run side by side, one sample
//! of each per round, rounds alternating, and each case reports the
//! minimum of its rounds (and their median), as BENCHMARKS.md's "how to
//! measure" asks. A sample repeats the case until it has run for the
//! sample time, so each figure is a time per call.
//!
//! Arguments (after `cargo bench --bench NAME --`): filters, each a part of
//! `group/case` (`a|b` is either; no filter runs all), and `--quick` for
//! short samples (as LOCSPACE_BENCH_QUICK=1). Other flags (`--bench`, which
//! cargo passes) are ignored.

// Each bench uses a part of this.
#![allow(dead_code)]

use std::time::{Duration, Instant};

/// What to run and how long, from the command line.
pub struct Bench {
    filters: Vec<String>,
    quick: bool,
}

impl Bench {
    pub fn from_args() -> Bench {
        let mut filters = Vec::new();
        let mut quick = std::env::var_os("LOCSPACE_BENCH_QUICK").is_some();
        for a in std::env::args().skip(1) {
            if a == "--quick" {
                quick = true;
            } else if !a.starts_with('-') {
                filters.extend(
                    a.split('|')
                        .map(|f| f.trim_end_matches('\\').to_string())
                        .filter(|f| !f.is_empty()),
                );
            }
        }
        Bench { filters, quick }
    }

    /// Whether short samples were asked for.
    pub fn quick(&self) -> bool {
        self.quick
    }

    /// A group of cases that run side by side.
    pub fn group<'a>(&self, name: impl Into<String>) -> Group<'a> {
        Group {
            name: name.into(),
            filters: self.filters.clone(),
            rounds: 10,
            sample: if self.quick {
                Duration::from_millis(150)
            } else {
                Duration::from_millis(400)
            },
            cases: Vec::new(),
        }
    }
}

/// One case: its name, the calls a sample counts for (throughput), and
/// the call.
type Case<'a> = (String, Option<u64>, Box<dyn FnMut() + 'a>);

/// Cases registered with [`Group::bench`], run by [`Group::finish`].
pub struct Group<'a> {
    name: String,
    filters: Vec<String>,
    rounds: usize,
    sample: Duration,
    cases: Vec<Case<'a>>,
}

impl<'a> Group<'a> {
    /// Adds the case `name` (skipped unless a filter matches `group/name`).
    pub fn bench(&mut self, name: impl Into<String>, f: impl FnMut() + 'a) -> &mut Self {
        self.add(name.into(), None, Box::new(f))
    }

    /// Adds a case whose call does `elements` things: also reported per
    /// second.
    pub fn bench_elements(
        &mut self,
        name: impl Into<String>,
        elements: u64,
        f: impl FnMut() + 'a,
    ) -> &mut Self {
        self.add(name.into(), Some(elements), Box::new(f))
    }

    fn add(&mut self, name: String, elements: Option<u64>, f: Box<dyn FnMut() + 'a>) -> &mut Self {
        let id = format!("{}/{name}", self.name);
        if self.filters.is_empty() || self.filters.iter().any(|f| id.contains(f.as_str())) {
            self.cases.push((name, elements, f));
        }
        self
    }

    /// Runs the cases, rounds alternating, and prints each one's minimum
    /// and median time per call.
    pub fn finish(mut self) {
        if self.cases.is_empty() {
            return;
        }
        // How many calls make one sample: the first call (a warm-up) tells.
        let mut calls = Vec::new();
        for (_, _, f) in &mut self.cases {
            let t = Instant::now();
            f();
            let once = t.elapsed().max(Duration::from_nanos(1));
            calls.push((self.sample.as_secs_f64() / once.as_secs_f64()).clamp(1.0, 1e6) as u64);
        }
        let mut times: Vec<Vec<f64>> = vec![Vec::new(); self.cases.len()];
        for _ in 0..self.rounds {
            for (k, (_, _, f)) in self.cases.iter_mut().enumerate() {
                let t = Instant::now();
                for _ in 0..calls[k] {
                    f();
                }
                times[k].push(t.elapsed().as_secs_f64() / calls[k] as f64);
            }
        }
        for (k, (name, elements, _)) in self.cases.iter().enumerate() {
            let t = &mut times[k];
            t.sort_by(f64::total_cmp);
            let (min, median) = (t[0], t[t.len() / 2]);
            let per_second = elements
                .map(|e| format!(", {:.0} per second (min)", e as f64 / min))
                .unwrap_or_default();
            println!(
                "{}/{name}: min {} median {} ({} rounds of {} calls){per_second}",
                self.name,
                shown(min),
                shown(median),
                t.len(),
                calls[k]
            );
        }
    }
}

/// A time with its unit.
fn shown(s: f64) -> String {
    if s >= 1.0 {
        format!("{s:.3} s")
    } else if s >= 1e-3 {
        format!("{:.3} ms", s * 1e3)
    } else {
        format!("{:.3} us", s * 1e6)
    }
}
