//! The exports of DESIGN.md section 7, read back: .npy headers, dtypes,
//! shapes, C order and values; meta.json fields and types; report.json; and
//! the atomic writes that never leave a temporary file behind.

use glam::DVec2;
use locspace::output::{OutputOptions, TEMP_MARKER, atomic_write, atomic_write_with, write_build};
use locspace::{BackendChoice, Build, Engine, Scene, SceneOverrides};
use serde_json::Value;
use std::path::Path;

fn overrides(resolution: u32) -> SceneOverrides {
    SceneOverrides {
        resolution: Some(resolution),
        ..Default::default()
    }
}

fn build(scene: &Scene) -> (Engine, Build) {
    let engine = Engine::new(scene, BackendChoice::Cpu, None).unwrap();
    let build = engine
        .build(&scene.landmark_positions(), scene.optimize.min_distance)
        .unwrap();
    (engine, build)
}

/// Parses the .npy header by hand (independently of the writer): returns
/// the header dict text and the data bytes.
fn split_npy(bytes: &[u8]) -> (String, &[u8]) {
    assert_eq!(&bytes[..6], b"\x93NUMPY", "magic");
    assert_eq!((bytes[6], bytes[7]), (1, 0), "format version 1.0");
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    assert_eq!((10 + len) % 64, 0, "data aligned to 64 bytes");
    let dict = std::str::from_utf8(&bytes[10..10 + len])
        .unwrap()
        .to_string();
    assert!(dict.ends_with('\n'));
    (dict, &bytes[10 + len..])
}

fn read_npy<T: npyz::Deserialize>(path: &Path) -> (Vec<u64>, npyz::Order, String, Vec<T>) {
    let f = std::fs::File::open(path).unwrap();
    let npy = npyz::NpyFile::new(std::io::BufReader::new(f)).unwrap();
    let shape = npy.shape().to_vec();
    let order = npy.order();
    let descr = npy.dtype().descr();
    (shape, order, descr, npy.into_vec::<T>().unwrap())
}

fn no_temp_files(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let e = e.unwrap();
        let name = e.file_name().to_string_lossy().into_owned();
        assert!(
            !name.contains(TEMP_MARKER),
            "temporary file left behind: {name}"
        );
        if e.file_type().unwrap().is_dir() {
            no_temp_files(&e.path());
        }
    }
}

