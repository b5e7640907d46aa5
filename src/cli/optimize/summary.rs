//! The summary's lines on the searches over candidates and on a
//! `--target` sweep: the bound table, the n tried, the target's line.

use locspace::scene::PlacementMode;

/// The table of the runs' searches over candidates (`None` without
/// one), by n: n, value on the scene's grid, the search's placement's value
/// on the search grid, the row's bound on the scene's grid (over the
/// bound's candidates), the gap between bound and value, and seconds; the
/// n whose bound was only checked (`--target`, no row) have their bound
/// alone; then the bound's scope, once.
pub fn bound_table(
    results: &[locspace::optimize::sweep::RunResult],
    checks: &[locspace::optimize::sweep::BoundCheck],
    target: Option<f64>,
    metres: bool,
) -> Option<String> {
    let short = locspace::fmt::short;
    let first = results
        .iter()
        .find_map(|r| r.lattice.as_ref().map(|l| (r, l)))?;
    let mut lines = vec![format!(
        "{:>3} {:<7} {:>9} {:>12} {:>9} {:>7} {:>8}",
        "n", "placing", "value", "search-grid", "bound", "gap%", "seconds"
    )];
    let mut rows: Vec<(usize, u8, String)> = Vec::new();
    for r in results {
        let (Some(l), Some(bound)) = (&r.lattice, r.bound) else {
            continue;
        };
        let gap = if l.optimal && r.search_grid == r.reported_grid {
            "optimal".to_string()
        } else if bound > 0.0 {
            format!("{:.1}", 100.0 * (bound - r.value) / bound)
        } else {
            "0.0".to_string()
        };
        let line = format!(
            "{:>3} {:<7} {:>9.4} {:>12.4} {:>9.4} {:>7} {:>8.1}",
            r.n,
            r.placement.name(),
            r.value,
            l.value,
            bound,
            gap,
            r.seconds
        );
        rows.push((r.n, r.placement as u8, line));
    }
    for c in checks {
        // A row's own bound supersedes its check's.
        if (results.iter()).any(|r| r.n == c.n && r.placement == c.placement) {
            continue;
        }
        let ruled = target.is_some_and(|x| c.bound < x);
        let line = format!(
            "{:>3} {:<7} {:>9} {:>12} {:>9.4} {:>7} {:>8}  {}",
            c.n,
            c.placement.name(),
            "-",
            "-",
            c.bound,
            "-",
            "-",
            if ruled {
                "(bound checked: below the target, not searched)"
            } else {
                "(bound checked)"
            }
        );
        rows.push((c.n, c.placement as u8, line));
    }
    rows.sort_by_key(|r| (r.0, r.1));
    lines.extend(rows.into_iter().map(|r| r.2));
    let (r, l) = first;
    let [nx, ny, _] = r.reported_grid;
    lines.push(format!(
        "bound: an upper bound on what any n of the {} candidate positions ({} corners, every {}{}) score on this grid ({nx} x {ny} cells, where value is judged); the returned placement lies on those positions, so its value is at most its bound",
        l.candidates,
        l.corners,
        short(l.spacing),
        if metres { " m" } else { "" },
    ));
    Some(lines.join("\n"))
}

/// The n tried, in words.
pub fn state_range(results: &[locspace::optimize::sweep::RunResult]) -> String {
    let lo = results.iter().map(|r| r.n).min().unwrap_or(0);
    let hi = results.iter().map(|r| r.n).max().unwrap_or(0);
    if lo == hi {
        format!("n = {lo}")
    } else {
        format!("n = {lo}..{hi}")
    }
}

/// The summary's line on a `--target` sweep (`metres`: the scene's units
/// are metres, a map's).
pub fn target_line(
    t: &locspace::optimize::sweep::TargetOutcome,
    tried: &str,
    results: &[locspace::optimize::sweep::RunResult],
    metres: bool,
) -> String {
    let short = locspace::fmt::short;
    let installed = results.iter().map(|r| r.existing).max().unwrap_or(0);
    let markers = |n: usize| match installed {
        0 => format!("n = {n} landmarks"),
        e => format!("n = {n} markers added to the {e} installed"),
    };
    let line = match t.fewest {
        Some(n) => format!(
            "target      {} >= {} reached with {} ({} placement, {}: {})",
            t.objective.name(),
            short(t.value),
            markers(n),
            t.best_mode.name(),
            short(t.best_value),
            t.scene_file
        ),
        None => format!(
            "target      NOT REACHED: {} >= {} with none of {tried}; the best was {} with n = {} ({}, {}); try more landmarks or a lower target",
            t.objective.name(),
            short(t.value),
            short(t.best_value),
            t.best_n,
            t.best_mode.name(),
            t.scene_file
        ),
    };
    if !t.bounded {
        return line;
    }
    let Some(scope) = bound_scope(results, metres) else {
        return line;
    };
    let found = match t.fewest {
        Some(n) => format!("; {n} found"),
        None => String::new(),
    };
    let added = match installed {
        0 => String::new(),
        e => format!(" added to the {e} installed"),
    };
    match t.lower_bound_n {
        Some(lb) => format!(
            "{line}\nbound       no placement of fewer than {lb} markers{added} on {scope} reaches {} on this grid{found}",
            short(t.value)
        ),
        None => format!(
            "{line}\nbound       no placement of at most {} markers{added} on {scope} reaches {} on this grid",
            (results.iter().map(|r| r.n))
                .chain(t.bound_checks.iter().map(|c| c.n))
                .max()
                .unwrap_or(0),
            short(t.value)
        ),
    }
}

/// "these 5013 wall positions (every 0.1 m)": the candidates the rows'
/// bounds cover (on the scene's grid, [`locspace::optimize::sweep`]) and
/// the returned placements lie on, in the user's words (with both
/// placements, each mode's count).
fn bound_scope(results: &[locspace::optimize::sweep::RunResult], metres: bool) -> Option<String> {
    let mut sets: Vec<(PlacementMode, usize, f64)> = Vec::new();
    for r in results {
        if let Some(l) = &r.lattice
            && !sets.iter().any(|s| s.0 == r.placement)
        {
            sets.push((r.placement, l.candidates, l.spacing));
        }
    }
    let every = |s: f64| {
        format!(
            "every {}{}",
            locspace::fmt::short(s),
            if metres { " m" } else { "" }
        )
    };
    Some(match sets[..] {
        [] => return None,
        [(PlacementMode::Border, c, s)] => format!("these {c} wall positions ({})", every(s)),
        [(PlacementMode::Inside, c, s)] => {
            format!("these {c} positions ({} along the walls)", every(s))
        }
        _ => {
            let each: Vec<String> = (sets.iter())
                .map(|(m, c, s)| format!("{c} {}, {}", m.name(), every(*s)))
                .collect();
            format!("these candidate positions ({})", each.join("; "))
        }
    })
}
