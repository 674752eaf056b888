//! Dropping weak blobs: a connected patch of a class is kept only when the
//! network is sure of it somewhere.
//!
//! The per-class offsets ([`super::ModelSpec::class_bias`]) move one decision
//! boundary for every pixel alike. For a small class such as vegetation (a
//! bush is 6-11 px across at 256 px) that is two errors pulling against each
//! other: the offset that trims the false bushes the network draws on lawns
//! and in crown shadows also trims the outlines of the real ones. About half
//! of the shipped weights' vegetation errors are each kind (docs/segmenter.md,
//! "What vegetation 0.70 would take"). A blob (an 8-connected patch of pixels
//! whose biased arg-max is the class) is a better unit for the first kind:
//! a real bush has a core where the class wins by a wide margin, a false one
//! mostly does not. So each blob whose largest margin (the class's biased
//! logit minus the best other biased logit, over its pixels) is under the
//! class's [`super::ModelSpec::blob_min_margin`] is given, pixel by pixel, to
//! the best other class; blobs with a sure core are kept whole, outline and
//! all. It is hysteresis thresholding, as in Canny's edge linking: a low
//! threshold (the offset) draws the outline, a high one (this margin) decides
//! whether the blob exists. The margins are fitted on the validation split
//! with the offsets ([`crate::calibrate`]); 0 keeps every blob.

/// No component (a pixel not of the class).
const NONE: u32 = u32::MAX;

/// The 8-connected components of the pixels for which `inside` holds, in a
/// `w x h` row-major grid: a component index per pixel ([`NONE`] outside) and
/// the number of components. Components are numbered in raster order of their
/// first pixel.
pub(crate) fn components(w: usize, h: usize, inside: impl Fn(usize) -> bool) -> (Vec<u32>, usize) {
    let mut comp = vec![NONE; w * h];
    let mut n = 0u32;
    let mut stack: Vec<usize> = Vec::new();
    for start in 0..w * h {
        if comp[start] != NONE || !inside(start) {
            continue;
        }
        comp[start] = n;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (u, v) = ((i % w) as i64, (i / w) as i64);
            for dv in -1..=1i64 {
                for du in -1..=1i64 {
                    let (x, y) = (u + du, v + dv);
                    if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
                        continue;
                    }
                    let j = y as usize * w + x as usize;
                    if comp[j] == NONE && inside(j) {
                        comp[j] = n;
                        stack.push(j);
                    }
                }
            }
        }
        n += 1;
    }
    (comp, n as usize)
}

/// Applies the blob margins to an arg-max `idx` (class per pixel) of planar
/// `logits` (`[classes, h, w]`) under `bias`: for each class `c` with a
/// positive `min_margin[c]`, in class order, every blob of `c` whose largest
/// margin is under it goes to each pixel's best other class.
pub(crate) fn drop_weak_blobs(
    idx: &mut [i64],
    logits: &[f32],
    classes: usize,
    w: usize,
    h: usize,
    bias: &[f32],
    min_margin: &[f32],
) {
    let n = w * h;
    if idx.len() != n || logits.len() < classes * n {
        return;
    }
    let offset = |c: usize| bias.get(c).copied().unwrap_or(0.0);
    for (c, &tau) in min_margin.iter().enumerate().take(classes) {
        if tau.is_nan() || tau <= 0.0 {
            continue;
        }
        let (comp, count) = components(w, h, |i| idx[i] == c as i64);
        if count == 0 {
            continue;
        }
        // Best other class and margin of each pixel of class c.
        let best_other = |i: usize| -> (usize, f32) {
            let mut best = (usize::MAX, f32::NEG_INFINITY);
            for k in (0..classes).filter(|&k| k != c) {
                let v = logits[k * n + i] + offset(k);
                if v > best.1 {
                    best = (k, v);
                }
            }
            best
        };
        let mut max_margin = vec![f32::NEG_INFINITY; count];
        for (i, &k) in comp.iter().enumerate() {
            if k != NONE {
                let m = logits[c * n + i] + offset(c) - best_other(i).1;
                let slot = &mut max_margin[k as usize];
                *slot = slot.max(m);
            }
        }
        for (i, &k) in comp.iter().enumerate() {
            if k != NONE && max_margin[k as usize] < tau {
                idx[i] = best_other(i).0 as i64;
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn components_join_diagonal_neighbours_and_count_separate_patches() {
        // 5 x 3:  X . . X X
        //         . X . . .
        //         . . . . X
        let on = [0usize, 3, 4, 6, 14];
        let (comp, n) = components(5, 3, |i| on.contains(&i));
        assert_eq!(n, 3);
        assert_eq!(comp[0], comp[6], "diagonal neighbours are one blob");
        assert_eq!(comp[3], comp[4]);
        assert_ne!(comp[0], comp[3]);
        assert_ne!(comp[14], comp[3]);
        assert_eq!(comp[1], NONE);
    }

    #[test]
    fn a_blob_without_a_sure_core_goes_to_the_next_best_class_and_a_sure_one_stays_whole() {
        // Two classes on a 6 x 1 strip; class 1 wins at pixels 0-1 (margins
        // 0.2 and 0.3: a weak blob) and at 3-5 (margins 0.1, 2.0, 0.1: a
        // blob with a sure core).
        let (w, h, n) = (6usize, 1usize, 6usize);
        let class0 = [1.0f32, 1.0, 1.0, 1.0, 1.0, 1.0];
        let class1 = [1.2f32, 1.3, 0.0, 1.1, 3.0, 1.1];
        let logits: Vec<f32> = class0.iter().chain(&class1).copied().collect();
        let mut idx: Vec<i64> = (0..n).map(|i| i64::from(class1[i] > class0[i])).collect();
        assert_eq!(idx, vec![1, 1, 0, 1, 1, 1]);
        drop_weak_blobs(&mut idx, &logits, 2, w, h, &[0.0, 0.0], &[0.0, 1.0]);
        assert_eq!(idx, vec![0, 0, 0, 1, 1, 1]);
        // A margin of 0 keeps every blob.
        let mut keep: Vec<i64> = vec![1, 1, 0, 1, 1, 1];
        drop_weak_blobs(&mut keep, &logits, 2, w, h, &[0.0, 0.0], &[0.0, 0.0]);
        assert_eq!(keep, vec![1, 1, 0, 1, 1, 1]);
        // The offsets count: with class 1 pushed down by 0.5 only the core's
        // margin (1.5) is left over 1.0.
        let mut biased: Vec<i64> = vec![0, 0, 0, 0, 1, 0];
        drop_weak_blobs(&mut biased, &logits, 2, w, h, &[0.0, -0.5], &[0.0, 1.6]);
        assert_eq!(biased, vec![0; 6]);
    }
}
