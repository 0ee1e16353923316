//! Slow and stalled clients, over real sockets: the header, body and idle timeouts, the
//! declared-length check, and the connection limit. Timeouts are short here (hundreds of
//! milliseconds to seconds) so the tests are quick; each checks both ends of its window.

use crate::helpers::{parse_response, spawn_with, test_config, Backend, TestApp, TestDb};
use routelore::service::Connections;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

// Wide enough apart that a loaded CI machine (the whole suite runs at once) cannot blur
// one window into the next: the checks are about which timer closed a connection.
const HEADER: Duration = Duration::from_millis(1_000);
const BODY: Duration = Duration::from_millis(1_000);
const IDLE: Duration = Duration::from_millis(4_000);

async fn app_with(db: &TestDb, max_connections: usize) -> TestApp {
    let mut config = test_config(&db.url);
    config.connections = Connections {
        max_connections,
        header_read_timeout: HEADER,
        body_read_timeout: BODY,
        idle_timeout: IDLE,
    };
    spawn_with(config, Arc::new(crate::helpers::TestEngine::default())).await
}

/// Reads until the server closes the connection (end of stream or reset), at most
/// `limit`: what arrived, and when the close came (`None`: still open at `limit`).
async fn read_until_closed(stream: &mut TcpStream, limit: Duration) -> (Vec<u8>, Option<Duration>) {
    let started = Instant::now();
    let mut received = Vec::new();
    let mut chunk = [0u8; 4096];
    loop {
        let left = limit.saturating_sub(started.elapsed());
        match tokio::time::timeout(left, stream.read(&mut chunk)).await {
            Err(_) => return (received, None),
            Ok(Ok(0)) | Ok(Err(_)) => return (received, Some(started.elapsed())),
            Ok(Ok(n)) => received.extend_from_slice(&chunk[..n]),
        }
    }
}

#[tokio::test]
async fn half_a_header_line_is_cut_off_after_the_header_timeout() {
    let db = TestDb::new(Backend::Sqlite).await;
    let app = app_with(&db, 512).await;
    let mut stream = TcpStream::connect(app.addr).await.unwrap();
    stream.write_all(b"GET /healthz HT").await.unwrap();
    let (received, closed) = read_until_closed(&mut stream, Duration::from_secs(5)).await;
    let closed = closed.expect("a half-sent header is still open after 5 s");
    assert!(
        received.is_empty(),
        "{:?}",
        String::from_utf8_lossy(&received)
    );
    // The header timeout, not the (longer) idle one.
    assert!(
        closed >= HEADER - Duration::from_millis(50) && closed < IDLE,
        "closed after {closed:?}"
    );
    // The server is fine.
    assert_eq!(app.get("/healthz").await.status, 200);
    app.stop().await;
}

#[tokio::test]
async fn an_idle_keep_alive_connection_is_closed_after_the_idle_timeout() {
    let db = TestDb::new(Backend::Sqlite).await;
    let app = app_with(&db, 512).await;
    let mut stream = TcpStream::connect(app.addr).await.unwrap();
    let request = format!("GET /healthz HTTP/1.1\r\nhost: {}\r\n\r\n", app.addr);
    stream.write_all(request.as_bytes()).await.unwrap();
    let (received, closed) = read_until_closed(&mut stream, IDLE * 4).await;
    let closed = closed.expect("an idle keep-alive connection is still open");
    let response = parse_response("GET", "/healthz", &received);
    assert_eq!(response.status, 200);
    // Open for the idle timeout after its response (not cut at the header timeout).
    assert!(
        closed >= IDLE - Duration::from_millis(100) && closed < IDLE * 3,
        "closed after {closed:?}"
    );
    app.stop().await;
}

#[tokio::test]
async fn a_declared_length_over_the_limit_is_refused_before_the_body() {
    let db = TestDb::new(Backend::Sqlite).await;
    let app = app_with(&db, 512).await;
    let mut stream = TcpStream::connect(app.addr).await.unwrap();
    let head = format!(
        "POST /history HTTP/1.1\r\nhost: {}\r\ncontent-type: application/json\r\n\
         content-length: 1000000000000\r\n\r\n",
        app.addr
    );
    stream.write_all(head.as_bytes()).await.unwrap();
    // Well under the body timeout: the answer comes without waiting for any of the body.
    let (received, _) = read_until_closed(&mut stream, BODY / 2).await;
    assert!(!received.is_empty(), "no answer without the body");
    let response = parse_response("POST", "/history", &received);
    let problem = response.assert_problem(413, None);
    assert!(
        problem["detail"].as_str().unwrap().contains("2097152"),
        "{problem}"
    );
    app.stop().await;
}

