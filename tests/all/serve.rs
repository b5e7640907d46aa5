//! `locspace-gpu serve` over HTTP (issue 39): the URL printed first, the
//! token, the Host check, paths that try to reach the file system, the
//! limits, malformed and slow clients, 40 concurrent requests,
//! `/api/evaluate` equal to `evaluate --json` on the same markers, Save,
//! "optimise from here" and its cancel, and the end on SIGTERM and Ctrl-C.
//! Requests are written by hand on a TcpStream, so that the tests can send
//! what no client library would.

use crate::common::bin;
use serde_json::Value;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

pub struct Server {
    pub child: Child,
    pub port: u16,
    pub token: String,
    pub url: String,
    pub out: PathBuf,
    pub cwd: tempfile::TempDir,
    _out_dir: tempfile::TempDir,
    stderr: Option<std::thread::JoinHandle<String>>,
}

impl Server {
    /// Starts `serve SCENE ARGS --port 0 --out (temp)` in an empty working
    /// folder of its own.
    pub fn start(scene: &str, args: &[&str]) -> Server {
        let cwd = tempfile::tempdir().unwrap();
        let out_dir = tempfile::tempdir().unwrap();
        let out = out_dir.path().join("edits");
        let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join(scene);
        let mut child = bin()
            .current_dir(cwd.path())
            .arg("serve")
            .arg(&scene)
            .args(["--backend", "cpu", "--port", "0", "--out"])
            .arg(&out)
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut first)
            .unwrap();
        let err = child.stderr.take().unwrap();
        let stderr = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = BufReader::new(err).read_to_string(&mut s);
            s
        });
        let url = first.trim().to_string();
        let rest = url
            .strip_prefix("http://127.0.0.1:")
            .unwrap_or_else(|| panic!("first line {first:?}"));
        let (port, token) = rest.split_once("/?token=").expect("?token=");
        Server {
            port: port.parse().unwrap(),
            token: token.to_string(),
            url: url.clone(),
            child,
            out,
            cwd,
            _out_dir: out_dir,
            stderr: Some(stderr),
        }
    }

    pub fn host(&self) -> String {
        format!("127.0.0.1:{}", self.port)
    }

    /// A request written as is; the answer's status, headers and body.
    pub fn raw(&self, request: &[u8]) -> (u16, String, Vec<u8>) {
        let mut s = TcpStream::connect(("127.0.0.1", self.port)).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
        s.write_all(request).unwrap();
        let mut buf = Vec::new();
        let _ = s.read_to_end(&mut buf);
        parse(&buf)
    }

    /// A request with the token (Bearer) and this server's Host.
    pub fn call(&self, method: &str, path: &str, body: Option<&str>) -> (u16, Value) {
        let auth = format!("Authorization: Bearer {}\r\n", self.token);
        self.with_headers(method, path, &auth, body)
    }

    pub fn with_headers(
        &self,
        method: &str,
        path: &str,
        extra: &str,
        body: Option<&str>,
    ) -> (u16, Value) {
        let body = body.unwrap_or("");
        let req = format!(
            "{method} {path} HTTP/1.1\r\nHost: {}\r\n{extra}Content-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
            self.host(),
            body.len()
        );
        let (status, _, b) = self.raw(req.as_bytes());
        let v =
            serde_json::from_slice(&b).unwrap_or(Value::String(String::from_utf8_lossy(&b).into()));
        (status, v)
    }

    pub fn evaluate(&self, landmarks: &[[f64; 2]]) -> (u16, Value) {
        let body = serde_json::json!({ "landmarks": landmarks }).to_string();
        self.call("POST", "/api/evaluate", Some(&body))
    }

    /// Sends `signal` and waits for the end: exit status, seconds taken, stderr.
    pub fn stop(mut self, signal: &str) -> (Option<i32>, f64, String) {
        let t = Instant::now();
        let ok = std::process::Command::new("kill")
            .arg(format!("-{signal}"))
            .arg(self.child.id().to_string())
            .status()
            .unwrap();
        assert!(ok.success());
        let deadline = Instant::now() + Duration::from_secs(10);
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                panic!("serve did not end within 10 s of {signal}");
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let secs = t.elapsed().as_secs_f64();
        let err = self.stderr.take().unwrap().join().unwrap();
        (status.code(), secs, err)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn parse(buf: &[u8]) -> (u16, String, Vec<u8>) {
    let end = buf
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or_else(|| panic!("no answer: {:?}", String::from_utf8_lossy(buf)));
    let head = String::from_utf8_lossy(&buf[..end]).to_string();
    let status = head.split(' ').nth(1).unwrap().parse().unwrap();
    (status, head, buf[end + 4..].to_vec())
}

/// Runs (varint pairs value, count; base64) as values.
fn unruns(r: &Value) -> Vec<u64> {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let text = r["data"].as_str().unwrap().trim_end_matches('=');
    let mut bytes = Vec::new();
    let (mut acc, mut bits) = (0u32, 0);
    for c in text.bytes() {
        acc = (acc << 6) | A.iter().position(|&x| x == c).unwrap() as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            bytes.push((acc >> bits) as u8);
        }
    }
    let mut it = bytes.into_iter();
    let mut varint = || {
        let (mut v, mut shift) = (0u64, 0);
        loop {
            let b = it.next()?;
            v |= ((b & 127) as u64) << shift;
            shift += 7;
            if b & 128 == 0 {
                return Some(v);
            }
        }
    };
    let mut out = Vec::new();
    while let (Some(v), Some(n)) = (varint(), varint()) {
        out.extend(std::iter::repeat_n(v, n as usize));
    }
    assert_eq!(out.len() as u64, r["length"].as_u64().unwrap());
    out
}

