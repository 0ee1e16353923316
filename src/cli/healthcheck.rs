//! `routelore healthcheck`: a container HEALTHCHECK without curl in the image. One HTTP/1.1
//! GET over a plain TCP stream; success is a 2xx status line within the timeout.

use std::error::Error;
use std::io::{ErrorKind, Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

#[derive(clap::Args, Debug)]
pub struct HealthcheckArgs {
    /// URL to GET (plain http only).
    #[arg(
        long,
        env = "ROUTELORE_HEALTHCHECK_URL",
        default_value = "http://127.0.0.1:8080/healthz"
    )]
    pub url: String,
    /// Seconds to wait for the connection and for the answer.
    #[arg(long, default_value_t = 3)]
    pub timeout_s: u64,
}

/// Most bytes read while looking for the end of the status line. `HTTP/1.1 503 Service
/// Unavailable` is 32; a peer that sends this much without a line end is not answering HTTP,
/// and the bound keeps a misbehaving one from growing the buffer.
const MAX_STATUS_LINE: usize = 1024;

#[derive(Debug, PartialEq, thiserror::Error)]
pub enum HealthcheckError {
    #[error("url: {0}")]
    BadUrl(String),
    #[error("not an HTTP status line: `{0}`")]
    BadResponse(String),
    #[error("the connection closed before the end of the status line (got `{0}`)")]
    Truncated(String),
    #[error("no end of the status line in the first {MAX_STATUS_LINE} bytes")]
    StatusLineTooLong,
    #[error("no complete status line within {0:?}")]
    Timeout(Duration),
    #[error("unhealthy: HTTP status {0}")]
    Unhealthy(u16),
}

/// `http://host[:port][/path]` split into (host, port, path).
#[derive(Debug, PartialEq)]
struct Target {
    host: String,
    port: u16,
    path: String,
}

fn parse_url(url: &str) -> Result<Target, HealthcheckError> {
    let rest = url
        .strip_prefix("http://")
        .ok_or_else(|| HealthcheckError::BadUrl(format!("`{url}` does not start with http://")))?;
    let (authority, path) = match rest.find('/') {
        Some(i) => (&rest[..i], &rest[i..]),
        None => (rest, "/"),
    };
    // An IPv6 literal is bracketed: its colons are not the port separator.
    let port_sep = match authority.rfind(']') {
        Some(close) => authority[close..].find(':').map(|i| close + i),
        None => authority.rfind(':'),
    };
    let (host, port) = match port_sep {
        Some(i) => {
            let port = &authority[i + 1..];
            let port = port.parse::<u16>().map_err(|_| {
                HealthcheckError::BadUrl(format!("`{port}` in `{url}` is not a port"))
            })?;
            (&authority[..i], port)
        }
        None => (authority, 80),
    };
    if host.is_empty() {
        return Err(HealthcheckError::BadUrl(format!("`{url}` names no host")));
    }
    Ok(Target {
        host: host
            .trim_start_matches('[')
            .trim_end_matches(']')
            .to_owned(),
        port,
        path: path.to_owned(),
    })
}

/// The status code of an `HTTP/1.x NNN reason` line.
fn status_code(response: &str) -> Result<u16, HealthcheckError> {
    let line = response.lines().next().unwrap_or("");
    let mut parts = line.split_whitespace();
    match (parts.next(), parts.next().map(str::parse::<u16>)) {
        (Some(version), Some(Ok(code))) if version.starts_with("HTTP/1.") => Ok(code),
        _ => Err(HealthcheckError::BadResponse(line.to_owned())),
    }
}

fn get(target: &Target, timeout: Duration) -> Result<String, Box<dyn Error>> {
    let addr = (target.host.as_str(), target.port)
        .to_socket_addrs()?
        .next()
        .ok_or_else(|| {
            HealthcheckError::BadUrl(format!("`{}` resolves to nothing", target.host))
        })?;
    let mut stream = TcpStream::connect_timeout(&addr, timeout)?;
    stream.set_write_timeout(Some(timeout))?;
    let request = format!(
        "GET {} HTTP/1.1\r\nHost: {}:{}\r\nUser-Agent: routelore-healthcheck\r\nConnection: close\r\n\r\n",
        target.path, target.host, target.port
    );
    stream.write_all(request.as_bytes())?;
    read_status_line(&mut stream, timeout)
}

