//! Semi-global aggregation of the cost volume and the winner-takes-all
//! selection with its subpixel, uniqueness and left-right tests.
//!
//! Along each path `r` the aggregated cost is Hirschmüller's recurrence
//! `L(p, d) = C(p, d) + min(L(p-r, d), L(p-r, d±1) + P1, min_k L(p-r, k) + P2)`
//! minus `min_k L(p-r, k)`, which never exceeds `C_max + P2`. Two passes over
//! the image cover the paths: top-down (left, up, up-left, up-right) and
//! bottom-up, mirrored (right, down, down-right, down-left). Each keeps one
//! row of `L` per vertical or diagonal path and computes all of its paths
//! for a pixel at once, so the pixel's costs are loaded once and its paths
//! are summed in registers: the first pass writes the sum of its paths (the
//! only full-size buffer), the second adds its own to one row of that and
//! hands the row to the winner search while it is still in cache.
//!
//! Path costs are `u8` where they fit, that is where `C_max + P2 <= 255`
//! (census costs with the default `P2 = 100`), and `u16` otherwise; the sums
//! are `u16` (8 paths of `C_max + P2` fit for `P2 <= MAX_P2`). Both types
//! give the same sums, since no value on a path ever reaches the type's
//! limit (a test holds them to each other). The recurrence works on 32 (or
//! 16) disparities at a time in fixed-size arrays with saturating adds and
//! mins, which is what AVX2's `vpaddusb`/`vpminub` do: the passes run under
//! [`pulp::Arch::dispatch`], compiled for AVX2 and for the baseline and
//! picked at run time; the tests run the same code without the dispatch and
//! hold the two to each other.

use super::census::CENSUS_BITS;
use super::{AggregationPaths, DISPARITY_LANES, DisparityMap, SgmConfig};
use pulp::{Arch, Simd, WithSimd};

/// Disparities per vector of `u8` path costs (AVX2's 32 byte lanes).
const U8_LANES: usize = 32;
/// Bits for the disparity in the left-right check (at most 256 disparities).
const INDEX_BITS: u32 = 8;

/// The costs summed over every path: `sum[(y * width + x) * num_disp + d]`.
/// Costs above [`CENSUS_BITS`] are accepted (the path costs then use `u16`).
pub fn aggregate(
    cost: &[u8],
    gray: &[u8],
    width: usize,
    height: usize,
    config: &SgmConfig,
) -> Vec<u16> {
    let max_cost = cost.iter().copied().max().unwrap_or(0);
    aggregate_on(
        cost,
        gray,
        width,
        height,
        config,
        max_cost,
        Lanes::Auto,
        true,
    )
}

/// Which representation of the path costs [`aggregate_on`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Lanes {
    /// `u8` where the costs and `P2` allow it, else `u16`.
    Auto,
    /// `u16` always (the tests' reference for the `u8` version).
    #[cfg_attr(not(test), allow(dead_code))]
    U16,
}

/// [`aggregate`] for costs of at most `max_cost`, in the representation of
/// `lanes`, under the CPU dispatch or (`dispatch == false`, the tests'
/// reference for it) compiled for the baseline CPU only.
#[allow(clippy::too_many_arguments)]
pub(crate) fn aggregate_on(
    cost: &[u8],
    gray: &[u8],
    width: usize,
    height: usize,
    config: &SgmConfig,
    max_cost: u8,
    lanes: Lanes,
    dispatch: bool,
) -> Vec<u16> {
    let nd = config.num_disparities;
    let mut sum = vec![0u16; width * height * nd];
    let mut partial = Vec::new();
    let sink = VolumeSink {
        row: width * nd,
        sum: &mut sum,
    };
    run_passes(
        cost,
        gray,
        width,
        height,
        config,
        max_cost,
        lanes,
        dispatch,
        &mut partial,
        sink,
    );
    sum
}

