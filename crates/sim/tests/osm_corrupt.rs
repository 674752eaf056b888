//! Damaged `.osm.pbf` input gives a clear error, never a panic.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use doorstep_sim::osm::{OsmError, OsmMap};

fn fixture_bytes() -> Vec<u8> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/osm/test.osm.pbf");
    std::fs::read(path).unwrap()
}

fn load(bytes: Vec<u8>) -> Result<OsmMap, OsmError> {
    OsmMap::from_bytes(bytes, Path::new("damaged.osm.pbf"))
}

#[test]
fn truncated_file_is_an_error() {
    let bytes = fixture_bytes();
    for frac in [0.1, 0.33, 0.5, 0.77, 0.95] {
        let cut = (bytes.len() as f64 * frac) as usize;
        let err = load(bytes[..cut].to_vec())
            .err()
            .unwrap_or_else(|| panic!("cut at {cut} loaded"));
        let msg = err.to_string();
        assert!(
            matches!(err, OsmError::Corrupt { .. }),
            "cut at {cut}: {msg}"
        );
        assert!(
            msg.contains("damaged.osm.pbf") && msg.contains("truncated or corrupt"),
            "{msg}"
        );
    }
}

#[test]
fn flipped_bytes_are_an_error_not_a_panic() {
    let bytes = fixture_bytes();
    let mut errors = 0;
    let trials = 40;
    for k in 0..trials {
        let mut damaged = bytes.clone();
        // Flip a run of bytes at positions spread over the whole file.
        let at = 3 + k * (bytes.len() - 64) / trials;
        for b in &mut damaged[at..at + 16] {
            *b ^= 0x5a;
        }
        if let Err(e) = load(damaged) {
            assert!(!e.to_string().is_empty());
            errors += 1;
        }
    }
    // Compressed blocks carry a checksum, so nearly every flip is caught; a
    // flip that lands in, say, an unused header field may still load.
    assert!(
        errors >= trials * 3 / 4,
        "only {errors} of {trials} damaged files were rejected"
    );
}

#[test]
fn empty_missing_and_foreign_files_are_errors() {
    assert!(matches!(load(Vec::new()), Err(OsmError::Corrupt { .. })));
    let missing = OsmMap::load(Path::new("/nonexistent/dir/none.osm.pbf"));
    assert!(matches!(missing, Err(OsmError::Io { .. })));
    let text = b"<?xml version='1.0'?><osm version='0.6'></osm>".to_vec();
    assert!(load(text).is_err());
}
