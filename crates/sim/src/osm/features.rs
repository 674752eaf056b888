//! Map features in the local frame: building polygons, streets and paths,
//! land cover areas and trees, each cleaned, with a count of what was dropped
//! and why.
//!
//! Buildings come from closed ways tagged `building=*` and from
//! `type=multipolygon` relations tagged `building=*`: their outer rings are
//! assembled from the member ways (chained end to end); a building relation
//! with inner rings (a courtyard) is skipped, since a house footprint is one
//! simple polygon. Land cover relations keep their outer rings and ignore
//! their holes (a clearing in a wood only loses a few generated trees).

use std::collections::{BTreeMap, HashSet};

use glam::DVec2;

use super::polygon::{self, RingDefect};
use super::projection::LocalFrame;
use super::read::{RawData, Tags, tag};

/// Why an element was not used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SkipReason {
    /// A way refers to nodes missing from the extract (cut at its border).
    MissingNodes,
    /// A way that should be an area does not end where it starts.
    Unclosed,
    /// Fewer than three distinct vertices, or no area.
    Degenerate,
    /// The outline crosses or touches itself.
    SelfIntersecting,
    /// Smaller than any real building ([`TINY_BUILDING_M2`]).
    Tiny,
    /// A multipolygon building with inner rings (holes).
    MultipolygonWithHoles,
    /// A multipolygon whose outer ways do not join into closed rings.
    MultipolygonOpenRing,
    /// A building, but not a house type (apartments, commercial, garage, ...).
    NotAHouseType,
    /// An untagged (`building=yes`) building outside the house size range.
    NotHouseSized,
    /// A house-tagged building outside the plausible house size range.
    ImplausibleHouseSize,
    /// No drivable street within [`super::select::MAX_STREET_DISTANCE_M`].
    NoStreetNearby,
    /// Shares walls with (or overlaps) another building: no lot can be drawn around it alone.
    AttachedToBuilding,
    /// No wall long enough to hold a front door faces a street.
    NoStreetFacingWall,
    /// The lot split between neighbours leaves too little yard.
    LotTooSmall,
    /// The lot drawn around the house cuts through the house itself.
    LotCutsHouse,
    /// No driveway from the street to the house avoids the other buildings.
    NoDrivewayPath,
}

impl SkipReason {
    /// A short human-readable description.
    pub fn describe(self) -> &'static str {
        match self {
            SkipReason::MissingNodes => "refers to nodes missing from the extract",
            SkipReason::Unclosed => "area way is not closed",
            SkipReason::Degenerate => "degenerate polygon (under 3 distinct vertices or no area)",
            SkipReason::SelfIntersecting => "self-intersecting polygon",
            SkipReason::Tiny => "tiny polygon (below the smallest real building)",
            SkipReason::MultipolygonWithHoles => "multipolygon with holes",
            SkipReason::MultipolygonOpenRing => "multipolygon whose outer ways do not close",
            SkipReason::NotAHouseType => "building type is not a house",
            SkipReason::NotHouseSized => "untagged building outside the house size range",
            SkipReason::ImplausibleHouseSize => "house-tagged building of implausible size",
            SkipReason::NoStreetNearby => "no drivable street nearby",
            SkipReason::AttachedToBuilding => "attached to another building",
            SkipReason::NoStreetFacingWall => "no wall faces the street",
            SkipReason::LotTooSmall => "lot too small for front and back yards",
            SkipReason::LotCutsHouse => "lot between neighbours would cut the house",
            SkipReason::NoDrivewayPath => "no clear driveway to the street",
        }
    }

    /// A stable machine-friendly name.
    pub fn key(self) -> &'static str {
        match self {
            SkipReason::MissingNodes => "missing-nodes",
            SkipReason::Unclosed => "unclosed",
            SkipReason::Degenerate => "degenerate",
            SkipReason::SelfIntersecting => "self-intersecting",
            SkipReason::Tiny => "tiny",
            SkipReason::MultipolygonWithHoles => "multipolygon-with-holes",
            SkipReason::MultipolygonOpenRing => "multipolygon-open-ring",
            SkipReason::NotAHouseType => "not-a-house-type",
            SkipReason::NotHouseSized => "not-house-sized",
            SkipReason::ImplausibleHouseSize => "implausible-house-size",
            SkipReason::NoStreetNearby => "no-street-nearby",
            SkipReason::AttachedToBuilding => "attached",
            SkipReason::NoStreetFacingWall => "no-street-facing-wall",
            SkipReason::LotTooSmall => "lot-too-small",
            SkipReason::LotCutsHouse => "lot-cuts-house",
            SkipReason::NoDrivewayPath => "no-driveway-path",
        }
    }
}

