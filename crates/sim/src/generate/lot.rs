//! One lot: the house plan (drawn first, as numbers in the lot's own frame),
//! then everything on the lot placed around it.
//!
//! Lot frame: `x` along the street (the house's side axis), `y` toward the
//! street (the house's front axis); the lot spans `x` in `[-w/2, w/2]` and
//! `y` in `[-depth, 0]`, the front line `y = 0` meets the sidewalk.

use glam::Vec2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{GeneratorParams, Range, draw, prob, weighted};
use crate::world::{
    Bush, Car, Door, DoorKind, DoorPlacement, Fence, FlowerBed, Footprint, Garage, House, Lot,
    PavedArea, PavedKind, Paving, Porch, Roof, RoofKind, RoofMaterial, Tree, WallMaterial, Window,
    Wing, wall_at,
};
use doorstep_core::rng::derive_seed;

/// Minimum side yard between the house (or garage) and the lot line (m).
const MIN_SIDE_YARD_M: f32 = 1.6;
/// Side yard on the garage side when the door is around the side (room for
/// the walkway past the garage) (m).
const PAST_GARAGE_SIDE_YARD_M: f32 = 2.4;
/// Back yards are at least this deep (m).
const MIN_BACK_YARD_M: f32 = 10.0;
/// Garage depth (m).
const GARAGE_DEPTH_M: Range = [6.0, 7.0];
/// Single and double garage widths (m).
const SINGLE_GARAGE_W_M: Range = [3.4, 4.0];
const DOUBLE_GARAGE_W_M: Range = [6.0, 6.8];
/// Behind the garage the side wall must be this long for a past-garage door (m).
const PAST_GARAGE_WALL_M: f32 = 3.4;
/// Projection of an L's front wing past the main facade (m).
const L_PROJECTION_M: Range = [2.5, 4.0];
/// Front door sizes (m).
const DOOR_WIDTH_M: Range = [0.9, 1.1];
const DOOR_HEIGHT_M: Range = [2.0, 2.2];
/// Recess of a door in the L's inner corner (m).
const RECESS_M: Range = [0.5, 0.9];
/// Walkway width (m).
const WALKWAY_W_M: Range = [1.0, 1.4];
/// Window size and spacing (m).
const WINDOW_W_M: Range = [0.9, 1.5];
const WINDOW_H_M: f32 = 1.2;
const WINDOW_SILL_M: f32 = 0.9;
const WINDOW_SPACING_M: f32 = 2.8;
/// Storey height above which a second row of windows is added (m).
const TWO_STOREY_WALL_M: f32 = 5.2;

/// The lot's placement in the world.
pub struct LotFrame {
    /// World position of the lot frame origin (middle of the front line).
    pub origin: Vec2,
    /// Unit world direction of the lot frame's `y` (toward the street).
    pub f: Vec2,
}

impl LotFrame {
    fn s(&self) -> Vec2 {
        self.f.perp()
    }

    fn p(&self, x: f32, y: f32) -> Vec2 {
        self.origin + self.s() * x + self.f * y
    }

    /// A lot-frame axis-aligned rectangle `[x0, x1] x [y0, y1]` as a world polygon.
    fn rect(&self, x0: f32, x1: f32, y0: f32, y1: f32) -> Vec<Vec2> {
        let (xa, xb) = (x0.min(x1), x0.max(x1));
        let (ya, yb) = (y0.min(y1), y0.max(y1));
        vec![
            self.p(xa, ya),
            self.p(xb, ya),
            self.p(xb, yb),
            self.p(xa, yb),
        ]
    }

    fn facing(&self) -> f32 {
        self.f.y.atan2(self.f.x)
    }
}

/// An axis-aligned rectangle in the lot frame.
#[derive(Debug, Clone, Copy)]
struct R {
    x0: f32,
    x1: f32,
    y0: f32,
    y1: f32,
}