/// The disparity of every pixel from the census costs of the pair
/// (`cost[(y * width + x) * num_disp + d]`, each at most [`CENSUS_BITS`]):
/// the aggregation and, row by row as the second pass finishes it, the
/// winner search of [`select`]. `partial` holds the first pass's sums; its
/// allocation is reused from one call to the next.
pub fn aggregate_and_select(
    cost: &[u8],
    gray: &[u8],
    width: usize,
    height: usize,
    config: &SgmConfig,
    partial: &mut Vec<u16>,
) -> DisparityMap {
    let nd = config.num_disparities;
    let mut out = DisparityMap::invalid(width, height);
    if nd == 0 || nd > 1 << INDEX_BITS {
        return out;
    }
    let sink = SelectSink {
        width,
        nd,
        config,
        winners: RowWinners::new(width),
        out: &mut out.data,
    };
    run_passes(
        cost,
        gray,
        width,
        height,
        config,
        CENSUS_BITS,
        Lanes::Auto,
        true,
        partial,
        sink,
    );
    out
}

/// What the second pass does with each image row's summed costs
/// (`totals[x * num_disp + d]`), rows bottom to top.
trait RowSink {
    fn row(&mut self, winner: impl Winner, y: usize, totals: &[u16]);
}

/// Copies the rows into the summed volume.
struct VolumeSink<'a> {
    row: usize,
    sum: &'a mut [u16],
}

impl RowSink for VolumeSink<'_> {
    #[inline(always)]
    fn row(&mut self, _winner: impl Winner, y: usize, totals: &[u16]) {
        if let Some(dst) = self.sum.get_mut(y * self.row..(y + 1) * self.row) {
            dst.copy_from_slice(totals);
        }
    }
}

/// Runs the winner search of [`select`] on each row.
struct SelectSink<'a> {
    width: usize,
    nd: usize,
    config: &'a SgmConfig,
    winners: RowWinners,
    out: &'a mut [f32],
}

impl RowSink for SelectSink<'_> {
    #[inline(always)]
    fn row(&mut self, winner: impl Winner, y: usize, totals: &[u16]) {
        let w = self.width;
        if let Some(row_out) = self.out.get_mut(y * w..(y + 1) * w) {
            select_row(
                winner,
                totals,
                self.nd,
                self.config,
                &mut self.winners,
                row_out,
            );
        }
    }
}

/// Runs both passes and hands each image row's summed costs to `sink`.
/// Does nothing if the volume is shorter than the image.
#[allow(clippy::too_many_arguments)]
fn run_passes(
    cost: &[u8],
    gray: &[u8],
    width: usize,
    height: usize,
    config: &SgmConfig,
    max_cost: u8,
    lanes: Lanes,
    dispatch: bool,
    partial: &mut Vec<u16>,
    sink: impl RowSink,
) {
    let nd = config.num_disparities;
    let fits = cost.len() >= width * height * nd && gray.len() >= width * height;
    if !fits || width == 0 || height == 0 || nd == 0 || !nd.is_multiple_of(DISPARITY_LANES) {
        return;
    }
    // Every element is written by the first pass before it is read.
    partial.resize(width * height * nd, 0);
    let job = Job {
        cost,
        gray,
        partial,
        width,
        height,
        nd,
        pen: Penalties::new(config.p1, config.p2, config.p2_edge_step),
        sink,
    };
    let small = u16::from(max_cost) + config.p2 <= u16::from(u8::MAX);
    let diagonals = config.paths == AggregationPaths::Eight;
    if lanes == Lanes::Auto && small && nd.is_multiple_of(U8_LANES) {
        #[cfg(target_arch = "x86_64")]
        if dispatch && let Some(simd) = pulp::x86::V3::try_new() {
            let kernel = super::sgm_avx2::Avx2U8(simd);
            // The front camera's 32 and Middlebury's 64 disparities get a
            // build of their own, with every loop over `d` of fixed length.
            macro_rules! go {
                ($k:literal, $nd:literal) => {
                    Simd::vectorize(simd, Passes::<_, u8, _, $k, $nd>::new(job, kernel))
                };
            }
            match (diagonals, nd) {
                (true, 32) => go!(4, 32),
                (true, 64) => go!(4, 64),
                (true, _) => go!(4, 0),
                (false, 32) => go!(2, 32),
                (false, 64) => go!(2, 64),
                (false, _) => go!(2, 0),
            }
            return;
        }
        run_portable::<u8, _, U8_LANES>(job, diagonals, dispatch);
    } else if small {
        run_portable::<u8, _, DISPARITY_LANES>(job, diagonals, dispatch);
    } else {
        run_portable::<u16, _, DISPARITY_LANES>(job, diagonals, dispatch);
    }
}

