//! A tiny built-in bitmap font (5×7 capitals, digits and punctuation) to draw labels and
//! captions onto 8-bit sRGB pictures, with no system font. Lower case is drawn as capitals;
//! a character the font lacks is drawn as `?`. Glyphs are drawn at an integer `scale`
//! (one font pixel = `scale × scale` picture pixels), with a one-font-pixel dark shadow so
//! that text reads on any background.

/// Glyph width and height in font pixels.
pub const GLYPH: (u32, u32) = (5, 7);
/// The advance from one character to the next, font pixels (one column of space).
pub const ADVANCE: u32 = 6;

/// The rows of a glyph, top to bottom, bit 4 the leftmost column (the one font of every
/// picture: figure captions and the charts of `render::chart`).
pub(crate) fn glyph(c: char) -> [u8; 7] {
    match c.to_ascii_uppercase() {
        'A' => [0x0E, 0x11, 0x11, 0x11, 0x1F, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        ' ' => [0; 7],
        '.' => [0, 0, 0, 0, 0, 0x0C, 0x0C],
        ',' => [0, 0, 0, 0, 0x0C, 0x04, 0x08],
        ':' => [0, 0x0C, 0x0C, 0, 0x0C, 0x0C, 0],
        ';' => [0, 0x0C, 0x0C, 0, 0x0C, 0x04, 0x08],
        '(' => [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02],
        ')' => [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08],
        '[' => [0x0E, 0x08, 0x08, 0x08, 0x08, 0x08, 0x0E],
        ']' => [0x0E, 0x02, 0x02, 0x02, 0x02, 0x02, 0x0E],
        '-' | '–' | '—' | '−' => [0, 0, 0, 0x1F, 0, 0, 0],
        '+' => [0, 0x04, 0x04, 0x1F, 0x04, 0x04, 0],
        '=' => [0, 0, 0x1F, 0, 0x1F, 0, 0],
        '/' => [0, 0x01, 0x02, 0x04, 0x08, 0x10, 0],
        '\'' | '’' => [0x04, 0x04, 0x08, 0, 0, 0, 0],
        '_' => [0, 0, 0, 0, 0, 0, 0x1F],
        '!' => [0x04, 0x04, 0x04, 0x04, 0x04, 0, 0x04],
        '*' | '×' => [0, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0],
        '%' => [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03],
        '<' => [0x02, 0x04, 0x08, 0x10, 0x08, 0x04, 0x02],
        '>' => [0x08, 0x04, 0x02, 0x01, 0x02, 0x04, 0x08],
        _ => [0x0E, 0x11, 0x01, 0x02, 0x04, 0, 0x04],
    }
}

/// The width in picture pixels of `text` drawn at `scale`.
pub fn text_width(text: &str, scale: u32) -> u32 {
    let n = text.chars().count() as u32;
    if n == 0 { 0 } else { (n * ADVANCE - 1) * scale }
}

/// The height in picture pixels of a line drawn at `scale` (shadow included).
pub fn line_height(scale: u32) -> u32 {
    (GLYPH.1 + 1) * scale
}

/// Draws `text` with its top-left corner at `(x, y)` onto `rgb` (`RGBRGB…` 8-bit rows,
/// `width` pixels wide), in colour `ink` over a shadow of colour `shadow` one font pixel
/// down and right. Pixels outside the picture are skipped.
pub fn draw_text(
    rgb: &mut [u8],
    width: u32,
    (x, y): (i64, i64),
    scale: u32,
    text: &str,
    ink: [u8; 3],
    shadow: Option<[u8; 3]>,
) {
    let height = (rgb.len() / 3 / width.max(1) as usize) as i64;
    let s = scale as i64;
    let mut put = |px: i64, py: i64, c: [u8; 3]| {
        if px >= 0 && py >= 0 && px < width as i64 && py < height {
            let i = (py as usize * width as usize + px as usize) * 3;
            rgb[i..i + 3].copy_from_slice(&c);
        }
    };
    let layers: &[(i64, Option<[u8; 3]>)] = &[(s, shadow), (0, Some(ink))];
    for &(off, colour) in layers {
        let Some(c) = colour else { continue };
        for (k, ch) in text.chars().enumerate() {
            let rows = glyph(ch);
            let gx = x + k as i64 * ADVANCE as i64 * s + off;
            for (r, bits) in rows.iter().enumerate() {
                for col in 0..GLYPH.0 as i64 {
                    if bits & (0x10 >> col) == 0 {
                        continue;
                    }
                    for dy in 0..s {
                        for dx in 0..s {
                            put(gx + col * s + dx, y + off + r as i64 * s + dy, c);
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

    #[test]
    fn every_printable_ascii_character_but_a_few_has_its_own_glyph() {
        let unknown = glyph('\u{1}');
        let own: Vec<char> = (' '..='~').filter(|&c| glyph(c) != unknown).collect();
        // Letters (both cases), digits, space and the punctuation the captions use.
        for c in "AZaz09 .,:;()[]-+=/'_!*%<>".chars() {
            assert!(own.contains(&c), "{c}");
        }
        // No two capitals or digits share a glyph.
        let set: Vec<[u8; 7]> = ('A'..='Z').chain('0'..='9').map(glyph).collect();
        for (i, a) in set.iter().enumerate() {
            assert!(set[i + 1..].iter().all(|b| b != a));
        }
    }

    #[test]
    fn drawn_text_covers_its_width_and_no_more() {
        let (w, h) = (64u32, 16u32);
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        draw_text(&mut rgb, w, (1, 1), 1, "HH", [255; 3], None);
        let lit: Vec<(u32, u32)> = (0..w * h)
            .filter(|&i| rgb[i as usize * 3] == 255)
            .map(|i| (i % w, i / w))
            .collect();
        let max_x = lit.iter().map(|p| p.0).max().unwrap();
        let max_y = lit.iter().map(|p| p.1).max().unwrap();
        assert_eq!(max_x, text_width("HH", 1)); // columns 1..=11
        assert_eq!(max_y, 7);
        // H has 17 lit font pixels.
        assert_eq!(lit.len(), 2 * 17);
    }
}
