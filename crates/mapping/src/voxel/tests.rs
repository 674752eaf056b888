use super::distance::point_box_distance;
use super::*;
use glam::Vec2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::{HashMap, HashSet};

fn map() -> VoxelMap {
    match VoxelMap::new(VoxelMapConfig::default()) {
        Ok(m) => m,
        Err(e) => panic!("default config rejected: {e}"),
    }
}

/// The map's voxel size as the map computes with it (`f64::from` of its
/// `f32` resolution), so that the reference walks the same grid.
const MAP_RES: f64 = 0.1f32 as f64;

/// The voxels whose closed cube the segment meets, by a slab test
/// against every voxel of its bounding box, without the end point's.
fn reference_ray(o: DVec3, e: DVec3, r: f64) -> HashSet<VoxelKey> {
    let ko = key_of(o, r);
    let ke = key_of(e, r);
    let mut out = HashSet::new();
    if ko == ke {
        return out;
    }
    let lo = ko.min(ke);
    let hi = ko.max(ke);
    for z in lo.z..=hi.z {
        for y in lo.y..=hi.y {
            for x in lo.x..=hi.x {
                let k = IVec3::new(x, y, z);
                let bmin = k.as_dvec3() * r;
                let bmax = bmin + DVec3::splat(r);
                let (mut t0, mut t1) = (0.0f64, 1.0f64);
                let d = e - o;
                for a in 0..3 {
                    if d[a].abs() < 1e-15 {
                        if o[a] < bmin[a] || o[a] > bmax[a] {
                            t0 = 2.0;
                        }
                    } else {
                        let ta = (bmin[a] - o[a]) / d[a];
                        let tb = (bmax[a] - o[a]) / d[a];
                        t0 = t0.max(ta.min(tb));
                        t1 = t1.min(ta.max(tb));
                    }
                }
                if t0 <= t1 && k != ke {
                    out.insert(k);
                }
            }
        }
    }
    out
}

/// OctoMap's `computeUpdate` with sets, the reference rays, and one
/// update per voxel: the slow obviously-correct insertion.
fn reference_insert(
    log: &mut HashMap<VoxelKey, f32>,
    origin: Vec3,
    points: &[Vec3],
    max_range: f32,
    r: f64,
) {
    let o = origin.as_dvec3();
    let mut free = HashSet::new();
    let mut occupied = HashSet::new();
    for p in points {
        let p = p.as_dvec3();
        let len = (p - o).length();
        if len <= f64::from(max_range) {
            free.extend(reference_ray(o, p, r));
            occupied.insert(key_of(p, r));
        } else {
            let e = o + (p - o) * (f64::from(max_range) / len);
            free.extend(reference_ray(o, e, r));
        }
    }
    let (hit, miss) = (logit(OCTOMAP_PROB_HIT), logit(OCTOMAP_PROB_MISS));
    let (lo, hi) = (logit(OCTOMAP_CLAMP_MIN), logit(OCTOMAP_CLAMP_MAX));
    for k in free.difference(&occupied) {
        let v = log.entry(*k).or_insert(0.0);
        *v = (*v + miss).max(lo);
    }
    for k in &occupied {
        let v = log.entry(*k).or_insert(0.0);
        *v = (*v + hit).min(hi);
    }
}

fn random_cloud(rng: &mut ChaCha8Rng, n: usize) -> Vec<Vec3> {
    (0..n)
        .map(|_| {
            Vec3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(-1.0..2.0),
            )
        })
        .collect()
}

#[test]
fn the_dda_visits_exactly_the_voxels_the_segment_crosses() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let r = 0.1;
    for _ in 0..300 {
        let o = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let e = DVec3::new(
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
        );
        let mut walked = Vec::new();
        walk_ray(o, e, r, |k| walked.push(k));
        let set: HashSet<_> = walked.iter().copied().collect();
        assert_eq!(set.len(), walked.len(), "a voxel visited twice");
        assert_eq!(set, reference_ray(o, e, r), "ray {o} -> {e}");
        // Consecutive voxels share a face.
        for w in walked.windows(2) {
            assert_eq!((w[1] - w[0]).abs().element_sum(), 1);
        }
    }
}

