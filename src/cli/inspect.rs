//! `routelore inspect`: what a data set holds and what is wrong with it, or the
//! travel-times parse-speed benchmark.

use routelore::data::dataset::{load_dataset, DataIssue, Dataset, LoadOptions};
use routelore::data::input::open_path;
use routelore::data::travel::TravelTimesReader;
use routelore::domain::{HistoricalRoute, Quality};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct InspectArgs {
    /// A model-build directory (route_data.json, actual_sequences.json, and optionally
    /// travel_times.json, package_data.json; each plain or .gz).
    #[arg(long, conflicts_with = "travel_times")]
    pub data: Option<PathBuf>,
    /// Only these station codes, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub stations: Vec<String>,
    /// Skip travel_times.json.
    #[arg(long)]
    pub no_travel_times: bool,
    /// Print JSON instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Issues listed per kind in the text output (all with --json).
    #[arg(long, default_value_t = 10)]
    pub max_issues: usize,
    /// Stream this travel_times.json (plain or .gz) and report its size and parse speed.
    #[arg(long)]
    pub travel_times: Option<PathBuf>,
    /// With --travel-times: time the parse and report MB/s and peak memory.
    #[arg(long, requires = "travel_times")]
    pub bench: bool,
    /// With --travel-times: keep every parsed matrix in memory (peak RSS of a full load).
    #[arg(long, requires = "travel_times")]
    pub keep: bool,
}

pub fn run(args: InspectArgs) -> Result<(), Box<dyn std::error::Error>> {
    if let Some(path) = &args.travel_times {
        return bench_travel_times(path, args.keep, args.json);
    }
    let Some(dir) = &args.data else {
        return Err("give --data DIR or --travel-times FILE".into());
    };
    let options = LoadOptions {
        stations: (!args.stations.is_empty()).then(|| args.stations.clone()),
        travel_times: !args.no_travel_times,
        package_data: true,
    };
    let started = Instant::now();
    let dataset = load_dataset(dir, &options)?;
    let seconds = started.elapsed().as_secs_f64();
    let counts = station_counts(&dataset);
    if args.json {
        let out = serde_json::json!({
            "seconds": seconds,
            "stations": counts,
            "issues": dataset.issues,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print_counts(&counts);
        print_issues(&dataset.issues, args.max_issues);
        println!("loaded in {seconds:.2} s");
    }
    Ok(())
}

#[derive(Default, serde::Serialize)]
struct StationCounts {
    routes: usize,
    with_travel_times: usize,
    /// Routes with a service time or time window on some stop (i.e. from package data).
    with_packages: usize,
    labels: BTreeMap<&'static str, usize>,
}

fn station_counts(dataset: &Dataset) -> BTreeMap<String, StationCounts> {
    let mut out: BTreeMap<String, StationCounts> = BTreeMap::new();
    for route in &dataset.routes {
        let counts = out
            .entry(route.instance().station().code().to_owned())
            .or_default();
        counts.routes += 1;
        counts.with_travel_times += usize::from(route.instance().travel().is_some());
        counts.with_packages += usize::from(has_packages(route));
        *counts
            .labels
            .entry(route.label().map_or("none", Quality::as_str))
            .or_default() += 1;
    }
    out
}

fn has_packages(route: &HistoricalRoute) -> bool {
    route
        .instance()
        .stops()
        .iter()
        .any(|s| s.service_time_s().is_some() || s.time_window().is_some())
}

fn print_counts(counts: &BTreeMap<String, StationCounts>) {
    println!(
        "{:<8} {:>7} {:>8} {:>9} {:>6} {:>7} {:>5} {:>5}",
        "station", "routes", "travel", "packages", "High", "Medium", "Low", "none"
    );
    let mut total = StationCounts::default();
    for (station, c) in counts {
        print_count_row(station, c);
        total.routes += c.routes;
        total.with_travel_times += c.with_travel_times;
        total.with_packages += c.with_packages;
        for (label, n) in &c.labels {
            *total.labels.entry(label).or_default() += n;
        }
    }
    print_count_row("total", &total);
}

fn print_count_row(station: &str, c: &StationCounts) {
    let label = |l: &str| c.labels.get(l).copied().unwrap_or(0);
    println!(
        "{:<8} {:>7} {:>8} {:>9} {:>6} {:>7} {:>5} {:>5}",
        station,
        c.routes,
        c.with_travel_times,
        c.with_packages,
        label("High"),
        label("Medium"),
        label("Low"),
        label("none")
    );
}

/// Issues grouped by file and kind, at most `max` listed per group.
fn print_issues(issues: &[DataIssue], max: usize) {
    println!("\n{} issues", issues.len());
    let mut groups: BTreeMap<(&str, String), Vec<&DataIssue>> = BTreeMap::new();
    for issue in issues {
        let kind = serde_json::to_value(&issue.problem)
            .ok()
            .and_then(|v| v.get("kind").and_then(|k| k.as_str()).map(str::to_owned))
            .unwrap_or_default();
        groups
            .entry((issue.file.file_name(), kind))
            .or_default()
            .push(issue);
    }
    for ((file, kind), group) in groups {
        println!("  {file} {kind}: {}", group.len());
        for issue in group.iter().take(max) {
            println!("    {issue}");
        }
        if group.len() > max {
            println!("    ... and {} more", group.len() - max);
        }
    }
}

fn bench_travel_times(
    path: &std::path::Path,
    keep: bool,
    json: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let file_bytes = std::fs::metadata(path)?.len();
    let started = Instant::now();
    let mut reader = TravelTimesReader::new(open_path(path)?, path.display().to_string());
    let (mut routes, mut entries) = (0usize, 0usize);
    let mut kept = Vec::new();
    while reader.next_route_id()?.is_some() {
        let matrix = reader.read_route()?;
        routes += 1;
        entries += matrix.times.len();
        if keep {
            kept.push(matrix.times);
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    let bytes = reader.bytes_read();
    let mb_per_s = bytes as f64 / 1e6 / seconds;
    let peak_rss_kib = peak_rss_kib();
    if json {
        let out = serde_json::json!({
            "file_bytes": file_bytes, "json_bytes": bytes, "routes": routes,
            "entries": entries, "seconds": seconds, "mb_per_s": mb_per_s,
            "peak_rss_kib": peak_rss_kib, "kept_matrices": keep,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!("file       {file_bytes} bytes");
        println!("json       {bytes} bytes (uncompressed)");
        println!("routes     {routes}");
        println!("entries    {entries}");
        println!("seconds    {seconds:.3}");
        println!("MB/s       {mb_per_s:.1}");
        match peak_rss_kib {
            Some(kib) => println!("peak RSS   {:.1} MiB", kib as f64 / 1024.0),
            None => println!("peak RSS   unknown (no /proc/self/status)"),
        }
    }
    drop(kept);
    Ok(())
}

/// VmHWM (peak resident set) of this process, from Linux's /proc.
fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}
