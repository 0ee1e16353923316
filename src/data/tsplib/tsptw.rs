//! LKH-3's TSPTW files (`TYPE : TSPTW`): an explicit full matrix, a `TIME_WINDOW_SECTION`
//! (`node earliest latest`, the depot included) and an optional `SERVICE_TIME_SECTION`
//! (`node seconds`), depot in `DEPOT_SECTION` (node 1 in every file read here).
//!
//! LKH-3's rules (`../shared/data/tsptw/SOURCES.md`): the objective is the sum of the
//! arcs' distances; the vehicle leaves the depot at 0, waits at a node reached before its
//! window opens, is late at one reached after it closes, and must be back at the depot by
//! the depot's latest time. The distances double as travel times.

use super::{
    explicit_matrix, first_word, node_index, number, read_text, unsupported, EdgeWeightFormat,
    RawFile, TsplibError,
};
use crate::tsp::{CostMatrix, TimeWindows};
use std::path::Path;

pub(super) const TIME_WINDOW_SECTION: &str = "TIME_WINDOW_SECTION";
pub(super) const SERVICE_TIME_SECTION: &str = "SERVICE_TIME_SECTION";

/// A parsed TSPTW instance, nodes 0-based (the depot is node 0).
#[derive(Debug, Clone, PartialEq)]
pub struct TsptwInstance {
    pub name: String,
    pub dimension: usize,
    pub costs: CostMatrix,
    pub windows: TimeWindows,
}

pub fn read_tsptw(path: &Path) -> Result<TsptwInstance, TsplibError> {
    parse_tsptw(&read_text(path)?)
}

pub fn parse_tsptw(text: &str) -> Result<TsptwInstance, TsplibError> {
    let file = RawFile::parse(text)?;
    let header = &file.header;
    match header.get("TYPE") {
        None => return Err(TsplibError::MissingField { field: "TYPE" }),
        Some((line, value)) if first_word(value) != "TSPTW" => {
            return Err(unsupported(*line, "TYPE", value))
        }
        Some(_) => {}
    }
    let n = file.required_dimension()?;
    if let Some((line, value)) = header.get("EDGE_WEIGHT_FORMAT") {
        if first_word(value) != "FULL_MATRIX" {
            return Err(unsupported(*line, "EDGE_WEIGHT_FORMAT", value));
        }
    }
    let costs = explicit_matrix(file.edge_weight_lines()?, n, EdgeWeightFormat::FullMatrix)?;
    let windows = per_node(&file, TIME_WINDOW_SECTION, n, 2)?;
    let service = match file.section(SERVICE_TIME_SECTION) {
        Some(_) => per_node(&file, SERVICE_TIME_SECTION, n, 1)?,
        None => vec![Some(vec![0.0]); n],
    };
    let mut spec = Vec::with_capacity(n);
    for (v, window) in windows.iter().enumerate() {
        spec.push(window.as_ref().map(|w| (w[0], w[1])));
        if v == 0 {
            // The depot's window is [0, L]: departure at 0, back by L.
            spec[0] = None;
        }
    }
    let return_by = windows[0].as_ref().map(|w| w[1]);
    let service: Vec<f64> = service
        .iter()
        .map(|s| s.as_ref().map_or(0.0, |s| s[0]))
        .collect();
    let windows = TimeWindows::new(costs.clone(), service, spec, return_by)?;
    Ok(TsptwInstance {
        name: file.name(),
        dimension: n,
        costs,
        windows,
    })
}

/// `node v1 .. vk` lines of a section: the values per 0-based node (none if not listed).
fn per_node(
    file: &RawFile<'_>,
    section: &'static str,
    n: usize,
    values: usize,
) -> Result<Vec<Option<Vec<f64>>>, TsplibError> {
    let lines = file.section(section).ok_or(TsplibError::MissingSection {
        section,
        edge_weight_type: "TSPTW",
    })?;
    let mut out: Vec<Option<Vec<f64>>> = vec![None; n];
    for &(line, text) in lines {
        let tokens: Vec<&str> = text.split_whitespace().collect();
        if tokens.len() != values + 1 {
            return Err(TsplibError::UnexpectedLine {
                line,
                text: text.to_string(),
            });
        }
        let v = node_index(line, section, tokens[0], n)?;
        if out[v].is_some() {
            return Err(TsplibError::DuplicateNode {
                line,
                section,
                node: v as i64 + 1,
            });
        }
        let parsed: Result<Vec<f64>, _> = tokens[1..]
            .iter()
            .map(|t| number(line, section, t))
            .collect();
        out[v] = Some(parsed?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "NAME : tiny\nTYPE : TSPTW\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EXPLICIT
EDGE_WEIGHT_FORMAT : FULL_MATRIX\nEDGE_WEIGHT_SECTION\n0 5 9\n5 0 4\n9 4 0
TIME_WINDOW_SECTION\n1 0 100\n2 10 20\n3 0 15\nDEPOT_SECTION\n1\n-1\nEOF\n";

    #[test]
    fn reads_the_matrix_the_windows_and_the_return_deadline() {
        let inst = parse_tsptw(SMALL).unwrap();
        assert_eq!((inst.name.as_str(), inst.dimension), ("tiny", 3));
        assert_eq!(inst.costs.cost(0, 2), 9.0);
        // 0 -> 1 (arrive 5, wait to 10) -> 2 (arrive 14) -> back at 23.
        let s = inst.windows.schedule(&[0, 1, 2]);
        assert_eq!(
            (s.visits[1].wait_s, s.visits[2].arrival_s, s.duration_s),
            (5.0, 14.0, 23.0)
        );
        assert_eq!(s.total_late_s, 0.0);
        // 0 -> 2 (arrive 9) -> 1 (arrive 13, inside 10..20) -> back at 18.
        let s = inst.windows.schedule(&[0, 2, 1]);
        assert_eq!(s.total_late_s, 0.0);
        assert_eq!(s.duration_s, 18.0);
    }

    #[test]
    fn refuses_other_types_and_missing_windows() {
        assert!(parse_tsptw(&SMALL.replace("TSPTW", "TSP")).is_err());
        let cut = SMALL.replace("TIME_WINDOW_SECTION\n1 0 100\n2 10 20\n3 0 15\n", "");
        assert!(matches!(
            parse_tsptw(&cut),
            Err(TsplibError::MissingSection { .. })
        ));
        let twice = SMALL.replace("3 0 15", "2 0 15");
        assert!(matches!(
            parse_tsptw(&twice),
            Err(TsplibError::DuplicateNode { .. })
        ));
    }

    #[test]
    fn the_shared_instances_parse_and_their_best_known_tours_are_on_time() {
        let dir = crate::testdata::shared("data/tsptw/dumas");
        for name in ["n20w20.001", "n200w40.002"] {
            let inst = read_tsptw(&dir.join(format!("{name}.tsptw"))).unwrap();
            let tour = super::super::read_tour(&dir.join(format!("{name}.tour"))).unwrap();
            let s = inst.windows.schedule(&tour.tour);
            assert_eq!(s.total_late_s, 0.0, "{name}");
            assert_eq!(inst.dimension, tour.tour.len());
        }
    }
}
