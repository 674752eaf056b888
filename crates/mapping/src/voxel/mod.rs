//! A sparse 3D occupancy map of hashed voxel blocks, updated from point clouds
//! with OctoMap's log-odds sensor model.
//!
//! What it is: space is cut into cubic voxels of [`VoxelMapConfig::resolution_m`]
//! (voxel `k` along an axis spans `[k r, (k + 1) r)`, the same keys as OctoMap's
//! `coordToKey`), grouped into blocks of 8x8x8 voxels. Only blocks that a
//! measurement touched exist; they live in one `Vec` and a hash map from block
//! coordinate to index finds them (the Bonxai/OpenVDB layout rather than a
//! pointer octree: a lookup is one hash and two shifts, and a ray walks
//! neighbouring voxels of the same block without any lookup at all).
//!
//! Why: the front-door stage maps the house from the stereo camera at several
//! hertz on one core, beside everything else. OctoMap's `insertPointCloud`
//! spends seconds of CPU on one 320x240 cloud at 0.1 m, mostly in its key sets
//! and its tree descents; a flat block store with a bit per voxel for "this
//! cloud has updated it" does the same update in a fraction of it.
//!
//! The update is OctoMap's: every voxel a ray crosses, from the sensor origin
//! up to (not including) the voxel of its end point, is observed free; the
//! end point's voxel is observed occupied; a point farther than the maximum
//! range casts a free ray to that range and marks nothing occupied. Within one
//! cloud each voxel is updated once, and occupied wins over free, as in
//! OctoMap's `computeUpdate`: [`VoxelMap::insert_point_cloud`] first marks the
//! end points, setting each voxel's bit in its block's set of voxels updated
//! by this cloud, and the rays then skip every voxel whose bit is set. A hit
//! adds `logit(0.7)`, a miss
//! `logit(0.4)`, and the value is clamped to `[logit(0.12), logit(0.97)]`.
//!
//! ```
//! use doorstep_mapping::voxel::{VoxelMap, VoxelMapConfig, VoxelState};
//! use glam::Vec3;
//!
//! let mut map = VoxelMap::new(VoxelMapConfig::default()).unwrap();
//! // A wall 5 m ahead of the sensor, a point every 10 cm.
//! let wall: Vec<Vec3> = (0..20)
//!     .flat_map(|i| (0..20).map(move |j| Vec3::new(5.02, -0.95 + 0.1 * i as f32, 0.05 + 0.1 * j as f32)))
//!     .collect();
//! map.insert_point_cloud(Vec3::new(0.0, 0.0, 1.0), &wall, 25.0);
//! assert_eq!(map.state(Vec3::new(5.05, 0.05, 1.05)), VoxelState::Occupied);
//! assert_eq!(map.state(Vec3::new(2.55, 0.05, 1.05)), VoxelState::Free);
//! assert_eq!(map.state(Vec3::new(-3.0, 0.0, 1.0)), VoxelState::Unknown);
//! assert!(map.segment_collides(Vec3::new(0.0, 0.0, 1.0), Vec3::new(8.0, 0.0, 1.0), 0.3));
//! assert!(!map.segment_collides(Vec3::new(0.0, 0.0, 1.0), Vec3::new(3.0, 0.0, 1.0), 0.3));
//! ```

use glam::{DVec3, IVec3, Vec3};
use rustc_hash::FxHashMap;

/// OctoMap's default probability that a voxel holding an end point is occupied.
pub const OCTOMAP_PROB_HIT: f32 = 0.7;
/// OctoMap's default probability that a voxel a ray crosses is occupied.
pub const OCTOMAP_PROB_MISS: f32 = 0.4;
/// OctoMap's default lower clamping probability.
pub const OCTOMAP_CLAMP_MIN: f32 = 0.12;
/// OctoMap's default upper clamping probability.
pub const OCTOMAP_CLAMP_MAX: f32 = 0.97;
/// OctoMap's default occupancy threshold (a voxel at or above it is occupied).
pub const OCTOMAP_OCCUPANCY_THRESHOLD: f32 = 0.5;
/// The resolution the front-door stage maps at (m).
pub const DEFAULT_RESOLUTION_M: f32 = 0.1;

