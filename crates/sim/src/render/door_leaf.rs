//! The face of a house door, laid out as real entry doors are: a casing
//! round the leaf, stiles and rails framing recessed or raised panels, in
//! some styles a glass lite, and a knob or lever with a deadbolt on the latch
//! side.
//!
//! [`DoorStyle::from_seed`] picks the layout from the material seed, so a
//! door looks the same in every view and every run. [`door_face`] says, for a
//! point of the face, how much of the pixel around it is casing, glass,
//! metal, groove and bevel; the coverages are exact box filters of the
//! pixel's footprint (a far camera sees a 1 cm groove as a faint line, the
//! way [`super::shade::line_coverage`] fades joints), so the door averages to
//! its paint from the air and shows its panels from 2 m.

use super::noise::{mix32, unit};
use glam::Vec2;

/// Width of the casing (trim) on the sides and head of the opening (m).
pub const CASING_M: f32 = 0.07;
/// Width of the stiles (the leaf's vertical frame members) (m).
const STILE_M: f32 = 0.12;
/// Height of the top rail (m).
const TOP_RAIL_M: f32 = 0.12;
/// Height of the bottom rail (m).
const BOTTOM_RAIL_M: f32 = 0.22;
/// The lock rail, where the knob sits: its bottom and top above the sill (m).
const LOCK_RAIL_M: (f32, f32) = (0.86, 1.04);
/// Width of the mullion between two columns of panels (m).
const MULLION_M: f32 = 0.10;
/// Width of a panel's bevel (m).
const BEVEL_M: f32 = 0.035;
/// Width of the sticking groove round a panel and of the reveal between
/// casing and leaf (m).
const GROOVE_M: f32 = 0.01;
/// Width of a glass lite's muntin bars (m).
const MUNTIN_M: f32 = 0.022;
/// Height of the knob above the sill (m).
const KNOB_Z_M: f32 = 0.95;
/// Height of the deadbolt above the sill (m).
const DEADBOLT_Z_M: f32 = 1.12;
/// Distance of the knob and deadbolt from the latch edge of the leaf (m).
const BACKSET_M: f32 = 0.07;
/// Radius of the knob's and the deadbolt's rosettes (m).
const ROSETTE_M: f32 = 0.032;
/// Length and height of a lever handle (m).
const LEVER_M: (f32, f32) = (0.12, 0.02);
/// Slope of a bevel's shading normal (tangent of its tilt).
const BEVEL_SLOPE: f32 = 0.6;

/// How the leaf is divided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DoorStyle {
    /// Two columns of three panels (the colonial door).
    SixPanel,
    /// Two columns of two panels.
    FourPanel,
    /// One column of two panels (shaker).
    TwoPanel,
    /// A glass lite of 3x3 panes above the lock rail, two panels below.
    HalfLite,
    /// Three small panes across the top, two tall panels below (craftsman).
    Craftsman,
    /// A flush leaf with a narrow upright lite.
    FlushLite,
}

/// One door's layout and hardware, from its material seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DoorLayout {
    /// How the leaf is divided.
    pub style: DoorStyle,
    /// Panels recessed into the frame (else raised from it).
    pub recessed: bool,
    /// The hinges on the leaf's low-x side (the latch on the other).
    pub hinge_low_x: bool,
    /// A lever handle (else a knob).
    pub lever: bool,
    /// The casing painted like the leaf (else a light trim colour).
    pub casing_like_leaf: bool,
    /// Hardware finish: 0 brass, 1 satin nickel, 2 black.
    pub finish: u8,
}

impl DoorStyle {
    /// The style a door with this material seed has.
    pub fn from_seed(seed: u32) -> DoorStyle {
        match mix32(seed ^ 0x0d00_7e51) % 6 {
            0 => DoorStyle::SixPanel,
            1 => DoorStyle::FourPanel,
            2 => DoorStyle::TwoPanel,
            3 => DoorStyle::HalfLite,
            4 => DoorStyle::Craftsman,
            _ => DoorStyle::FlushLite,
        }
    }
}

