//! `locspace-gpu graph`: the region graph of L (paper section 4.1).

use anyhow::Result;
use clap::Args;
use locspace::graph::RegionGraph;
use locspace::output::files::GraphFile;
use locspace::output::pictures::write_graph_layer;
use locspace::output::write_json;

#[derive(Args)]
pub struct GraphArgs {
    #[command(flatten)]
    pub scene: super::SceneArgs,
    #[command(flatten)]
    pub backend: super::BackendArgs,
    #[command(flatten)]
    pub out: super::OutArgs,
    /// Orientation (degrees) of the layer whose partition is drawn; default:
    /// the layer with the most regions.
    #[arg(long = "layer-deg", value_parser = super::finite, allow_hyphen_values = true)]
    pub layer_deg: Option<f64>,
}

pub fn run(a: GraphArgs) -> Result<i32> {
    let scene = a.scene.load()?;
    let generation = a.out.begin("graph", "graph", &a.scene, false)?;
    let engine = a.backend.engine(&scene)?;
    let build = engine.build(&scene.landmark_positions(), scene.optimize.min_distance)?;
    let t = std::time::Instant::now();
    let rg = RegionGraph::build(&build.layers, &build.localizable)?;
    let secs = t.elapsed().as_secs_f64();
    let sum = rg.summary();
    let g = &build.grid;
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
    let map = locspace::map::backdrop::for_map(scene.map.as_ref())?;
    let ((jp, pic), _) = generation.write(|s| {
        let pic = s.path().join(format!("graph_layer_{layer:03}.png"));
        write_graph_layer(&pic, &scene, g, &build.free, &rg, layer, map.as_ref())?;
        let jp = s.path().join("graph.json");
        write_json(
            &jp,
            &GraphFile {
                scene: &scene.name,
                summary: &sum,
                voxel_components: build.components.count,
                layer_drawn: layer,
                seconds: secs,
            },
        )?;
        Ok((s.final_path(&jp), s.final_path(&pic)))
    })?;
    outln!("scene       {} ({})", scene.name, scene.origin);
    outln!(
        "graph       {} nodes (regions), {} edges ({} in a layer, {} between layers), {} landmark sets",
        sum.nodes,
        sum.edges,
        sum.edges_in_layer,
        sum.edges_between_layers,
        sum.distinct_landmark_sets
    );
    outln!(
        "components  {} in the graph, {} voxel components of L{}",
        sum.components,
        build.components.count,
        if sum.components == build.components.count {
            " (equal, as they must be)"
        } else {
            " (MISMATCH)"
        }
    );
    outln!("time        graph {secs:.3}s");
    outln!("wrote       {} and {}", jp.display(), pic.display());
    if sum.components != build.components.count {
        anyhow::bail!("graph components differ from voxel components");
    }
    Ok(0)
}
