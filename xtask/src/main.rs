//! Developer tasks for the bahn workspace, run as `cargo xtask <command>`.
//!
//! * `layers`  — checks that every crate of the stack depends only on crates below it.
//! * `regress` — runs the worked-example regression suite and writes
//!   `target/regress/results.json`.
//! * `bench`   — runs the criterion benchmarks (extra arguments go to `cargo bench`), then
//!   the peer comparison scripts in `benches/peers/` (Python; skipped if unavailable).

mod layers;
mod regress;
mod regress_ocp;
mod regress_upper;

use std::process::{Command, ExitCode};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("layers") => layers::run(),
        Some("regress") => regress::run(&args[1..]),
        Some("bench") => bench(&args[1..]),
        _ => {
            eprintln!(
                "usage: cargo xtask <command>\n\n\
                 commands:\n  \
                 layers    check the crate stack (a crate may depend only on crates below it)\n  \
                 regress   run the worked-example regression suite (optional arguments: only\n            \
                           the cases whose names contain one of them, e.g. `ocp/ur5e`)\n  \
                 bench     run the criterion benchmarks (extra arguments are passed to cargo bench)"
            );
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("xtask: {message}");
            ExitCode::FAILURE
        }
    }
}

fn bench(extra: &[String]) -> Result<(), String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .args(["bench", "--package", "bahn-benches"])
        .args(extra)
        .status()
        .map_err(|e| format!("cannot run cargo bench: {e}"))?;
    if !status.success() {
        return Err(format!("cargo bench failed ({status})"));
    }
    peers();
    Ok(())
}

/// Runs the peer scripts in `benches/peers/` right after the criterion run, so that the
/// figures are measured on the same machine in the same run. A missing Python or package is
/// reported and skipped: the peers are comparisons, not dependencies.
fn peers() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../benches/peers");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return;
    };
    let mut scripts: Vec<_> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "py"))
        .collect();
    scripts.sort();
    for script in scripts {
        println!("peer: {}", script.display());
        match Command::new("python3").arg(&script).status() {
            Ok(s) if s.success() => {}
            Ok(s) => eprintln!("peer {} failed ({s})", script.display()),
            Err(e) => eprintln!(
                "peer {} skipped: cannot run python3 ({e})",
                script.display()
            ),
        }
    }
}