impl DoorLayout {
    /// The layout a door with this material seed has.
    pub fn from_seed(seed: u32) -> DoorLayout {
        let h = mix32(seed ^ 0x1a70_0d00);
        DoorLayout {
            style: DoorStyle::from_seed(seed),
            recessed: unit(h) < 0.5,
            hinge_low_x: unit(mix32(h ^ 1)) < 0.5,
            lever: unit(mix32(h ^ 2)) < 0.35,
            casing_like_leaf: unit(mix32(h ^ 3)) < 0.3,
            finish: (mix32(h ^ 4) % 3) as u8,
        }
    }
}

/// What covers one pixel of a door's face, each a fraction in 0..1.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DoorFace {
    /// The casing round the leaf.
    pub casing: f32,
    /// Glass.
    pub glass: f32,
    /// The handle, rosettes and deadbolt.
    pub metal: f32,
    /// Dark lines: the reveal between casing and leaf, panel sticking.
    pub groove: f32,
    /// Tilt of the shading normal on a bevel, in face coordinates (along
    /// the face's x, up): the normal is `n + tilt.x * x + tilt.y * up`.
    pub tilt: Vec2,
}

/// An axis-aligned rectangle in face coordinates (m).
#[derive(Debug, Clone, Copy)]
pub struct Rect {
    /// Low edge along the face.
    pub x0: f32,
    /// High edge along the face.
    pub x1: f32,
    /// Bottom edge.
    pub z0: f32,
    /// Top edge.
    pub z1: f32,
}

impl Rect {
    /// The rectangle moved in by `d` on every side.
    pub fn shrink(self, d: f32) -> Rect {
        Rect {
            x0: self.x0 + d,
            x1: self.x1 - d,
            z0: self.z0 + d,
            z1: self.z1 - d,
        }
    }

    /// Fraction of the pixel (a `fp` x `fp` box at `p`) inside the rectangle.
    pub fn coverage(&self, p: Vec2, fp: f32) -> f32 {
        interval_coverage(p.x, self.x0, self.x1, fp) * interval_coverage(p.y, self.z0, self.z1, fp)
    }

    /// The outline as a line of width `w` centred on the edge.
    pub fn outline(&self, p: Vec2, w: f32, fp: f32) -> f32 {
        (self.shrink(-0.5 * w).coverage(p, fp) - self.shrink(0.5 * w).coverage(p, fp)).max(0.0)
    }
}

/// The shading-normal tilt (face coordinates: along, up) of a recessed
/// panel `r` whose bevels are `bevel` wide, at `q`: the bevels face the
/// panel's centre, mitred at the corners, with slope [`BEVEL_SLOPE`] times the
/// pixel's share of bevel. Negate it for a raised panel.
pub fn bevel_tilt(q: Vec2, r: &Rect, bevel: f32, fp: f32) -> Vec2 {
    let share = (r.coverage(q, fp) - r.shrink(bevel).coverage(q, fp)).max(0.0);
    if share <= 0.0 {
        return Vec2::ZERO;
    }
    let d = [q.x - r.x0, r.x1 - q.x, q.y - r.z0, r.z1 - q.y];
    let dirs = [Vec2::X, -Vec2::X, Vec2::Y, -Vec2::Y];
    let mut k = 0;
    for i in 1..4 {
        if d[i] < d[k] {
            k = i;
        }
    }
    dirs[k] * (BEVEL_SLOPE * share)
}

/// Fraction of the interval `[x - fp/2, x + fp/2]` inside `[a, b]`.
#[inline]
pub fn interval_coverage(x: f32, a: f32, b: f32, fp: f32) -> f32 {
    let lo = (x - 0.5 * fp).max(a);
    let hi = (x + 0.5 * fp).min(b);
    ((hi - lo) / fp).clamp(0.0, 1.0)
}

