//! The client written from docs/protocol.md alone (`deploy/tests/protocol_client.py`), as the
//! tests run it, and the field-by-field comparison of what it decoded with the protocol crate's.

use std::path::Path;

pub const CLIENT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../deploy/tests/protocol_client.py");
pub const PAGE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/protocol.md");

/// `expected` (the protocol crate's message as JSON) equals what the client decoded: every
/// field, numbers exactly (JSON carries an f64 in its shortest round-trip form; a hair of slack
/// for the parse).
pub fn same(path: &str, expected: &serde_json::Value, got: &serde_json::Value) {
    use serde_json::Value as V;
    match (expected, got) {
        (V::Object(a), V::Object(b)) => {
            let (ka, kb): (Vec<_>, Vec<_>) = (a.keys().collect(), b.keys().collect());
            assert_eq!(ka, kb, "{path}: the fields differ");
            for (k, v) in a {
                same(&format!("{path}.{k}"), v, &b[k]);
            }
        }
        (V::Array(a), V::Array(b)) => {
            assert_eq!(a.len(), b.len(), "{path}: lengths differ");
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                same(&format!("{path}[{i}]"), x, y);
            }
        }
        (V::Number(a), V::Number(b)) => {
            let (x, y) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-15 * x.abs().max(1.0), "{path}: {x} encoded, {y} decoded");
        }
        (a, b) => assert_eq!(a, b, "{path}"),
    }
}

/// Run the page's client on `(key, payload)` pairs; its decoded entries.
pub fn client_decodes(dir: &Path, payloads: &[(String, Vec<u8>)]) -> Vec<serde_json::Value> {
    std::fs::create_dir_all(dir).unwrap();
    let hex = |b: &[u8]| b.iter().map(|x| format!("{x:02x}")).collect::<String>();
    let items: Vec<_> = payloads.iter().map(|(k, b)| serde_json::json!({"key": k, "hex": hex(b)})).collect();
    let (input, output) = (dir.join("payloads.json"), dir.join("decoded.json"));
    std::fs::write(&input, serde_json::to_string(&items).unwrap()).unwrap();
    let o = std::process::Command::new("python3")
        .arg(CLIENT)
        .arg(PAGE)
        .arg(&input)
        .arg(&output)
        .output()
        .expect("python3 runs");
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    eprintln!("{}", text.trim());
    assert!(o.status.success(), "the client written from docs/protocol.md failed:\n{text}");
    serde_json::from_str(&std::fs::read_to_string(&output).unwrap()).unwrap()
}