impl std::fmt::Display for SkipReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.describe())
    }
}

/// Counts of skipped elements by reason.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SkipCounts {
    counts: BTreeMap<SkipReason, usize>,
}

impl SkipCounts {
    /// Adds one skip for `reason`.
    pub fn add(&mut self, reason: SkipReason) {
        *self.counts.entry(reason).or_insert(0) += 1;
    }

    /// How many were skipped for `reason`.
    pub fn get(&self, reason: SkipReason) -> usize {
        self.counts.get(&reason).copied().unwrap_or(0)
    }

    /// All skips.
    pub fn total(&self) -> usize {
        self.counts.values().sum()
    }

    /// (reason, count) pairs with a non-zero count, in reason order.
    pub fn iter(&self) -> impl Iterator<Item = (SkipReason, usize)> + '_ {
        self.counts.iter().map(|(r, c)| (*r, *c))
    }
}

/// Polygons smaller than this are not buildings we can model (m^2).
pub const TINY_BUILDING_M2: f64 = 4.0;

/// Whether the element is an OSM way or a relation (ids are per type).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ElementKind {
    /// A closed way.
    Way,
    /// A multipolygon relation.
    Relation,
}

/// A cleaned building outline.
#[derive(Debug, Clone)]
pub struct Building {
    /// OSM id of the way or relation.
    pub osm_id: i64,
    /// Way or relation.
    pub element: ElementKind,
    /// Kept tags.
    pub tags: Tags,
    /// Simple CCW polygon in the local frame (m).
    pub footprint: Vec<DVec2>,
    /// Area (m^2).
    pub area_m2: f64,
    /// Area centroid (m).
    pub centroid: DVec2,
    /// Convex hull of the footprint.
    pub hull: Vec<DVec2>,
    /// Bounding box corner, min (m).
    pub bbox_min: DVec2,
    /// Bounding box corner, max (m).
    pub bbox_max: DVec2,
}

impl Building {
    /// The `building=*` value.
    pub fn building_tag(&self) -> &str {
        tag(&self.tags, "building").unwrap_or("yes")
    }
}

/// A street or path centreline.
#[derive(Debug, Clone)]
pub struct Street {
    /// OSM way id.
    pub osm_id: i64,
    /// `highway=*` value.
    pub highway: String,
    /// Polyline in the local frame (m).
    pub points: Vec<DVec2>,
    /// Paved width (m).
    pub width_m: f64,
    /// Whether cars use it (a street a house can face).
    pub drivable: bool,
}

/// What grows on a land area.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LandCover {
    /// Lawn, meadow, park.
    Grass,
    /// Wood, forest, scrub.
    Wood,
    /// `landuse=residential`: the neighbourhood itself.
    Residential,
}

/// A land cover area.
#[derive(Debug, Clone)]
pub struct LandArea {
    /// OSM id.
    pub osm_id: i64,
    /// Cover.
    pub cover: LandCover,
    /// Outer ring, CCW (m).
    pub ring: Vec<DVec2>,
}

/// A `natural=tree` node.
#[derive(Debug, Clone, Copy)]
pub struct TreeNode {
    /// OSM node id.
    pub osm_id: i64,
    /// Position (m).
    pub position: DVec2,
}

/// All features of an extract.
#[derive(Debug, Clone, Default)]
pub struct MapFeatures {
    /// Buildings.
    pub buildings: Vec<Building>,
    /// Drivable streets and paths.
    pub streets: Vec<Street>,
    /// Land cover areas.
    pub land: Vec<LandArea>,
    /// Trees.
    pub trees: Vec<TreeNode>,
    /// Skipped buildings by reason.
    pub building_skips: SkipCounts,
    /// Skipped streets and land areas by reason.
    pub other_skips: SkipCounts,
}

/// Default carriageway widths by `highway=*` (m); `width=*` overrides.
pub fn default_width_m(highway: &str) -> Option<(f64, bool)> {
    let w = match highway {
        "motorway" | "trunk" => (10.0, true),
        "motorway_link" | "trunk_link" => (6.0, true),
        "primary" | "primary_link" => (8.0, true),
        "secondary" | "secondary_link" => (7.0, true),
        "tertiary" | "tertiary_link" => (6.5, true),
        "unclassified" | "road" => (5.5, true),
        "residential" => (6.0, true),
        "living_street" => (5.0, true),
        "service" => (4.0, true),
        "footway" | "path" | "pedestrian" | "cycleway" | "bridleway" | "steps" => (2.0, false),
        "track" => (3.0, false),
        _ => return None,
    };
    Some(w)
}