fn positions(v: &Value) -> Vec<[f64; 2]> {
    serde_json::from_value(v["landmarks"].clone()).unwrap()
}

const U_SHAPE: &str = "scenes/u_shape.toml";

#[test]
fn the_url_comes_first_and_every_route_wants_the_token() {
    let s = Server::start(U_SHAPE, &["--resolution", "64"]);
    assert!(
        s.token.len() >= 32 && s.token.chars().all(|c| c.is_ascii_hexdigit()),
        "{}",
        s.url
    );
    let host = s.host();
    // The page: ?token= only.
    let get = |path: &str, extra: &str| {
        s.raw(
            format!("GET {path} HTTP/1.1\r\nHost: {host}\r\n{extra}Connection: close\r\n\r\n")
                .as_bytes(),
        )
    };
    assert_eq!(get("/", "").0, 401);
    assert_eq!(get("/?token=0123", "").0, 403);
    let (status, head, page) = get(&format!("/?token={}", s.token), "");
    assert_eq!(status, 200, "{head}");
    assert!(
        head.to_ascii_lowercase()
            .contains("content-security-policy"),
        "{head}"
    );
    let page = String::from_utf8(page).unwrap();
    assert!(page.contains("<canvas id=\"overlay\">"));
    assert!(
        !page.contains("http://") && !page.contains("https://"),
        "self-contained"
    );
    // The API: the Bearer header only.
    let (st, _) = s.with_headers("GET", "/api/scene", "", None);
    assert_eq!(st, 401);
    let (st, _) = s.with_headers("GET", "/api/scene", "Authorization: Bearer nope\r\n", None);
    assert_eq!(st, 403);
    let (st, _) = s.with_headers("GET", &format!("/api/scene?token={}", s.token), "", None);
    assert_eq!(st, 401, "the API takes no token in the address");
    let (st, scene) = s.call("GET", "/api/scene", None);
    assert_eq!(st, 200);
    assert_eq!(scene["landmarks"].as_array().unwrap().len(), 11);
    assert_eq!(scene["grid"]["nx"], 64);
}

#[test]
fn a_foreign_host_header_is_refused() {
    let s = Server::start(U_SHAPE, &["--resolution", "32"]);
    let auth = format!("Authorization: Bearer {}\r\n", s.token);
    let ask = |host: &str| {
        s.raw(
            format!("GET /api/scene HTTP/1.1\r\nHost: {host}\r\n{auth}Connection: close\r\n\r\n")
                .as_bytes(),
        )
        .0
    };
    for bad in [
        format!("evil.example:{}", s.port),
        format!("localhost.evil.example:{}", s.port),
        "evil.example".to_string(),
        format!("127.0.0.1:{}", s.port.wrapping_add(1)),
        "localhost".to_string(),
    ] {
        assert_eq!(ask(&bad), 421, "Host: {bad}");
    }
    for good in [
        format!("localhost:{}", s.port),
        format!("127.0.0.1:{}", s.port),
        format!("LocalHost:{}", s.port),
    ] {
        assert_eq!(ask(&good), 200, "Host: {good}");
    }
    // No Host at all (HTTP/1.0).
    let (st, _, _) = s.raw(format!("GET /api/scene HTTP/1.0\r\n{auth}\r\n").as_bytes());
    assert_eq!(st, 400);
}

