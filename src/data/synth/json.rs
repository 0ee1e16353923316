//! Writing synthetic routes in the challenge's five JSON files, streaming route by route.
//!
//! Each route renders to five fragments (`"RouteID_..":{...}`) with hand-rolled number
//! formatting (travel times are 60% of the bytes: integer arithmetic, no float printing);
//! a [`DatasetWriter`] appends the fragments to large buffered files, so memory stays
//! bounded by what the caller renders at once.

use super::{Synth, SynthConfig, SynthError, SynthRoute};
use crate::domain::time::date_and_time_of_day;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The files of a data set, in [`RouteJson::parts`] order.
pub const FILE_NAMES: [&str; 5] = [
    "route_data.json",
    "actual_sequences.json",
    "travel_times.json",
    "package_data.json",
    "invalid_sequence_scores.json",
];

const WRITE_BUFFER: usize = 8 << 20;

/// One route rendered for the five files: each a `"key":value` member of the top object.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RouteJson {
    pub route_data: Vec<u8>,
    pub actual: Vec<u8>,
    pub travel: Vec<u8>,
    pub packages: Vec<u8>,
    pub invalid_score: Vec<u8>,
}

impl RouteJson {
    /// The fragments in [`FILE_NAMES`] order.
    pub fn parts(&self) -> [&[u8]; 5] {
        [
            &self.route_data,
            &self.actual,
            &self.travel,
            &self.packages,
            &self.invalid_score,
        ]
    }
}

/// Sizes of a written data set.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DatasetSummary {
    pub routes: usize,
    /// (file name, bytes) in [`FILE_NAMES`] order.
    pub files: Vec<(&'static str, u64)>,
}

impl DatasetSummary {
    pub fn total_bytes(&self) -> u64 {
        self.files.iter().map(|(_, b)| b).sum()
    }
}

/// Streams routes into the five files of a directory.
pub struct DatasetWriter {
    dir: PathBuf,
    files: Vec<BufWriter<File>>,
    bytes: [u64; 5],
    routes: usize,
}

impl DatasetWriter {
    /// Creates `dir` (and parents) and the five files, overwriting existing ones.
    pub fn create(dir: &Path) -> Result<Self, SynthError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| SynthError::Io { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let mut files = Vec::with_capacity(FILE_NAMES.len());
        for name in FILE_NAMES {
            let path = dir.join(name);
            let file = File::create(&path).map_err(io(&path))?;
            files.push(BufWriter::with_capacity(WRITE_BUFFER, file));
        }
        Ok(DatasetWriter {
            dir: dir.to_path_buf(),
            files,
            bytes: [0; 5],
            routes: 0,
        })
    }

    /// Appends one rendered route to every file.
    pub fn push(&mut self, route: &RouteJson) -> Result<(), SynthError> {
        let opener: &[u8] = if self.routes == 0 { b"{" } else { b"," };
        for (k, part) in route.parts().into_iter().enumerate() {
            self.write(k, opener)?;
            self.write(k, part)?;
        }
        self.routes += 1;
        Ok(())
    }

    /// Closes the objects, flushes, and reports the sizes.
    pub fn finish(mut self) -> Result<DatasetSummary, SynthError> {
        let closer: &[u8] = if self.routes == 0 { b"{}\n" } else { b"}\n" };
        for k in 0..FILE_NAMES.len() {
            self.write(k, closer)?;
            self.files[k]
                .flush()
                .map_err(|source| self.io_error(k, source))?;
        }
        Ok(DatasetSummary {
            routes: self.routes,
            files: FILE_NAMES.iter().copied().zip(self.bytes).collect(),
        })
    }

    fn write(&mut self, k: usize, bytes: &[u8]) -> Result<(), SynthError> {
        self.bytes[k] += bytes.len() as u64;
        let result = self.files[k].write_all(bytes);
        result.map_err(|source| self.io_error(k, source))
    }

    fn io_error(&self, k: usize, source: std::io::Error) -> SynthError {
        SynthError::Io {
            path: self.dir.join(FILE_NAMES[k]),
            source,
        }
    }
}

/// Generates and writes a whole data set, one route at a time (sequential; the CLI renders
/// in parallel through the same [`DatasetWriter`]).
pub fn write_dataset(config: &SynthConfig, dir: &Path) -> Result<DatasetSummary, SynthError> {
    let synth = Synth::new(config.clone())?;
    let mut writer = DatasetWriter::create(dir)?;
    for route in synth.routes() {
        writer.push(&route.to_json())?;
    }
    writer.finish()
}