impl R {
    fn c(&self) -> (f32, f32) {
        (0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1))
    }
    fn hw(&self) -> f32 {
        0.5 * (self.x1 - self.x0)
    }
    fn hd(&self) -> f32 {
        0.5 * (self.y1 - self.y0)
    }
    fn grow(&self, m: f32) -> R {
        R {
            x0: self.x0 - m,
            x1: self.x1 + m,
            y0: self.y0 - m,
            y1: self.y1 + m,
        }
    }
    /// Whether the interiors of two rectangles overlap.
    fn overlaps(&self, o: &R) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
    /// Distance from a point (0 inside).
    fn dist(&self, x: f32, y: f32) -> f32 {
        let dx = (self.x0 - x).max(x - self.x1).max(0.0);
        let dy = (self.y0 - y).max(y - self.y1).max(0.0);
        (dx * dx + dy * dy).sqrt()
    }
}

/// Everything drawn for one lot, in the lot frame.
pub struct LotPlan {
    width: f32,
    depth: f32,
    /// Lot-frame distance from the front line to the road edge (sidewalk + verge).
    curb_y: f32,
    placement: DoorPlacement,
    roof: Roof,
    garage_roof: Roof,
    wall_h: f32,
    garage_h: f32,
    wall_material: WallMaterial,
    main: R,
    front_wing: Option<R>,
    garage: R,
    /// Garage side: +1 toward +x.
    g: f32,
    door_w: f32,
    door_h: f32,
    cluttered: bool,
}

fn sign(rng: &mut ChaCha8Rng) -> f32 {
    if rng.random_bool(0.5) { 1.0 } else { -1.0 }
}

impl LotPlan {
    /// Draws the house plan for a lot `width` wide.
    pub fn draw(lot_seed: u64, params: &GeneratorParams, width: f32, curb_y: f32) -> LotPlan {
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(lot_seed, "plan"));
        let placement = DoorPlacement::ALL[weighted(&mut rng, &params.door_placement_weights)];
        let roof_kind = [RoofKind::Gable, RoofKind::Hip, RoofKind::Flat]
            [weighted(&mut rng, &params.roof_weights)];
        let l_shape = placement == DoorPlacement::RecessedL
            || (placement != DoorPlacement::PastGarage && rng.random_bool(prob(params.p_l_shape)));
        let setback = draw(&mut rng, params.front_setback_m).max(5.0);
        let wall_h = draw(&mut rng, params.wall_height_m).max(2.5);
        let g = sign(&mut rng);
        let garage_h = (rng.random_range(2.6..3.0f32)).min(wall_h);
        let double = rng.random_bool(0.5);
        let garage_d = draw(&mut rng, GARAGE_DEPTH_M);
        let side_g = if placement == DoorPlacement::PastGarage {
            PAST_GARAGE_SIDE_YARD_M
        } else {
            MIN_SIDE_YARD_M
        };
        let avail = width - MIN_SIDE_YARD_M - side_g;
        let min_house_w = params.house_width_m[0]
            .min(params.house_width_m[1])
            .max(6.0);
        let mut garage_w = draw(
            &mut rng,
            if double {
                DOUBLE_GARAGE_W_M
            } else {
                SINGLE_GARAGE_W_M
            },
        );
        if double && avail - garage_w < min_house_w {
            garage_w = draw(&mut rng, SINGLE_GARAGE_W_M);
        }
        let max_w = params.house_width_m[0]
            .max(params.house_width_m[1])
            .min(avail - garage_w);
        let house_w = draw(&mut rng, [min_house_w.min(max_w), max_w]).max(5.0);
        let mut house_d = draw(&mut rng, params.house_depth_m).max(6.0);
        if placement == DoorPlacement::PastGarage {
            house_d = house_d.max(garage_d + PAST_GARAGE_WALL_M);
        }
        let projection = if l_shape {
            draw(&mut rng, L_PROJECTION_M)
        } else {
            0.0
        };
        if l_shape {
            house_d = (house_d - 0.5 * projection).max(7.0);
        }
        let slack = (avail - garage_w - house_w).max(0.0);
        // Left edge of the house+garage block, keeping the side yards.
        let left_yard = if g > 0.0 { MIN_SIDE_YARD_M } else { side_g };
        let x_lo = -0.5 * width + left_yard + rng.random_range(0.0..=1.0f32) * slack;
        let (house_x0, garage_x0) = if g > 0.0 {
            (x_lo, x_lo + house_w)
        } else {
            (x_lo + garage_w, x_lo)
        };
        let main_front = -setback - projection;
        let main = R {
            x0: house_x0,
            x1: house_x0 + house_w,
            y0: main_front - house_d,
            y1: main_front,
        };
        let garage = R {
            x0: garage_x0,
            x1: garage_x0 + garage_w,
            y0: main_front - garage_d,
            y1: main_front,
        };
        let front_wing = l_shape.then(|| {
            let wf = rng.random_range(3.5f32..5.5).min(house_w - 3.5).max(3.0);
            // At the end of the main wing away from the garage.
            let (x0, x1) = if g > 0.0 {
                (main.x0, main.x0 + wf)
            } else {
                (main.x1 - wf, main.x1)
            };
            R {
                x0,
                x1,
                y0: main_front - 0.5 * house_d,
                y1: -setback,
            }
        });
        let total_depth = setback + projection + house_d;
        let depth = draw(&mut rng, params.lot_depth_m).max(total_depth + MIN_BACK_YARD_M);

