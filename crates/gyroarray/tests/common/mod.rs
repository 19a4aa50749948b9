//! Reading the golden files of `tests/golden/` (made by `tools/oracles/`).

use serde_json::Value;

/// The golden file `name` of the repository's `tests/golden/`, parsed.
pub fn golden(name: &str) -> Value {
    let path = format!("{}/../../tests/golden/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&path).expect("golden file")).expect("valid JSON")
}

/// A JSON number or nested array of numbers, flattened in order.
pub fn flat(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(flat).collect(),
        Value::Number(n) => vec![n.as_f64().expect("number")],
        _ => panic!("not a number array"),
    }
}
