//! `routelore tsp-bench DIR`: every TSPLIB instance in DIR at each budget, one thread,
//! as Markdown tables (paste-ready for a record in docs/research/) or JSON lines.

use super::tsp::{read_problem, solve_instance, Problem};
use routelore::data::tsplib::parse_optima;
use routelore::tsp::{DefaultSolver, TspSolver};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct TspBenchArgs {
    /// A directory of TSPLIB problem files (*.tsp, *.atsp) or TSPTW files (*.tsptw, solved
    /// with their windows); other files are ignored.
    pub dir: PathBuf,
    /// Comma-separated wall-clock budgets in milliseconds.
    #[arg(long, value_delimiter = ',', default_value = "10,100,1000")]
    pub budget_ms: Vec<u64>,
    /// Optima table (TSV with `name` and `optimal_tour_length` or `best_known_cost` columns,
    /// or `name<TAB>cost`). Defaults to DIR/optima.tsv, DIR/../optima.tsv, DIR/bks.tsv or
    /// DIR/../bks.tsv, the first that exists.
    #[arg(long)]
    pub optima: Option<PathBuf>,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print one JSON object per instance and budget instead of Markdown.
    #[arg(long)]
    pub json: bool,
}

/// One instance solved at one budget.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchRow {
    pub instance: String,
    pub n: usize,
    pub budget_ms: u64,
    pub optimum: Option<f64>,
    pub cost: f64,
    /// `100 * (cost - optimum) / optimum`, when the optimum is known.
    pub gap_pct: Option<f64>,
    pub ms: f64,
    pub optimal_proven: bool,
    /// TSPTW only: total lateness of the tour (0 = feasible).
    pub late_s: Option<f64>,
}

pub fn run(args: TspBenchArgs) -> Result<(), Box<dyn std::error::Error>> {
    let instances = read_dir(&args.dir)?;
    let optima_path = args.optima.clone().or_else(|| default_optima(&args.dir));
    let optima = match &optima_path {
        Some(path) => parse_optima(&std::fs::read_to_string(path)?)?,
        None => BTreeMap::new(),
    };
    let solver = DefaultSolver::default();
    let rows = bench(&solver, &instances, &args.budget_ms, args.seed, &optima)?;
    if args.json {
        for row in &rows {
            println!("{}", serde_json::to_string(row)?);
        }
    } else {
        let optima_name = optima_path.map_or("none".into(), |p| p.display().to_string());
        let title = format!(
            "`{}`, seed {}, optima from `{optima_name}`",
            args.dir.display(),
            args.seed
        );
        print!("{}", markdown(&title, &rows));
    }
    Ok(())
}

fn default_optima(dir: &Path) -> Option<PathBuf> {
    ["optima.tsv", "../optima.tsv", "bks.tsv", "../bks.tsv"]
        .map(|name| dir.join(name))
        .into_iter()
        .find(|p| p.is_file())
}

/// Every `.tsp` / `.atsp` / `.tsptw` file in `dir`, sorted by file name.
pub fn read_dir(dir: &Path) -> Result<Vec<Problem>, Box<dyn std::error::Error>> {
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        let ext = path.extension().and_then(|e| e.to_str());
        if matches!(ext, Some("tsp" | "atsp" | "tsptw")) {
            paths.push(path);
        }
    }
    paths.sort();
    paths
        .iter()
        .map(|p| read_problem(p).map_err(|e| format!("{}: {e}", p.display()).into()))
        .collect()
}

/// Solves every instance at every budget, one after the other on this thread.
pub fn bench(
    solver: &dyn TspSolver,
    instances: &[Problem],
    budgets_ms: &[u64],
    seed: u64,
    optima: &BTreeMap<String, f64>,
) -> Result<Vec<BenchRow>, Box<dyn std::error::Error>> {
    let mut rows = Vec::new();
    for &budget_ms in budgets_ms {
        for instance in instances {
            let report = solve_instance(solver, instance, budget_ms, seed)
                .map_err(|e| format!("{}: {e}", instance.name))?;
            // A file's NAME may differ from its file name (n40w20.001.tsptw says
            // `n40w20.001.txt`); the table may use either.
            let optimum = optima
                .get(&instance.name)
                .or_else(|| optima.get(&instance.stem))
                .copied();
            rows.push(BenchRow {
                instance: instance.name.clone(),
                n: instance.dimension,
                budget_ms,
                optimum,
                cost: report.cost,
                gap_pct: optimum.map(|o| 100.0 * (report.cost - o) / o),
                ms: report.ms,
                optimal_proven: report.optimal_proven,
                late_s: report.late_s,
            });
        }
    }
    Ok(rows)
}