#[test]
fn no_path_reaches_the_file_system() {
    let s = Server::start(U_SHAPE, &["--resolution", "32"]);
    let auth = format!("Authorization: Bearer {}\r\n", s.token);
    for path in [
        "/../Cargo.toml",
        "/%2e%2e/Cargo.toml",
        "/%2E%2E%2FCargo.toml",
        "/..%2fCargo.toml",
        "/assets/../Cargo.toml",
        "/api/../../Cargo.toml",
        "/api/scene/../../Cargo.toml",
        "//etc/passwd",
        "/assets/editor.html",
        "/assets/report.html",
        "/src/main.rs",
        "/Cargo.toml",
        "/%00",
        "/api/scene%00",
    ] {
        let (st, head, body) = s.raw(
            format!(
                "GET {path} HTTP/1.1\r\nHost: {}\r\n{auth}Connection: close\r\n\r\n",
                s.host()
            )
            .as_bytes(),
        );
        let text = String::from_utf8_lossy(&body);
        assert!(st == 404 || st == 400, "{path}: {st} {head}");
        assert!(
            !text.contains("[package]") && !text.contains("root:") && !text.contains("fn main"),
            "{path}: {text}"
        );
    }
    // A request target that is not a path at all.
    let (st, _, _) = s.raw(
        format!(
            "GET ../Cargo.toml HTTP/1.1\r\nHost: {}\r\n{auth}\r\n",
            s.host()
        )
        .as_bytes(),
    );
    assert_eq!(st, 400);
}

#[test]
fn limits_bad_json_and_a_landmark_outside_w() {
    let s = Server::start(U_SHAPE, &["--resolution", "32"]);
    let auth = format!("Authorization: Bearer {}\r\n", s.token);
    // Over the body limit, declared...
    let (st, _, _) = s.raw(
        format!(
            "POST /api/evaluate HTTP/1.1\r\nHost: {}\r\n{auth}Content-Length: 5000000\r\nConnection: close\r\n\r\n",
            s.host()
        )
        .as_bytes(),
    );
    assert_eq!(st, 413);
    // ... and sent in chunks without a length.
    let mut req = format!(
        "POST /api/evaluate HTTP/1.1\r\nHost: {}\r\n{auth}Transfer-Encoding: chunked\r\nConnection: close\r\n\r\n",
        s.host()
    )
    .into_bytes();
    let chunk = vec![b' '; 1 << 20];
    for _ in 0..5 {
        req.extend(format!("{:x}\r\n", chunk.len()).bytes());
        req.extend(&chunk);
        req.extend(b"\r\n");
    }
    req.extend(b"0\r\n\r\n");
    let mut c = TcpStream::connect(("127.0.0.1", s.port)).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    let _ = c.write_all(&req);
    let mut buf = Vec::new();
    let _ = c.read_to_end(&mut buf);
    assert_eq!(parse(&buf).0, 413);
    // Not JSON, not a placement.
    for body in [
        "{",
        "[1, 2]",
        "{\"landmarks\": [[1]]}",
        "{\"landmarks\": [], \"colour\": 1}",
        "{\"landmarks\": [[1e999, 0]]}",
    ] {
        let (st, v) = s.call("POST", "/api/evaluate", Some(body));
        assert_eq!(st, 400, "{body}: {v}");
        assert!(
            v["error"].as_str().unwrap().contains("landmarks"),
            "{body}: {v}"
        );
    }
    // A landmark outside W (the notch of the U) is named.
    let (st, v) = s.evaluate(&[[1.0, 1.0], [5.0, 8.0]]);
    assert_eq!(st, 422, "{v}");
    assert_eq!(v["landmark"], 1, "{v}");
    assert!(
        v["error"].as_str().unwrap().starts_with("landmark 1:"),
        "{v}"
    );
    // A method a route does not take.
    let (st, _) = s.call("DELETE", "/api/scene", None);
    assert_eq!(st, 405);
    // The server is still there.
    assert_eq!(s.call("GET", "/api/scene", None).0, 200);
}

