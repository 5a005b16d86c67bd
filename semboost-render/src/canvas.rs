//! An indexed-colour raster (one palette for GIF and PNG) with thick lines, discs and text in
//! the embedded `font8x8` bitmap font.

use font8x8::legacy::BASIC_LEGACY;

/// Palette entries (index → RGB).
pub mod color {
    pub const BACKGROUND: u8 = 0;
    pub const GRID: u8 = 1;
    pub const TEXT: u8 = 2;
    pub const LEFT: u8 = 3;
    pub const RIGHT: u8 = 4;
    pub const CENTER: u8 = 5;
    pub const TRAIL: u8 = 6;
    pub const JOINT: u8 = 7;
    pub const SHADOW: u8 = 8;
    pub const BANNER: u8 = 9;
    pub const AXIS: u8 = 10;
    pub const LEFT_FADED: u8 = 11;
    pub const RIGHT_FADED: u8 = 12;
    pub const CENTER_FADED: u8 = 13;
}

/// RGB triples of the palette, in index order.
pub const PALETTE: [[u8; 3]; 14] = [
    [248, 248, 244], // background
    [214, 214, 208], // grid
    [25, 25, 30],    // text
    [36, 99, 204],   // left side
    [214, 58, 46],   // right side
    [45, 45, 52],    // spine and head
    [16, 150, 96],   // root trail
    [20, 20, 24],    // joints
    [190, 190, 184], // shadow
    [232, 232, 226], // caption banner
    [150, 150, 146], // grid axes
    [160, 185, 230], // faded left
    [235, 168, 160], // faded right
    [170, 170, 176], // faded center
];

/// Flat RGB palette for the GIF encoder.
pub fn palette_rgb() -> Vec<u8> {
    PALETTE.iter().flatten().copied().collect()
}

/// Width and height of one glyph cell at scale 1 (pixels).
pub const GLYPH: u32 = 8;

#[derive(Debug, Clone)]
pub struct Canvas {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<u8>,
}

impl Canvas {
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            pixels: vec![color::BACKGROUND; (width * height) as usize],
        }
    }

    fn set(&mut self, x: i64, y: i64, c: u8) {
        if x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height {
            self.pixels[(y as u32 * self.width + x as u32) as usize] = c;
        }
    }

    pub fn fill_rect(&mut self, x0: i64, y0: i64, w: i64, h: i64, c: u8) {
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                self.set(x, y, c);
            }
        }
    }

    pub fn disc(&mut self, cx: f32, cy: f32, r: f32, c: u8) {
        let r2 = r * r;
        let (x0, x1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
        let (y0, y1) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
                if dx * dx + dy * dy <= r2 {
                    self.set(x, y, c);
                }
            }
        }
    }

    /// A line `width` pixels wide with round caps.
    pub fn line(&mut self, a: [f32; 2], b: [f32; 2], width: f32, c: u8) {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = (dx * dx + dy * dy).sqrt();
        let steps = (len / (width * 0.35).max(0.5)).ceil().max(1.0) as usize;
        let r = (width / 2.0).max(0.5);
        for i in 0..=steps {
            let t = i as f32 / steps as f32;
            self.disc(a[0] + dx * t, a[1] + dy * t, r, c);
        }
    }

    /// Draws `text` with its top-left corner at `(x, y)`, glyphs scaled by `scale`.
    pub fn text(&mut self, x: i64, y: i64, text: &str, scale: u32, c: u8) {
        let s = scale as i64;
        for (i, ch) in text.chars().enumerate() {
            let glyph = BASIC_LEGACY[if (ch as u32) < 128 {
                ch as usize
            } else {
                b'?' as usize
            }];
            let gx = x + i as i64 * GLYPH as i64 * s;
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        self.fill_rect(gx + col * s, y + row as i64 * s, s, s, c);
                    }
                }
            }
        }
    }

    /// Copies `other` into this canvas at `(x, y)`.
    pub fn blit(&mut self, other: &Canvas, x: u32, y: u32) {
        for row in 0..other.height {
            let dst_y = y + row;
            if dst_y >= self.height {
                break;
            }
            for col in 0..other.width.min(self.width.saturating_sub(x)) {
                self.pixels[(dst_y * self.width + x + col) as usize] =
                    other.pixels[(row * other.width + col) as usize];
            }
        }
    }

    /// RGB bytes (for PNG).
    pub fn to_rgb(&self) -> Vec<u8> {
        self.pixels
            .iter()
            .flat_map(|&i| PALETTE[i as usize])
            .collect()
    }
}

/// Splits `text` into lines of at most `max_chars`, at spaces; at most `max_lines` lines (the last
/// one ends in "..." when text was cut).
pub fn wrap(text: &str, max_chars: usize, max_lines: usize) -> Vec<String> {
    let max_chars = max_chars.max(4);
    let mut lines: Vec<String> = Vec::new();
    let mut current = String::new();
    for word in text.split_whitespace() {
        let word: String = word.chars().take(max_chars).collect();
        if !current.is_empty() && current.len() + 1 + word.len() > max_chars {
            lines.push(std::mem::take(&mut current));
        }
        if !current.is_empty() {
            current.push(' ');
        }
        current.push_str(&word);
    }
    if !current.is_empty() {
        lines.push(current);
    }
    if lines.len() > max_lines {
        lines.truncate(max_lines);
        let last = lines.last_mut().expect("max_lines > 0");
        while last.len() + 3 > max_chars {
            last.pop();
        }
        last.push_str("...");
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_breaks_at_spaces_and_marks_cuts() {
        let lines = wrap("a person walks forward and then turns left", 16, 2);
        assert_eq!(lines.len(), 2);
        assert!(lines.iter().all(|l| l.len() <= 16));
        assert!(lines[1].ends_with("..."));
        assert_eq!(wrap("short", 16, 3), vec!["short".to_string()]);
    }

    #[test]
    fn text_draws_glyph_pixels() {
        let mut c = Canvas::new(40, 10);
        c.text(0, 0, "A", 1, color::TEXT);
        assert!(c.pixels.iter().any(|&p| p == color::TEXT));
    }
}
