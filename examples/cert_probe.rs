//! Probe (not shipped): candidates on the scene's grid, footprints, runs,
//! and the LP bound's solve times.
use locspace::optimize::score::candidates::CandidateSet;
use locspace::optimize::score::lp::{CoverLp, LpParams};
use locspace::optimize::{PlacementMode, Space};
use locspace::visibility::LayerRange;
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = &args[0];
    let spacing: f64 = args.get(1).map_or(Ok(0.1), |s| s.parse())?;
    let ns: Vec<usize> = args
        .get(2)
        .map_or("20,24,27".to_string(), |s| s.clone())
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    let tol: f64 = args.get(3).map_or(Ok(2e-3), |s| s.parse())?;
    let scene = if path.ends_with(".yaml") {
        Scene::from_map_yaml(std::path::Path::new(path), &SceneOverrides::default())?
    } else {
        Scene::load(std::path::Path::new(path), &SceneOverrides::default())?
    };
    let engine = Engine::new(&scene, BackendChoice::Cpu, None)?;
    let g = *engine.grid();
    let space = Space::new(&scene, PlacementMode::Border);
    let t0 = Instant::now();
    let set = CandidateSet::new(&space, spacing)?;
    let fp = set.footprints(&engine)?;
    let made = t0.elapsed().as_secs_f64();
    println!(
        "grid {}x{}x{} h {}, {} candidates ({} corners), {} entries ({:.1} MiB), footprints {made:.1} s, {} threads",
        g.nx,
        g.ny,
        g.layers,
        g.h,
        set.len(),
        set.corners,
        fp.entries(),
        fp.bytes() as f64 / 1048576.0,
        rayon::current_num_threads()
    );
    if std::env::var_os("SEARCH").is_some() {
        for &n in &ns {
            search_probe(&engine, &scene, &set, &fp, n)?;
        }
        return Ok(());
    }
    let t1 = Instant::now();
    let cells = g.cells();
    let t = g.layers;
    let need = engine.min_landmarks().max(1) as usize;
    let mut cover = vec![0u32; cells];
    for c in 0..fp.len() {
        for &x in fp.of(c).0 {
            cover[x as usize] += 1;
        }
    }
    let area = engine.area();
    let w = g.cell_area() / area;
    let weight: Vec<f64> = cover
        .iter()
        .map(|&c| if c as usize >= need { w } else { 0.0 })
        .collect();
    let mut next = vec![cells; cells + 1];
    for x in (0..cells).rev() {
        next[x] = if weight[x] > 0.0 { x } else { next[x + 1] };
    }
    let mut offsets = vec![0];
    let mut runs: Vec<[u32; 2]> = Vec::new();
    for c in 0..fp.len() {
        let (cs, ws) = fp.of(c);
        let mut cur: Option<[u32; 2]> = None;
        for (&x, &wd) in cs.iter().zip(ws) {
            if LayerRange::from_word(wd).is_empty() || weight[x as usize] == 0.0 {
                continue;
            }
            cur = match cur {
                Some([s, e]) if next[e as usize] >= x as usize => Some([s, x + 1]),
                Some(r) => {
                    runs.push(r);
                    Some([x, x + 1])
                }
                None => Some([x, x + 1]),
            };
        }
        runs.extend(cur);
        offsets.push(runs.len());
    }
    let _ = t;
    let lp = CoverLp::new(weight, need as f64, offsets, runs);
    println!(
        "lp: {} items ({} weigh), {} runs, total {:.4}, built in {:.2} s",
        lp.items(),
        cover.iter().filter(|&&c| c as usize >= need).count(),
        lp.runs(),
        lp.total(),
        t1.elapsed().as_secs_f64()
    );
    let mut warm: Option<(Vec<f64>, Vec<f64>)> = None;
    for &n in &ns {
        let t2 = Instant::now();
        let p = LpParams {
            tol,
            max_steps: 50_000,
            ..Default::default()
        };
        let sol = lp.solve(n, None, warm.as_ref().map(|(x, v)| (&x[..], &v[..])), &p);
        println!(
            "n {n}: bound {:.5} primal {:.5} gap {:.4}% steps {} restarts {} in {:.2} s",
            sol.bound,
            sol.primal,
            100.0 * sol.gap(),
            sol.steps,
            sol.restarts,
            t2.elapsed().as_secs_f64()
        );
        if args.get(4).is_some() {
            warm = Some((sol.x.clone(), sol.nu.clone()));
        }
    }
    Ok(())
}

#[allow(dead_code)]
pub fn search_probe(
    engine: &Engine,
    scene: &Scene,
    set: &CandidateSet,
    fp: &locspace::optimize::score::candidates::Footprints,
    n: usize,
) -> anyhow::Result<()> {
    use locspace::optimize::Objective;
    use locspace::optimize::score::coverage::Coverage;
    use locspace::optimize::search::lattice::Lattice;
    let pos = set.positions();
    let l = engine.min_landmarks();
    let focus = (engine.workspace(), &scene.roi[..], None);
    let d = locspace::optimize::default_min_distance(scene);
    let cov = Coverage::new(
        fp,
        &pos,
        engine.grid(),
        Objective::Projected,
        l,
        Some(d),
        n,
        focus,
    )?;
    let mut lat = Lattice::new(cov, &pos, Some(d));
    let t = Instant::now();
    lat.grow(n);
    let g = t.elapsed().as_secs_f64();
    let v0 = lat.cov.value();
    let swaps = lat.improve();
    println!(
        "search n {n}: grown {v0:.4} in {g:.1} s, improved {:.4} ({swaps} swaps, {} gains) in {:.1} s",
        lat.cov.value(),
        lat.gains,
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