#[test]
fn malformed_and_slow_clients_stall_nobody() {
    let s = Server::start(U_SHAPE, &["--resolution", "32"]);
    for junk in [
        &b"GARBAGE\r\n\r\n"[..],
        b"GET / HTTP/9.9\r\n\r\n",
        b"\x00\x01\x02\xff\r\n\r\n",
        b"GET /api/scene HTTP/1.1\r\nHost: a\r\nBad Header\r\n\r\n",
        b"POST /api/evaluate HTTP/1.1\r\nContent-Length: -1\r\n\r\n",
    ] {
        let mut c = TcpStream::connect(("127.0.0.1", s.port)).unwrap();
        c.set_read_timeout(Some(Duration::from_secs(15))).unwrap();
        let _ = c.write_all(junk);
        let mut buf = Vec::new();
        let _ = c.read_to_end(&mut buf);
        assert_eq!(s.call("GET", "/api/scene", None).0, 200, "after {junk:?}");
    }
    // Slow clients: one that sends half its headers, one that promises a
    // body it never sends; each holds its connection open.
    let mut half = TcpStream::connect(("127.0.0.1", s.port)).unwrap();
    half.write_all(format!("GET /api/scene HTTP/1.1\r\nHost: {}\r\n", s.host()).as_bytes())
        .unwrap();
    let mut silent = TcpStream::connect(("127.0.0.1", s.port)).unwrap();
    silent
        .write_all(
            format!(
                "POST /api/evaluate HTTP/1.1\r\nHost: {}\r\nAuthorization: Bearer {}\r\nContent-Length: 1000\r\n\r\n{{",
                s.host(),
                s.token
            )
            .as_bytes(),
        )
        .unwrap();
    let t = Instant::now();
    let (st, v) = s.evaluate(&[[5.0, 0.0], [0.0, 2.0]]);
    assert_eq!(st, 200, "{v}");
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
    drop((half, silent));
}

