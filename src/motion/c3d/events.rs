//! Boundaries written into a copy of a C3D file as events, where Vicon Nexus, Mokka and the
//! C3D readers look for them: the `EVENT` group (`USED`, `CONTEXTS`, `LABELS`,
//! `DESCRIPTIONS`, `TIMES` as (minutes, seconds) pairs, `SUBJECTS`, `ICON_IDS`,
//! `GENERIC_FLAGS`) for all of them, and the header's 18 event slots for the first ones.
//! Existing events are kept; every byte of point and analog data is copied unchanged (moved
//! by whole blocks when the parameter section grows, with `DATA_START` updated).

use super::C3d;
use super::params::{Entry, Params};
use crate::motion::ParseError;

/// An event to add.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// Context, e.g. `General`, `Left`, `Right`.
    pub context: String,
    /// Label, e.g. `Segment 3`.
    pub label: String,
    /// Description.
    pub description: String,
    /// Time in seconds from the start of the capture (frame 1 is at 0).
    pub time: f64,
}

/// The events a C3D file holds in its `EVENT` group (`USED` of them; `TIMES` as (minutes,
/// seconds) pairs), in the order stored; none when the group is missing or inconsistent.
pub fn read_events(c: &C3d) -> Vec<Event> {
    let p = &c.params;
    let (Some(labels), Some(times)) = (p.strings("EVENT", "LABELS"), p.numbers("EVENT", "TIMES")) else {
        return Vec::new();
    };
    let contexts = p.strings("EVENT", "CONTEXTS").unwrap_or_default();
    let descriptions = p.strings("EVENT", "DESCRIPTIONS").unwrap_or_default();
    let used = p.unsigned("EVENT", "USED").unwrap_or(labels.len()).min(labels.len()).min(times.len() / 2);
    (0..used)
        .map(|i| Event {
            context: contexts.get(i).cloned().unwrap_or_default(),
            label: labels[i].clone(),
            description: descriptions.get(i).cloned().unwrap_or_default(),
            time: times[2 * i] * 60.0 + times[2 * i + 1],
        })
        .collect()
}

/// The stored frame (0-based) of an event at `time`: the inverse of [`event_time`], not
/// rounded.
pub fn event_frame(c: &C3d, time: f64) -> f64 {
    time * c.rate - c.first_frame.saturating_sub(1) as f64
}

/// The header's event slots.
const HEADER_SLOTS: usize = 18;

/// The event time of stored frame `frame` (0-based): C3D times count from frame 1, so a
/// file whose first stored frame is 101 has its frame 0 at `100 / rate`.
pub fn event_time(c: &C3d, frame: usize) -> f64 {
    (c.first_frame.saturating_sub(1) + frame) as f64 / c.rate
}

/// A copy of the C3D file `bytes` with `events` added.
pub fn with_events(bytes: &[u8], events: &[Event]) -> Result<Vec<u8>, ParseError> {
    let c = C3d::parse(bytes)?;
    let p = c.params.processor;
    let mut params = c.params.clone();
    let group = match params.group_id("EVENT") {
        Some(id) => id,
        None => {
            let id = (1..=127u8)
                .find(|id| !params.entries.iter().any(|e| e.is_group && e.group == *id))
                .ok_or("no free parameter group id")?;
            params.entries.push(Entry {
                name: "EVENT".into(),
                raw_name: b"EVENT".to_vec(),
                group: id,
                is_group: true,
                kind: 0,
                dims: Vec::new(),
                data: Vec::new(),
                description: b"Events".to_vec(),
                locked: false,
            });
            id
        }
    };
    let old = params.strings("EVENT", "LABELS").map_or(0, |l| l.len());
    let used = params.unsigned("EVENT", "USED").unwrap_or(old).max(old);
    let total = used + events.len();
    if total > i16::MAX as usize {
        return Err(ParseError::whole(format!("{total} events: more than a C3D file can hold")));
    }
    let strings = |params: &Params, name: &str, new: &dyn Fn(&Event) -> String| -> Vec<String> {
        let mut v = params.strings("EVENT", name).unwrap_or_default();
        v.resize(used, String::new());
        v.extend(events.iter().map(new));
        v
    };
    let contexts = strings(&params, "CONTEXTS", &|e| e.context.clone());
    let labels = strings(&params, "LABELS", &|e| e.label.clone());
    let descriptions = strings(&params, "DESCRIPTIONS", &|e| e.description.clone());
    let subjects = strings(&params, "SUBJECTS", &|_| String::new());
    let mut times = params.numbers("EVENT", "TIMES").unwrap_or_default();
    times.resize(2 * used, 0.0);
    for e in events {
        let minutes = (e.time / 60.0).floor();
        times.extend([minutes, e.time - 60.0 * minutes]);
    }
    let int16s = |params: &Params, name: &str| -> Vec<f64> {
        let mut v = params.numbers("EVENT", name).unwrap_or_default();
        v.resize(total, 0.0);
        v
    };
    let icons = int16s(&params, "ICON_IDS");
    let flags = int16s(&params, "GENERIC_FLAGS");
    set(&mut params, group, "USED", 2, vec![], &p.i16_bytes(total as i16));
    set_strings(&mut params, group, "CONTEXTS", &contexts);
    set_strings(&mut params, group, "LABELS", &labels);
    set_strings(&mut params, group, "DESCRIPTIONS", &descriptions);
    set_strings(&mut params, group, "SUBJECTS", &subjects);
    let tb: Vec<u8> = times.iter().flat_map(|&t| p.f32_bytes(t as f32)).collect();
    set(&mut params, group, "TIMES", 4, vec![2, total], &tb);
    for (name, v) in [("ICON_IDS", &icons), ("GENERIC_FLAGS", &flags)] {
        let b: Vec<u8> = v.iter().flat_map(|&x| p.i16_bytes(x as i16)).collect();
        set(&mut params, group, name, 2, vec![total], &b);
    }
    Ok(relayout(bytes, &c, params, events)?)
}

