//! TSPLIB95 files in: problems (`.tsp`, `.atsp`), tours (`.opt.tour`) and an optima table.
//!
//! Supported: `TYPE: ATSP` with `EXPLICIT FULL_MATRIX`, and `TYPE: TSP` with `EUC_2D`,
//! `CEIL_2D`, `ATT`, `GEO` or `EXPLICIT` in `FULL_MATRIX`, `UPPER_ROW`, `LOWER_ROW`,
//! `UPPER_DIAG_ROW` or `LOWER_DIAG_ROW` form. Distances follow TSPLIB95's own rounding
//! (section 2 of Reinelt's "TSPLIB 95" and the TSPLIB FAQ), so published optima hold:
//! `nint` for `EUC_2D`, the pseudo-Euclidean rule for `ATT`, and for `GEO` PI = 3.141592,
//! coordinates as degrees.minutes (degrees truncated) and RRR = 6378.388.
//!
//! One extension: `EDGE_WEIGHT_SECTION` entries may be real numbers (TSPLIB allows only
//! integers), so matrices in decimal units such as seconds can be read as they are.
//! The diagonal of the returned matrix is 0 whatever the file holds there (TSPLIB files
//! put 0, 9999 or 100000000 on it; a tour never uses it).

use crate::tsp::{CostMatrix, TspError};
use std::collections::BTreeMap;
use std::path::Path;
use thiserror::Error;

mod tsptw;
pub use tsptw::{parse_tsptw, read_tsptw, TsptwInstance};

/// Symmetric (`TSP`) or asymmetric (`ATSP`) problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProblemKind {
    Tsp,
    Atsp,
}

/// How an `EXPLICIT` matrix is laid out in `EDGE_WEIGHT_SECTION`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeWeightFormat {
    FullMatrix,
    UpperRow,
    LowerRow,
    UpperDiagRow,
    LowerDiagRow,
}

/// Where the distances come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeWeightType {
    Explicit(EdgeWeightFormat),
    Euc2d,
    Ceil2d,
    Att,
    Geo,
}

/// A parsed TSPLIB problem. Nodes are 0-based: TSPLIB node `k` is index `k - 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct TsplibInstance {
    pub name: String,
    pub kind: ProblemKind,
    pub dimension: usize,
    pub edge_weight_type: EdgeWeightType,
    pub comment: Option<String>,
    /// `NODE_COORD_SECTION`, when the file has one (indexed by 0-based node).
    pub coords: Option<Vec<(f64, f64)>>,
    pub costs: CostMatrix,
}

/// A parsed TSPLIB tour (`TYPE: TOUR`), converted to 0-based nodes in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct TsplibTour {
    pub name: String,
    pub dimension: Option<usize>,
    pub tour: Vec<usize>,
}

