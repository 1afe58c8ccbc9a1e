//! Tags on a library's segments (issue 26): set with `mocap-seg tag`, kept when `batch` runs
//! again, carried into `library export`'s database.
//!
//! A tag names a segment of a take; tagging a kind tags every segment of that kind now (kinds
//! are numbered again whenever the library is grouped, segments are not). When `batch` finds a
//! take changed and segments it again, each new segment takes the tags of the old segments it
//! covers at least half of.

use super::{Library, LibraryError};

/// Which segments a tag change applies to.
#[derive(Clone, Debug, PartialEq)]
pub enum Target<'a> {
    /// Segment `segment` of the take whose file is `take` (as the library lists it).
    Segment {
        /// The take's file.
        take: &'a str,
        /// The segment's number.
        segment: usize,
    },
    /// Every segment of kind `kind` (0-based).
    Kind(usize),
}

impl Library {
    /// Adds `add` and removes `remove` on the segments of `target`; the number changed.
    pub fn tag(&mut self, target: &Target, add: &[String], remove: &[String]) -> Result<usize, LibraryError> {
        let items: Vec<(usize, usize)> = match *target {
            Target::Segment { take, segment } => {
                let Some(t) = self.takes.iter().position(|t| t.file == take) else {
                    let known: Vec<&str> = self.takes.iter().map(|t| t.file.as_str()).take(5).collect();
                    return Err(LibraryError(format!("no take {take} in the library (it has {})", known.join(", "))));
                };
                let count = self.takes[t].segments.len();
                let Some(s) = self.takes[t].segments.iter().position(|e| e.segment == segment) else {
                    return Err(LibraryError(format!("{take} has no segment {segment} (it has {count})")));
                };
                vec![(t, s)]
            }
            Target::Kind(kind) => {
                let Some(k) = self.kinds.as_ref() else {
                    return Err(LibraryError("the library has no kinds (its takes' skeletons differ)".into()));
                };
                let kinds = k.representative.len();
                if kind >= kinds {
                    return Err(LibraryError(format!("no kind {} (the library has {kinds})", kind + 1)));
                }
                let kind_of = k.kind.clone();
                self.items().zip(kind_of).filter(|&(_, c)| c == kind).map(|(i, _)| i).collect()
            }
        };
        if let Some(bad) = add.iter().chain(remove).find(|t| t.trim().is_empty() || t.len() > 200) {
            return Err(LibraryError(format!("a tag must be 1 to 200 characters, not '{bad}'")));
        }
        let mut changed = 0;
        for (t, s) in items {
            let tags = &mut self.takes[t].segments[s].tags;
            let before = tags.clone();
            tags.retain(|x| !remove.contains(x));
            for a in add {
                if !tags.contains(a) {
                    tags.push(a.clone());
                }
            }
            changed += usize::from(*tags != before);
        }
        Ok(changed)
    }

    /// Carries the tags of `old` (the library before a `batch` run) over: a segment of a take
    /// that is also in `old` takes the tags of the old segments it covers at least half of.
    pub fn keep_tags(&mut self, old: &Library) {
        for take in &mut self.takes {
            let Some(was) = old.takes.iter().find(|t| t.file == take.file) else { continue };
            for e in &mut take.segments {
                for o in was.segments.iter().filter(|o| !o.tags.is_empty()) {
                    let overlap = e.end_time.min(o.end_time) - e.start_time.max(o.start_time);
                    if overlap >= 0.5 * (o.end_time - o.start_time) {
                        for tag in &o.tags {
                            if !e.tags.contains(tag) {
                                e.tags.push(tag.clone());
                            }
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinds::{Described, Kinds};
    use crate::library::{Entry, Take};

    fn lib(times: &[(f64, f64)]) -> Library {
        let segments = times
            .iter()
            .enumerate()
            .map(|(k, &(a, b))| Entry { segment: k, start_time: a, end_time: b, tags: Vec::new(), locomotion: None })
            .collect();
        let mut l = Library::new("/r".into(), "s".into());
        l.takes.push(Take {
            file: "walk.bvh".into(),
            segments,
            described: Described { descriptors: vec![None; times.len()], halves: vec![] },
        });
        l.kinds =
            Some(Kinds { kind: (0..times.len()).map(|k| k % 2).collect(), representative: vec![0, 1], threshold: 1.0 });
        l
    }

    #[test]
    fn tags_go_on_segments_and_kinds_and_survive_a_new_segmentation() {
        let mut l = lib(&[(0.0, 4.0), (4.0, 8.0), (8.0, 12.0)]);
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        assert_eq!(l.tag(&Target::Segment { take: "walk.bvh", segment: 1 }, &s(&["run"]), &[]).unwrap(), 1);
        // kind 0 is segments 0 and 2
        assert_eq!(l.tag(&Target::Kind(0), &s(&["walk", "loop"]), &[]).unwrap(), 2);
        assert_eq!(l.tag(&Target::Kind(0), &s(&["walk"]), &[]).unwrap(), 0, "already there");
        assert_eq!(l.tag(&Target::Segment { take: "walk.bvh", segment: 2 }, &[], &s(&["loop"])).unwrap(), 1);
        let tags: Vec<Vec<String>> = l.takes[0].segments.iter().map(|e| e.tags.clone()).collect();
        assert_eq!(tags, [s(&["walk", "loop"]), s(&["run"]), s(&["walk"])]);
        assert!(l.tag(&Target::Segment { take: "other.bvh", segment: 0 }, &s(&["x"]), &[]).is_err());
        assert!(l.tag(&Target::Kind(5), &s(&["x"]), &[]).is_err());
        assert!(l.tag(&Target::Kind(0), &s(&[" "]), &[]).is_err());
        // segmented again, boundaries moved: 0-5 covers all of old 0-4 and a quarter of 4-8,
        // 5-12 covers three quarters of 4-8 and all of 8-12
        let mut again = lib(&[(0.0, 5.0), (5.0, 12.0)]);
        again.keep_tags(&l);
        let tags: Vec<Vec<String>> = again.takes[0].segments.iter().map(|e| e.tags.clone()).collect();
        assert_eq!(tags, [s(&["walk", "loop"]), s(&["run", "walk"])]);
    }
}
