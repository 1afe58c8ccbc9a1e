//! Filters on what a segment is as locomotion (issue 40): `find --where "gait=walk,speed>1.0,turn<-20"`,
//! and the automatic tags a library gives its segments from it.
//!
//! A filter is conditions joined by commas, all of which must hold: `KEY OP VALUE`, `OP` one of
//! `=`, `!=`, `<`, `<=`, `>`, `>=`. Keys: `gait` (`still`, `walk`, `run`, `other`), `speed`
//! (m/s), `speed_bh` (body heights a second), `travel` (degrees, 0 forward, +90 left),
//! `turn` (degrees a second, + left), `steps`, `cadence` (steps a second), `flight`,
//! `double_support`, `duration` (seconds) and `tag` (a user's or an automatic tag). A segment
//! without the value a condition reads (no locomotion, a BVH's speed in m/s) does not match.

use crate::method::locomotion::{Gait, Locomotion, turning, way};

/// How a condition compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    /// `=`
    Eq,
    /// `!=`
    Ne,
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
}

/// One condition: `key op value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Condition {
    /// What it reads.
    pub key: String,
    /// How it compares.
    pub op: Op,
    /// With what (a number, or a word for `gait` and `tag`).
    pub value: String,
}

impl std::fmt::Display for Condition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let op = match self.op {
            Op::Eq => "=",
            Op::Ne => "!=",
            Op::Lt => "<",
            Op::Le => "<=",
            Op::Gt => ">",
            Op::Ge => ">=",
        };
        write!(f, "{}{op}{}", self.key, self.value)
    }
}

/// Conditions that must all hold.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Where(pub Vec<Condition>);

/// The keys a filter reads.
pub const KEYS: [&str; 11] =
    ["gait", "speed", "speed_bh", "travel", "turn", "steps", "cadence", "flight", "double_support", "duration", "tag"];

impl std::str::FromStr for Where {
    type Err = String;

    fn from_str(s: &str) -> Result<Where, String> {
        let mut out = Vec::new();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let at = part
                .find(['=', '!', '<', '>'])
                .ok_or_else(|| format!("`{part}`: expected KEY OP VALUE, OP one of = != < <= > >="))?;
            let (key, rest) = (part[..at].trim(), &part[at..]);
            let (op, value) =
                [("!=", Op::Ne), ("<=", Op::Le), (">=", Op::Ge), ("=", Op::Eq), ("<", Op::Lt), (">", Op::Gt)]
                    .iter()
                    .find_map(|(text, op)| rest.strip_prefix(text).map(|v| (*op, v.trim())))
                    .ok_or_else(|| format!("`{part}`: expected KEY OP VALUE, OP one of = != < <= > >="))?;
            if !KEYS.contains(&key) {
                return Err(format!("`{part}`: no key `{key}` (known: {})", KEYS.join(", ")));
            }
            if value.is_empty() {
                return Err(format!("`{part}`: no value"));
            }
            let word = matches!(key, "gait" | "tag");
            if word && !matches!(op, Op::Eq | Op::Ne) {
                return Err(format!("`{part}`: `{key}` is compared with = or != only"));
            }
            if key == "gait" && !["still", "walk", "run", "other"].contains(&value) {
                return Err(format!("`{part}`: a gait is still, walk, run or other"));
            }
            if !word && !value.parse::<f64>().is_ok_and(f64::is_finite) {
                return Err(format!("`{part}`: `{value}` is not a number"));
            }
            out.push(Condition { key: key.to_string(), op, value: value.to_string() });
        }
        if out.is_empty() {
            return Err("an empty filter: give KEY OP VALUE conditions joined by commas".into());
        }
        Ok(Where(out))
    }
}

impl Where {
    /// Whether a segment of `duration` seconds with `locomotion` and `tags` (the user's and
    /// the automatic ones) meets every condition.
    pub fn matches(&self, locomotion: Option<&Locomotion>, duration: f64, tags: &[String]) -> bool {
        self.0.iter().all(|c| {
            let number = |v: Option<f64>| -> bool {
                let (Some(v), Ok(x)) = (v, c.value.parse::<f64>()) else { return false };
                match c.op {
                    Op::Eq => v == x,
                    Op::Ne => v != x,
                    Op::Lt => v < x,
                    Op::Le => v <= x,
                    Op::Gt => v > x,
                    Op::Ge => v >= x,
                }
            };
            let word = |has: bool| if c.op == Op::Eq { has } else { !has };
            let l = locomotion;
            match c.key.as_str() {
                "gait" => l.is_some_and(|l| word(l.gait.name() == c.value)),
                "tag" => word(tags.contains(&c.value)),
                "speed" => number(l.and_then(|l| l.speed)),
                "speed_bh" => number(l.map(|l| l.speed_bh)),
                "travel" => number(l.and_then(|l| l.travel_angle_deg)),
                "turn" => number(l.and_then(|l| l.turn_deg_s)),
                "steps" => number(l.map(|l| l.steps as f64)),
                "cadence" => number(l.and_then(|l| l.cadence_hz)),
                "flight" => number(l.map(|l| l.flight)),
                "double_support" => number(l.map(|l| l.double_support)),
                "duration" => number(Some(duration)),
                _ => false,
            }
        })
    }
}

