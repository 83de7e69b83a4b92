//! Fast number formatting for result tables: the bytes of Rust's `{:e}` (shortest round-trip
//! digits, e.g. `1.23456e2`, `1e-3`, `-0e0`, `NaN`, `inf`), several times faster than
//! `write!` because the digits come from `ryu` and nothing goes through `fmt` machinery.
//! Formatting was 25–35 % of a 10⁶-point study's wall time.

use crate::study::memo::BitsMemo;

/// Appends `v` formatted exactly as `format!("{v:e}")` would.
pub fn push_f64(out: &mut Vec<u8>, v: f64) {
    if !v.is_finite() {
        out.extend_from_slice(if v.is_nan() {
            b"NaN"
        } else if v > 0.0 {
            b"inf"
        } else {
            b"-inf"
        });
        return;
    }
    if v == 0.0 {
        out.extend_from_slice(if v.is_sign_negative() { b"-0e0" } else { b"0e0" });
        return;
    }
    if may_tie(v) {
        // The shortest digits can be a tie between two neighbours only when the exact decimal
        // value is short; ryu then rounds half to even, std half up (…391.25 → …912 vs …913).
        use std::io::Write as _;
        write!(out, "{v:e}").expect("in-memory write");
        return;
    }
    let mut buf = ryu::Buffer::new();
    let s = buf.format_finite(v).as_bytes();
    // ryu's scientific form ("-d.ddde-x", used below 1e-5 and from 1e16 on in magnitude, where a
    // study's r values mostly lie) is already std's `{:e}`: the same digits, no exponent sign
    // for positive exponents, no padding.
    // (The exponent is the last five bytes at most, "e-324": no memchr over the whole text.)
    if s.iter().rev().take(5).any(|&c| c == b'e') {
        out.extend_from_slice(s);
        return;
    }
    let (negative, s) = match s.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, s),
    };
    if negative {
        out.push(b'-');
    }
    // "0.000ddd" (1e-5 ≤ |v| < 1, as most r values in mm-sized models are): the digits after
    // the zeros, exponent −(zeros + 1), without taking the text apart in general.
    if let [b'0', b'.', rest @ ..] = s
        && let zeros = rest.iter().take_while(|&&c| c == b'0').count()
        && let digits = &rest[zeros..]
        && !digits.is_empty()
    {
        let end = digits.iter().rposition(|&c| c != b'0').map_or(1, |k| k + 1);
        push_scientific(out, &digits[..end], -(zeros as i32 + 1));
        return;
    }
    // What is left is a plain decimal ("123.456", "1000.0"; the scientific form returned
    // above): significant digits and the place of the point.
    let point = s.iter().position(|&c| c == b'.').unwrap_or(s.len());
    let mut digits = [0u8; 32];
    let mut n = 0;
    for &c in s.iter().filter(|c| **c != b'.') {
        digits[n] = c;
        n += 1;
    }
    let lead = digits[..n].iter().take_while(|&&c| c == b'0').count();
    let mut end = n;
    while end > lead + 1 && digits[end - 1] == b'0' {
        end -= 1;
    }
    push_scientific(out, &digits[lead..end], point as i32 - 1 - lead as i32);
}

/// Appends significant `digits` (at least one; no leading or trailing zeros) times 10^`e10` as
/// `{:e}` writes them: "d.ddde-x", "de", no exponent sign when positive.
fn push_scientific(out: &mut Vec<u8>, digits: &[u8], e10: i32) {
    out.push(digits[0]);
    if digits.len() > 1 {
        out.push(b'.');
        out.extend_from_slice(&digits[1..]);
    }
    out.push(b'e');
    if e10 < 0 {
        out.push(b'-');
    }
    push_usize(out, e10.unsigned_abs() as usize);
}

/// Whether the exact decimal expansion of `v` (finite, non-zero) may have 18 significant digits
/// or fewer, the only case in which its shortest round-trip digits can be a tie. v = m·2^e with
/// m odd: for e < 0 the expansion is m·5^(−e) (no trailing zeros), at least
/// (bits(m) − 1)·log10 2 + (−e)·log10 5 digits long; integers (e ≥ 0) are always deferred.
fn may_tie(v: f64) -> bool {
    let bits = v.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let fraction = bits & ((1u64 << 52) - 1);
    let (m, e) = if biased == 0 { (fraction, -1074) } else { (fraction | 1 << 52, biased - 1075) };
    let zeros = m.trailing_zeros();
    let (m, e) = (m >> zeros, e + zeros as i32);
    if e >= 0 {
        return true;
    }
    let m_bits = 64 - m.leading_zeros();
    // log10 5 = 1 − log10 2 (a constant: `5f64.log10()` is a libm call at every value).
    f64::from(m_bits - 1) * std::f64::consts::LOG10_2 + f64::from(-e) * (1.0 - std::f64::consts::LOG10_2) < 18.5
}