/// `service=*` values that are not streets a house faces (private drives and
/// parking aisles are paved ground, not the public street).
const NON_STREET_SERVICE: &[&str] = &["driveway", "parking_aisle", "drive-through"];

fn parse_width_m(v: &str) -> Option<f64> {
    let t = v.trim().trim_end_matches('m').trim();
    t.parse::<f64>().ok().filter(|w| *w > 0.5 && *w < 40.0)
}

fn land_cover(tags: &Tags) -> Option<LandCover> {
    match (
        tag(tags, "landuse"),
        tag(tags, "natural"),
        tag(tags, "leisure"),
    ) {
        (Some("forest"), _, _) | (_, Some("wood" | "scrub"), _) => Some(LandCover::Wood),
        (Some("grass" | "meadow" | "village_green" | "recreation_ground"), _, _)
        | (_, Some("grassland"), _)
        | (_, _, Some("park" | "garden")) => Some(LandCover::Grass),
        (Some("residential"), _, _) => Some(LandCover::Residential),
        _ => None,
    }
}

struct Builder<'a> {
    raw: &'a RawData,
    frame: LocalFrame,
}

impl Builder<'_> {
    fn way_points(&self, refs: &[i64]) -> Option<Vec<DVec2>> {
        refs.iter()
            .map(|id| {
                self.raw
                    .node_pos
                    .get(id)
                    .map(|&(lat, lon)| self.frame.project(lat, lon))
            })
            .collect()
    }

    /// Cleans a closed ring given as node ids.
    fn ring(&self, refs: &[i64]) -> Result<Vec<DVec2>, SkipReason> {
        if refs.len() < 4 || refs.first() != refs.last() {
            return Err(if refs.len() < 3 {
                SkipReason::Degenerate
            } else {
                SkipReason::Unclosed
            });
        }
        let pts = self.way_points(refs).ok_or(SkipReason::MissingNodes)?;
        polygon::clean_ring(&pts).map_err(|d| match d {
            RingDefect::Degenerate => SkipReason::Degenerate,
            RingDefect::SelfIntersecting => SkipReason::SelfIntersecting,
        })
    }

    /// Joins the given ways into closed rings (node id lists).
    fn assemble_rings(&self, way_ids: &[i64]) -> Result<Vec<Vec<i64>>, SkipReason> {
        let mut pieces: Vec<Vec<i64>> = Vec::new();
        for id in way_ids {
            match self.raw.ways.get(id) {
                Some(w) if w.refs.len() >= 2 => pieces.push(w.refs.clone()),
                Some(_) => return Err(SkipReason::Degenerate),
                None => return Err(SkipReason::MissingNodes),
            }
        }
        let mut rings = Vec::new();
        while let Some(mut ring) = pieces.pop() {
            while ring.first() != ring.last() {
                let end = ring[ring.len() - 1];
                let Some(k) = pieces
                    .iter()
                    .position(|p| p.first() == Some(&end) || p.last() == Some(&end))
                else {
                    return Err(SkipReason::MultipolygonOpenRing);
                };
                let mut next = pieces.swap_remove(k);
                if next.first() != Some(&end) {
                    next.reverse();
                }
                ring.extend_from_slice(&next[1..]);
            }
            rings.push(ring);
        }
        Ok(rings)
    }

    fn building(
        &self,
        osm_id: i64,
        element: ElementKind,
        tags: &Tags,
        ring: Vec<DVec2>,
    ) -> Building {
        let area_m2 = polygon::signed_area(&ring);
        let centroid = polygon::centroid(&ring);
        let hull = polygon::convex_hull(&ring);
        let mut bbox_min = DVec2::splat(f64::INFINITY);
        let mut bbox_max = DVec2::splat(f64::NEG_INFINITY);
        for p in &ring {
            bbox_min = bbox_min.min(*p);
            bbox_max = bbox_max.max(*p);
        }
        Building {
            osm_id,
            element,
            tags: tags.clone(),
            footprint: ring,
            area_m2,
            centroid,
            hull,
            bbox_min,
            bbox_max,
        }
    }
}

