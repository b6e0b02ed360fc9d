//! The section id: the content address of a section analysis, computed the same way by the service (its cache
//! key) and by clients (the routing key they send in [`SECTION_ID_HEADER`], so that a proxy in front of
//! several service replicas sends every request about one section to the same replica: docs/scale-out.md).
//!
//! Canonical JSON = `serde_json::Value` serialization: object keys sorted (BTreeMap), no whitespace, numbers in
//! their shortest round-trip form. Two inputs that differ in any bit of any number hash differently; the same
//! input always hashes the same, whatever the key order of the file it came from.
use crate::api::SectionOptions;
use crate::mesh::Mesh;
use sha2::{Digest, Sha256};

/// The request header that carries the section id on every request about a section (`POST /v1/sections`
/// included, where the client computes it with [`section_id`]). The service does not need it; a proxy hashes
/// on it.
pub const SECTION_ID_HEADER: &str = "x-section-id";

/// Lower-case hex SHA-256 of the canonical JSON of each part, each followed by a NUL byte (so that
/// `("ab", "c")` and `("a", "bc")` differ).
pub fn content_hash(parts: &[&serde_json::Value]) -> String {
    let mut h = Sha256::new();
    for p in parts {
        let s = serde_json::to_string(p).expect("a serde_json::Value always serializes");
        h.update(s.as_bytes());
        h.update([0u8]);
    }
    let digest = h.finalize();
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// The id of the analysis of `mesh` with `options` by the solver `solver_version`:
/// `content_hash([mesh, options, solver_version])`. The service passes its own solver version, so a new
/// solver never serves an old entry; a client passes the version of the section library it links (the same
/// string when client and service come from one release; a client of another release routes consistently
/// among its peers, only to a different replica).
pub fn section_id(
    mesh: &Mesh,
    options: &SectionOptions,
    solver_version: &str,
) -> Result<String, serde_json::Error> {
    let mesh = serde_json::to_value(mesh)?;
    let options = serde_json::to_value(options)?;
    let version = serde_json::Value::String(solver_version.to_string());
    Ok(content_hash(&[&mesh, &options, &version]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_order_does_not_matter_and_every_bit_does() {
        let a: serde_json::Value = serde_json::from_str(r#"{"b":1,"a":[1.5,2]}"#).unwrap();
        let b: serde_json::Value = serde_json::from_str(r#"{"a":[1.5,2],"b":1}"#).unwrap();
        assert_eq!(content_hash(&[&a]), content_hash(&[&b]));
        let c: serde_json::Value =
            serde_json::from_str(r#"{"a":[1.5000000000000002,2],"b":1}"#).unwrap();
        assert_ne!(content_hash(&[&a]), content_hash(&[&c]));
    }

    #[test]
    fn parts_are_separated() {
        let ab = serde_json::Value::String("ab".into());
        let c = serde_json::Value::String("c".into());
        let a = serde_json::Value::String("a".into());
        let bc = serde_json::Value::String("bc".into());
        assert_ne!(content_hash(&[&ab, &c]), content_hash(&[&a, &bc]));
    }

    #[test]
    fn sha256_of_a_known_string() {
        // SHA-256 of the bytes `"abc"` + NUL, from `printf '"abc"\0' | sha256sum` (coreutils), not from this code.
        let v = serde_json::Value::String("abc".into());
        assert_eq!(
            content_hash(&[&v]),
            "58c4f28a55b64a539924cf2572616d7a2e082a10b16d5339beccfa71fd23f95b"
        );
    }
}