#[test]
fn insertion_matches_the_set_based_reference_over_several_clouds() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut fast = map();
    let mut slow = HashMap::new();
    for cloud in 0..4 {
        let origin = Vec3::new(0.05 * cloud as f32, -0.1, 0.3);
        let points = random_cloud(&mut rng, 150);
        fast.insert_point_cloud(origin, &points, 3.0);
        reference_insert(&mut slow, origin, &points, 3.0, MAP_RES);
    }
    let fast_known: HashMap<_, _> = fast.known_voxels().map(|(k, _, l)| (k, l)).collect();
    assert_eq!(fast_known.len(), slow.len());
    for (k, l) in &slow {
        let got = fast_known.get(k).copied();
        assert!(
            got.is_some_and(|g| (g - l).abs() < 1e-5),
            "voxel {k}: {got:?} against {l}"
        );
    }
}

/// The map's known voxels and the reference's hold the same voxels with
/// the same log-odds (each voxel gets its updates in the same order in
/// both, so the sums agree to the last bit).
fn same_as_reference(fast: &VoxelMap, slow: &HashMap<VoxelKey, f32>) -> Result<(), String> {
    let fast_known: HashMap<_, _> = fast.known_voxels().map(|(k, _, l)| (k, l)).collect();
    if fast_known.len() != slow.len() {
        return Err(format!(
            "{} voxels known against {}",
            fast_known.len(),
            slow.len()
        ));
    }
    for (k, l) in slow {
        let got = fast_known.get(k).copied();
        if got.map(f32::to_bits) != Some(l.to_bits()) {
            return Err(format!("voxel {k}: {got:?} against {l}"));
        }
    }
    Ok(())
}

#[test]
fn the_cloud_numbers_wrap_without_losing_updates() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut fast = map();
    fast.cloud = u32::MAX - 2;
    let mut slow = HashMap::new();
    for cloud in 0..5 {
        let origin = Vec3::new(0.1, 0.02 * cloud as f32, 0.2);
        let points = random_cloud(&mut rng, 60);
        fast.insert_point_cloud(origin, &points, 3.0);
        reference_insert(&mut slow, origin, &points, 3.0, MAP_RES);
        assert_eq!(same_as_reference(&fast, &slow), Ok(()), "cloud {cloud}");
    }
}

/// `n` points uniform in the cube of half-side `span` round `origin`.
fn cloud_around(rng: &mut ChaCha8Rng, origin: Vec3, n: usize, span: f32) -> Vec<Vec3> {
    (0..n)
        .map(|_| {
            origin
                + Vec3::new(
                    rng.random_range(-span..span),
                    rng.random_range(-span..span),
                    rng.random_range(-span..span),
                )
        })
        .collect()
}

/// The case the property test below found on CI (2026-12-20): a ray that
/// passes 3e-8 m from a voxel edge (its crossings of the two planes at
/// 1.01503396 and 1.01503399 m along it). The reference walked a grid of 0.1 m
/// exactly while the map's is `0.1f32` (0.100000001 m), and the two took
/// the edge on different sides; the reference now uses the map's own.
#[test]
fn a_ray_grazing_a_voxel_edge_equals_the_reference() {
    let (seed, origin, n, span, max_range) = (
        883164061518436508u64,
        Vec3::new(1.6462599, -1.0446123, 0.0),
        22,
        4.061061f32,
        3.0166688f32,
    );
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut fast = map();
    let mut slow = HashMap::new();
    let points = cloud_around(&mut rng, origin, n, span);
    fast.insert_point_cloud(origin, &points, max_range);
    reference_insert(&mut slow, origin, &points, max_range, MAP_RES);
    assert_eq!(same_as_reference(&fast, &slow), Ok(()));
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]

    /// The optimised insertion (per-block walk, block cache, bit sets of
    /// updated voxels) equals OctoMap's algorithm written with hash
    /// sets, voxel for voxel, on random clouds: points on both sides of
    /// block and voxel borders, in one voxel together, beyond the range.
    #[test]
    fn insertion_equals_the_reference_on_random_clouds(
        seed in 0u64..u64::MAX,
        origins in proptest::collection::vec(
            (-2.0f32..2.0, -2.0f32..2.0, -1.0f32..1.5), 1..4),
        n in 1usize..120,
        span in 0.05f32..6.0,
        max_range in 0.5f32..5.0,
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut fast = map();
        let mut slow = HashMap::new();
        for &(x, y, z) in &origins {
            let origin = Vec3::new(x, y, z);
            let points = cloud_around(&mut rng, origin, n, span);
            fast.insert_point_cloud(origin, &points, max_range);
            reference_insert(&mut slow, origin, &points, max_range, MAP_RES);
        }
        proptest::prop_assert_eq!(same_as_reference(&fast, &slow), Ok(()));
    }
}

