//! `locspace-gpu serve`: the live editor. A local web server
//! after Jupyter's: loopback by default, a random token in the URL it
//! prints first, the Host header checked (DNS rebinding), no request path
//! that reaches the file system (the page is served from memory), limits
//! on bodies and times. The evaluation is the library's
//! ([`locspace::live::Live`]); this module owns the process: flags, the
//! listening socket, signals and what is said when it ends.
//!
//! Rooms: `http` (the connection, the checks every request passes, the
//! routes), `api` (the JSON of each route), `state` (what the requests
//! share: the placement being edited, the search under way, the saves).

mod api;
mod http;
mod state;

use anyhow::{Context, Result};
use clap::Args;
use state::App;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

#[derive(Args)]
pub struct ServeArgs {
    #[command(flatten)]
    pub scene: super::SceneArgs,
    #[command(flatten)]
    pub backend: super::BackendArgs,
    /// Port to listen on (0: a free one, chosen by the system).
    #[arg(long, default_value_t = 0)]
    pub port: u16,
    /// Address to listen on. Only the loopback address is safe: any other
    /// lets whoever reaches it and holds the token edit and save (with a
    /// warning).
    #[arg(long, default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    pub host: IpAddr,
    /// Folder that "Save" writes markers.csv and scene.toml into (default out/serve-<scene>); nothing else is written.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Evaluations of "Optimise from here" (optimize's --budget).
    #[arg(long, default_value_t = locspace::optimize::sweep::DEFAULT_BUDGET)]
    pub budget: u64,
}

/// How long a stop waits for requests under way before the process ends
/// (Ctrl-C and SIGTERM end it within 3 s).
const DRAIN: Duration = Duration::from_millis(1500);

pub fn run(a: ServeArgs) -> Result<i32> {
    let scene = a.scene.load()?;
    let engine = a.backend.engine(&scene)?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("out/serve-{}", a.scene.stem())));
    if !a.host.is_loopback() {
        errln!(
            "warning: serving on {}, not the loopback address: whoever can reach it and holds the token can edit and save into {}; the page and the token travel unencrypted (plain HTTP)",
            a.host,
            out.display()
        );
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the server's runtime")?;
    let listener = runtime
        .block_on(tokio::net::TcpListener::bind(SocketAddr::new(
            a.host, a.port,
        )))
        .with_context(|| format!("cannot listen on {}:{}", a.host, a.port))?;
    let addr = listener.local_addr().context("the listening address")?;
    let app = Arc::new(App::new(
        scene,
        engine,
        addr,
        out,
        a.backend.backend,
        a.budget,
    )?);
    let host = match addr.ip() {
        IpAddr::V6(ip) => format!("[{ip}]"),
        ip => ip.to_string(),
    };
    outln!("http://{host}:{}/?token={}", addr.port(), app.token());
    errln!(
        "serving {} ({} markers) on {}: open the URL above; Ctrl-C stops",
        app.scene().name,
        app.scene().landmarks.len(),
        addr
    );
    let why = runtime.block_on(http::serve(listener, app.clone()));
    app.stop_search();
    runtime.block_on(app.drained(DRAIN));
    runtime.shutdown_timeout(Duration::from_millis(300));
    errln!("stopped ({why}); {}", app.what_was_lost());
    Ok(0)
}
