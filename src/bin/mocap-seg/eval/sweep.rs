//! `eval --sweep`: the grid of option values a sweep scores, and the command lines for it.

use anyhow::{Context, Result, bail};

/// The command line without its `--sweep` (and `--loto`) options.
pub(super) fn strip_sweeps(argv: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    let mut skip = false;
    for a in argv {
        if skip {
            skip = false;
        } else if a == "--sweep" {
            skip = true;
        } else if !a.starts_with("--sweep=") && a != "--loto" {
            out.push(a.clone());
        }
    }
    out
}

/// Every combination of the sweeps' values, as (option, value) lists.
pub(super) fn sweep_grid(sweeps: &[String]) -> Result<Vec<Vec<(String, String)>>> {
    let mut grid: Vec<Vec<(String, String)>> = vec![Vec::new()];
    for s in sweeps {
        let (name, spec) = s.split_once('=').with_context(|| format!("--sweep '{s}': expected NAME=VALUES"))?;
        let name = name.trim().trim_start_matches("--").to_string();
        let values = sweep_values(spec).with_context(|| format!("--sweep '{s}'"))?;
        let mut next = Vec::with_capacity(grid.len() * values.len());
        for p in &grid {
            for v in &values {
                let mut q = p.clone();
                q.push((name.clone(), v.clone()));
                next.push(q);
            }
        }
        grid = next;
    }
    if grid.len() > 10_000 {
        bail!("--sweep: {} combinations is too many (at most 10000)", grid.len());
    }
    Ok(grid)
}

/// `START:END:STEP` (inclusive, up to 1000 values) or a comma-separated list.
fn sweep_values(spec: &str) -> Result<Vec<String>> {
    let parts: Vec<&str> = spec.split(':').collect();
    if parts.len() == 3 {
        let n: Vec<f64> = parts
            .iter()
            .map(|p| p.trim().parse::<f64>().with_context(|| format!("'{p}' is not a number")))
            .collect::<Result<_>>()?;
        let (a, b, step) = (n[0], n[1], n[2]);
        if !(step.is_finite() && step > 0.0 && a.is_finite() && b.is_finite() && b >= a) {
            bail!("expected START:END:STEP with START <= END and STEP > 0");
        }
        let count = ((b - a) / step + 1e-9).floor() as usize + 1;
        if count > 1000 {
            bail!("{count} values is too many (at most 1000)");
        }
        return Ok((0..count).map(|i| format_num(a + i as f64 * step)).collect());
    }
    let v: Vec<String> = spec.split(',').map(|x| x.trim().to_string()).filter(|x| !x.is_empty()).collect();
    if v.is_empty() {
        bail!("no values");
    }
    Ok(v)
}

fn format_num(x: f64) -> String {
    let r = (x * 1e9).round() / 1e9;
    format!("{r}")
}

/// `name=value` pairs of a grid point, space-separated.
pub(super) fn describe(point: &[(String, String)]) -> String {
    point.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" ")
}
