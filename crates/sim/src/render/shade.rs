//! Procedural materials: what each surface looks like (its albedo, normal
//! and gloss) at a point; [`super::light`] lights it and the camera encodes it.
//!
//! Every [`MaterialKind`] has a texture function of the *world* position (or
//! of a frame fixed to the object: the box frame of a cuboid, the long-edge
//! frame of a ground patch), so textures do not swim between views. Details
//! are band-limited by the pixel footprint ([`noise::octave_weight`] and
//! [`line_coverage`]) so that a 7.8 cm pixel (20 m altitude, 90 deg lens) sees
//! the average of a 1.5 cm concrete joint rather than aliasing speckle.
//!
//! The textures are what makes segmentation a real problem, as in the paper:
//! shingles in courses with per-tab variation and weathering, asphalt with
//! aggregate speckle and patches, concrete slabs with joints and stains, lawn
//! with blade noise, mowing stripes and dry/lush patches, foliage with clumps
//! that darken in their crevices (self-shadowing), glossy car paint.

use super::door_leaf::{DoorFace, DoorLayout, Rect, bevel_tilt, door_face};
use super::noise::{
    fast_floor, fast_round, fbm2_filtered, fbm3_filtered, hash2, hash3, mix32, octave_weight, unit,
    value2, value3,
};
use crate::geometry::{Material, MaterialKind};
use glam::{Vec2, Vec3};

/// Strength of the per-object brightness variation (+-).
const OBJECT_BRIGHTNESS_JITTER: f32 = 0.08;
/// Strength of the per-object hue variation (+-, per channel).
const OBJECT_HUE_JITTER: f32 = 0.05;

/// Size of a leaf clump in tree canopies and bushes (m).
const CLUMP_M: f32 = 1.1;

/// Exposure of a course of lap siding (m).
const SIDING_COURSE_M: f32 = 0.2;
/// Shortest siding board; each course draws its length up to
/// [`SIDING_BOARD_SPREAD_M`] longer (m).
const SIDING_BOARD_MIN_M: f32 = 2.4;
/// Spread of siding board lengths (m).
const SIDING_BOARD_SPREAD_M: f32 = 1.3;
/// Width of a butt joint between two boards of a course, its shadow
/// included (m).
const SIDING_BUTT_M: f32 = 0.006;

/// A door's trim colour when its casing is not painted like the leaf.
const DOOR_TRIM: [f32; 3] = [0.80, 0.79, 0.75];
/// Door hardware: brass, satin nickel, black.
const DOOR_METALS: [[f32; 3]; 3] = [[0.50, 0.36, 0.12], [0.45, 0.45, 0.43], [0.03, 0.03, 0.03]];
/// Glass of a door's lite (dark: the hall behind it is unlit).
const DOOR_GLASS: [f32; 3] = [0.02, 0.028, 0.035];

/// Height of a garage door section (m).
const GARAGE_SECTION_M: f32 = 0.53;
/// Width of a garage door's embossed panel, its margin included (m).
const GARAGE_PANEL_M: f32 = 0.6;
/// Margin between a garage panel's emboss and its section's seams (m).
const GARAGE_EMBOSS_INSET_M: f32 = 0.07;
/// Width of a garage panel emboss's bevel (m).
const GARAGE_EMBOSS_BEVEL_M: f32 = 0.025;

