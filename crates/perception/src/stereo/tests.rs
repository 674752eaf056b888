//! The matcher against slow, obviously-correct references: a straight
//! transcription of the path recurrence over the whole volume, and a plain
//! SAD block matcher on a synthetic scene of textured fronto-parallel planes.

use super::*;
use image::{GrayImage, Luma};

/// A deterministic noise texture on the left view's coordinates.
fn noise(x: i64, y: i64, seed: u64) -> u8 {
    let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ seed.wrapping_mul(0x1656_67B1_9E37_79F9);
    h ^= h >> 29;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 32;
    (h & 0xFF) as u8
}

/// Background plane at disparity `BG`, a rectangle in front at `FG`.
const BG: usize = 6;
const FG: usize = 13;

fn in_front(x: usize, y: usize) -> bool {
    (60..110).contains(&x) && (20..60).contains(&y)
}

/// The left and right views of the two planes and the true left disparity
/// (NaN where the right view cannot see the pixel).
fn two_planes(w: usize, h: usize) -> (GrayImage, GrayImage, Vec<f32>) {
    let surface = |x: usize, y: usize| {
        if in_front(x, y) {
            noise(x as i64, y as i64, 2)
        } else {
            noise(x as i64, y as i64, 1)
        }
    };
    let left = GrayImage::from_fn(w as u32, h as u32, |x, y| {
        Luma([surface(x as usize, y as usize)])
    });
    let right = GrayImage::from_fn(w as u32, h as u32, |xr, y| {
        let (xr, y) = (xr as usize, y as usize);
        let v = if in_front(xr + FG, y) {
            noise((xr + FG) as i64, y as i64, 2)
        } else {
            noise((xr + BG) as i64, y as i64, 1)
        };
        Luma([v])
    });
    let truth = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            if in_front(x, y) {
                FG as f32
            } else if x >= BG && in_front(x - BG + FG, y) {
                f32::NAN
            } else {
                BG as f32
            }
        })
        .collect();
    (left, right, truth)
}

/// The plain block matcher: the sum of absolute differences over a 7x7
/// window, winner takes all, no subpixel.
fn block_match(left: &GrayImage, right: &GrayImage, nd: usize) -> Vec<Option<usize>> {
    const HALF: i64 = 3;
    let (w, h) = (left.width() as i64, left.height() as i64);
    let px = |img: &GrayImage, x: i64, y: i64| i64::from(img.get_pixel(x as u32, y as u32).0[0]);
    let mut out = vec![None; (w * h) as usize];
    for y in HALF..h - HALF {
        for x in HALF + nd as i64..w - HALF {
            let sad = |d: i64| {
                let mut s = 0;
                for dy in -HALF..=HALF {
                    for dx in -HALF..=HALF {
                        s += (px(left, x + dx, y + dy) - px(right, x + dx - d, y + dy)).abs();
                    }
                }
                s
            };
            out[(y * w + x) as usize] = (0..nd as i64).min_by_key(|&d| sad(d)).map(|d| d as usize);
        }
    }
    out
}

/// SGM with the default configuration and 16 disparities.
fn sgm16(left: &GrayImage, right: &GrayImage) -> DisparityMap {
    let config = SgmConfig {
        num_disparities: 16,
        ..SgmConfig::default()
    };
    match match_stereo(left, right, &config) {
        Ok(d) => d,
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn sgm_and_the_block_matcher_agree_on_textured_planes() {
    let (w, h) = (160, 80);
    let (left, right, truth) = two_planes(w, h);
    let sgm = sgm16(&left, &right);
    let bm = block_match(&left, &right, 16);
    let (mut both, mut agree, mut sgm_right) = (0, 0, 0);
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            // Away from the depth edges, where a window straddles two planes.
            let near_edge = (0..=8).any(|k| {
                in_front(x.saturating_sub(k), y) != in_front(x + k, y)
                    || in_front(x, y.saturating_sub(k)) != in_front(x, y + k)
            });
            let (Some(b), t) = (bm[i], truth[i]) else {
                continue;
            };
            if near_edge || !t.is_finite() {
                continue;
            }
            both += 1;
            if let Some(s) = sgm.get(x, y) {
                agree += usize::from((s - b as f32).abs() <= 1.0);
                sgm_right += usize::from((s - t).abs() <= 0.5);
            }
        }
    }
    assert!(both > 7000, "{both}");
    assert!(agree as f64 > 0.98 * both as f64, "{agree} of {both}");
    assert!(
        sgm_right as f64 > 0.98 * both as f64,
        "{sgm_right} of {both}"
    );
}