#[test]
fn npy_files_hold_the_voxel_arrays_in_c_order() {
    let scene = Scene::default_scene(&overrides(40)).unwrap();
    let (engine, b) = build(&scene);
    let g = *engine.grid();
    let dir = tempfile::tempdir().unwrap();
    let opts = OutputOptions {
        sets: true,
        ..Default::default()
    };
    let files = write_build(dir.path(), &scene, &engine, &b, &opts).unwrap();
    for f in &files {
        assert!(f.exists(), "{} listed but missing", f.display());
    }
    let meta: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("meta.json")).unwrap()).unwrap();
    assert_eq!(meta["files"]["sets"], "sets.npy");
    assert_eq!(meta["files"]["set_table"], "set_table.npy");

    // Headers as text, checked by hand.
    let raw = std::fs::read(dir.path().join("counts.npy")).unwrap();
    let (dict, data) = split_npy(&raw);
    assert!(dict.contains("'descr': '|u1'"), "{dict}");
    assert!(dict.contains("'fortran_order': False"), "{dict}");
    // npyz writes tuples with a trailing comma, "(72, 256, 256, )": the
    // same tuple to numpy's header parser.
    assert!(
        dict.replace(", )", ")")
            .contains(&format!("'shape': ({}, {}, {})", g.layers, g.ny, g.nx)),
        "{dict}"
    );
    assert_eq!(data, &b.layers.counts[..]);

    // And through an independent reader.
    let (shape, order, descr, counts) = read_npy::<u8>(&dir.path().join("counts.npy"));
    assert_eq!(shape, vec![g.layers as u64, g.ny as u64, g.nx as u64]);
    assert_eq!(order, npyz::Order::C);
    assert_eq!(descr, "'|u1'");
    assert_eq!(counts, b.layers.counts);
    // C order: element (k, i, j) at (k * ny + i) * nx + j.
    let (k, i, j) = (g.layers / 3, g.ny / 5, g.nx / 2);
    assert_eq!(
        counts[(k * g.ny + i) * g.nx + j],
        b.layers.counts[b.layers.index(k, i, j)]
    );
    assert!(counts.iter().any(|&c| c >= 2), "nothing localizable");

    let (shape, order, descr, ids) = read_npy::<u32>(&dir.path().join("sets.npy"));
    assert_eq!(shape, vec![g.layers as u64, g.ny as u64, g.nx as u64]);
    assert_eq!(order, npyz::Order::C);
    assert_eq!(descr, "'<u4'");
    let sets = b.layers.sets.as_ref().unwrap().to_table().unwrap();
    assert_eq!(ids, sets.ids);
    let (tshape, _, descr, table) = read_npy::<u64>(&dir.path().join("set_table.npy"));
    assert_eq!(tshape, vec![sets.len() as u64, 1]);
    assert_eq!(descr, "'<u8'");
    assert_eq!(table[0], 0, "set 0 is the empty set");
    for (&id, c) in ids.iter().zip(&counts) {
        assert_eq!(table[id as usize].count_ones(), *c as u32);
    }

    let (shape, order, descr, free) = read_npy::<u8>(&dir.path().join("free.npy"));
    assert_eq!(shape, vec![g.ny as u64, g.nx as u64]);
    assert_eq!(order, npyz::Order::C);
    assert_eq!(descr, "'|u1'");
    assert_eq!(free, engine.free());
    // Row 0 at the bottom: the U's notch (x in [3, 7], y in [3, 10]) is
    // outside W at the top, while the same x at the bottom is free.
    let cell = |x: f64, y: f64| {
        let (i, j) = g.cell_of(DVec2::new(x, y)).unwrap();
        free[i * g.nx + j]
    };
    assert_eq!(cell(5.0, 8.0), 0, "notch cell (top) must not be free");
    assert_eq!(cell(5.0, 1.5), 1, "cell below the notch must be free");
    no_temp_files(dir.path());
}

#[test]
fn meta_json_has_every_field_with_its_type() {
    let scene = Scene::default_scene(&overrides(32)).unwrap();
    let (engine, b) = build(&scene);
    let g = *engine.grid();
    let dir = tempfile::tempdir().unwrap();
    write_build(dir.path(), &scene, &engine, &b, &OutputOptions::default()).unwrap();
    let meta: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("meta.json")).unwrap()).unwrap();
    let num = |k: &str| {
        meta[k]
            .as_f64()
            .unwrap_or_else(|| panic!("{k} is not a number: {}", meta[k]))
    };
    assert_eq!(meta["origin"], serde_json::json!([g.origin.x, g.origin.y]));
    assert!((num("cell_size") - g.h).abs() < 1e-15);
    assert_eq!(meta["shape"], serde_json::json!([g.layers, g.ny, g.nx]));
    assert_eq!(num("theta_step_deg"), 5.0);
    assert_eq!(num("fov_deg"), 90.0);
    assert_eq!(num("effective_fov_deg"), 85.0);
    assert!(meta["range"].is_null(), "infinite range must be null");
    assert!(meta.as_object().unwrap().contains_key("range"));
    assert_eq!(meta["min_landmarks"].as_u64(), Some(2));
    let lms = meta["landmarks"].as_array().unwrap();
    assert_eq!(lms.len(), scene.landmarks.len());
    for (v, l) in lms.iter().zip(&scene.landmarks) {
        assert_eq!(v, &serde_json::json!([l.pos.x, l.pos.y]));
    }
    assert_eq!(meta["backend"], "cpu");
    // The measures of section 4, as computed.
    let m = &b.measures;
    assert!((num("volume") - m.volume).abs() < 1e-9);
    assert!((num("volume_fraction") - m.volume_fraction).abs() < 1e-12);
    assert_eq!(meta["components"].as_u64(), m.components.map(|c| c as u64));
    assert_eq!(
        Some(meta["component_list"].as_array().unwrap().len()),
        m.components
    );
    assert!(meta["component_list"][0]["volume"].is_f64());
    assert!((num("projected_area_fraction") - m.projected_area_fraction.unwrap()).abs() < 1e-12);
    assert!((num("secure_area_fraction") - m.secure_area_fraction.unwrap()).abs() < 1e-12);
    assert!(meta["triangulation_quality"].is_f64());
    assert!((num("cost") - m.cost.unwrap()).abs() < 1e-9);
    assert!(meta["k_factor"].is_f64());
    // Sets only when asked for (npy_files_hold_the_voxel_arrays_in_c_order
    // asks).
    assert!(meta["files"]["sets"].is_null());
    assert!(meta["files"]["set_table"].is_null());
    assert_eq!(meta["files"]["counts"], "counts.npy");

    // A finite range is a number.
    let finite = Scene::default_scene(&SceneOverrides {
        resolution: Some(24),
        range: Some(Some(4.5)),
        ..Default::default()
    })
    .unwrap();
    let (engine, b) = build(&finite);
    let dir = tempfile::tempdir().unwrap();
    write_build(dir.path(), &finite, &engine, &b, &OutputOptions::default()).unwrap();
    let meta: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("meta.json")).unwrap()).unwrap();
    assert_eq!(meta["range"].as_f64(), Some(4.5));
}

