//! Segment colours shared by the plugin, the viewer and the plots: distinct, stable per
//! segment index (or per kind, [`ColorBy::Kind`]), and of middle lightness so they read on
//! dark and light backgrounds.

/// The palette (Tableau 10, sRGB): blue, orange, red, teal, green, yellow, purple, pink,
/// brown, grey.
pub const PALETTE: [[u8; 3]; 10] = [
    [78, 121, 167],
    [242, 142, 43],
    [225, 87, 89],
    [118, 183, 178],
    [89, 161, 79],
    [237, 201, 72],
    [176, 122, 161],
    [255, 157, 167],
    [156, 117, 95],
    [186, 176, 172],
];

/// sRGB colour of segment `index` (the palette repeats after 10 segments; neighbours differ).
pub fn segment_color(index: usize) -> [u8; 3] {
    PALETTE[index % PALETTE.len()]
}

/// A paler `rgb` (halfway to white): a segment that is not confirmed yet (a provisional live
/// boundary).
pub fn pale([r, g, b]: [u8; 3]) -> [u8; 3] {
    [r, g, b].map(|c| c + (255 - c) / 2)
}

/// What segment colours follow: the segment's number (each segment its own colour), or its
/// kind (every occurrence of an action the same colour; see [`crate::kinds`]).
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ColorBy {
    /// Colour by segment index (the default).
    #[default]
    Segment,
    /// Colour by kind, where kinds are known (else by segment).
    Kind,
}

impl ColorBy {
    /// The palette index of a segment with this `index` and `kind`.
    pub fn index(self, index: usize, kind: Option<usize>) -> usize {
        match (self, kind) {
            (ColorBy::Kind, Some(k)) => k,
            _ => index,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pale_is_halfway_to_white() {
        assert_eq!(pale([78, 121, 167]), [78 + 88, 121 + 67, 167 + 44]);
        assert_eq!(pale([255, 0, 1]), [255, 127, 128]);
    }

    #[test]
    fn neighbouring_segments_differ_and_colours_are_mid_lightness() {
        for i in 0..40 {
            assert_ne!(segment_color(i), segment_color(i + 1));
        }
        for c in PALETTE {
            // relative luminance between dark and light backgrounds
            let lin = |v: u8| {
                let v = v as f64 / 255.0;
                if v <= 0.04045 { v / 12.92 } else { ((v + 0.055) / 1.055).powf(2.4) }
            };
            let y = 0.2126 * lin(c[0]) + 0.7152 * lin(c[1]) + 0.0722 * lin(c[2]);
            assert!((0.1..0.75).contains(&y), "{c:?} luminance {y}");
        }
    }
}
