//! The accept loop: each connection served by hyper's HTTP/1 server under
//! [`Connections`]' limits, with graceful shutdown.
//!
//! `axum::serve` has no limits of its own: a client that sends half a header line, or keeps
//! an idle keep-alive socket, holds a task and a file descriptor for ever, and enough of
//! them exhaust the process's file limit, after which the server accepts nobody (health
//! checks included) without saying why. Here every connection has a deadline whenever no
//! request is in flight (the header timeout once a request's first byte has arrived, the
//! idle timeout before that), and past `max_connections` a new connection is answered 503
//! and closed at once, logged and counted, instead of waiting in the backlog.
//!
//! hyper's own `header_read_timeout` is not used: its clock also runs while a keep-alive
//! connection waits for its next request, so it cannot be shorter than the idle timeout.

use super::config::Connections;
use super::error::{ApiError, PROBLEM_JSON};
use super::sync;
use super::telemetry::{CONNECTIONS_OPEN, CONNECTIONS_REFUSED, CONNECTIONS_TIMED_OUT};
use axum::Router;
use hyper::body::Incoming;
use hyper_util::rt::TokioIo;
use hyper_util::service::TowerToHyperService;
use std::future::Future;
use std::io;
use std::pin::{pin, Pin};
use std::sync::{Arc, Mutex, MutexGuard};
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{watch, Notify, Semaphore};
use tokio::time::Instant;

/// What a connection past the limit gets before it is closed: the 503 problem document
/// `POST /route` sends when overloaded, so the client (and its operator) sees why instead
/// of a bare reset.
fn refusal(limit: usize) -> Vec<u8> {
    let problem = ApiError::Overloaded {
        detail: format!("this server's limit of {limit} open connections is reached"),
        retry_after_s: 1,
    }
    .problem();
    let body = serde_json::to_vec(&problem).unwrap_or_default();
    let mut response = format!(
        "HTTP/1.1 503 Service Unavailable\r\ncontent-type: {PROBLEM_JSON}\r\nretry-after: 1\r\n\
         connection: close\r\ncontent-length: {}\r\n\r\n",
        body.len()
    )
    .into_bytes();
    response.extend_from_slice(&body);
    response
}

/// Serves `app` on `listener` until `shutdown` resolves, then lets open connections finish
/// (idle ones close at once) and returns when all are closed.
pub async fn serve(
    listener: TcpListener,
    app: Router,
    limits: Connections,
    shutdown: impl Future<Output = ()>,
) -> io::Result<()> {
    let slots = Arc::new(Semaphore::new(limits.max_connections.max(1)));
    let refusal = refusal(limits.max_connections);
    let limits = Arc::new(limits);
    // Connection tasks hold a receiver: `closed()` on the sender is "all of them ended".
    let (stop_tx, stop_rx) = watch::channel(false);
    let mut shutdown = pin!(shutdown);
    loop {
        let (stream, peer) = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok(pair) => pair,
                Err(err) => {
                    accept_failed(err).await;
                    continue;
                }
            },
            () = &mut shutdown => break,
        };
        let Ok(slot) = slots.clone().try_acquire_owned() else {
            refuse(stream, peer, &refusal);
            continue;
        };
        let app = app.clone();
        let limits = limits.clone();
        let stop = stop_rx.clone();
        tokio::spawn(async move {
            metrics::gauge!(CONNECTIONS_OPEN).increment(1.0);
            serve_connection(stream, app, &limits, stop).await;
            metrics::gauge!(CONNECTIONS_OPEN).decrement(1.0);
            drop(slot);
        });
    }
    drop(listener);
    let _ = stop_tx.send(true);
    drop(stop_rx);
    stop_tx.closed().await;
    Ok(())
}

/// Errors of one accept: a connection reset before it was accepted is that client's
/// problem; anything else (out of file descriptors) would repeat at once, so wait a little.
async fn accept_failed(err: io::Error) {
    use io::ErrorKind::{ConnectionAborted, ConnectionRefused, ConnectionReset};
    if matches!(
        err.kind(),
        ConnectionAborted | ConnectionRefused | ConnectionReset
    ) {
        return;
    }
    tracing::error!(error = %err, "accepting a connection failed");
    tokio::time::sleep(Duration::from_millis(250)).await;
}

/// Past the limit: a best-effort 503 (never waiting on the client) and close.
fn refuse(stream: TcpStream, peer: std::net::SocketAddr, refusal: &[u8]) {
    metrics::counter!(CONNECTIONS_REFUSED).increment(1);
    tracing::warn!(%peer, "connection limit reached: refusing a connection");
    // A new socket's send buffer takes these few bytes whole; if not, the close says enough.
    let _ = stream.try_write(refusal);
}

