//! The run configuration file (`--config PATH`, TOML): optional overrides of the simulator and of
//! the base filter that every `--filter` spec starts from. Every run writes its effective config.

use anyhow::{Context, Result};
use explore::ExploreConfig;
use serde::{Deserialize, Serialize};
use sim::SimCrawlerConfig;
use slam_core::FilterConfig;
use std::path::Path;

/// Everything a run can be configured with from a file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// The base filter configuration; specs override it key by key.
    pub filter: FilterConfig,
    /// The simulated crawler's noise, drift and sensor imperfections.
    pub crawler: SimCrawlerConfig,
    /// Autonomous exploration (`--explore`).
    pub explore: ExploreConfig,
    /// Filter specs used when none is given on the command line (default: likelihood-field:100).
    pub filters: Vec<String>,
}

/// What a recording's configuration predates ([`RunConfig::parse_recorded`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RecordedDefaults {
    /// Made before `filter.inverse_sonar.arc_before_range_m` (2026-12-21): the occupied band was
    /// centred on the echo, `arc_before_range_m = obstacle_depth_m / 2`.
    pub centred_band: bool,
}

impl RecordedDefaults {
    /// Gives `filter`, built from `spec` (a filter spec, applied to the recording's base config),
    /// the values of the recording's version for the keys it predates, unless the spec sets them.
    /// Applied after the spec, so that a spec's own `obstacle_depth_m` is the one halved.
    pub fn apply(&self, filter: &mut FilterConfig, spec: &str) {
        if self.centred_band && !spec.contains("arc_before_range_m") {
            let s = &mut filter.inverse_sonar;
            s.arc_before_range_m = 0.5 * s.obstacle_depth_m;
        }
    }
}

impl RunConfig {
    /// The `[explore]` settings for a crawler of `geometry`: its radius replaces
    /// `robot_radius_m` (the footprint the explorer inflates by is the one that collides).
    pub fn explore_for(&self, geometry: &slam_core::CrawlerGeometry) -> ExploreConfig {
        ExploreConfig { robot_radius_m: geometry.radius_m, ..self.explore.clone() }
    }

    /// Reads a config file; errors name the file, line and column.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading config {}", path.display()))?;
        Self::parse(&text).with_context(|| format!("in config {}", path.display()))
    }

    /// Parses config text, and checks the exploration settings ([`ExploreConfig::validate`]).
    pub fn parse(text: &str) -> Result<Self> {
        let config: Self = Self::parse_toml(text)?;
        config.explore.validate().map_err(anyhow::Error::msg)?;
        Ok(config)
    }

    /// Parses a recording's configuration. A recording holds its run's effective config in full,
    /// so a key missing from one of its tables is a key added after it was made; the returned
    /// [`RecordedDefaults`] give each filter built from it the value that behaves as the
    /// recording's version did, so that the recorded filters replay as they ran.
    pub fn parse_recorded(text: &str) -> Result<(Self, RecordedDefaults)> {
        let config = Self::parse(text)?;
        let table: toml::Table = toml::from_str(text)?;
        let sonar = table.get("filter").and_then(|f| f.get("inverse_sonar")).and_then(|s| s.as_table());
        let centred_band = sonar.is_some_and(|s| !s.contains_key("arc_before_range_m"));
        Ok((config, RecordedDefaults { centred_band }))
    }

    fn parse_toml(text: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e| {
            let at = e.span().map(|s| {
                let line = text[..s.start].matches('\n').count() + 1;
                let col = s.start - text[..s.start].rfind('\n').map_or(0, |i| i + 1) + 1;
                format!("line {line}, column {col}: ")
            });
            anyhow::anyhow!("{}{}", at.unwrap_or_default(), e.message())
        })
    }

    /// The effective configuration as TOML, for writing next to results.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_else(|e| format!("# could not serialize the config: {e}\n"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_keys_name_the_line() {
        let e = RunConfig::parse("[filter]\nparticles = 10\n[filter.beam]\nrayz = 3\n").unwrap_err();
        let msg = format!("{e:#}");
        assert!(msg.contains("line 4"), "{msg}");
        assert!(msg.contains("rayz"), "{msg}");
    }

    #[test]
    fn exploration_settings_out_of_range_are_refused_by_name() {
        for bad in ["clearance_m = inf", "clearance_m = -0.1", "clearance_m = 50.0", "robot_radius_m = nan"] {
            let e = RunConfig::parse(&format!("[explore]\n{bad}\n")).unwrap_err();
            let key = bad.split(' ').next().unwrap();
            assert!(format!("{e:#}").contains(&format!("explore.{key}")), "{bad}: {e:#}");
        }
        assert_eq!(RunConfig::parse("[explore]\nclearance_m = 0.0\n").unwrap().explore.clearance_m, 0.0);
    }

    #[test]
    fn recordings_made_before_a_key_existed_keep_their_behaviour() {
        let written = RunConfig::default().to_toml();
        assert!(written.contains("arc_before_range_m = 0.0"), "{written}");
        let replayed = |text: &str, spec: &str, depth: f64| {
            let (config, defaults) = RunConfig::parse_recorded(text).unwrap();
            let mut filter = config.filter;
            filter.inverse_sonar.obstacle_depth_m = depth; // as the spec would set it
            defaults.apply(&mut filter, spec);
            filter.inverse_sonar.arc_before_range_m
        };
        // Recorded today: as written.
        assert_eq!(replayed(&written, "likelihood-field:100", 0.08), 0.0);
        // Recorded before 2026-12-21, without the key: the band centred on the echo, halving the
        // depth the spec set; a spec that names the key keeps its value.
        let old: String =
            written.lines().filter(|l| !l.starts_with("arc_before_range_m")).map(|l| l.to_owned() + "\n").collect();
        assert_eq!(replayed(&old, "likelihood-field:100", 0.08), 0.04);
        assert_eq!(replayed(&old, "likelihood-field:100,inverse_sonar.obstacle_depth_m=0.05", 0.05), 0.025);
        assert_eq!(replayed(&old, "beam:100,inverse_sonar.arc_before_range_m=0", 0.08), 0.0);
        // A hand-written config without the table keeps today's default.
        assert_eq!(replayed("[crawler]\n", "likelihood-field:100", 0.08), 0.0);
    }

    #[test]
    fn partial_overrides_keep_defaults_and_round_trip() {
        let c = RunConfig::parse("[crawler]\nsonar_dropout_probability = 0.1\n").unwrap();
        assert_eq!(c.crawler.sonar_dropout_probability, 0.1);
        assert_eq!(c.filter, FilterConfig::default());
        assert_eq!(RunConfig::parse(&c.to_toml()).unwrap(), c);
    }
}
