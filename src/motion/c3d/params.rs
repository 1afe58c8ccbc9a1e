//! The numbers and the parameter section of a C3D file, in all three processor formats.
//!
//! The parameter section is a list of entries (groups and parameters), each starting with
//! its name's length and an id (negative for a group, the group's id for its parameters),
//! then the name and a 16-bit offset to the next entry. A parameter holds a type (-1 char,
//! 1 byte, 2 int16, 4 float), dimensions and data. Entries are kept as their raw bytes so
//! that a copy written back keeps every one that was not changed, byte for byte.

use crate::motion::ParseError;

/// How numbers are stored: the processor the file was written for (parameter section byte 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Processor {
    /// PC/Intel: little-endian integers, IEEE floats.
    Intel,
    /// DEC (VAX): little-endian integers, VAX F floats.
    Dec,
    /// SGI/MIPS: big-endian integers and IEEE floats.
    Mips,
}

impl Processor {
    /// The processor of a parameter section's byte 3 (83 + 1, 2 or 3).
    pub fn from_byte(b: u8) -> Option<Processor> {
        match b {
            84 => Some(Processor::Intel),
            85 => Some(Processor::Dec),
            86 => Some(Processor::Mips),
            _ => None,
        }
    }

    /// The byte that names this processor.
    pub fn byte(self) -> u8 {
        match self {
            Processor::Intel => 84,
            Processor::Dec => 85,
            Processor::Mips => 86,
        }
    }

    /// A 16-bit integer from two bytes.
    pub fn i16(self, b: [u8; 2]) -> i16 {
        match self {
            Processor::Mips => i16::from_be_bytes(b),
            _ => i16::from_le_bytes(b),
        }
    }

    /// Two bytes for a 16-bit integer.
    pub fn i16_bytes(self, v: i16) -> [u8; 2] {
        match self {
            Processor::Mips => v.to_be_bytes(),
            _ => v.to_le_bytes(),
        }
    }

    /// A float from four bytes. A VAX F float is an IEEE single with its 16-bit halves
    /// swapped and an exponent bias two higher, hence the division by 4.
    pub fn f32(self, b: [u8; 4]) -> f32 {
        match self {
            Processor::Intel => f32::from_le_bytes(b),
            Processor::Mips => f32::from_be_bytes(b),
            Processor::Dec => {
                if b[1] & 0x7f == 0 && b[0] & 0x80 == 0 {
                    return 0.0; // exponent 0: zero (or a reserved operand, read as zero)
                }
                f32::from_le_bytes([b[2], b[3], b[0], b[1]]) / 4.0
            }
        }
    }

    /// Four bytes for a float.
    pub fn f32_bytes(self, v: f32) -> [u8; 4] {
        match self {
            Processor::Intel => v.to_le_bytes(),
            Processor::Mips => v.to_be_bytes(),
            Processor::Dec => {
                if v == 0.0 {
                    return [0; 4];
                }
                let b = (v * 4.0).to_le_bytes();
                [b[2], b[3], b[0], b[1]]
            }
        }
    }
}

/// One entry of the parameter section.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Upper-case name, for lookups.
    pub name: String,
    /// The name as stored (written back unchanged).
    pub raw_name: Vec<u8>,
    /// Group id (positive) for a group; for a parameter, the id of its group.
    pub group: u8,
    /// True for a group.
    pub is_group: bool,
    /// Parameter type: -1 char, 1 byte, 2 int16, 4 float (0 for groups).
    pub kind: i8,
    /// Dimensions (empty for a scalar).
    pub dims: Vec<usize>,
    /// The data bytes (parameters).
    pub data: Vec<u8>,
    /// The description bytes.
    pub description: Vec<u8>,
    /// Whether the name length was negative ("locked").
    pub locked: bool,
}

/// The parsed parameter section.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// The number format.
    pub processor: Processor,
    /// The entries in file order.
    pub entries: Vec<Entry>,
    /// The section's first two bytes (kept as they were).
    pub lead: [u8; 2],
}