/// The passes with the portable kernel of `N` lanes, under the CPU dispatch
/// or on the baseline.
fn run_portable<T: PathCost, F: RowSink, const N: usize>(
    job: Job<'_, F>,
    diagonals: bool,
    dispatch: bool,
) {
    fn go<T: PathCost, F: RowSink, const N: usize, const K: usize>(
        job: Job<'_, F>,
        dispatch: bool,
    ) {
        let op = Passes::<_, T, _, K, 0>::new(job, Portable::<N>);
        if dispatch {
            Arch::new().dispatch(op);
        } else {
            op.with_simd(pulp::Scalar::new());
        }
    }
    if diagonals {
        go::<T, F, N, 4>(job, dispatch);
    } else {
        go::<T, F, N, 2>(job, dispatch);
    }
}

struct Job<'a, F> {
    cost: &'a [u8],
    gray: &'a [u8],
    partial: &'a mut [u16],
    width: usize,
    height: usize,
    nd: usize,
    pen: Penalties,
    sink: F,
}

/// The winner search of one pixel, in the same instruction set as the
/// aggregation that feeds it.
pub(super) trait Winner: Copy {
    /// The cheapest disparity of one pixel's summed costs `s` (the smallest
    /// on a tie) and its cost; `None` where a disparity more than one away
    /// costs at most `100 / keep` times as much (`keep` in 1..=100; 100
    /// turns the test off).
    fn winner(self, s: &[u16], keep: u32) -> Option<(usize, u16)>;
}

/// The computation of one pixel of `K` paths: [`step`] with `T` path costs.
pub(super) trait Kernel<T>: Winner {
    /// The recurrence for every disparity of `K` paths at one pixel; writes
    /// each path's `L` into `outs` (padded like `preds`), their sum plus
    /// `base` (the first pass's sum; empty in the first pass) into `acc`,
    /// and returns each path's minimum.
    #[allow(clippy::too_many_arguments)]
    fn step<const K: usize>(
        self,
        cost: &[u8],
        preds: [&[T]; K],
        pred_mins: [T; K],
        p1: T,
        p2s: [T; K],
        outs: [&mut [T]; K],
        base: &[u16],
        acc: &mut [u16],
    ) -> [T; K];
}

/// [`step`] in plain Rust on `N` disparities at a time (the compiler
/// vectorises it for whatever the dispatch enabled).
#[derive(Debug, Clone, Copy)]
struct Portable<const N: usize>;

impl<const N: usize> Winner for Portable<N> {
    #[inline(always)]
    fn winner(self, s: &[u16], keep: u32) -> Option<(usize, u16)> {
        winner_portable(s, keep)
    }
}

/// [`Winner::winner`] in plain Rust.
#[inline(always)]
pub(super) fn winner_portable(s: &[u16], keep: u32) -> Option<(usize, u16)> {
    let min = s.iter().fold(u16::MAX, |a, &b| a.min(b));
    let best = s.iter().position(|&v| v == min)?;
    if keep < 100 {
        // A tie far from the winner (a blank wall's zero costs included) is
        // no unique winner: a rival is a disparity more than one from the
        // winner with `v * keep <= min * 100`.
        let bound = u32::from(min) * 100 / keep;
        let rivals = s.iter().filter(|&&v| u32::from(v) <= bound).count();
        let near = s
            .iter()
            .take(best + 2)
            .skip(best.saturating_sub(1))
            .filter(|&&v| u32::from(v) <= bound)
            .count();
        if rivals > near {
            return None;
        }
    }
    Some((best, min))
}

impl<T: PathCost, const N: usize> Kernel<T> for Portable<N> {
    #[inline(always)]
    fn step<const K: usize>(
        self,
        cost: &[u8],
        preds: [&[T]; K],
        pred_mins: [T; K],
        p1: T,
        p2s: [T; K],
        outs: [&mut [T]; K],
        base: &[u16],
        acc: &mut [u16],
    ) -> [T; K] {
        step::<T, N, K>(cost, preds, pred_mins, p1, p2s, outs, base, acc)
    }
}

