//! The connections and the checks every request passes before any route:
//! the Host header (421 for a name other than this server's: DNS
//! rebinding), the token (401 without one, 403 with a wrong one), the body
//! (413 over [`BODY_LIMIT`], 408 when it is not sent within
//! [`BODY_TIME`]), then the route ([`super::api`]; 404 for any other path:
//! no path is ever looked up on the file system).
//!
//! hyper on tokio: a connection is a task, not a thread, so a slow client
//! holds no worker; headers must arrive within [`HEADER_TIME`]; at most
//! [`MAX_CONNECTIONS`] at once (more are closed on arrival). The
//! evaluations run on tokio's blocking threads, so that a long one does not
//! stall the answers that need no evaluation (the scene, a search's
//! status).

use super::api;
use super::state::App;
use http_body_util::{BodyExt, Full, Limited};
use hyper::body::Bytes;
use hyper::body::Incoming;
use hyper::header::{self, HeaderValue};
use hyper::service::service_fn;
use hyper::{Method, Request, Response, StatusCode};
use hyper_util::rt::{TokioIo, TokioTimer};
use std::convert::Infallible;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;
use tokio::net::TcpListener;

/// Largest request body (a placement of 65,535 markers is about 2.5 MB).
pub const BODY_LIMIT: usize = 4 << 20;
/// Time a client has to send a request's headers, and its body.
pub const HEADER_TIME: Duration = Duration::from_secs(10);
pub const BODY_TIME: Duration = Duration::from_secs(10);
/// Connections at once.
pub const MAX_CONNECTIONS: usize = 256;

pub type Reply = Response<Full<Bytes>>;

/// Accepts connections until Ctrl-C or SIGTERM; returns which.
pub async fn serve(listener: TcpListener, app: Arc<App>) -> &'static str {
    let slots = Arc::new(tokio::sync::Semaphore::new(MAX_CONNECTIONS));
    let stop = stop_signal();
    tokio::pin!(stop);
    loop {
        let accepted = tokio::select! {
            why = &mut stop => return why,
            a = listener.accept() => a,
        };
        let Ok((stream, _)) = accepted else {
            // Out of file descriptors and the like: wait, do not spin.
            tokio::time::sleep(Duration::from_millis(50)).await;
            continue;
        };
        let Ok(slot) = slots.clone().try_acquire_owned() else {
            drop(stream);
            continue;
        };
        let app = app.clone();
        tokio::spawn(async move {
            let service = service_fn(move |req| answer(app.clone(), req));
            let _ = hyper::server::conn::http1::Builder::new()
                .timer(TokioTimer::new())
                .header_read_timeout(HEADER_TIME)
                .max_buf_size(64 << 10)
                .serve_connection(TokioIo::new(stream), service)
                .await;
            drop(slot);
        });
    }
}

/// Ctrl-C, SIGTERM or SIGHUP: the process's one handler (`cli::signal`,
/// which cannot tell them apart) wakes the server instead of ending the
/// process.
async fn stop_signal() -> &'static str {
    let woken = std::sync::Arc::new(tokio::sync::Notify::new());
    let w = woken.clone();
    super::super::signal::on_interrupt(move || w.notify_one());
    woken.notified().await;
    "Ctrl-C, SIGTERM or SIGHUP"
}

/// Counts a request in flight while it lives.
struct InFlight(Arc<App>);

impl Drop for InFlight {
    fn drop(&mut self) {
        self.0.in_flight.fetch_sub(1, Ordering::SeqCst);
    }
}

async fn answer(app: Arc<App>, req: Request<Incoming>) -> Result<Reply, Infallible> {
    app.in_flight.fetch_add(1, Ordering::SeqCst);
    let _counted = InFlight(app.clone());
    Ok(match checked(&app, &req) {
        Err(r) => r,
        Ok(()) => route(app.clone(), req).await,
    })
}

/// The Host header and the token.
fn checked(app: &App, req: &Request<Incoming>) -> Result<(), Reply> {
    let host = req
        .headers()
        .get(header::HOST)
        .and_then(|h| h.to_str().ok());
    let Some(host) = host.or(req.uri().authority().map(|a| a.as_str())) else {
        return Err(error(StatusCode::BAD_REQUEST, "no Host header"));
    };
    if !app.host_ok(host) {
        return Err(error(
            StatusCode::MISDIRECTED_REQUEST,
            &format!(
                "Host {host:?} is not this server: open the URL that serve printed (localhost or an address, with its port)"
            ),
        ));
    }
    let given = if req.uri().path() == "/" {
        query_token(req.uri().query())
    } else {
        bearer(req)
    };
    match given {
        None => {
            let mut r = error(
                StatusCode::UNAUTHORIZED,
                "no token: open the URL that serve printed (with ?token=...); API requests send Authorization: Bearer TOKEN",
            );
            r.headers_mut()
                .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
            Err(r)
        }
        Some(t) if same(t.as_bytes(), app.token().as_bytes()) => Ok(()),
        Some(_) => Err(error(StatusCode::FORBIDDEN, "wrong token")),
    }
}

