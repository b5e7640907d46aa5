//! The saved state of a sweep (state.json): a fresh one, its digest, and
//! the checks a state read back must pass before a sweep continues it.
//! Never runs a search, never reads or writes files.

use super::saved::{InputFile, SweepConfig, SweepState};
use super::settings::validate;
use crate::error::{Error, Result};
use crate::scene::{PlacementMode, Scene, SceneOverrides, parse_scene};
use serde::Deserialize;

/// Version 2 added `digest`; 3 the re-ranked results; 4 the GA's greedy
/// first member (`DriverParams::greedy`, `around`); 5 the search over
/// candidates (`search`, `candidate_spacing`, `lattice_seeds`); 6 the
/// progress of a construction under way (`building`); 7 the results rows'
/// measures as the build's `Measures` (`volume`, `localizable_voxels` and
/// `d_lim` added); 8 the words of the glossary (ARCHITECTURE.md): the run
/// in progress's `ga` is `driver`, the driver's `seed` is `warm_start` and
/// its params' `search` is `method`, `seeds` and `lattice_seeds` are
/// `warm_starts` and `lattice_warm_starts`; 9 the digest covers the input
/// files, the finished runs and their warm starts; 10 the markers already
/// installed (`config.existing`, the file among the inputs, the rows'
/// `existing` and `added`); 11 the bracketing of n with `--target`
/// (`bound_checks`, in the digest too) and runs over candidates that return
/// a placement on them (no local search off them: `current.lattice` is
/// gone; the lattice record names both candidate sets). A state of another
/// version is refused, so no field has a default for states saved before
/// it.
pub(crate) const STATE_VERSION: u32 = 11;

/// FNV-1a (64 bits), in hex, of what a sweep continues from and what it
/// has found: the scene text, the settings, the input files' digests, the
/// finished runs' results, their warm starts and the bounds checked (each
/// as its JSON, which
/// reads back to the same text). Not the run in progress, rewritten every
/// second. It catches edits and corruption, not an adversary.
pub fn state_digest(st: &SweepState) -> String {
    fn json<T: serde::Serialize>(v: &T) -> String {
        serde_json::to_string(v).expect("plain data serialises")
    }
    let parts = [
        st.scene_toml.clone(),
        json(&st.config),
        json(&st.inputs),
        json(&st.completed),
        json(&st.warm_starts),
        json(&st.lattice_warm_starts),
        json(&st.bound_checks),
    ];
    fnv(parts.iter().flat_map(|p| p.bytes().chain([0])))
}

/// Sets `st`'s digest to what it holds now: after a run finishes (its
/// result and warm starts kept), before the state is written again.
pub(crate) fn seal(st: &mut SweepState) {
    st.digest = state_digest(st);
}

/// FNV-1a (64 bits) of bytes, in hex: the digest of state.json's contents
/// and of its input files.
fn fnv(bytes: impl IntoIterator<Item = u8>) -> String {
    let h = (bytes.into_iter()).fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    });
    format!("{h:016x}")
}

/// Every file outside the scene text that `scene`'s results depend on, and
/// its digest now (a file that cannot be read has the digest "unreadable"),
/// and the file of the markers already installed (`config.existing`): its
/// markers are in the saved scene, but a sweep continued after the file
/// changed would answer for markers no longer there. The landmarks of a
/// landmarks file and the poses of a route are in the saved scene and
/// config themselves.
pub fn input_files(scene: &Scene, config: &SweepConfig) -> Vec<InputFile> {
    let mut paths: Vec<std::path::PathBuf> = Vec::new();
    if let Some(m) = &scene.map {
        paths.push(m.yaml.clone());
        paths.push(m.meta.image.clone());
    }
    let z = &scene.mount_zones;
    for r in scene.roi.iter().chain(&z.forbidden).chain(&z.allowed) {
        if let crate::scene::RoiShape::Mask(m) = &r.shape {
            paths.push(m.file.clone());
        }
    }
    paths.extend(config.existing.iter().map(std::path::PathBuf::from));
    paths
        .into_iter()
        .map(|p| InputFile {
            digest: std::fs::read(&p).map_or_else(|_| "unreadable".into(), fnv),
            path: p.display().to_string(),
        })
        .collect()
}