#[test]
fn each_voxel_is_updated_once_per_cloud_and_hits_win() {
    let mut m = map();
    // Two points in one voxel, and a third whose ray crosses it.
    let pts = [
        Vec3::new(1.01, 0.05, 0.05),
        Vec3::new(1.08, 0.02, 0.03),
        Vec3::new(2.05, 0.05, 0.05),
    ];
    let stats = m.insert_point_cloud(Vec3::new(0.05, 0.05, 0.05), &pts, 10.0);
    assert_eq!(stats.voxels_hit, 2);
    let l = m.log_odds(Vec3::new(1.05, 0.05, 0.05));
    assert!(l.is_some_and(|l| (l - logit(0.7)).abs() < 1e-6), "{l:?}");
    let l = m.log_odds(Vec3::new(0.55, 0.05, 0.05));
    assert!(l.is_some_and(|l| (l - logit(0.4)).abs() < 1e-6), "{l:?}");
    // The voxel behind the first wall, crossed by one ray only.
    assert_eq!(m.state(Vec3::new(1.55, 0.05, 0.05)), VoxelState::Free);
}

#[test]
fn log_odds_clamp_at_octomaps_bounds() {
    let mut m = map();
    let origin = Vec3::new(0.05, 0.05, 0.05);
    for _ in 0..20 {
        m.insert_point_cloud(origin, &[Vec3::new(1.05, 0.05, 0.05)], 10.0);
    }
    let hi = m.log_odds(Vec3::new(1.05, 0.05, 0.05));
    assert!(hi.is_some_and(|l| (l - logit(0.97)).abs() < 1e-5), "{hi:?}");
    let lo = m.log_odds(Vec3::new(0.55, 0.05, 0.05));
    assert!(lo.is_some_and(|l| (l - logit(0.12)).abs() < 1e-5), "{lo:?}");
}

#[test]
fn points_beyond_the_range_clear_space_but_mark_nothing() {
    let mut m = map();
    let origin = Vec3::new(0.05, 0.05, 0.05);
    let stats = m.insert_point_cloud(origin, &[Vec3::new(10.05, 0.05, 0.05)], 2.0);
    assert_eq!((stats.truncated, stats.voxels_hit), (1, 0));
    assert_eq!(m.state(Vec3::new(1.55, 0.05, 0.05)), VoxelState::Free);
    assert_eq!(m.state(Vec3::new(2.55, 0.05, 0.05)), VoxelState::Unknown);
    assert_eq!(m.state(Vec3::new(10.05, 0.05, 0.05)), VoxelState::Unknown);
}

#[test]
fn bad_input_is_skipped_or_refused() {
    let mut m = map();
    let stats = m.insert_point_cloud(
        Vec3::ZERO,
        &[
            Vec3::new(f32::NAN, 0.0, 0.0),
            Vec3::new(f32::INFINITY, 1.0, 0.0),
        ],
        5.0,
    );
    assert_eq!(stats.skipped, 2);
    assert_eq!(m.block_count(), 0);
    for bad in [0.0, -1.0, f32::NAN] {
        let c = VoxelMapConfig {
            resolution_m: bad,
            ..VoxelMapConfig::default()
        };
        assert!(VoxelMap::new(c).is_err());
    }
    let c = VoxelMapConfig {
        prob_hit: 0.3,
        ..VoxelMapConfig::default()
    };
    assert!(matches!(
        VoxelMap::new(c),
        Err(VoxelError::BadSensorModel(_))
    ));
}

