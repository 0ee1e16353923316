//! The parallel `routelore synth` command writes exactly what the sequential library
//! writer does for the same configuration (several render batches, so batch joins count).

use crate::routelore_command;
use routelore::data::synth::{write_dataset, SynthConfig, FILE_NAMES};

#[test]
fn parallel_cli_output_equals_the_sequential_writer() {
    let (cli_dir, lib_dir) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let status = routelore_command()
        .args([
            "synth",
            "--stations",
            "2",
            "--routes-per-station",
            "70",
            "--seed",
            "9",
        ])
        .args(["--mean-stops", "35", "--out"])
        .arg(cli_dir.path())
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let config = SynthConfig {
        stations: 2,
        routes_per_station: 70,
        seed: 9,
        mean_stops: 35.0,
        ..SynthConfig::default()
    };
    write_dataset(&config, lib_dir.path()).unwrap();
    for name in FILE_NAMES {
        let cli = std::fs::read(cli_dir.path().join(name)).unwrap();
        let lib = std::fs::read(lib_dir.path().join(name)).unwrap();
        assert!(cli == lib, "{name} differs");
    }
}