/// Approximate 3D Worley noise over a jittered lattice (the 8 lattice cells
/// nearest to `p`): distances to the nearest and second-nearest feature
/// points and the nearest point itself (lattice units).
fn worley3(p: Vec3, seed: u32) -> (f32, f32, Vec3) {
    let f = Vec3::new(fast_floor(p.x), fast_floor(p.y), fast_floor(p.z));
    let t = p - f;
    // The lower corner of the 2x2x2 block around p.
    let lo = f - Vec3::new(
        (t.x < 0.5) as u32 as f32,
        (t.y < 0.5) as u32 as f32,
        (t.z < 0.5) as u32 as f32,
    );
    let mut d1 = f32::INFINITY;
    let mut d2 = f32::INFINITY;
    let mut best = p;
    for k in 0..8u32 {
        let c = lo + Vec3::new((k & 1) as f32, ((k >> 1) & 1) as f32, ((k >> 2) & 1) as f32);
        let h = hash3(c.x as i32, c.y as i32, c.z as i32, seed);
        let j = Vec3::new(
            unit(h),
            unit(mix32(h ^ 0x68e3_1da4)),
            unit(mix32(h ^ 0xb529_7a4d)),
        );
        let q = c + Vec3::splat(0.15) + j * 0.7;
        let d = (q - p).length_squared();
        if d < d1 {
            d2 = d1;
            d1 = d;
            best = q;
        } else if d < d2 {
            d2 = d;
        }
    }
    (d1.sqrt(), d2.sqrt(), best)
}

/// Where and how a surface is seen.
#[derive(Debug, Clone, Copy)]
pub struct ShadePoint {
    /// World point.
    pub p: Vec3,
    /// Geometric unit normal, facing the viewer.
    pub n: Vec3,
    /// Unit vector from the point toward the camera.
    pub to_eye: Vec3,
    /// Size of one pixel on the surface (m).
    pub footprint_m: f32,
    /// Material.
    pub material: Material,
    /// Object-fixed texture frame.
    pub frame: TexFrame,
}

/// An object-fixed frame for textures that follow an object's layout.
#[derive(Debug, Clone, Copy)]
pub enum TexFrame {
    /// World coordinates only.
    World,
    /// Cuboid: point in the box frame and the half extents.
    Box {
        /// Point relative to the centre, box axes.
        q: Vec3,
        /// Half sizes.
        half: Vec3,
    },
    /// Ground patch: coordinates along its longest edge and across it.
    Patch {
        /// (along, across) in metres.
        uv: Vec2,
    },
}

/// The appearance of a surface point before lighting.
#[derive(Debug, Clone, Copy)]
pub struct SurfaceLook {
    /// Linear albedo.
    pub albedo: Vec3,
    /// Shading normal (perturbed for foliage), unit, facing the viewer.
    pub normal: Vec3,
    /// Specular strength (0 = matte).
    pub specular: f32,
    /// Blinn-Phong exponent.
    pub shininess: f32,
    /// Ambient occlusion factor in 0..1 (crevices of foliage, grooves).
    pub occlusion: f32,
}

/// Fraction of a pixel of width `footprint` covered by lines of `width`
/// repeating every `period`, evaluated at coordinate `x` (box-filtered: a
/// far camera sees thin joints as a faint line rather than a random one).
#[inline]
pub fn line_coverage(x: f32, period: f32, width: f32, footprint: f32) -> f32 {
    let d = (x / period - fast_round(x / period)).abs() * period;
    let w = width.max(footprint);
    let sampled = if d < 0.5 * w { width / w } else { 0.0 };
    // Lines closer together than a few pixels would alias into moire
    // stripes: fade them to their average coverage.
    let k = octave_weight(period, 1.5 * footprint);
    sampled * k + (width / period) * (1.0 - k)
}

#[inline(always)]
fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + (b - a) * t
}

/// A per-object colour multiplier from the material seed.
fn object_tint(seed: u32) -> Vec3 {
    let h = mix32(seed ^ 0x5bd1_e995);
    let b = 1.0 + OBJECT_BRIGHTNESS_JITTER * (2.0 * unit(h) - 1.0);
    let r = OBJECT_HUE_JITTER * (2.0 * unit(mix32(h)) - 1.0);
    let g = OBJECT_HUE_JITTER * (2.0 * unit(mix32(h ^ 0x27d4_eb2d)) - 1.0);
    Vec3::new(b * (1.0 + r), b * (1.0 + g), b * (1.0 - 0.5 * (r + g)))
}