/// Appends `n` in decimal.
pub fn push_usize(out: &mut Vec<u8>, mut n: usize) {
    let mut buf = [0u8; 20];
    let mut k = buf.len();
    loop {
        k -= 1;
        buf[k] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    out.extend_from_slice(&buf[k..]);
}

/// Recently formatted values of each column, with their bytes: a grid's axes repeat their
/// values, which then cost a copy instead of a formatting (a [`BitsMemo`] per column, so that
/// an axis of up to [`crate::study::memo::KEPT`] values is formatted once).
#[derive(Debug, Clone, Default)]
pub struct ValueCache {
    /// Per column: the texts of its values.
    columns: Vec<BitsMemo<Text>>,
}

/// Values a column keeps for certain ([`crate::study::memo::KEPT`]).
pub const CACHED_PER_COLUMN: usize = crate::study::memo::KEPT;

/// A value's text: its byte count and its bytes (`{:e}` of an f64 takes at most 24:
/// "-1.2345678901234567e-308").
#[derive(Debug, Clone, Copy)]
struct Text {
    len: u8,
    bytes: [u8; 24],
}

impl ValueCache {
    /// Appends `v` as [`push_f64`] does, for column `column`.
    pub fn push_f64(&mut self, column: usize, out: &mut Vec<u8>, v: f64) {
        if column >= self.columns.len() {
            self.columns.resize(column + 1, BitsMemo::default());
        }
        let memo = &mut self.columns[column];
        let slot = match memo.find(v) {
            Ok(text) => return out.extend_from_slice(&text.bytes[..usize::from(text.len)]),
            Err(slot) => slot,
        };
        let start = out.len();
        push_f64(out, v);
        let written = &out[start..];
        let mut text = Text { len: written.len() as u8, bytes: [0; 24] };
        // (Always true: `{:e}` of an f64 fits; a longer text would simply not be kept.)
        if let Some(bytes) = text.bytes.get_mut(..written.len()) {
            bytes.copy_from_slice(written);
            memo.keep(slot, v, text);
        }
    }

    /// Values formatted so far (not found in a column's memo).
    #[cfg(test)]
    fn misses(&self) -> u64 {
        self.columns.iter().map(BitsMemo::misses).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::memo::KEPT;

    fn fast(v: f64) -> String {
        let mut out = Vec::new();
        push_f64(&mut out, v);
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn a_repeated_value_gives_the_bytes_of_a_fresh_one() {
        let mut last = ValueCache::default();
        let values = [1.5e3, 1.5e3, -0.0, 0.0, f64::NAN, 2.0f64.powi(-1074), 2.0f64.powi(-1074), 1e300];
        for column in [0, 3] {
            for &v in &values {
                let mut out = b"x".to_vec();
                last.push_f64(column, &mut out, v);
                assert_eq!(String::from_utf8(out).unwrap(), format!("x{v:e}"), "{v:e}");
            }
        }
        // More values than slots, cycled as a grid's fast axis is: hits, misses and replaced
        // slots all give std's bytes.
        let axis: Vec<f64> = (0..3 * crate::study::memo::SLOTS).map(|i| 1e3 * 1.0023f64.powi(i as i32)).collect();
        for _ in 0..3 {
            for &v in &axis {
                let mut out = Vec::new();
                last.push_f64(1, &mut out, v);
                assert_eq!(String::from_utf8(out).unwrap(), format!("{v:e}"));
            }
        }
    }

    #[test]
    fn a_grid_axis_of_up_to_the_kept_count_is_formatted_once() {
        // A study's fast axis: log-spaced (as `Log` grids are, 1e3 to 1e6 N/m) and evenly spaced
        // values, 10 to KEPT of them, cycled three times after a slow-axis value.
        let log =
            |n: usize| -> Vec<f64> { (0..n).map(|i| 1e3 * 10f64.powf(3.0 * i as f64 / (n - 1) as f64)).collect() };
        let even = |n: usize| -> Vec<f64> { (0..n).map(|i| 0.5 + 1e-3 * i as f64).collect() };
        for axis in [log(10), log(1000), log(KEPT), even(1000), even(KEPT)] {
            let mut cache = ValueCache::default();
            let mut out = Vec::new();
            for _ in 0..3 {
                cache.push_f64(0, &mut out, 2.5e4);
                for &v in &axis {
                    cache.push_f64(1, &mut out, v);
                }
            }
            assert_eq!(cache.misses(), 1 + axis.len() as u64, "{} values", axis.len());
            let expected: String = (0..3)
                .map(|_| format!("{:e}", 2.5e4) + &axis.iter().map(|v| format!("{v:e}")).collect::<String>())
                .collect();
            assert_eq!(String::from_utf8(out).unwrap(), expected);
        }
    }

    #[test]
    fn same_bytes_as_std_for_special_and_edge_values() {
        let edge = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            1e-7,
            1.5e300,
            123.456,
            0.001,
            1000.0,
            1e16,
            1e15,
            1e-5,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            0.1 + 0.2,
            4.8e-6,
        ];
        for v in edge {
            assert_eq!(fast(v), format!("{v:e}"), "{v:?}");
        }
    }

    #[test]
    fn same_bytes_as_std_for_a_million_values() {
        // Random bit patterns (every exponent, subnormals, NaNs) and random magnitudes of the
        // kind a study writes; std's `{:e}` is the independent reference.
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for _ in 0..500_000 {
            let v = f64::from_bits(next());
            assert_eq!(fast(v), format!("{v:e}"), "{:#x}", v.to_bits());
            let w = 10f64.powf((next() % 4000) as f64 / 100.0 - 20.0) * if next() % 2 == 0 { 1.0 } else { -1.0 };
            assert_eq!(fast(w), format!("{w:e}"), "{w:?}");
        }
        for n in [0usize, 7, 10, 99, 1234567, usize::MAX] {
            let mut out = Vec::new();
            push_usize(&mut out, n);
            assert_eq!(out, n.to_string().as_bytes());
        }
    }
}
