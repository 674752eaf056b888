//! The house: walls with their doors and windows, the porch, the garage,
//! and the roof (gable, hip or flat, on a rectangle or any simple polygon),
//! each part an object of its own in the geometry's table.

use super::*;

fn roof_material(kind: RoofMaterial) -> (MaterialKind, &'static [[f32; 3]]) {
    match kind {
        RoofMaterial::Shingles => (MaterialKind::Shingles, &SHINGLE_COLORS),
        RoofMaterial::Metal => (MaterialKind::MetalRoof, &METAL_COLORS),
        RoofMaterial::Membrane => (MaterialKind::FlatRoof, &MEMBRANE_COLORS),
    }
}

pub(super) fn build_house(b: &mut Builder, house: &House, id: LotId, rng: &mut ChaCha8Rng) {
    let lid = Some(id);
    let walls = b.object(ObjectKind::HouseWall, lid);
    let roof_o = b.object(ObjectKind::HouseRoof, lid);
    let (wall_kind, wall_palette): (MaterialKind, &[[f32; 3]]) = match house.wall_material {
        WallMaterial::Siding => (MaterialKind::Siding, &SIDING_COLORS),
        WallMaterial::Brick => (MaterialKind::Brick, &BRICK_COLORS),
    };
    let drawn_wall = pick(rng, wall_palette);
    let wall_col = house
        .wall_color
        .unwrap_or_else(|| jitter(rng, drawn_wall, 0.08));
    let wall_s = b.surface(wall_kind, wall_col, AerialClass::Other, walls, 0);
    let (roof_kind, palette) = roof_material(house.roof.material);
    let drawn_roof = pick(rng, palette);
    let roof_col = house
        .roof
        .color
        .unwrap_or_else(|| jitter(rng, drawn_roof, 0.12));
    let roof_s = b.surface(roof_kind, roof_col, AerialClass::Roof, roof_o, 0);

    // Recessed doors cut niches into their walls.
    let niches: Vec<Niche> = house
        .doors
        .iter()
        .filter(|d| d.recess_m > 0.0)
        .filter_map(|d| {
            let w = wall_at(house, d.position)?;
            Some(Niche {
                center: d.position,
                normal: w.normal,
                half_width_m: 0.5 * d.width_m + NICHE_MARGIN_M,
                depth_m: d.recess_m,
                height_m: d.height_m + 0.1,
            })
        })
        .collect();

    for part in house.body_parts() {
        let poly = &part.polygon;
        let n = poly.len();
        let h = part.wall_height_m;
        for i in 0..n {
            let (a, c) = (poly[i], poly[(i + 1) % n]);
            let along = (c - a).normalize_or_zero();
            let inward = -outward_normal_ccw(a, c);
            // Extend by half a thickness so corners close.
            let a2 = a - along * (0.5 * WALL_THICKNESS_M);
            let c2 = c + along * (0.5 * WALL_THICKNESS_M);
            let here: Vec<&Niche> = niches
                .iter()
                .filter(|ni| {
                    dist_point_segment(ni.center, a, c) < 0.15 && ni.normal.dot(-inward) > 0.9
                })
                .collect();
            if here.is_empty() {
                b.slab(
                    a2,
                    c2,
                    inward,
                    0.5 * WALL_THICKNESS_M,
                    WALL_THICKNESS_M,
                    0.0,
                    h,
                    wall_s,
                );
            } else {
                // Split the wall around each niche (sorted along the wall).
                let mut cuts: Vec<(f32, f32, &Niche)> = here
                    .iter()
                    .map(|ni| {
                        let t = (ni.center - a2).dot(along);
                        (t - ni.half_width_m, t + ni.half_width_m, *ni)
                    })
                    .collect();
                cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
                let mut start = 0.0;
                for (t0, t1, ni) in cuts {
                    let p0 = a2 + along * start;
                    let p1 = a2 + along * t0.max(start);
                    b.slab(
                        p0,
                        p1,
                        inward,
                        0.5 * WALL_THICKNESS_M,
                        WALL_THICKNESS_M,
                        0.0,
                        h,
                        wall_s,
                    );
                    let q0 = a2 + along * t0;
                    let q1 = a2 + along * t1;
                    // Header above the opening.
                    b.slab(
                        q0,
                        q1,
                        inward,
                        0.5 * WALL_THICKNESS_M,
                        WALL_THICKNESS_M,
                        ni.height_m,
                        h,
                        wall_s,
                    );
                    // Jambs, back wall and soffit of the niche.
                    let d = ni.depth_m;
                    b.slab(
                        q0,
                        q0 + inward * d,
                        along,
                        0.0,
                        0.1,
                        0.0,
                        ni.height_m,
                        wall_s,
                    );
                    b.slab(
                        q1,
                        q1 + inward * d,
                        -along,
                        0.0,
                        0.1,
                        0.0,
                        ni.height_m,
                        wall_s,
                    );
                    b.slab(
                        q0 + inward * d,
                        q1 + inward * d,
                        inward,
                        0.05,
                        0.1,
                        0.0,
                        ni.height_m,
                        wall_s,
                    );
                    b.slab(
                        q0,
                        q1,
                        inward,
                        0.5 * d,
                        d,
                        ni.height_m - 0.02,
                        ni.height_m + 0.05,
                        wall_s,
                    );
                    start = t1;
                }
                b.slab(
                    a2 + along * start,
                    c2,
                    inward,
                    0.5 * WALL_THICKNESS_M,
                    WALL_THICKNESS_M,
                    0.0,
                    h,
                    wall_s,
                );
            }
        }
        let rect = match (&house.footprint, part.is_garage) {
            (_, true) => house
                .garage
                .map(|g| (g.center, g.half_depth_m, g.half_width_m)),
            (Footprint::Wings { .. }, false) => rect_params(house, poly),
            (Footprint::Polygon { .. }, false) => None,
        };
        let surface = if part.is_garage {
            let (k, pal) = roof_material(part.roof.material);
            let col = if part.roof.material == house.roof.material {
                roof_col
            } else {
                {
                    let base = pick(rng, pal);
                    jitter(rng, base, 0.12)
                }
            };
            b.surface(
                k,
                part.roof.color.unwrap_or(col),
                AerialClass::Roof,
                roof_o,
                1,
            )
        } else {
            roof_s
        };
        match rect {
            Some((c, hd, hw)) => rect_roof(b, house, c, hd, hw, h, &part.roof, surface, wall_s),
            None => polygon_roof(b, poly, h, &part.roof, surface),
        }
    }

    if let Some(p) = house.porch {
        let porch = b.object(ObjectKind::Porch, lid);
        let slab_s = b.surface(
            MaterialKind::Concrete,
            jitter(rng, CONCRETE, 0.1),
            AerialClass::Paved,
            porch,
            0,
        );
        let roof_ps = b.surface(roof_kind, roof_col, AerialClass::Roof, porch, 1);
        let post_s = b.surface(
            MaterialKind::PaintedWood,
            FENCE_WHITE,
            AerialClass::Other,
            porch,
            2,
        );
        if let Some(poly) = house.porch_polygon() {
            b.patch(&poly, slab_s, priority::PORCH);
        }
        let (f, s) = (house.front_dir(), house.side_dir());
        let hd = p.half_depth_m + PORCH_ROOF_OVERHANG_M;
        let hw = p.half_width_m + PORCH_ROOF_OVERHANG_M;
        let z_front = p.roof_height_m;
        let z_back = z_front + 2.0 * hd * PORCH_ROOF_PITCH_DEG.to_radians().tan();
        let at = |df: f32, ds: f32, z: f32| (p.center + f * df + s * ds).extend(z);
        b.quad(
            at(hd, -hw, z_front),
            at(hd, hw, z_front),
            at(-hd, hw, z_back),
            at(-hd, -hw, z_back),
            roof_ps,
        );
        for side in [-1.0, 1.0] {
            let post =
                p.center + f * (p.half_depth_m - 0.15) + s * (side * (p.half_width_m - 0.15));
            b.prim(
                Shape::Cylinder {
                    base: post.extend(0.0),
                    radius: PORCH_POST_RADIUS_M,
                    height: z_front,
                },
                post_s,
            );
        }
    }

    let door_base = pick(rng, &DOOR_COLORS);
    for d in &house.doors {
        let Some(w) = wall_at(house, d.position) else {
            continue;
        };
        let (kind, mk) = match d.kind {
            DoorKind::Front => (ObjectKind::FrontDoor, MaterialKind::EntryDoor),
            DoorKind::Back => (ObjectKind::BackDoor, MaterialKind::EntryDoor),
            DoorKind::Garage => (ObjectKind::GarageDoor, MaterialKind::GarageDoor),
        };
        let o = b.object(kind, lid);
        let col = match d.kind {
            DoorKind::Garage => GARAGE_DOOR,
            DoorKind::Front | DoorKind::Back => door_color(door_base, wall_col, o),
        };
        let s = b.surface(mk, d.color.unwrap_or(col), AerialClass::Other, o, 0);
        let face = d.position - w.normal * d.recess_m;
        opening(b, face, w.along, w.normal, d.width_m, 0.0, d.height_m, s);
    }
    for win in &house.windows {
        let Some(w) = wall_at(house, win.position) else {
            continue;
        };
        let o = b.object(ObjectKind::Window, lid);
        let s = b.surface(MaterialKind::Window, WINDOW, AerialClass::Other, o, 0);
        opening(
            b,
            win.position,
            w.along,
            w.normal,
            win.width_m,
            win.sill_m,
            win.sill_m + win.height_m,
            s,
        );
    }
}

