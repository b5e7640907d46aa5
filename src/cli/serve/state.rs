//! What the requests share: the scene, the placement being edited (one
//! [`Live`] behind a lock: edits are evaluated one at a time, in the order
//! they arrive), the search under way, and what was saved, so that the end
//! can say what was lost.

use anyhow::Result;
use glam::DVec2;
use locspace::live::Live;
use locspace::live::improve::{Improved, Settings, Step, Watch, improve};
use locspace::{BackendChoice, Engine, Scene};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// A search's state as the page polls it.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SearchStatus {
    /// Which search (1, 2, ... in this server's life; 0: none yet).
    pub id: u64,
    /// "idle", "running", "done", "cancelled" or "failed".
    pub state: &'static str,
    pub evaluations: u64,
    pub budget: u64,
    pub start_value: Option<f64>,
    pub best_value: Option<f64>,
    /// The best placement so far (on the search grid), snapped.
    pub best: Vec<[f64; 2]>,
    pub error: Option<String>,
    pub seconds: f64,
}

struct Search {
    status: SearchStatus,
    cancel: Arc<AtomicBool>,
    started: Instant,
}

/// What was last saved, and when.
struct Saved {
    positions: Vec<DVec2>,
    what: String,
}

pub struct App {
    scene: Scene,
    live: Mutex<Live<'static>>,
    token: String,
    port: u16,
    out: PathBuf,
    backend: BackendChoice,
    budget: u64,
    search: Mutex<Search>,
    saved: Mutex<Saved>,
    /// Requests being answered now.
    pub in_flight: AtomicUsize,
    stopping: AtomicBool,
}

