//! The path recurrence of [`super::sgm`] for `u8` path costs, written with
//! AVX2 instructions: 32 disparities a vector, `vpaddusb`/`vpsubusb`/
//! `vpminub` for the recurrence, `vpmovzxbw` to widen each path into the
//! `u16` sum, and `phminposuw` for a path's minimum over `d`.
//!
//! The compiler's vectorisation of the portable kernel spills its arrays of
//! vectors and splits them into 16-byte halves; this kernel keeps the four
//! paths of a pass in registers. It is picked at run time where the CPU has
//! AVX2 (pulp's `V3`, whose token makes the intrinsics safe to call) and
//! gives the same sums as the portable kernel (a test holds them to it).

use super::sgm::{Kernel, Winner, winner_portable};
use core::arch::x86_64::{__m128i, __m256i};
use pulp::x86::V3;

/// Disparities per vector.
const LANES: usize = 32;

/// The AVX2 kernel; holds the proof that the CPU has AVX2.
#[derive(Debug, Clone, Copy)]
pub(super) struct Avx2U8(pub(super) V3);

impl Kernel<u8> for Avx2U8 {
    #[inline(always)]
    fn step<const K: usize>(
        self,
        cost: &[u8],
        preds: [&[u8]; K],
        pred_mins: [u8; K],
        p1: u8,
        p2s: [u8; K],
        outs: [&mut [u8]; K],
        base: &[u16],
        acc: &mut [u16],
    ) -> [u8; K] {
        let V3 { avx, avx2, .. } = self.0;
        let nd = cost.len();
        // No closures or array maps here: a closure is compiled outside the
        // AVX2 feature set, and the intrinsics inside it are then calls.
        let p1 = avx._mm256_set1_epi8(p1 as i8);
        let mut mins_before = [p1; K];
        let mut jumps = [p1; K];
        let mut same: [&[[u8; LANES]]; K] = [&[]; K];
        let mut below: [&[[u8; LANES]]; K] = [&[]; K];
        let mut above: [&[[u8; LANES]]; K] = [&[]; K];
        let mut outs = outs;
        let mut out_chunks: [&mut [[u8; LANES]]; K] = [(); K].map(|()| &mut [][..]);
        for k in 0..K {
            mins_before[k] = avx._mm256_set1_epi8(pred_mins[k] as i8);
            jumps[k] = avx._mm256_set1_epi8(pred_mins[k].saturating_add(p2s[k]) as i8);
            same[k] = preds[k][1..=nd].as_chunks::<LANES>().0;
            below[k] = preds[k][..nd].as_chunks::<LANES>().0;
            above[k] = preds[k][2..nd + 2].as_chunks::<LANES>().0;
            out_chunks[k] = std::mem::take(&mut outs[k])[1..=nd]
                .as_chunks_mut::<LANES>()
                .0;
        }
        let (costs, _) = cost.as_chunks::<LANES>();
        let (accs, _) = acc.as_chunks_mut::<LANES>();
        let (bases, _) = base.as_chunks::<LANES>();
        let mut mins = [avx._mm256_set1_epi8(-1); K];
        for (j, (c, s)) in costs.iter().zip(accs.iter_mut()).enumerate() {
            let c: __m256i = pulp::cast(*c);
            let [mut lo, mut hi]: [__m256i; 2] = match bases.get(j) {
                Some(b) => pulp::cast(*b),
                None => [avx._mm256_setzero_si256(); 2],
            };
            for k in 0..K {
                let a: __m256i = pulp::cast(same[k][j]);
                let b: __m256i = pulp::cast(below[k][j]);
                let e: __m256i = pulp::cast(above[k][j]);
                let steps = avx2
                    ._mm256_min_epu8(avx2._mm256_adds_epu8(b, p1), avx2._mm256_adds_epu8(e, p1));
                let t = avx2._mm256_min_epu8(avx2._mm256_min_epu8(a, jumps[k]), steps);
                let l = avx2._mm256_adds_epu8(c, avx2._mm256_subs_epu8(t, mins_before[k]));
                out_chunks[k][j] = pulp::cast(l);
                mins[k] = avx2._mm256_min_epu8(mins[k], l);
                let l_lo = avx2._mm256_cvtepu8_epi16(avx._mm256_castsi256_si128(l));
                let l_hi = avx2._mm256_cvtepu8_epi16(avx2._mm256_extracti128_si256::<1>(l));
                lo = avx2._mm256_add_epi16(lo, l_lo);
                hi = avx2._mm256_add_epi16(hi, l_hi);
            }
            *s = pulp::cast([lo, hi]);
        }
        let mut out = [0u8; K];
        for k in 0..K {
            out[k] = horizontal_min(self.0, mins[k]);
        }
        out
    }
}

impl Winner for Avx2U8 {
    #[inline(always)]
    fn winner(self, s: &[u16], keep: u32) -> Option<(usize, u16)> {
        let V3 {
            avx,
            avx2,
            sse2,
            sse4_1,
            ..
        } = self.0;
        let (chunks, rest) = s.as_chunks::<16>();
        if !rest.is_empty() || chunks.is_empty() {
            return winner_portable(s, keep);
        }
        let mut m = avx._mm256_set1_epi16(-1);
        for c in chunks {
            m = avx2._mm256_min_epu16(m, pulp::cast(*c));
        }
        let m = sse4_1._mm_min_epu16(
            avx._mm256_castsi256_si128(m),
            avx2._mm256_extracti128_si256::<1>(m),
        );
        let min = (sse2._mm_cvtsi128_si32(sse4_1._mm_minpos_epu16(m)) & 0xFFFF) as u16;
        let mv = avx._mm256_set1_epi16(min as i16);
        let mut best = None;
        for (j, c) in chunks.iter().enumerate() {
            let hit = avx2._mm256_movemask_epi8(avx2._mm256_cmpeq_epi16(pulp::cast(*c), mv));
            if hit != 0 {
                best = Some(j * 16 + (hit.trailing_zeros() / 2) as usize);
                break;
            }
        }
        let best = best?;
        if keep < 100 {
            // Rivals: `v * keep <= min * 100`, that is `v <= bound`.
            let bound = (u32::from(min) * 100 / keep).min(u32::from(u16::MAX)) as u16;
            let bv = avx._mm256_set1_epi16(bound as i16);
            let mut rivals = 0;
            for c in chunks {
                let v: __m256i = pulp::cast(*c);
                let within = avx2._mm256_cmpeq_epi16(avx2._mm256_min_epu16(v, bv), v);
                rivals += avx2._mm256_movemask_epi8(within).count_ones() / 2;
            }
            let near = s
                .iter()
                .take(best + 2)
                .skip(best.saturating_sub(1))
                .filter(|&&v| v <= bound)
                .count();
            if rivals as usize > near {
                return None;
            }
        }
        Some((best, min))
    }
}

/// The smallest of 32 bytes.
#[inline(always)]
fn horizontal_min(simd: V3, v: __m256i) -> u8 {
    let V3 {
        avx,
        avx2,
        sse2,
        sse4_1,
        ..
    } = simd;
    let x: __m128i = sse2._mm_min_epu8(
        avx._mm256_castsi256_si128(v),
        avx2._mm256_extracti128_si256::<1>(v),
    );
    // Each u16 lane's low byte becomes the smaller of its two bytes and its
    // high byte zero; phminposuw finds the smallest lane.
    let x = sse2._mm_min_epu8(x, sse2._mm_srli_epi16::<8>(x));
    let x = sse4_1._mm_minpos_epu16(x);
    (sse2._mm_cvtsi128_si32(x) & 0xFF) as u8
}