/// Reads a saved state from its JSON text (`origin` names it in messages)
/// and checks it: its version, its digest, its scene and settings, and that
/// its counts fit its budget. Every refusal names `origin` and the field.
pub fn parse_state(text: &str, origin: &str) -> Result<SweepState> {
    let not_a_state = |e: serde_json::Error| Error::Parse {
        origin: origin.to_string(),
        line: Some(e.line()),
        message: format!("not a saved optimiser state: {e}"),
    };
    let invalid = |field: &str, message: String| Error::Invalid {
        origin: origin.to_string(),
        field: field.to_string(),
        line: None,
        message,
    };
    // The version first: a state of another version may not read as this
    // one's fields, and the version is what its user needs to hear of.
    #[derive(Deserialize)]
    struct Versioned {
        version: u32,
    }
    let version = serde_json::from_str::<Versioned>(text)
        .map_err(not_a_state)?
        .version;
    if version > STATE_VERSION {
        // Newer: its writer can continue it; starting over would throw
        // its runs away.
        return Err(invalid(
            "version",
            format!(
                "state version {version} was written by a newer locspace-gpu than this one, which reads version {STATE_VERSION}; continue the sweep with that newer version"
            ),
        ));
    }
    if version != STATE_VERSION {
        return Err(invalid(
            "version",
            format!(
                "state version {version} was written by an older locspace-gpu; this one reads only version {STATE_VERSION}: continue the sweep with the version that wrote it, or start it again with --force (which removes its files)"
            ),
        ));
    }
    let st: SweepState = serde_json::from_str(text).map_err(not_a_state)?;
    // Which runs it holds, first: an edit of them names the run.
    check_counts(&st).map_err(|(field, m)| invalid(&field, m))?;
    if st.digest != state_digest(&st) {
        return Err(invalid(
            "digest",
            "does not match what the file holds beside it (the scene, the settings, the input files, the finished runs' results and warm starts): it was edited or damaged, and its results cannot be trusted; restore it, or start the sweep again with --force (which removes its files)".into(),
        ));
    }
    let scene = parse_scene(&st.scene_toml, &st.scene_origin, &SceneOverrides::default())
        .map_err(|e| invalid("scene_toml", format!("the saved scene is not valid: {e}")))?;
    // The scene names its map and masks; a file changed since the sweep
    // began would mix results of two inputs in one folder.
    let now = input_files(&scene, &st.config);
    for (i, was) in st.inputs.iter().enumerate() {
        let is = now.iter().find(|f| f.path == was.path);
        if is.is_none_or(|f| f.digest != was.digest) {
            return Err(invalid(
                &format!("inputs[{i}]"),
                format!(
                    "{} changed (or is gone) since the sweep started: the results so far belong to the old file; restore it, or start the sweep again with --force",
                    was.path
                ),
            ));
        }
    }
    if now.len() != st.inputs.len() {
        return Err(invalid(
            "inputs",
            format!(
                "the saved scene now reads {} input files, the sweep started with {}; start the sweep again with --force",
                now.len(),
                st.inputs.len()
            ),
        ));
    }
    validate(&scene, &st.config).map_err(|e| match e {
        Error::Parameter {
            name,
            value,
            message,
        } => invalid(&format!("config.{name}"), format!("{value}: {message}")),
        e => invalid("config", e.to_string()),
    })?;
    Ok(st)
}

/// The runs of a state agree with its settings: each finished run is one
/// of the configured (n, placement) pairs, once, within the budget, and the
/// run in progress too.
fn check_counts(st: &SweepState) -> std::result::Result<(), (String, String)> {
    let c = &st.config;
    let known = |n: usize, p: PlacementMode| c.landmarks.contains(&n) && c.modes.contains(&p);
    for (i, r) in st.completed.iter().enumerate() {
        let field = format!("completed[{i}]");
        if !known(r.n, r.placement) {
            return Err((
                field,
                format!("n = {} {} is not a run of config", r.n, r.placement),
            ));
        }
        if st.completed[..i]
            .iter()
            .any(|q| q.n == r.n && q.placement == r.placement)
        {
            return Err((
                field,
                format!("n = {} {} is listed twice", r.n, r.placement),
            ));
        }
        if r.evaluations > c.budget || r.landmarks.len() != r.existing + r.n || r.added != r.n {
            return Err((
                field,
                format!(
                    "{} evaluations and {} landmarks ({} installed, {} added) do not fit a budget of {} and n = {}",
                    r.evaluations,
                    r.landmarks.len(),
                    r.existing,
                    r.added,
                    c.budget,
                    r.n
                ),
            ));
        }
    }
    for (i, b) in st.bound_checks.iter().enumerate() {
        if !known(b.n, b.placement) || c.target.is_none() {
            return Err((
                format!("bound_checks[{i}]"),
                format!(
                    "n = {} {} is not a run of config, or config has no target",
                    b.n, b.placement
                ),
            ));
        }
    }
    if let Some(cur) = &st.current {
        let g = &cur.driver;
        let ok = known(cur.n, cur.placement)
            && g.n == cur.n
            && g.budget == c.budget
            && g.population_size == c.population
            && g.evaluations <= g.budget
            && g.population.iter().all(|m| m.genes.len() == g.n)
            && g.building.as_ref().is_none_or(|b| {
                b.n == g.n && b.genes.len() <= g.n && b.spent <= g.budget && g.generation == 0
            });
        if !ok {
            return Err((
                "current".into(),
                format!(
                    "the run in progress (n = {}, {} evaluations of {}, population {}) does not fit config (budget {}, population {})",
                    g.n, g.evaluations, g.budget, g.population_size, c.budget, c.population
                ),
            ));
        }
    }
    Ok(())
}

/// A fresh state for a scene and configuration, its search resolved
/// (`auto` is never saved: [`SweepConfig::resolved_search`]).
pub fn new_state(scene: &Scene, config: SweepConfig) -> SweepState {
    let config = SweepConfig {
        search: config.resolved_search(),
        ..config
    };
    let inputs = input_files(scene, &config);
    let mut st = SweepState {
        version: STATE_VERSION,
        scene_origin: scene.origin.clone(),
        digest: String::new(),
        scene_toml: scene.to_toml(),
        config,
        completed: Vec::new(),
        current: None,
        warm_starts: Vec::new(),
        lattice_warm_starts: Vec::new(),
        bound_checks: Vec::new(),
        inputs,
    };
    seal(&mut st);
    st
}

#[cfg(test)]
mod tests {
    /// The published FNV-1a 64 test vectors, so that a digest saved in a
    /// state.json reads back equal.
    #[test]
    fn fnv_is_fnv1a_64() {
        assert_eq!(super::fnv(*b""), "cbf29ce484222325");
        assert_eq!(super::fnv(*b"a"), "af63dc4c8601ec8c");
        assert_eq!(super::fnv(*b"foobar"), "85944171f73967e8");
    }
}
