//! Damaged copies of a valid JSON document, for the property tests of the parsers: a [`Mutation`] names a
//! node of the document and a change (delete it, change its type, an extreme or non-finite number, an
//! unknown key, an emptied or lengthened array, an odd string, a cut in the text). The choice is a pure
//! function of the numbers, so a property-test framework can generate and shrink them.
use serde_json::{json, Value};

/// One change: `at` picks a node (its index among the document's nodes in depth-first order, modulo
/// their number), `kind` the change (modulo [`MUTATION_KINDS`]), `seed` its details.
#[derive(Debug, Clone, Copy)]
pub struct Mutation {
    pub at: u64,
    pub kind: u8,
    pub seed: u64,
}

/// The number of kinds of change.
pub const MUTATION_KINDS: u8 = 8;

/// Stands for a non-finite number in the tree until the text is written (JSON has no NaN).
const NON_FINITE: &str = "\u{1}non-finite\u{1}";

#[derive(Clone)]
enum Seg {
    Key(String),
    Index(usize),
}

fn paths(v: &Value, here: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    out.push(here.clone());
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                here.push(Seg::Key(k.clone()));
                paths(x, here, out);
                here.pop();
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                here.push(Seg::Index(i));
                paths(x, here, out);
                here.pop();
            }
        }
        _ => {}
    }
}

fn node_mut<'a>(v: &'a mut Value, path: &[Seg]) -> Option<&'a mut Value> {
    path.iter().try_fold(v, |v, s| match (s, v) {
        (Seg::Key(k), Value::Object(m)) => m.get_mut(k),
        (Seg::Index(i), Value::Array(a)) => a.get_mut(*i),
        _ => None,
    })
}

const EXTREME: [f64; 12] = [
    1e308,
    -1e308,
    -1.0,
    0.0,
    -0.0,
    5e-324,
    0.5,
    -2.5,
    4_294_967_296.0,
    1.8446744073709552e19,
    -9.223372036854776e18,
    1e30,
];

const STRINGS: [&str; 7] = ["", "x", "ground", "NaN", "é∞\u{0}", "linear", "-1"];

/// A value of another type than `v`.
fn other_type(v: &Value, seed: u64) -> Value {
    let choices = [
        Value::Null,
        json!(true),
        json!("text"),
        json!(0),
        json!([]),
        json!({}),
        json!([v.clone()]),
        json!(v.to_string()),
    ];
    let mut k = (seed % choices.len() as u64) as usize;
    // the same type again would be no change: take the next
    if std::mem::discriminant(&choices[k]) == std::mem::discriminant(v) {
        k = (k + 1) % choices.len();
    }
    choices[k].clone()
}

/// Apply `mutations` in order to a copy of `doc` and return its JSON text (with `NaN`, `Infinity` or
/// `-Infinity` where a mutation put a non-finite number, and cut short where one cut the text).
pub fn mutate_json(doc: &Value, mutations: &[Mutation]) -> String {
    let mut v = doc.clone();
    let mut cut = None;
    for m in mutations {
        let mut all = Vec::new();
        paths(&v, &mut Vec::new(), &mut all);
        let path = all[(m.at % all.len() as u64) as usize].clone();
        match m.kind % MUTATION_KINDS {
            0 => {
                // delete the node from its parent (the root becomes null)
                match path.split_last() {
                    None => v = Value::Null,
                    Some((last, parent)) => match (last, node_mut(&mut v, parent)) {
                        (Seg::Key(k), Some(Value::Object(o))) => {
                            o.remove(k);
                        }
                        (Seg::Index(i), Some(Value::Array(a))) => {
                            a.remove(*i);
                        }
                        _ => {}
                    },
                }
            }
            1 => {
                let n = node_mut(&mut v, &path).expect("a listed path");
                *n = other_type(n, m.seed);
            }
            2 => {
                let n = node_mut(&mut v, &path).expect("a listed path");
                *n = json!(EXTREME[(m.seed % EXTREME.len() as u64) as usize]);
            }
            3 => {
                *node_mut(&mut v, &path).expect("a listed path") = json!(NON_FINITE);
            }
            4 => {
                // an unknown key in the node, or in its parent when it is not an object
                let target = if matches!(node_mut(&mut v, &path), Some(Value::Object(_))) {
                    &path[..]
                } else {
                    &path[..path.len().saturating_sub(1)]
                };
                if let Some(Value::Object(o)) = node_mut(&mut v, target) {
                    o.insert(format!("unknown_{}", m.seed % 3), json!(m.seed % 7));
                }
            }
            5 => {
                let n = node_mut(&mut v, &path).expect("a listed path");
                *n = match n.take() {
                    Value::Array(mut a) => match m.seed % 3 {
                        0 => Value::Array(Vec::new()),
                        1 if !a.is_empty() => {
                            let first = a[0].clone();
                            a.extend(std::iter::repeat_n(first, 1 + (m.seed % 5) as usize));
                            Value::Array(a)
                        }
                        _ => {
                            a.truncate(a.len() / 2);
                            Value::Array(a)
                        }
                    },
                    other => Value::Array(vec![other]),
                };
            }
            6 => {
                *node_mut(&mut v, &path).expect("a listed path") =
                    json!(STRINGS[(m.seed % STRINGS.len() as u64) as usize]);
            }
            _ => cut = Some(m.seed),
        }
    }
    let tokens = ["NaN", "Infinity", "-Infinity"];
    let mut text = v.to_string();
    let marker = Value::String(NON_FINITE.into()).to_string();
    let mut k = 0;
    while let Some(i) = text.find(&marker) {
        text.replace_range(i..i + marker.len(), tokens[k % tokens.len()]);
        k += 1;
    }
    if let Some(seed) = cut {
        cut_at_seed(&mut text, seed);
    }
    text
}

/// Truncate `text` at a place chosen by `seed` (`seed` modulo one more than its length, moved back to a
/// character boundary): the cut a mutation makes, anywhere from nothing left to the whole text.
pub fn cut_at_seed(text: &mut String, seed: u64) {
    let mut at = (seed % (text.len() as u64 + 1)) as usize;
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    text.truncate(at);
}

/// Cases per property of the parser property tests: `PROPTEST_CASES` when set (10^5 for a long run),
/// else 2000.
pub fn property_cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000)
}
