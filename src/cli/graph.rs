//! `locspace-gpu graph`: the region graph of L (paper section 4.1).

use anyhow::Result;
use clap::Args;
use locspace::graph::RegionGraph;
use locspace::output::pictures::write_graph_layer;
use std::path::PathBuf;

#[derive(Args)]
pub struct GraphArgs {
    #[command(flatten)]
    pub scene: super::SceneArgs,
    #[command(flatten)]
    pub backend: super::BackendArgs,
    /// Output folder (default out/graph-<scene>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Orientation (degrees) of the layer whose partition is drawn; default:
    /// the layer with the most regions.
    #[arg(long = "layer-deg")]
    pub layer_deg: Option<f64>,
}

pub fn run(a: GraphArgs) -> Result<i32> {
    let scene = a.scene.load()?;
    let engine = a.backend.engine(&scene)?;
    let build = engine.build(&scene.landmark_positions(), scene.optimize.min_distance)?;
    let t = std::time::Instant::now();
    let rg = RegionGraph::build(&build.layers, &build.localizable)?;
    let secs = t.elapsed().as_secs_f64();
    let sum = rg.summary();
    let g = &engine.env.grid;
    let layer = match a.layer_deg {
        Some(d) => g.layer_of(d.to_radians()),
        None => {
            let mut per = vec![0usize; g.layers];
            for r in rg.graph.node_weights() {
                per[r.layer as usize] += 1;
            }
            (0..g.layers)
                .max_by_key(|&k| (per[k], usize::MAX - k))
                .unwrap_or(0)
        }
    };
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from(format!("out/graph-{}", a.scene.stem())));
    std::fs::create_dir_all(&out).map_err(|source| locspace::Error::Io {
        path: out.clone(),
        action: "cannot create output folder",
        source,
    })?;
    let pic = out.join(format!("graph_layer_{layer:03}.png"));
    write_graph_layer(&pic, &scene, g, &engine.env.free, &rg, layer)?;
    let json = serde_json::json!({
        "scene": scene.name,
        "nodes": sum.nodes,
        "edges": sum.edges,
        "edges_in_layer": sum.edges_in_layer,
        "edges_between_layers": sum.edges_between_layers,
        "components": sum.components,
        "voxel_components": build.measures.components,
        "distinct_landmark_sets": sum.distinct_landmark_sets,
        "layer_drawn": layer,
        "seconds": secs,
    });
    let jp = out.join("graph.json");
    std::fs::write(&jp, serde_json::to_string_pretty(&json)? + "\n").map_err(|source| {
        locspace::Error::Io {
            path: jp.clone(),
            action: "cannot write",
            source,
        }
    })?;
    println!("scene       {} ({})", scene.name, scene.origin);
    println!(
        "graph       {} nodes (regions), {} edges ({} in a layer, {} between layers), {} landmark sets",
        sum.nodes,
        sum.edges,
        sum.edges_in_layer,
        sum.edges_between_layers,
        sum.distinct_landmark_sets
    );
    println!(
        "components  {} in the graph, {} voxel components of L{}",
        sum.components,
        build.measures.components,
        if sum.components == build.measures.components {
            " (equal, as they must be)"
        } else {
            " (MISMATCH)"
        }
    );
    println!("time        graph {secs:.3}s");
    println!("wrote       {} and {}", jp.display(), pic.display());
    if sum.components != build.measures.components {
        anyhow::bail!("graph components differ from voxel components");
    }
    Ok(0)
}