/// A house door's colour: the house's drawn palette colour, or one of the
/// less common colours, or the wall's own a shade darker (doors painted to
/// match the house are common, and a detector must find them too). The
/// choice hashes the door's object id, so the generator's random stream, and
/// every house built after this one, stays as it was.
fn door_color(drawn: [f32; 3], wall: [f32; 3], object: ObjectId) -> [f32; 3] {
    let h = splitmix64(u64::from(object) ^ DOOR_COLOR_SALT);
    let u = (h & 0xffff) as f32 / 65536.0;
    let v = ((h >> 16) & 0xffff) as f32 / 65536.0;
    if u < DOOR_LIKE_WALL_SHARE {
        let k = 0.78 + 0.14 * v;
        wall.map(|c| (c * k).clamp(0.0, 1.0))
    } else if u < DOOR_LIKE_WALL_SHARE + DOOR_OTHER_SHARE {
        let i = ((h >> 32) as usize) % DOOR_OTHER_COLORS.len();
        DOOR_OTHER_COLORS[i]
    } else {
        drawn
    }
}

struct Niche {
    center: Vec2,
    normal: Vec2,
    half_width_m: f32,
    depth_m: f32,
    height_m: f32,
}

/// A door or window leaf standing just proud of the wall face at `face`.
#[allow(clippy::too_many_arguments)]
fn opening(
    b: &mut Builder,
    face: Vec2,
    along: Vec2,
    normal: Vec2,
    width: f32,
    z0: f32,
    z1: f32,
    s: Surface,
) {
    let c = face + normal * (WINDOW_PROUD_M - 0.5 * OPENING_THICKNESS_M);
    b.prim(
        Shape::Cuboid {
            center: c.extend(0.5 * (z0 + z1)),
            half_extents: Vec3::new(0.5 * width, 0.5 * OPENING_THICKNESS_M, 0.5 * (z1 - z0)),
            yaw: along.y.atan2(along.x),
        },
        s,
    );
}

