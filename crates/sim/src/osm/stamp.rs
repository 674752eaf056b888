//! Writing the data attribution onto pictures.
//!
//! OpenStreetMap's licence asks for "(c) OpenStreetMap contributors" wherever
//! its data is shown, so every picture rendered from an OSM scene should carry
//! [`crate::world::Scene::attribution`]. [`stamp_attribution`] draws it in the
//! bottom-left corner with a small built-in 5x7 pixel font (no font files),
//! white on a darkened band. The font covers the letters, digits and the
//! punctuation an attribution line needs; other characters draw as blanks.

use image::{Rgb, RgbImage};

/// Glyph width and height in font pixels.
const GLYPH_W: u32 = 5;
const GLYPH_H: u32 = 7;
/// Space between glyphs and around the text (font pixels).
const GAP: u32 = 1;
/// How much the band under the text darkens the picture (0..1 kept).
const BAND_KEEP: f32 = 0.35;

/// 5x7 glyphs, one string of 7 rows of 5 columns each ('#' = ink).
fn glyph(c: char) -> Option<[&'static str; 7]> {
    let g = match c {
        'a' => [
            ".....", ".....", ".###.", "....#", ".####", "#...#", ".####",
        ],
        'b' => [
            "#....", "#....", "####.", "#...#", "#...#", "#...#", "####.",
        ],
        'c' => [
            ".....", ".....", ".####", "#....", "#....", "#....", ".####",
        ],
        'd' => [
            "....#", "....#", ".####", "#...#", "#...#", "#...#", ".####",
        ],
        'e' => [
            ".....", ".....", ".###.", "#...#", "#####", "#....", ".###.",
        ],
        'f' => [
            "..##.", ".#...", "####.", ".#...", ".#...", ".#...", ".#...",
        ],
        'g' => [
            ".....", ".####", "#...#", "#...#", ".####", "....#", ".###.",
        ],
        'h' => [
            "#....", "#....", "####.", "#...#", "#...#", "#...#", "#...#",
        ],
        'i' => [
            "..#..", ".....", ".##..", "..#..", "..#..", "..#..", ".###.",
        ],
        'l' => [
            ".##..", "..#..", "..#..", "..#..", "..#..", "..#..", ".###.",
        ],
        'm' => [
            ".....", ".....", "##.#.", "#.#.#", "#.#.#", "#.#.#", "#.#.#",
        ],
        'n' => [
            ".....", ".....", "####.", "#...#", "#...#", "#...#", "#...#",
        ],
        'o' => [
            ".....", ".....", ".###.", "#...#", "#...#", "#...#", ".###.",
        ],
        'p' => [
            ".....", ".....", "####.", "#...#", "####.", "#....", "#....",
        ],
        'r' => [
            ".....", ".....", "#.##.", "##...", "#....", "#....", "#....",
        ],
        's' => [
            ".....", ".....", ".####", "#....", ".###.", "....#", "####.",
        ],
        't' => [
            ".#...", ".#...", "####.", ".#...", ".#...", ".#..#", "..##.",
        ],
        'u' => [
            ".....", ".....", "#...#", "#...#", "#...#", "#..##", ".##.#",
        ],
        'v' => [
            ".....", ".....", "#...#", "#...#", "#...#", ".#.#.", "..#..",
        ],
        'y' => [
            ".....", "#...#", "#...#", "#...#", ".####", "....#", ".###.",
        ],
        'A' => [
            ".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#",
        ],
        'B' => [
            "####.", "#...#", "#...#", "####.", "#...#", "#...#", "####.",
        ],
        'C' => [
            ".###.", "#...#", "#....", "#....", "#....", "#...#", ".###.",
        ],
        'D' => [
            "####.", "#...#", "#...#", "#...#", "#...#", "#...#", "####.",
        ],
        'E' => [
            "#####", "#....", "#....", "####.", "#....", "#....", "#####",
        ],
        'L' => [
            "#....", "#....", "#....", "#....", "#....", "#....", "#####",
        ],
        'M' => [
            "#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#",
        ],
        'O' => [
            ".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###.",
        ],
        'P' => [
            "####.", "#...#", "#...#", "####.", "#....", "#....", "#....",
        ],
        'S' => [
            ".####", "#....", "#....", ".###.", "....#", "....#", "####.",
        ],
        'T' => [
            "#####", "..#..", "..#..", "..#..", "..#..", "..#..", "..#..",
        ],
        '0' => [
            ".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###.",
        ],
        '1' => [
            "..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###.",
        ],
        '(' => [
            "...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#.",
        ],
        ')' => [
            ".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#...",
        ],
        ',' => [
            ".....", ".....", ".....", ".....", "..##.", "...#.", "..#..",
        ],
        '.' => [
            ".....", ".....", ".....", ".....", ".....", "..##.", "..##.",
        ],
        '-' => [
            ".....", ".....", ".....", ".###.", ".....", ".....", ".....",
        ],
        _ => return None,
    };
    Some(g)
}