/// log2 of the block side: blocks are 8x8x8 voxels.
const BLOCK_SHIFT: i32 = 3;
/// Voxels along one side of a block.
const BLOCK_SIDE: i32 = 1 << BLOCK_SHIFT;
/// Voxels in one block.
const BLOCK_VOXELS: usize = (BLOCK_SIDE * BLOCK_SIDE * BLOCK_SIDE) as usize;
/// The number of no cloud (the map's before its first).
const NO_CLOUD: u32 = 0;
/// Iterations of the ternary search for a segment's closest approach to a
/// voxel: each keeps 2/3 of the interval, so 60 leave 3e-11 of the segment.
const CLOSEST_APPROACH_ITERATIONS: usize = 60;

/// Why a voxel map could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VoxelError {
    /// The resolution is not a positive finite number.
    #[error("the voxel resolution is {0} m: it must be a finite number > 0 (0.1 m is usual)")]
    BadResolution(f32),
    /// A probability of the sensor model is outside (0, 1) or out of order.
    #[error(
        "the sensor model needs 0 < clamp_min <= miss < 0.5 < hit <= clamp_max < 1 and \
         clamp_min <= threshold <= clamp_max, got {0}; OctoMap's defaults are 0.12/0.4/0.7/0.97/0.5"
    )]
    BadSensorModel(String),
}

/// The resolution and the sensor model of a [`VoxelMap`]. `Default` is
/// OctoMap's sensor model at [`DEFAULT_RESOLUTION_M`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VoxelMapConfig {
    /// Edge of a voxel (m).
    pub resolution_m: f32,
    /// Probability of occupancy after a hit.
    pub prob_hit: f32,
    /// Probability of occupancy after a miss.
    pub prob_miss: f32,
    /// Lowest probability a voxel keeps.
    pub clamp_min: f32,
    /// Highest probability a voxel keeps.
    pub clamp_max: f32,
    /// A voxel whose probability is at or above this is occupied.
    pub occupancy_threshold: f32,
}

impl Default for VoxelMapConfig {
    fn default() -> Self {
        Self {
            resolution_m: DEFAULT_RESOLUTION_M,
            prob_hit: OCTOMAP_PROB_HIT,
            prob_miss: OCTOMAP_PROB_MISS,
            clamp_min: OCTOMAP_CLAMP_MIN,
            clamp_max: OCTOMAP_CLAMP_MAX,
            occupancy_threshold: OCTOMAP_OCCUPANCY_THRESHOLD,
        }
    }
}

impl VoxelMapConfig {
    /// Checks the resolution and the order of the probabilities.
    pub fn validate(&self) -> Result<(), VoxelError> {
        if !(self.resolution_m.is_finite() && self.resolution_m > 0.0) {
            return Err(VoxelError::BadResolution(self.resolution_m));
        }
        let ordered = 0.0 < self.clamp_min
            && self.clamp_min <= self.prob_miss
            && self.prob_miss < 0.5
            && 0.5 < self.prob_hit
            && self.prob_hit <= self.clamp_max
            && self.clamp_max < 1.0
            && self.clamp_min <= self.occupancy_threshold
            && self.occupancy_threshold <= self.clamp_max;
        if !ordered {
            return Err(VoxelError::BadSensorModel(format!("{self:?}")));
        }
        Ok(())
    }
}

/// log(p / (1 - p)).
fn logit(p: f32) -> f32 {
    (p / (1.0 - p)).ln()
}

/// What the map says about a voxel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum VoxelState {
    /// No measurement has reached it.
    Unknown,
    /// Observed, below the occupancy threshold.
    Free,
    /// Observed, at or above the occupancy threshold.
    Occupied,
}

/// The integer coordinate of a voxel: voxel `k` spans `[k r, (k + 1) r)` along
/// each axis (OctoMap's key minus its offset of 2^15).
pub type VoxelKey = IVec3;