#[test]
fn report_json_lists_what_was_written() {
    let scene = Scene::default_scene(&overrides(24)).unwrap();
    let (engine, b) = build(&scene);
    let dir = tempfile::tempdir().unwrap();
    let opts = OutputOptions {
        layer_images: true,
        ..Default::default()
    };
    let files = write_build(dir.path(), &scene, &engine, &b, &opts).unwrap();
    let report: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("report.json")).unwrap()).unwrap();
    assert_eq!(report["scene"]["name"], scene.name.as_str());
    assert_eq!(report["scene"]["origin"], scene.origin.as_str());
    assert_eq!(report["grid"]["nx"].as_u64(), Some(engine.grid().nx as u64));
    assert_eq!(report["backend"]["name"], "cpu");
    assert_eq!(
        report["backend"]["description"],
        engine.backend_description()
    );
    assert!(report["backend"]["adapter"].is_null());
    assert_eq!(
        report["measures"]["components"].as_u64(),
        b.measures.components.map(|c| c as u64)
    );
    for k in ["setup", "visibility", "layers", "measures", "total"] {
        assert!(report["timings"][k].is_f64(), "timings.{k}");
    }
    assert!(report["timings"]["output"]["pictures"].is_f64());
    let listed: Vec<&str> = report["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(listed.len(), files.len());
    for name in &listed {
        assert!(
            dir.path().join(name).is_file(),
            "{name} listed, not written"
        );
    }
    let layers = engine.grid().layers;
    for k in [0, layers - 1] {
        let name = format!("layers/layer_{k:03}.png");
        assert!(listed.contains(&name.as_str()), "{name} missing");
    }
    assert_eq!(
        listed.iter().filter(|n| n.starts_with("layers/")).count(),
        layers
    );
    no_temp_files(dir.path());
}