#[tokio::test]
async fn a_stalled_body_is_answered_408_after_the_body_timeout() {
    let db = TestDb::new(Backend::Sqlite).await;
    let app = app_with(&db, 512).await;
    let mut stream = TcpStream::connect(app.addr).await.unwrap();
    let head = format!(
        "POST /history HTTP/1.1\r\nhost: {}\r\ncontent-type: application/json\r\n\
         content-length: 100\r\n\r\n{{\"route_data\":",
        app.addr
    );
    stream.write_all(head.as_bytes()).await.unwrap();
    let started = Instant::now();
    let (received, _) = read_until_closed(&mut stream, Duration::from_secs(5)).await;
    let answered = started.elapsed();
    let response = parse_response("POST", "/history", &received);
    response.assert_problem(408, None);
    assert!(
        answered >= BODY - Duration::from_millis(50) && answered < BODY * 4,
        "answered after {answered:?}"
    );
    app.stop().await;
}

/// Four stalled sockets fill a limit of four; a fifth connection is refused at once (503
/// or a close, counted in /metrics) instead of hanging; once the stalled ones hit the
/// header timeout the server answers again.
#[tokio::test]
async fn connections_past_the_limit_are_refused_at_once_and_counted() {
    let db = TestDb::new(Backend::Sqlite).await;
    let app = app_with(&db, 4).await;
    let refused_before = refused_count(&app).await;
    // The server frees that request's slot just after the client sees it closed.
    tokio::time::sleep(Duration::from_millis(200)).await;
    // The accept loop takes connections in the order the kernel completed them, so these
    // four hold the four slots before the fifth is accepted.
    let mut stalled = Vec::new();
    for _ in 0..4 {
        let mut stream = TcpStream::connect(app.addr).await.unwrap();
        stream.write_all(b"GET /healthz HT").await.unwrap();
        stalled.push(stream);
    }
    let started = Instant::now();
    let mut fifth = TcpStream::connect(app.addr).await.unwrap();
    let request = format!("GET /healthz HTTP/1.1\r\nhost: {}\r\n\r\n", app.addr);
    // The server may already have closed it: a failed write is part of the refusal.
    let _ = fifth.write_all(request.as_bytes()).await;
    let (received, closed) = read_until_closed(&mut fifth, Duration::from_secs(5)).await;
    let closed = closed.expect("the fifth connection neither answered nor closed");
    let refused_after = started.elapsed();
    assert!(
        closed <= refused_after && refused_after < HEADER,
        "refused only after {refused_after:?}"
    );
    if !received.is_empty() {
        let response = parse_response("GET", "/healthz", &received);
        assert_eq!(response.status, 503, "{}", response.text());
        assert_eq!(response.header("retry-after"), Some("1"));
        assert_eq!(
            response.header("content-type"),
            Some("application/problem+json")
        );
    }
    // The stalled ones are cut off at the header timeout, and their slots come free.
    for stream in &mut stalled {
        let (_, closed) = read_until_closed(stream, Duration::from_secs(5)).await;
        assert!(closed.is_some(), "a stalled connection is still open");
    }
    assert_eq!(app.get("/healthz").await.status, 200);
    assert!(
        refused_count(&app).await > refused_before,
        "the refusal is not counted"
    );
    app.stop().await;
}

/// `routelore_connections_refused_total` from /metrics (0 before any refusal). The metrics
/// are process-wide, so tests compare before and after.
async fn refused_count(app: &TestApp) -> u64 {
    let text = app.get("/metrics").await.text();
    text.lines()
        .find_map(|line| line.strip_prefix("routelore_connections_refused_total "))
        .and_then(|n| n.trim().parse::<f64>().ok())
        .map_or(0, |n| n as u64)
}