/// What one [`VoxelMap::insert_point_cloud`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct InsertStats {
    /// Points given.
    pub points: usize,
    /// Points that were not finite (skipped).
    pub skipped: usize,
    /// Points beyond the maximum range (a free ray to the range, no hit).
    pub truncated: usize,
    /// Voxels updated as occupied.
    pub voxels_hit: usize,
    /// Voxels updated as free.
    pub voxels_missed: usize,
}

/// Words of a bit set with one bit per voxel of a block.
const BLOCK_WORDS: usize = BLOCK_VOXELS / 64;

/// 8x8x8 voxels, x fastest: their log-odds, which of them were ever
/// observed, and which the cloud `updated_cloud` has updated. A ray that
/// crosses a voxel this cloud already updated (most of them, near the
/// sensor) reads one bit of a 64-byte set that stays in cache rather than
/// the voxel itself.
#[derive(Debug, Clone)]
struct Block {
    log_odds: [f32; BLOCK_VOXELS],
    observed: [u64; BLOCK_WORDS],
    updated: [u64; BLOCK_WORDS],
    updated_cloud: u32,
}

impl Block {
    fn new() -> Box<Self> {
        Box::new(Self {
            log_odds: [0.0; BLOCK_VOXELS],
            observed: [0; BLOCK_WORDS],
            updated: [0; BLOCK_WORDS],
            updated_cloud: NO_CLOUD,
        })
    }

    fn is_observed(&self, i: usize) -> bool {
        self.observed
            .get(i / 64)
            .is_some_and(|w| w & (1 << (i % 64)) != 0)
    }

    /// Makes `cloud` the one whose updates `updated` holds.
    #[inline(always)]
    fn enter(&mut self, cloud: u32) {
        if self.updated_cloud != cloud {
            self.updated = [0; BLOCK_WORDS];
            self.updated_cloud = cloud;
        }
    }

    /// Marks voxel `i` observed and updated by the entered cloud; says
    /// whether it was not yet (the update is then the caller's to do).
    #[inline(always)]
    fn first_update(&mut self, i: usize) -> bool {
        let (w, bit) = (i / 64, 1u64 << (i % 64));
        let (Some(updated), Some(observed)) = (self.updated.get_mut(w), self.observed.get_mut(w))
        else {
            return false;
        };
        if *updated & bit != 0 {
            return false;
        }
        *updated |= bit;
        *observed |= bit;
        true
    }
}

/// How far the voxel index inside a block moves for a step of one voxel
/// along x, y and z.
const LOCAL_STRIDE: [i32; 3] = [1, BLOCK_SIDE, BLOCK_SIDE * BLOCK_SIDE];

/// The block holding a voxel and the voxel's index inside it.
fn split_key(key: VoxelKey) -> (IVec3, usize) {
    let block = key >> BLOCK_SHIFT;
    let local = key & (BLOCK_SIDE - 1);
    let index = ((local.z << (2 * BLOCK_SHIFT)) | (local.y << BLOCK_SHIFT) | local.x) as usize;
    (block, index)
}

/// A sparse voxel occupancy map; see the module documentation.
#[derive(Debug, Clone)]
pub struct VoxelMap {
    config: VoxelMapConfig,
    log_hit: f32,
    log_miss: f32,
    log_min: f32,
    log_max: f32,
    log_threshold: f32,
    // Boxed so that a growing map moves pointers, not 2 kB blocks.
    #[allow(clippy::vec_box)]
    blocks: Vec<Box<Block>>,
    index: FxHashMap<IVec3, u32>,
    /// A direct-mapped cache in front of `index`, by a hash of the block
    /// key: neighbouring rays cross the same blocks, and a hit costs one
    /// comparison instead of a hash-map probe. Blocks are never removed, so
    /// an entry never goes stale.
    recent: Vec<([i32; 3], u32)>,
    /// The number of the cloud being inserted (the stamp it leaves).
    cloud: u32,
}

