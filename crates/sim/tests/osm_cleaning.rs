//! Polygon cleaning and house selection on hand-made map data: every kind of
//! broken outline is skipped with its reason, and a tiny street of houses gets
//! sensible lots, doors and driveways.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use doorstep_sim::osm::features::{self, ElementKind, SkipReason};
use doorstep_sim::osm::projection::LocalFrame;
use doorstep_sim::osm::read::{RawData, RawRelation, RawWay, WayMember};
use doorstep_sim::osm::{polygon, select};
use glam::DVec2;

struct Maker {
    frame: LocalFrame,
    raw: RawData,
    next_node: i64,
    next_way: i64,
}

impl Maker {
    fn new() -> Self {
        Self {
            frame: LocalFrame::new(60.53, 26.95),
            raw: RawData::default(),
            next_node: 1,
            next_way: 1,
        }
    }

    fn node(&mut self, p: DVec2) -> i64 {
        let id = self.next_node;
        self.next_node += 1;
        self.raw.node_pos.insert(id, self.frame.unproject(p));
        id
    }

    /// A way through the points; `close` repeats the first node at the end.
    fn way(&mut self, pts: &[(f64, f64)], close: bool, tags: &[(&str, &str)]) -> i64 {
        let mut refs: Vec<i64> = pts
            .iter()
            .map(|&(x, y)| self.node(DVec2::new(x, y)))
            .collect();
        if close {
            refs.push(refs[0]);
        }
        let id = self.next_way;
        self.next_way += 1;
        self.raw.ways.insert(
            id,
            RawWay {
                id,
                refs,
                tags: tags
                    .iter()
                    .map(|(k, v)| (k.to_string(), v.to_string()))
                    .collect(),
            },
        );
        id
    }

    fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, tags: &[(&str, &str)]) -> i64 {
        self.way(
            &[(x, y), (x + w, y), (x + w, y + h), (x, y + h)],
            true,
            tags,
        )
    }
}

const HOUSE: &[(&str, &str)] = &[("building", "house")];

#[test]
fn broken_outlines_are_counted_by_reason() {
    let mut m = Maker::new();
    m.rect(0.0, 0.0, 10.0, 8.0, HOUSE); // fine
    m.way(
        &[(20.0, 0.0), (30.0, 0.0), (30.0, 8.0), (20.0, 8.0)],
        false,
        HOUSE,
    ); // unclosed
    m.way(
        &[(40.0, 0.0), (50.0, 8.0), (50.0, 0.0), (40.0, 8.0)],
        true,
        HOUSE,
    ); // bow tie
    m.way(&[(60.0, 0.0), (70.0, 0.0), (80.0, 0.0)], true, HOUSE); // all on a line
    m.rect(90.0, 0.0, 1.5, 1.5, HOUSE); // tiny
    let w = m.rect(100.0, 0.0, 10.0, 8.0, HOUSE);
    m.raw.ways.get_mut(&w).unwrap().refs[1] = 999_999; // node missing from the extract
    // Multipolygon building with a courtyard.
    let outer = m.rect(120.0, 0.0, 20.0, 20.0, &[]);
    let inner = m.rect(125.0, 5.0, 10.0, 10.0, &[]);
    m.raw.relations.push(RawRelation {
        id: 1,
        ways: vec![
            WayMember {
                way: outer,
                role: "outer".into(),
            },
            WayMember {
                way: inner,
                role: "inner".into(),
            },
        ],
        other_members: 0,
        tags: vec![
            ("type".into(), "multipolygon".into()),
            ("building".into(), "house".into()),
        ],
    });
    // Multipolygon whose outer ring is two ways: assembled and kept.
    let a = m.way(&[(150.0, 0.0), (160.0, 0.0), (160.0, 9.0)], false, &[]);
    let b_refs = {
        let ra = &m.raw.ways[&a].refs;
        let (first, last) = (ra[0], ra[2]);
        let mid = m.node(DVec2::new(150.0, 9.0));
        vec![first, mid, last]
    };
    let b = m.next_way;
    m.next_way += 1;
    m.raw.ways.insert(
        b,
        RawWay {
            id: b,
            refs: b_refs,
            tags: vec![],
        },
    );
    m.raw.relations.push(RawRelation {
        id: 2,
        ways: vec![
            WayMember {
                way: a,
                role: "outer".into(),
            },
            WayMember {
                way: b,
                role: "outer".into(),
            },
        ],
        other_members: 0,
        tags: vec![
            ("type".into(), "multipolygon".into()),
            ("building".into(), "house".into()),
        ],
    });
    // Multipolygon whose outer way never closes.
    let open = m.way(&[(170.0, 0.0), (180.0, 0.0), (180.0, 9.0)], false, &[]);
    m.raw.relations.push(RawRelation {
        id: 3,
        ways: vec![WayMember {
            way: open,
            role: "outer".into(),
        }],
        other_members: 0,
        tags: vec![
            ("type".into(), "multipolygon".into()),
            ("building".into(), "yes".into()),
        ],
    });
    // A wood with a spike back along an edge (not simple) and a good one.
    m.way(
        &[(0.0, 50.0), (10.0, 50.0), (5.0, 50.0), (5.0, 60.0)],
        true,
        &[("natural", "wood")],
    );
    m.rect(0.0, 70.0, 30.0, 30.0, &[("landuse", "forest")]);

    let f = features::build(&m.raw, m.frame);
    let s = &f.building_skips;
    assert_eq!(s.get(SkipReason::Unclosed), 1);
    assert_eq!(s.get(SkipReason::SelfIntersecting), 1);
    assert_eq!(s.get(SkipReason::Degenerate), 1);
    assert_eq!(s.get(SkipReason::Tiny), 1);
    assert_eq!(s.get(SkipReason::MissingNodes), 1);
    assert_eq!(s.get(SkipReason::MultipolygonWithHoles), 1);
    assert_eq!(s.get(SkipReason::MultipolygonOpenRing), 1);
    assert_eq!(s.total(), 7);
    assert_eq!(f.buildings.len(), 2);
    let rel = f
        .buildings
        .iter()
        .find(|b| b.element == ElementKind::Relation)
        .unwrap();
    assert_eq!(rel.osm_id, 2);
    assert!(
        (rel.area_m2 - 90.0).abs() < 0.05,
        "assembled ring area {}",
        rel.area_m2
    );
    let plain = f
        .buildings
        .iter()
        .find(|b| b.element == ElementKind::Way)
        .unwrap();
    assert!((plain.area_m2 - 80.0).abs() < 0.05);
    assert!(
        polygon::signed_area(&plain.footprint) > 0.0,
        "footprints are counter-clockwise"
    );
    assert_eq!(f.other_skips.get(SkipReason::SelfIntersecting), 1);
    assert_eq!(f.land.len(), 1);
}