fn query_token(query: Option<&str>) -> Option<&str> {
    query?.split('&').find_map(|kv| kv.strip_prefix("token="))
}

fn bearer(req: &Request<Incoming>) -> Option<&str> {
    let v = req.headers().get(header::AUTHORIZATION)?.to_str().ok()?;
    let (scheme, t) = v.trim().split_once(' ')?;
    scheme.eq_ignore_ascii_case("bearer").then(|| t.trim())
}

/// Equal, in a time that does not depend on where they differ.
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
}

async fn route(app: Arc<App>, req: Request<Incoming>) -> Reply {
    let (method, path) = (req.method().clone(), req.uri().path().to_string());
    let allow = match path.as_str() {
        "/" => "GET",
        "/api/scene" => "GET",
        "/api/evaluate" | "/api/cell" | "/api/save" => "POST",
        "/api/optimize" => "GET, POST, DELETE",
        _ => return error(StatusCode::NOT_FOUND, &format!("no such page: {path}")),
    };
    if !allow.split(", ").any(|m| m == method.as_str()) {
        let mut r = error(
            StatusCode::METHOD_NOT_ALLOWED,
            &format!("{method} {path}: use {allow}"),
        );
        r.headers_mut()
            .insert(header::ALLOW, HeaderValue::from_static(allow));
        return r;
    }
    if method == Method::GET || method == Method::DELETE {
        return match (path.as_str(), method) {
            ("/", _) => page(),
            ("/api/scene", _) => api::scene(&app),
            (_, Method::DELETE) => api::json(StatusCode::OK, &app.cancel_search()),
            _ => api::json(StatusCode::OK, &app.search_status()),
        };
    }
    let body = match body(req).await {
        Ok(b) => b,
        Err(r) => return r,
    };
    // The work runs where blocking is allowed; a panic in it is a 500 for
    // this request alone.
    let task = tokio::task::spawn_blocking(move || api::post(&app, &path, &body));
    task.await.unwrap_or_else(|_| {
        error(
            StatusCode::INTERNAL_SERVER_ERROR,
            "the request failed inside the server (a bug: please report it)",
        )
    })
}

/// The body, within the limits.
async fn body(req: Request<Incoming>) -> Result<Bytes, Reply> {
    let too_big = || {
        error(
            StatusCode::PAYLOAD_TOO_LARGE,
            &format!("the body is over {} bytes", BODY_LIMIT),
        )
    };
    let declared = req
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    if declared.is_some_and(|n| n > BODY_LIMIT as u64) {
        return Err(too_big());
    }
    let read = Limited::new(req.into_body(), BODY_LIMIT).collect();
    match tokio::time::timeout(BODY_TIME, read).await {
        Err(_) => Err(error(
            StatusCode::REQUEST_TIMEOUT,
            &format!("the body did not arrive within {} s", BODY_TIME.as_secs()),
        )),
        Ok(Err(e)) if e.is::<http_body_util::LengthLimitError>() => Err(too_big()),
        Ok(Err(e)) => Err(error(
            StatusCode::BAD_REQUEST,
            &format!("cannot read the body: {e}"),
        )),
        Ok(Ok(b)) => Ok(b.to_bytes()),
    }
}

/// The editor page (from memory).
fn page() -> Reply {
    let mut r = Response::new(Full::new(Bytes::from_static(api::PAGE.as_bytes())));
    let h = r.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("text/html; charset=utf-8"),
    );
    // Nothing but itself and this server: no network beyond it.
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(
            "default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src data:; connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'",
        ),
    );
    // The token is in the address: never sent on as a referrer.
    h.insert(
        header::REFERRER_POLICY,
        HeaderValue::from_static("no-referrer"),
    );
    common(r)
}

/// Headers of every answer.
pub fn common(mut r: Reply) -> Reply {
    let h = r.headers_mut();
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    r
}

/// A JSON error answer: `{"error": message}`.
pub fn error(status: StatusCode, message: &str) -> Reply {
    api::json(status, &serde_json::json!({ "error": message }))
}