/// Locks `m`, a poisoned lock taken as it is (a panic in one request must
/// not end the others).
pub fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl App {
    pub fn new(
        scene: Scene,
        engine: Engine,
        addr: SocketAddr,
        out: PathBuf,
        backend: BackendChoice,
        budget: u64,
    ) -> Result<App> {
        // The engine lives as long as the process: the placement borrows it.
        let engine: &'static Engine = Box::leak(Box::new(engine));
        let mut live = Live::new(engine, scene.optimize.min_distance)?;
        let own = scene.landmark_positions();
        live.set(&own)?;
        Ok(App {
            token: token()?,
            port: addr.port(),
            live: Mutex::new(live),
            out,
            backend,
            budget,
            search: Mutex::new(Search {
                status: SearchStatus {
                    state: "idle",
                    ..SearchStatus::default()
                },
                cancel: Arc::new(AtomicBool::new(false)),
                started: Instant::now(),
            }),
            saved: Mutex::new(Saved {
                positions: own,
                what: format!("the markers of {}", scene.origin),
            }),
            scene,
            in_flight: AtomicUsize::new(0),
            stopping: AtomicBool::new(false),
        })
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    pub fn token(&self) -> &str {
        &self.token
    }

    /// Whether a Host header names this server ([`host_allowed`]).
    pub fn host_ok(&self, host: &str) -> bool {
        host_allowed(host, self.port)
    }

    pub fn live(&self) -> MutexGuard<'_, Live<'static>> {
        lock(&self.live)
    }

    pub fn out(&self) -> &std::path::Path {
        &self.out
    }

    pub fn budget(&self) -> u64 {
        self.budget
    }

    /// The spacing edits and the search keep: `optimize`'s (the scene's
    /// `min_distance`, else 2% of the workspace's diagonal).
    pub fn spacing(&self) -> f64 {
        locspace::optimize::sweep::d_lim_of(&self.scene)
    }

    /// Writes markers.csv and scene.toml of `positions` (with `names`, when
    /// given) into the output folder as one generation; returns the files.
    pub fn save(&self, positions: &[DVec2], names: Option<&[String]>) -> Result<Vec<PathBuf>> {
        let mut scene = self.scene.with_landmarks(positions)?;
        for (l, n) in scene.landmarks.iter_mut().zip(names.unwrap_or(&[])) {
            l.name = (!n.trim().is_empty()).then(|| n.trim().to_string());
        }
        // Not `OutArgs::begin`: it would make an interrupt give the save up,
        // and the interrupt is the server's to handle (`http::serve`).
        let generation = locspace::output::generation::Generation::begin(&self.out, "serve")?;
        let header = format!(
            "# Written by `locspace-gpu serve` from {}: {} markers as edited in the browser.\n",
            self.scene.origin,
            positions.len()
        );
        let toml = format!("{header}{}", scene.to_toml());
        let csv = locspace::output::markers::markers_csv(&scene)?;
        let ((), files) = generation.write(|staging| {
            locspace::output::atomic_write(&staging.path().join("markers.csv"), &csv)?;
            locspace::output::atomic_write(&staging.path().join("scene.toml"), toml.as_bytes())
        })?;
        *lock(&self.saved) = Saved {
            positions: positions.to_vec(),
            what: format!(
                "saved to {} at {}",
                self.out.display(),
                clock(std::time::SystemTime::now())
            ),
        };
        Ok(files)
    }

    /// Starts "optimise from here" from `start` (placed); the status of
    /// the one running as the error when there is one.
    pub fn start_search(
        self: &Arc<Self>,
        start: Vec<DVec2>,
        (budget, add): (u64, usize),
    ) -> Result<SearchStatus, Box<SearchStatus>> {
        let mut s = lock(&self.search);
        if s.status.state == "running" || self.stopping.load(Ordering::SeqCst) {
            return Err(Box::new(s.status.clone()));
        }
        let cancel = Arc::new(AtomicBool::new(false));
        *s = Search {
            status: SearchStatus {
                id: s.status.id + 1,
                state: "running",
                budget,
                ..SearchStatus::default()
            },
            cancel: cancel.clone(),
            started: Instant::now(),
        };
        let status = s.status.clone();
        drop(s);
        let app = self.clone();
        // What `optimize` runs on the scene unless told otherwise (the
        // library's defaults), with the budget asked.
        let defaults = locspace::optimize::SweepConfig::for_scene(&self.scene);
        let settings = Settings {
            budget,
            population: defaults.population,
            seed: defaults.seed,
            search_resolution: defaults.search_resolution,
            d_lim: defaults.d_lim,
            placement: self.scene.optimize.placement,
            add,
        };
        std::thread::spawn(move || {
            let mut watch = Progress {
                app: &app,
                cancel: &cancel,
            };
            let r = improve(&app.scene, &start, &settings, app.backend, &mut watch);
            app.finish_search(r);
        });
        Ok(status)
    }

    fn finish_search(&self, r: locspace::Result<Improved>) {
        let mut s = lock(&self.search);
        s.status.seconds = s.started.elapsed().as_secs_f64();
        match r {
            Ok(i) => {
                s.status.state = if i.stopped { "cancelled" } else { "done" };
                record(&mut s.status, &i.last);
            }
            Err(e) => {
                s.status.state = "failed";
                s.status.error = Some(e.to_string());
            }
        }
    }

    pub fn search_status(&self) -> SearchStatus {
        let s = lock(&self.search);
        let mut st = s.status.clone();
        if st.state == "running" {
            st.seconds = s.started.elapsed().as_secs_f64();
        }
        st
    }

    /// Asks the search under way to stop (it does between two chunks).
    pub fn cancel_search(&self) -> SearchStatus {
        let s = lock(&self.search);
        s.cancel.store(true, Ordering::SeqCst);
        s.status.clone()
    }

    /// Stops accepting searches and stops the one under way.
    pub fn stop_search(&self) {
        self.stopping.store(true, Ordering::SeqCst);
        self.cancel_search();
    }

    /// Waits until no request is being answered, `limit` at most.
    pub async fn drained(&self, limit: Duration) {
        let t = Instant::now();
        while self.in_flight.load(Ordering::SeqCst) > 0 && t.elapsed() < limit {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// What the end says: nothing lost when the placement last evaluated
    /// is the one saved (or the scene's own), else that placement, so that
    /// it can be typed back.
    pub fn what_was_lost(&self) -> String {
        let saved = lock(&self.saved);
        // An evaluation still under way holds the placement: not waited for.
        let last = match self.live.try_lock() {
            Ok(live) => live.positions().to_vec(),
            Err(std::sync::TryLockError::Poisoned(e)) => e.into_inner().positions().to_vec(),
            Err(std::sync::TryLockError::WouldBlock) => {
                return format!(
                    "an edit was being evaluated when it stopped: the placement the page showed last may not be saved (the last saved is {})",
                    saved.what
                );
            }
        };
        let busy = self.in_flight.load(Ordering::SeqCst);
        let cut = if busy > 0 {
            format!(" ({busy} request(s) were cut off unanswered)")
        } else {
            String::new()
        };
        if last == saved.positions {
            return format!(
                "nothing was lost: the placement last edited is {}{cut}",
                saved.what
            );
        }
        let csv: String = last.iter().map(|p| format!("\n{},{}", p.x, p.y)).collect();
        format!(
            "the placement last edited ({} markers) was not saved (the last saved is {}){cut}; its markers, as a --landmarks-file:\nx,y{csv}",
            last.len(),
            saved.what
        )
    }
}

/// The search's side of [`Watch`].
struct Progress<'a> {
    app: &'a App,
    cancel: &'a AtomicBool,
}

impl Watch for Progress<'_> {
    fn step(&mut self, step: &Step) {
        let mut s = lock(&self.app.search);
        record(&mut s.status, step);
    }

    fn stop(&mut self) -> bool {
        self.cancel.load(Ordering::SeqCst) || self.app.stopping.load(Ordering::SeqCst)
    }
}

fn record(status: &mut SearchStatus, step: &Step) {
    status.evaluations = step.evaluations;
    status.budget = step.budget;
    status.start_value = Some(step.start_value);
    status.best_value = Some(step.best_value);
    status.best = step.best.iter().map(|p| [p.x, p.y]).collect();
}

/// A token of 256 bits from the operating system, in hex.
fn token() -> Result<String> {
    let mut b = [0u8; 32];
    getrandom::fill(&mut b).map_err(|e| anyhow::anyhow!("no random token: {e}"))?;
    Ok(b.iter().map(|x| format!("{x:02x}")).collect())
}

/// Whether a Host header names this server, listening on `port`: the
/// port, and `localhost` or an address (never another name: a page of
/// another site whose name was made to resolve here, DNS rebinding, sends
/// its own name).
pub fn host_allowed(host: &str, port: u16) -> bool {
    let (name, p) = match host.rsplit_once(':') {
        Some((n, p)) if !n.is_empty() && (n.starts_with('[') == n.ends_with(']')) => {
            (n, p.parse::<u16>().ok())
        }
        _ => (host, Some(80)),
    };
    if p != Some(port) {
        return false;
    }
    let name = name.trim_start_matches('[').trim_end_matches(']');
    name.eq_ignore_ascii_case("localhost") || name.parse::<std::net::IpAddr>().is_ok()
}

/// UTC time of day, HH:MM:SS.
fn clock(t: std::time::SystemTime) -> String {
    let s = t
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    format!("{:02}:{:02}:{:02} UTC", s / 3600 % 24, s / 60 % 60, s % 60)
}
