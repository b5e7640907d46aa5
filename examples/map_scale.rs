//! The scale bench of the map issue: a synthetic 30 x 50 m warehouse map at
//! 0.05 m per pixel (620 x 1020 pixels: racks in rows with 3 m aisles,
//! pillars, rough wall faces, speckle noise, so its exact outline has
//! thousands of edges) with 100 landmarks on rack faces and walls, built at
//! the cell sizes given, with the engine's stage times and the process's
//! peak memory.
//!
//! ```text
//! cargo run --release --example map_scale                 # 0.05 m cells, CPU
//! cargo run --release --example map_scale -- 0.1          # 0.1 m cells
//! cargo run --release --example map_scale -- 0.1 --simplify 0.05
//! cargo run --release --example map_scale -- 0.05 --gpu   # the GPU path
//! cargo run --release --example map_scale -- --write DIR  # only write the map and scene
//! ```
//!
//! One build per process, so that the peak memory (VmHWM) is the build's.

use locspace::optimize::Rng;
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::path::{Path, PathBuf};
use std::time::Instant;

const RES: f64 = 0.05;
const W: usize = 620;
const H: usize = 1020;
const ORIGIN: [f64; 2] = [-0.5, -0.5];
const FREE: u8 = 254;
const OCCUPIED: u8 = 0;
const UNKNOWN: u8 = 205;

struct Map(Vec<u8>);

impl Map {
    fn px(v: f64, o: f64) -> usize {
        (((v - o) / RES).round().max(0.0) as usize).min(W.max(H))
    }

    fn rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, v: u8) {
        let (c0, c1) = (Self::px(x0, ORIGIN[0]), Self::px(x1, ORIGIN[0]).min(W));
        let (r0, r1) = (Self::px(y0, ORIGIN[1]), Self::px(y1, ORIGIN[1]).min(H));
        for y in r0..r1 {
            for x in c0..c1 {
                self.0[y * W + x] = v;
            }
        }
    }
}

/// Racks 1 m deep in two columns, a row every 4 m: (x0, y0, x1, y1).
fn racks() -> Vec<[f64; 4]> {
    let mut v = Vec::new();
    for r in 0..11 {
        let y = 3.0 + 4.0 * r as f64;
        v.push([2.0, y, 13.0, y + 1.0]);
        v.push([16.5, y, 28.0, y + 1.0]);
    }
    v
}

/// 100 landmarks: two on each long face of every rack (88), twelve on the
/// hall's walls.
fn landmarks() -> Vec<[f64; 2]> {
    let mut v = Vec::new();
    for [x0, y0, x1, y1] in racks() {
        for f in [0.25, 0.75] {
            let x = ((x0 + (x1 - x0) * f) / RES).round() * RES;
            v.push([x, y0]);
            v.push([x, y1]);
        }
    }
    for k in 0..6 {
        let y = 4.0 + 8.0 * k as f64 + 1.5;
        v.push([0.0, y]);
        v.push([30.0, y]);
    }
    v
}

fn near(lms: &[[f64; 2]], x: usize, y: usize) -> bool {
    let p = [
        ORIGIN[0] + (x as f64 + 0.5) * RES,
        ORIGIN[1] + (y as f64 + 0.5) * RES,
    ];
    lms.iter().any(|l| (p[0] - l[0]).hypot(p[1] - l[1]) < 0.25)
}

fn draw() -> Map {
    let mut m = Map(vec![UNKNOWN; W * H]);
    m.rect(-0.2, -0.2, 30.2, 50.2, OCCUPIED);
    m.rect(0.0, 0.0, 30.0, 50.0, FREE);
    for [x0, y0, x1, y1] in racks() {
        m.rect(x0, y0, x1, y1, OCCUPIED);
        m.rect(x0 + 0.1, y0 + 0.1, x1 - 0.1, y1 - 0.1, UNKNOWN);
    }
    for k in 0..6 {
        let y = 1.0 + 8.0 * k as f64;
        for x in [14.75, 29.0] {
            m.rect(x - 0.2, y - 0.2, x + 0.2, y + 0.2, OCCUPIED);
        }
    }
    let lms = landmarks();
    let mut rng = Rng::new(7);
    let snapshot = m.0.clone();
    let at = |x: usize, y: usize| snapshot[y * W + x];
    for y in 1..H - 1 {
        for x in 1..W - 1 {
            if at(x, y) != FREE || near(&lms, x, y) {
                continue;
            }
            let by_wall = [(1i64, 0i64), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, -1)]
                .iter()
                .any(|&(dx, dy)| {
                    at((x as i64 + dx) as usize, (y as i64 + dy) as usize) == OCCUPIED
                });
            if by_wall && rng.below(40) == 0 {
                m.0[y * W + x] = OCCUPIED;
            }
        }
    }
    for k in 0..600 {
        let (x, y) = (1 + rng.below(W - 2), 1 + rng.below(H - 2));
        if m.0[y * W + x] == FREE && !near(&lms, x, y) {
            m.0[y * W + x] = if k % 4 == 0 { UNKNOWN } else { OCCUPIED };
        }
    }
    m
}