/// Fraction of a pixel at distance `d` from a disc's centre inside a disc of
/// radius `r` (a linear ramp one footprint wide across the rim).
#[inline]
fn disc_coverage(d: f32, r: f32, fp: f32) -> f32 {
    ((r - d) / fp + 0.5).clamp(0.0, 1.0)
}

/// At most this many panels in a leaf.
const MAX_PANELS: usize = 6;

/// A leaf's panels (the first `n` of `rects`) and its glass lite with its
/// panes across and up.
#[derive(Debug, Clone, Copy)]
struct Divisions {
    rects: [Rect; MAX_PANELS],
    n: usize,
    lite: Option<(Rect, u32, u32)>,
}

impl Divisions {
    fn panels(&self) -> &[Rect] {
        &self.rects[..self.n.min(MAX_PANELS)]
    }
}

/// The panels and lites of a leaf `w` wide and `h` tall (leaf coordinates:
/// x from its low-x edge, z from the sill). No allocation: it runs per pixel.
fn divisions(style: DoorStyle, w: f32, h: f32) -> Divisions {
    let stile = STILE_M.min(0.15 * w);
    let (lock0, lock1) = LOCK_RAIL_M;
    let top = h - TOP_RAIL_M;
    let one = [(stile, w - stile)];
    let cw = 0.5 * (w - 2.0 * stile - MULLION_M);
    let two = [(stile, stile + cw), (w - stile - cw, w - stile)];
    let empty = Rect {
        x0: 0.0,
        x1: 0.0,
        z0: 0.0,
        z1: 0.0,
    };
    let mut d = Divisions {
        rects: [empty; MAX_PANELS],
        n: 0,
        lite: None,
    };
    let add = |d: &mut Divisions, cols: &[(f32, f32)], rows: &[(f32, f32)]| {
        for &(z0, z1) in rows {
            for &(x0, x1) in cols {
                if x1 > x0 && z1 > z0 && d.n < MAX_PANELS {
                    d.rects[d.n] = Rect { x0, x1, z0, z1 };
                    d.n += 1;
                }
            }
        }
    };
    let lower = (BOTTOM_RAIL_M, lock0);
    let upper = (lock1, top);
    let rect = |(x0, x1): (f32, f32), (z0, z1): (f32, f32)| Rect { x0, x1, z0, z1 };
    match style {
        DoorStyle::SixPanel => {
            let frieze = top - 0.36;
            add(
                &mut d,
                &two,
                &[lower, (lock1, frieze - MULLION_M), (frieze, top)],
            );
        }
        DoorStyle::FourPanel => add(&mut d, &two, &[lower, upper]),
        DoorStyle::TwoPanel => add(&mut d, &one, &[lower, upper]),
        DoorStyle::HalfLite => {
            add(&mut d, &two, &[lower]);
            d.lite = Some((rect(one[0], upper), 3, 3));
        }
        DoorStyle::Craftsman => {
            let band = top - 0.38;
            add(&mut d, &two, &[(BOTTOM_RAIL_M, band - MULLION_M)]);
            d.lite = Some((rect(one[0], (band, top)), 3, 1));
        }
        DoorStyle::FlushLite => {
            let lite = rect((0.5 * w - 0.09, 0.5 * w + 0.09), (lock1 + 0.1, top - 0.1));
            d.lite = Some((lite, 1, 1));
        }
    }
    if d.lite.is_some_and(|(r, _, _)| r.x1 <= r.x0 || r.z1 <= r.z0) {
        d.lite = None;
    }
    d
}

