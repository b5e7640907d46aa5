//! Numbers as people read them in messages and summaries.

/// `x` in its shortest round-trip form when that is short (`0.05`, `1e-7`,
/// `12.5`), else in short scientific form (`1.000e300`, `1.234568e-9`), so a
/// message never echoes a 300-digit number back at the user.
///
/// ```
/// use locspace::fmt::short;
/// assert_eq!(short(0.05), "0.05");
/// assert_eq!(short(1e300), "1e300");
/// assert_eq!(short(-2.5), "-2.5");
/// assert_eq!(short(f64::INFINITY), "inf");
/// assert_eq!(short(f64::NAN), "NaN");
/// assert!(short(1.0 / 3.0).len() <= 12);
/// assert_eq!(short(8.200000000000001), "8.2");
/// assert_eq!(short(1234567.8912345), "1234568");
/// assert_eq!(short(0.000123456789), "0.000123457");
/// ```
pub fn short(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let plain = format!("{x}");
    if plain.len() <= 12 {
        return plain;
    }
    // Sums like 8.200000000000001: six significant digits, plainly, when
    // the magnitude reads well that way.
    let a = x.abs();
    if (1e-4..1e7).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.decimals$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        return s;
    }
    let sci = format!("{x:e}");
    if sci.len() <= 12 {
        return sci;
    }
    // Six significant digits, then drop trailing zeros of the mantissa.
    let s = format!("{x:.5e}");
    match s.split_once('e') {
        Some((m, e)) if m.contains('.') => {
            format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
        }
        _ => s,
    }
}

/// Degrees for people: radians -> degrees round trips leave
/// 59.99999999999999; this shows 60.
pub fn deg(d: f64) -> String {
    short((d * 1e6).round() / 1e6)
}

/// A measure that may not have been counted, as text: `text` of it, or
/// "-" (the evaluator counts only what its objective reads; a build
/// counts every measure, so its texts never show the dash).
///
/// ```
/// use locspace::fmt::or_dash;
/// assert_eq!(or_dash(Some(3), |c| c.to_string()), "3");
/// assert_eq!(or_dash(None::<f64>, |f| format!("{f:.1}")), "-");
/// ```
pub fn or_dash<T>(v: Option<T>, text: impl FnOnce(T) -> String) -> String {
    v.map_or_else(|| "-".to_string(), text)
}

/// A fraction that may not have been counted, in percent with `decimals`
/// decimals (without the sign), or "-" ([`or_dash`]). A share above 0 too
/// small to show at `decimals` is "<0.1" (at one decimal), never "0.0".
///
/// ```
/// use locspace::fmt::percent;
/// assert_eq!(percent(Some(0.1234), 2), "12.34");
/// assert_eq!(percent(Some(0.0), 1), "0.0");
/// assert_eq!(percent(Some(0.0004), 1), "<0.1");
/// assert_eq!(percent(Some(0.00004), 2), "<0.01");
/// assert_eq!(percent(Some(1.0), 1), "100.0");
/// assert_eq!(percent(None, 1), "-");
/// ```
pub fn percent(v: Option<f64>, decimals: usize) -> String {
    or_dash(v, |f| {
        let p = 100.0 * f;
        let least = 10f64.powi(-(decimals as i32));
        if p > 0.0 && p < least {
            format!("<{least:.decimals$}")
        } else {
            format!("{p:.decimals$}")
        }
    })
}