/// Recovers (centre, half depth, half width) of a wing rectangle polygon.
fn rect_params(house: &House, poly: &[Vec2]) -> Option<(Vec2, f32, f32)> {
    if poly.len() != 4 {
        return None;
    }
    let c = centroid(poly);
    let (f, s) = (house.front_dir(), house.side_dir());
    let hd = poly
        .iter()
        .map(|v| (*v - c).dot(f).abs())
        .fold(0.0, f32::max);
    let hw = poly
        .iter()
        .map(|v| (*v - c).dot(s).abs())
        .fold(0.0, f32::max);
    Some((c, hd, hw))
}

/// Gable, hip or flat roof over a rectangle on the house axes.
#[allow(clippy::too_many_arguments)]
fn rect_roof(
    b: &mut Builder,
    house: &House,
    c: Vec2,
    hd: f32,
    hw: f32,
    wall_h: f32,
    roof: &crate::world::model::Roof,
    s: Surface,
    wall_s: Surface,
) {
    let (f, sd) = (house.front_dir(), house.side_dir());
    // Ridge along the longer axis: u long, v short.
    let (u, v, l, sh) = if hd >= hw {
        (f, sd, hd, hw)
    } else {
        (sd, f, hw, hd)
    };
    let o = roof.overhang_m;
    let at = |du: f32, dv: f32, z: f32| (c + u * du + v * dv).extend(z);
    match roof.kind {
        RoofKind::Flat => {
            let yaw = f.y.atan2(f.x);
            b.prim(
                Shape::Cuboid {
                    center: c.extend(wall_h + 0.5 * FLAT_ROOF_THICKNESS_M),
                    half_extents: Vec3::new(hd + o, hw + o, 0.5 * FLAT_ROOF_THICKNESS_M),
                    yaw,
                },
                s,
            );
        }
        RoofKind::Gable | RoofKind::Hip => {
            let tan = roof.pitch_deg.to_radians().tan();
            let z_eave = wall_h - o * tan;
            let z_ridge = wall_h + sh * tan;
            let (lo, vo) = (l + o, sh + o);
            if roof.kind == RoofKind::Gable {
                for side in [-1.0f32, 1.0] {
                    b.quad(
                        at(-lo, side * vo, z_eave),
                        at(lo, side * vo, z_eave),
                        at(lo, 0.0, z_ridge),
                        at(-lo, 0.0, z_ridge),
                        s,
                    );
                }
                for end in [-1.0f32, 1.0] {
                    b.tri(
                        at(end * l, -sh, wall_h),
                        at(end * l, sh, wall_h),
                        at(end * l, 0.0, z_ridge),
                        wall_s,
                    );
                }
            } else {
                let r = (l - sh).max(0.0);
                for side in [-1.0f32, 1.0] {
                    b.quad(
                        at(-lo, side * vo, z_eave),
                        at(lo, side * vo, z_eave),
                        at(r, 0.0, z_ridge),
                        at(-r, 0.0, z_ridge),
                        s,
                    );
                }
                for end in [-1.0f32, 1.0] {
                    b.tri(
                        at(end * lo, -vo, z_eave),
                        at(end * lo, vo, z_eave),
                        at(end * r, 0.0, z_ridge),
                        s,
                    );
                }
            }
        }
    }
}