impl VoxelMap {
    /// An empty map (every voxel unknown).
    pub fn new(config: VoxelMapConfig) -> Result<Self, VoxelError> {
        config.validate()?;
        Ok(Self {
            config,
            log_hit: logit(config.prob_hit),
            log_miss: logit(config.prob_miss),
            log_min: logit(config.clamp_min),
            log_max: logit(config.clamp_max),
            log_threshold: logit(config.occupancy_threshold),
            blocks: Vec::new(),
            index: FxHashMap::default(),
            recent: vec![(NO_BLOCK, 0); RECENT_BLOCKS],
            cloud: NO_CLOUD,
        })
    }

    /// The configuration the map was made with.
    pub fn config(&self) -> &VoxelMapConfig {
        &self.config
    }

    /// Edge of a voxel (m).
    pub fn resolution_m(&self) -> f32 {
        self.config.resolution_m
    }

    /// Blocks allocated (each 8x8x8 voxels).
    pub fn block_count(&self) -> usize {
        self.blocks.len()
    }

    /// The key of the voxel holding `p` (computed in f64, as OctoMap does).
    pub fn key(&self, p: Vec3) -> VoxelKey {
        let r = f64::from(self.config.resolution_m);
        key_of(p.as_dvec3(), r)
    }

    /// The centre of a voxel (m).
    pub fn voxel_center(&self, key: VoxelKey) -> Vec3 {
        (key.as_vec3() + Vec3::splat(0.5)) * self.config.resolution_m
    }

    /// The log-odds of the voxel holding `p`; `None` if it is unknown.
    pub fn log_odds(&self, p: Vec3) -> Option<f32> {
        self.log_odds_at(self.key(p))
    }

    /// The log-odds of a voxel; `None` if it is unknown.
    pub fn log_odds_at(&self, key: VoxelKey) -> Option<f32> {
        let (b, i) = split_key(key);
        let block = self.blocks.get(*self.index.get(&b)? as usize)?;
        block.is_observed(i).then(|| block.log_odds[i])
    }

    /// Occupied, free or unknown at the point `p`.
    pub fn state(&self, p: Vec3) -> VoxelState {
        self.state_at(self.key(p))
    }

    /// Occupied, free or unknown at a voxel.
    pub fn state_at(&self, key: VoxelKey) -> VoxelState {
        match self.log_odds_at(key) {
            None => VoxelState::Unknown,
            Some(l) => self.classify(l),
        }
    }

    fn classify(&self, log_odds: f32) -> VoxelState {
        if log_odds >= self.log_threshold {
            VoxelState::Occupied
        } else {
            VoxelState::Free
        }
    }