/// Both passes with path costs of type `T`, the kernel `Kn`, `K` paths a
/// pass (2 or 4) and `ND` disparities (0: the job's, known at run time only).
struct Passes<'a, F, T, Kn, const K: usize, const ND: usize> {
    job: Job<'a, F>,
    kernel: Kn,
    _cost: std::marker::PhantomData<T>,
}

impl<'a, F, T, Kn, const K: usize, const ND: usize> Passes<'a, F, T, Kn, K, ND> {
    fn new(job: Job<'a, F>, kernel: Kn) -> Self {
        Self {
            job,
            kernel,
            _cost: std::marker::PhantomData,
        }
    }
}

impl<F: RowSink, T: PathCost, Kn: Kernel<T>, const K: usize, const ND: usize> WithSimd
    for Passes<'_, F, T, Kn, K, ND>
{
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let Job {
            cost,
            gray,
            partial,
            width,
            height,
            nd,
            pen,
            mut sink,
        } = self.job;
        let kernel = self.kernel;
        let mut state = PassState::<T, K>::new(width, nd);
        state.run::<_, F, false, ND>(kernel, cost, gray, height, &pen, partial, None);
        state.reset();
        let mut totals = vec![0u16; width * nd];
        let finish = Some((&partial[..], &mut sink));
        state.run::<_, F, true, ND>(kernel, cost, gray, height, &pen, &mut totals, finish);
    }
}

/// A path cost: `u8` or `u16`, with the saturating arithmetic of the
/// recurrence.
pub(super) trait PathCost: Copy + Ord + std::fmt::Debug + 'static {
    /// The padding around a path's row of costs: `L(d - 1)` at `d = 0` and
    /// `L(d + 1)` at the last disparity never win.
    const UNREACHABLE: Self;
    const ZERO: Self;
    /// A penalty, saturated to the type.
    fn from_penalty(p: u16) -> Self;
    fn from_cost(c: u8) -> Self;
    fn sat_add(self, other: Self) -> Self;
    fn sat_sub(self, other: Self) -> Self;
    fn widen(self) -> u16;
}

impl PathCost for u8 {
    const UNREACHABLE: Self = u8::MAX;
    const ZERO: Self = 0;
    #[inline(always)]
    fn from_penalty(p: u16) -> Self {
        p.min(u16::from(u8::MAX)) as u8
    }
    #[inline(always)]
    fn from_cost(c: u8) -> Self {
        c
    }
    #[inline(always)]
    fn sat_add(self, other: Self) -> Self {
        self.saturating_add(other)
    }
    #[inline(always)]
    fn sat_sub(self, other: Self) -> Self {
        self.saturating_sub(other)
    }
    #[inline(always)]
    fn widen(self) -> u16 {
        u16::from(self)
    }
}

impl PathCost for u16 {
    const UNREACHABLE: Self = u16::MAX;
    const ZERO: Self = 0;
    #[inline(always)]
    fn from_penalty(p: u16) -> Self {
        p
    }
    #[inline(always)]
    fn from_cost(c: u8) -> Self {
        u16::from(c)
    }
    #[inline(always)]
    fn sat_add(self, other: Self) -> Self {
        self.saturating_add(other)
    }
    #[inline(always)]
    fn sat_sub(self, other: Self) -> Self {
        self.saturating_sub(other)
    }
    #[inline(always)]
    fn widen(self) -> u16 {
        self
    }
}

/// The penalties, with `P2` tabulated by the intensity step between a pixel
/// and its predecessor (a division per pixel and path costs more than the
/// recurrence itself).
struct Penalties {
    p1: u16,
    p2: u16,
    p2_by_step: [u16; 256],
}

impl Penalties {
    fn new(p1: u16, p2: u16, edge_step: u16) -> Self {
        let mut p2_by_step = [p2; 256];
        if edge_step > 0 {
            let s = u32::from(edge_step);
            for (g, v) in p2_by_step.iter_mut().enumerate() {
                let p = u32::from(p2) * s / (s + g as u32);
                *v = (p as u16).max(p1 + 1);
            }
        }
        Self { p1, p2, p2_by_step }
    }