/// Why a TSPLIB file was rejected. Line numbers are 1-based.
#[derive(Debug, Error)]
pub enum TsplibError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("missing header field `{field}`")]
    MissingField { field: &'static str },
    #[error("line {line}: `{field}` has invalid value `{value}`")]
    BadValue {
        line: usize,
        field: String,
        value: String,
    },
    #[error("line {line}: `{field}: {value}` is not supported")]
    Unsupported {
        line: usize,
        field: String,
        value: String,
    },
    #[error("line {line}: `{token}` in {section} is not a number")]
    BadNumber {
        line: usize,
        section: &'static str,
        token: String,
    },
    #[error("line {line}: unexpected `{text}`")]
    UnexpectedLine { line: usize, text: String },
    #[error("{section} ends after {found} values, {expected} expected")]
    ShortSection {
        section: &'static str,
        expected: usize,
        found: usize,
    },
    #[error("line {line}: {section} has more values than the {expected} expected")]
    LongSection {
        line: usize,
        section: &'static str,
        expected: usize,
    },
    #[error("line {line}: node {node} in {section} is outside 1..={dimension}")]
    NodeOutOfRange {
        line: usize,
        section: &'static str,
        node: i64,
        dimension: usize,
    },
    #[error("line {line}: node {node} appears twice in {section}")]
    DuplicateNode {
        line: usize,
        section: &'static str,
        node: i64,
    },
    #[error("missing {section} (needed for EDGE_WEIGHT_TYPE {edge_weight_type})")]
    MissingSection {
        section: &'static str,
        edge_weight_type: &'static str,
    },
    #[error("tour has {found} nodes, DIMENSION is {dimension}")]
    TourLength { found: usize, dimension: usize },
    #[error("cost matrix: {0}")]
    Matrix(#[from] TspError),
}

const NODE_COORD_SECTION: &str = "NODE_COORD_SECTION";
const EDGE_WEIGHT_SECTION: &str = "EDGE_WEIGHT_SECTION";
const TOUR_SECTION: &str = "TOUR_SECTION";

/// Reads a problem file (`.tsp` / `.atsp`).
pub fn read_instance(path: &Path) -> Result<TsplibInstance, TsplibError> {
    parse_instance(&read_text(path)?)
}

/// Reads a tour file (`.tour`, `.opt.tour`).
pub fn read_tour(path: &Path) -> Result<TsplibTour, TsplibError> {
    parse_tour(&read_text(path)?)
}

fn read_text(path: &Path) -> Result<String, TsplibError> {
    std::fs::read_to_string(path).map_err(|source| TsplibError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Parses the text of a problem file.
pub fn parse_instance(text: &str) -> Result<TsplibInstance, TsplibError> {
    let file = RawFile::parse(text)?;
    let header = &file.header;
    let kind = match header.get("TYPE") {
        None => return Err(TsplibError::MissingField { field: "TYPE" }),
        Some((line, value)) => match first_word(value) {
            "TSP" => ProblemKind::Tsp,
            "ATSP" => ProblemKind::Atsp,
            _ => return Err(unsupported(*line, "TYPE", value)),
        },
    };
    let dimension = file.required_dimension()?;
    let edge_weight_type = edge_weight_type(header)?;
    if kind == ProblemKind::Atsp
        && edge_weight_type != EdgeWeightType::Explicit(EdgeWeightFormat::FullMatrix)
    {
        let line = header.get("EDGE_WEIGHT_TYPE").map_or(0, |(l, _)| *l);
        return Err(unsupported(
            line,
            "EDGE_WEIGHT_TYPE/FORMAT",
            "anything but EXPLICIT FULL_MATRIX for ATSP",
        ));
    }
    let coords = match file.section(NODE_COORD_SECTION) {
        Some(lines) => Some(parse_coords(lines, dimension)?),
        None => None,
    };
    let costs = match edge_weight_type {
        EdgeWeightType::Explicit(format) => {
            explicit_matrix(file.edge_weight_lines()?, dimension, format)?
        }
        EdgeWeightType::Euc2d => {
            geometric(coords.as_deref(), "EUC_2D", |a, b| nint(euclidean(a, b)))?
        }
        EdgeWeightType::Ceil2d => {
            geometric(coords.as_deref(), "CEIL_2D", |a, b| euclidean(a, b).ceil())?
        }
        EdgeWeightType::Att => geometric(coords.as_deref(), "ATT", att_distance)?,
        EdgeWeightType::Geo => geometric(coords.as_deref(), "GEO", geo_distance)?,
    };
    Ok(TsplibInstance {
        name: file.name(),
        kind,
        dimension,
        edge_weight_type,
        comment: header.get("COMMENT").map(|(_, v)| v.clone()),
        coords,
        costs,
    })
}

/// Parses the text of a tour file: the nodes of `TOUR_SECTION` up to the `-1` terminator.
pub fn parse_tour(text: &str) -> Result<TsplibTour, TsplibError> {
    let file = RawFile::parse(text)?;
    if let Some((line, value)) = file.header.get("TYPE") {
        if first_word(value) != "TOUR" {
            return Err(unsupported(*line, "TYPE", value));
        }
    }
    let dimension = file.dimension()?;
    let lines = file
        .section(TOUR_SECTION)
        .ok_or(TsplibError::MissingSection {
            section: TOUR_SECTION,
            edge_weight_type: "TOUR",
        })?;
    let tour = tour_nodes(lines, dimension)?;
    if let Some(d) = dimension {
        if tour.len() != d {
            return Err(TsplibError::TourLength {
                found: tour.len(),
                dimension: d,
            });
        }
    }
    Ok(TsplibTour {
        name: file.name(),
        dimension,
        tour,
    })
}

/// Parses a tab-separated optima table with a header naming the columns `name` and
/// `optimal_tour_length` (as `../shared/data/tsplib/optima.tsv`), or a headerless
/// two-column `name<TAB>cost` file.
pub fn parse_optima(text: &str) -> Result<BTreeMap<String, f64>, TsplibError> {
    let mut rows = numbered_lines(text).filter(|(_, l)| !l.trim().is_empty());
    let Some((first_line, first)) = rows.next() else {
        return Ok(BTreeMap::new());
    };
    let columns: Vec<&str> = first.split('\t').map(str::trim).collect();
    let position = |name: &str| columns.iter().position(|c| c.eq_ignore_ascii_case(name));
    let cost = position("optimal_tour_length").or_else(|| position("best_known_cost"));
    let (name_col, cost_col, header_row) = match (position("name"), cost) {
        (Some(n), Some(c)) => (n, c, true),
        _ => (0, 1, false),
    };
    let mut optima = BTreeMap::new();
    let data = (!header_row)
        .then_some((first_line, first))
        .into_iter()
        .chain(rows);
    for (line, row) in data {
        let fields: Vec<&str> = row.split('\t').map(str::trim).collect();
        let (Some(name), Some(cost)) = (fields.get(name_col), fields.get(cost_col)) else {
            return Err(TsplibError::UnexpectedLine {
                line,
                text: row.to_string(),
            });
        };
        let value = cost.parse::<f64>().map_err(|_| TsplibError::BadValue {
            line,
            field: "optimal_tour_length".into(),
            value: cost.to_string(),
        })?;
        optima.insert(name.to_string(), value);
    }
    Ok(optima)
}

/// TSPLIB's nearest integer: `(int)(x + 0.5)`.
fn nint(x: f64) -> f64 {
    (x + 0.5).floor()
}

fn euclidean(a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - b.0).hypot(a.1 - b.1)
}

/// The `ATT` pseudo-Euclidean distance: rounded up whenever `nint` would round down.
fn att_distance(a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (a.0 - b.0, a.1 - b.1);
    let r = ((dx * dx + dy * dy) / 10.0).sqrt();
    let t = nint(r);
    if t < r {
        t + 1.0
    } else {
        t
    }
}

/// A `GEO` coordinate (degrees.minutes) in radians, degrees truncated toward zero as in
/// the TSPLIB FAQ's reference code.
fn geo_radians(x: f64) -> f64 {
    // TSPLIB's truncated PI, not std's: the published GEO optima depend on it.
    #[allow(clippy::approx_constant)]
    const PI: f64 = 3.141592;
    let degrees = x.trunc();
    let minutes = x - degrees;
    PI * (degrees + 5.0 * minutes / 3.0) / 180.0
}

/// The `GEO` great-circle distance in km on TSPLIB's idealised sphere, truncated after +1.
fn geo_distance(a: (f64, f64), b: (f64, f64)) -> f64 {
    const RRR: f64 = 6378.388;
    let (lat_a, lon_a) = (geo_radians(a.0), geo_radians(a.1));
    let (lat_b, lon_b) = (geo_radians(b.0), geo_radians(b.1));
    let q1 = (lon_a - lon_b).cos();
    let q2 = (lat_a - lat_b).cos();
    let q3 = (lat_a + lat_b).cos();
    (RRR * (0.5 * ((1.0 + q1) * q2 - (1.0 - q1) * q3)).acos() + 1.0).trunc()
}

fn geometric(
    coords: Option<&[(f64, f64)]>,
    edge_weight_type: &'static str,
    distance: fn((f64, f64), (f64, f64)) -> f64,
) -> Result<CostMatrix, TsplibError> {
    let points = coords.ok_or(TsplibError::MissingSection {
        section: NODE_COORD_SECTION,
        edge_weight_type,
    })?;
    Ok(CostMatrix::from_fn(points.len(), |i, j| {
        distance(points[i], points[j])
    })?)
}

/// The (row, col) cells an `EXPLICIT` format lists, in file order.
fn explicit_cells(n: usize, format: EdgeWeightFormat) -> Vec<(usize, usize)> {
    let mut cells = Vec::new();
    for i in 0..n {
        let cols = match format {
            EdgeWeightFormat::FullMatrix => 0..n,
            EdgeWeightFormat::UpperRow => i + 1..n,
            EdgeWeightFormat::UpperDiagRow => i..n,
            EdgeWeightFormat::LowerRow => 0..i,
            EdgeWeightFormat::LowerDiagRow => 0..i + 1,
        };
        cells.extend(cols.map(|j| (i, j)));
    }
    cells
}

fn explicit_matrix(
    lines: &[(usize, &str)],
    n: usize,
    format: EdgeWeightFormat,
) -> Result<CostMatrix, TsplibError> {
    let cells = explicit_cells(n, format);
    let values = numbers(lines, EDGE_WEIGHT_SECTION, cells.len())?;
    let mut data = vec![0.0; n * n];
    for (&(i, j), &v) in cells.iter().zip(&values) {
        if i == j {
            continue;
        }
        data[i * n + j] = v;
        if format != EdgeWeightFormat::FullMatrix {
            data[j * n + i] = v;
        }
    }
    Ok(CostMatrix::new(n, data)?)
}

/// Exactly `expected` numbers from the section's lines, in order.
fn numbers(
    lines: &[(usize, &str)],
    section: &'static str,
    expected: usize,
) -> Result<Vec<f64>, TsplibError> {
    let mut values = Vec::with_capacity(expected);
    for &(line, text) in lines {
        for token in text.split_whitespace() {
            if values.len() == expected {
                return Err(TsplibError::LongSection {
                    line,
                    section,
                    expected,
                });
            }
            values.push(number(line, section, token)?);
        }
    }
    if values.len() < expected {
        return Err(TsplibError::ShortSection {
            section,
            expected,
            found: values.len(),
        });
    }
    Ok(values)
}

fn number(line: usize, section: &'static str, token: &str) -> Result<f64, TsplibError> {
    token
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| TsplibError::BadNumber {
            line,
            section,
            token: token.to_string(),
        })
}

/// A 1-based node id as a 0-based index.
fn node_index(
    line: usize,
    section: &'static str,
    token: &str,
    dimension: usize,
) -> Result<usize, TsplibError> {
    let node = token.parse::<i64>().map_err(|_| TsplibError::BadNumber {
        line,
        section,
        token: token.to_string(),
    })?;
    usize::try_from(node)
        .ok()
        .filter(|&k| (1..=dimension).contains(&k))
        .map(|k| k - 1)
        .ok_or(TsplibError::NodeOutOfRange {
            line,
            section,
            node,
            dimension,
        })
}

fn parse_coords(lines: &[(usize, &str)], dimension: usize) -> Result<Vec<(f64, f64)>, TsplibError> {
    let mut coords: Vec<Option<(f64, f64)>> = vec![None; dimension];
    let mut count = 0;
    for &(line, text) in lines {
        let tokens: Vec<&str> = text.split_whitespace().collect();
        let [id, x, y] = tokens[..] else {
            return Err(TsplibError::UnexpectedLine {
                line,
                text: text.to_string(),
            });
        };
        let k = node_index(line, NODE_COORD_SECTION, id, dimension)?;
        let point = (
            number(line, NODE_COORD_SECTION, x)?,
            number(line, NODE_COORD_SECTION, y)?,
        );
        if coords[k].replace(point).is_some() {
            return Err(TsplibError::DuplicateNode {
                line,
                section: NODE_COORD_SECTION,
                node: k as i64 + 1,
            });
        }
        count += 1;
    }
    coords
        .into_iter()
        .collect::<Option<Vec<_>>>()
        .ok_or(TsplibError::ShortSection {
            section: NODE_COORD_SECTION,
            expected: dimension,
            found: count,
        })
}

fn tour_nodes(
    lines: &[(usize, &str)],
    dimension: Option<usize>,
) -> Result<Vec<usize>, TsplibError> {
    let limit = dimension.unwrap_or(usize::MAX);
    // A set, not a bitmap: without DIMENSION a node id can be arbitrarily large.
    let mut seen = std::collections::HashSet::new();
    let mut tour = Vec::new();
    for &(line, text) in lines {
        for token in text.split_whitespace() {
            if token == "-1" {
                return Ok(tour);
            }
            let k = node_index(line, TOUR_SECTION, token, limit)?;
            if !seen.insert(k) {
                return Err(TsplibError::DuplicateNode {
                    line,
                    section: TOUR_SECTION,
                    node: k as i64 + 1,
                });
            }
            tour.push(k);
        }
    }
    // TSPLIB requires the -1 terminator, but a tour that lists every node is unambiguous.
    Ok(tour)
}

fn edge_weight_type(header: &Header) -> Result<EdgeWeightType, TsplibError> {
    let (line, value) = header
        .get("EDGE_WEIGHT_TYPE")
        .ok_or(TsplibError::MissingField {
            field: "EDGE_WEIGHT_TYPE",
        })?;
    Ok(match first_word(value) {
        "EUC_2D" => EdgeWeightType::Euc2d,
        "CEIL_2D" => EdgeWeightType::Ceil2d,
        "ATT" => EdgeWeightType::Att,
        "GEO" => EdgeWeightType::Geo,
        "EXPLICIT" => EdgeWeightType::Explicit(edge_weight_format(header)?),
        _ => return Err(unsupported(*line, "EDGE_WEIGHT_TYPE", value)),
    })
}

fn edge_weight_format(header: &Header) -> Result<EdgeWeightFormat, TsplibError> {
    let (line, value) = header
        .get("EDGE_WEIGHT_FORMAT")
        .ok_or(TsplibError::MissingField {
            field: "EDGE_WEIGHT_FORMAT",
        })?;
    Ok(match first_word(value) {
        "FULL_MATRIX" => EdgeWeightFormat::FullMatrix,
        "UPPER_ROW" => EdgeWeightFormat::UpperRow,
        "LOWER_ROW" => EdgeWeightFormat::LowerRow,
        "UPPER_DIAG_ROW" => EdgeWeightFormat::UpperDiagRow,
        "LOWER_DIAG_ROW" => EdgeWeightFormat::LowerDiagRow,
        _ => return Err(unsupported(*line, "EDGE_WEIGHT_FORMAT", value)),
    })
}

fn unsupported(line: usize, field: &str, value: &str) -> TsplibError {
    TsplibError::Unsupported {
        line,
        field: field.to_string(),
        value: value.to_string(),
    }
}

fn first_word(value: &str) -> &str {
    value.split_whitespace().next().unwrap_or("")
}

fn numbered_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines().enumerate().map(|(i, l)| (i + 1, l))
}