        let pitch = match roof_kind {
            RoofKind::Gable => rng.random_range(20.0..40.0),
            RoofKind::Hip => rng.random_range(18.0..32.0),
            RoofKind::Flat => 0.0,
        };
        let material = match roof_kind {
            RoofKind::Flat => RoofMaterial::Membrane,
            _ if rng.random_bool(0.2) => RoofMaterial::Metal,
            _ => RoofMaterial::Shingles,
        };
        let overhang = if roof_kind == RoofKind::Flat {
            rng.random_range(0.1..0.3)
        } else {
            rng.random_range(0.3..0.7)
        };
        let roof = Roof {
            kind: roof_kind,
            pitch_deg: pitch,
            overhang_m: overhang,
            material,
            color: None,
        };
        let garage_roof = Roof {
            pitch_deg: if roof_kind == RoofKind::Flat {
                0.0
            } else {
                (pitch - 5.0).max(15.0)
            },
            ..roof
        };
        LotPlan {
            width,
            depth,
            curb_y,
            placement,
            roof,
            garage_roof,
            wall_h,
            garage_h,
            wall_material: if rng.random_bool(0.25) {
                WallMaterial::Brick
            } else {
                WallMaterial::Siding
            },
            main,
            front_wing,
            garage,
            g,
            door_w: draw(&mut rng, DOOR_WIDTH_M),
            door_h: draw(&mut rng, DOOR_HEIGHT_M).min(wall_h - 0.3),
            cluttered: rng.random_bool(prob(params.p_front_cluttered)),
        }
    }

    /// Places everything and returns the lot plus the driveway's extent along
    /// the lot frame's `x` (for keeping street cars off it).
    pub fn build(
        &self,
        fr: &LotFrame,
        lot_seed: u64,
        params: &GeneratorParams,
    ) -> (Lot, (f32, f32)) {
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(lot_seed, "layout"));
        let p = self;
        let main = p.main;
        let gar = p.garage;
        let g = p.g;
        let to_wing = |r: &R| {
            let (cx, cy) = r.c();
            Wing {
                center: fr.p(cx, cy),
                half_depth_m: r.hd(),
                half_width_m: r.hw(),
            }
        };
        let mut wings = vec![to_wing(&main)];
        if let Some(fw) = &p.front_wing {
            wings.push(to_wing(fw));
        }
        let (gcx, gcy) = gar.c();
        let garage = Garage {
            center: fr.p(gcx, gcy),
            half_depth_m: gar.hd(),
            half_width_m: gar.hw(),
            wall_height_m: p.garage_h,
            roof: p.garage_roof,
        };

        // Front door, porch and walkway.
        let walk_w = draw(&mut rng, WALKWAY_W_M);
        let drive = R {
            x0: (gar.x0 - 0.2).max(-0.5 * p.width + 0.3),
            x1: (gar.x1 + 0.2).min(0.5 * p.width - 0.3),
            y0: gar.y1,
            y1: p.curb_y,
        };
        let mut walks: Vec<R> = Vec::new();
        let mut porch = None;
        let mut porch_rect: Option<R> = None;
        let half_door = 0.5 * p.door_w;
        let (door_x, door_y, recess) = match p.placement {
            DoorPlacement::PlainSight | DoorPlacement::Porch | DoorPlacement::RecessedL => {
                let exposed = match &p.front_wing {
                    // The part of the main front not covered by the front wing.
                    Some(fw) if g > 0.0 => (fw.x1, main.x1),
                    Some(fw) => (main.x0, fw.x0),
                    None => (main.x0, main.x1),
                };
                let margin = 1.0 + half_door;
                let (x, y, recess) = match (p.placement, &p.front_wing) {
                    (DoorPlacement::RecessedL, Some(fw)) => {
                        let inner = if g > 0.0 { fw.x1 } else { fw.x0 };
                        let x = inner + g * (half_door + 0.55);
                        (x, main.y1, draw(&mut rng, RECESS_M))
                    }
                    (DoorPlacement::PlainSight, Some(fw)) => {
                        let (cx, _) = fw.c();
                        (cx + rng.random_range(-0.2..0.2) * fw.hw(), fw.y1, 0.0)
                    }
                    _ => {
                        let lo = exposed.0 + margin;
                        let hi = exposed.1 - margin;
                        let x = if hi > lo {
                            rng.random_range(lo..hi)
                        } else {
                            0.5 * (exposed.0 + exposed.1)
                        };
                        (x, main.y1, 0.0)
                    }
                };
                let mut walk_start = y;
                if p.placement == DoorPlacement::Porch {
                    let depth = rng.random_range(1.6..2.4);
                    let hw = rng
                        .random_range(1.2f32..2.5)
                        .min(0.5 * (exposed.1 - exposed.0) - 0.1)
                        .max(half_door + 0.4);
                    let cx = x.clamp(exposed.0 + hw, (exposed.1 - hw).max(exposed.0 + hw));
                    let rise = 2.0
                        * (0.5 * depth + crate::world::PORCH_ROOF_OVERHANG_M)
                        * 12f32.to_radians().tan();
                    porch_rect = Some(R {
                        x0: cx - hw,
                        x1: cx + hw,
                        y0: y,
                        y1: y + depth,
                    });
                    porch = Some(Porch {
                        center: fr.p(cx, y + 0.5 * depth),
                        half_depth_m: 0.5 * depth,
                        half_width_m: hw,
                        roof_height_m: (p.wall_h - 0.05 - rise).clamp(p.door_h + 0.15, 3.0),
                    });
                    walk_start = y + depth;
                }
                if rng.random_bool(0.55) {
                    // Straight to the sidewalk.
                    walks.push(R {
                        x0: x - 0.5 * walk_w,
                        x1: x + 0.5 * walk_w,
                        y0: walk_start - 0.05,
                        y1: 0.0,
                    });
                } else {
                    // Out a little, then across to the driveway.
                    let turn =
                        (walk_start + rng.random_range(1.2f32..2.2)).min(-0.5 * walk_w - 0.5);
                    walks.push(R {
                        x0: x - 0.5 * walk_w,
                        x1: x + 0.5 * walk_w,
                        y0: walk_start - 0.05,
                        y1: turn + 0.5 * walk_w,
                    });
                    let to = if g > 0.0 {
                        drive.x0 + 0.1
                    } else {
                        drive.x1 - 0.1
                    };
                    walks.push(R {
                        x0: x.min(to),
                        x1: x.max(to),
                        y0: turn - 0.5 * walk_w,
                        y1: turn + 0.5 * walk_w,
                    });
                }
                (x, y, recess)
            }
            DoorPlacement::PastGarage => {
                let house_edge = if g > 0.0 { main.x1 } else { main.x0 };
                let y = 0.5 * (gar.y0 + main.y0);
                let outer = if g > 0.0 { gar.x1 } else { gar.x0 };
                let a = outer + g * 0.25;
                let b = outer + g * (0.25 + walk_w);
                walks.push(R {
                    x0: a.min(b),
                    x1: a.max(b),
                    y0: y - 0.5 * walk_w,
                    y1: 0.0,
                });
                walks.push(R {
                    x0: house_edge.min(b),
                    x1: house_edge.max(b),
                    y0: y - 0.5 * walk_w,
                    y1: y + 0.5 * walk_w,
                });
                (house_edge, y, 0.0)
            }
        };
        let mut doors = vec![Door {
            kind: DoorKind::Front,
            placement: Some(p.placement),
            position: fr.p(door_x, door_y),
            width_m: p.door_w,
            height_m: p.door_h,
            recess_m: recess,
            color: None,
        }];
        let (gx, _) = gar.c();
        let double = gar.hw() > 2.5;
        let gd_w = if double {
            rng.random_range(4.6..5.0)
        } else {
            rng.random_range(2.4..2.7)
        };
        doors.push(Door {
            kind: DoorKind::Garage,
            placement: None,
            position: fr.p(gx, gar.y1),
            width_m: gd_w,
            height_m: rng.random_range(2.05f32..2.25).min(p.garage_h - 0.2),
            recess_m: 0.0,
            color: None,
        });
        let back_x = rng.random_range(main.x0 + 1.2..main.x1 - 1.2);
        if rng.random_bool(0.85) {
            doors.push(Door {
                kind: DoorKind::Back,
                placement: None,
                position: fr.p(back_x, main.y0),
                width_m: 0.9,
                height_m: p.door_h.min(2.0),
                recess_m: 0.0,
                color: None,
            });
        }

        let mut house = House {
            facing_rad: fr.facing(),
            footprint: Footprint::Wings { wings },
            wall_height_m: p.wall_h,
            roof: p.roof,
            wall_material: p.wall_material,
            wall_color: None,
            garage: Some(garage),
            porch,
            doors,
            windows: Vec::new(),
        };
        house.windows = windows(&house, &mut rng);

        // Paved areas.
        let paving = match rng.random_range(0..10) {
            0..6 => Paving::Concrete,
            6..8 => Paving::Asphalt,
            _ => Paving::Pavers,
        };
        let mut paved = vec![PavedArea {
            kind: PavedKind::Driveway,
            polygon: fr.rect(drive.x0, drive.x1, drive.y0, drive.y1),
            paving,
        }];
        let walk_paving = if rng.random_bool(0.3) {
            Paving::Pavers
        } else {
            Paving::Concrete
        };
        for w in &walks {
            paved.push(PavedArea {
                kind: PavedKind::Walkway,
                polygon: fr.rect(w.x0, w.x1, w.y0, w.y1),
                paving: walk_paving,
            });
        }

        // Things on the ground: keep clear of paving and the house.
        let mut keep_out: Vec<R> = walks.iter().map(|w| w.grow(0.3)).collect();
        keep_out.push(drive.grow(0.3));
        keep_out.extend(porch_rect.map(|r| r.grow(0.3)));
        let front_line = p.front_wing.map_or(main.y1, |fw| fw.y1);
        let body: Vec<R> = std::iter::once(main)
            .chain(p.front_wing)
            .chain(std::iter::once(gar))
            .collect();

        let mut bushes = Vec::new();
        let mut flower_beds = Vec::new();
        let n_bushes = if p.cluttered {
            rng.random_range(2..=6)
        } else {
            rng.random_range(0..=2)
        };
        let porch_r = p.placement == DoorPlacement::Porch;
        for _ in 0..n_bushes {
            for _try in 0..15 {
                // Foundation planting along the main front.
                let x = rng.random_range(main.x0 + 0.5..main.x1 - 0.5);
                let r = rng.random_range(0.35f32..0.75);
                let y = main.y1 + p.roof.overhang_m.min(0.4) + r + 0.1;
                let clear_door = (x - door_x).abs() > half_door + r + 1.0
                    || p.placement == DoorPlacement::PastGarage;
                let free = keep_out.iter().all(|k| k.dist(x, y) > r)
                    && body.iter().all(|b| b.dist(x, y) > r)
                    && (!porch_r || (x - door_x).abs() > 3.0);
                if clear_door && free {
                    bushes.push(Bush {
                        position: fr.p(x, y),
                        radius_m: r,
                        height_m: rng.random_range(0.6..1.4),
                    });
                    break;
                }
            }
        }
        if rng.random_bool(0.35) && p.placement != DoorPlacement::RecessedL {
            // A flower bed along the front, on the side of the door away from the garage.
            let (x0, x1) = if g > 0.0 {
                (main.x0 + 0.3, door_x - half_door - 0.8)
            } else {
                (door_x + half_door + 0.8, main.x1 - 0.3)
            };
            let y0 = front_line.max(main.y1) + p.roof.overhang_m;
            let r = R {
                x0,
                x1,
                y0,
                y1: y0 + 1.0,
            };
            if x1 - x0 > 1.5 && keep_out.iter().all(|k| !k.overlaps(&r)) && p.front_wing.is_none() {
                flower_beds.push(FlowerBed {
                    polygon: fr.rect(r.x0, r.x1, r.y0, r.y1),
                });
                // Low plants in the bed.
                let (_, cy) = r.c();
                for _ in 0..rng.random_range(2..=4) {
                    let pr = rng.random_range(0.2f32..0.4);
                    bushes.push(Bush {
                        position: fr.p(rng.random_range(r.x0 + pr..r.x1 - pr), cy),
                        radius_m: pr,
                        height_m: rng.random_range(0.3..0.6),
                    });
                }
            }
        }

        let mut trees = Vec::new();
        let n_front_trees = if p.cluttered {
            rng.random_range(1..=2)
        } else {
            0
        };
        place_trees(
            &mut trees,
            &mut rng,
            fr,
            n_front_trees,
            (-0.5 * p.width + 0.8, 0.5 * p.width - 0.8),
            (front_line + 2.0, -0.8),
            &keep_out,
            &body,
            [2.0, 3.8],
        );
        let back = (draw(&mut rng, params.back_trees).round().max(0.0)) as usize;
        place_trees(
            &mut trees,
            &mut rng,
            fr,
            back,
            (-0.5 * p.width + 1.0, 0.5 * p.width - 1.0),
            (-p.depth + 1.2, main.y0 - 2.5),
            &keep_out,
            &body,
            [2.0, 4.2],
        );

        let mut cars = Vec::new();
        let p_car = if p.cluttered {
            0.85
        } else {
            prob(params.p_car_open_front)
        };
        if rng.random_bool(p_car) {
            let bays = if double && rng.random_bool(0.4) { 2 } else { 1 };
            for k in 0..bays {
                let len = rng.random_range(4.3f32..5.0);
                let bay_x = if bays == 2 {
                    gx + (k as f32 - 0.5) * 2.9
                } else {
                    gx + rng.random_range(-0.3..0.3)
                };
                // Parked on the lot, not across the sidewalk.
                let room = -drive.y0;
                let y = drive.y0
                    + 0.6
                    + 0.5 * len
                    + rng.random_range(0.0f32..1.0) * (room - len - 1.2).max(0.0);
                let heading = if rng.random_bool(0.7) {
                    fr.facing()
                } else {
                    fr.facing() + std::f32::consts::PI
                };
                cars.push(Car {
                    position: fr.p(bay_x, y.min(-0.3 - 0.5 * len)),
                    heading_rad: heading,
                    length_m: len,
                    width_m: rng.random_range(1.75..1.95),
                    height_m: rng.random_range(1.4..1.9),
                    color: None,
                });
            }
        }

        // Back-yard fence from the house's back line to the back of the lot.
        let mut fences = Vec::new();
        if rng.random_bool(prob(params.p_fence)) {
            let inset = 0.12;
            let (xl, xr) = (-0.5 * p.width + inset, 0.5 * p.width - inset);
            let yb = -p.depth + inset;
            let start = main.y0 + 0.5;
            fences.push(Fence {
                points: vec![fr.p(xl, start), fr.p(xl, yb), fr.p(xr, yb), fr.p(xr, start)],
                height_m: rng.random_range(1.2..1.9),
            });
            // Back bushes along the fence.
            for _ in 0..rng.random_range(0..=3) {
                let r = rng.random_range(0.5f32..1.0);
                let x = rng.random_range(xl + r + 0.2..xr - r - 0.2);
                let y = yb + r + 0.2;
                bushes.push(Bush {
                    position: fr.p(x, y),
                    radius_m: r,
                    height_m: rng.random_range(0.8..1.8),
                });
            }
        }

        let boundary = fr.rect(-0.5 * p.width, 0.5 * p.width, -p.depth, 0.0);
        let lot = Lot {
            boundary,
            house,
            paved,
            flower_beds,
            trees,
            bushes,
            cars,
            fences,
        };
        (lot, (drive.x0, drive.x1))
    }
}