    /// `P2` across an intensity step of `g` grey levels:
    /// `max(P1 + 1, P2 s / (s + g))` for the edge step `s`.
    #[inline(always)]
    fn p2_across(&self, a: u8, b: u8) -> u16 {
        self.p2_by_step[usize::from(a.abs_diff(b))]
    }
}

/// One row of a path's costs, padded: `[UNREACHABLE, L(0) .. L(nd-1),
/// UNREACHABLE]` per pixel, and each pixel's minimum over `d`.
#[derive(Debug, Clone)]
struct PathRow<T> {
    costs: Vec<T>,
    mins: Vec<T>,
}

impl<T: PathCost> PathRow<T> {
    fn new(width: usize, nd: usize) -> Self {
        let mut costs = vec![T::ZERO; width * (nd + 2)];
        for px in costs.chunks_exact_mut(nd + 2) {
            px[0] = T::UNREACHABLE;
            px[nd + 1] = T::UNREACHABLE;
        }
        Self {
            costs,
            mins: vec![T::ZERO; width],
        }
    }
}

/// The state of one pass of `K` paths: the previous and current rows of the
/// up, up-left and up-right paths (in the pass's own orientation; only
/// "up" with `K == 2`), and the previous pixel of the horizontal path.
struct PassState<T, const K: usize> {
    width: usize,
    nd: usize,
    prev: Vec<PathRow<T>>,
    cur: Vec<PathRow<T>>,
    horizontal: [Vec<T>; 2],
    /// A path's start: a predecessor of zero cost everywhere.
    start: Vec<T>,
}

impl<T: PathCost, const K: usize> PassState<T, K> {
    fn new(width: usize, nd: usize) -> Self {
        let rows = K - 1;
        let row = PathRow::new(width, nd);
        let start = PathRow::new(1, nd).costs;
        Self {
            width,
            nd,
            prev: vec![row.clone(); rows],
            cur: vec![row; rows],
            horizontal: [start.clone(), start.clone()],
            start,
        }
    }

    fn reset(&mut self) {
        let nd = self.nd;
        for r in self.prev.iter_mut().chain(self.cur.iter_mut()) {
            for px in r.costs.chunks_exact_mut(nd + 2) {
                px[1..=nd].fill(T::ZERO);
            }
            r.mins.fill(T::ZERO);
        }
    }

