//! Filter specs on the command line: `MODEL:PARTICLES[,key=value...]`, e.g. `beam:100,rays=3` or
//! `likelihood-field:500,imu=off`.
//!
//! Keys are either the dotted names of [`FilterConfig`] fields as in a TOML config
//! (`beam.sigma_hit_m=0.1`, `grid.resolution_m=0.03`) or one of the short names below. Values are
//! parsed as TOML values, so `0.1`, `3`, `true` and bare words work.

use anyhow::{Context, Result, anyhow, bail};
use slam_core::{FilterConfig, SensorModelKind};

/// Short names for the most used keys.
const SHORTCUTS: &[(&str, &str, &str)] = &[
    ("rays", "beam.rays", "rays cast across each sonar cone (beam model)"),
    ("spread_deg", "beam.ray_spread_deg", "angle between the outermost rays in degrees (beam model)"),
    ("imu", "imu.enabled", "use the IMU's yaw: on | off"),
    ("imu_bias_gain", "imu.bias_gain", "gain of the IMU bias estimate (0: off)"),
    ("resampling", "resampling.scheme", "low-variance | multinomial"),
    ("neff", "resampling.neff_threshold_fraction", "resample below this fraction of N"),
    ("arc_points", "likelihood_field.arc_points", "endpoints tried across the cone (likelihood field)"),
    ("radius", "likelihood_field.search_radius_m", "nearest-obstacle search radius in metres"),
    ("resolution", "grid.resolution_m", "map cell size in metres"),
    ("free_fraction", "inverse_sonar.free_cone_fraction", "share of the cone that is cleared"),
    ("map_travel_m", "map_update.min_travel_m", "travel between map updates in metres (0: no travel trigger)"),
    ("map_turn_rad", "map_update.min_rotation_rad", "rotation that updates the maps alone (0: no rotation trigger)"),
];

/// A parsed filter spec: its display name and full configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterSpec {
    /// The spec as written, used as the filter's name in tables and reports.
    pub name: String,
    /// The effective configuration.
    pub config: FilterConfig,
}

/// Help text listing the short keys, for `--help`.
pub fn shortcut_help() -> String {
    SHORTCUTS.iter().map(|(k, full, what)| format!("  {k:<14} = {full:<38} {what}\n")).collect()
}

/// The `FILTER SPECS` section of `sim --help`: the syntax, every short key, an example.
pub fn filter_spec_help() -> String {
    format!(
        "FILTER SPECS\n  MODEL:PARTICLES[,key=value...], MODEL = likelihood-field | beam.\n  Keys are dotted config \
         names (beam.sigma_hit_m=0.1) or short names:\n{}  Example: --filter likelihood-field:100 --filter \
         beam:100,rays=3,spread_deg=5",
        shortcut_help()
    )
}

/// Parses a spec on top of `base` (the run's config file, or the defaults).
pub fn parse_filter_spec(spec: &str, base: &FilterConfig) -> Result<FilterSpec> {
    let mut parts = spec.split(',');
    let head = parts.next().unwrap_or_default().trim();
    let (model, particles) = head
        .split_once(':')
        .ok_or_else(|| anyhow!("filter spec `{spec}`: expected MODEL:PARTICLES, e.g. likelihood-field:100"))?;
    let model = match model.trim() {
        "likelihood-field" | "lf" => SensorModelKind::LikelihoodField,
        "beam" => SensorModelKind::Beam,
        other => {
            bail!("filter spec `{spec}`: unknown model `{other}` (use likelihood-field or beam)")
        }
    };
    let particles: usize = particles
        .trim()
        .parse()
        .with_context(|| format!("filter spec `{spec}`: particle count `{particles}` is not a whole number"))?;

    let mut table = toml::Table::try_from(base).context("serializing the base filter config")?;
    table.insert("model".into(), toml::Value::String(model.name().into()));
    table.insert("particles".into(), toml::Value::Integer(particles as i64));
    for kv in parts {
        let (key, value) =
            kv.split_once('=').ok_or_else(|| anyhow!("filter spec `{spec}`: `{kv}` is not key=value"))?;
        let key = key.trim();
        let path = SHORTCUTS.iter().find(|(k, _, _)| *k == key).map_or(key, |(_, full, _)| full);
        let value =
            parse_value(path, value.trim()).with_context(|| format!("filter spec `{spec}`: bad value for `{key}`"))?;
        set_dotted(&mut table, path, value).with_context(|| {
            format!("filter spec `{spec}`: unknown key `{key}`; short keys are:\n{}", shortcut_help())
        })?;
    }
    let config: FilterConfig =
        table.try_into().map_err(|e: toml::de::Error| anyhow!("filter spec `{spec}`: {}", e.message()))?;
    config.validate().with_context(|| format!("filter spec `{spec}`"))?;
    Ok(FilterSpec { name: spec.to_string(), config })
}

fn parse_value(path: &str, raw: &str) -> Result<toml::Value> {
    if path == "imu.enabled" {
        return match raw {
            "on" | "true" | "1" => Ok(toml::Value::Boolean(true)),
            "off" | "false" | "0" => Ok(toml::Value::Boolean(false)),
            _ => bail!("`{raw}` is not on or off"),
        };
    }
    // A TOML value if it parses as one, else a bare word as a string.
    let doc: Result<toml::Table, _> = format!("v = {raw}").parse();
    Ok(match doc {
        Ok(mut t) => t.remove("v").expect("the key was just written"),
        Err(_) => toml::Value::String(raw.to_string()),
    })
}