/// Face-local 2D coordinates `(along the face, up)` for a box hit, or a
/// world-derived substitute.
fn face_coords(sp: &ShadePoint) -> (Vec2, Vec2) {
    match sp.frame {
        TexFrame::Box { q, half } => {
            let a = (q / half).abs();
            if a.z >= a.x && a.z >= a.y {
                (Vec2::new(q.x, q.y), Vec2::new(half.x, half.y))
            } else if a.x >= a.y {
                (Vec2::new(q.y, q.z), Vec2::new(half.y, half.z))
            } else {
                (Vec2::new(q.x, q.z), Vec2::new(half.x, half.z))
            }
        }
        _ => {
            let h = Vec2::new(-sp.n.y, sp.n.x).normalize_or(Vec2::X);
            (Vec2::new(sp.p.truncate().dot(h), sp.p.z), Vec2::splat(1e3))
        }
    }
}

/// Pixel footprint (m) up to which walls show their close-up detail (butt
/// joints, grain along the board, garage panel emboss): the front camera
/// within a few metres of a house.
const NEAR_DETAIL_FULL_M: f32 = 0.045;
/// Pixel footprint (m) from which walls look as they did before that detail
/// existed: the down camera from 15 m up and higher (7.8 cm pixels at 20 m),
/// whose images the shipped segmenter was trained on.
const NEAR_DETAIL_NONE_M: f32 = 0.06;