/// Houses on the north side of an east-west street at y = 0, one pair close
/// together, and a garden shed behind the first.
fn street_of_houses() -> Maker {
    let mut m = Maker::new();
    m.way(
        &[(-60.0, 0.0), (60.0, 0.0)],
        false,
        &[("highway", "residential")],
    );
    m.way(
        &[(-60.0, 60.0), (60.0, 60.0)],
        false,
        &[("highway", "footway")],
    );
    m.rect(-30.0, 10.0, 12.0, 9.0, HOUSE);
    m.rect(-10.0, 12.0, 10.0, 10.0, &[("building", "yes")]);
    m.rect(8.0, 9.0, 11.0, 8.0, &[("building", "detached")]);
    m.rect(-27.0, 30.0, 3.0, 3.0, &[("building", "shed")]);
    m.rect(30.0, 10.0, 30.0, 20.0, &[("building", "apartments")]);
    m
}

#[test]
fn a_street_of_houses_gets_lots_doors_and_driveways() {
    let m = street_of_houses();
    let f = features::build(&m.raw, m.frame);
    let frame = m.frame;
    let (houses, skips) = select::select_houses(&f, |p| frame.unproject(p));
    assert_eq!(
        houses.len(),
        3,
        "skips: {:?}",
        skips.iter().collect::<Vec<_>>()
    );
    assert_eq!(
        skips.get(SkipReason::NotAHouseType),
        2,
        "shed and apartments"
    );
    for h in &houses {
        let p = &h.plan;
        // The door is on the south wall, facing the street (-y).
        assert!(
            p.door_normal.distance(DVec2::new(0.0, -1.0)) < 1e-6,
            "normal {:?}",
            p.door_normal
        );
        assert!(
            (p.door_center.y
                - h.footprint_m
                    .iter()
                    .map(|v| v.y)
                    .fold(f64::INFINITY, f64::min))
            .abs()
                < 1e-6
        );
        // The lot reaches down to the carriageway edge plus the verge, not into it.
        let lot_min_y = p.lot.iter().map(|v| v.y).fold(f64::INFINITY, f64::min);
        assert!(
            (lot_min_y - (3.0 + select::ROAD_VERGE_M)).abs() < 1e-6,
            "lot starts at y = {lot_min_y}"
        );
        // ...and stops at the footway behind.
        let lot_max_y = p.lot.iter().map(|v| v.y).fold(f64::NEG_INFINITY, f64::max);
        assert!(
            lot_max_y <= 60.0 - 1.0 - select::ROAD_VERGE_M + 1e-6,
            "lot ends at y = {lot_max_y}"
        );
        // The driveway runs straight south to the road edge.
        let d = &p.driveway;
        let ys: Vec<f64> = d.iter().map(|v| v.y).collect();
        assert!(
            ys.iter().any(|y| (y - (3.0 - 0.2)).abs() < 1e-6),
            "driveway {d:?}"
        );
    }
    // The shed behind the first house claims no land: it stands in that lot.
    let first = houses.iter().find(|h| h.building_tag == "house").unwrap();
    assert!(polygon::contains_point(
        &first.plan.lot,
        DVec2::new(-25.5, 31.5)
    ));
    // Neighbours split the land between them: the boundary between the first
    // two houses is the bisector of the 8 m gap between them, x = -14.
    let second = houses.iter().find(|h| h.building_tag == "yes").unwrap();
    let east_edge = first
        .plan
        .lot
        .iter()
        .map(|v| v.x)
        .fold(f64::NEG_INFINITY, f64::max);
    let west_edge = second
        .plan
        .lot
        .iter()
        .map(|v| v.x)
        .fold(f64::INFINITY, f64::min);
    assert!(
        (east_edge + 14.0).abs() < 1e-6,
        "first lot ends at x = {east_edge}"
    );
    assert!(
        (west_edge + 14.0).abs() < 1e-6,
        "second lot starts at x = {west_edge}"
    );
}