/// Writes the new parameter section in place of the old one, moving what follows by whole
/// blocks if it grew, and fills the header's free event slots.
fn relayout(bytes: &[u8], c: &C3d, mut params: Params, events: &[Event]) -> Result<Vec<u8>, String> {
    let p = params.processor;
    let start = (c.param_block - 1) * 512;
    let declared = c.params_blocks(bytes);
    let old_end = start + declared * 512;
    if old_end > bytes.len() || (c.data_block > 0 && old_end > c.data_offset()) {
        return Err("the parameter section overlaps the data".into());
    }
    let blocks = params.to_bytes().len() / 512;
    let shift = blocks.saturating_sub(declared);
    let data_block = c.data_block + shift;
    if data_block > u16::MAX as usize {
        return Err("the data would start past block 65535".into());
    }
    if let Some(id) = params.group_id("POINT")
        && params.get("POINT", "DATA_START").is_some()
    {
        set(&mut params, id, "DATA_START", 2, vec![], &p.i16_bytes(data_block as u16 as i16));
    }
    let mut section = params.to_bytes();
    section.resize(section.len().max(declared * 512), 0);
    section[2] = (section.len() / 512).min(255) as u8;
    let mut out = Vec::with_capacity(bytes.len() + shift * 512);
    out.extend(&bytes[..start]);
    out.extend(&section);
    out.extend(&bytes[old_end..]);
    let put = |out: &mut Vec<u8>, at: usize, b: &[u8]| out[at..at + b.len()].copy_from_slice(b);
    put(&mut out, 16, &p.i16_bytes(data_block as u16 as i16));
    // the label and range section, if any and after the parameters, moved with the rest
    let lr = p.i16([bytes[298 - 2], bytes[298 - 1]]) as u16 as usize;
    if lr > c.param_block && shift > 0 {
        put(&mut out, 296, &p.i16_bytes((lr + shift) as u16 as i16));
    }
    // the header's event slots: existing ones kept, ours after them
    let count = (p.i16([bytes[300], bytes[301]]).max(0) as usize).min(HEADER_SLOTS);
    let room = HEADER_SLOTS - count;
    for (k, e) in events.iter().take(room).enumerate() {
        let slot = count + k;
        put(&mut out, 304 + 4 * slot, &p.f32_bytes(e.time as f32));
        out[376 + slot] = 0; // displayed
        // four characters: the label's first letter and its number ("Segment 12" -> "S12")
        let mut label = [b' '; 4];
        let short = e.label.bytes().take(1).chain(e.label.bytes().filter(u8::is_ascii_digit));
        label.iter_mut().zip(short).for_each(|(d, s)| *d = s);
        put(&mut out, 396 + 4 * slot, &label);
    }
    put(&mut out, 300, &p.i16_bytes((count + events.len().min(room)) as i16));
    put(&mut out, 298, &p.i16_bytes(12345)); // four-character event labels
    Ok(out)
}

impl C3d {
    /// The parameter section's length in blocks as byte 2 gives it, or up to the data when
    /// that byte is implausible.
    fn params_blocks(&self, bytes: &[u8]) -> usize {
        let start = (self.param_block - 1) * 512;
        let declared = bytes.get(start + 2).copied().unwrap_or(0) as usize;
        let to_data = self.data_block.saturating_sub(self.param_block);
        if declared == 0 || (to_data > 0 && declared > to_data) { to_data.max(1) } else { declared }
    }
}

/// Replaces (or adds) parameter `name` of group `group`.
fn set(params: &mut Params, group: u8, name: &str, kind: i8, dims: Vec<usize>, data: &[u8]) {
    let e = Entry {
        name: name.into(),
        raw_name: name.as_bytes().to_vec(),
        group,
        is_group: false,
        kind,
        dims,
        data: data.to_vec(),
        description: Vec::new(),
        locked: false,
    };
    match params.entries.iter_mut().find(|x| !x.is_group && x.group == group && x.name == name) {
        Some(x) => {
            let description = std::mem::take(&mut x.description);
            let raw_name = std::mem::take(&mut x.raw_name);
            *x = Entry { description, raw_name, locked: x.locked, ..e };
        }
        None => params.entries.push(e),
    }
}

/// A character parameter of `values`, padded to the longest (at most 255 bytes each).
fn set_strings(params: &mut Params, group: u8, name: &str, values: &[String]) {
    let width = values.iter().map(|v| v.len()).max().unwrap_or(0).clamp(1, 255);
    let mut data = Vec::with_capacity(width * values.len());
    for v in values {
        let mut b: Vec<u8> = v.bytes().take(width).collect();
        b.resize(width, b' ');
        data.extend(b);
    }
    set(params, group, name, -1, vec![width, values.len()], &data);
}
