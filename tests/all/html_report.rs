//! report.html in a real headless browser (issue 31): Debian's chromium
//! loads the page (file://, no network) with `#theta=..&probe=x,y`, and the
//! page writes its self-check into the DOM (#selfcheck, JSON): the errors
//! it recorded (window.onerror, console.error), a hash of its canvas, the
//! colours on it, and the readout of the probed cell. Checked here: no
//! error, a canvas that is not blank, different pictures at 0 and 90
//! degrees, and the probe naming the landmarks the library's build counts
//! in that voxel. For u_shape, the shipped warehouse map, and a 30 x 50 m
//! warehouse at 0.1 m with 100 landmarks, whose page must stay within 15 MB.
//!
//! One browser per page: each check is a fresh load of the page in a frame
//! of its own (`self_checks`), all of a page's checks in one headless run.
//!
//! The browser is `chromium` (or `chromium-browser`, `google-chrome`, or
//! the program in LOCSPACE_CHROMIUM); .ci/run installs it. Where the build
//! found none (build.rs, cfg `no_browser`) the browser tests are listed as
//! ignored with the reason; under CI they always run.

use crate::common::bin;
use locspace::{BackendChoice, Engine, Scene, SceneOverrides};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

/// One browser at a time: they are heavy on a small machine.
static BROWSER: Mutex<()> = Mutex::new(());

fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("LOCSPACE_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in ["chromium", "chromium-browser", "google-chrome"] {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// The browser. The browser tests run only where the build found one
/// (`build.rs` sets `no_browser` otherwise, and they are listed as ignored
/// with that reason) and always under CI, so none is a failure here.
fn browser(test: &str) -> PathBuf {
    chromium().unwrap_or_else(|| {
        panic!("{test}: no chromium found (CI installs Debian's chromium: .ci/run)")
    })
}

fn unescape(s: &str) -> String {
    s.replace("&quot;", "\"")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&#39;", "'")
        .replace("&amp;", "&")
}

/// The wrapper page of `self_checks`: a frame per fragment, each loading
/// the page (a sibling file) afresh; when every frame has written its
/// self-check, their texts and the resources each frame fetched go into
/// #selfchecks (JSON).
const FRAMES_PAGE: &str = r#"<!doctype html><meta charset="utf-8"><title>self-checks</title>
<pre id="selfchecks"></pre>
<script>
var page = PAGE, frags = FRAGMENTS, out = [], left = frags.length;
function done(i, v) {
  out[i] = v;
  if (--left === 0) document.getElementById('selfchecks').textContent = JSON.stringify(out);
}
frags.forEach(function (f, i) {
  var fr = document.createElement('iframe');
  fr.width = 1000; fr.height = 1000;
  fr.onload = function () {
    var tries = 0;
    (function look() {
      var d = fr.contentDocument, el = d && d.getElementById('selfcheck');
      if (el && el.textContent) {
        var res = fr.contentWindow.performance.getEntriesByType('resource');
        done(i, { check: el.textContent, resources: res.map(function (r) { return r.name; }) });
      } else if (++tries < 600) {
        setTimeout(look, 100);
      } else {
        done(i, { check: null, why: d ? 'no self-check written' : 'frame not readable' });
      }
    })();
  };
  fr.src = page + '#' + f;
  document.body.appendChild(fr);
});
</script>
"#;

/// Loads `page#fragment` for every fragment in one headless browser, each
/// in a frame of its own (a fresh load of the page, as a load of its own
/// was), and returns their self-checks in order. The frames are read
/// through `--allow-file-access-from-files` (each file page is otherwise an
/// origin of its own); since that flag would also let the page read files
/// a user's browser refuses, every frame must have fetched no resource.
fn self_checks(browser: &Path, page: &Path, fragments: &[String]) -> Vec<Value> {
    let _one = BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let profile = tempfile::tempdir().unwrap();
    let page = page.canonicalize().unwrap();
    let name = page.file_name().unwrap().to_str().unwrap();
    let frames = page.with_file_name(format!("{name}.selfchecks.html"));
    let html = FRAMES_PAGE
        .replace("PAGE", &serde_json::to_string(name).unwrap())
        .replace("FRAGMENTS", &serde_json::to_string(fragments).unwrap());
    std::fs::write(&frames, html).unwrap();
    let url = format!("file://{}", frames.display());
    let o = std::process::Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--no-first-run",
            "--disable-extensions",
            "--allow-file-access-from-files",
            "--virtual-time-budget=60000",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .unwrap();
    std::fs::remove_file(&frames).unwrap();
    let dom = String::from_utf8_lossy(&o.stdout);
    let tag = "<pre id=\"selfchecks\">";
    let start = dom.find(tag).unwrap_or_else(|| {
        panic!(
            "{url}: no self-checks in the DOM; stderr: {}",
            String::from_utf8_lossy(&o.stderr)
        )
    }) + tag.len();
    let end = start + dom[start..].find("</pre>").unwrap();
    let text = unescape(&dom[start..end]);
    let frames: Vec<Value> = serde_json::from_str(&text).unwrap_or_else(|e| {
        panic!(
            "{url}: self-checks {text:?}: {e}; stderr: {}",
            String::from_utf8_lossy(&o.stderr)
        )
    });
    assert_eq!(frames.len(), fragments.len(), "{url}: {text}");
    (frames.iter().zip(fragments))
        .map(|(f, fragment)| {
            let what = format!("{}#{fragment}", page.display());
            let check = f["check"]
                .as_str()
                .unwrap_or_else(|| panic!("{what}: no self-check: {f}"));
            assert_eq!(
                f["resources"],
                serde_json::json!([]),
                "{what} fetched files"
            );
            serde_json::from_str(check)
                .unwrap_or_else(|e| panic!("{what}: self-check {check:?}: {e}"))
        })
        .collect()
}

fn assert_clean(c: &Value, what: &str) {
    assert_eq!(c["errors"], serde_json::json!([]), "{what}: {c}");
    assert_eq!(c["ok"], true, "{what}: {c}");
    assert!(
        c["distinct_colours"].as_u64().unwrap() >= 3,
        "{what}: blank canvas? {c}"
    );
    assert!(c["localizable_cells"].as_u64().unwrap() > 0, "{what}: {c}");
}

fn build_html(scene: &Path, out: &Path, extra: &[&str]) {
    let o = bin()
        .arg("build")
        .arg(scene)
        .args(extra)
        .args(["--html", "--backend", "cpu", "--out"])
        .arg(out)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// For each layer `k`, a voxel of it where at least two landmarks are
/// counted: the centre of its cell, and the labels of its landmarks (one
/// build for all).
fn known_voxels(scene: &Scene, layers: &[usize]) -> Vec<([f64; 2], Vec<String>)> {
    let engine = Engine::new(scene, BackendChoice::Cpu, None).unwrap();
    let build = engine.build(&scene.landmark_positions(), None).unwrap();
    let g = *engine.grid();
    let sets = build.layers.sets.as_ref().unwrap();
    let voxel = |k: usize| {
        // The cell with the most landmarks in layer k (the first such).
        let (mut best, mut most) = (None, 1);
        for c in 0..g.cells() {
            let n = sets.of_voxel(k * g.cells() + c).count();
            if n > most {
                (best, most) = (Some(c), n);
            }
        }
        let c = best.expect("a voxel that counts two landmarks");
        let p = g.cell_center(c / g.nx, c % g.nx);
        let names = sets
            .of_voxel(k * g.cells() + c)
            .map(|b| scene.landmark_label(b))
            .collect();
        ([p.x, p.y], names)
    };
    layers.iter().map(|&k| voxel(k)).collect()
}

/// The fragment that probes `p` at heading `theta`.
fn probe_fragment(theta: f64, p: [f64; 2]) -> String {
    format!("theta={theta}&probe={:?},{:?}", p[0], p[1])
}

/// The page's probe (self-check `c`) names `names`.
fn check_probe(c: &Value, names: &[String]) {
    assert_clean(c, "probe");
    let probe = &c["probe"];
    let got: Vec<String> = probe["names"]
        .as_array()
        .unwrap_or_else(|| panic!("{c}"))
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    assert_eq!(got, names, "{c}");
    assert_eq!(probe["count"], names.len() as u64);
}

fn check_page(browser: &Path, page: &Path, scene: &Scene) {
    let step = scene.grid.theta_step_deg;
    let layers = [0, (90.0 / step) as usize];
    let probes = known_voxels(scene, &layers);
    let mut fragments: Vec<String> = ["theta=0", "theta=90", "theta=any"]
        .map(String::from)
        .to_vec();
    for (&k, (p, _)) in layers.iter().zip(&probes) {
        fragments.push(probe_fragment(k as f64 * step, *p));
    }
    let checks = self_checks(browser, page, &fragments);
    let (at0, at90, any) = (&checks[0], &checks[1], &checks[2]);
    assert_clean(at0, "theta=0");
    assert_clean(at90, "theta=90");
    assert_eq!(at90["layer"], (90.0 / step) as u64);
    assert_ne!(
        at0["hash"], at90["hash"],
        "the same picture at 0 and 90 degrees"
    );
    assert_clean(any, "any heading");
    assert_eq!(any["view"], "any");
    for (c, (_, names)) in checks[3..].iter().zip(&probes) {
        check_probe(c, names);
    }
}

#[test]
#[cfg_attr(
    no_browser,
    ignore = "no browser: chromium (or chromium-browser, google-chrome, LOCSPACE_CHROMIUM) was not found when the tests were built (apt-get install chromium, then touch build.rs)"
)]
fn report_page_of_u_shape_passes_in_a_browser() {
    let browser = browser("u_shape report.html");
    let tmp = tempfile::tempdir().unwrap();
    let scene_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/u_shape.toml");
    build_html(&scene_path, tmp.path(), &[]);
    let page = tmp.path().join("report.html");
    let text = std::fs::read_to_string(&page).unwrap();
    assert!(
        !text.contains("http://") && !text.contains("https://"),
        "self-contained"
    );
    let scene = Scene::load(&scene_path, &SceneOverrides::default()).unwrap();
    check_page(&browser, &page, &scene);
}

