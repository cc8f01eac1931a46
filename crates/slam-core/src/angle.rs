//! Angle arithmetic on the circle: wrapping and (weighted) circular means.

use std::f64::consts::PI;

/// Wraps an angle in radians to the half-open interval [-pi, pi).
pub fn wrap_angle_rad(angle_rad: f64) -> f64 {
    let wrapped = (angle_rad + PI).rem_euclid(2.0 * PI) - PI;
    // rem_euclid can return exactly 2*pi for tiny negative inputs through rounding.
    if wrapped >= PI { wrapped - 2.0 * PI } else { wrapped }
}

/// Signed difference `a - b` wrapped to [-pi, pi): the seed's `angdiff`.
pub fn angle_diff_rad(a_rad: f64, b_rad: f64) -> f64 {
    wrap_angle_rad(a_rad - b_rad)
}

/// Circular mean of angles (report 5.3): `atan2(mean sin, mean cos)`.
///
/// Returns `None` for an empty input or when the mean resultant vanishes (e.g. two opposite angles),
/// where no direction is defined.
pub fn circular_mean_rad(angles_rad: &[f64]) -> Option<f64> {
    let (s, c) = angles_rad.iter().fold((0.0, 0.0), |(s, c), a| (s + a.sin(), c + a.cos()));
    resultant_direction(s, c)
}

/// Weighted circular mean (report 5.5): `atan2(sum w sin, sum w cos)`.
///
/// `angles_rad` and `weights` are read pairwise; `None` when no direction is defined.
pub fn weighted_circular_mean_rad(
    angles_rad: impl IntoIterator<Item = f64>,
    weights: impl IntoIterator<Item = f64>,
) -> Option<f64> {
    let (s, c) =
        angles_rad.into_iter().zip(weights).fold((0.0, 0.0), |(s, c), (a, w)| (s + w * a.sin(), c + w * a.cos()));
    resultant_direction(s, c)
}

fn resultant_direction(sum_sin: f64, sum_cos: f64) -> Option<f64> {
    if sum_sin.hypot(sum_cos) < 1e-12 { None } else { Some(sum_sin.atan2(sum_cos)) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn wrap_examples() {
        assert!((wrap_angle_rad(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle_rad(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-12);
        assert_eq!(wrap_angle_rad(PI), -PI);
        assert_eq!(wrap_angle_rad(0.0), 0.0);
    }

    #[test]
    fn circular_mean_across_the_seam() {
        // 170 deg and -170 deg average to 180 deg, not 0 (the arithmetic mean's mistake).
        let m = circular_mean_rad(&[170f64.to_radians(), (-170f64).to_radians()]).unwrap();
        assert!((m.abs() - PI).abs() < 1e-9, "mean was {m}");
        let m = circular_mean_rad(&[10f64.to_radians(), 20f64.to_radians(), 30f64.to_radians()]);
        assert!((m.unwrap() - 20f64.to_radians()).abs() < 1e-9);
        assert_eq!(circular_mean_rad(&[]), None);
        assert_eq!(circular_mean_rad(&[0.0, PI]), None);
    }

    #[test]
    fn weighted_mean_follows_weights() {
        let m = weighted_circular_mean_rad([0.0, PI / 2.0], [3.0, 1.0]).unwrap();
        // atan2(1, 3)
        assert!((m - (1.0f64).atan2(3.0)).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn wrap_is_in_range_and_equivalent(a in -100.0f64..100.0) {
            let w = wrap_angle_rad(a);
            prop_assert!((-PI..PI).contains(&w));
            prop_assert!(((a - w) / (2.0 * PI)).round() * 2.0 * PI - (a - w) < 1e-9);
        }

        #[test]
        fn diff_is_antisymmetric(a in -10.0f64..10.0, b in -10.0f64..10.0) {
            let d1 = angle_diff_rad(a, b);
            let d2 = angle_diff_rad(b, a);
            prop_assert!((d1 + d2).abs() < 1e-9 || (d1.abs() - PI).abs() < 1e-9);
        }

        #[test]
        fn mean_of_a_tight_cluster_is_the_centre(c in -PI..PI, spread in 0.0f64..0.5) {
            let m = circular_mean_rad(&[c - spread, c, c + spread]).unwrap();
            prop_assert!(angle_diff_rad(m, c).abs() < 1e-9);
        }
    }
}
