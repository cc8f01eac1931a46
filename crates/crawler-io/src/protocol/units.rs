//! SI units <-> the protocol's integers (millimetres, centidegrees), with documented rounding.
//!
//! Every conversion to the wire rounds to the nearest integer, halves away from zero
//! (`f64::round`), so the error is at most 0.5 mm or 0.005 degrees. Conversions back are exact
//! up to floating point.

use super::{MAX_ROTATION_CDEG, MAX_TRANSLATION_MM, WireMotion};
use slam_core::{MotionCommand, SonarReading};
use std::f64::consts::PI;

/// A value that cannot be put on the wire.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UnitError {
    /// A component is NaN or infinite.
    #[error("{field} is {value}: expected a finite number")]
    NotFinite {
        /// Which component.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A translation exceeds [`MAX_TRANSLATION_MM`].
    #[error("{field} = {value} m is outside -{max_m}..={max_m} m, the most one MOVE can carry")]
    TooLarge {
        /// Which component.
        field: &'static str,
        /// Its value in metres.
        value: f64,
        /// The limit in metres.
        max_m: f64,
    },
}

/// Rounds to the nearest integer, halves away from zero (the rule for every wire conversion).
pub fn round_half_away(x: f64) -> f64 {
    x.round()
}

/// Wraps centidegrees into -18000..18000 (the IMU's -180..180 degree convention, 180 itself
/// becomes -180).
pub fn wrap_cdeg(cdeg: i64) -> i32 {
    let full = 2 * i64::from(MAX_ROTATION_CDEG);
    let w = (cdeg + i64::from(MAX_ROTATION_CDEG)).rem_euclid(full) - i64::from(MAX_ROTATION_CDEG);
    w as i32
}

/// Radians to centidegrees, wrapped to -18000..18000 (so 180 degrees is sent as -18000).
/// NaN and infinities give 0.
pub fn rad_to_cdeg(rad: f64) -> i32 {
    if !rad.is_finite() {
        return 0;
    }
    let wrapped = rad - 2.0 * PI * ((rad + PI) / (2.0 * PI)).floor();
    wrap_cdeg(round_half_away(wrapped.to_degrees() * 100.0) as i64)
}

/// Centidegrees to radians.
pub fn cdeg_to_rad(cdeg: i32) -> f64 {
    (f64::from(cdeg) / 100.0).to_radians()
}

/// A sonar reading to millimetres: an echo rounds to the nearest millimetre and is clamped to
/// 0..=65535; no echo (or a NaN/negative-infinite range) is `None`.
pub fn sonar_to_mm(reading: &SonarReading) -> Option<u16> {
    match reading.range_m() {
        Some(r) if !r.is_nan() && r != f64::NEG_INFINITY => {
            Some(round_half_away(r * 1000.0).clamp(0.0, f64::from(u16::MAX)) as u16)
        }
        _ => None,
    }
}

/// Millimetres to a sonar reading in metres.
pub fn mm_to_sonar(mm: Option<u16>) -> SonarReading {
    match mm {
        Some(mm) => SonarReading::Echo { range_m: f64::from(mm) / 1000.0 },
        None => SonarReading::NoEcho,
    }
}

fn translation_mm(field: &'static str, m: f64) -> Result<i32, UnitError> {
    if !m.is_finite() {
        return Err(UnitError::NotFinite { field, value: m });
    }
    let mm = round_half_away(m * 1000.0);
    if mm.abs() > f64::from(MAX_TRANSLATION_MM) {
        return Err(UnitError::TooLarge { field, value: m, max_m: f64::from(MAX_TRANSLATION_MM) / 1000.0 });
    }
    Ok(mm as i32)
}

impl WireMotion {
    /// A motion from its wire components.
    pub fn new(dx_mm: i32, dy_mm: i32, dyaw_cdeg: i32) -> Self {
        Self { dx_mm, dy_mm, dyaw_cdeg }
    }

    /// The wire form of a command: translations rounded to millimetres (an error beyond
    /// +-1 m), the rotation rounded to centidegrees and wrapped into -180..180 degrees (the same
    /// end pose; a command of exactly +180 degrees is sent as -18000).
    pub fn from_command(cmd: &MotionCommand) -> Result<WireMotion, UnitError> {
        if !cmd.dyaw_rad.is_finite() {
            return Err(UnitError::NotFinite { field: "dyaw_rad", value: cmd.dyaw_rad });
        }
        Ok(WireMotion {
            dx_mm: translation_mm("dx_m", cmd.dx_m)?,
            dy_mm: translation_mm("dy_m", cmd.dy_m)?,
            dyaw_cdeg: rad_to_cdeg(cmd.dyaw_rad),
        })
    }

    /// Like [`WireMotion::from_command`], but out-of-range translations are clamped to +-1 m and
    /// non-finite components become 0: for a firmware reporting what it executed.
    pub fn from_command_clamped(cmd: &MotionCommand) -> WireMotion {
        let clamp = |m: f64| {
            if m.is_finite() {
                round_half_away(m * 1000.0).clamp(-f64::from(MAX_TRANSLATION_MM), f64::from(MAX_TRANSLATION_MM)) as i32
            } else {
                0
            }
        };
        WireMotion { dx_mm: clamp(cmd.dx_m), dy_mm: clamp(cmd.dy_m), dyaw_cdeg: rad_to_cdeg(cmd.dyaw_rad) }
    }

    /// The motion in SI units (metres, radians).
    pub fn to_command(&self) -> MotionCommand {
        MotionCommand::new(f64::from(self.dx_mm) / 1000.0, f64::from(self.dy_mm) / 1000.0, cdeg_to_rad(self.dyaw_cdeg))
    }
}
