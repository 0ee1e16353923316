//! `routelore tsp FILE`: solve one TSPLIB instance (or one of LKH-3's TSPTW files) and
//! print the tour.

use routelore::data::tsplib::{
    read_instance, read_tsptw, TsplibError, TsplibInstance, TsptwInstance,
};
use routelore::tsp::{
    Budget, CostMatrix, DefaultSolver, SolveRequest, TimeWindows, TspError, TspSolver,
};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct TspArgs {
    /// A TSPLIB problem file (.tsp or .atsp), or a TSPTW file in LKH-3's format (.tsptw:
    /// the windows are kept, the tour starts at the depot, node 1).
    pub file: PathBuf,
    /// Wall-clock budget of the solver in milliseconds.
    #[arg(long, default_value_t = 1000)]
    pub budget_ms: u64,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// What `tsp --json` prints; `tour` is 0-based and starts at node 0.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TspReport {
    pub name: String,
    pub n: usize,
    pub cost: f64,
    pub tour: Vec<usize>,
    /// Wall time of the solve call alone (parsing excluded).
    pub ms: f64,
    pub optimal_proven: bool,
    /// TSPTW only: the tour's total lateness by LKH-3's rules (0 = feasible).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub late_s: Option<f64>,
}

/// A problem the `tsp` commands solve: a TSPLIB instance, or a TSPTW one with its windows.
#[derive(Debug, Clone)]
pub struct Problem {
    pub name: String,
    /// The file name without its extension (tables of optima may use it instead of `NAME`).
    pub stem: String,
    pub dimension: usize,
    pub costs: CostMatrix,
    pub windows: Option<TimeWindows>,
}

impl From<TsplibInstance> for Problem {
    fn from(i: TsplibInstance) -> Self {
        Problem {
            stem: i.name.clone(),
            name: i.name,
            dimension: i.dimension,
            costs: i.costs,
            windows: None,
        }
    }
}

impl From<TsptwInstance> for Problem {
    fn from(i: TsptwInstance) -> Self {
        Problem {
            stem: i.name.clone(),
            name: i.name,
            dimension: i.dimension,
            costs: i.costs,
            windows: Some(i.windows),
        }
    }
}

/// Reads a `.tsptw` file as TSPTW, anything else as TSPLIB.
pub fn read_problem(path: &std::path::Path) -> Result<Problem, TsplibError> {
    let mut problem: Problem = if path.extension().and_then(|e| e.to_str()) == Some("tsptw") {
        read_tsptw(path)?.into()
    } else {
        read_instance(path)?.into()
    };
    if let Some(stem) = path.file_stem().and_then(|s| s.to_str()) {
        problem.stem = stem.to_owned();
    }
    Ok(problem)
}

pub fn run(args: TspArgs) -> Result<(), Box<dyn std::error::Error>> {
    let instance = read_problem(&args.file)?;
    let report = solve_instance(
        &DefaultSolver::default(),
        &instance,
        args.budget_ms,
        args.seed,
    )?;
    println!("{}", render(&report, args.json)?);
    Ok(())
}

/// Solves `instance` within `budget_ms` and times the solve call.
pub fn solve_instance(
    solver: &dyn TspSolver,
    instance: &Problem,
    budget_ms: u64,
    seed: u64,
) -> Result<TspReport, TspError> {
    let start = Instant::now();
    let mut request = SolveRequest::new(&instance.costs, Budget::millis(budget_ms), seed);
    if let Some(w) = &instance.windows {
        request = request.with_windows(w);
    }
    let solution = solver.solve(&request)?;
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let late_s = instance
        .windows
        .as_ref()
        .map(|w| w.schedule(&solution.tour).total_late_s);
    Ok(TspReport {
        late_s,
        name: instance.name.clone(),
        n: instance.dimension,
        cost: solution.cost,
        tour: solution.tour,
        ms,
        optimal_proven: solution.stats.proven_optimal,
    })
}

fn render(report: &TspReport, json: bool) -> Result<String, serde_json::Error> {
    if json {
        return serde_json::to_string(report);
    }
    let tour: Vec<String> = report.tour.iter().map(usize::to_string).collect();
    let late = report
        .late_s
        .map_or(String::new(), |l| format!(", late = {l} s"));
    Ok(format!(
        "{}: n = {}, cost = {}{late}, {:.1} ms, optimal proven: {}\ntour: {}",
        report.name,
        report.n,
        report.cost,
        report.ms,
        report.optimal_proven,
        tour.join(" ")
    ))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use routelore::data::tsplib::parse_instance;
    use routelore::tsp::{is_valid_tour, HeldKarp};

    /// A 5-node ATSP whose only optimal tour is 0 -> 2 -> 4 -> 1 -> 3 -> 0 (cost 5).
    pub(crate) const ATSP5: &str = "NAME: five\nTYPE: ATSP\nDIMENSION: 5
EDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: FULL_MATRIX\nEDGE_WEIGHT_SECTION
0 9 1 9 9\n9 0 9 1 9\n9 9 0 9 1\n1 9 9 0 9\n9 1 9 9 0\nEOF\n";

    #[test]
    fn json_report_has_the_documented_fields_and_the_optimal_tour() {
        let instance = parse_instance(ATSP5).unwrap().into();
        let report = solve_instance(&HeldKarp, &instance, 10, 0).unwrap();
        let json: serde_json::Value =
            serde_json::from_str(&render(&report, true).unwrap()).unwrap();
        let keys: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        let mut sorted = keys.clone();
        sorted.sort();
        assert_eq!(
            sorted,
            ["cost", "ms", "n", "name", "optimal_proven", "tour"]
        );
        assert_eq!(json["name"], "five");
        assert_eq!(json["n"], 5);
        assert_eq!(json["cost"], 5.0);
        assert_eq!(json["tour"], serde_json::json!([0, 2, 4, 1, 3]));
        assert_eq!(json["optimal_proven"], true);
    }

    #[test]
    fn default_solver_returns_a_tour_starting_at_zero() {
        let instance = parse_instance(ATSP5).unwrap().into();
        let report = solve_instance(&DefaultSolver::default(), &instance, 50, 1).unwrap();
        assert!(is_valid_tour(&report.tour, 5));
        assert_eq!(report.cost, 5.0);
        assert!(render(&report, false)
            .unwrap()
            .starts_with("five: n = 5, cost = 5"));
    }

    #[test]
    fn a_tsptw_file_is_solved_with_its_windows_and_reports_its_lateness() {
        let path = crate::testdata::shared("data/tsptw/dumas/n20w20.001.tsptw");
        let instance = read_problem(&path).unwrap();
        let report = solve_instance(&DefaultSolver::default(), &instance, 100, 0).unwrap();
        assert_eq!(report.tour[0], 0);
        assert_eq!(report.late_s, Some(0.0));
        let json: serde_json::Value =
            serde_json::from_str(&render(&report, true).unwrap()).unwrap();
        assert_eq!(json["late_s"], 0.0);
        // The best known tour costs 378 (LKH-3); nothing feasible is cheaper.
        assert!(report.cost >= 378.0, "{}", report.cost);
    }
}