impl SynthRoute {
    /// The route's members of the five files.
    pub fn to_json(&self) -> RouteJson {
        RouteJson {
            route_data: self.route_data_json(),
            actual: self.actual_json(),
            travel: self.travel_json(),
            packages: self.packages_json(),
            invalid_score: self
                .keyed(|out| out.extend_from_slice(self.invalid_score.to_string().as_bytes())),
        }
    }

    /// `"RouteID_..":` then whatever `body` writes.
    fn keyed(&self, body: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
        let mut out = Vec::new();
        push_key(&mut out, &self.route_id);
        body(&mut out);
        out
    }

    fn route_data_json(&self) -> Vec<u8> {
        self.keyed(|out| {
            out.extend_from_slice(b"{\"station_code\":\"");
            out.extend_from_slice(self.station_code.as_bytes());
            out.extend_from_slice(b"\",\"date_YYYY_MM_DD\":\"");
            out.extend_from_slice(self.date().as_bytes());
            out.extend_from_slice(b"\",\"departure_time_utc\":\"");
            out.extend_from_slice(self.departure_time().as_bytes());
            out.extend_from_slice(b"\",\"executor_capacity_cm3\":");
            push_decimal(out, self.capacity_cm3, 6);
            out.extend_from_slice(b",\"route_score\":\"");
            out.extend_from_slice(self.label.as_str().as_bytes());
            out.extend_from_slice(b"\",\"stops\":{");
            for (k, node) in self.sorted_nodes().enumerate() {
                if k > 0 {
                    out.push(b',');
                }
                push_key(out, &node.id);
                out.extend_from_slice(b"{\"lat\":");
                push_decimal(out, node.location.lat, 6);
                out.extend_from_slice(b",\"lng\":");
                push_decimal(out, node.location.lng, 6);
                let kind: &[u8] = if node.zone.is_none() {
                    b"Station"
                } else {
                    b"Dropoff"
                };
                out.extend_from_slice(b",\"type\":\"");
                out.extend_from_slice(kind);
                out.extend_from_slice(b"\",\"zone_id\":");
                match &node.zone_id {
                    Some(zone) => push_string(out, zone.as_str()),
                    None => out.extend_from_slice(b"null"),
                }
                out.push(b'}');
            }
            out.extend_from_slice(b"}}");
        })
    }

    fn actual_json(&self) -> Vec<u8> {
        let mut position = vec![0usize; self.nodes.len()];
        for (k, &node) in self.driven.iter().enumerate() {
            position[node] = k;
        }
        self.keyed(|out| {
            out.extend_from_slice(b"{\"actual\":{");
            for (k, node) in self.sorted_indices().into_iter().enumerate() {
                if k > 0 {
                    out.push(b',');
                }
                push_key(out, &self.nodes[node].id);
                push_uint(out, position[node] as u64);
            }
            out.extend_from_slice(b"}}");
        })
    }

    fn travel_json(&self) -> Vec<u8> {
        let n = self.nodes.len();
        let order = self.sorted_indices();
        let mut out = Vec::with_capacity(n * n * 12 + 64);
        push_key(&mut out, &self.route_id);
        out.push(b'{');
        for (r, &from) in order.iter().enumerate() {
            if r > 0 {
                out.push(b',');
            }
            push_key(&mut out, &self.nodes[from].id);
            out.push(b'{');
            for (c, &to) in order.iter().enumerate() {
                if c > 0 {
                    out.push(b',');
                }
                push_key(&mut out, &self.nodes[to].id);
                push_decimal(&mut out, self.travel[from * n + to], 1);
            }
            out.push(b'}');
        }
        out.push(b'}');
        out
    }