#[test]
fn occluded_pixels_fail_the_left_right_check() {
    let (w, h) = (160, 80);
    let (left, right, truth) = two_planes(w, h);
    let sgm = sgm16(&left, &right);
    let occluded: Vec<usize> = (0..w * h).filter(|&i| !truth[i].is_finite()).collect();
    let wrong = occluded
        .iter()
        .filter(|&&i| sgm.data[i].is_finite() && (sgm.data[i] - BG as f32).abs() > 1.0)
        .count();
    assert!(!occluded.is_empty());
    assert!(
        (wrong as f64) < 0.2 * occluded.len() as f64,
        "{wrong} of {}",
        occluded.len()
    );
}

/// Hirschmüller's recurrence for one path direction, straight from the
/// formula, over the whole volume in i64.
fn reference_path(
    cost: &[u8],
    gray: &[u8],
    w: usize,
    h: usize,
    nd: usize,
    (dx, dy): (i64, i64),
    config: &SgmConfig,
) -> Vec<i64> {
    let mut l = vec![0i64; w * h * nd];
    let ys: Vec<usize> = if dy >= 0 {
        (0..h).collect()
    } else {
        (0..h).rev().collect()
    };
    let xs: Vec<usize> = if dx >= 0 {
        (0..w).collect()
    } else {
        (0..w).rev().collect()
    };
    for &y in &ys {
        for &x in &xs {
            let p = y * w + x;
            let (px, py) = (x as i64 - dx, y as i64 - dy);
            let inside = px >= 0 && py >= 0 && px < w as i64 && py < h as i64;
            for d in 0..nd {
                let c = i64::from(cost[p * nd + d]);
                l[p * nd + d] = if inside {
                    let q = py as usize * w + px as usize;
                    let prev = &l[q * nd..(q + 1) * nd].to_vec();
                    let m = prev.iter().copied().min().unwrap_or(0);
                    let g = i64::from(gray[p].abs_diff(gray[q]));
                    let s = i64::from(config.p2_edge_step);
                    let p2 = if s == 0 {
                        i64::from(config.p2)
                    } else {
                        (i64::from(config.p2) * s / (s + g)).max(i64::from(config.p1) + 1)
                    };
                    let p1 = i64::from(config.p1);
                    let mut best = prev[d].min(m + p2);
                    if d > 0 {
                        best = best.min(prev[d - 1] + p1);
                    }
                    if d + 1 < nd {
                        best = best.min(prev[d + 1] + p1);
                    }
                    c + best - m
                } else {
                    c
                };
            }
        }
    }
    l
}

fn small_volume() -> (Vec<u8>, Vec<u8>, usize, usize, usize) {
    let (w, h, nd) = (37, 19, 32);
    let gray: Vec<u8> = (0..w * h)
        .map(|i| noise(i as i64, 7, 3) / 4 + 100)
        .collect();
    let cost: Vec<u8> = (0..w * h * nd)
        .map(|i| noise(i as i64, 1, 9) % 63)
        .collect();
    (cost, gray, w, h, nd)
}

#[test]
fn the_aggregation_is_the_recurrence_summed_over_every_path() {
    let (cost, gray, w, h, nd) = small_volume();
    for paths in [AggregationPaths::Four, AggregationPaths::Eight] {
        let config = SgmConfig {
            num_disparities: nd,
            paths,
            ..SgmConfig::default()
        };
        let want = reference_sum(&cost, &gray, w, h, &config);
        let got = sgm::aggregate(&cost, &gray, w, h, &config);
        assert_eq!(mismatches(&got, &want), 0, "{paths:?}");
    }
}

/// The recurrence summed over the paths of `config`, from [`reference_path`].
fn reference_sum(cost: &[u8], gray: &[u8], w: usize, h: usize, config: &SgmConfig) -> Vec<i64> {
    let nd = config.num_disparities;
    let dirs: &[(i64, i64)] = match config.paths {
        AggregationPaths::Four => &[(1, 0), (-1, 0), (0, 1), (0, -1)],
        AggregationPaths::Eight => &[
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (-1, 1),
            (1, -1),
            (-1, -1),
        ],
    };
    let mut want = vec![0i64; w * h * nd];
    for &dir in dirs {
        let l = reference_path(cost, gray, w, h, nd, dir, config);
        for (a, b) in want.iter_mut().zip(&l) {
            *a += b;
        }
    }
    want
}

fn mismatches(got: &[u16], want: &[i64]) -> usize {
    got.iter()
        .zip(want)
        .filter(|(g, w)| i64::from(**g) != **w)
        .count()
}

