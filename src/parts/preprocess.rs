//! Saved preprocessing (`render --save-preprocess FILE` /
//! `--load-preprocess FILE`): the photon maps and the irradiance cache are
//! built from the scene, the integrator's parameters and the seed alone, so
//! one job can build them and every part of an array reuse them.
//!
//! The file (all little-endian, see [`crate::codec`]):
//!
//! | field | |
//! |---|---|
//! | magic | `CAUSTICA-PREPROCESS\n` (20 bytes) |
//! | format version | u32, [`VERSION`] |
//! | caustica version | string |
//! | scene digest | string ([`super::digest`]) |
//! | integrator | string: its full parameter set |
//! | seed | u64 |
//! | payload | length-prefixed bytes, the integrator's own ([`crate::integrators::Integrator::save_preprocess`]) |
//! | checksum | 32 bytes, SHA-256 of everything before it |
//!
//! Loading refuses, with the reason: another file type (magic), another
//! format version, a damaged file (checksum, or a payload that does not
//! parse), another caustica version (the build may differ), another scene
//! (digest), another integrator parameter set, another seed.

use std::path::Path;

use sha2::{Digest, Sha256};

use crate::codec::{Reader, Writer};

/// The first 20 bytes of a preprocess file.
pub const MAGIC: &[u8; 20] = b"CAUSTICA-PREPROCESS\n";

/// Format version of the container and of every payload in it: bump it when
/// a payload's layout changes (a photon map gains a field), so that old
/// files are refused as stale instead of misread. 2: the irradiance
/// cache's payload records whether its fill stopped at the deadline and how
/// many film positions it visited. 3: the irradiance cache's payload ends
/// with its precomputed caustic irradiance, if any, and every set of
/// radiance photons (the photon mapper's too) stores its estimates' search
/// limit, of which each photon's radius is a fraction.
pub const VERSION: u32 = 3;

/// What a preprocess file is for.
#[derive(Clone, Debug, PartialEq)]
pub struct Key {
    /// The scene digest ([`super::digest`]).
    pub digest: String,
    /// The integrator's full parameter set.
    pub integrator: String,
    /// The render's seed.
    pub seed: u64,
}

/// The bytes of a preprocess file.
pub fn encode(key: &Key, payload: &[u8]) -> Vec<u8> {
    let mut w = Writer::default();
    w.bytes.extend_from_slice(MAGIC);
    w.u32(VERSION);
    w.str(env!("CARGO_PKG_VERSION"));
    w.str(&key.digest);
    w.str(&key.integrator);
    w.u64(key.seed);
    w.blob(payload);
    let sum = Sha256::digest(&w.bytes);
    w.bytes.extend_from_slice(&sum);
    w.bytes
}

/// The payload of a preprocess file made for `key`, or why it cannot be
/// used.
pub fn decode<'a>(bytes: &'a [u8], key: &Key) -> Result<&'a [u8], String> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err("not a caustica preprocess file (wrong magic)".into());
    }
    let mut r = Reader::new(&bytes[MAGIC.len()..], "preprocess file");
    let version = r.u32()?;
    if version != VERSION {
        return Err(format!(
            "stale: format version {version}, this build reads version {VERSION}; build it again with --save-preprocess"
        ));
    }
    if bytes.len() < MAGIC.len() + 4 + 32 {
        return Err("damaged: truncated".into());
    }
    let (body, sum) = bytes.split_at(bytes.len() - 32);
    if Sha256::digest(body).as_slice() != sum {
        return Err("damaged: checksum mismatch (truncated or altered)".into());
    }
    let mut r = Reader::new(&body[MAGIC.len() + 4..], "preprocess file");
    let built_by = r.str()?;
    let digest = r.str()?;
    let integrator = r.str()?;
    let seed = r.u64()?;
    let payload = r.blob()?;
    r.finish()?;
    if built_by != env!("CARGO_PKG_VERSION") {
        return Err(format!(
            "stale: written by caustica {built_by}, this is {}",
            env!("CARGO_PKG_VERSION")
        ));
    }
    if digest != key.digest {
        return Err(format!(
            "made for another scene (or the scene or a file it reads changed): digest {}, this scene's is {}",
            // By characters: a hostile file's digest need not be hex.
            digest.chars().take(16).collect::<String>(),
            key.digest.chars().take(16).collect::<String>()
        ));
    }
    if integrator != key.integrator {
        return Err(format!(
            "made with other integrator parameters: {} (this render: {})",
            super::short(&integrator),
            super::short(&key.integrator)
        ));
    }
    if seed != key.seed {
        return Err(format!(
            "made with seed {seed}, this render uses seed {}",
            key.seed
        ));
    }
    Ok(payload)
}

/// Write a preprocess file atomically.
pub fn save(path: &Path, key: &Key, payload: &[u8]) -> Result<(), String> {
    crate::film::output::write_file_atomically(path, &encode(key, payload))
}

/// Read a preprocess file for `key`: its payload, or the reason it is
/// refused (prefixed with the path).
pub fn load(path: &Path, key: &Key) -> Result<Vec<u8>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    decode(&bytes, key)
        .map(|p| p.to_vec())
        .map_err(|e| format!("{}: refused: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key() -> Key {
        Key {
            digest: "ab".repeat(32),
            integrator: "photonmapper {global_photons: 1000}".into(),
            seed: 7,
        }
    }

    #[test]
    fn refuses_foreign_stale_and_damaged_files() {
        let b = encode(&key(), b"payload");
        assert_eq!(decode(&b, &key()).unwrap(), b"payload");
        let e = |k: &Key, b: &[u8]| decode(b, k).unwrap_err();
        assert!(e(&key(), b"P6 not this").contains("magic"));
        let mut other = key();
        other.digest = "cd".repeat(32);
        assert!(e(&other, &b).contains("another scene"));
        other = key();
        other.seed = 8;
        assert!(e(&other, &b).contains("seed 7"));
        other = key();
        other.integrator = "irrcache".into();
        assert!(e(&other, &b).contains("integrator parameters"));
        for cut in [b.len() - 1, b.len() / 2, 25] {
            assert!(e(&key(), &b[..cut]).contains("damaged"), "{cut}");
        }
        let mut flipped = b.clone();
        flipped[40] ^= 1;
        assert!(e(&key(), &flipped).contains("damaged"));
        // A file of the previous format version and one of the next: the
        // version is a little-endian u32 right after the 20-byte magic.
        for v in [VERSION - 1, VERSION + 1] {
            let mut other_version = b.clone();
            other_version[20..24].copy_from_slice(&v.to_le_bytes());
            assert!(e(&key(), &other_version).contains("stale"), "{v}");
        }
    }
}
