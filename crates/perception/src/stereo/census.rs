//! The census transform and its Hamming-distance cost volume.
//!
//! A pixel's census signature has one bit per neighbour of its 9x7 window
//! (62 bits): set where the neighbour is darker than the centre. It depends
//! only on the order of intensities, so a gain or offset between the two
//! cameras changes nothing, and the Hamming distance between two signatures
//! is a robust matching cost (Zabih and Woodfill, ECCV 1994); census is the
//! cost the top SGM entries of the Middlebury and KITTI benchmarks build on.
//! Borders replicate the edge pixels.
//!
//! Both loops are written so that the compiler vectorises them (one window
//! offset over a whole row; one pixel's disparities over a contiguous run of
//! right signatures), and run under [`pulp::Arch::dispatch`] so that the AVX2
//! version is picked at run time where the CPU has it.

use pulp::{Arch, Simd, WithSimd};

/// Half the census window's width.
pub const CENSUS_HALF_WIDTH: usize = 4;
/// Half the census window's height.
pub const CENSUS_HALF_HEIGHT: usize = 3;
/// Bits in a signature: the window less its centre.
pub const CENSUS_BITS: u8 = ((2 * CENSUS_HALF_WIDTH + 1) * (2 * CENSUS_HALF_HEIGHT + 1) - 1) as u8;
/// The cost of a disparity that looks outside the right view: the worst.
pub const OUT_OF_VIEW_COST: u8 = CENSUS_BITS;

/// The census signature of every pixel of a `width x height` grey image
/// (row-major). Panics never; an image shorter than `width * height` gives
/// signatures of zeros for the missing pixels.
pub fn census_9x7(gray: &[u8], width: usize, height: usize) -> Vec<u64> {
    let mut out = Vec::new();
    census_9x7_into(gray, width, height, &mut out);
    out
}

/// [`census_9x7`] into `out` (resized to `width * height`), reusing its
/// allocation.
pub fn census_9x7_into(gray: &[u8], width: usize, height: usize, out: &mut Vec<u64>) {
    out.clear();
    out.resize(width * height, 0);
    if gray.len() < width * height || width == 0 || height == 0 {
        return;
    }
    let padded = pad_replicate(gray, width, height);
    Arch::new().dispatch(Census {
        padded: &padded,
        width,
        height,
        out,
    });
}

/// The image with [`CENSUS_HALF_WIDTH`] columns and [`CENSUS_HALF_HEIGHT`]
/// rows of replicated border on each side.
fn pad_replicate(gray: &[u8], width: usize, height: usize) -> Vec<u8> {
    let (hw, hh) = (CENSUS_HALF_WIDTH, CENSUS_HALF_HEIGHT);
    let pw = width + 2 * hw;
    let mut padded = vec![0u8; pw * (height + 2 * hh)];
    for (py, row) in padded.chunks_exact_mut(pw).enumerate() {
        let y = py.saturating_sub(hh).min(height - 1);
        let src = &gray[y * width..(y + 1) * width];
        row[hw..hw + width].copy_from_slice(src);
        let (first, last) = (src[0], src[width - 1]);
        row[..hw].fill(first);
        row[hw + width..].fill(last);
    }
    padded
}

struct Census<'a> {
    padded: &'a [u8],
    width: usize,
    height: usize,
    out: &'a mut [u64],
}

impl WithSimd for Census<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let (hw, hh) = (CENSUS_HALF_WIDTH, CENSUS_HALF_HEIGHT);
        let (w, pw) = (self.width, self.width + 2 * CENSUS_HALF_WIDTH);
        // The bits are gathered 8 window offsets at a time into byte planes
        // (32 pixels a vector instead of 4 for a u64), then each pixel's
        // bytes are shifted into place: offset `i` of the window (row-major,
        // centre skipped) ends at bit `CENSUS_BITS - 1 - i`.
        let mut planes = [const { Vec::new() }; PLANES];
        for p in &mut planes {
            *p = vec![0u8; w];
        }
        for (y, sig) in self.out.chunks_exact_mut(w).enumerate().take(self.height) {
            let centre = &self.padded[(y + hh) * pw + hw..][..w];
            for p in &mut planes {
                p.fill(0);
            }
            let mut offset = 0;
            for dy in 0..=2 * hh {
                for dx in 0..=2 * hw {
                    if dy == hh && dx == hw {
                        continue;
                    }
                    let n = &self.padded[(y + dy) * pw + dx..][..w];
                    let plane = &mut planes[offset / 8];
                    for ((b, &a), &c) in plane.iter_mut().zip(n).zip(centre) {
                        *b = (*b << 1) | u8::from(a < c);
                    }
                    offset += 1;
                }
            }
            let [p0, p1, p2, p3, p4, p5, p6, p7] = &planes;
            let bytes = p0
                .iter()
                .zip(p1)
                .zip(p2)
                .zip(p3)
                .zip(p4)
                .zip(p5)
                .zip(p6)
                .zip(p7);
            // Bits in the last plane, which sits at the bottom.
            let last = u32::from(CENSUS_BITS) - 8 * (PLANES as u32 - 1);
            for (s, (((((((&b0, &b1), &b2), &b3), &b4), &b5), &b6), &b7)) in
                sig.iter_mut().zip(bytes)
            {
                *s = (u64::from(b0) << (last + 48))
                    | (u64::from(b1) << (last + 40))
                    | (u64::from(b2) << (last + 32))
                    | (u64::from(b3) << (last + 24))
                    | (u64::from(b4) << (last + 16))
                    | (u64::from(b5) << (last + 8))
                    | (u64::from(b6) << last)
                    | u64::from(b7);
            }
        }
    }
}

