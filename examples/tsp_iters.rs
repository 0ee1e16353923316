//! Deterministic ILS benchmark: each instance at a fixed kick budget and several seeds,
//! with the thread's CPU time (from /proc, so machine load does not inflate it).
//!
//! `cargo run --release --example tsp_iters -- ITERS SEEDS FILE...`
//! e.g. `... -- 20000 0,1,2 ../shared/data/tsplib/atsp/ftv170.atsp`

use routelore::data::tsplib::{parse_optima, read_instance};
use routelore::tsp::{Budget, DefaultSolver, SolveRequest, TspSolver};
use std::path::Path;

/// CPU time of this thread in ns (Linux schedstat), 0 elsewhere.
fn cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let iters: u64 = args.first().ok_or("ITERS")?.parse()?;
    let seeds: Vec<u64> = args
        .get(1)
        .ok_or("SEEDS")?
        .split(',')
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    let optima = parse_optima(&std::fs::read_to_string(
        "../shared/data/tsplib/optima.tsv",
    )?)?;
    let mut solver = DefaultSolver::default();
    // Tuning experiments: override IlsConfig knobs from the environment.
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    let cfg = &mut solver.ils.config;
    if let Some(v) = env("ACCEPT_MARGIN") {
        cfg.accept_margin = v;
    }
    if let Some(v) = env("KICK_MAX") {
        cfg.kick_max_segment = v as usize;
    }
    if let Some(v) = env("LONG_EVERY") {
        cfg.long_kick_every = v as u64;
    }
    if let Some(v) = env("STALL") {
        cfg.stall_kicks = v as u64;
    }
    if let Some(v) = env("LK_DEPTH") {
        cfg.moves.lk_depth = v as usize;
    }
    if let Some(v) = env("TWO_OPT") {
        cfg.moves.two_opt = v != 0.0;
    }
    if let Some(v) = env("NEIGHBORS") {
        cfg.neighbors = v as usize;
    }
    let (mut sum_gap, mut max_gap, mut count, mut sum_cpu) = (0.0, 0.0f64, 0, 0.0);
    for file in &args[2..] {
        let inst = read_instance(Path::new(file))?;
        let opt = optima.get(&inst.name).copied().unwrap_or(f64::NAN);
        let mut line = format!("{:>8} n={:>3}", inst.name, inst.dimension);
        for &seed in &seeds {
            let t0 = cpu_ns();
            let sol = solver.solve(&SolveRequest::new(
                &inst.costs,
                Budget::iterations(iters),
                seed,
            ))?;
            let cpu_ms = (cpu_ns() - t0) as f64 / 1e6;
            let gap = 100.0 * (sol.cost - opt) / opt;
            sum_gap += gap;
            max_gap = max_gap.max(gap);
            sum_cpu += cpu_ms;
            count += 1;
            line += &format!("  s{seed}: {gap:5.2}% {cpu_ms:6.1}ms");
        }
        println!("{line}");
    }
    println!(
        "mean {:.3}%  max {:.2}%  mean cpu {:.1} ms  ({count} runs, {iters} kicks)",
        sum_gap / count as f64,
        max_gap,
        sum_cpu / count as f64
    );
    Ok(())
}