/// Reads up to the end of the status line (`\r\n`; a bare `\n` is taken too, as RFC 9112
/// lets a recipient do), which may arrive over several reads. `timeout` bounds the whole
/// answer, not each read: a peer trickling bytes cannot stretch it.
fn read_status_line(stream: &mut TcpStream, timeout: Duration) -> Result<String, Box<dyn Error>> {
    let deadline = Instant::now() + timeout;
    let mut line = Vec::with_capacity(128);
    let mut chunk = [0u8; 256];
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(Box::new(HealthcheckError::Timeout(timeout)));
        }
        stream.set_read_timeout(Some(left))?;
        // Never more than the bound allows, so the buffer stays within MAX_STATUS_LINE.
        let room = (MAX_STATUS_LINE - line.len()).min(chunk.len());
        let n = match stream.read(&mut chunk[..room]) {
            Ok(n) => n,
            Err(err) if err.kind() == ErrorKind::Interrupted => continue,
            Err(err) if matches!(err.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                return Err(Box::new(HealthcheckError::Timeout(timeout)))
            }
            Err(err) => return Err(Box::new(err)),
        };
        if n == 0 {
            let got = String::from_utf8_lossy(&line).into_owned();
            return Err(Box::new(HealthcheckError::Truncated(got)));
        }
        let searched = line.len();
        line.extend_from_slice(&chunk[..n]);
        if let Some(end) = line[searched..].iter().position(|&b| b == b'\n') {
            line.truncate(searched + end);
            if line.last() == Some(&b'\r') {
                line.pop();
            }
            return Ok(String::from_utf8_lossy(&line).into_owned());
        }
        if line.len() >= MAX_STATUS_LINE {
            return Err(Box::new(HealthcheckError::StatusLineTooLong));
        }
    }
}

