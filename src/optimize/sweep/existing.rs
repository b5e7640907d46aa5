//! Markers already installed (`optimize --existing`, DESIGN.md 8): a
//! sweep's scene holds them as its `[[landmarks]]` and its config names
//! their file ([`SweepConfig::existing`]). How many a sweep keeps, and what
//! its user is told of them before the work: those standing where the
//! mount zones allow no marker (kept: they are installed), and those closer
//! than d_lim to one another (kept as they are; the markers added keep
//! d_lim from each). Never searches, never prints.

use super::saved::SweepConfig;
use crate::fmt::short;
use crate::scene::Scene;

/// The markers already installed that a sweep keeps (`--existing`: the
/// scene's landmarks; else none).
pub fn existing_count(scene: &Scene, c: &SweepConfig) -> usize {
    match c.existing {
        Some(_) => scene.landmarks.len(),
        None => 0,
    }
}

/// The warnings (first) and notes on the markers already installed, one
/// line each, naming the file, the marker (its label: its name, else
/// `L<b>` for the b-th data line, and its position) and why: a marker
/// where the mount zones allow none, a pair closer than d_lim. Empty
/// without `--existing`.
pub fn existing_notes(scene: &Scene, c: &SweepConfig) -> Vec<String> {
    let Some(file) = &c.existing else {
        return Vec::new();
    };
    let at = |b: usize| {
        let p = scene.landmarks[b].pos;
        format!(
            "{} at ({}, {})",
            scene.landmark_label(b),
            short(p.x),
            short(p.y)
        )
    };
    let mut lines: Vec<String> = (0..scene.landmarks.len())
        .filter_map(|b| {
            let why = scene.mount_zones.why_not(scene.landmarks[b].pos)?;
            Some(format!(
                "warning: {file}: existing marker {} {why}: kept, as installed (no marker is added there)",
                at(b)
            ))
        })
        .collect();
    if let Some(d) = c.d_lim {
        let pos = scene.landmark_positions();
        for b in 0..pos.len() {
            for a in 0..b {
                let gap = pos[a].distance(pos[b]);
                if gap < d {
                    lines.push(format!(
                        "note: {file}: existing markers {} and {} are {} apart, closer than d_lim = {}: both kept as installed (the markers added keep d_lim from every marker)",
                        at(a),
                        at(b),
                        short(gap),
                        short(d)
                    ));
                }
            }
        }
    }
    lines
}