/// Roof over an arbitrary outline: a tent roof (every eave edge sloping up to
/// the centroid) when the outline is star-shaped about its centroid and the
/// roof is pitched, else a flat roof (ear-clipped).
fn polygon_roof(
    b: &mut Builder,
    poly: &[Vec2],
    wall_h: f32,
    roof: &crate::world::model::Roof,
    s: Surface,
) {
    let eave = offset_polygon(poly, roof.overhang_m);
    let c = centroid(poly);
    let n = eave.len();
    let star = (0..n).all(|i| (eave[i] - c).perp_dot(eave[(i + 1) % n] - c) > 1e-4);
    if roof.kind != RoofKind::Flat && star && roof.pitch_deg > 0.0 {
        let tan = roof.pitch_deg.to_radians().tan();
        let inner = (0..poly.len())
            .map(|i| dist_point_segment(c, poly[i], poly[(i + 1) % poly.len()]))
            .fold(f32::INFINITY, f32::min);
        let apex = c.extend(wall_h + inner * tan);
        let z_eave = wall_h - roof.overhang_m * tan;
        for i in 0..n {
            b.tri(
                eave[i].extend(z_eave),
                eave[(i + 1) % n].extend(z_eave),
                apex,
                s,
            );
        }
    } else {
        let z = wall_h + FLAT_ROOF_THICKNESS_M;
        for [i, j, k] in ear_clip(&eave) {
            b.tri(eave[i].extend(z), eave[j].extend(z), eave[k].extend(z), s);
        }
    }
}

/// Ear-clipping triangulation of a simple counter-clockwise polygon.
fn ear_clip(poly: &[Vec2]) -> Vec<[usize; 3]> {
    let mut idx: Vec<usize> = (0..poly.len()).collect();
    let mut out = Vec::new();
    let mut guard = 0;
    while idx.len() > 3 && guard < 10 * poly.len() {
        guard += 1;
        let m = idx.len();
        let mut clipped = false;
        for k in 0..m {
            let (i, j, l) = (idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]);
            let (a, bb, c) = (poly[i], poly[j], poly[l]);
            if (bb - a).perp_dot(c - bb) <= 0.0 {
                continue;
            }
            let inside = idx.iter().any(|&q| {
                q != i && q != j && q != l && {
                    let p = poly[q];
                    (bb - a).perp_dot(p - a) > 0.0
                        && (c - bb).perp_dot(p - bb) > 0.0
                        && (a - c).perp_dot(p - c) > 0.0
                }
            });
            if !inside {
                out.push([i, j, l]);
                idx.remove(k);
                clipped = true;
                break;
            }
        }
        if !clipped {
            break;
        }
    }
    if idx.len() == 3 {
        out.push([idx[0], idx[1], idx[2]]);
    }
    out
}
