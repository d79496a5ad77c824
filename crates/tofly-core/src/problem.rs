//! The two-point problem: boundary states, the thrust bound and gravity.

use crate::{Error, Vec3};

/// Largest accepted magnitude of any input number: squares and products of the
/// data must stay far from overflow.
pub const MAX_MAGNITUDE: f64 = 1e152;

/// A two-point minimum-time steering problem, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Problem {
    /// Position at `t = 0` (m).
    pub start_position: Vec3,
    /// Velocity at `t = 0` (m/s).
    pub start_velocity: Vec3,
    /// Position at the final time (m).
    pub end_position: Vec3,
    /// Velocity at the final time (m/s).
    pub end_velocity: Vec3,
    /// Bound on the norm of the specific thrust `u` (m/s²); must be positive.
    pub accel_max: f64,
    /// Gravity vector (m/s²); any direction and size, zero included.
    pub gravity: Vec3,
}

impl Problem {
    /// Checks that every number is finite and at most [`MAX_MAGNITUDE`] in size,
    /// and that `accel_max > 0`.
    pub fn validate(&self) -> Result<(), Error> {
        let vectors = [
            ("start_position", &self.start_position),
            ("start_velocity", &self.start_velocity),
            ("end_position", &self.end_position),
            ("end_velocity", &self.end_velocity),
            ("gravity", &self.gravity),
        ];
        for (name, v) in vectors {
            if !v.iter().all(|x| x.is_finite()) {
                return Err(Error::InvalidInput(format!(
                    "{name} must be finite, got {}",
                    show_vec(v)
                )));
            }
            if v.iter().any(|x| x.abs() > MAX_MAGNITUDE) {
                return Err(Error::InvalidInput(format!(
                    "{name} has a component beyond ±{MAX_MAGNITUDE:e} (SI units), got {}",
                    show_vec(v)
                )));
            }
        }
        if !(self.accel_max.is_finite() && self.accel_max > 0.0 && self.accel_max <= MAX_MAGNITUDE)
        {
            return Err(Error::InvalidInput(format!(
                "accel_max must be a finite positive number up to {MAX_MAGNITUDE:e}, got {}",
                show(self.accel_max)
            )));
        }
        Ok(())
    }
}

/// `x` to six significant digits for a message, like Python's `{:.6g}` with Rust's exponent
/// notation (`1e308`, not its 309 digits).
pub(crate) fn show(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let e = format!("{x:.5e}");
    let (mantissa, exponent) = e.split_once('e').unwrap_or((&e, "0"));
    let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
    match exponent.parse::<i32>() {
        Ok(k) if (-4..6).contains(&k) => {
            let decimals = (5 - k).max(0) as usize;
            let fixed = format!("{x:.decimals$}");
            if fixed.contains('.') {
                fixed
                    .trim_end_matches('0')
                    .trim_end_matches('.')
                    .to_string()
            } else {
                fixed
            }
        }
        _ => format!("{mantissa}e{exponent}"),
    }
}

/// A vector as `[x, y, z]` with [`show`]'s digits.
fn show_vec(v: &Vec3) -> String {
    format!("[{}, {}, {}]", show(v[0]), show(v[1]), show(v[2]))
}

#[cfg(test)]
mod tests {
    use super::show;

    #[test]
    fn numbers_in_messages_have_six_significant_digits() {
        let cases = [
            (1e308, "1e308"),
            (9.81, "9.81"),
            (-0.000123456789, "-0.000123457"),
            (123456.7, "123457"),
            (1234567.0, "1.23457e6"),
            (1.0 / 3.0, "0.333333"),
            (12.0, "12"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
        ];
        for (x, want) in cases {
            assert_eq!(show(x), want, "{x}");
        }
    }
}