#[test]
fn u8_and_u16_path_costs_give_the_recurrences_sums() {
    // 32 disparities take the 32-lane u8 kernel (AVX2 where the CPU has
    // it), 48 the 16-lane one; P2 = 193 is the largest for which census
    // costs fit u8 paths (62 + 193 = 255), 194 the smallest that does not.
    let (cost, gray, w, h, _) = small_volume();
    for nd in [16, 32, 48] {
        let cost: Vec<u8> = cost.iter().copied().cycle().take(w * h * nd).collect();
        for (p2, paths) in [
            (100, AggregationPaths::Eight),
            (100, AggregationPaths::Four),
            (193, AggregationPaths::Eight),
            (194, AggregationPaths::Eight),
        ] {
            let config = SgmConfig {
                num_disparities: nd,
                p2,
                paths,
                ..SgmConfig::default()
            };
            let want = reference_sum(&cost, &gray, w, h, &config);
            let max = census::CENSUS_BITS;
            for (lanes, dispatch) in [
                (sgm::Lanes::Auto, true),
                (sgm::Lanes::Auto, false),
                (sgm::Lanes::U16, true),
                (sgm::Lanes::U16, false),
            ] {
                let got = sgm::aggregate_on(&cost, &gray, w, h, &config, max, lanes, dispatch);
                assert_eq!(
                    mismatches(&got, &want),
                    0,
                    "{nd} disparities, P2 {p2}, {paths:?}, {lanes:?}, dispatch {dispatch}"
                );
            }
        }
    }
}

#[test]
fn the_fused_winner_search_equals_select_on_the_summed_volume() {
    let (left, right, _) = two_planes(160, 80);
    let (w, h) = (160, 80);
    for nd in [16, 32, 64] {
        for paths in [AggregationPaths::Four, AggregationPaths::Eight] {
            let config = SgmConfig {
                num_disparities: nd,
                paths,
                ..SgmConfig::default()
            };
            let cl = census::census_9x7(left.as_raw(), w, h);
            let cr = census::census_9x7(right.as_raw(), w, h);
            let cost = census::cost_volume(&cl, &cr, w, h, nd);
            let sum = sgm::aggregate(&cost, left.as_raw(), w, h, &config);
            let want = sgm::select(&sum, w, h, &config);
            let got =
                sgm::aggregate_and_select(&cost, left.as_raw(), w, h, &config, &mut Vec::new());
            let bits = |d: &DisparityMap| d.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want), "{nd} disparities, {paths:?}");
        }
    }
}

#[test]
fn a_reused_matcher_gives_what_a_fresh_one_does() {
    let (left, right, _) = two_planes(160, 80);
    let (small_left, small_right, _) = two_planes(96, 48);
    let config = SgmConfig {
        num_disparities: 16,
        ..SgmConfig::default()
    };
    let mut matcher = match StereoMatcher::new(config.clone()) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    };
    let bits = |d: Result<DisparityMap, StereoError>| match d {
        Ok(d) => d.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        Err(e) => panic!("{e}"),
    };
    for (l, r) in [
        (&left, &right),
        (&small_left, &small_right),
        (&left, &right),
    ] {
        assert_eq!(
            bits(matcher.match_pair(l, r)),
            bits(match_stereo(l, r, &config))
        );
    }
}

#[test]
fn luma_is_bt601_rounded_at_every_pixel() {
    let img = image::RgbImage::from_fn(17, 5, |x, y| {
        image::Rgb([
            noise(x.into(), y.into(), 1),
            noise(x.into(), y.into(), 2),
            noise(x.into(), y.into(), 3),
        ])
    });
    let gray = to_gray(&img);
    for (x, y, p) in img.enumerate_pixels() {
        let [r, g, b] = p.0.map(u32::from);
        let want = ((299 * r + 587 * g + 114 * b + 500) / 1000) as u8;
        assert_eq!(gray.get_pixel(x, y).0[0], want, "({x}, {y})");
    }
}

#[test]
fn bad_pairs_and_configs_are_refused() {
    let a = GrayImage::new(40, 30);
    let b = GrayImage::new(41, 30);
    assert!(matches!(
        match_stereo(&a, &b, &SgmConfig::default()),
        Err(StereoError::BadPair { .. })
    ));
    for bad in [
        SgmConfig {
            num_disparities: 20,
            ..SgmConfig::default()
        },
        SgmConfig {
            p2: 3,
            ..SgmConfig::default()
        },
        SgmConfig {
            uniqueness_percent: 100,
            ..SgmConfig::default()
        },
    ] {
        assert!(matches!(
            match_stereo(&a, &a, &bad),
            Err(StereoError::BadConfig(_))
        ));
    }
    // A blank pair is matched without a panic, and nothing in it is placed
    // nearer than infinity: where every disparity costs the same, the left
    // border (which sees only small disparities) tips the paths to 0.
    let d = match match_stereo(&a, &a, &SgmConfig::default()) {
        Ok(d) => d,
        Err(e) => panic!("{e}"),
    };
    assert_eq!((d.width, d.height), (40, 30));
    assert!(
        d.data
            .iter()
            .all(|v| !v.is_finite() || *v < cloud::MIN_DISPARITY_PX)
    );
}
