//! The error body of every 4xx answer and of every CLI failure (docs/http-api.md):
//! `{ "error": { "code", "message", "field" } }`.
use serde::{Deserialize, Serialize};

/// One error: a machine-readable `code` (snake_case), a human `message`, and the input `field` it concerns
/// as a JSON-pointer-like path (`mesh.elements[12].nodes`), when there is one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorInfo {
    pub code: String,
    pub message: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorBody {
    pub error: ErrorInfo,
}

impl ErrorInfo {
    pub fn new(code: impl Into<String>, message: impl Into<String>, field: Option<String>) -> Self {
        Self {
            code: code.into(),
            message: message.into(),
            field,
        }
    }
}

impl std::fmt::Display for ErrorInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.field {
            Some(field) => write!(f, "{}: {} ({})", field, self.message, self.code),
            None => write!(f, "{} ({})", self.message, self.code),
        }
    }
}

/// Longest run of digits an error message prints as it is; longer numbers (serde prints `1e300` as 301
/// digits) are rewritten in scientific notation with at most 6 significant digits.
const MAX_DIGITS: usize = 20;

/// `message` with every decimal number of more than [`MAX_DIGITS`] digits in scientific notation.
pub fn shorten_numbers(message: &str) -> String {
    let b = message.as_bytes();
    let mut out = String::with_capacity(message.len());
    let mut i = 0;
    while i < b.len() {
        if !b[i].is_ascii_digit() {
            let start = i;
            while i < b.len() && !b[i].is_ascii_digit() {
                i += 1;
            }
            out.push_str(&message[start..i]);
            continue;
        }
        let start = i;
        while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
            i += 1;
        }
        let run = &message[start..i];
        let digits = run.bytes().filter(u8::is_ascii_digit).count();
        match run.trim_end_matches('.').parse::<f64>() {
            Ok(v) if digits > MAX_DIGITS => {
                let sci = format!("{v:.5e}");
                // 1.00000e300 -> 1e300
                let (mantissa, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
                let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
                out.push_str(&format!("{mantissa}e{exp}"));
                if run.ends_with('.') {
                    out.push('.');
                }
            }
            _ => out.push_str(run),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::shorten_numbers;

    #[test]
    fn numbers_longer_than_twenty_digits_are_printed_in_scientific_notation() {
        // serde prints 1e300 as its 301 digits and ".0".
        let long = format!(
            "invalid type: floating point `1{}.0`, expected usize",
            "0".repeat(300)
        );
        assert_eq!(
            shorten_numbers(&long),
            "invalid type: floating point `1e300`, expected usize"
        );
        let pi = format!(
            "x = 3.{}",
            "1415926535897932384626433".to_string() + "8327950"
        );
        assert_eq!(shorten_numbers(&pi), "x = 3.14159e0");
        // Short numbers, indices and field paths stay as they are.
        let plain = "elements[12].nodes[3]: node 40 of 1681, E = 2.1e11";
        assert_eq!(shorten_numbers(plain), plain);
    }
}