#[allow(clippy::too_many_arguments)]
fn place_trees(
    trees: &mut Vec<Tree>,
    rng: &mut ChaCha8Rng,
    fr: &LotFrame,
    n: usize,
    xr: (f32, f32),
    yr: (f32, f32),
    keep_out: &[R],
    body: &[R],
    canopy_r: Range,
) {
    if xr.1 <= xr.0 || yr.1 <= yr.0 {
        return;
    }
    let mut placed: Vec<(f32, f32, f32)> = Vec::new();
    for _ in 0..n {
        for _try in 0..30 {
            let x = rng.random_range(xr.0..xr.1);
            let y = rng.random_range(yr.0..yr.1);
            let r = draw(rng, canopy_r);
            // Trunks stand on grass; canopies may overhang paving but not the house.
            let ok = keep_out.iter().all(|k| k.dist(x, y) > 0.8)
                && body.iter().all(|b| b.dist(x, y) > r + 0.3)
                && placed.iter().all(|(px, py, pr)| {
                    ((x - px).powi(2) + (y - py).powi(2)).sqrt() > 0.7 * (r + pr)
                });
            if ok {
                placed.push((x, y, r));
                let height = rng.random_range(6.0f32..13.0);
                trees.push(Tree {
                    position: fr.p(x, y),
                    trunk_radius_m: rng.random_range(0.15..0.35),
                    canopy_base_m: rng.random_range(1.8f32..3.5).min(height - 2.0),
                    height_m: height,
                    canopy_radius_m: r,
                    lobes: rng.random_range(1..=3),
                });
                break;
            }
        }
    }
}