    /// Runs the `K` paths of one pass over the image, writing the sum of
    /// its paths for each pixel into `out`. Without `MIRROR` the pass walks
    /// the image from the top-left corner and `out` is the whole volume.
    /// With `MIRROR` it walks from the bottom-right corner, so its "up" is
    /// the image's down and its "left" the image's right; `out` holds one
    /// row (`out[x * nd + d]` in image columns) to which the first pass's
    /// sums (`finish.0`) are added, and each row goes to the sink
    /// (`finish.1`) when it is done.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn run<Kn: Kernel<T>, Sk: RowSink, const MIRROR: bool, const ND: usize>(
        &mut self,
        kernel: Kn,
        cost: &[u8],
        gray: &[u8],
        height: usize,
        pen: &Penalties,
        out: &mut [u16],
        mut finish: Option<(&[u16], &mut Sk)>,
    ) {
        // A constant where the caller knows it (`ND > 0`), so that every
        // slice of one pixel's disparities has a length known at compile time.
        let (w, nd) = (self.width, if ND > 0 { ND } else { self.nd });
        let dp = nd + 2;
        let p1 = T::from_penalty(pen.p1);
        let p2_start = T::from_penalty(pen.p2);
        for py in 0..height {
            let y = if MIRROR { height - 1 - py } else { py };
            let row_gray = &gray[y * w..(y + 1) * w];
            let prev_gray = if py == 0 {
                row_gray
            } else if MIRROR {
                &gray[(y + 1) * w..(y + 2) * w]
            } else {
                &gray[(y - 1) * w..y * w]
            };
            let mut h_min = T::ZERO;
            for px in 0..w {
                let x = if MIRROR { w - 1 - px } else { px };
                let p = y * w + x;
                let c = &cost[p * nd..(p + 1) * nd];
                let acc = if MIRROR {
                    &mut out[x * nd..(x + 1) * nd]
                } else {
                    &mut out[p * nd..(p + 1) * nd]
                };
                let g = row_gray[x];
                // The image column of the pass's column `q` on the previous row.
                let col = |q: usize| if MIRROR { w - 1 - q } else { q };
                let start = &self.start[..];
                let [hp, hc] = &mut self.horizontal;
                let mut preds: [&[T]; K] = [start; K];
                let mut pred_mins = [T::ZERO; K];
                let mut p2s = [p2_start; K];
                if px > 0 {
                    preds[0] = &hp[..];
                    pred_mins[0] = h_min;
                    p2s[0] = T::from_penalty(pen.p2_across(g, row_gray[col(px - 1)]));
                }
                let from = [Some(px), px.checked_sub(1), (px + 1 < w).then_some(px + 1)];
                for k in 1..K {
                    if let Some(q) = from[k - 1]
                        && py > 0
                    {
                        let r = &self.prev[k - 1];
                        preds[k] = &r.costs[q * dp..(q + 1) * dp];
                        pred_mins[k] = r.mins[q];
                        p2s[k] = T::from_penalty(pen.p2_across(g, prev_gray[col(q)]));
                    }
                }
                let mut outs: [&mut [T]; K] = std::array::from_fn(|_| &mut [][..]);
                let mut rest = self.cur.iter_mut();
                outs[0] = &mut hc[..];
                for o in outs.iter_mut().skip(1) {
                    if let Some(r) = rest.next() {
                        *o = &mut r.costs[px * dp..(px + 1) * dp];
                    }
                }
                let base = match &finish {
                    Some((partial, _)) => &partial[p * nd..(p + 1) * nd],
                    None => &[][..],
                };
                let mins = kernel.step::<K>(c, preds, pred_mins, p1, p2s, outs, base, acc);
                h_min = mins[0];
                for (r, &m) in self.cur.iter_mut().zip(&mins[1..]) {
                    r.mins[px] = m;
                }
                std::mem::swap(hp, hc);
            }
            std::mem::swap(&mut self.prev, &mut self.cur);
            if MIRROR && let Some((_, sink)) = finish.as_mut() {
                sink.row(kernel, y, out);
            }
        }
    }
}

/// One pixel of `K` paths: the recurrence for every disparity, `N` at a
/// time; writes each path's `L` into `outs` (padded like `preds`), their sum
/// plus `base` (empty for none) into `acc`, and returns each path's minimum.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn step<T: PathCost, const N: usize, const K: usize>(
    cost: &[u8],
    preds: [&[T]; K],
    pred_mins: [T; K],
    p1: T,
    p2s: [T; K],
    outs: [&mut [T]; K],
    base: &[u16],
    acc: &mut [u16],
) -> [T; K] {
    let nd = cost.len();
    let jumps: [T; K] = std::array::from_fn(|k| pred_mins[k].sat_add(p2s[k]));
    let (costs, _) = cost.as_chunks::<N>();
    let same: [&[[T; N]]; K] = preds.map(|p| p[1..=nd].as_chunks::<N>().0);
    let below: [&[[T; N]]; K] = preds.map(|p| p[..nd].as_chunks::<N>().0);
    let above: [&[[T; N]]; K] = preds.map(|p| p[2..nd + 2].as_chunks::<N>().0);
    let outs: [&mut [[T; N]]; K] = outs.map(|o| o[1..=nd].as_chunks_mut::<N>().0);
    let (accs, _) = acc.as_chunks_mut::<N>();
    let (bases, _) = base.as_chunks::<N>();
    let mut mins = [[T::UNREACHABLE; N]; K];
    for (j, (c, s)) in costs.iter().zip(accs.iter_mut()).enumerate() {
        let mut total = bases.get(j).copied().unwrap_or([0; N]);
        for k in 0..K {
            let (a, b, e) = (&same[k][j], &below[k][j], &above[k][j]);
            let o = &mut outs[k][j];
            for i in 0..N {
                let t = a[i]
                    .min(b[i].sat_add(p1))
                    .min(e[i].sat_add(p1))
                    .min(jumps[k]);
                let l = T::from_cost(c[i]).sat_add(t.sat_sub(pred_mins[k]));
                o[i] = l;
                mins[k][i] = mins[k][i].min(l);
                total[i] = total[i].saturating_add(l.widen());
            }
        }
        *s = total;
    }
    mins.map(|m| m.iter().fold(T::UNREACHABLE, |a, &b| a.min(b)))
}

