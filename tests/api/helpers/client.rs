//! A small HTTP/1.1 client over a TCP stream, its `Response`, and the checks of a response
//! against `openapi.yaml`.

use super::fixtures::sample_history;
use serde_json::{json, Value};
use std::net::SocketAddr;
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

/// Real HTTP requests to one server.
pub struct Client {
    pub addr: SocketAddr,
}

impl Client {
    pub async fn get(&self, path: &str) -> Response {
        request(self.addr, "GET", path, &[], None).await
    }

    pub async fn delete(&self, path: &str) -> Response {
        request(self.addr, "DELETE", path, &[], None).await
    }

    pub async fn post_json(&self, path: &str, body: &Value) -> Response {
        let bytes = serde_json::to_vec(body).expect("json");
        self.post_raw(path, "application/json", &bytes).await
    }

    pub async fn post_raw(&self, path: &str, content_type: &str, body: &[u8]) -> Response {
        request(
            self.addr,
            "POST",
            path,
            &[("content-type", content_type)],
            Some(body),
        )
        .await
    }

    pub async fn post_with_headers(
        &self,
        path: &str,
        headers: &[(&str, &str)],
        body: &Value,
    ) -> Response {
        let bytes = serde_json::to_vec(body).expect("json");
        let mut all = vec![("content-type", "application/json")];
        all.extend_from_slice(headers);
        request(self.addr, "POST", path, &all, Some(&bytes)).await
    }

    /// Stores the sample history, then posts a job that, on the real engine, reports often
    /// and runs for minutes (many cheap stage-2 epochs). Returns its `/train/{id}` path.
    pub async fn post_long_job(&self) -> String {
        assert_eq!(
            self.post_json("/history", &sample_history()).await.status,
            200
        );
        let params =
            json!({"budget": {"iterations": 100000}, "stage2_epochs": 100, "validation": null});
        let r = self.post_json("/train", &json!({"params": params})).await;
        assert_eq!(r.status, 202, "{}", r.text());
        format!("/train/{}", r.json()["job_id"].as_str().unwrap())
    }

    /// Posts a training job and polls it to its end, which must be success; its status.
    pub async fn train_to_success(&self, body: &Value) -> Value {
        let r = self.post_json("/train", body).await;
        assert_eq!(r.status, 202, "{}", r.text());
        let id = r.json()["job_id"].as_str().unwrap().to_owned();
        let done = self
            .poll(&format!("/train/{id}"), |j| {
                j["status"] == "succeeded" || j["status"] == "failed"
            })
            .await;
        assert_eq!(done["status"], "succeeded", "{done}");
        done
    }

    /// Polls `GET path` until `done` holds for its JSON body (60 s at most: real training
    /// on a loaded 2-core machine).
    pub async fn poll(&self, path: &str, done: impl Fn(&Value) -> bool) -> Value {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let body = self.get(path).await.assert_matches_spec();
            if done(&body) {
                return body;
            }
            assert!(
                Instant::now() < deadline,
                "timed out polling {path}: last {body}"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
}

#[derive(Debug)]
pub struct Response {
    /// The request's method and target, so the response can be checked against the spec.
    pub method: String,
    pub path: String,
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Response {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }

    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.body).unwrap_or_else(|e| {
            panic!(
                "body is not JSON ({e}): {}",
                String::from_utf8_lossy(&self.body)
            )
        })
    }

    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }

    /// The JSON body, after checking status, content type and body against what
    /// `openapi.yaml` declares for this request's operation.
    pub fn assert_matches_spec(&self) -> Value {
        let template = crate::spec::template(&self.path)
            .unwrap_or_else(|| panic!("{} is not a path of the spec", self.path));
        let body = self.json();
        let content_type = self.header("content-type").unwrap_or("");
        if let Err(errors) =
            crate::spec::check(&self.method, template, self.status, content_type, &body)
        {
            panic!(
                "{} {} answered {} ({content_type}) against the spec:\n{errors}\nbody: {body}",
                self.method, self.path, self.status
            );
        }
        body
    }

    /// Asserts a problem+json response with this status, naming `field` when given, and
    /// that the spec declares it for the operation (or, for a path or method the spec does
    /// not have, that the body is a `Problem`).
    pub fn assert_problem(&self, status: u16, field: Option<&str>) -> Value {
        assert_eq!(self.status, status, "{}", self.text());
        assert_eq!(
            self.header("content-type"),
            Some("application/problem+json")
        );
        let problem = match crate::spec::template(&self.path) {
            Some(t) if crate::spec::has_operation(&self.method, t) => self.assert_matches_spec(),
            _ => {
                let problem = self.json();
                crate::spec::check_component("Problem", &problem)
                    .unwrap_or_else(|e| panic!("not a Problem: {e}\n{problem}"));
                problem
            }
        };
        assert_eq!(problem["status"], status);
        assert!(problem["type"]
            .as_str()
            .unwrap_or("")
            .starts_with("urn:routelore:problem:"));
        assert!(
            problem["title"].is_string() && problem["detail"].is_string(),
            "{problem}"
        );
        if let Some(field) = field {
            assert_eq!(problem["field"], field, "{problem}");
        }
        problem
    }
}

/// One HTTP/1.1 request on a fresh connection (`Connection: close`).
pub async fn request(
    addr: SocketAddr,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: Option<&[u8]>,
) -> Response {
    let mut stream = TcpStream::connect(addr).await.expect("connect");
    let mut head = format!("{method} {path} HTTP/1.1\r\nhost: {addr}\r\nconnection: close\r\n");
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    let body = body.unwrap_or(&[]);
    if !body.is_empty() || method == "POST" {
        head.push_str(&format!("content-length: {}\r\n", body.len()));
    }
    head.push_str("\r\n");
    stream.write_all(head.as_bytes()).await.expect("write head");
    // The server may answer (413) and close before reading a large body.
    let _ = stream.write_all(body).await;
    let mut raw = Vec::new();
    let _ = stream.read_to_end(&mut raw).await;
    parse_response(method, path, &raw)
}

pub fn parse_response(method: &str, path: &str, raw: &[u8]) -> Response {
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or_else(|| panic!("no header end in {:?}", String::from_utf8_lossy(raw)));
    let head = String::from_utf8_lossy(&raw[..split]).into_owned();
    let mut lines = head.split("\r\n");
    let status = lines
        .next()
        .and_then(|l| l.split(' ').nth(1))
        .and_then(|s| s.parse().ok())
        .expect("status line");
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_owned()))
        .collect();
    let mut body = raw[split + 4..].to_vec();
    if headers
        .iter()
        .any(|(k, v)| k == "transfer-encoding" && v.contains("chunked"))
    {
        body = dechunk(&body);
    }
    Response {
        method: method.to_owned(),
        path: path.to_owned(),
        status,
        headers,
        body,
    }
}

fn dechunk(mut data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    while let Some(eol) = data.windows(2).position(|w| w == b"\r\n") {
        let size =
            usize::from_str_radix(String::from_utf8_lossy(&data[..eol]).trim(), 16).unwrap_or(0);
        if size == 0 {
            break;
        }
        let start = eol + 2;
        out.extend_from_slice(&data[start..start + size]);
        data = &data[start + size + 2..];
    }
    out
}
