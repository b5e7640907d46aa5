//! The region graph (paper section 4.1): node sets partition L, regions are
//! 4-connected with one landmark set, every edge joins face-adjacent voxels
//! (and every face adjacency between regions is an edge), and the graph's
//! components are the voxel components.

use crate::common::{crowded, random_scene};
use locspace::graph::{NO_REGION, RegionGraph};
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use petgraph::graph::NodeIndex;
use std::collections::HashSet;

fn check(scene: &Scene) -> usize {
    let e = Engine::new(scene, BackendChoice::Cpu, None).unwrap();
    let b = e.build(&scene.landmark_positions(), None).unwrap();
    let rg = RegionGraph::build(&b.layers, &b.localizable).unwrap();
    let g = *e.grid();
    let (nx, ny, t, cells) = (g.nx, g.ny, g.layers, g.cells());
    let sets = b.layers.sets.as_ref().unwrap();
    // Partition: exactly the localizable voxels carry a region; counts add up.
    let mut count = vec![0u64; rg.graph.node_count()];
    for (x, &l) in rg.labels.iter().enumerate() {
        assert_eq!(l != NO_REGION, b.localizable[x] != 0, "voxel {x}");
        if l != NO_REGION {
            let r = rg.graph[NodeIndex::new(l as usize)];
            assert_eq!(r.layer as usize, x / cells);
            assert_eq!(r.set, sets.key(x));
            count[l as usize] += 1;
        }
    }
    for (n, r) in rg.graph.node_weights().enumerate() {
        assert_eq!(count[n], r.voxels);
        assert_eq!(rg.labels[r.seed as usize] as usize, n);
    }
    // Each region is 4-connected: a flood from its seed reaches all of it.
    let mut seen = vec![false; g.voxels()];
    for (n, r) in rg.graph.node_weights().enumerate() {
        let mut stack = vec![r.seed as usize];
        seen[r.seed as usize] = true;
        let mut reached = 0;
        while let Some(x) = stack.pop() {
            reached += 1;
            let (i, j) = ((x / nx) % ny, x % nx);
            let mut nb = vec![];
            if j > 0 {
                nb.push(x - 1);
            }
            if j + 1 < nx {
                nb.push(x + 1);
            }
            if i > 0 {
                nb.push(x - nx);
            }
            if i + 1 < ny {
                nb.push(x + nx);
            }
            for y in nb {
                if !seen[y] && rg.labels[y] as usize == n {
                    seen[y] = true;
                    stack.push(y);
                }
            }
        }
        assert_eq!(reached, r.voxels, "region {n} is not 4-connected");
    }
    // Edges: exactly the pairs of regions with face-adjacent voxels.
    let mut adjacent = HashSet::new();
    for x in 0..g.voxels() {
        let a = rg.labels[x];
        if a == NO_REGION {
            continue;
        }
        let (k, i, j) = (x / cells, (x / nx) % ny, x % nx);
        let mut nb = vec![((k + 1) % t) * cells + i * nx + j];
        if j + 1 < nx {
            nb.push(x + 1);
        }
        if i + 1 < ny {
            nb.push(x + nx);
        }
        for y in nb {
            let bl = rg.labels[y];
            if bl != NO_REGION && bl != a {
                adjacent.insert((a.min(bl), a.max(bl)));
            }
        }
    }
    let edges: HashSet<(u32, u32)> = rg
        .graph
        .edge_indices()
        .map(|e| {
            let (a, b) = rg.graph.edge_endpoints(e).unwrap();
            let (a, b) = (a.index() as u32, b.index() as u32);
            (a.min(b), a.max(b))
        })
        .collect();
    assert_eq!(edges.len(), rg.graph.edge_count(), "duplicate edges");
    assert_eq!(edges, adjacent);
    // Two regions of one layer that touch have different landmark sets
    // (else they would be one region).
    for &(a, bb) in &edges {
        let (ra, rb) = (
            rg.graph[NodeIndex::new(a as usize)],
            rg.graph[NodeIndex::new(bb as usize)],
        );
        if ra.layer == rb.layer {
            assert_ne!(ra.set, rb.set);
            assert!(sets.members_of(ra.set).ne(sets.members_of(rb.set)));
        } else {
            let d = (ra.layer as usize + t - rb.layer as usize) % t;
            assert!(d == 1 || d == t - 1);
        }
    }
    // Components equal the voxel components.
    assert_eq!(
        Some(rg.components()),
        b.measures.components,
        "{}",
        scene.origin
    );
    assert_eq!(rg.summary().components, b.components.count);
    rg.graph.node_count()
}

#[test]
fn graph_invariants_on_random_scenes() {
    let mut nodes = 0;
    for seed in 0..25 {
        nodes += check(&random_scene(500 + seed, 40));
    }
    assert!(nodes > 500);
}

#[test]
fn graph_invariants_beyond_64_landmarks() {
    // Sets of 100 and 200 landmarks: two and four words; regions still
    // split exactly where the set changes.
    for (seed, n) in [(31, 100), (32, 200)] {
        let scene = crowded(seed, 32, n);
        assert_eq!(scene.landmarks.len(), n);
        assert!(check(&scene) > 0, "{n} landmarks");
    }
}

#[test]
fn graph_invariants_on_shipped_scenes() {
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let ov = SceneOverrides {
                resolution: Some(48),
                ..Default::default()
            };
            let scene = Scene::load(&path, &ov).unwrap();
            assert!(check(&scene) > 0, "{}", path.display());
        }
    }
}

#[test]
fn graph_command_writes_counts_and_picture() {
    let dir = tempfile::tempdir().unwrap();
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/corridor.toml");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_locspace-gpu"))
        .args([
            "graph",
            scene,
            "--backend",
            "cpu",
            "--resolution",
            "64",
            "--layer-deg",
            "0",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("(equal, as they must be)"), "{text}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("graph.json")).unwrap())
            .unwrap();
    assert_eq!(v["components"], v["voxel_components"]);
    assert!(v["nodes"].as_u64().unwrap() > 0);
    assert!(v["edges"].as_u64().unwrap() > 0);
    assert_eq!(v["layer_drawn"], 0);
    assert!(dir.path().join("graph_layer_000.png").is_file());
}
