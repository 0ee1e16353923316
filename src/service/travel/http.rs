//! GET over plain HTTP/1 with a deadline: the engine client's only I/O. hyper-util's pooled
//! client keeps connections to the engine open between blocks and routes.

use http_body_util::{BodyExt, Empty};
use hyper::body::Bytes;
use hyper_util::client::legacy::{connect::HttpConnector, Client};
use hyper_util::rt::TokioExecutor;
use std::time::Duration;

/// Why one request got no usable answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FetchError {
    #[error("no answer within {0:?}")]
    Timeout(Duration),
    #[error("cannot reach the engine: {0}")]
    Unreachable(String),
    #[error("the engine answered HTTP {status}: {detail}")]
    Status { status: u16, detail: String },
    #[error("{0}")]
    BadAnswer(String),
}

impl FetchError {
    /// Says the engine itself is unwell (down, stalled, overloaded): worth a retry, and a
    /// strike for the breaker. A 4xx or an unreadable answer would only repeat itself.
    pub fn is_transient(&self) -> bool {
        match self {
            FetchError::Timeout(_) | FetchError::Unreachable(_) => true,
            FetchError::Status { status, .. } => *status >= 500 || *status == 429,
            FetchError::BadAnswer(_) => false,
        }
    }
}

/// An answer body this large is refused (a 1,000 x 1,000 table is about 8 MB of JSON).
const MAX_BODY_BYTES: usize = 64 * 1024 * 1024;

#[derive(Debug, Clone)]
pub struct HttpGet {
    client: Client<HttpConnector, Empty<Bytes>>,
}

impl Default for HttpGet {
    fn default() -> Self {
        let mut connector = HttpConnector::new();
        connector.set_nodelay(true);
        HttpGet {
            client: Client::builder(TokioExecutor::new()).build(connector),
        }
    }
}

impl HttpGet {
    /// The body of a 200 answer to `GET url`, within `timeout` from the first byte sent
    /// to the last one read.
    pub async fn get(&self, url: &str, timeout: Duration) -> Result<Bytes, FetchError> {
        let uri: hyper::Uri = url
            .parse()
            .map_err(|e| FetchError::BadAnswer(format!("bad engine URL {url}: {e}")))?;
        let exchange = async {
            let response = self
                .client
                .get(uri)
                .await
                .map_err(|e| FetchError::Unreachable(e.to_string()))?;
            let status = response.status().as_u16();
            let body = http_body_util::Limited::new(response.into_body(), MAX_BODY_BYTES)
                .collect()
                .await
                .map_err(|e| FetchError::Unreachable(format!("reading the answer: {e}")))?
                .to_bytes();
            if status != 200 {
                let detail = String::from_utf8_lossy(&body[..body.len().min(300)]).into_owned();
                return Err(FetchError::Status { status, detail });
            }
            Ok(body)
        };
        tokio::time::timeout(timeout, exchange)
            .await
            .map_err(|_| FetchError::Timeout(timeout))?
    }
}
