//! Speckle filtering: small islands of disparity are invalidated.
//!
//! Mismatches in SGM come in small connected patches (a stretch of wrong
//! disparity on a textureless wall, a blob at an occlusion edge) whose
//! disparity differs from their surroundings. The filter finds the
//! 4-connected components of valid pixels whose neighbours differ by at most
//! a range, and invalidates every component smaller than a window, as
//! OpenCV's `filterSpeckles` does.

use super::DisparityMap;

/// Invalidates (sets to NaN) every 4-connected patch of fewer than `window`
/// valid pixels whose neighbours differ by at most `range_px`.
///
/// The flood fill runs on a copy of the map with a border of invalid pixels,
/// so that a pixel's four neighbours are always at `p ± 1` and `p ± stride`:
/// no bounds checks and no division to find a pixel's column.
pub fn filter_speckles(disparity: &mut DisparityMap, window: usize, range_px: f32) {
    let (w, h) = (disparity.width, disparity.height);
    if window == 0 || w == 0 || h == 0 || disparity.data.len() != w * h {
        return;
    }
    let stride = w + 2;
    let mut padded = vec![f32::NAN; stride * (h + 2)];
    for (dst, src) in padded
        .chunks_exact_mut(stride)
        .skip(1)
        .zip(disparity.data.chunks_exact(w))
    {
        dst[1..=w].copy_from_slice(src);
    }
    // Invalid pixels (the border included) never join a patch: mark them
    // seen from the start.
    let mut seen: Vec<bool> = padded.iter().map(|d| !d.is_finite()).collect();
    let mut stack = Vec::new();
    let mut members = Vec::new();
    for seed in 0..padded.len() {
        if seen[seed] {
            continue;
        }
        seen[seed] = true;
        stack.push(seed);
        members.clear();
        while let Some(p) = stack.pop() {
            members.push(p);
            let d = padded[p];
            for q in [p - 1, p + 1, p - stride, p + stride] {
                if !seen[q] && (padded[q] - d).abs() <= range_px {
                    seen[q] = true;
                    stack.push(q);
                }
            }
        }
        if members.len() < window {
            for &p in &members {
                // Back to the unpadded map: row p / stride - 1, column p % stride - 1.
                let (y, x) = (p / stride - 1, p % stride - 1);
                if let Some(v) = disparity.data.get_mut(y * w + x) {
                    *v = f32::NAN;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The flood fill on the map itself, neighbours found by row and
    /// column: the plain version the padded one must equal.
    fn reference_filter(disparity: &mut DisparityMap, window: usize, range_px: f32) {
        let (w, h) = (disparity.width, disparity.height);
        let data = &mut disparity.data;
        let mut seen = vec![false; w * h];
        for seed in 0..w * h {
            if seen[seed] || !data[seed].is_finite() {
                continue;
            }
            seen[seed] = true;
            let mut stack = vec![seed];
            let mut members = Vec::new();
            while let Some(p) = stack.pop() {
                members.push(p);
                let (x, y) = (p % w, p / w);
                let neighbours = [
                    (x > 0).then(|| p - 1),
                    (x + 1 < w).then(|| p + 1),
                    (y > 0).then(|| p - w),
                    (y + 1 < h).then(|| p + w),
                ];
                for q in neighbours.into_iter().flatten() {
                    if !seen[q] && data[q].is_finite() && (data[q] - data[p]).abs() <= range_px {
                        seen[q] = true;
                        stack.push(q);
                    }
                }
            }
            if members.len() < window {
                for &p in &members {
                    data[p] = f32::NAN;
                }
            }
        }
    }

    #[test]
    fn the_padded_fill_equals_the_plain_one_on_random_maps() {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for (w, h) in [(1, 1), (1, 9), (13, 1), (37, 23), (64, 48)] {
            for _ in 0..20 {
                let data = (0..w * h)
                    .map(|_| match next() % 10 {
                        0 => f32::NAN,
                        k => (k % 4) as f32 * 1.5 + (next() % 100) as f32 * 0.01,
                    })
                    .collect();
                let map = DisparityMap {
                    width: w,
                    height: h,
                    data,
                };
                let window = (next() % 12) as usize;
                let (mut fast, mut slow) = (map.clone(), map);
                filter_speckles(&mut fast, window, 1.0);
                if window > 0 {
                    reference_filter(&mut slow, window, 1.0);
                }
                let bits =
                    |d: &DisparityMap| d.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&fast), bits(&slow), "{w}x{h}, window {window}");
            }
        }
    }

    #[test]
    fn small_islands_go_and_large_patches_stay() {
        let (w, h) = (20, 10);
        let mut d = DisparityMap {
            width: w,
            height: h,
            data: vec![10.0; w * h],
        };
        // A 2x2 island of 30 in a sea of 10, and an invalid column.
        for (x, y) in [(5, 5), (6, 5), (5, 6), (6, 6)] {
            d.data[y * w + x] = 30.0;
        }
        for y in 0..h {
            d.data[y * w + 12] = f32::NAN;
        }
        filter_speckles(&mut d, 5, 1.0);
        assert!(d.get(5, 5).is_none() && d.get(6, 6).is_none());
        assert_eq!(d.get(0, 0), Some(10.0));
        assert_eq!(d.get(19, 9), Some(10.0));
        // A smooth ramp is one patch, however far its ends are apart.
        let mut ramp = DisparityMap {
            width: w,
            height: 1,
            data: (0..w).map(|x| x as f32 * 0.9).collect(),
        };
        filter_speckles(&mut ramp, 20, 1.0);
        assert_eq!(ramp.valid_count(), w);
    }
}