pub fn run(args: HealthcheckArgs) -> Result<(), Box<dyn Error>> {
    let target = parse_url(&args.url)?;
    let status_line = get(&target, Duration::from_secs(args.timeout_s.max(1)))?;
    match status_code(&status_line)? {
        code if (200..300).contains(&code) => Ok(()),
        code => Err(Box::new(HealthcheckError::Unhealthy(code))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::TcpListener;
    use std::thread;

    fn target(host: &str, port: u16, path: &str) -> Target {
        Target {
            host: host.into(),
            port,
            path: path.into(),
        }
    }

    #[test]
    fn urls_split_into_host_port_and_path() {
        assert_eq!(
            parse_url("http://127.0.0.1:8080/healthz"),
            Ok(target("127.0.0.1", 8080, "/healthz"))
        );
        assert_eq!(
            parse_url("http://localhost"),
            Ok(target("localhost", 80, "/"))
        );
        assert_eq!(
            parse_url("http://[::1]:9000/x?y=1"),
            Ok(target("::1", 9000, "/x?y=1"))
        );
        assert_eq!(parse_url("http://[::1]/"), Ok(target("::1", 80, "/")));
    }

    #[test]
    fn bad_urls_are_refused_by_name() {
        assert!(matches!(
            parse_url("https://x/healthz"),
            Err(HealthcheckError::BadUrl(_))
        ));
        assert!(matches!(
            parse_url("http://x:port/"),
            Err(HealthcheckError::BadUrl(_))
        ));
        assert!(matches!(
            parse_url("http://:80/"),
            Err(HealthcheckError::BadUrl(_))
        ));
    }

    #[test]
    fn status_lines_parse() {
        assert_eq!(status_code("HTTP/1.1 200 OK\r\n\r\n"), Ok(200));
        assert_eq!(status_code("HTTP/1.0 503 Service Unavailable\r\n"), Ok(503));
        assert!(status_code("SSH-2.0-OpenSSH\r\n").is_err());
        assert!(status_code("").is_err());
    }

    /// A one-shot server that reads the request, then writes `parts` with a pause between
    /// them (so that the client sees them in separate reads). Returns the URL.
    fn serve_in_parts(parts: Vec<Vec<u8>>, pause: Duration) -> String {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let url = format!("http://{}/healthz", listener.local_addr().unwrap());
        thread::spawn(move || {
            let (mut stream, _) = listener.accept().unwrap();
            let mut buf = [0u8; 1024];
            let n = stream.read(&mut buf).unwrap();
            assert!(String::from_utf8_lossy(&buf[..n]).starts_with("GET /healthz HTTP/1.1\r\n"));
            for (k, part) in parts.iter().enumerate() {
                if k > 0 {
                    thread::sleep(pause);
                }
                // The client may rightly hang up early (timeout, bound): not this test's failure.
                if stream
                    .write_all(part)
                    .and_then(|()| stream.flush())
                    .is_err()
                {
                    return;
                }
            }
        });
        url
    }

    /// A server answering with `status_line` and an empty body, in one write.
    fn serve_once(status_line: &str) -> String {
        let answer = format!("{status_line}\r\nContent-Length: 0\r\n\r\n");
        serve_in_parts(vec![answer.into_bytes()], Duration::ZERO)
    }

    fn check(url: String) -> Result<(), Box<dyn Error>> {
        run(HealthcheckArgs { url, timeout_s: 3 })
    }

    #[test]
    fn healthy_on_2xx_and_unhealthy_otherwise() {
        assert!(check(serve_once("HTTP/1.1 200 OK")).is_ok());
        let err = check(serve_once("HTTP/1.1 503 Service Unavailable")).unwrap_err();
        assert_eq!(err.to_string(), "unhealthy: HTTP status 503");
    }

    #[test]
    fn a_status_line_split_across_reads_is_read_whole() {
        let pause = Duration::from_millis(50);
        let split =
            |first: &str, second: &str| vec![first.as_bytes().to_vec(), second.as_bytes().to_vec()];
        let url = serve_in_parts(
            split("HTTP/1.1 2", "00 OK\r\nContent-Length: 0\r\n\r\n"),
            pause,
        );
        assert!(check(url).is_ok());
        // Split between the CR and the LF of the line end.
        let url = serve_in_parts(split("HTTP/1.1 204 No Content\r", "\n\r\n"), pause);
        assert!(check(url).is_ok());
        let url = serve_in_parts(split("HTTP/1.1 50", "3 Service Unavailable\r\n\r\n"), pause);
        let err = check(url).unwrap_err();
        assert_eq!(
            err.downcast_ref::<HealthcheckError>(),
            Some(&HealthcheckError::Unhealthy(503))
        );
    }

    #[test]
    fn garbage_is_not_a_status_line() {
        let err = check(serve_once("SSH-2.0-OpenSSH_9.6")).unwrap_err();
        assert_eq!(
            err.downcast_ref::<HealthcheckError>(),
            Some(&HealthcheckError::BadResponse("SSH-2.0-OpenSSH_9.6".into()))
        );
        // Closed before any line end.
        let url = serve_in_parts(vec![b"HTTP/1.1 200".to_vec()], Duration::ZERO);
        let err = check(url).unwrap_err();
        assert_eq!(
            err.downcast_ref::<HealthcheckError>(),
            Some(&HealthcheckError::Truncated("HTTP/1.1 200".into()))
        );
        // No line end in sight: refused at the bound, not read forever.
        let url = serve_in_parts(vec![vec![b'x'; 4 * MAX_STATUS_LINE]], Duration::ZERO);
        let err = check(url).unwrap_err();
        assert_eq!(
            err.downcast_ref::<HealthcheckError>(),
            Some(&HealthcheckError::StatusLineTooLong)
        );
    }

    #[test]
    fn the_timeout_bounds_the_whole_status_line() {
        // One byte every 300 ms: each read is quick, the line as a whole is not.
        let parts = b"HTTP/1.1 200 OK\r\n".iter().map(|&b| vec![b]).collect();
        let url = serve_in_parts(parts, Duration::from_millis(300));
        let started = Instant::now();
        let err = run(HealthcheckArgs { url, timeout_s: 1 }).unwrap_err();
        assert_eq!(
            err.downcast_ref::<HealthcheckError>(),
            Some(&HealthcheckError::Timeout(Duration::from_secs(1)))
        );
        assert!(started.elapsed() < Duration::from_secs(3));
    }

    #[test]
    fn refused_connection_is_an_error() {
        let port = TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let args = HealthcheckArgs {
            url: format!("http://127.0.0.1:{port}/healthz"),
            timeout_s: 1,
        };
        assert!(run(args).is_err());
    }
}
