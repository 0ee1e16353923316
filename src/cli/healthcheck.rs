//! `routelore healthcheck`: a container HEALTHCHECK without curl in the image. One HTTP/1.1
//! GET over a plain TCP stream; success is a 2xx status line within the timeout.

use std::error::Error;
use std::fmt;
use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;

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

#[derive(Debug, PartialEq)]
pub enum HealthcheckError {
    BadUrl(String),
    BadResponse(String),
    Unhealthy(u16),
}

impl fmt::Display for HealthcheckError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HealthcheckError::BadUrl(detail) => write!(f, "url: {detail}"),
            HealthcheckError::BadResponse(line) => {
                write!(f, "not an HTTP status line: `{line}`")
            }
            HealthcheckError::Unhealthy(status) => write!(f, "unhealthy: HTTP status {status}"),
        }
    }
}

impl Error for HealthcheckError {}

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
    stream.set_read_timeout(Some(timeout))?;
    stream.set_write_timeout(Some(timeout))?;
    let request = format!(
        "GET {} HTTP/1.1\r\nHost: {}:{}\r\nUser-Agent: routelore-healthcheck\r\nConnection: close\r\n\r\n",
        target.path, target.host, target.port
    );
    stream.write_all(request.as_bytes())?;
    // The status line is all we need; read what fits in one small buffer.
    let mut buf = [0u8; 512];
    let n = stream.read(&mut buf)?;
    Ok(String::from_utf8_lossy(&buf[..n]).into_owned())
}

pub fn run(args: HealthcheckArgs) -> Result<(), Box<dyn Error>> {
    let target = parse_url(&args.url)?;
    let response = get(&target, Duration::from_secs(args.timeout_s.max(1)))?;
    match status_code(&response)? {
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

    /// A one-shot server answering every connection with `status_line`.
    fn serve_once(status_line: &'static str) -> String {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let url = format!("http://{}/healthz", listener.local_addr().unwrap());
        thread::spawn(move || {
            let (mut stream, _) = listener.accept().unwrap();
            let mut buf = [0u8; 1024];
            let n = stream.read(&mut buf).unwrap();
            assert!(String::from_utf8_lossy(&buf[..n]).starts_with("GET /healthz HTTP/1.1\r\n"));
            stream
                .write_all(format!("{status_line}\r\nContent-Length: 0\r\n\r\n").as_bytes())
                .unwrap();
        });
        url
    }

    #[test]
    fn healthy_on_2xx_and_unhealthy_otherwise() {
        let ok = HealthcheckArgs {
            url: serve_once("HTTP/1.1 200 OK"),
            timeout_s: 3,
        };
        assert!(run(ok).is_ok());
        let down = HealthcheckArgs {
            url: serve_once("HTTP/1.1 503 Service Unavailable"),
            timeout_s: 3,
        };
        let err = run(down).unwrap_err();
        assert_eq!(err.to_string(), "unhealthy: HTTP status 503");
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