/// How much of the close-up wall detail a pixel of footprint `fp` (m)
/// shows: 1 up close, 0 from the air, smooth between.
fn near_detail(fp: f32) -> f32 {
    let t = ((NEAR_DETAIL_NONE_M - fp) / (NEAR_DETAIL_NONE_M - NEAR_DETAIL_FULL_M)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// For a point on a cuboid's broad face (the one across its thinnest
/// axis, box y: a door leaf, a wall slab), the world direction of the face
/// coordinate `x` of [`face_coords`].
fn broad_face_tangent(sp: &ShadePoint) -> Option<Vec3> {
    let TexFrame::Box { q, half } = sp.frame else {
        return None;
    };
    let a = (q / half.max(Vec3::splat(1e-6))).abs();
    if a.y < a.x || a.y < a.z {
        return None;
    }
    // The face's normal is +-box y; box x is box y turned -90 deg about z.
    let s = if q.y >= 0.0 { 1.0 } else { -1.0 };
    Some(Vec3::new(s * sp.n.y, -s * sp.n.x, 0.0))
}

/// The shading normal tilted by `tilt` (face coordinates: along `tangent`,
/// up), kept facing the viewer.
fn tilted_normal(sp: &ShadePoint, tangent: Vec3, tilt: Vec2) -> Vec3 {
    if tilt == Vec2::ZERO {
        return sp.n;
    }
    let n = (sp.n + tangent * tilt.x + Vec3::Z * tilt.y).normalize_or(sp.n);
    if n.dot(sp.to_eye) > 0.05 { n } else { sp.n }
}

/// Ground-plane texture coordinates: the patch frame if any, else world xy.
fn ground_uv(sp: &ShadePoint) -> Vec2 {
    match sp.frame {
        TexFrame::Patch { uv } => uv,
        _ => sp.p.truncate(),
    }
}

/// Computes the look of a surface point.
pub fn look(sp: &ShadePoint) -> SurfaceLook {
    let m = sp.material;
    let base = Vec3::from_array(m.albedo).max(Vec3::ZERO) * object_tint(m.seed);
    let seed = m.seed;
    let fp = sp.footprint_m.max(1e-4);
    let xy = sp.p.truncate();
    let mut out = SurfaceLook {
        albedo: base,
        normal: sp.n,
        specular: 0.0,
        shininess: 1.0,
        occlusion: 1.0,
    };
    match m.kind {
        MaterialKind::Shingles => {
            let n = sp.n;
            let nxy = Vec2::new(n.x, n.y);
            let sin_slope = nxy.length();
            let eave = if sin_slope > 0.05 {
                Vec2::new(-n.y, n.x) / sin_slope
            } else {
                Vec2::X
            };
            let h = xy.dot(eave);
            let s = sp.p.z / sin_slope.max(0.2);
            const ROW_M: f32 = 0.143;
            const TAB_M: f32 = 0.333;
            let rs = s / ROW_M;
            let row = fast_floor(rs);
            let ri = row as i32;
            let offset = 0.5 * (ri & 1) as f32 + 0.25 * unit(hash2(ri, 7, seed));
            let hs = h / TAB_M + offset;
            let tab = fast_floor(hs);
            let tv = unit(hash2(ri, tab as i32, seed)) - 0.5;
            let tab_w = octave_weight(TAB_M, fp);
            let mut v = 1.0 + 0.34 * tv * tab_w;
            // Shadow line under each course and the slots between tabs.
            let course = line_coverage(s + 0.4 * ROW_M, ROW_M, 0.035, fp);
            let slot = line_coverage(h + (offset - 0.5) * TAB_M, TAB_M, 0.012, fp);
            v *= 1.0 - 0.45 * course - 0.35 * slot;
            // Granules (fine) and weathering / algae streaks (coarse, down the slope).
            let gran = fbm2_filtered(Vec2::new(h, s) * 30.0, 2, fp * 30.0, seed ^ 11);
            let weather = fbm2_filtered(Vec2::new(h * 0.35, s * 0.5), 3, fp * 0.5, seed ^ 12);
            let streak = value2(Vec2::new(h * 1.3, s * 0.08), seed ^ 13);
            v *= (0.85 + 0.3 * gran) * (0.8 + 0.36 * weather) * (1.0 - 0.12 * streak * streak);
            let hue = unit(hash2(ri, tab as i32, seed ^ 99)) - 0.5;
            out.albedo =
                base * v * Vec3::new(1.0 + 0.08 * hue * tab_w, 1.0, 1.0 - 0.08 * hue * tab_w);
            out.occlusion = 1.0 - 0.3 * course;
        }
        MaterialKind::MetalRoof => {
            let n = sp.n;
            let nxy = Vec2::new(n.x, n.y);
            let eave = Vec2::new(-n.y, n.x).normalize_or(Vec2::X);
            let h = xy.dot(eave);
            let _ = nxy;
            let seam = line_coverage(h, 0.45, 0.03, fp);
            let weather = fbm2_filtered(xy * 0.3, 3, fp * 0.3, seed ^ 21);
            out.albedo = base * (1.0 + 0.5 * seam) * (0.88 + 0.24 * weather);
            out.specular = 0.25;
            out.shininess = 30.0;
        }
        MaterialKind::FlatRoof => {
            let grav = fbm2_filtered(xy * 25.0, 2, fp * 25.0, seed ^ 31);
            let stains = fbm2_filtered(xy * 0.25, 3, fp * 0.25, seed ^ 32);
            let uv = xy;
            let seams = line_coverage(uv.x, 0.91, 0.02, fp).max(line_coverage(uv.y, 3.0, 0.02, fp));
            out.albedo = base * (0.8 + 0.4 * grav) * (0.78 + 0.4 * stains) * (1.0 - 0.25 * seams);
        }
        MaterialKind::Asphalt => {
            let fine = fbm2_filtered(xy * 9.0, 3, fp * 9.0, seed ^ 41);
            let patches = fbm2_filtered(xy * 0.12, 2, fp * 0.12, seed ^ 42);
            let agg = {
                let cell = (xy * 22.0).map(fast_floor);
                let h = unit(hash2(cell.x as i32, cell.y as i32, seed ^ 43));
                let w = octave_weight(1.0 / 22.0, fp);
                lerp(0.035, if h > 0.965 { 1.0 } else { 0.0 }, w)
            };
            // Crack / tar-seal lines along ridges of a low-frequency noise.
            let r = 1.0 - (2.0 * value2(xy * 0.35, seed ^ 44) - 1.0).abs();
            let crack = if r > 0.985 { 1.0 } else { 0.0 } * octave_weight(0.2, fp).max(0.3);
            let v = (0.82 + 0.36 * fine)
                * (0.8 + 0.4 * patches)
                * (1.0 + 0.9 * agg)
                * (1.0 - 0.4 * crack);
            out.albedo = base * v;
        }
        MaterialKind::Concrete => {
            let uv = ground_uv(sp);
            let slab = 1.5 + 1.5 * unit(mix32(seed ^ 51));
            let joints =
                line_coverage(uv.x, slab, 0.015, fp).max(line_coverage(uv.y, slab, 0.015, fp));
            let cell = (uv / slab).map(fast_floor);
            let tint = unit(hash2(cell.x as i32, cell.y as i32, seed ^ 52)) - 0.5;
            let grain = fbm2_filtered(uv * 7.0, 2, fp * 7.0, seed ^ 53);
            let stain_n = fbm2_filtered(uv * 0.45, 3, fp * 0.45, seed ^ 54);
            let stain = ((stain_n - 0.58) * 4.0).clamp(0.0, 1.0);
            let v = (1.0 + 0.1 * tint)
                * (0.9 + 0.2 * grain)
                * (1.0 - 0.35 * stain)
                * (1.0 - 0.55 * joints);
            out.albedo = base * v * Vec3::new(1.0, 1.0 - 0.03 * stain, 1.0 - 0.06 * stain);
        }
        MaterialKind::Pavers => {
            let uv = ground_uv(sp);
            const BRICK_U_M: f32 = 0.2;
            const BRICK_V_M: f32 = 0.1;
            let row = fast_floor(uv.y / BRICK_V_M);
            let u = uv.x / BRICK_U_M + 0.5 * ((row as i32) & 1) as f32;
            let col = fast_floor(u);
            let tint = unit(hash2(col as i32, row as i32, seed ^ 61)) - 0.5;
            let gaps = line_coverage(uv.y, BRICK_V_M, 0.008, fp).max(line_coverage(
                u * BRICK_U_M,
                BRICK_U_M,
                0.008,
                fp,
            ));
            let w = octave_weight(BRICK_V_M, fp);
            let wear = fbm2_filtered(uv * 0.6, 3, fp * 0.6, seed ^ 62);
            out.albedo = base * (1.0 + 0.3 * tint * w) * (1.0 - 0.5 * gaps) * (0.85 + 0.3 * wear);
        }
        MaterialKind::Grass => {
            let uv = ground_uv(sp);
            let large = fbm2_filtered(xy * 0.09, 2, fp * 0.09, seed ^ 71);
            let dry = ((large - 0.5) * 3.6).clamp(-1.0, 1.0);
            let clumps = fbm2_filtered(xy * 1.4, 2, fp * 1.4, seed ^ 72);
            let blades = fbm2_filtered(xy * 18.0, 2, fp * 18.0, seed ^ 73);
            let stripe_w = 0.8 + 0.4 * unit(mix32(seed ^ 74));
            let stripe = if (fast_floor(uv.y / stripe_w) as i32) & 1 == 0 {
                1.0
            } else {
                -1.0
            };
            let stripe_amp = 0.05 * unit(mix32(seed ^ 75));
            let v = (0.7 + 0.6 * clumps) * (0.75 + 0.5 * blades) * (1.0 + stripe_amp * stripe);
            // Dry patches go yellow-brown, lush ones deeper green.
            let tint = if dry > 0.0 {
                Vec3::new(1.0 + 0.55 * dry, 1.0 + 0.12 * dry, 1.0 - 0.2 * dry)
            } else {
                Vec3::new(1.0 + 0.15 * dry, 1.0 + 0.05 * dry, 1.0 + 0.1 * dry)
            };
            out.albedo = base * v * tint;
            out.occlusion = 0.8 + 0.2 * blades;
        }
        MaterialKind::Mulch => {
            let chunks = fbm2_filtered(xy * 12.0, 3, fp * 12.0, seed ^ 81);
            let big = fbm2_filtered(xy * 0.8, 2, fp * 0.8, seed ^ 82);
            out.albedo = base * (0.6 + 0.8 * chunks) * (0.85 + 0.3 * big);
            out.occlusion = 0.75 + 0.25 * chunks;
        }
        MaterialKind::Bark => {
            let p = sp.p;
            let ridges = value3(Vec3::new(p.x * 9.0, p.y * 9.0, p.z * 1.2), seed ^ 91);
            let fine = fbm3_filtered(p * 14.0, 2, fp * 14.0, seed ^ 92);
            out.albedo = base * (0.55 + 0.7 * ridges) * (0.8 + 0.4 * fine);
            out.occlusion = 0.6 + 0.4 * ridges;
        }
        MaterialKind::Foliage => {
            let p = sp.p;
            // Leaf clumps as cells of a 3D Worley pattern: each clump has its
            // own normal (lit on the sun side, dark on the other) and the
            // crevices between clumps are deep shade (self-shadowing).
            let w = octave_weight(CLUMP_M, fp);
            // Domain warp so clumps are irregular, not scales.
            let warp = value3(p * 0.6, seed ^ 107) - 0.5;
            let pc = p / CLUMP_M + Vec3::splat(0.9 * warp);
            let (f1, f2, centre) = worley3(pc, seed ^ 101);
            let bulge = (pc - centre).normalize_or(sp.n);
            let n = (sp.n + bulge * (0.6 * w)).normalize_or(sp.n);
            out.normal = if n.dot(sp.to_eye) > 0.05 { n } else { sp.n };
            let depth_var = value3(p * 0.45, seed ^ 108);
            let c = ((f2 - f1) * (1.5 + 3.0 * depth_var)).clamp(0.0, 1.0);
            let crevice = c * c * (3.0 - 2.0 * c);
            out.occlusion = lerp(0.8, 0.35 + 0.65 * crevice, w);
            let leaves = fbm3_filtered(p * 4.0, 3, fp * 4.0, seed ^ 102);
            let cid = centre * 8.0;
            let clump_tint =
                unit(hash3(cid.x as i32, cid.y as i32, cid.z as i32, seed ^ 103)) - 0.5;
            let hue =
                fbm3_filtered(p * 0.35, 2, fp * 0.35, seed ^ 106) - 0.5 + 0.5 * clump_tint * w;
            out.albedo = base
                * (0.65 + 0.7 * leaves)
                * (0.8 + 0.4 * crevice * w + 0.2 * (1.0 - w))
                * Vec3::new(1.0 + 0.6 * hue, 1.0 + 0.2 * hue, 1.0 - 0.3 * hue);
        }
        MaterialKind::CarPaint => {
            let dirt = fbm3_filtered(sp.p * 2.0, 2, fp * 2.0, seed ^ 111);
            out.albedo = base * (0.93 + 0.14 * dirt);
            out.specular = 0.9;
            out.shininess = 60.0;
        }
        MaterialKind::Glass => {
            out.albedo = base * 0.5;
            out.specular = 1.2;
            out.shininess = 200.0;
        }
        MaterialKind::Siding => {
            let (f, _) = face_coords(sp);
            let z = sp.p.z;
            let lap = line_coverage(z, SIDING_COURSE_M, 0.025, fp);
            // The aerial camera sees the wall as it always has (the segmenter
            // was trained on it); the front camera, close, sees the boards.
            let near = near_detail(fp);
            let aerial = if near < 1.0 {
                let grain = fbm2_filtered(f * Vec2::new(0.5, 5.0), 2, fp * 5.0, seed ^ 121);
                (
                    base * (1.0 - 0.4 * lap) * (0.92 + 0.16 * grain),
                    1.0 - 0.3 * lap,
                )
            } else {
                (Vec3::ZERO, 1.0)
            };
            let close = if near > 0.0 {
                // Each course is a run of boards of its own length, started at
                // its own offset, so the butt joints stagger from course to course.
                let course = fast_floor(z / SIDING_COURSE_M) as i32;
                let hc = hash2(course, 17, seed ^ 122);
                let board_m = SIDING_BOARD_MIN_M + SIDING_BOARD_SPREAD_M * unit(hc);
                let u = f.x + board_m * unit(mix32(hc));
                let board = fast_floor(u / board_m) as i32;
                let butt = line_coverage(u, board_m, SIDING_BUTT_M, fp);
                let tint = unit(hash2(course, board, seed ^ 123)) - 0.5;
                let tint_w = octave_weight(SIDING_COURSE_M, fp);
                // Grain runs along the board and changes along it (figure,
                // knots, the paint's brush marks); weathering is blotchy.
                let gp = Vec2::new(u * 3.0 + 17.0 * board as f32, z * 20.0);
                let grain = fbm2_filtered(gp, 3, fp * 20.0, seed ^ 121);
                let weather = fbm2_filtered(Vec2::new(f.x, z) * 1.7, 3, fp * 1.7, seed ^ 124);
                (
                    base * (1.0 + 0.08 * tint * tint_w)
                        * (0.9 + 0.2 * grain)
                        * (0.93 + 0.14 * weather)
                        * (1.0 - 0.4 * lap)
                        * (1.0 - 0.45 * butt),
                    1.0 - 0.3 * lap - 0.2 * butt,
                )
            } else {
                (Vec3::ZERO, 1.0)
            };
            out.albedo = aerial.0.lerp(close.0, near);
            out.occlusion = lerp(aerial.1, close.1, near);
        }
        MaterialKind::Brick => {
            let (f, _) = face_coords(sp);
            const B_U: f32 = 0.215;
            const B_V: f32 = 0.075;
            let row = fast_floor(sp.p.z / B_V);
            let u = f.x / B_U + 0.5 * ((row as i32) & 1) as f32;
            let tint = unit(hash2(fast_floor(u) as i32, row as i32, seed ^ 131)) - 0.5;
            let mortar =
                line_coverage(sp.p.z, B_V, 0.01, fp).max(line_coverage(u * B_U, B_U, 0.01, fp));
            let brick = base * (1.0 + 0.3 * tint * octave_weight(B_V, fp));
            out.albedo = brick.lerp(Vec3::splat(0.45), mortar * 0.8);
        }
        MaterialKind::PaintedWood => {
            let (f, _) = face_coords(sp);
            let grain = fbm2_filtered(f * Vec2::new(0.6, 8.0), 2, fp * 8.0, seed ^ 141);
            out.albedo = base * (0.94 + 0.12 * grain);
            out.specular = 0.1;
            out.shininess = 12.0;
        }
        MaterialKind::GarageDoor => {
            let (f, half) = face_coords(sp);
            let z_from_bottom = f.y + half.y;
            let x_from_edge = f.x + half.x;
            let sections = line_coverage(z_from_bottom, GARAGE_SECTION_M, 0.02, fp);
            let columns = line_coverage(x_from_edge, GARAGE_PANEL_M, 0.015, fp);
            let shade = fbm2_filtered(f * 0.8, 2, fp * 0.8, seed ^ 151);
            // Steel sections carry an embossed wood grain, long along them.
            let grain = fbm2_filtered(Vec2::new(f.x * 2.0, f.y * 25.0), 3, fp * 25.0, seed ^ 152);
            // As with siding, the emboss and grain are for the close camera.
            let near = near_detail(fp);
            out.albedo = base
                * (1.0 - 0.5 * sections)
                * (1.0 - 0.25 * columns)
                * (0.93 + 0.14 * shade)
                * (1.0 + near * (0.08 * grain - 0.04));
            out.occlusion = 1.0 - 0.3 * sections * near;
            // Each panel of a section is a raised emboss inset from the seams.
            if let Some(tangent) = broad_face_tangent(sp) {
                let cell = Vec2::new(
                    x_from_edge - fast_floor(x_from_edge / GARAGE_PANEL_M) * GARAGE_PANEL_M,
                    z_from_bottom - fast_floor(z_from_bottom / GARAGE_SECTION_M) * GARAGE_SECTION_M,
                );
                let emboss = Rect {
                    x0: 0.0,
                    x1: GARAGE_PANEL_M,
                    z0: 0.0,
                    z1: GARAGE_SECTION_M,
                }
                .shrink(GARAGE_EMBOSS_INSET_M);
                // Cell coordinates wrap; from far away the emboss is a blur.
                let w = octave_weight(2.0 * GARAGE_EMBOSS_INSET_M, fp) * near;
                let tilt = -bevel_tilt(cell, &emboss, GARAGE_EMBOSS_BEVEL_M, fp) * w;
                out.normal = tilted_normal(sp, tangent, tilt);
            }
        }
        MaterialKind::Window => {
            let (f, half) = face_coords(sp);
            const FRAME_M: f32 = 0.06;
            let edge = (half - f.abs()).min_element();
            let muntin = line_coverage(f.x, 2.0 * half.x.max(0.05), 0.03, fp).max(line_coverage(
                f.y,
                2.0 * half.y.max(0.05),
                0.03,
                fp,
            ));
            let is_frame = edge < FRAME_M || half.min_element() < FRAME_M;
            if is_frame {
                out.albedo = base.max(Vec3::splat(0.55));
                out.specular = 0.05;
            } else {
                let glass = Vec3::new(0.02, 0.028, 0.035);
                out.albedo = glass.lerp(base.max(Vec3::splat(0.55)), muntin);
                out.specular = 1.2 * (1.0 - muntin);
                out.shininess = 200.0;
            }
        }
        MaterialKind::EntryDoor => {
            let (f, half) = face_coords(sp);
            let tangent = broad_face_tangent(sp);
            let layout = DoorLayout::from_seed(seed);
            let face = match tangent {
                Some(_) => door_face(f, half, fp, &layout),
                None => DoorFace::default(),
            };
            // Paint over wood: faint grain up the stiles, some weathering.
            let grain = fbm2_filtered(f * Vec2::new(20.0, 1.5), 2, fp * 20.0, seed ^ 141);
            let weather = fbm2_filtered(f * 5.0, 3, fp * 5.0, seed ^ 142);
            let paint = base * (0.96 + 0.08 * grain) * (0.95 + 0.1 * weather);
            let trim = if layout.casing_like_leaf {
                paint
            } else {
                Vec3::from_array(DOOR_TRIM) * object_tint(seed ^ 143) * (0.95 + 0.1 * weather)
            };
            let metal =
                Vec3::from_array(DOOR_METALS[usize::from(layout.finish) % DOOR_METALS.len()]);
            let wood = paint.lerp(trim, face.casing) * (1.0 - 0.6 * face.groove);
            out.albedo = wood
                .lerp(Vec3::from_array(DOOR_GLASS), face.glass)
                .lerp(metal, face.metal);
            out.specular = 0.1 + 1.1 * face.glass + 0.7 * face.metal;
            out.shininess = if face.glass >= face.metal {
                lerp(12.0, 200.0, face.glass)
            } else {
                lerp(12.0, 40.0, face.metal)
            };
            out.occlusion = 1.0 - 0.3 * face.groove;
            if let Some(t) = tangent {
                out.normal = tilted_normal(sp, t, face.tilt);
            }
        }
        MaterialKind::Wood => {
            let (f, _) = face_coords(sp);
            const BOARD_M: f32 = 0.14;
            let board = fast_floor(f.x / BOARD_M);
            let tint = unit(hash3(board as i32, 0, 3, seed ^ 161)) - 0.5;
            let gaps = line_coverage(f.x, BOARD_M, 0.01, fp);
            let grain = fbm2_filtered(
                Vec2::new(f.x * 10.0, sp.p.z * 1.0),
                2,
                fp * 10.0,
                seed ^ 162,
            );
            out.albedo = base * (1.0 + 0.25 * tint) * (0.85 + 0.3 * grain) * (1.0 - 0.5 * gaps);
        }
    }
    out
}

#[cfg(test)]
mod tests;