/// The automatic tags of a segment of `duration` seconds: its gait (`still`, `walk`, `run`,
/// `other`), where it goes relative to its facing (`forward` within 45 degrees of ahead,
/// `backward` within 45 of behind, `left` or `right` between), and `turn-left` or
/// `turn-right` where its facing turns by at least 45 degrees (an eighth of a turn) over it.
pub fn auto_tags(l: &Locomotion, duration: f64) -> Vec<String> {
    let mut out = vec![l.gait.name().to_string()];
    if l.gait != Gait::Still
        && let Some(a) = l.travel_angle_deg
    {
        out.push(way(a).to_string());
    }
    if let Some(t) = turning(l.turn_deg_s.unwrap_or(0.0) * duration) {
        out.push(t.to_string());
    }
    out
}

/// The locomotion class of each segment of a take, where it is part of a walk or a run:
/// a **bout** is a run of consecutive segments that are not still; its gait the one covering
/// most of its time, its direction the mean of its travel angles (weighted by time), its turn
/// the total of its turn (at least 45 degrees either way, an eighth of a turn, is a turn:
/// El-Gohary et al. 2014 count turns from 45 degrees). A bout that walks or runs gives each of
/// its segments `"<gait>-<direction>[-turn-<side>]"`; still segments, and bouts of other
/// motion, get `None` (their kinds come from their poses). Segments without locomotion: `None`.
pub fn bout_classes(segments: &[super::Entry]) -> Vec<Option<String>> {
    let mut out = vec![None; segments.len()];
    let moving = |e: &super::Entry| e.locomotion.as_ref().is_some_and(|l| l.gait != Gait::Still);
    let mut i = 0;
    while i < segments.len() {
        if !moving(&segments[i]) {
            i += 1;
            continue;
        }
        let mut j = i;
        while j < segments.len() && moving(&segments[j]) {
            j += 1;
        }
        let bout = &segments[i..j];
        let time = |e: &super::Entry| e.end_time - e.start_time;
        let mut by_gait: Vec<(Gait, f64)> = Vec::new();
        let (mut turn, mut c, mut s) = (0.0, 0.0, 0.0);
        for e in bout {
            let l = e.locomotion.as_ref().expect("a moving segment has locomotion");
            match by_gait.iter_mut().find(|(g, _)| *g == l.gait) {
                Some((_, t)) => *t += time(e),
                None => by_gait.push((l.gait, time(e))),
            }
            turn += l.turn_deg_s.unwrap_or(0.0) * time(e);
            if let Some(a) = l.travel_angle_deg {
                c += a.to_radians().cos() * time(e);
                s += a.to_radians().sin() * time(e);
            }
        }
        let gait = by_gait.iter().max_by(|a, b| a.1.total_cmp(&b.1)).map(|g| g.0).unwrap_or(Gait::Other);
        if matches!(gait, Gait::Walk | Gait::Run) {
            let way = way(s.atan2(c).to_degrees());
            let class = match turning(turn) {
                Some(t) => format!("{}-{way}-{t}", gait.name()),
                None => format!("{}-{way}", gait.name()),
            };
            out[i..j].iter_mut().for_each(|o| *o = Some(class.clone()));
        }
        i = j;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walk(speed: f64, travel: f64, turn: f64) -> Locomotion {
        Locomotion {
            gait: Gait::Walk,
            speed: Some(speed),
            speed_bh: speed / 1.7,
            travel_angle_deg: Some(travel),
            turn_deg_s: Some(turn),
            steps: 6,
            cadence_hz: Some(1.8),
            flight: 0.0,
            double_support: 0.2,
            bounce: Some(-0.5),
        }
    }

    #[test]
    fn conditions_all_hold_and_bad_ones_are_refused() {
        let w: Where = "gait=walk, speed>1.0,turn<-20".parse().unwrap();
        assert!(w.matches(Some(&walk(1.2, 0.0, -30.0)), 3.0, &[]));
        assert!(!w.matches(Some(&walk(0.9, 0.0, -30.0)), 3.0, &[]), "too slow");
        assert!(!w.matches(Some(&walk(1.2, 0.0, 10.0)), 3.0, &[]), "turns left");
        assert!(!w.matches(None, 3.0, &[]), "no locomotion");
        let mut bvh = walk(1.2, 0.0, -30.0);
        bvh.speed = None;
        assert!(!w.matches(Some(&bvh), 3.0, &[]), "no speed in m/s");
        let t: Where = "tag=turn-right,gait!=run,duration>=2".parse().unwrap();
        assert!(t.matches(Some(&walk(1.0, 0.0, -30.0)), 2.0, &["turn-right".into()]));
        assert!(!t.matches(Some(&walk(1.0, 0.0, -30.0)), 1.0, &["turn-right".into()]));
        for bad in ["", "speed", "speed>", "pace>1", "gait>walk", "gait=jog", "speed>fast", "speed>inf"] {
            assert!(bad.parse::<Where>().is_err(), "{bad}");
        }
    }

    #[test]
    fn automatic_tags_follow_the_angles() {
        assert_eq!(auto_tags(&walk(1.0, 10.0, 2.0), 4.0), ["walk", "forward"]);
        assert_eq!(auto_tags(&walk(1.0, 170.0, 0.0), 4.0), ["walk", "backward"]);
        assert_eq!(auto_tags(&walk(1.0, -90.0, 0.0), 4.0), ["walk", "right"]);
        assert_eq!(auto_tags(&walk(1.0, 80.0, 30.0), 2.0), ["walk", "left", "turn-left"]);
        assert_eq!(auto_tags(&walk(1.0, 0.0, -12.0), 4.0), ["walk", "forward", "turn-right"]);
        let mut still = walk(0.0, 0.0, 0.0);
        (still.gait, still.travel_angle_deg) = (Gait::Still, None);
        assert_eq!(auto_tags(&still, 4.0), ["still"]);
    }
}