#[test]
fn more_than_64_landmarks_write_their_sets_when_asked() {
    let scene = Scene::default_scene(&overrides(20)).unwrap();
    // 70 landmarks along the bottom wall of the U.
    let pts: Vec<DVec2> = (0..70)
        .map(|k| DVec2::new(0.1 + 9.8 * k as f64 / 69.0, 0.0))
        .collect();
    let scene = scene.with_landmarks(&pts).unwrap();
    let (engine, b) = build(&scene);
    let sets = b.layers.sets.as_ref().unwrap().to_table().unwrap();
    assert_eq!(sets.words, 2);
    let dir = tempfile::tempdir().unwrap();
    let opts = OutputOptions {
        sets: true,
        ..Default::default()
    };
    write_build(dir.path(), &scene, &engine, &b, &opts).unwrap();
    let (_, _, _, ids) = read_npy::<u32>(&dir.path().join("sets.npy"));
    let (tshape, _, _, table) = read_npy::<u64>(&dir.path().join("set_table.npy"));
    assert_eq!(tshape, vec![sets.len() as u64, 2]);
    // Landmarks 64..69 are in the sets: bits of the second word.
    assert!(
        table.chunks_exact(2).any(|s| s[1] != 0),
        "no set beyond bit 63"
    );
    let (_, _, _, counts) = read_npy::<u8>(&dir.path().join("counts.npy"));
    assert_eq!(counts, b.layers.counts);
    for (&id, &c) in ids.iter().zip(&counts) {
        let s = &table[id as usize * 2..id as usize * 2 + 2];
        assert_eq!(s[0].count_ones() + s[1].count_ones(), c as u32);
    }
    // The sets of that run do not survive the next one, which writes none.
    let files = write_build(dir.path(), &scene, &engine, &b, &OutputOptions::default()).unwrap();
    for stale in ["sets.npy", "set_table.npy"] {
        assert!(!dir.path().join(stale).exists(), "{stale}");
        assert!(!files.iter().any(|f| f.ends_with(stale)));
    }
    let meta: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("meta.json")).unwrap()).unwrap();
    assert!(meta["files"]["sets"].is_null());
    assert_eq!(meta["landmarks"].as_array().unwrap().len(), 70);
}

#[test]
fn no_landmarks_still_writes_everything() {
    let scene = Scene::default_scene(&overrides(20))
        .unwrap()
        .with_landmarks(&[])
        .unwrap();
    let (engine, b) = build(&scene);
    let dir = tempfile::tempdir().unwrap();
    // Stale layer pictures of an earlier run with more layers go away.
    std::fs::create_dir_all(dir.path().join("layers")).unwrap();
    std::fs::write(dir.path().join("layers/layer_999.png"), b"old").unwrap();
    // ... recorded as an earlier run's (its digest in the folder's record).
    let rec = locspace::output::generation::record::Manifest {
        generator: locspace::output::generation::record::GENERATOR.into(),
        format: locspace::output::generation::record::FORMAT,
        command: "build".into(),
        id: "earlier".into(),
        files: vec![
            locspace::output::generation::record::entry_of(dir.path(), "layers/layer_999.png")
                .unwrap(),
        ],
    };
    locspace::output::write_json(&dir.path().join(".generation"), &rec).unwrap();
    let opts = OutputOptions {
        layer_images: true,
        ..Default::default()
    };
    let files = write_build(dir.path(), &scene, &engine, &b, &opts).unwrap();
    assert!(!dir.path().join("layers/layer_999.png").exists());
    for f in &files {
        assert!(f.is_file(), "{}", f.display());
    }
    let (_, _, _, counts) = read_npy::<u8>(&dir.path().join("counts.npy"));
    assert!(counts.iter().all(|&c| c == 0));
    let meta: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("meta.json")).unwrap()).unwrap();
    assert_eq!(meta["components"].as_u64(), Some(0));
    assert_eq!(meta["landmarks"], serde_json::json!([]));
    no_temp_files(dir.path());
}

#[test]
fn atomic_write_replaces_whole_files_and_cleans_up() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.json");
    atomic_write(&p, b"first").unwrap();
    atomic_write(&p, b"second").unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), b"second");
    // A writer that fails half way: the old file stays, no temp file remains.
    let err = atomic_write_with(&p, |w| {
        use std::io::Write;
        w.write_all(b"half of a new fi")?;
        Err(std::io::Error::other("interrupted"))
    })
    .unwrap_err();
    assert!(err.to_string().contains("x.json"), "{err}");
    assert_eq!(std::fs::read(&p).unwrap(), b"second");
    // A folder that does not exist: an error naming the path, nothing written.
    let missing = dir.path().join("no/such/dir/y.npy");
    let err = atomic_write(&missing, b"data").unwrap_err();
    assert!(err.to_string().contains("y.npy"), "{err}");
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["x.json".to_string()]);
}
