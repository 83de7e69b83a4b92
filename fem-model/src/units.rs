//! Display units: SI prefixes chosen from the values, so that a 1 m spring reads "1 m" and a
//! 2.9 µm displacement "2.9 µm". Only human-facing text uses them; files stay SI.

/// The SI prefixes used for display, with their factors (µ for micro).
const PREFIXES: [(f64, &str); 9] =
    [(1e-12, "p"), (1e-9, "n"), (1e-6, "µ"), (1e-3, "m"), (1.0, ""), (1e3, "k"), (1e6, "M"), (1e9, "G"), (1e12, "T")];

/// Units that take a prefix (others, such as rad or N/m, are shown as they are).
fn prefixable(unit: &str) -> bool {
    matches!(unit, "m" | "N" | "Pa" | "s" | "kg" | "N m" | "J" | "W" | "Hz")
}

/// The display scale for values of magnitude `typical` in `unit`: (factor to divide by,
/// prefixed unit). Units that take no prefix are returned with factor 1.
pub fn scale_for(typical: f64, unit: &str) -> (f64, String) {
    if !prefixable(unit) || !typical.is_finite() || typical == 0.0 {
        return (1.0, unit.to_string());
    }
    let a = typical.abs();
    let mut chosen = PREFIXES[0];
    for p in PREFIXES {
        if a >= p.0 * (1.0 - 1e-12) {
            chosen = p;
        }
    }
    // "kg" is already prefixed; show mass in kg or g only.
    if unit == "kg" {
        return if a < 1.0 { (1e-3, "g".into()) } else { (1.0, "kg".into()) };
    }
    (chosen.0, format!("{}{unit}", chosen.1))
}

/// The display scale for a set of values: from the largest magnitude among them.
pub fn scale_for_all(values: impl IntoIterator<Item = f64>, unit: &str) -> (f64, String) {
    let largest = values.into_iter().filter(|v| v.is_finite()).fold(0.0, |m: f64, v| m.max(v.abs()));
    scale_for(largest, unit)
}

/// `value` (SI, in `unit`) with a prefix chosen from its magnitude and `digits` significant
/// digits, e.g. `format_si(2.873e-6, "m", 4)` = "2.873 µm".
pub fn format_si(value: f64, unit: &str, digits: usize) -> String {
    let (factor, shown) = scale_for(value, unit);
    let v = value / factor;
    let magnitude = if v == 0.0 { 0 } else { v.abs().log10().floor() as i64 };
    let decimals = (digits as i64 - 1 - magnitude).clamp(0, 17) as usize;
    let sep = if shown.is_empty() { "" } else { " " };
    format!("{:+.*}{sep}{shown}", decimals, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixes_follow_the_magnitude() {
        assert_eq!(format_si(1.0, "m", 4), "+1.000 m");
        assert_eq!(format_si(2.873e-6, "m", 4), "+2.873 µm");
        assert_eq!(format_si(-0.287297, "N", 6), "-287.297 mN");
        assert_eq!(format_si(1e4, "m", 3), "+10.0 km");
        assert_eq!(format_si(0.5, "rad", 3), "+0.500 rad");
        assert_eq!(scale_for_all([1e-3, 5e-4], "m"), (1e-3, "mm".into()));
    }
}