#[test]
#[cfg_attr(
    no_browser,
    ignore = "no browser: chromium (or chromium-browser, google-chrome, LOCSPACE_CHROMIUM) was not found when the tests were built (apt-get install chromium, then touch build.rs)"
)]
fn report_page_of_the_warehouse_map_passes_in_a_browser() {
    let browser = browser("warehouse report.html");
    let tmp = tempfile::tempdir().unwrap();
    let scene_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/warehouse.toml");
    build_html(&scene_path, tmp.path(), &[]);
    let scene = Scene::load(&scene_path, &SceneOverrides::default()).unwrap();
    check_page(&browser, &tmp.path().join("report.html"), &scene);
}

fn write_big(dir: &Path) -> PathBuf {
    crate::common::scale_warehouse::write(dir, "30 x 50 m warehouse", 0.1, None).unwrap()
}

/// The page of the 30 x 50 m warehouse (300 x 500 x 72 voxels, 100
/// landmarks), and its size in bytes: built once per test binary (for the
/// size test and the browser test) in the target's tmp folder, replacing
/// what an earlier run left there.
fn real_size_page() -> &'static (PathBuf, u64) {
    static PAGE: OnceLock<(PathBuf, u64)> = OnceLock::new();
    PAGE.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("html_report-30x50m");
        if dir.exists() {
            std::fs::remove_dir_all(&dir).unwrap();
        }
        std::fs::create_dir_all(&dir).unwrap();
        build_real_size_page(&dir)
    })
}

