//! Where landmarks may go: the search space of one placement mode, with
//! sampling and mutation moves. Inside: anywhere in the closed W (uniform by
//! rejection in the bounding box, sometimes on a wall). Border: the boundary
//! of W (outer ring and obstacles) parametrised by arc length.
//!
//! Every position handed out is snapped exactly as a scene file's landmark
//! would be ([`Scene::with_landmarks`]), so a placement written as a scene
//! and built again gives the same footprints.

use super::rng::Rng;
use crate::error::{Error, Result};
use crate::scene::{Placement, Scene};
use glam::DVec2;
use serde::{Deserialize, Serialize};

/// One landmark of a candidate: its position, and its arc length along the
/// boundary in border mode (what border mutations move).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gene {
    pub x: f64,
    pub y: f64,
    pub s: Option<f64>,
}

impl Gene {
    pub fn pos(&self) -> DVec2 {
        DVec2::new(self.x, self.y)
    }
}

/// Validates and snaps a landmark position as [`Scene::with_landmarks`]
/// does, repeated until it no longer moves: snapping a point near a wall may
/// move it by an ulp each time it is applied, and a placement written to a
/// scene file is snapped again when the file is read, so only a fixed point
/// reads back as the very position that was scored.
pub fn snap(scene: &Scene, p: DVec2) -> Result<DVec2> {
    let mut q = scene.with_landmarks(&[p])?.landmarks[0].pos;
    for _ in 0..8 {
        let r = scene.with_landmarks(&[q])?.landmarks[0].pos;
        if r == q {
            return Ok(q);
        }
        q = r;
    }
    Ok(q)
}

/// The search space of one placement on one scene. `Placement::Both`
/// stands for two runs ([`Placement::modes`]); a space of its own it searches
/// as `Inside`, which contains the border.
pub struct Space<'a> {
    pub scene: &'a Scene,
    pub mode: Placement,
    lo: DVec2,
    hi: DVec2,
    perimeter: f64,
    /// Larger side of the bounding box: the scale of mutation steps.
    extent: f64,
}

/// Probability that an inside mutation jumps onto a wall.
const WALL_JUMP: f64 = 0.15;
/// Probability that a mutation jumps anywhere rather than stepping.
const JUMP: f64 = 0.25;
/// Step sizes, as fractions of the extent; one is drawn per move.
const STEPS: [f64; 3] = [0.01, 0.04, 0.15];

impl<'a> Space<'a> {
    pub fn new(scene: &'a Scene, mode: Placement) -> Space<'a> {
        let (lo, hi) = scene.workspace.bbox();
        Space {
            scene,
            mode,
            lo,
            hi,
            perimeter: scene.workspace.perimeter(),
            extent: (hi - lo).max_element(),
        }
    }

    /// Snaps a position like a scene file's landmark (see [`snap`]).
    pub fn snap(&self, p: DVec2) -> Result<DVec2> {
        snap(self.scene, p)
    }

    fn border_gene(&self, s: f64) -> Result<Gene> {
        let s = s.rem_euclid(self.perimeter);
        let p = self.snap(self.scene.workspace.point_at_arc_length(s))?;
        Ok(Gene {
            x: p.x,
            y: p.y,
            s: Some(s),
        })
    }

    fn inside_gene(&self, p: DVec2) -> Result<Gene> {
        let p = self.snap(p)?;
        Ok(Gene {
            x: p.x,
            y: p.y,
            s: None,
        })
    }

    /// A uniform point of W (rejection in the bounding box).
    fn uniform_in_w(&self, rng: &mut Rng) -> Result<DVec2> {
        for _ in 0..10_000 {
            let p = DVec2::new(
                rng.range(self.lo.x, self.hi.x),
                rng.range(self.lo.y, self.hi.y),
            );
            if self.scene.workspace.contains(p) {
                return Ok(p);
            }
        }
        Err(Error::Internal(format!(
            "{}: no point of the workspace found in 10000 draws in its bounding box (a validated workspace has a positive area)",
            self.scene.origin
        )))
    }

    /// A random landmark of this mode.
    pub fn sample(&self, rng: &mut Rng) -> Result<Gene> {
        match self.mode {
            Placement::Border => self.border_gene(rng.range(0.0, self.perimeter)),
            Placement::Inside | Placement::Both => {
                if rng.chance(WALL_JUMP) {
                    let s = rng.range(0.0, self.perimeter);
                    self.inside_gene(self.scene.workspace.point_at_arc_length(s))
                } else {
                    let p = self.uniform_in_w(rng)?;
                    self.inside_gene(p)
                }
            }
        }
    }

    /// A random placement of n landmarks.
    pub fn sample_placement(&self, n: usize, rng: &mut Rng) -> Result<Vec<Gene>> {
        (0..n).map(|_| self.sample(rng)).collect()
    }

    /// Moves one landmark a little (a step of a random scale) or jumps it.
    pub fn mutate(&self, g: &Gene, rng: &mut Rng) -> Result<Gene> {
        if rng.chance(JUMP) {
            return self.sample(rng);
        }
        let sigma = STEPS[rng.below(STEPS.len())] * self.extent;
        self.step(g, sigma, rng)
    }

    fn step(&self, g: &Gene, sigma: f64, rng: &mut Rng) -> Result<Gene> {
        match self.mode {
            Placement::Border => {
                let s = g.s.unwrap_or(0.0);
                self.border_gene(s + sigma * rng.normal())
            }
            Placement::Inside | Placement::Both => {
                for _ in 0..16 {
                    let p = g.pos() + DVec2::new(rng.normal(), rng.normal()) * sigma;
                    if self.scene.workspace.contains(p) {
                        return self.inside_gene(p);
                    }
                }
                self.sample(rng)
            }
        }
    }
}