/// Whether the built-in font can draw `c` (anything else draws as a blank).
pub fn can_draw(c: char) -> bool {
    c == ' ' || glyph(c).is_some()
}

/// Draws `text` in the bottom-left corner of `img`, at `scale` image pixels
/// per font pixel (at least 1), white on a darkened band. Returns the band's
/// height in pixels (0 when nothing was drawn: empty text or an image too
/// small for the band).
pub fn stamp_text(img: &mut RgbImage, text: &str, scale: u32) -> u32 {
    let s = scale.max(1);
    let n = text.chars().count() as u32;
    if n == 0 {
        return 0;
    }
    let band_h = (GLYPH_H + 2 * GAP) * s;
    let band_w = (n * (GLYPH_W + GAP) + GAP) * s;
    let (w, h) = img.dimensions();
    if band_h > h {
        return 0;
    }
    let y0 = h - band_h;
    for y in y0..h {
        for x in 0..band_w.min(w) {
            let p = img.get_pixel_mut(x, y);
            for ch in p.0.iter_mut() {
                *ch = (*ch as f32 * BAND_KEEP) as u8;
            }
        }
    }
    for (k, c) in text.chars().enumerate() {
        let Some(g) = glyph(c) else { continue };
        let gx = (GAP + k as u32 * (GLYPH_W + GAP)) * s;
        for (row, bits) in g.iter().enumerate() {
            for (col, b) in bits.bytes().enumerate() {
                if b != b'#' {
                    continue;
                }
                for dy in 0..s {
                    for dx in 0..s {
                        let x = gx + col as u32 * s + dx;
                        let y = y0 + (GAP + row as u32) * s + dy;
                        if x < w && y < h {
                            img.put_pixel(x, y, Rgb([255, 255, 255]));
                        }
                    }
                }
            }
        }
    }
    band_h
}

/// Stamps a scene's attribution (if it has one) onto a picture rendered from
/// it, at a scale that suits the picture's width (1x under 400 px, 2x from
/// there). Returns the band height (0 when there is no attribution).
pub fn stamp_attribution(img: &mut RgbImage, attribution: Option<&str>) -> u32 {
    match attribution {
        Some(text) => {
            let scale = if img.width() >= 400 { 2 } else { 1 };
            stamp_text(img, text, scale)
        }
        None => 0,
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::osm::OSM_ATTRIBUTION;

    #[test]
    fn font_covers_the_osm_attribution() {
        for c in OSM_ATTRIBUTION.chars() {
            assert!(can_draw(c), "no glyph for {c:?}");
        }
        for c in "abcdefghilmnoprstuvy ABCDELMOPST01(),.-".chars() {
            let g = glyph(c);
            if c != ' ' {
                let g = g.unwrap();
                assert!(g.iter().all(|r| r.len() == GLYPH_W as usize));
            }
        }
    }

    #[test]
    fn stamp_writes_white_text_on_a_dark_band_bottom_left() {
        let mut img = RgbImage::from_pixel(512, 256, Rgb([100, 150, 100]));
        let band = stamp_attribution(&mut img, Some(OSM_ATTRIBUTION));
        assert_eq!(band, (GLYPH_H + 2 * GAP) * 2);
        let (w, h) = img.dimensions();
        let white = img.pixels().filter(|p| p.0 == [255, 255, 255]).count();
        assert!(white > 300, "only {white} text pixels");
        // The band is dark where there is no ink, the rest untouched.
        assert_eq!(img.get_pixel(0, h - 1).0, [35, 52, 35]);
        assert_eq!(img.get_pixel(w - 1, 0).0, [100, 150, 100]);
        assert_eq!(img.get_pixel(0, h - band - 1).0, [100, 150, 100]);
        // No attribution, no change.
        let mut plain = RgbImage::from_pixel(64, 64, Rgb([9, 9, 9]));
        assert_eq!(stamp_attribution(&mut plain, None), 0);
        assert!(plain.pixels().all(|p| p.0 == [9, 9, 9]));
    }
}