/// Header fields: key -> (line, value).
type Header = BTreeMap<String, (usize, String)>;

/// A file split into its `KEY: value` header and its data sections (lines kept with
/// their numbers for error messages).
struct RawFile<'a> {
    header: Header,
    sections: Vec<(String, Vec<(usize, &'a str)>)>,
}

/// Sections whose lines are data; any other line after a section ends it.
const SECTIONS: [&str; 8] = [
    NODE_COORD_SECTION,
    tsptw::TIME_WINDOW_SECTION,
    tsptw::SERVICE_TIME_SECTION,
    EDGE_WEIGHT_SECTION,
    TOUR_SECTION,
    "DISPLAY_DATA_SECTION",
    "FIXED_EDGES_SECTION",
    "DEPOT_SECTION",
];

impl<'a> RawFile<'a> {
    fn parse(text: &'a str) -> Result<Self, TsplibError> {
        let mut file = RawFile {
            header: Header::new(),
            sections: Vec::new(),
        };
        let mut in_section = false;
        for (line, raw) in numbered_lines(text) {
            let trimmed = raw.trim();
            if trimmed.is_empty() {
                continue;
            }
            if trimmed == "EOF" {
                break;
            }
            let keyword = trimmed.trim_end_matches(':').trim();
            if SECTIONS.contains(&keyword) {
                file.sections.push((keyword.to_string(), Vec::new()));
                in_section = true;
            } else if let Some((key, value)) = header_field(trimmed) {
                file.header
                    .insert(key.to_string(), (line, value.trim().to_string()));
                in_section = false;
            } else if let (true, Some((_, lines))) = (in_section, file.sections.last_mut()) {
                lines.push((line, trimmed));
            } else {
                return Err(TsplibError::UnexpectedLine {
                    line,
                    text: trimmed.to_string(),
                });
            }
        }
        Ok(file)
    }

    fn section(&self, name: &str) -> Option<&[(usize, &'a str)]> {
        self.sections
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, lines)| lines.as_slice())
    }

    fn name(&self) -> String {
        self.header
            .get("NAME")
            .map(|(_, v)| v.clone())
            .unwrap_or_default()
    }

    /// DIMENSION, which an instance file must give.
    fn required_dimension(&self) -> Result<usize, TsplibError> {
        self.dimension()?
            .ok_or(TsplibError::MissingField { field: "DIMENSION" })
    }

    /// The EDGE_WEIGHT_SECTION's lines, which an EXPLICIT instance must have.
    fn edge_weight_lines(&self) -> Result<&[(usize, &'a str)], TsplibError> {
        self.section(EDGE_WEIGHT_SECTION)
            .ok_or(TsplibError::MissingSection {
                section: EDGE_WEIGHT_SECTION,
                edge_weight_type: "EXPLICIT",
            })
    }

    fn dimension(&self) -> Result<Option<usize>, TsplibError> {
        let Some((line, value)) = self.header.get("DIMENSION") else {
            return Ok(None);
        };
        match value.parse::<usize>() {
            Ok(d) if d > 0 => Ok(Some(d)),
            _ => Err(TsplibError::BadValue {
                line: *line,
                field: "DIMENSION".into(),
                value: value.clone(),
            }),
        }
    }
}

/// `KEY : value` with an upper-case keyword before the colon; data lines never match
/// because they start with a digit, a sign or a dot.
fn header_field(line: &str) -> Option<(&str, &str)> {
    let (key, value) = line.split_once(':')?;
    let key = key.trim();
    let is_keyword = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
        && key.starts_with(|c: char| c.is_ascii_uppercase());
    is_keyword.then_some((key, value))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// A file or folder of the shared TSPLIB data.
    fn data(rel: &str) -> PathBuf {
        crate::testdata::shared("data/tsplib").join(rel)
    }

    fn optima() -> BTreeMap<String, f64> {
        let text = std::fs::read_to_string(data("optima.tsv")).unwrap();
        parse_optima(&text).unwrap()
    }

    fn files(dir: &str, suffix: &str) -> Vec<PathBuf> {
        let mut paths: Vec<PathBuf> = std::fs::read_dir(data(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.to_string_lossy().ends_with(suffix))
            .collect();
        paths.sort();
        paths
    }

    /// The exact optimum of a small instance (the reference the GEO tests need).
    fn held_karp(costs: &CostMatrix) -> f64 {
        use crate::tsp::{Budget, HeldKarp, SolveRequest, TspSolver};
        let solution = HeldKarp
            .solve(&SolveRequest::new(costs, Budget::default(), 0))
            .unwrap();
        assert!(solution.stats.proven_optimal);
        solution.cost
    }

    #[test]
    fn every_opt_tour_costs_exactly_its_optimum() {
        let optima = optima();
        let tours = files("tsp", ".opt.tour");
        assert_eq!(tours.len(), 9);
        for tour_path in tours {
            let name = tour_path.file_name().unwrap().to_string_lossy();
            let name = name.trim_end_matches(".opt.tour");
            let instance = read_instance(&tour_path.with_file_name(format!("{name}.tsp")))
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            let tour = read_tour(&tour_path).unwrap();
            assert_eq!(tour.tour.len(), instance.dimension, "{name}");
            assert!(crate::tsp::is_valid_tour(&tour.tour, instance.dimension));
            assert_eq!(
                instance.costs.tour_cost(&tour.tour),
                optima[name],
                "{name}: opt.tour cost"
            );
        }
    }

    #[test]
    fn every_instance_parses_with_its_listed_dimension() {
        let optima_text = std::fs::read_to_string(data("optima.tsv")).unwrap();
        let dims: BTreeMap<&str, usize> = optima_text
            .lines()
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split('\t').collect();
                (f[0], f[2].parse().unwrap())
            })
            .collect();
        let mut count = 0;
        for (dir, suffix, kind) in [
            ("atsp", ".atsp", ProblemKind::Atsp),
            ("tsp", ".tsp", ProblemKind::Tsp),
        ] {
            for path in files(dir, suffix) {
                let instance = read_instance(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
                assert_eq!(instance.kind, kind, "{path:?}");
                assert_eq!(instance.dimension, dims[instance.name.as_str()]);
                assert_eq!(instance.costs.n(), instance.dimension);
                count += 1;
            }
        }
        assert_eq!(count, 40);
    }

    #[test]
    fn atsp_matrix_is_read_row_major_and_asymmetric() {
        let br17 = read_instance(&data("atsp/br17.atsp")).unwrap();
        // First row of br17: 9999 3 5 48 48 8 8 5 5 3 3 0 3 5 8 8 5.
        assert_eq!(br17.costs.cost(0, 0), 0.0);
        assert_eq!(br17.costs.cost(0, 1), 3.0);
        assert_eq!(br17.costs.cost(0, 3), 48.0);
        assert_eq!(br17.costs.cost(0, 16), 5.0);
        let ftv33 = read_instance(&data("atsp/ftv33.atsp")).unwrap();
        let n = ftv33.dimension;
        assert!((0..n).any(|i| (0..n).any(|j| ftv33.costs.cost(i, j) != ftv33.costs.cost(j, i))));
    }

    fn explicit(format: &str, body: &str) -> TsplibInstance {
        let text = format!(
            "NAME : t\nTYPE : TSP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EXPLICIT\n\
             EDGE_WEIGHT_FORMAT : {format}\nEDGE_WEIGHT_SECTION\n{body}\nEOF\n"
        );
        parse_instance(&text).unwrap_or_else(|e| panic!("{format}: {e}"))
    }

    #[test]
    fn every_explicit_format_gives_the_same_symmetric_matrix() {
        // d(0,1) = 1, d(0,2) = 2, d(1,2) = 3.
        let cases = [
            ("FULL_MATRIX", "0 1 2\n1 0 3\n2 3 0"),
            ("UPPER_ROW", "1 2\n3"),
            ("LOWER_ROW", "1\n2 3"),
            ("UPPER_DIAG_ROW", "0 1 2 0\n3 0"),
            ("LOWER_DIAG_ROW", "0 1 0 2 3 0"),
        ];
        let expected = CostMatrix::new(3, vec![0., 1., 2., 1., 0., 3., 2., 3., 0.]).unwrap();
        for (format, body) in cases {
            assert_eq!(explicit(format, body).costs, expected, "{format}");
        }
    }

    #[test]
    fn explicit_weights_may_be_real_numbers() {
        let m = explicit("UPPER_ROW", "1.25 2.5 3.75").costs;
        assert_eq!(m.cost(2, 1), 3.75);
        assert_eq!(m.tour_cost(&[0, 1, 2]), 1.25 + 3.75 + 2.5);
    }

    fn coords(kind: &str, points: &[(f64, f64)]) -> CostMatrix {
        let mut text = format!(
            "NAME: c\nTYPE: TSP\nDIMENSION: {}\nEDGE_WEIGHT_TYPE: {kind}\nNODE_COORD_SECTION\n",
            points.len()
        );
        for (k, (x, y)) in points.iter().enumerate() {
            text.push_str(&format!("{} {x} {y}\n", k + 1));
        }
        parse_instance(&text).unwrap().costs
    }

    #[test]
    fn euc_2d_rounds_to_nearest_and_ceil_2d_rounds_up() {
        // |(0,0)-(1,1)| = 1.414, |(0,0)-(3,4)| = 5, |(1,1)-(3,4)| = 3.606.
        let points = [(0.0, 0.0), (1.0, 1.0), (3.0, 4.0)];
        let euc = coords("EUC_2D", &points);
        assert_eq!(
            (euc.cost(0, 1), euc.cost(0, 2), euc.cost(1, 2)),
            (1., 5., 4.)
        );
        let ceil = coords("CEIL_2D", &points);
        assert_eq!(
            (ceil.cost(0, 1), ceil.cost(0, 2), ceil.cost(2, 1)),
            (2., 5., 4.)
        );
        // 2.5 rounds up under nint.
        assert_eq!(coords("EUC_2D", &[(0.0, 0.0), (2.5, 0.0)]).cost(0, 1), 3.0);
    }

    #[test]
    fn att_is_pseudo_euclidean_rounded_up() {
        // sqrt(100/10) = 3.162 -> 4; sqrt(1000/10) = 10 exactly -> 10; sqrt(900/10) = 9.487 -> 10.
        let m = coords("ATT", &[(0.0, 0.0), (10.0, 0.0), (10.0, 30.0), (0.0, 30.0)]);
        assert_eq!(m.cost(0, 1), 4.0);
        assert_eq!(m.cost(0, 2), 10.0);
        assert_eq!(m.cost(0, 3), 10.0);
    }

    const BURMA14: &str = "NAME: burma14\nTYPE: TSP\nCOMMENT: 14-Staedte in Burma (Zaw Win)
DIMENSION: 14\nEDGE_WEIGHT_TYPE: GEO\nEDGE_WEIGHT_FORMAT: FUNCTION
DISPLAY_DATA_TYPE: COORD_DISPLAY\nNODE_COORD_SECTION
1 16.47 96.10\n2 16.47 94.44\n3 20.09 92.54\n4 22.39 93.37\n5 25.23 97.24
6 22.00 96.05\n7 20.47 97.02\n8 17.20 96.29\n9 16.30 97.38\n10 14.05 98.12
11 16.53 97.38\n12 21.52 95.59\n13 19.41 97.13\n14 20.09 94.55\nEOF\n";

    // Has a negative coordinate (-5.21), which checks truncation toward zero.
    const ULYSSES16: &str = "NAME: ulysses16.tsp\nTYPE: TSP\nDIMENSION: 16
EDGE_WEIGHT_TYPE: GEO\nDISPLAY_DATA_TYPE: COORD_DISPLAY\nNODE_COORD_SECTION
1 38.24 20.42\n2 39.57 26.15\n3 40.56 25.32\n4 36.26 23.12\n5 33.48 10.54
6 37.56 12.19\n7 38.42 13.11\n8 37.52 20.44\n9 41.23 9.10\n10 41.17 13.05
11 36.08 -5.21\n12 38.47 15.13\n13 38.15 15.35\n14 37.51 15.17\n15 35.49 14.32
16 39.36 19.56\nEOF\n";

    #[test]
    fn geo_instances_have_their_published_optima() {
        // TSPLIB optima: burma14 3323, ulysses16 6859.
        let burma = parse_instance(BURMA14).unwrap();
        assert_eq!(burma.edge_weight_type, EdgeWeightType::Geo);
        assert_eq!(held_karp(&burma.costs), 3323.0);
        assert_eq!(held_karp(&parse_instance(ULYSSES16).unwrap().costs), 6859.0);
    }

    #[test]
    fn tour_stops_at_minus_one_and_is_zero_based() {
        let tour = parse_tour(
            "NAME : x.tour\nTYPE : TOUR\nDIMENSION : 4\nTOUR_SECTION\n1 3\n2\n4\n-1\nEOF\n",
        )
        .unwrap();
        assert_eq!(tour.tour, vec![0, 2, 1, 3]);
        assert_eq!(tour.dimension, Some(4));
        let huge = parse_tour("TOUR_SECTION\n1 1000000000000 -1\n").unwrap();
        assert_eq!(huge.tour, vec![0, 999_999_999_999]);
    }

    #[test]
    fn optima_table_reads_by_column_name_or_two_columns() {
        let named = parse_optima("name\tx\toptimal_tour_length\nbr17\tATSP\t39\n").unwrap();
        assert_eq!(named["br17"], 39.0);
        let bare = parse_optima("r1\t12.5\nr2\t7\n").unwrap();
        assert_eq!((bare["r1"], bare["r2"]), (12.5, 7.0));
        assert_eq!(optima()["tsp225"], 3916.0);
    }

    fn error_of(text: &str) -> TsplibError {
        parse_instance(text).expect_err("must be rejected")
    }

    const HEAD: &str = "NAME: bad\nTYPE: TSP\nDIMENSION: 3\n";

    #[test]
    fn malformed_problems_are_errors_naming_the_line_or_field() {
        let euc =
            |body: &str| format!("{HEAD}EDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n{body}EOF\n");
        let full = |body: &str| {
            format!("{HEAD}EDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: FULL_MATRIX\nEDGE_WEIGHT_SECTION\n{body}EOF\n")
        };
        assert!(matches!(
            error_of("TYPE: TSP\nEDGE_WEIGHT_TYPE: EUC_2D\n"),
            TsplibError::MissingField { field: "DIMENSION" }
        ));
        assert!(matches!(
            error_of("NAME: x\nDIMENSION: 3\n"),
            TsplibError::MissingField { field: "TYPE" }
        ));
        assert!(matches!(
            error_of("NAME: x\nTYPE: TSP\nDIMENSION: -3\nEDGE_WEIGHT_TYPE: EUC_2D\n"),
            TsplibError::BadValue { line: 3, .. }
        ));
        assert!(matches!(
            error_of(&format!("{HEAD}EDGE_WEIGHT_TYPE: EUC_3D\n")),
            TsplibError::Unsupported { line: 4, .. }
        ));
        assert!(matches!(
            error_of("NAME: x\nTYPE: HCP\nDIMENSION: 3\n"),
            TsplibError::Unsupported { line: 2, .. }
        ));
        assert!(matches!(
            error_of(&format!("{HEAD}EDGE_WEIGHT_TYPE: EXPLICIT\n")),
            TsplibError::MissingField {
                field: "EDGE_WEIGHT_FORMAT"
            }
        ));
        assert!(matches!(
            error_of(&format!("{HEAD}EDGE_WEIGHT_TYPE: EUC_2D\n")),
            TsplibError::MissingSection {
                section: NODE_COORD_SECTION,
                ..
            }
        ));
        assert!(matches!(
            error_of(&euc("1 0 0\n2 1 x\n3 2 2\n")),
            TsplibError::BadNumber { line: 7, .. }
        ));
        assert!(matches!(
            error_of(&euc("1 0 0\n2 1 1\n4 2 2\n")),
            TsplibError::NodeOutOfRange {
                line: 8,
                node: 4,
                ..
            }
        ));
        assert!(matches!(
            error_of(&euc("1 0 0\n1 1 1\n3 2 2\n")),
            TsplibError::DuplicateNode {
                line: 7,
                node: 1,
                ..
            }
        ));
        assert!(matches!(
            error_of(&euc("1 0 0\n2 1 1\n")),
            TsplibError::ShortSection {
                expected: 3,
                found: 2,
                ..
            }
        ));
        assert!(matches!(
            error_of(&euc("1 0 0 7\n")),
            TsplibError::UnexpectedLine { line: 6, .. }
        ));
        assert!(matches!(
            error_of(&full("0 1 2\n1 0 3\n2 3\n")),
            TsplibError::ShortSection {
                expected: 9,
                found: 8,
                ..
            }
        ));
        assert!(matches!(
            error_of(&full("0 1 2\n1 0 3\n2 3 0 4\n")),
            TsplibError::LongSection { line: 9, .. }
        ));
        assert!(matches!(
            error_of(&full("0 1 2\n1 0 inf\n2 3 0\n")),
            TsplibError::BadNumber { line: 8, .. }
        ));
        assert!(matches!(
            error_of("NAME: x\nTYPE: ATSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: UPPER_ROW\n"),
            TsplibError::Unsupported { line: 4, .. }
        ));
        assert!(matches!(
            error_of("just some text\n"),
            TsplibError::UnexpectedLine { line: 1, .. }
        ));
    }

    #[test]
    fn malformed_tours_are_errors() {
        let tour =
            |body: &str| parse_tour(&format!("TYPE: TOUR\nDIMENSION: 3\nTOUR_SECTION\n{body}"));
        assert!(matches!(
            tour("1 2 2 -1\n"),
            Err(TsplibError::DuplicateNode {
                line: 4,
                node: 2,
                ..
            })
        ));
        assert!(matches!(
            tour("1 2 9 -1\n"),
            Err(TsplibError::NodeOutOfRange { node: 9, .. })
        ));
        assert!(matches!(
            tour("1 2 -1\n"),
            Err(TsplibError::TourLength {
                found: 2,
                dimension: 3
            })
        ));
        assert!(matches!(
            tour("1 two 3 -1\n"),
            Err(TsplibError::BadNumber { .. })
        ));
        assert!(matches!(
            parse_tour("TYPE: TSP\nTOUR_SECTION\n1 -1\n"),
            Err(TsplibError::Unsupported { .. })
        ));
        assert!(matches!(
            parse_tour("TYPE: TOUR\nDIMENSION: 3\n"),
            Err(TsplibError::MissingSection { .. })
        ));
    }

    #[test]
    fn missing_file_is_an_io_error_naming_the_path() {
        let err = read_instance(Path::new("no/such/file.tsp")).unwrap_err();
        assert!(err.to_string().contains("no/such/file.tsp"), "{err}");
    }
}