    /// Every observed voxel with its state and log-odds, block by block.
    pub fn known_voxels(&self) -> impl Iterator<Item = (VoxelKey, VoxelState, f32)> + '_ {
        self.index.iter().flat_map(move |(&b, &bi)| {
            let block = self.blocks.get(bi as usize);
            (0..BLOCK_VOXELS).filter_map(move |i| {
                let block = block?;
                if !block.is_observed(i) {
                    return None;
                }
                let l = block.log_odds[i];
                let i = i as i32;
                let local = IVec3::new(
                    i & (BLOCK_SIDE - 1),
                    (i >> BLOCK_SHIFT) & (BLOCK_SIDE - 1),
                    i >> (2 * BLOCK_SHIFT),
                );
                Some(((b << BLOCK_SHIFT) + local, self.classify(l), l))
            })
        })
    }

    /// Starts a new cloud: a number no block's updates carry yet.
    fn next_cloud(&mut self) -> u32 {
        if self.cloud == u32::MAX {
            // After 4 billion clouds: start numbering anew.
            for block in &mut self.blocks {
                block.updated_cloud = NO_CLOUD;
            }
            self.cloud = NO_CLOUD;
        }
        self.cloud += 1;
        self.cloud
    }

    /// Inserts one point cloud measured from `origin` (world frame, m): every
    /// point within `max_range_m` of the origin marks its voxel occupied and
    /// the voxels its ray crosses free; a point farther away casts a free ray
    /// of `max_range_m` only. Non-finite points are skipped. Each voxel is
    /// updated once, occupied winning over free (see the module docs). A
    /// `max_range_m` that is not positive means no limit.
    pub fn insert_point_cloud(
        &mut self,
        origin: Vec3,
        points: &[Vec3],
        max_range_m: f32,
    ) -> InsertStats {
        let mut stats = InsertStats {
            points: points.len(),
            ..InsertStats::default()
        };
        if !origin.is_finite() {
            stats.skipped = points.len();
            return stats;
        }
        let stamp = self.next_cloud();
        let r = f64::from(self.config.resolution_m);
        let o = origin.as_dvec3();
        let limit = if max_range_m > 0.0 {
            f64::from(max_range_m)
        } else {
            f64::INFINITY
        };
        let (log_hit, log_max) = (self.log_hit, self.log_max);
        // The end points first, so that the rays below leave them alone.
        for p in points {
            if !p.is_finite() {
                stats.skipped += 1;
                continue;
            }
            let p = p.as_dvec3();
            if (p - o).length() > limit {
                stats.truncated += 1;
                continue;
            }
            let (b, i) = split_key(key_of(p, r));
            let store = (&mut self.blocks, &mut self.index, &mut self.recent[..]);
            let block = entered_block(store, b.to_array(), stamp);
            if block.first_update(i) {
                block.log_odds[i] = (block.log_odds[i] + log_hit).min(log_max);
                stats.voxels_hit += 1;
            }
        }
        let miss = FreeUpdate {
            cloud: stamp,
            log_miss: self.log_miss,
            log_min: self.log_min,
        };
        for p in points {
            if !p.is_finite() {
                continue;
            }
            let p = p.as_dvec3();
            let d = p - o;
            let len = d.length();
            let end = if len > limit {
                o + d * (limit / len)
            } else {
                p
            };
            stats.voxels_missed += self.clear_ray(o, end, r, miss);
        }
        stats
    }

    /// Walks the ray from `origin` to `end` as [`walk_ray`] does and updates
    /// every voxel it crosses that this cloud has not yet updated as free;
    /// returns how many it updated. The walk keeps the current block and the
    /// voxel's index inside it, so the hash map is consulted once per block
    /// the ray enters rather than once per voxel.
    fn clear_ray(&mut self, origin: DVec3, end: DVec3, r: f64, miss: FreeUpdate) -> usize {
        let Some(ray) = Dda::new(origin, end, r) else {
            return 0;
        };
        // The walk of `Dda::advance`, unrolled by axis so that every
        // coordinate lives in a register: indexing a small array by the
        // axis keeps it on the stack, and comparing it whole right after
        // one element was stored stalls the store-to-load forwarding.
        let Dda {
            key,
            key_end,
            step: [sx, sy, sz],
            t_max: [mut tx, mut ty, mut tz],
            t_delta: [dx, dy, dz],
            length,
        } = ray;
        let [mut kx, mut ky, mut kz] = key;
        let [ex, ey, ez] = key_end;
        // Bit `a` set: the walk's key differs from the end's along axis `a`.
        let mut differs = u32::from(kx != ex) | u32::from(ky != ey) << 1 | u32::from(kz != ez) << 2;
        let mut block_key = key.map(|k| k >> BLOCK_SHIFT);
        let [mut lx, mut ly, mut lz] = key.map(|k| k & (BLOCK_SIDE - 1));
        let local_index = |x: i32, y: i32, z: i32| x + y * LOCAL_STRIDE[1] + z * LOCAL_STRIDE[2];
        let mut index = local_index(lx, ly, lz);
        let (blocks, by_key, recent) = (&mut self.blocks, &mut self.index, &mut self.recent[..]);
        let mut block = entered_block((blocks, by_key, recent), block_key, miss.cloud);
        let mut missed = 0;
        macro_rules! step_along {
            ($axis:expr, $k:ident, $e:ident, $s:ident, $t:ident, $d:ident, $l:ident) => {{
                $k += $s;
                $t += $d;
                differs = (differs & !(1 << $axis)) | u32::from($k != $e) << $axis;
                if differs == 0 {
                    return missed;
                }
                // The distance travelled is the smallest `t` (none is NaN).
                if tx > length && ty > length && tz > length {
                    return missed;
                }
                $l += $s;
                if (0..BLOCK_SIDE).contains(&$l) {
                    index += $s * LOCAL_STRIDE[$axis];
                } else {
                    $l &= BLOCK_SIDE - 1;
                    block_key[$axis] += $s;
                    index = local_index(lx, ly, lz);
                    block = entered_block((blocks, by_key, recent), block_key, miss.cloud);
                }
            }};
        }
        loop {
            missed += usize::from(miss.apply(block, index as usize));
            // OctoMap's choice of axis on ties, as in `Dda::advance`.
            if tx < ty {
                if tx < tz {
                    step_along!(0, kx, ex, sx, tx, dx, lx)
                } else {
                    step_along!(2, kz, ez, sz, tz, dz, lz)
                }
            } else if ty < tz {
                step_along!(1, ky, ey, sy, ty, dy, ly)
            } else {
                step_along!(2, kz, ez, sz, tz, dz, lz)
            }
        }
    }
}

