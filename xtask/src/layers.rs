//! `cargo xtask layers`: the crate stack check.
//!
//! Reads `cargo metadata` and fails, naming the edge, when a crate of the stack
//! depends (normally, at build time or as a dev-dependency) on a workspace crate
//! that is not strictly below it. Workspace packages outside the stack (this
//! xtask, the benchmark package) may depend on anything, but no stack crate may
//! depend on them; an unknown package under `crates/` is an error too, so a new
//! crate has to be placed in the stack explicitly.

use serde_json::Value;
use std::process::Command;

/// The stack, bottom to top.
pub const STACK: [&str; 6] = [
    "bahn-bspline",
    "bahn-nlp",
    "bahn-kinematics",
    "bahn-dynamics",
    "bahn-ocp",
    "bahn",
];

/// Workspace packages that are tools, not layers.
const TOOLS: [&str; 2] = ["xtask", "bahn-benches"];

pub fn run() -> Result<(), String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let output = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--no-deps"])
        .output()
        .map_err(|e| format!("cannot run cargo metadata: {e}"))?;
    if !output.status.success() {
        return Err(format!(
            "cargo metadata failed: {}",
            String::from_utf8_lossy(&output.stderr)
        ));
    }
    let metadata: Value = serde_json::from_slice(&output.stdout)
        .map_err(|e| format!("cargo metadata printed invalid JSON: {e}"))?;
    let violations = check(&metadata)?;
    if violations.is_empty() {
        println!(
            "layers: ok ({} crates of the stack checked)",
            count_stack(&metadata)
        );
        Ok(())
    } else {
        for v in &violations {
            eprintln!("layers: {v}");
        }
        Err(format!("{} layering violation(s)", violations.len()))
    }
}

fn count_stack(metadata: &Value) -> usize {
    packages(metadata)
        .iter()
        .filter(|p| STACK.contains(&p.0.as_str()))
        .count()
}

/// (name, dependencies as (name, kind)) of every workspace package.
fn packages(metadata: &Value) -> Vec<(String, Vec<(String, String)>)> {
    let Some(list) = metadata["packages"].as_array() else {
        return Vec::new();
    };
    list.iter()
        .map(|p| {
            let name = p["name"].as_str().unwrap_or_default().to_string();
            let deps = p["dependencies"]
                .as_array()
                .map(|d| {
                    d.iter()
                        .map(|dep| {
                            let dep_name = dep["name"].as_str().unwrap_or_default().to_string();
                            let kind = dep["kind"].as_str().unwrap_or("normal").to_string();
                            (dep_name, kind)
                        })
                        .collect()
                })
                .unwrap_or_default();
            (name, deps)
        })
        .collect()
}

/// Returns one message per violating edge.
pub fn check(metadata: &Value) -> Result<Vec<String>, String> {
    let pkgs = packages(metadata);
    if pkgs.is_empty() {
        return Err("cargo metadata lists no packages".into());
    }
    let members: Vec<&str> = pkgs.iter().map(|p| p.0.as_str()).collect();
    let mut violations = Vec::new();
    for (name, deps) in &pkgs {
        if TOOLS.contains(&name.as_str()) {
            continue;
        }
        let Some(level) = STACK.iter().position(|s| s == name) else {
            violations.push(format!(
                "workspace crate `{name}` is not part of the stack; add it to xtask/src/layers.rs"
            ));
            continue;
        };
        for (dep, kind) in deps {
            if !members.contains(&dep.as_str()) {
                continue;
            }
            match STACK.iter().position(|s| s == dep) {
                Some(dep_level) if dep_level < level => {}
                Some(_) => violations.push(format!(
                    "`{name}` (layer {}) depends on `{dep}` (layer {}) as a {kind} dependency; \
                     a crate may depend only on crates below it",
                    level + 1,
                    STACK.iter().position(|s| s == dep).map_or(0, |l| l + 1)
                )),
                None => violations.push(format!(
                    "`{name}` depends on the workspace tool `{dep}` ({kind}); stack crates may not"
                )),
            }
        }
    }
    Ok(violations)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta(pkgs: &[(&str, &[&str])]) -> Value {
        let packages: Vec<Value> = pkgs
            .iter()
            .map(|(name, deps)| {
                let deps: Vec<Value> = deps
                    .iter()
                    .map(|d| serde_json::json!({"name": d, "kind": null}))
                    .collect();
                serde_json::json!({"name": name, "dependencies": deps})
            })
            .collect();
        serde_json::json!({ "packages": packages })
    }

    #[test]
    fn downward_edges_pass() {
        let m = meta(&[
            ("bahn-bspline", &["faer"]),
            ("bahn-nlp", &["bahn-bspline", "faer"]),
            ("xtask", &["bahn-nlp"]),
        ]);
        assert!(check(&m).unwrap().is_empty());
    }

    #[test]
    fn upward_edge_is_named() {
        let m = meta(&[("bahn-bspline", &["bahn-nlp"]), ("bahn-nlp", &[])]);
        let v = check(&m).unwrap();
        assert_eq!(v.len(), 1);
        assert!(
            v[0].contains("`bahn-bspline`") && v[0].contains("`bahn-nlp`"),
            "{v:?}"
        );
    }

    #[test]
    fn unknown_crate_and_tool_dependency_fail() {
        let m = meta(&[
            ("bahn-extra", &[]),
            ("bahn-nlp", &["xtask"]),
            ("xtask", &[]),
        ]);
        let v = check(&m).unwrap();
        assert_eq!(v.len(), 2, "{v:?}");
    }
}
