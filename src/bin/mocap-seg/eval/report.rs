//! `eval`'s report: the table of scores per take and their mean, and its JSON.

use super::TakeScore;
use bevy_mocap_seg::eval::{self, MeanScores};
use serde_json::json;
use std::fmt::Write as _;

/// Mean kind agreement over the takes that have it (`null` when none has).
pub(super) fn kinds_mean(takes: &[TakeScore]) -> serde_json::Value {
    let k: Vec<&eval::kinds::KindScores> = takes.iter().filter_map(|t| t.kinds.as_ref()).collect();
    if k.is_empty() {
        return serde_json::Value::Null;
    }
    let mean = |v: Vec<f64>| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    json!({
        "takes": k.len(),
        "ari_true_boundaries": mean(k.iter().map(|k| k.ari_true_boundaries).collect()),
        "ari_own_boundaries": mean(k.iter().filter_map(|k| k.ari_own_boundaries).collect()),
        "nmi_true_boundaries": mean(k.iter().map(|k| k.nmi_true_boundaries).collect()),
        "nmi_own_boundaries": mean(k.iter().filter_map(|k| k.nmi_own_boundaries).collect()),
    })
}

pub(super) fn take_json(t: &TakeScore) -> serde_json::Value {
    json!({ "take": t.take, "input": t.input.display().to_string(), "window_seconds": t.window, "scores": t.scores,
            "kinds": t.kinds })
}

pub(super) fn mean_header(tolerances: &[f64]) -> String {
    let mut s = String::new();
    for t in tolerances {
        let _ = write!(s, "{:>7} {:>7} {:>7}  ", format!("P@{t}"), format!("R@{t}"), format!("F1@{t}"));
    }
    let _ = write!(s, "{:>8} {:>6} {:>6}", "covering", "#pred", "#true");
    s
}

pub(super) fn mean_cells(m: &MeanScores) -> String {
    let mut s = String::new();
    for x in &m.matches {
        let _ = write!(s, "{:>7.3} {:>7.3} {:>7.3}  ", x.precision, x.recall, x.f1);
    }
    let _ = write!(s, "{:>8.3} {:>6.1} {:>6.1}", m.covering, m.predicted_per_take, m.truth_per_take);
    s
}

pub(super) fn table(takes: &[TakeScore], mean: Option<&MeanScores>, tolerances: &[f64]) -> String {
    let mut s = String::new();
    let _ = write!(s, "{:<10} {:>7}", "take", "window");
    for t in tolerances {
        let _ = write!(s, " {:>7} {:>7} {:>7}", format!("P@{t}"), format!("R@{t}"), format!("F1@{t}"));
    }
    let with_kinds = takes.iter().any(|t| t.kinds.is_some());
    let _ = write!(s, " {:>8} {:>6} {:>6} {:>8}", "covering", "#pred", "#true", "offset");
    let _ =
        writeln!(s, "{}", if with_kinds { format!(" {:>9} {:>8}", "kinds@true", "kinds@own") } else { String::new() });
    for t in takes {
        let w = t.window.map_or("-".to_string(), |w| format!("{w:.1}"));
        let _ = write!(s, "{:<10} {:>7}", t.take, w);
        for m in &t.scores.matches {
            let _ = write!(s, " {:>7.3} {:>7.3} {:>7.3}", m.precision, m.recall, m.f1);
        }
        let off = t.scores.matches.last().and_then(|m| m.median_offset).map_or("-".to_string(), |o| format!("{o:+.2}"));
        let _ = write!(
            s,
            " {:>8.3} {:>6} {:>6} {:>8}",
            t.scores.covering,
            t.scores.predicted.len(),
            t.scores.truth.len(),
            off
        );
        let _ = writeln!(
            s,
            "{}",
            match (&t.kinds, with_kinds) {
                (Some(k), _) => format!(
                    " {:>10.3} {:>9}",
                    k.ari_true_boundaries,
                    k.ari_own_boundaries.map_or("-".to_string(), |x| format!("{x:.3}"))
                ),
                (None, true) => format!(" {:>10} {:>9}", "-", "-"),
                (None, false) => String::new(),
            }
        );
    }
    if let Some(m) = mean {
        let _ = write!(s, "{:<10} {:>7}", "mean", "");
        for x in &m.matches {
            let _ = write!(s, " {:>7.3} {:>7.3} {:>7.3}", x.precision, x.recall, x.f1);
        }
        let _ = write!(s, " {:>8.3} {:>6.1} {:>6.1}", m.covering, m.predicted_per_take, m.truth_per_take);
        let k: Vec<&eval::kinds::KindScores> = takes.iter().filter_map(|t| t.kinds.as_ref()).collect();
        if k.is_empty() {
            let _ = writeln!(s);
        } else {
            let n = k.len() as f64;
            let own: Vec<f64> = k.iter().filter_map(|k| k.ari_own_boundaries).collect();
            let _ = writeln!(
                s,
                " {:>8} {:>10.3} {:>9.3}",
                "",
                k.iter().map(|k| k.ari_true_boundaries).sum::<f64>() / n,
                own.iter().sum::<f64>() / own.len().max(1) as f64
            );
        }
    }
    s
}
