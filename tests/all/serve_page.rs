//! The editor page of `serve` in a real headless browser (issue 39):
//! Debian's chromium loads the URL serve printed and is driven over the
//! DevTools protocol (`--remote-debugging-pipe`): the mouse is moved,
//! pressed and released by `Input.dispatchMouseEvent`, which the browser
//! turns into the pointer and mouse events a person's mouse makes (hit
//! testing included), so the page's own handlers drag the marker. Checked:
//! the page loads without an error, the readout of the cell under the
//! pointer names its markers, dragging a marker along its wall moves it,
//! and the readout and the measures change with it (the measures the
//! server's of the new placement); dropping a marker within d_lim of
//! another is refused in place with the reason; a right-click deletes a
//! marker, the Undo button brings it back, a click on a wall adds one.
//!
//! Skipped where the build found no browser (build.rs, cfg `no_browser`),
//! as tests/all/html_report.rs is; under CI it always runs.

use super::serve::Server;
use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Write};
use std::os::fd::AsRawFd;
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn chromium() -> std::path::PathBuf {
    if let Some(p) = std::env::var_os("LOCSPACE_CHROMIUM") {
        return p.into();
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    for dir in std::env::split_paths(&path) {
        for name in ["chromium", "chromium-browser", "google-chrome"] {
            if dir.join(name).is_file() {
                return dir.join(name);
            }
        }
    }
    panic!("no chromium found (CI installs Debian's chromium: .ci/run)")
}

/// A browser driven over the DevTools protocol on pipes: it reads
/// commands on its fd 3 and writes answers and events on its fd 4, each a
/// JSON message ended by a NUL byte.
struct Cdp {
    child: Child,
    to: std::io::PipeWriter,
    from: BufReader<std::io::PipeReader>,
    next: u64,
    session: Option<String>,
    _profile: tempfile::TempDir,
}

impl Cdp {
    fn open(url: &str) -> Cdp {
        let (cmd_r, cmd_w) = std::io::pipe().unwrap();
        let (ans_r, ans_w) = std::io::pipe().unwrap();
        let (r, w) = (cmd_r.as_raw_fd(), ans_w.as_raw_fd());
        let profile = tempfile::tempdir().unwrap();
        let mut c = Command::new(chromium());
        c.args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--no-first-run",
            "--disable-extensions",
            "--remote-debugging-pipe",
            "--window-size=1400,1100",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg("about:blank")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null());
        // SAFETY: between fork and exec only async-signal-safe calls
        // (fcntl, dup2) on descriptors this process owns.
        unsafe {
            c.pre_exec(move || {
                // Out of the way first, so that dup2 cannot close one with
                // the other.
                let (a, b) = (
                    libc::fcntl(r, libc::F_DUPFD, 10),
                    libc::fcntl(w, libc::F_DUPFD, 10),
                );
                if a < 0 || b < 0 || libc::dup2(a, 3) < 0 || libc::dup2(b, 4) < 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        let child = c.spawn().unwrap();
        drop((cmd_r, ans_w));
        let mut cdp = Cdp {
            child,
            to: cmd_w,
            from: BufReader::new(ans_r),
            next: 0,
            session: None,
            _profile: profile,
        };
        let target = cdp.send("Target.createTarget", json!({ "url": url }));
        let id = target["targetId"].as_str().unwrap().to_string();
        let attached = cdp.send(
            "Target.attachToTarget",
            json!({ "targetId": id, "flatten": true }),
        );
        cdp.session = Some(attached["sessionId"].as_str().unwrap().to_string());
        cdp
    }

    /// One command; its result (events in between are skipped).
    fn send(&mut self, method: &str, params: Value) -> Value {
        self.next += 1;
        let mut msg = json!({ "id": self.next, "method": method, "params": params });
        if let Some(s) = &self.session {
            msg["sessionId"] = json!(s);
        }
        let mut bytes = serde_json::to_vec(&msg).unwrap();
        bytes.push(0);
        self.to.write_all(&bytes).unwrap();
        loop {
            let mut buf = Vec::new();
            let n = self.from.read_until(0, &mut buf).unwrap();
            assert!(n > 0, "the browser closed its pipe during {method}");
            buf.pop();
            let v: Value = serde_json::from_slice(&buf).unwrap();
            if v["id"] == json!(self.next) {
                assert!(v.get("error").is_none(), "{method}: {v}");
                return v["result"].clone();
            }
        }
    }

    /// The value of a script expression.
    fn eval(&mut self, expr: &str) -> Value {
        let r = self.send(
            "Runtime.evaluate",
            json!({ "expression": expr, "returnByValue": true, "awaitPromise": true }),
        );
        assert!(r.get("exceptionDetails").is_none(), "{expr}: {r}");
        r["result"]["value"].clone()
    }

    /// The page's self-check (`window.__editor.check()`), once `ok(check)`.
    fn wait_for(&mut self, what: &str, ok: impl Fn(&Value) -> bool) -> Value {
        let t = Instant::now();
        loop {
            let text = self.eval("window.__editor ? window.__editor.check() : ''");
            if let Some(c) = text
                .as_str()
                .and_then(|s| serde_json::from_str::<Value>(s).ok())
            {
                assert_eq!(c["errors"], json!([]), "{what}: {c}");
                if c["ready"] == true && ok(&c) {
                    return c;
                }
                if t.elapsed() > Duration::from_secs(90) {
                    panic!("{what}: not within 90 s: {c}");
                }
            } else if t.elapsed() > Duration::from_secs(90) {
                panic!("{what}: no self-check within 90 s: {text}");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    fn mouse(&mut self, kind: &str, at: [f64; 2], pressed: bool) {
        self.send(
            "Input.dispatchMouseEvent",
            json!({
                "type": kind, "x": at[0], "y": at[1], "button": if kind == "mouseMoved" && !pressed { "none" } else { "left" },
                "buttons": if pressed { 1 } else { 0 }, "clickCount": 1,
            }),
        );
    }

    fn client_of(&mut self, x: f64, y: f64) -> [f64; 2] {
        serde_json::from_value(self.eval(&format!("window.__editor.clientOf({x:?}, {y:?})")))
            .unwrap()
    }

    /// Drags with the left button from `a` to `b` in `steps` moves.
    fn drag(&mut self, a: [f64; 2], b: [f64; 2], steps: usize) {
        self.mouse("mouseMoved", a, false);
        self.mouse("mousePressed", a, true);
        for k in 1..=steps {
            let f = k as f64 / steps as f64;
            self.mouse(
                "mouseMoved",
                [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f],
                true,
            );
        }
        self.mouse("mouseReleased", b, false);
    }

    /// Hovers over scene point (x, y) and waits for the readout to name
    /// the cell's markers.
    fn probe(&mut self, x: f64, y: f64, evaluations: u64) -> Value {
        let at = self.client_of(x, y);
        self.mouse("mouseMoved", [at[0] + 3.0, at[1]], false);
        self.mouse("mouseMoved", at, false);
        self.wait_for("the readout", |c| {
            c["evaluations"].as_u64() >= Some(evaluations) && c["probe"]["names"].is_array()
        })
    }
}

impl Drop for Cdp {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[test]
#[cfg_attr(
    no_browser,
    ignore = "no browser: chromium (or chromium-browser, google-chrome, LOCSPACE_CHROMIUM) was not found when the tests were built (apt-get install chromium, then touch build.rs)"
)]
fn dragging_a_marker_changes_the_readout_and_the_measures() {
    let s = Server::start("scenes/u_shape.toml", &["--resolution", "128"]);
    let mut b = Cdp::open(&s.url);
    let first = b.wait_for("the first evaluation", |c| {
        c["evaluations"].as_u64() >= Some(1)
    });
    assert_eq!(first["markers"].as_array().unwrap().len(), 11, "{first}");
    let south: [f64; 2] = serde_json::from_value(first["markers"][0].clone()).unwrap();
    assert_eq!(south, [5.0, 0.0], "marker 0 is 'south'");
    // A cell facing east (heading 0) that sees 'south' at (5, 0) only once
    // it has moved east along its wall.
    let before = b.probe(4.0, 1.2, 1);
    let names_before = before["probe"]["names"].clone();
    assert!(
        before["readout"]
            .as_str()
            .unwrap()
            .contains("heading 0 deg"),
        "{before}"
    );
    // Drag 'south' 1.5 m east along the south wall.
    let from = b.client_of(5.0, 0.0);
    let to = b.client_of(6.5, 0.0);
    b.drag(from, to, 12);
    let moved = b.wait_for("the drag's evaluation", |c| {
        c["evaluations"].as_u64() >= Some(2) && c["undo"] == 1
    });
    let m0: [f64; 2] = serde_json::from_value(moved["markers"][0].clone()).unwrap();
    assert!((m0[0] - 6.5).abs() < 0.1 && m0[1] == 0.0, "{moved}");
    let after = b.probe(4.0, 1.2, 2);
    assert_ne!(
        after["readout"], before["readout"],
        "the readout follows the edit"
    );
    assert_ne!(after["probe"]["names"], names_before, "{after}");
    assert!(
        after["probe"]["names"]
            .as_array()
            .unwrap()
            .contains(&json!("south")),
        "{after}"
    );
    assert_ne!(
        after["measures"], before["measures"],
        "the measures follow the edit"
    );
    assert_ne!(
        after["hash"], before["hash"],
        "the picture follows the edit"
    );
    // The measures shown are the server's for the placement shown.
    let (_, served) =
        s.evaluate(&serde_json::from_value::<Vec<[f64; 2]>>(after["markers"].clone()).unwrap());
    // (Compared as numbers: the page's JSON writes 1.0 as 1.)
    for (k, v) in after["measures"].as_object().unwrap() {
        match (served[k].as_f64(), v.as_f64()) {
            (Some(a), Some(b)) => assert_eq!(a, b, "{k}"),
            _ => assert_eq!(&served[k], v, "{k}"),
        }
    }
    // Dropped 0.5 m from 'south-east' (8, 0), within d_lim = 1: refused
    // where it is, with the reason.
    let from = b.client_of(m0[0], 0.0);
    let to = b.client_of(7.5, 0.0);
    b.drag(from, to, 8);
    let refused = b.wait_for("the refusal", |c| c["refusals"] == 1);
    assert_eq!(refused["markers"], after["markers"], "{refused}");
    let st = refused["status"].as_str().unwrap();
    assert!(st.contains("refused") && st.contains("d_lim"), "{st}");
    // Right-click 'south-east' (8, 0): deleted; Undo (its button)
    // brings it back; a click on the west wall at (0, 5) adds a marker.
    let se = b.client_of(8.0, 0.0);
    b.send(
        "Input.dispatchMouseEvent",
        json!({ "type": "mousePressed", "x": se[0], "y": se[1], "button": "right", "buttons": 2, "clickCount": 1 }),
    );
    b.send(
        "Input.dispatchMouseEvent",
        json!({ "type": "mouseReleased", "x": se[0], "y": se[1], "button": "right", "buttons": 0, "clickCount": 1 }),
    );
    let deleted = b.wait_for("the deletion", |c| {
        c["markers"].as_array().unwrap().len() == 10
    });
    assert!(
        !deleted["names"]
            .as_array()
            .unwrap()
            .contains(&json!("south-east")),
        "{deleted}"
    );
    let undo: [f64; 2] = serde_json::from_value(b.eval(
        "(function () { var r = document.getElementById('undo').getBoundingClientRect(); return [r.left + r.width / 2, r.top + r.height / 2]; })()",
    ))
    .unwrap();
    b.mouse("mouseMoved", undo, false);
    b.mouse("mousePressed", undo, true);
    b.mouse("mouseReleased", undo, false);
    let undone = b.wait_for("the undo", |c| c["markers"].as_array().unwrap().len() == 11);
    assert_eq!(undone["markers"], after["markers"], "{undone}");
    let wall = b.client_of(0.0, 5.0);
    b.mouse("mouseMoved", wall, false);
    b.mouse("mousePressed", wall, true);
    b.mouse("mouseReleased", wall, false);
    let added = b.wait_for("the addition", |c| {
        c["markers"].as_array().unwrap().len() == 12
    });
    let new: [f64; 2] = serde_json::from_value(added["markers"][11].clone()).unwrap();
    assert!(
        new[0] == 0.0 && (new[1] - 5.0).abs() < 0.1,
        "on the west wall: {added}"
    );
    if let Some(path) = std::env::var_os("LOCSPACE_EDITOR_SCREENSHOT") {
        b.probe(4.0, 1.2, 2);
        let shot = b.send("Page.captureScreenshot", json!({ "format": "png" }));
        let png = decode_base64(shot["data"].as_str().unwrap());
        std::fs::write(path, png).unwrap();
    }
}

fn decode_base64(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let bytes: Vec<u8> = s.bytes().filter(|&c| c != b'=').collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for ch in bytes.chunks(4) {
        let n = ch
            .iter()
            .enumerate()
            .fold(0u32, |n, (i, &c)| n | (val(c) as u32) << (18 - 6 * i));
        out.extend(&n.to_be_bytes()[1..ch.len()]);
    }
    out
}