async fn serve_connection(
    stream: TcpStream,
    app: Router,
    limits: &Connections,
    mut stop: watch::Receiver<bool>,
) {
    let _ = stream.set_nodelay(true);
    let activity = Arc::new(Activity::new());
    let io = TokioIo::new(Tracked {
        inner: stream,
        activity: activity.clone(),
    });
    let service = TowerToHyperService::new(app);
    let service = {
        let activity = activity.clone();
        hyper::service::service_fn(move |request: hyper::Request<Incoming>| {
            // From here the handler owns the time: the body has its own timeout
            // (`extract`), and solves have their budget.
            let in_flight = activity.request_started();
            let response = hyper::service::Service::call(&service, request);
            async move {
                let response = response.await;
                drop(in_flight);
                response
            }
        })
    };
    let mut builder = hyper::server::conn::http1::Builder::new();
    builder.keep_alive(true).header_read_timeout(None);
    let mut conn = pin!(builder.serve_connection(io, service));
    let mut stopping = false;
    loop {
        let deadline = activity.deadline(limits);
        let expiry = async {
            match deadline {
                Some((at, _)) => tokio::time::sleep_until(at).await,
                None => std::future::pending().await,
            }
        };
        tokio::select! {
            result = conn.as_mut() => {
                if let Err(err) = result {
                    tracing::debug!(error = %err, "connection ended with an error");
                }
                return;
            }
            () = activity.changed.notified() => {}
            () = expiry => {
                // Only the deadline that is still current counts: a request may have
                // started since it was computed.
                if let Some((at, reason)) = activity.deadline(limits) {
                    if at <= Instant::now() {
                        metrics::counter!(CONNECTIONS_TIMED_OUT, "reason" => reason).increment(1);
                        tracing::debug!(reason, "closing a connection past its timeout");
                        return;
                    }
                }
            }
            changed = stop.changed(), if !stopping => {
                stopping = true;
                if changed.is_ok() {
                    // Idle connections close now; one with a request in flight after its
                    // response.
                    conn.as_mut().graceful_shutdown();
                }
            }
        }
    }
}

/// What the timeouts need to know about one connection, updated by its IO and its service.
struct Activity {
    state: Mutex<State>,
    /// Woken when a deadline may have moved (a request ended, or a request's first byte
    /// arrived), so the connection's task recomputes it.
    changed: Notify,
}

struct State {
    in_flight: usize,
    /// When the connection last had nothing to do: opened, or a response was handed over.
    idle_since: Instant,
    /// When the last bytes were written (a slow reader of a large response is not idle).
    last_write: Instant,
    /// The first byte of a request whose headers have not all arrived.
    head_started: Option<Instant>,
}

impl Activity {
    fn new() -> Activity {
        let now = Instant::now();
        Activity {
            state: Mutex::new(State {
                in_flight: 0,
                idle_since: now,
                last_write: now,
                head_started: None,
            }),
            changed: Notify::new(),
        }
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        // The state is a few plain fields, valid after any panic.
        sync::lock(&self.state)
    }

    /// When the connection must be closed if nothing changes, and why; none while a
    /// request is in flight.
    fn deadline(&self, limits: &Connections) -> Option<(Instant, &'static str)> {
        let state = self.lock();
        if state.in_flight > 0 {
            return None;
        }
        Some(match state.head_started {
            Some(start) => (start + limits.header_read_timeout, "header"),
            None => (
                state.idle_since.max(state.last_write) + limits.idle_timeout,
                "idle",
            ),
        })
    }

    fn bytes_read(&self) {
        let mut state = self.lock();
        if state.in_flight == 0 && state.head_started.is_none() {
            state.head_started = Some(Instant::now());
            drop(state);
            self.changed.notify_one();
        }
    }

    fn bytes_written(&self) {
        self.lock().last_write = Instant::now();
    }

    fn request_started(self: &Arc<Self>) -> InFlight {
        let mut state = self.lock();
        state.in_flight += 1;
        state.head_started = None;
        InFlight(self.clone())
    }
}

/// A request in flight; dropping it (response ready, or the request cancelled) starts the
/// idle clock.
struct InFlight(Arc<Activity>);

impl Drop for InFlight {
    fn drop(&mut self) {
        let mut state = self.0.lock();
        state.in_flight = state.in_flight.saturating_sub(1);
        state.idle_since = Instant::now();
        state.head_started = None;
        drop(state);
        self.0.changed.notify_one();
    }
}

/// The socket, reporting its reads and writes to [`Activity`].
struct Tracked {
    inner: TcpStream,
    activity: Arc<Activity>,
}

impl AsyncRead for Tracked {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        let before = buf.filled().len();
        let result = Pin::new(&mut this.inner).poll_read(cx, buf);
        if matches!(result, Poll::Ready(Ok(()))) && buf.filled().len() > before {
            this.activity.bytes_read();
        }
        result
    }
}

impl AsyncWrite for Tracked {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
        let result = Pin::new(&mut this.inner).poll_write(cx, buf);
        if matches!(result, Poll::Ready(Ok(n)) if n > 0) {
            this.activity.bytes_written();
        }
        result
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
        let result = Pin::new(&mut this.inner).poll_write_vectored(cx, bufs);
        if matches!(result, Poll::Ready(Ok(n)) if n > 0) {
            this.activity.bytes_written();
        }
        result
    }

    fn is_write_vectored(&self) -> bool {
        self.inner.is_write_vectored()
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().inner).poll_flush(cx)
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().inner).poll_shutdown(cx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_refusal_is_a_whole_problem_response() {
        let text = String::from_utf8(refusal(4)).unwrap();
        let (head, body) = text.split_once("\r\n\r\n").unwrap();
        assert!(head.starts_with("HTTP/1.1 503 "), "{head}");
        let length = format!("content-length: {}", body.len());
        assert!(head.lines().any(|line| line == length), "{head}");
        let problem: serde_json::Value = serde_json::from_str(body).unwrap();
        assert_eq!(problem["status"], 503);
        assert!(problem["detail"]
            .as_str()
            .unwrap()
            .contains("4 open connections"));
    }
}