/// Builds the cleaned features of a decoded extract in `frame`.
pub fn build(raw: &RawData, frame: LocalFrame) -> MapFeatures {
    let b = Builder { raw, frame };
    let mut out = MapFeatures::default();

    // Ways, in id order so the result does not depend on hash order.
    let mut way_ids: Vec<i64> = raw.ways.keys().copied().collect();
    way_ids.sort_unstable();
    let mut building_ways: HashSet<i64> = HashSet::new();
    for id in &way_ids {
        let w = &raw.ways[id];
        if tag(&w.tags, "building").is_some_and(|v| v != "no") {
            building_ways.insert(w.id);
            match b.ring(&w.refs) {
                Ok(ring) if polygon::signed_area(&ring) < TINY_BUILDING_M2 => {
                    out.building_skips.add(SkipReason::Tiny)
                }
                Ok(ring) => out
                    .buildings
                    .push(b.building(w.id, ElementKind::Way, &w.tags, ring)),
                Err(r) => out.building_skips.add(r),
            }
        } else if let Some(highway) = tag(&w.tags, "highway") {
            if tag(&w.tags, "area") == Some("yes") {
                continue;
            }
            let Some((default_w, mut drivable)) = default_width_m(highway) else {
                continue;
            };
            if highway == "service"
                && tag(&w.tags, "service").is_some_and(|s| NON_STREET_SERVICE.contains(&s))
            {
                drivable = false;
            }
            let width_m = tag(&w.tags, "width")
                .and_then(parse_width_m)
                .unwrap_or(default_w);
            match b.way_points(&w.refs) {
                Some(points) if points.len() >= 2 => out.streets.push(Street {
                    osm_id: w.id,
                    highway: highway.to_string(),
                    points,
                    width_m,
                    drivable,
                }),
                Some(_) => out.other_skips.add(SkipReason::Degenerate),
                None => out.other_skips.add(SkipReason::MissingNodes),
            }
        } else if let Some(cover) = land_cover(&w.tags) {
            match b.ring(&w.refs) {
                Ok(ring) => out.land.push(LandArea {
                    osm_id: w.id,
                    cover,
                    ring,
                }),
                Err(r) => out.other_skips.add(r),
            }
        }
    }

    // Multipolygon relations.
    let mut relations: Vec<_> = raw.relations.iter().collect();
    relations.sort_unstable_by_key(|r| r.id);
    for r in relations {
        if tag(&r.tags, "type") != Some("multipolygon") {
            continue;
        }
        let is_building = tag(&r.tags, "building").is_some_and(|v| v != "no");
        let cover = land_cover(&r.tags);
        if !is_building && cover.is_none() {
            continue;
        }
        let skips = if is_building {
            &mut out.building_skips
        } else {
            &mut out.other_skips
        };
        let outer: Vec<i64> = r
            .ways
            .iter()
            .filter(|m| m.role != "inner")
            .map(|m| m.way)
            .collect();
        let has_inner = r.ways.iter().any(|m| m.role == "inner");
        if is_building && has_inner {
            skips.add(SkipReason::MultipolygonWithHoles);
            continue;
        }
        if is_building && outer.iter().all(|w| building_ways.contains(w)) {
            // Old-style tagging: the outer ways are buildings themselves and
            // were taken above.
            continue;
        }
        let rings = match b.assemble_rings(&outer) {
            Ok(rings) if !rings.is_empty() => rings,
            Ok(_) => {
                skips.add(SkipReason::Degenerate);
                continue;
            }
            Err(reason) => {
                skips.add(reason);
                continue;
            }
        };
        for refs in rings {
            match b.ring(&refs) {
                Ok(ring) if is_building && polygon::signed_area(&ring) < TINY_BUILDING_M2 => {
                    out.building_skips.add(SkipReason::Tiny)
                }
                Ok(ring) if is_building => {
                    out.buildings
                        .push(b.building(r.id, ElementKind::Relation, &r.tags, ring))
                }
                Ok(ring) => {
                    if let Some(cover) = cover {
                        out.land.push(LandArea {
                            osm_id: r.id,
                            cover,
                            ring,
                        });
                    }
                }
                Err(reason) => {
                    if is_building {
                        out.building_skips.add(reason)
                    } else {
                        out.other_skips.add(reason)
                    }
                }
            }
        }
    }

    let mut tree_nodes: Vec<_> = raw
        .tagged_nodes
        .iter()
        .filter(|n| tag(&n.tags, "natural") == Some("tree"))
        .collect();
    tree_nodes.sort_unstable_by_key(|n| n.id);
    out.trees = tree_nodes
        .into_iter()
        .map(|n| TreeNode {
            osm_id: n.id,
            position: frame.project(n.lat_deg, n.lon_deg),
        })
        .collect();
    out
}