/// Writes big.pgm, big.yaml and big.toml (landmarks included) into `dir`;
/// returns the scene's path.
fn write(dir: &Path, simplify: Option<f64>) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let m = draw();
    let mut pgm = format!("P5\n{W} {H}\n255\n").into_bytes();
    for y in (0..H).rev() {
        pgm.extend_from_slice(&m.0[y * W..(y + 1) * W]);
    }
    std::fs::write(dir.join("big.pgm"), pgm)?;
    std::fs::write(
        dir.join("big.yaml"),
        format!(
            "image: big.pgm\nresolution: {RES}\norigin: [{:?}, {:?}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            ORIGIN[0], ORIGIN[1]
        ),
    )?;
    let mut toml = String::from(
        "name = \"30 x 50 m warehouse (scale bench)\"\n[workspace]\nmap = \"big.yaml\"\n",
    );
    if let Some(s) = simplify {
        toml.push_str(&format!("simplify = {s:?}\n"));
    }
    toml.push_str("[sensor]\nrange = 10.0\nfov_deg = 180.0\nmin_landmarks = 2\n[grid]\ncell_size = 0.05\ntheta_step_deg = 5.0\n");
    for [x, y] in landmarks() {
        toml.push_str(&format!("[[landmarks]]\nx = {x:?}\ny = {y:?}\n"));
    }
    let path = dir.join("big.toml");
    std::fs::write(&path, toml)?;
    Ok(path)
}

/// Peak resident memory of this process, MiB (Linux).
fn peak_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let flag = |name: &str| args.iter().position(|a| a == name).map(|i| args.get(i + 1));
    let simplify = flag("--simplify")
        .flatten()
        .map(|s| s.parse::<f64>())
        .transpose()?;
    if let Some(dir) = flag("--write") {
        let dir = PathBuf::from(dir.ok_or("--write DIR")?);
        println!("wrote {}", write(&dir, simplify)?.display());
        return Ok(());
    }
    let cell: f64 = args
        .first()
        .filter(|a| !a.starts_with("--"))
        .map_or(Ok(0.05), |a| a.parse())?;
    let backend = if args.iter().any(|a| a == "--gpu") {
        BackendChoice::Gpu
    } else {
        BackendChoice::Cpu
    };
    let dir = std::env::temp_dir().join(format!("locspace-map-scale-{}", std::process::id()));
    let path = write(&dir, simplify)?;
    let t0 = Instant::now();
    let ov = SceneOverrides {
        cell_size: Some(cell),
        ..Default::default()
    };
    let scene = Scene::load(&path, &ov)?;
    let load_s = t0.elapsed().as_secs_f64();
    let engine = Engine::new(&scene, backend, None)?;
    let build = engine.build(&scene.landmark_positions(), None)?;
    let g = *engine.grid();
    let t = &build.timings;
    let m = &build.measures;
    println!(
        "map {W} x {H} px, {} edges; grid {} x {} x {} = {} voxels (cell {cell} m); {} landmarks; backend {}",
        engine.edge_count(),
        g.nx,
        g.ny,
        g.layers,
        g.voxels(),
        scene.landmarks.len(),
        engine.backend_name()
    );
    println!(
        "map read + outline {load_s:.3}s; engine: setup {:.3}s, visibility {:.3}s, layers {:.3}s, measures {:.3}s, total {:.3}s",
        t.setup, t.visibility, t.layers, t.measures, t.total
    );
    println!(
        "volume {:.2}% of W x 2pi, projected {}%, components {}, triangulation {:?}; peak memory {:.0} MiB",
        100.0 * m.volume_fraction,
        locspace::fmt::percent(m.projected_area_fraction, 2),
        locspace::fmt::or_dash(m.components, |c| c.to_string()),
        m.triangulation_quality.map(|q| (q * 1000.0).round() / 10.0),
        peak_mib().unwrap_or(f64::NAN)
    );
    // The layer and measure stages split into their parts (CPU).
    let refs: Vec<&[u32]> = build.footprints.iter().map(|f| f.as_slice()).collect();
    let t0 = Instant::now();
    let counts = locspace::layers::accumulate(&g, &refs, false)?;
    let t1 = Instant::now();
    let sets = locspace::layers::LandmarkSets::from_footprints(&g, &refs)?;
    let t2 = Instant::now();
    let loc = counts.localizable(scene.sensors.min_landmarks)?;
    let comps = locspace::measures::label_at_least(&g, &loc, 1);
    let t3 = Instant::now();
    let with_sets = locspace::layers::Layers {
        sets: Some(sets),
        ..counts
    };
    let q =
        locspace::measures::triangulation_quality(&with_sets, &loc, &scene.landmark_positions());
    let t4 = Instant::now();
    println!(
        "parts: counts {:.3}s, sets {:.3}s ({} distinct), localizable + components {:.3}s ({}), triangulation {:.3}s ({:?})",
        (t1 - t0).as_secs_f64(),
        (t2 - t1).as_secs_f64(),
        with_sets
            .sets
            .as_ref()
            .map_or(0, |s| s.to_table().map_or(0, |t| t.len())),
        (t3 - t2).as_secs_f64(),
        comps.count,
        (t4 - t3).as_secs_f64(),
        q.is_some()
    );
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