/// Byte planes of a signature: 62 bits in 8 bytes, the last holding 6.
const PLANES: usize = (CENSUS_BITS as usize).div_ceil(8);

/// The matching cost of every left pixel at every disparity `0..num_disp`:
/// `cost[(y * width + x) * num_disp + d]` is the Hamming distance between
/// left signature `(x, y)` and right signature `(x - d, y)`, or
/// [`OUT_OF_VIEW_COST`] where `x < d`.
pub fn cost_volume(
    left: &[u64],
    right: &[u64],
    width: usize,
    height: usize,
    num_disp: usize,
) -> Vec<u8> {
    let mut out = Vec::new();
    cost_volume_into(left, right, width, height, num_disp, &mut out);
    out
}

/// [`cost_volume`] into `out` (resized to `width * height * num_disp`),
/// reusing its allocation; every element is written.
pub fn cost_volume_into(
    left: &[u64],
    right: &[u64],
    width: usize,
    height: usize,
    num_disp: usize,
    out: &mut Vec<u8>,
) {
    out.resize(width * height * num_disp, OUT_OF_VIEW_COST);
    if left.len() < width * height || right.len() < width * height || num_disp == 0 {
        out.fill(OUT_OF_VIEW_COST);
        return;
    }
    Arch::new().dispatch(Costs {
        left,
        right,
        width,
        num_disp,
        out,
    });
}

struct Costs<'a> {
    left: &'a [u64],
    right: &'a [u64],
    width: usize,
    num_disp: usize,
    out: &'a mut [u8],
}

impl WithSimd for Costs<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let (w, nd) = (self.width, self.num_disp);
        // The right row reversed, so that one left pixel's disparities read
        // a contiguous, increasing run: right[x - d] = reversed[w - 1 - x + d].
        let mut reversed = vec![0u64; w];
        let rows = self.left.chunks_exact(w).zip(self.right.chunks_exact(w));
        for ((lrow, rrow), out_row) in rows.zip(self.out.chunks_exact_mut(w * nd)) {
            for (r, &s) in reversed.iter_mut().zip(rrow.iter().rev()) {
                *r = s;
            }
            for (x, (&l, costs)) in lrow.iter().zip(out_row.chunks_exact_mut(nd)).enumerate() {
                let n = nd.min(x + 1);
                let run = &reversed[w - 1 - x..][..n];
                let (seen, unseen) = costs.split_at_mut(n);
                for (c, &r) in seen.iter_mut().zip(run) {
                    *c = (l ^ r).count_ones() as u8;
                }
                unseen.fill(OUT_OF_VIEW_COST);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The census of one pixel, straight from the definition.
    fn census_at(gray: &[u8], w: usize, h: usize, x: usize, y: usize) -> u64 {
        let at = |xx: isize, yy: isize| {
            let xx = xx.clamp(0, w as isize - 1) as usize;
            let yy = yy.clamp(0, h as isize - 1) as usize;
            gray[yy * w + xx]
        };
        let c = gray[y * w + x];
        let mut s = 0u64;
        for dy in -(CENSUS_HALF_HEIGHT as isize)..=CENSUS_HALF_HEIGHT as isize {
            for dx in -(CENSUS_HALF_WIDTH as isize)..=CENSUS_HALF_WIDTH as isize {
                if dx == 0 && dy == 0 {
                    continue;
                }
                s = (s << 1) | u64::from(at(x as isize + dx, y as isize + dy) < c);
            }
        }
        s
    }

    fn texture(w: usize, h: usize, seed: usize) -> Vec<u8> {
        (0..w * h)
            .map(|i| ((i * 2654435761 + seed * 40503) >> 7) as u8)
            .collect()
    }

    #[test]
    fn census_matches_the_definition_at_every_pixel_borders_included() {
        let (w, h) = (23, 11);
        let g = texture(w, h, 1);
        let c = census_9x7(&g, w, h);
        for y in 0..h {
            for x in 0..w {
                assert_eq!(c[y * w + x], census_at(&g, w, h, x, y), "({x}, {y})");
            }
        }
    }

    #[test]
    fn costs_are_hamming_distances_and_out_of_view_is_the_worst() {
        let (w, h, nd) = (40, 3, 16);
        let l = census_9x7(&texture(w, h, 2), w, h);
        let r = census_9x7(&texture(w, h, 3), w, h);
        let cost = cost_volume(&l, &r, w, h, nd);
        for y in 0..h {
            for x in 0..w {
                for d in 0..nd {
                    let want = if d > x {
                        OUT_OF_VIEW_COST
                    } else {
                        (l[y * w + x] ^ r[y * w + x - d]).count_ones() as u8
                    };
                    assert_eq!(cost[(y * w + x) * nd + d], want);
                }
            }
        }
    }

    #[test]
    fn short_input_gives_zeros_not_a_panic() {
        assert!(census_9x7(&[1, 2, 3], 4, 4).iter().all(|&s| s == 0));
        assert!(
            cost_volume(&[0; 3], &[0; 16], 4, 4, 16)
                .iter()
                .all(|&c| c == OUT_OF_VIEW_COST)
        );
    }
}
