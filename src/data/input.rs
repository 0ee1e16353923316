//! Opening inputs: files or in-memory bodies, gzip detected by its magic bytes, and the
//! original files' non-JSON `NaN` literal rewritten to `null` for serde_json.

use super::error::DataError;
use flate2::read::MultiGzDecoder;
use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

/// Read buffer for files: large enough that the travel-times tokenizer rarely refills.
pub const BUFFER_BYTES: usize = 1 << 20;

const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// Wraps `reader` in a gzip decoder when its first two bytes are gzip's magic number.
/// Works on any `Read` (a file, a request body), independent of any file name.
pub fn decompressed<'a, R: Read + 'a>(reader: R) -> Result<Box<dyn Read + 'a>, std::io::Error> {
    let mut buffered = BufReader::with_capacity(BUFFER_BYTES, reader);
    let head = buffered.fill_buf()?;
    if head.starts_with(&GZIP_MAGIC) {
        Ok(Box::new(MultiGzDecoder::new(buffered)))
    } else {
        Ok(Box::new(buffered))
    }
}

/// Opens a file, decompressing it when it is gzip.
pub fn open_path(path: &Path) -> Result<Box<dyn Read>, DataError> {
    let file = File::open(path).map_err(|error| DataError::io(path.display(), error))?;
    decompressed(file).map_err(|error| DataError::io(path.display(), error))
}

/// `dir/name` if it exists, else `dir/name.gz` if that exists.
pub fn find_file(dir: &Path, name: &str) -> Option<PathBuf> {
    let plain = dir.join(name);
    if plain.is_file() {
        return Some(plain);
    }
    let gz = dir.join(format!("{name}.gz"));
    gz.is_file().then_some(gz)
}

/// A `Read` adapter that turns the bare literal `NaN` (outside strings) into `null`, so
/// that serde_json accepts the challenge's original files. A `NaN` split across reads and
/// `NaN` inside a string (a stop id, say) are handled: the state survives buffer boundaries.
pub struct NanToNull<R> {
    inner: R,
    input: Vec<u8>,
    output: Vec<u8>,
    output_at: usize,
    in_string: bool,
    escaped: bool,
    /// How many bytes of `NaN` have been seen and held back.
    matched: usize,
}

const NAN: &[u8] = b"NaN";

impl<R: Read> NanToNull<R> {
    pub fn new(inner: R) -> Self {
        NanToNull {
            inner,
            input: vec![0; 64 * 1024],
            output: Vec::with_capacity(80 * 1024),
            output_at: 0,
            in_string: false,
            escaped: false,
            matched: 0,
        }
    }

    fn push(&mut self, byte: u8) {
        if self.in_string {
            self.output.push(byte);
            if self.escaped {
                self.escaped = false;
            } else if byte == b'\\' {
                self.escaped = true;
            } else if byte == b'"' {
                self.in_string = false;
            }
            return;
        }
        if self.matched > 0 {
            if byte == NAN[self.matched] {
                self.matched += 1;
                if self.matched == NAN.len() {
                    self.output.extend_from_slice(b"null");
                    self.matched = 0;
                }
                return;
            }
            self.output.extend_from_slice(&NAN[..self.matched]);
            self.matched = 0;
        }
        match byte {
            b'N' => self.matched = 1,
            b'"' => {
                self.in_string = true;
                self.output.push(byte);
            }
            _ => self.output.push(byte),
        }
    }

    fn refill(&mut self) -> std::io::Result<bool> {
        self.output.clear();
        self.output_at = 0;
        let n = self.inner.read(&mut self.input)?;
        if n == 0 {
            // End of input: a held-back partial `NaN` is passed through for serde to reject.
            self.output.extend_from_slice(&NAN[..self.matched]);
            self.matched = 0;
            return Ok(!self.output.is_empty());
        }
        let input = std::mem::take(&mut self.input);
        for &byte in &input[..n] {
            self.push(byte);
        }
        self.input = input;
        Ok(true)
    }
}

impl<R: Read> Read for NanToNull<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        while self.output_at == self.output.len() {
            if !self.refill()? {
                return Ok(0);
            }
        }
        let available = &self.output[self.output_at..];
        let n = available.len().min(buf.len());
        buf[..n].copy_from_slice(&available[..n]);
        self.output_at += n;
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    /// Feeds the input one byte per read, so every `NaN` straddles a boundary.
    struct OneByte<'a>(&'a [u8]);
    impl Read for OneByte<'_> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            match self.0.split_first() {
                Some((&b, rest)) if !buf.is_empty() => {
                    buf[0] = b;
                    self.0 = rest;
                    Ok(1)
                }
                _ => Ok(0),
            }
        }
    }

    fn rewrite(input: &str) -> String {
        let mut out = String::new();
        NanToNull::new(OneByte(input.as_bytes()))
            .read_to_string(&mut out)
            .unwrap();
        out
    }

    #[test]
    fn nan_outside_strings_becomes_null_across_boundaries() {
        assert_eq!(
            rewrite(r#"{"NaN":NaN,"a":[NaN, 1],"s":"x\"NaN"}"#),
            r#"{"NaN":null,"a":[null, 1],"s":"x\"NaN"}"#
        );
        assert_eq!(rewrite("Na"), "Na");
        assert_eq!(rewrite("NNaN"), "Nnull");
    }

    #[test]
    fn gzip_is_detected_by_magic_bytes() {
        let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        encoder.write_all(b"{\"a\":1}").unwrap();
        let gz = encoder.finish().unwrap();
        let mut out = String::new();
        decompressed(&gz[..])
            .unwrap()
            .read_to_string(&mut out)
            .unwrap();
        assert_eq!(out, "{\"a\":1}");
        out.clear();
        decompressed(&b"plain"[..])
            .unwrap()
            .read_to_string(&mut out)
            .unwrap();
        assert_eq!(out, "plain");
    }
}