/// The winners of one image row found so far: the right view's cheapest
/// left winner at each column, and each left pixel's winner.
struct RowWinners {
    right_cost: Vec<u16>,
    right_disp: Vec<u16>,
    best: Vec<u16>,
}

/// No right-view winner yet.
const NO_MATCH: u16 = u16::MAX;

impl RowWinners {
    fn new(width: usize) -> Self {
        Self {
            right_cost: vec![u16::MAX; width],
            right_disp: vec![NO_MATCH; width],
            best: vec![NO_MATCH; width],
        }
    }
}

/// The winner of every pixel's summed costs, with the subpixel refinement,
/// the uniqueness test and the left-right check of `config` (invalid pixels
/// are NaN). The right view's winner at `x_r` is the disparity of the
/// cheapest left winner that lands on `x_r` (OpenCV's StereoSGBM does the
/// same: it needs no second pass over the cost volume).
pub fn select(sum: &[u16], width: usize, height: usize, config: &SgmConfig) -> DisparityMap {
    let nd = config.num_disparities;
    let mut out = DisparityMap::invalid(width, height);
    if sum.len() < width * height * nd || nd == 0 || nd > 1 << INDEX_BITS || width == 0 {
        return out;
    }
    let mut winners = RowWinners::new(width);
    for (row_sum, row_out) in sum
        .chunks_exact(width * nd)
        .zip(out.data.chunks_exact_mut(width))
    {
        select_row(
            Portable::<DISPARITY_LANES>,
            row_sum,
            nd,
            config,
            &mut winners,
            row_out,
        );
    }
    out
}

/// [`select`] for one row: `row_sum[x * nd + d]`, written into `row_out`.
#[inline(always)]
fn select_row(
    winner: impl Winner,
    row_sum: &[u16],
    nd: usize,
    config: &SgmConfig,
    winners: &mut RowWinners,
    row_out: &mut [f32],
) {
    let keep = 100 - u32::from(config.uniqueness_percent);
    let RowWinners {
        right_cost,
        right_disp,
        best: best_row,
    } = winners;
    right_cost.fill(u16::MAX);
    right_disp.fill(NO_MATCH);
    best_row.fill(NO_MATCH);
    for (x, (s, o)) in row_sum.chunks_exact(nd).zip(row_out.iter_mut()).enumerate() {
        // Disparities that look inside the right view.
        let n = nd.min(x + 1);
        let s = &s[..n];
        let found = if n == nd {
            winner.winner(s, keep)
        } else {
            winner_portable(s, keep)
        };
        let Some((best, min)) = found else {
            continue;
        };
        best_row[x] = best as u16;
        let xr = x - best;
        if right_cost[xr] > min {
            right_cost[xr] = min;
            right_disp[xr] = best as u16;
        }
        let mut d = best as f32;
        if config.subpixel && best > 0 && best + 1 < n {
            let (sm, s0, sp) = (
                f32::from(s[best - 1]),
                f32::from(s[best]),
                f32::from(s[best + 1]),
            );
            let curvature = (sm + sp - 2.0 * s0).max(1.0);
            d += (sm - sp) / (2.0 * curvature);
        }
        *o = d;
    }
    if let Some(max_diff) = config.lr_max_diff {
        for (x, o) in row_out.iter_mut().enumerate() {
            let best = best_row[x];
            if best == NO_MATCH {
                continue;
            }
            let r = right_disp[x - best as usize];
            if r == NO_MATCH || r.abs_diff(best) > max_diff {
                *o = f32::NAN;
            }
        }
    }
}
