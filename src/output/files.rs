//! The JSON files and lines the tool writes besides report.json and
//! meta.json ([`super::export`]) and the optimiser's files
//! ([`super::sweep`]): one `Serialize` type per file, its fields documented
//! in docs/DESIGN.md section 8. Nothing here computes; the types borrow the
//! results they describe.

use crate::graph::GraphSummary;
use crate::measures::Measures;
use crate::planner::{NoPath, NoPathKind, Plan, Segment, Waypoint};
use glam::DVec2;
use serde::Serialize;

/// graph.json: the region graph's counts (paper section 4.1).
#[derive(Serialize)]
pub struct GraphFile<'a> {
    /// The scene's name.
    pub scene: &'a str,
    /// Nodes (regions), edges (in a layer, between layers), components and
    /// distinct landmark sets.
    #[serde(flatten)]
    pub summary: &'a GraphSummary,
    /// Components of L counted on the voxels; equal to `components`.
    pub voxel_components: usize,
    /// The layer whose partition graph_layer_KKK.png draws.
    pub layer_drawn: usize,
    /// Seconds spent building the graph.
    pub seconds: f64,
}

/// plan.json: a trajectory, or why there is none.
#[derive(Serialize)]
#[serde(untagged)]
pub enum PlanFile<'a> {
    /// A path: `found` is true, the rest is [`Plan`].
    Found {
        found: bool,
        #[serde(flatten)]
        plan: &'a Plan,
    },
    /// No reliable path (and no blind one asked for): `found` and `reliable`
    /// are false, `waypoints` and `segments` empty.
    NoPath {
        found: bool,
        reliable: bool,
        kind: NoPathKind,
        reason: &'a str,
        waypoints: [Waypoint; 0],
        segments: [Segment; 0],
    },
}

impl<'a> PlanFile<'a> {
    pub fn found(plan: &'a Plan) -> PlanFile<'a> {
        PlanFile::Found { found: true, plan }
    }

    pub fn no_path(np: &'a NoPath) -> PlanFile<'a> {
        PlanFile::NoPath {
            found: false,
            reliable: false,
            kind: np.kind,
            reason: &np.reason,
            waypoints: [],
            segments: [],
        }
    }
}

/// One line of `evaluate`'s output: a placement and its measures, or why
/// the input line was refused.
#[derive(Serialize)]
#[serde(untagged)]
pub enum EvaluationLine<'a> {
    Scored {
        /// The input line (1-based), when reading placements.
        #[serde(skip_serializing_if = "Option::is_none")]
        line: Option<usize>,
        /// The input's `id`, echoed.
        #[serde(skip_serializing_if = "Option::is_none")]
        id: Option<&'a serde_json::Value>,
        /// The positions scored (snapped onto walls as a scene's would be).
        landmarks: Vec<[f64; 2]>,
        /// The measures of docs/DESIGN.md section 4, without the list of
        /// components (one line per placement stays short).
        #[serde(flatten)]
        measures: Box<Measures>,
    },
    Refused {
        line: usize,
        /// What is wrong with the line, and what would be valid.
        error: String,
    },
}

impl<'a> EvaluationLine<'a> {
    pub fn scored(
        line: Option<usize>,
        id: Option<&'a serde_json::Value>,
        positions: &[DVec2],
        measures: &Measures,
    ) -> EvaluationLine<'a> {
        EvaluationLine::Scored {
            line,
            id,
            landmarks: positions.iter().map(|p| [p.x, p.y]).collect(),
            measures: Box::new(Measures {
                component_list: Vec::new(),
                ..measures.clone()
            }),
        }
    }
}