#[test]
fn forty_concurrent_requests_are_all_answered_right() {
    let s = Server::start(U_SHAPE, &["--resolution", "48"]);
    let (_, base) = s.evaluate(&[]);
    assert_eq!(base["localizable_voxels"], 0);
    let placements: Vec<Vec<[f64; 2]>> = (0..40)
        .map(|k| {
            vec![
                [1.0 + 0.1 * k as f64, 0.0],
                [0.0, 5.0],
                [10.0, 1.0 + 0.15 * k as f64],
            ]
        })
        .collect();
    let answers: Vec<(u16, Value)> = std::thread::scope(|sc| {
        let handles: Vec<_> = placements
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let s = &s;
                sc.spawn(move || match k % 4 {
                    0 => s.call("GET", "/api/scene", None),
                    1 => s.call("GET", "/api/optimize", None),
                    _ => s.evaluate(p),
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (k, (st, v)) in answers.iter().enumerate() {
        assert_eq!(*st, 200, "request {k}: {v}");
        if k % 4 >= 2 {
            // Each answer is its own placement's, as a lone request gets it.
            assert_eq!(positions(v), placements[k], "request {k}");
            let (_, alone) = s.evaluate(&placements[k]);
            for f in [
                "localizable_voxels",
                "components",
                "accurate_volume",
                "cost",
            ] {
                assert_eq!(v[f], alone[f], "request {k}: {f}");
            }
        }
    }
}

/// `/api/evaluate`'s measures are `evaluate --json`'s on the same markers,
/// field for field, after each edit of a sequence (the incremental path).
#[test]
fn evaluate_answers_what_evaluate_json_prints() {
    for (scene, args) in [
        (U_SHAPE, &["--resolution", "96"][..]),
        ("scenes/warehouse.toml", &["--cell-size", "0.2"][..]),
    ] {
        let s = Server::start(scene, args);
        let (_, sc) = s.call("GET", "/api/scene", None);
        let mut marks: Vec<[f64; 2]> = sc["landmarks"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| [l["x"].as_f64().unwrap(), l["y"].as_f64().unwrap()])
            .collect();
        // Points of W: centres of free cells a third and two thirds along.
        let g = &sc["grid"];
        let (nx, h) = (
            g["nx"].as_u64().unwrap() as usize,
            g["cell_size"].as_f64().unwrap(),
        );
        let o = [
            g["origin"][0].as_f64().unwrap(),
            g["origin"][1].as_f64().unwrap(),
        ];
        let free: Vec<usize> = unruns(&sc["free"])
            .iter()
            .enumerate()
            .filter(|(_, v)| **v == 1)
            .map(|(c, _)| c)
            .collect();
        let centre = |c: usize| {
            [
                o[0] + ((c % nx) as f64 + 0.5) * h,
                o[1] + ((c / nx) as f64 + 0.5) * h,
            ]
        };
        let (a, b) = (
            centre(free[free.len() / 3]),
            centre(free[2 * free.len() / 3]),
        );
        for e in 0..4 {
            match e {
                0 => {}
                1 => marks[0] = a,
                2 => {
                    marks.remove(1);
                }
                _ => marks.push(b),
            }
            let (st, got) = s.evaluate(&marks);
            assert_eq!(st, 200, "{scene} edit {e}: {got}");
            let csv = s.cwd.path().join("edit.csv");
            let text: String = std::iter::once("x,y".to_string())
                .chain(
                    positions(&got)
                        .iter()
                        .map(|p| format!("{:?},{:?}", p[0], p[1])),
                )
                .collect::<Vec<_>>()
                .join("\n");
            std::fs::write(&csv, text).unwrap();
            let o = bin()
                .arg("evaluate")
                .arg(scene)
                .args(args)
                .args(["--backend", "cpu", "--json", "--landmarks-file"])
                .arg(&csv)
                .output()
                .unwrap();
            assert_eq!(
                o.status.code(),
                Some(0),
                "{}",
                String::from_utf8_lossy(&o.stderr)
            );
            let want: Value = serde_json::from_slice(&o.stdout).unwrap();
            let want = want.as_object().unwrap();
            assert!(want.len() > 10, "{want:?}");
            for (k, v) in want {
                assert_eq!(&got[k], v, "{scene} edit {e}: field {k}");
            }
            std::fs::remove_file(&csv).unwrap();
            let view = &got["view"];
            let g = &sc["grid"];
            let cells = g["nx"].as_u64().unwrap() * g["ny"].as_u64().unwrap();
            assert_eq!(view["counts"]["length"], cells);
            assert_eq!(view["any"]["length"], cells);
        }
        assert_eq!(
            std::fs::read_dir(s.cwd.path()).unwrap().count(),
            0,
            "nothing written in the working folder"
        );
    }
}

#[test]
fn save_writes_one_generation_into_out_and_nowhere_else() {
    let s = Server::start(U_SHAPE, &["--resolution", "48"]);
    let marks = [[5.0, 0.0], [0.0, 2.0], [10.0, 8.0], [4.5, 1.5]];
    let body = serde_json::json!({ "landmarks": marks, "names": ["a", "b", "c", "d"] }).to_string();
    let (st, v) = s.call("POST", "/api/save", Some(&body));
    assert_eq!(st, 200, "{v}");
    let mut names: Vec<String> = std::fs::read_dir(&s.out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, [".generation", "markers.csv", "scene.toml"]);
    let csv = std::fs::read_to_string(s.out.join("markers.csv")).unwrap();
    assert!(
        csv.starts_with("name,x,y") && csv.contains("\nd,4.5,1.5"),
        "{csv}"
    );
    // The scene written reads back to the same placement and measures.
    let (_, live) = s.evaluate(&marks);
    let o = bin()
        .args(["evaluate", "--json", "--backend", "cpu"])
        .arg(s.out.join("scene.toml"))
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let back: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(back["landmarks"], live["landmarks"]);
    assert_eq!(back["localizable_voxels"], live["localizable_voxels"]);
    // A second save replaces the first's files.
    let (st, _) = s.call("POST", "/api/save", Some("{\"landmarks\": [[5.0, 0.0]]}"));
    assert_eq!(st, 200);
    let csv = std::fs::read_to_string(s.out.join("markers.csv")).unwrap();
    assert_eq!(csv.lines().count(), 2, "{csv}");
    assert_eq!(std::fs::read_dir(s.cwd.path()).unwrap().count(), 0);
    // The page's last placement is the one saved: nothing to lose.
    assert_eq!(s.evaluate(&[[5.0, 0.0]]).0, 200);
    let (code, secs, err) = s.stop("TERM");
    assert_eq!(code, Some(0), "{err}");
    assert!(secs < 3.0, "{secs} s");
    assert!(err.contains("nothing was lost"), "{err}");
}

#[test]
fn optimise_from_here_reports_progress_and_cancels() {
    let s = Server::start(U_SHAPE, &["--resolution", "64"]);
    let start = [[5.0, 0.0], [0.0, 2.0], [10.0, 2.0], [5.0, 3.0]];
    let body = serde_json::json!({ "landmarks": start, "budget": 40 }).to_string();
    let (st, v) = s.call("POST", "/api/optimize", Some(&body));
    assert_eq!(st, 202, "{v}");
    let t = Instant::now();
    let done = loop {
        let (_, v) = s.call("GET", "/api/optimize", None);
        if v["state"] != "running" {
            break v;
        }
        assert!(t.elapsed() < Duration::from_secs(120), "{v}");
        std::thread::sleep(Duration::from_millis(100));
    };
    assert_eq!(done["state"], "done", "{done}");
    assert_eq!(done["best"].as_array().unwrap().len(), 4, "{done}");
    assert!(done["evaluations"].as_u64().unwrap() >= 40, "{done}");
    assert!(
        done["best_value"].as_f64().unwrap() >= done["start_value"].as_f64().unwrap(),
        "{done}"
    );
    // A long one, cancelled; a second while it runs is refused.
    let body = serde_json::json!({ "landmarks": start, "budget": 1_000_000 }).to_string();
    assert_eq!(s.call("POST", "/api/optimize", Some(&body)).0, 202);
    assert_eq!(s.call("POST", "/api/optimize", Some(&body)).0, 409);
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(s.call("DELETE", "/api/optimize", None).0, 200);
    let t = Instant::now();
    loop {
        let (_, v) = s.call("GET", "/api/optimize", None);
        if v["state"] == "cancelled" {
            break;
        }
        assert!(t.elapsed() < Duration::from_secs(10), "not cancelled: {v}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// "Optimise from here" adding markers (`"add"`): the current markers
/// stay bit for bit where they are (`optimize --existing`'s semantics) and
/// the markers added keep d_lim (the scene's 1) from every marker.
#[test]
fn optimise_from_here_adds_markers_around_the_current_ones() {
    let s = Server::start(U_SHAPE, &["--resolution", "48"]);
    let start = [[5.0, 0.0], [0.0, 2.0], [10.0, 2.0]];
    let body = serde_json::json!({ "landmarks": start, "budget": 40, "add": 2 }).to_string();
    let (st, v) = s.call("POST", "/api/optimize", Some(&body));
    assert_eq!(st, 202, "{v}");
    let t = Instant::now();
    let done = loop {
        let (_, v) = s.call("GET", "/api/optimize", None);
        if v["state"] != "running" {
            break v;
        }
        assert!(t.elapsed() < Duration::from_secs(120), "{v}");
        std::thread::sleep(Duration::from_millis(100));
    };
    assert_eq!(done["state"], "done", "{done}");
    let best: Vec<[f64; 2]> = serde_json::from_value(done["best"].clone()).unwrap();
    assert_eq!(best.len(), 5, "{done}");
    assert_eq!(&best[..3], &start[..], "the current markers moved: {done}");
    for b in 3..5 {
        for a in 0..b {
            let d = ((best[a][0] - best[b][0]).powi(2) + (best[a][1] - best[b][1]).powi(2)).sqrt();
            assert!(d >= 1.0, "markers {a} and {b} are {d} apart: {done}");
        }
    }
    assert!(
        done["best_value"].as_f64().unwrap() > done["start_value"].as_f64().unwrap(),
        "{done}"
    );
}

#[test]
fn ctrl_c_says_what_was_not_saved() {
    let s = Server::start(U_SHAPE, &["--resolution", "32"]);
    let (st, _) = s.evaluate(&[[5.0, 0.0], [0.0, 2.5]]);
    assert_eq!(st, 200);
    let (code, secs, err) = s.stop("INT");
    assert_eq!(code, Some(0), "{err}");
    assert!(secs < 3.0, "{secs} s");
    assert!(
        err.contains("was not saved") && err.contains("\nx,y\n5,0\n0,2.5"),
        "{err}"
    );
}

#[test]
fn sigterm_ends_it_within_3_s_while_a_search_runs() {
    let s = Server::start(U_SHAPE, &["--resolution", "64"]);
    let body = serde_json::json!({ "landmarks": [[5.0, 0.0], [0.0, 2.0]], "budget": 1_000_000 })
        .to_string();
    assert_eq!(s.call("POST", "/api/optimize", Some(&body)).0, 202);
    std::thread::sleep(Duration::from_millis(500));
    let (code, secs, err) = s.stop("TERM");
    assert_eq!(code, Some(0), "{err}");
    assert!(secs < 3.0, "{secs} s: {err}");
    assert!(
        err.contains("stopped (Ctrl-C, SIGTERM or SIGHUP)") && err.contains("nothing was lost"),
        "{err}"
    );
}