/// Distance from the segment to the nearest occupied voxel's cube, by
/// dense sampling of the segment against every occupied voxel.
fn reference_clearance(m: &VoxelMap, a: Vec3, b: Vec3) -> f32 {
    let half = Vec3::splat(0.5 * m.resolution_m());
    let occupied: Vec<Vec3> = m
        .known_voxels()
        .filter(|(_, s, _)| *s == VoxelState::Occupied)
        .map(|(k, _, _)| m.voxel_center(k))
        .collect();
    let samples = 2000;
    (0..=samples)
        .map(|i| a + (b - a) * (i as f32 / samples as f32))
        .flat_map(|p| {
            occupied
                .iter()
                .map(move |c| point_box_distance(p, *c, half))
        })
        .fold(f32::INFINITY, f32::min)
}

#[test]
fn the_swept_sphere_agrees_with_a_sampled_clearance() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut m = map();
    let points = random_cloud(&mut rng, 40);
    m.insert_point_cloud(Vec3::new(0.0, 0.0, 0.5), &points, 10.0);
    let mut decided = 0;
    for _ in 0..200 {
        let a = Vec3::new(
            rng.random_range(-3.0..3.0),
            rng.random_range(-3.0..3.0),
            rng.random_range(-1.0..2.0),
        );
        let b = a + Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-0.5..0.5),
        );
        let radius = rng.random_range(0.0..0.6);
        let clearance = reference_clearance(&m, a, b);
        // The sampling is 1/2000 of the segment: skip grazing cases.
        if (clearance - radius).abs() < 2e-3 {
            continue;
        }
        decided += 1;
        assert_eq!(
            m.segment_collides(a, b, radius),
            clearance <= radius,
            "{a} -> {b}, radius {radius}, clearance {clearance}"
        );
    }
    assert!(decided > 150);
}

#[test]
fn a_long_segment_visits_only_existing_blocks() {
    let mut m = map();
    m.insert_point_cloud(Vec3::ZERO, &[Vec3::new(3.05, 0.05, 0.05)], 10.0);
    let far = Vec3::new(1.0e6, 1.0e6, 1.0e6);
    assert!(m.segment_collides(Vec3::new(3.0, -5.0, 0.0), Vec3::new(3.0, 5.0, 0.0), 0.1));
    // The diagonal through the origin passes 2.5 m from the voxel.
    assert!(!m.segment_collides(far, -far, 0.5));
    assert!(!m.segment_collides(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::ONE, 1.0));
}

#[test]
fn a_column_collides_with_what_stands_beside_its_foot_and_not_with_the_ground() {
    let mut m = map();
    let eye = Vec3::new(-3.0, 0.0, 1.5);
    // A bush's near face, 0.3-0.5 m up in the voxels from x = 0.4 on,
    // 0.38 m from the axis through (0.02, 0); the ground 0.05 m down,
    // under the axis itself.
    let bush: Vec<Vec3> = (0..2)
        .map(|k| Vec3::new(0.38 + 0.05, 0.05, 0.35 + 0.1 * k as f32))
        .collect();
    let ground: Vec<Vec3> = (-3..3)
        .map(|k| Vec3::new(0.1 * k as f32 + 0.05, 0.05, -0.05))
        .collect();
    m.insert_point_cloud(eye, &bush, 10.0);
    m.insert_point_cloud(eye, &ground, 10.0);
    // Down to 0.3 m over the ground the column of 0.4 m meets the bush...
    let axis = Vec2::new(0.02, 0.0);
    assert!(m.column_collides(axis, 0.3, 1.5, 0.4));
    // ... a narrower one, or one above the bush, does not.
    assert!(!m.column_collides(axis, 0.3, 1.5, 0.3));
    assert!(!m.column_collides(axis, 0.6, 1.5, 0.4));
    // The sphere swept until its underside is 0.3 m up passes the bush's
    // top: the rim of the way down it leaves out is what the column adds.
    assert!(!m.segment_collides(axis.extend(1.5), axis.extend(0.7), 0.4));
    // The ground under the axis is below the column's foot.
    assert!(!m.column_collides(Vec2::new(0.0, 0.0), 0.3, 1.5, 0.2));
    assert!(!m.column_collides(Vec2::new(f32::NAN, 0.0), 0.3, 1.5, 0.4));
}