/// The filter parameters that are options, absent from the serialized defaults when unset.
const OPTIONAL_PARAMETERS: [&str; 3] =
    ["beam.ray_spread_deg", "inverse_sonar.confirmed_no_echo_clear_m", "inverse_sonar.shadow_log_odds"];

fn set_dotted(table: &mut toml::Table, path: &str, value: toml::Value) -> Result<()> {
    let mut segments = path.split('.').peekable();
    let mut current = table;
    while let Some(seg) = segments.next() {
        if segments.peek().is_none() {
            // Optional fields (serialized as absent) may be set; others must exist.
            let known = current.contains_key(seg) || OPTIONAL_PARAMETERS.contains(&path);
            if !known {
                bail!("no such parameter `{path}`");
            }
            current.insert(seg.to_string(), value);
            return Ok(());
        }
        current = match current.get_mut(seg) {
            Some(toml::Value::Table(t)) => t,
            _ => bail!("no such parameter `{path}`"),
        };
    }
    bail!("empty parameter name")
}

#[cfg(test)]
mod tests {
    use super::*;
    use slam_core::{CrawlerGeometry, ParticleFilter, Pose2};

    #[test]
    fn the_help_lists_every_short_key() {
        let help = filter_spec_help();
        for (key, full, _) in SHORTCUTS {
            assert!(help.contains(&format!("  {key} ")) && help.contains(full), "{key} missing from:\n{help}");
        }
    }

    /// A dotted key reaches the filter: the calibrated IMU bias is the estimate before any step.
    #[test]
    fn a_calibrated_imu_bias_reaches_the_filter() {
        let spec = "likelihood-field:10,imu_bias_gain=0.0005,imu.initial_bias_rad_per_step=1e-4";
        let s = parse_filter_spec(spec, &FilterConfig::default()).unwrap();
        assert_eq!(s.config.imu.initial_bias_rad_per_step, 1e-4);
        let filter = ParticleFilter::new(s.config, CrawlerGeometry::default(), Pose2::default(), 1).unwrap();
        assert_eq!(filter.imu_bias_rad_per_step(), 1e-4);
    }

    #[test]
    fn model_particles_and_shortcuts() {
        let base = FilterConfig::default();
        let s = parse_filter_spec("beam:100,rays=3,spread_deg=5", &base).unwrap();
        assert_eq!(s.config.model, SensorModelKind::Beam);
        assert_eq!(s.config.particles, 100);
        assert_eq!(s.config.beam.rays, 3);
        assert_eq!(s.config.beam.ray_spread_deg, Some(5.0));
        let s = parse_filter_spec("likelihood-field:500,imu=off", &base).unwrap();
        assert!(!s.config.imu.enabled);
        assert_eq!(s.name, "likelihood-field:500,imu=off");
        let s = parse_filter_spec("lf:100,map_travel_m=0.1,map_turn_rad=0.25", &base).unwrap();
        assert_eq!((s.config.map_update.min_travel_m, s.config.map_update.min_rotation_rad), (0.1, 0.25));
    }

    /// Options unset by default may be set, and are validated like the others.
    #[test]
    fn optional_parameters_may_be_set() {
        let base = FilterConfig::default();
        let s = parse_filter_spec("lf:10,inverse_sonar.shadow_log_odds=2.0", &base).unwrap();
        assert_eq!(s.config.inverse_sonar.shadow_log_odds, Some(2.0));
        let s = parse_filter_spec("lf:10,inverse_sonar.confirmed_no_echo_clear_m=1.5", &base).unwrap();
        assert_eq!(s.config.inverse_sonar.confirmed_no_echo_clear_m, Some(1.5));
        let e = parse_filter_spec("lf:10,inverse_sonar.shadow_log_odds=9", &base).unwrap_err();
        assert!(format!("{e:#}").contains("inverse_sonar.shadow_log_odds"), "{e:#}");
    }

    #[test]
    fn dotted_keys_and_words() {
        let base = FilterConfig::default();
        let s = parse_filter_spec("lf:10,likelihood_field.sigma_hit_m=0.1,resampling=multinomial", &base).unwrap();
        assert_eq!(s.config.likelihood_field.sigma_hit_m, 0.1);
        assert_eq!(s.config.resampling.scheme, slam_core::resampling::ResamplingScheme::Multinomial);
    }

    #[test]
    fn clear_errors() {
        let base = FilterConfig::default();
        let e = format!("{:#}", parse_filter_spec("beam:100,foo=3", &base).unwrap_err());
        assert!(e.contains("unknown key `foo`"), "{e}");
        let e = format!("{:#}", parse_filter_spec("laser:100", &base).unwrap_err());
        assert!(e.contains("unknown model `laser`"), "{e}");
        let e = format!("{:#}", parse_filter_spec("beam:many", &base).unwrap_err());
        assert!(e.contains("not a whole number"), "{e}");
        let e = format!("{:#}", parse_filter_spec("beam:0", &base).unwrap_err());
        assert!(e.contains("particles"), "{e}");
        let e = format!("{:#}", parse_filter_spec("beam:10,rays=lots", &base).unwrap_err());
        assert!(e.contains("rays"), "{e}");
        let e = format!("{:#}", parse_filter_spec("beam", &base).unwrap_err());
        assert!(e.contains("MODEL:PARTICLES"), "{e}");
    }
}
