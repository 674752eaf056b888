//! Decoding an `.osm.pbf` file into plain element lists.
//!
//! One sequential pass with `osmpbf::ElementReader` keeps every node position
//! (ways need them), the nodes with tags we use (trees), every way (multipolygon
//! members are often untagged ways) and every relation, each with only the tags
//! the map builder reads. This is memory-hungry for a country extract but
//! simple and exact for a town; see [`super::OsmMap::load`].
//!
//! Corrupt input: `osmpbf` reports most damage (truncated blobs, zlib checksum
//! failures, bad protobuf) as errors, but a few decoders in it `unwrap` on
//! malformed enums. The pass therefore runs under `catch_unwind`, so a damaged
//! file gives an [`OsmError::Corrupt`] instead of a panic.

use std::collections::HashMap;
use std::path::Path;

use osmpbf::{Element, ElementReader, RelMemberType};

use super::OsmError;

/// Tag keys the map builder reads; all others are dropped while decoding.
const KEPT_KEYS: &[&str] = &[
    "building",
    "building:levels",
    "height",
    "roof:shape",
    "roof:levels",
    "highway",
    "service",
    "width",
    "lanes",
    "area",
    "landuse",
    "natural",
    "leisure",
    "type",
    "name",
    "addr:street",
    "addr:housenumber",
];

/// Tags kept for one element.
pub type Tags = Vec<(String, String)>;

/// Looks a key up in a tag list.
pub fn tag<'a>(tags: &'a Tags, key: &str) -> Option<&'a str> {
    tags.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
}

/// A node with kept tags.
#[derive(Debug, Clone)]
pub struct RawNode {
    /// OSM id.
    pub id: i64,
    /// Latitude (deg).
    pub lat_deg: f64,
    /// Longitude (deg).
    pub lon_deg: f64,
    /// Kept tags.
    pub tags: Tags,
}

/// A way: node references and kept tags.
#[derive(Debug, Clone)]
pub struct RawWay {
    /// OSM id.
    pub id: i64,
    /// Node ids in order.
    pub refs: Vec<i64>,
    /// Kept tags.
    pub tags: Tags,
}

/// A relation member that is a way (node and relation members are not used).
#[derive(Debug, Clone)]
pub struct WayMember {
    /// Way id.
    pub way: i64,
    /// Role (`outer`, `inner`, ...).
    pub role: String,
}

/// A relation: its way members and kept tags.
#[derive(Debug, Clone)]
pub struct RawRelation {
    /// OSM id.
    pub id: i64,
    /// Way members in order.
    pub ways: Vec<WayMember>,
    /// Whether it also had node or relation members.
    pub other_members: usize,
    /// Kept tags.
    pub tags: Tags,
}

/// Everything decoded from one file.
#[derive(Debug, Default)]
pub struct RawData {
    /// Position of every node, `(lat, lon)` in degrees.
    pub node_pos: HashMap<i64, (f64, f64)>,
    /// Nodes that carry kept tags.
    pub tagged_nodes: Vec<RawNode>,
    /// All ways, by id.
    pub ways: HashMap<i64, RawWay>,
    /// All relations.
    pub relations: Vec<RawRelation>,
}

fn keep_tags<'a>(tags: impl Iterator<Item = (&'a str, &'a str)>) -> Tags {
    tags.filter(|(k, _)| KEPT_KEYS.contains(k))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

impl RawData {
    fn add_node(&mut self, id: i64, lat_deg: f64, lon_deg: f64, tags: Tags) {
        self.node_pos.insert(id, (lat_deg, lon_deg));
        if !tags.is_empty() {
            self.tagged_nodes.push(RawNode {
                id,
                lat_deg,
                lon_deg,
                tags,
            });
        }
    }

    fn add(&mut self, element: Element<'_>) {
        match element {
            Element::Node(n) => self.add_node(n.id(), n.lat(), n.lon(), keep_tags(n.tags())),
            Element::DenseNode(n) => self.add_node(n.id(), n.lat(), n.lon(), keep_tags(n.tags())),
            Element::Way(w) => {
                self.ways.insert(
                    w.id(),
                    RawWay {
                        id: w.id(),
                        refs: w.refs().collect(),
                        tags: keep_tags(w.tags()),
                    },
                );
            }
            Element::Relation(r) => {
                let mut ways = Vec::new();
                let mut other_members = 0;
                for m in r.members() {
                    if m.member_type == RelMemberType::Way {
                        ways.push(WayMember {
                            way: m.member_id,
                            role: m.role().unwrap_or("").to_string(),
                        });
                    } else {
                        other_members += 1;
                    }
                }
                self.relations.push(RawRelation {
                    id: r.id(),
                    ways,
                    other_members,
                    tags: keep_tags(r.tags()),
                });
            }
        }
    }
}

/// Decodes the bytes of an `.osm.pbf` file. `source` names it in errors.
pub fn decode(bytes: Vec<u8>, source: &Path) -> Result<RawData, OsmError> {
    let path = source.to_path_buf();
    let outcome = std::panic::catch_unwind(move || {
        let reader = ElementReader::new(std::io::Cursor::new(bytes));
        let mut data = RawData::default();
        let result = reader.for_each(|element| data.add(element));
        result.map(|()| data)
    });
    match outcome {
        Ok(Ok(data)) => Ok(data),
        Ok(Err(e)) => Err(OsmError::Corrupt {
            path,
            message: e.to_string(),
        }),
        Err(panic) => {
            let message = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "the PBF decoder panicked".to_string());
            Err(OsmError::Corrupt {
                path,
                message: format!("decoder failed on malformed data: {message}"),
            })
        }
    }
}