impl Params {
    /// Parses the parameter section starting at `bytes[0]` (bounded by the slice: nothing is
    /// read or allocated past the file).
    pub fn parse(bytes: &[u8]) -> Result<Params, ParseError> {
        if bytes.len() < 4 {
            return Err("the parameter section is past the end of the file".into());
        }
        let processor = Processor::from_byte(bytes[3])
            .ok_or_else(|| format!("unknown processor type {} in the parameter section", bytes[3]))?;
        let mut entries = Vec::new();
        let mut p = 4;
        while p + 2 <= bytes.len() {
            let len = bytes[p] as i8;
            if len == 0 {
                break;
            }
            let id = bytes[p + 1] as i8;
            let n = len.unsigned_abs() as usize;
            let name_end = p + 2 + n;
            let next_at = name_end + 2;
            if next_at > bytes.len() {
                return Err("a parameter entry runs past the end of the file".into());
            }
            let name = String::from_utf8_lossy(&bytes[p + 2..name_end]).trim().to_ascii_uppercase();
            let offset = processor.i16([bytes[name_end], bytes[name_end + 1]]);
            let end = if offset == 0 { bytes.len() } else { name_end + offset as u16 as usize };
            let mut q = next_at;
            let take = |q: &mut usize, k: usize| -> Result<&[u8], String> {
                let s = q
                    .checked_add(k)
                    .and_then(|end| bytes.get(*q..end))
                    .ok_or_else(|| format!("parameter {name} runs past the end of the file"))?;
                *q += k;
                Ok(s)
            };
            let mut e = Entry {
                name: name.clone(),
                raw_name: bytes[p + 2..name_end].to_vec(),
                group: id.unsigned_abs(),
                is_group: id < 0,
                kind: 0,
                dims: Vec::new(),
                data: Vec::new(),
                description: Vec::new(),
                locked: len < 0,
            };
            if id >= 0 {
                e.kind = take(&mut q, 1)?[0] as i8;
                if ![-1, 1, 2, 4].contains(&e.kind) {
                    return Err(ParseError::whole(format!("parameter {name} has an unknown type {}", e.kind)));
                }
                let nd = take(&mut q, 1)?[0] as usize;
                e.dims = take(&mut q, nd)?.iter().map(|&d| d as usize).collect();
                // at most 255^7 by the format: the bytes must be there before anything is kept
                let count = e.dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d)).unwrap_or(usize::MAX);
                let size = count.saturating_mul(e.kind.unsigned_abs() as usize);
                e.data = take(&mut q, size)?.to_vec();
            }
            // a description may be missing at the very end of a section
            if let Ok(d) = take(&mut q, 1) {
                let k = d[0] as usize;
                e.description = bytes.get(q..q + k).map(<[u8]>::to_vec).unwrap_or_default();
            }
            entries.push(e);
            if offset == 0 || end <= p {
                break;
            }
            p = end;
        }
        Ok(Params { processor, entries, lead: [bytes[0], bytes[1]] })
    }

    /// The group id of `group`.
    pub fn group_id(&self, group: &str) -> Option<u8> {
        self.entries.iter().find(|e| e.is_group && e.name == group).map(|e| e.group)
    }

    /// The parameter `group:name`.
    pub fn get(&self, group: &str, name: &str) -> Option<&Entry> {
        let id = self.group_id(group)?;
        self.entries.iter().find(|e| !e.is_group && e.group == id && e.name == name)
    }

    /// The parameter's values as numbers (int16 and bytes as integers, floats converted).
    pub fn numbers(&self, group: &str, name: &str) -> Option<Vec<f64>> {
        let e = self.get(group, name)?;
        let p = self.processor;
        Some(match e.kind {
            1 => e.data.iter().map(|&b| b as f64).collect(),
            2 => e.data.chunks_exact(2).map(|c| p.i16([c[0], c[1]]) as f64).collect(),
            4 => e.data.chunks_exact(4).map(|c| p.f32([c[0], c[1], c[2], c[3]]) as f64).collect(),
            _ => return None,
        })
    }

    /// The first value of a numeric parameter.
    pub fn number(&self, group: &str, name: &str) -> Option<f64> {
        self.numbers(group, name)?.first().copied()
    }

    /// A 16-bit integer parameter read as unsigned (counts past 32,767 are stored so).
    pub fn unsigned(&self, group: &str, name: &str) -> Option<usize> {
        let e = self.get(group, name)?;
        match e.kind {
            2 => Some(self.processor.i16([*e.data.first()?, *e.data.get(1)?]) as u16 as usize),
            _ => self.number(group, name).filter(|v| v.is_finite() && *v >= 0.0).map(|v| v as usize),
        }
    }

    /// Sets the value of an existing int16 or float parameter in place (its first value),
    /// `false` when there is no such parameter of those types.
    pub fn set_number(&mut self, group: &str, name: &str, v: f64) -> bool {
        let p = self.processor;
        let Some(id) = self.group_id(group) else { return false };
        let Some(e) = self.entries.iter_mut().find(|e| !e.is_group && e.group == id && e.name == name) else {
            return false;
        };
        match e.kind {
            2 if e.data.len() >= 2 => e.data[..2].copy_from_slice(&p.i16_bytes(v as u16 as i16)),
            4 if e.data.len() >= 4 => e.data[..4].copy_from_slice(&p.f32_bytes(v as f32)),
            _ => return false,
        }
        true
    }

    /// A character parameter as strings: one per column of its first dimension, trimmed.
    pub fn strings(&self, group: &str, name: &str) -> Option<Vec<String>> {
        let e = self.get(group, name)?;
        if e.kind != -1 {
            return None;
        }
        let width = e.dims.first().copied().unwrap_or(e.data.len()).max(1);
        Some(e.data.chunks(width).map(|c| String::from_utf8_lossy(c).trim().to_string()).collect())
    }

    /// The section as bytes, padded to whole 512-byte blocks, with the block count in byte 2.
    pub fn to_bytes(&self) -> Vec<u8> {
        let p = self.processor;
        let mut out = vec![self.lead[0], self.lead[1], 0, p.byte()];
        for (k, e) in self.entries.iter().enumerate() {
            let name = &e.raw_name;
            let len = name.len().min(127) as i8;
            out.push(if e.locked { (-len) as u8 } else { len as u8 });
            out.push(if e.is_group { (e.group as i8).wrapping_neg() as u8 } else { e.group });
            out.extend(&name[..len as usize]);
            let mut body = Vec::new();
            if !e.is_group {
                body.push(e.kind as u8);
                body.push(e.dims.len() as u8);
                body.extend(e.dims.iter().map(|&d| d as u8));
                body.extend(&e.data);
            }
            body.push(e.description.len().min(255) as u8);
            body.extend(&e.description[..e.description.len().min(255)]);
            // the offset counts from its own first byte to the next entry; 0 ends the list
            let last = k + 1 == self.entries.len();
            let offset = if last { 0 } else { (2 + body.len()) as i16 };
            out.extend(p.i16_bytes(offset));
            out.extend(body);
        }
        out.extend([0, 0]); // an empty name after the last entry, for readers that look
        let blocks = out.len().div_ceil(512);
        out.resize(blocks * 512, 0);
        out[2] = blocks.min(255) as u8;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_round_trip_in_every_format() {
        for p in [Processor::Intel, Processor::Dec, Processor::Mips] {
            for v in [0.0f32, 1.0, -2.5, 0.083_333_34, 1234.567, -1e-3] {
                assert_eq!(p.f32(p.f32_bytes(v)), v, "{p:?} {v}");
            }
            assert_eq!(p.i16(p.i16_bytes(-12345)), -12345);
        }
        // VAX F 1.0 is 0x4080 0x0000: bytes 80 40 00 00
        assert_eq!(Processor::Dec.f32([0x80, 0x40, 0, 0]), 1.0);
        assert_eq!(Processor::Mips.f32([0x3f, 0x80, 0, 0]), 1.0);
    }
}