fn build_real_size_page(tmp: &Path) -> (PathBuf, u64) {
    let scene_path = write_big(tmp);
    let out = tmp.join("out");
    build_html(&scene_path, &out, &[]);
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let g = &report["grid"];
    let dims = (
        g["nx"].as_u64().unwrap(),
        g["ny"].as_u64().unwrap(),
        g["layers"].as_u64().unwrap(),
    );
    assert!(dims.0 >= 300 && dims.1 >= 500 && dims.2 == 72, "{dims:?}");
    assert_eq!(report["landmarks"].as_array().unwrap().len(), 100);
    let page = out.join("report.html");
    let bytes = std::fs::metadata(&page).unwrap().len();
    eprintln!(
        "report.html of the {} x {} x {} warehouse, 100 landmarks: {:.2} MB (build's output timings {})",
        dims.0,
        dims.1,
        dims.2,
        bytes as f64 / 1e6,
        report["timings"]["output"]
    );
    (page, bytes)
}

#[test]
fn report_page_of_a_real_size_warehouse_stays_within_15_mb() {
    let (_, bytes) = real_size_page();
    assert!(*bytes <= 15_000_000, "{bytes} bytes");
}

#[test]
#[cfg_attr(
    no_browser,
    ignore = "no browser: chromium (or chromium-browser, google-chrome, LOCSPACE_CHROMIUM) was not found when the tests were built (apt-get install chromium, then touch build.rs)"
)]
fn report_page_of_a_real_size_warehouse_loads_in_a_browser() {
    let browser = browser("30 x 50 m report.html");
    let (page, _) = real_size_page();
    let c = &self_checks(&browser, page, &["theta=45&probe=8.0,5.0".into()])[0];
    assert_clean(c, "30 x 50 m");
    eprintln!(
        "loaded in chromium: {} runs, {} sets; decode {} ms, total {} ms (page's own clock)",
        c["runs"], c["sets"], c["decode_ms"], c["total_ms"]
    );
}

/// The page of a placement around markers already installed (`optimize
/// --existing --html`): each marker says whether it was installed or
/// added (payload `status`), and the page, which draws the two kinds
/// apart with a key, passes its self-check with no error.
#[test]
#[cfg_attr(
    no_browser,
    ignore = "no browser: chromium (or chromium-browser, google-chrome, LOCSPACE_CHROMIUM) was not found when the tests were built (apt-get install chromium, then touch build.rs)"
)]
fn report_page_of_a_placement_around_installed_markers_passes_in_a_browser() {
    let browser = browser("--existing report.html");
    let tmp = tempfile::tempdir().unwrap();
    let scene_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/u_shape.toml");
    let file = tmp.path().join("installed.csv");
    std::fs::write(&file, "x,y,name\n0,5,west\n10,5,east\n5,0,south\n").unwrap();
    let out = tmp.path().join("out");
    let o = bin()
        .arg("optimize")
        .arg(&scene_path)
        .arg("--existing")
        .arg(&file)
        .args([
            "--landmarks",
            "2",
            "--placement",
            "border",
            "--objective",
            "projected",
        ])
        .args(["--resolution", "40", "--fov", "270", "--budget", "30"])
        .args(["--html", "--quiet"])
        .args(["--backend", "cpu", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = out.join("best_n02_border.html");
    let text = std::fs::read_to_string(&page).unwrap();
    assert_eq!(text.matches("\"status\":\"existing\"").count(), 3);
    assert_eq!(text.matches("\"status\":\"new\"").count(), 2);
    let scene = Scene::load(
        &out.join("best_n02_border.toml"),
        &SceneOverrides::default(),
    )
    .unwrap();
    check_page(&browser, &page, &scene);
}
