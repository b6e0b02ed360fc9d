//! Canonical content hash: SHA-256 of the canonical JSON of a value.
//!
//! Canonical JSON = `serde_json::Value` serialization: object keys sorted (BTreeMap), no whitespace,
//! numbers in their shortest round-trip form. Two inputs that differ in any bit of any number hash
//! differently; the same input always hashes the same, whatever the key order of the file it came from.
use sha2::{Digest, Sha256};

/// Lower-case hex SHA-256 of the canonical JSON of each part, separated by a NUL byte
/// (so that `("ab", "c")` and `("a", "bc")` differ).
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_order_does_not_matter() {
        let a: serde_json::Value = serde_json::from_str(r#"{"b":1,"a":[1.5,2]}"#).unwrap();
        let b: serde_json::Value = serde_json::from_str(r#"{"a":[1.5,2],"b":1}"#).unwrap();
        assert_eq!(content_hash(&[&a]), content_hash(&[&b]));
        let c: serde_json::Value =
            serde_json::from_str(r#"{"a":[1.5000000000000002,2],"b":1}"#).unwrap();
        assert_ne!(content_hash(&[&a]), content_hash(&[&c]));
    }
}