/// The voxel holding `p` at resolution `r`.
fn key_of(p: DVec3, r: f64) -> VoxelKey {
    let k = (p / r).floor();
    // Saturating casts: a point 2^31 voxels away lands on the map's edge.
    IVec3::new(k.x as i32, k.y as i32, k.z as i32)
}

/// The blocks of a map, found by key through the hash map and its cache.
type BlockStore<'a> = (
    &'a mut Vec<Box<Block>>,
    &'a mut FxHashMap<IVec3, u32>,
    &'a mut [([i32; 3], u32)],
);

/// Block `key` of the store, allocated if new and entered for `cloud`.
#[inline(always)]
fn entered_block<'a>(store: BlockStore<'a>, key: [i32; 3], cloud: u32) -> &'a mut Block {
    let (blocks, by_key, recent) = store;
    let slot = recent_slot(key);
    let i = match recent.get(slot) {
        Some(&(k, i)) if k == key => i as usize,
        _ => {
            let b = IVec3::from_array(key);
            let i = match by_key.get(&b) {
                Some(&i) => i as usize,
                None => {
                    by_key.insert(b, blocks.len() as u32);
                    blocks.push(Block::new());
                    blocks.len() - 1
                }
            };
            if let Some(entry) = recent.get_mut(slot) {
                *entry = (key, i as u32);
            }
            i
        }
    };
    let block = &mut blocks[i];
    block.enter(cloud);
    block
}

/// Entries of [`VoxelMap`]'s block cache (16 bytes each).
const RECENT_BLOCKS: usize = 1 << 10;
/// A key no block has (block keys are voxel keys shifted right by 3).
const NO_BLOCK: [i32; 3] = [i32::MIN; 3];

/// The cache slot of a block key: a multiplicative hash of its coordinates.
#[inline(always)]
fn recent_slot(key: [i32; 3]) -> usize {
    let [x, y, z] = key.map(|k| k as u32);
    let h = x.wrapping_mul(0x9E37_79B1) ^ y.wrapping_mul(0x85EB_CA77) ^ z.wrapping_mul(0xC2B2_AE3D);
    (h >> (32 - RECENT_BLOCKS.trailing_zeros())) as usize
}

/// The free update of one cloud: a miss for every voxel it has not yet
/// updated.
#[derive(Debug, Clone, Copy)]
struct FreeUpdate {
    cloud: u32,
    log_miss: f32,
    log_min: f32,
}

impl FreeUpdate {
    /// Updates voxel `i` of `block` (entered for this cloud) unless this
    /// cloud already has; says whether it did.
    #[inline(always)]
    fn apply(self, block: &mut Block, i: usize) -> bool {
        if !block.first_update(i) {
            return false;
        }
        if let Some(l) = block.log_odds.get_mut(i) {
            // `max` without its NaN case: log-odds are finite.
            let v = *l + self.log_miss;
            *l = if v < self.log_min { self.log_min } else { v };
        }
        true
    }
}

mod collide;
mod distance;
mod ray;
#[cfg(test)]
mod tests;

use ray::Dda;
#[cfg(test)]
use ray::walk_ray;