    fn packages_json(&self) -> Vec<u8> {
        self.keyed(|out| {
            out.push(b'{');
            let drop_offs = self.sorted_nodes().filter(|node| node.zone.is_some());
            for (k, node) in drop_offs.enumerate() {
                if k > 0 {
                    out.push(b',');
                }
                push_key(out, &node.id);
                out.push(b'{');
                for (p, package) in node.packages.iter().enumerate() {
                    if p > 0 {
                        out.push(b',');
                    }
                    push_key(out, &package.id);
                    out.extend_from_slice(b"{\"scan_status\":\"");
                    out.extend_from_slice(package.scan_status.as_bytes());
                    out.extend_from_slice(b"\",\"time_window\":{\"start_time_utc\":");
                    push_timestamp(out, node.time_window.map(|w| w.0));
                    out.extend_from_slice(b",\"end_time_utc\":");
                    push_timestamp(out, node.time_window.map(|w| w.1));
                    out.extend_from_slice(b"},\"planned_service_time_seconds\":");
                    push_decimal(out, node.service_time_s, 1);
                    let [depth, height, width] = package.dimensions_cm;
                    out.extend_from_slice(b",\"dimensions\":{\"depth_cm\":");
                    push_decimal(out, depth, 1);
                    out.extend_from_slice(b",\"height_cm\":");
                    push_decimal(out, height, 1);
                    out.extend_from_slice(b",\"width_cm\":");
                    push_decimal(out, width, 1);
                    out.extend_from_slice(b"}}");
                }
                out.push(b'}');
            }
            out.push(b'}');
        })
    }

    /// Node indices in id order (the files' key order; the station is among them).
    fn sorted_indices(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.nodes.len()).collect();
        order.sort_by(|&a, &b| self.nodes[a].id.cmp(&self.nodes[b].id));
        order
    }

    fn sorted_nodes(&self) -> impl Iterator<Item = &super::SynthStop> {
        self.sorted_indices().into_iter().map(|k| &self.nodes[k])
    }
}

/// `"key":` (keys are plain ASCII ids: no escaping needed).
fn push_key(out: &mut Vec<u8>, key: &str) {
    push_string(out, key);
    out.push(b':');
}

fn push_string(out: &mut Vec<u8>, s: &str) {
    out.push(b'"');
    out.extend_from_slice(s.as_bytes());
    out.push(b'"');
}

fn push_uint(out: &mut Vec<u8>, mut v: u64) {
    let mut digits = [0u8; 20];
    let mut k = digits.len();
    loop {
        k -= 1;
        digits[k] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    out.extend_from_slice(&digits[k..]);
}

/// `v` with at most `places` decimals, trailing zeros trimmed but at least one kept
/// (`1176.4`, `0.0`, `-71.08061`, `4247527.0`), as Python writes rounded floats.
fn push_decimal(out: &mut Vec<u8>, v: f64, places: u32) {
    let scale = 10u64.pow(places);
    let scaled = (v * scale as f64).round();
    if scaled < 0.0 {
        out.push(b'-');
    }
    let scaled = scaled.abs() as u64;
    push_uint(out, scaled / scale);
    out.push(b'.');
    let mut frac = scaled % scale;
    let mut width = places;
    while width > 1 && frac % 10 == 0 {
        frac /= 10;
        width -= 1;
    }
    let mut digits = [b'0'; 20];
    for k in (0..width as usize).rev() {
        digits[k] = b'0' + (frac % 10) as u8;
        frac /= 10;
    }
    out.extend_from_slice(&digits[..width as usize]);
}

/// `"YYYY-MM-DD hh:mm:ss"` for Unix seconds, or `null`.
fn push_timestamp(out: &mut Vec<u8>, unix: Option<i64>) {
    let Some(t) = unix else {
        out.extend_from_slice(b"null");
        return;
    };
    let (date, time) = date_and_time_of_day(t);
    let text = format!("\"{date} {time}\"");
    out.extend_from_slice(text.as_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decimal(v: f64, places: u32) -> String {
        let mut out = Vec::new();
        push_decimal(&mut out, v, places);
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn decimals_look_like_the_challenge_files() {
        assert_eq!(decimal(1176.4, 1), "1176.4");
        assert_eq!(decimal(0.0, 1), "0.0");
        assert_eq!(decimal(12.0, 1), "12.0");
        assert_eq!(decimal(-71.08061, 6), "-71.08061");
        assert_eq!(decimal(42.344608, 6), "42.344608");
        assert_eq!(decimal(-0.000001, 6), "-0.000001");
        assert_eq!(decimal(4_247_527.0, 6), "4247527.0");
        assert_eq!(decimal(3_539_605.75, 6), "3539605.75");
        for v in [0.1, 219.2, 33.3, 1e5 + 0.7] {
            assert_eq!(decimal(v, 1).parse::<f64>().unwrap(), v);
        }
    }

    #[test]
    fn timestamps_are_utc_calendar_times() {
        let mut out = Vec::new();
        // 2018-08-17 13:00:00 UTC
        push_timestamp(&mut out, Some(1_534_510_800));
        out.push(b' ');
        push_timestamp(&mut out, None);
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "\"2018-08-17 13:00:00\" null"
        );
    }
}