/// Windows along every outside wall of the living part, clear of doors.
fn windows(house: &House, rng: &mut ChaCha8Rng) -> Vec<Window> {
    let width = draw(rng, WINDOW_W_M);
    let mut out = Vec::new();
    let mut sills = vec![WINDOW_SILL_M];
    if house.wall_height_m >= TWO_STOREY_WALL_M {
        sills.push(0.5 * house.wall_height_m + WINDOW_SILL_M);
    }
    let sills: Vec<f32> = sills
        .into_iter()
        .filter(|s| s + WINDOW_H_M <= house.wall_height_m - 0.2)
        .collect();
    for poly in house.footprint_polygons() {
        let n = poly.len();
        for i in 0..n {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            let len = a.distance(b);
            let count = ((len - 1.0) / WINDOW_SPACING_M).floor().max(0.0) as usize;
            if count == 0 {
                continue;
            }
            let step = len / (count as f32 + 1.0);
            for k in 1..=count {
                let pos = a + (b - a) * (k as f32 * step / len);
                let Some(wall) = wall_at(house, pos) else {
                    continue;
                };
                let ends_ok = [
                    pos - wall.along * (0.5 * width),
                    pos + wall.along * (0.5 * width),
                ]
                .iter()
                .all(|e| wall_at(house, *e).is_some_and(|w| w.normal.dot(wall.normal) > 0.99));
                let clear = house.doors.iter().all(|d| {
                    let off = d.position - pos;
                    off.dot(wall.normal).abs() > 0.3
                        || off.dot(wall.along).abs() > 0.5 * (d.width_m + width) + 0.6
                });
                let porch_clear = house.porch.is_none_or(|pc| {
                    let q = pc.center - pos;
                    q.dot(wall.along).abs() > pc.half_width_m + 0.2
                        || q.dot(wall.normal).abs() > pc.half_depth_m + 0.3
                });
                if ends_ok && clear && porch_clear {
                    for s in &sills {
                        out.push(Window {
                            position: pos,
                            sill_m: *s,
                            width_m: width,
                            height_m: WINDOW_H_M,
                        });
                    }
                }
            }
        }
    }
    out
}