/// Per budget: one table of instances, then one summary table over all budgets.
pub fn markdown(title: &str, rows: &[BenchRow]) -> String {
    let mut budgets: Vec<u64> = rows.iter().map(|r| r.budget_ms).collect();
    budgets.dedup();
    let mut out = format!("tsp-bench: {title}\n");
    for &budget in &budgets {
        let _ = writeln!(out, "\n#### Budget {budget} ms\n");
        out.push_str("| instance | n | optimum | cost | gap % | ms | late s |\n");
        out.push_str("| --- | ---: | ---: | ---: | ---: | ---: | ---: |\n");
        for r in rows.iter().filter(|r| r.budget_ms == budget) {
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} | {} | {:.1} | {} |",
                r.instance,
                r.n,
                r.optimum.map_or("-".into(), |o| o.to_string()),
                r.cost,
                r.gap_pct.map_or("-".into(), |g| format!("{g:.2}")),
                r.ms,
                r.late_s.map_or("-".into(), |l| l.to_string()),
            );
        }
    }
    out.push_str("\n#### Summary\n\n");
    out.push_str(
        "| budget ms | instances | mean gap % | max gap % | at optimum | mean ms | feasible |\n",
    );
    out.push_str("| ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
    for &budget in &budgets {
        out.push_str(&summary_line(budget, rows));
    }
    out
}

fn summary_line(budget: u64, rows: &[BenchRow]) -> String {
    let of_budget: Vec<&BenchRow> = rows.iter().filter(|r| r.budget_ms == budget).collect();
    let gaps: Vec<f64> = of_budget.iter().filter_map(|r| r.gap_pct).collect();
    let at_optimum = gaps.iter().filter(|&&g| g <= 1e-9).count();
    let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len().max(1) as f64;
    let ms: Vec<f64> = of_budget.iter().map(|r| r.ms).collect();
    let (mean_gap, max_gap) = if gaps.is_empty() {
        ("-".to_string(), "-".to_string())
    } else {
        let max = gaps.iter().copied().fold(f64::MIN, f64::max);
        (format!("{:.2}", mean(&gaps)), format!("{max:.2}"))
    };
    let timed: Vec<f64> = of_budget.iter().filter_map(|r| r.late_s).collect();
    let feasible = match timed.len() {
        0 => "-".to_string(),
        k => format!("{}/{k}", timed.iter().filter(|&&l| l <= 0.0).count()),
    };
    format!(
        "| {budget} | {} | {mean_gap} | {max_gap} | {at_optimum}/{} | {:.1} | {feasible} |\n",
        of_budget.len(),
        gaps.len(),
        mean(&ms)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::tsp::tests::ATSP5;
    use routelore::data::tsplib::parse_instance;
    use routelore::tsp::HeldKarp;

    const TSP4: &str = "NAME: square\nTYPE: TSP\nDIMENSION: 4\nEDGE_WEIGHT_TYPE: EUC_2D
NODE_COORD_SECTION\n1 0 0\n2 0 10\n3 10 10\n4 10 0\nEOF\n";

    #[test]
    fn reads_only_problem_files_sorted_by_name() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("b.tsp"), TSP4).unwrap();
        std::fs::write(dir.path().join("a.atsp"), ATSP5).unwrap();
        std::fs::write(dir.path().join("b.opt.tour"), "TOUR_SECTION\n1 2 3 4 -1\n").unwrap();
        let names: Vec<String> = read_dir(dir.path())
            .unwrap()
            .into_iter()
            .map(|i| i.name)
            .collect();
        assert_eq!(names, ["five", "square"]);
        assert_eq!(default_optima(dir.path()), None);
    }

    #[test]
    fn malformed_file_in_dir_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("bad.tsp"), "TYPE: TSP\n").unwrap();
        let err = read_dir(dir.path()).unwrap_err().to_string();
        assert!(
            err.contains("bad.tsp") && err.contains("DIMENSION"),
            "{err}"
        );
    }

    #[test]
    fn table_has_a_row_per_instance_and_budget_and_a_summary() {
        let instances = [
            parse_instance(ATSP5).unwrap().into(),
            parse_instance(TSP4).unwrap().into(),
        ];
        // The optimum of `five` is 5; claim 4 to see a non-zero gap (25 %).
        let optima = BTreeMap::from([("five".to_string(), 4.0)]);
        let rows = bench(&HeldKarp, &instances, &[10, 100], 0, &optima).unwrap();
        assert_eq!(rows.len(), 4);
        assert_eq!(rows[0].gap_pct, Some(25.0));
        assert_eq!((rows[1].cost, rows[1].gap_pct), (40.0, None));
        let table = markdown("test", &rows);
        assert!(table.contains("#### Budget 10 ms"));
        assert!(table.contains("#### Budget 100 ms"));
        assert!(table.contains("| five | 5 | 4 | 5 | 25.00 |"));
        assert!(table.contains("| square | 4 | - | 40 | - |"));
        assert!(
            table.contains("| 100 | 2 | 25.00 | 25.00 | 0/1 |"),
            "{table}"
        );
    }
}