/// What covers the pixel at `f` (face coordinates from the door's centre:
/// along, up; m) of a door `half` wide and tall, seen with footprint `fp`.
pub fn door_face(f: Vec2, half: Vec2, fp: f32, layout: &DoorLayout) -> DoorFace {
    let mut out = DoorFace::default();
    let (w_all, h_all) = (2.0 * half.x, 2.0 * half.y);
    let x = f.x + half.x;
    let z = f.y + half.y;
    // The leaf within the casing; the sill has none.
    let leaf = Rect {
        x0: CASING_M,
        x1: w_all - CASING_M,
        z0: -1.0,
        z1: h_all - CASING_M,
    };
    let p = Vec2::new(x, z);
    let in_leaf = leaf.coverage(p, fp);
    out.casing = 1.0 - in_leaf;
    out.groove = leaf.outline(p, GROOVE_M, fp);
    if in_leaf <= 0.0 {
        return out;
    }
    let (w, h) = (leaf.x1 - leaf.x0, leaf.z1.max(0.0));
    let q = Vec2::new(x - leaf.x0, z);
    let div = divisions(layout.style, w, h);
    let sign = if layout.recessed { 1.0 } else { -1.0 };
    for r in div.panels() {
        out.groove += r.outline(q, GROOVE_M, fp);
        out.tilt += sign * bevel_tilt(q, r, BEVEL_M, fp);
    }
    if let Some((r, nx, nz)) = div.lite {
        let pane = r.shrink(GROOVE_M);
        let mut g = pane.coverage(q, fp);
        out.groove += r.outline(q, GROOVE_M, fp);
        if g > 0.0 {
            let mut bars = 0.0f32;
            for i in 1..nx {
                let bx = r.x0 + (r.x1 - r.x0) * i as f32 / nx as f32;
                bars = bars.max(interval_coverage(
                    q.x,
                    bx - 0.5 * MUNTIN_M,
                    bx + 0.5 * MUNTIN_M,
                    fp,
                ));
            }
            for i in 1..nz {
                let bz = r.z0 + (r.z1 - r.z0) * i as f32 / nz as f32;
                bars = bars.max(interval_coverage(
                    q.y,
                    bz - 0.5 * MUNTIN_M,
                    bz + 0.5 * MUNTIN_M,
                    fp,
                ));
            }
            g *= 1.0 - bars;
        }
        out.glass = g;
    }
    // Hardware on the latch side.
    let latch_x = if layout.hinge_low_x {
        w - BACKSET_M
    } else {
        BACKSET_M
    };
    let knob = disc_coverage(q.distance(Vec2::new(latch_x, KNOB_Z_M)), ROSETTE_M, fp);
    let bolt = disc_coverage(
        q.distance(Vec2::new(latch_x, DEADBOLT_Z_M)),
        0.85 * ROSETTE_M,
        fp,
    );
    let mut metal = knob.max(bolt);
    if layout.lever {
        let toward_hinge = if layout.hinge_low_x { -1.0 } else { 1.0 };
        let (l, t) = LEVER_M;
        let x_end = latch_x + toward_hinge * l;
        let lever = Rect {
            x0: latch_x.min(x_end),
            x1: latch_x.max(x_end),
            z0: KNOB_Z_M - 0.5 * t,
            z1: KNOB_Z_M + 0.5 * t,
        };
        metal = metal.max(lever.coverage(q, fp));
    }
    out.metal = metal * in_leaf;
    out.glass *= in_leaf;
    out.groove = out.groove.min(1.0);
    out.tilt *= in_leaf;
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    const HALF: Vec2 = Vec2::new(0.46, 1.02);

    fn layout(style: DoorStyle) -> DoorLayout {
        DoorLayout {
            style,
            recessed: true,
            hinge_low_x: true,
            lever: false,
            casing_like_leaf: false,
            finish: 0,
        }
    }

    #[test]
    fn the_casing_frames_the_sides_and_head_but_not_the_sill() {
        let l = layout(DoorStyle::SixPanel);
        let fp = 0.005;
        assert!((door_face(Vec2::new(-0.44, 0.0), HALF, fp, &l).casing - 1.0).abs() < 1e-4);
        assert!((door_face(Vec2::new(0.0, 1.0), HALF, fp, &l).casing - 1.0).abs() < 1e-4);
        assert!((door_face(Vec2::new(0.0, -1.01), HALF, fp, &l).casing - 0.0).abs() < 1e-4);
        assert!((door_face(Vec2::new(0.0, 0.0), HALF, fp, &l).casing - 0.0).abs() < 1e-4);
    }

    #[test]
    fn bevels_tilt_toward_a_recessed_panels_centre_and_away_from_a_raised_one() {
        let mut l = layout(DoorStyle::TwoPanel);
        let fp = 0.002;
        // Just inside the lower panel's bottom edge (leaf z = 0.22 m).
        let f = Vec2::new(0.0, BOTTOM_RAIL_M + 0.01 - HALF.y);
        let t = door_face(f, HALF, fp, &l).tilt;
        assert!(t.y > 0.5 && t.x.abs() < 1e-6, "{t}");
        l.recessed = false;
        let t = door_face(f, HALF, fp, &l).tilt;
        assert!(t.y < -0.5, "{t}");
        // The panel's field is flat.
        let c = door_face(Vec2::new(0.0, 0.55 - HALF.y), HALF, fp, &l);
        assert_eq!(c.tilt, Vec2::ZERO);
    }

    #[test]
    fn the_knob_is_on_the_latch_side_at_hand_height() {
        let mut l = layout(DoorStyle::FourPanel);
        let fp = 0.004;
        let leaf_w = 2.0 * HALF.x - 2.0 * CASING_M;
        let at = |x_leaf: f32| Vec2::new(x_leaf + CASING_M - HALF.x, KNOB_Z_M - HALF.y);
        assert!((door_face(at(leaf_w - BACKSET_M), HALF, fp, &l).metal - 1.0).abs() < 1e-4);
        assert!((door_face(at(BACKSET_M), HALF, fp, &l).metal - 0.0).abs() < 1e-4);
        l.hinge_low_x = false;
        assert!((door_face(at(BACKSET_M), HALF, fp, &l).metal - 1.0).abs() < 1e-4);
    }

    #[test]
    fn a_half_lite_has_glass_above_the_lock_rail_and_muntins_across_it() {
        let l = layout(DoorStyle::HalfLite);
        let fp = 0.003;
        let leaf_w = 2.0 * HALF.x - 2.0 * CASING_M;
        let x_pane = STILE_M + (leaf_w - 2.0 * STILE_M) / 6.0 + CASING_M - HALF.x;
        assert!(
            (door_face(Vec2::new(x_pane, 1.5 - HALF.y), HALF, fp, &l).glass - 1.0).abs() < 1e-4
        );
        assert!(
            (door_face(Vec2::new(x_pane, 0.5 - HALF.y), HALF, fp, &l).glass - 0.0).abs() < 1e-4
        );
        let x_bar = STILE_M + (leaf_w - 2.0 * STILE_M) / 3.0 + CASING_M - HALF.x;
        assert!((door_face(Vec2::new(x_bar, 1.5 - HALF.y), HALF, fp, &l).glass - 0.0).abs() < 1e-4);
    }

    #[test]
    fn from_far_away_details_average_out_smoothly() {
        // A 10 cm footprint (the aerial view): no coverage jumps from 0 to 1
        // between neighbouring samples a tenth of a footprint apart.
        let l = layout(DoorStyle::SixPanel);
        let fp = 0.1;
        let mut prev = door_face(Vec2::new(-HALF.x, 0.3), HALF, fp, &l);
        for i in 1..=92 {
            let f = Vec2::new(-HALF.x + i as f32 * 0.01, 0.3);
            let c = door_face(f, HALF, fp, &l);
            assert!((c.casing - prev.casing).abs() <= 0.11, "{f}");
            assert!((c.groove - prev.groove).abs() <= 0.11, "{f}");
            // The normal turns at a bevel's mitre, as a real one does, but
            // never further than a bevel's slope.
            assert!(c.tilt.length() <= BEVEL_SLOPE + 1e-4, "{f}");
            prev = c;
        }
    }

    #[test]
    fn every_style_is_drawn_from_some_seed() {
        let mut seen = std::collections::HashSet::new();
        for s in 0..200u32 {
            seen.insert(format!("{:?}", DoorStyle::from_seed(s)));
        }
        assert_eq!(seen.len(), 6);
    }
}
