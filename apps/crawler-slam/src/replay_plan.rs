//! A recording prepared for replay, headless or in the viewer: the recording itself, the filters to
//! rerun (the recorded ones, or `--filter`s on the recorded base config), the seed, and the world it
//! was recorded in when that is at hand, with the doors and obstacles the user changed during the
//! run ([`ReplayPlan::world_after`]).

use anyhow::{Context, Result};
use crawler_io::{Replay, WorldEdit, WorldEditRecord};
use sim::{World, default_world};
use std::path::Path;

use crate::filter_spec::{FilterSpec, parse_filter_spec};
use crate::run_config::RunConfig;
use crate::sim_run::EMBEDDED_WORLD_NAME;

/// Everything a replay needs, checked before anything runs.
pub struct ReplayPlan {
    /// The recording, read whole.
    pub replay: Replay,
    /// The filters to rerun.
    pub specs: Vec<FilterSpec>,
    /// The seed of the filters' random streams (the recorded one unless `--seed`).
    pub seed: u64,
    /// The recorded source's world name (a path, or the embedded world's name), or the source
    /// itself for real runs.
    pub world_name: String,
    /// The true world at the start of the run: the embedded one, or the recorded world file when it
    /// exists and loads.
    pub world: Option<World>,
    /// The recorded truth has positions only (an external tracker): heading metrics are omitted.
    pub position_only_truth: bool,
}

impl ReplayPlan {
    /// Reads `recording` and resolves the filters (`filters` as written, empty: the recorded ones)
    /// and the seed (`None`: the recorded one). Prints the recording's warnings.
    pub fn open(recording: &Path, filters: &[String], seed: Option<u64>) -> Result<Self> {
        let replay = Replay::open(recording).with_context(|| format!("opening {}", recording.display()))?;
        for w in &replay.warnings {
            eprintln!("warning: {w}");
        }
        let (recorded, defaults) =
            RunConfig::parse_recorded(&replay.metadata.config_toml).context("the recording's configuration")?;
        let texts = if filters.is_empty() { recorded.filters.clone() } else { filters.to_vec() };
        // Keys the recording predates take its version's values in every filter, after the spec.
        let specs: Vec<FilterSpec> = texts
            .iter()
            .map(|s| {
                let mut spec = parse_filter_spec(s, &recorded.filter)?;
                defaults.apply(&mut spec.config, s);
                spec.config.validate().with_context(|| format!("filter spec `{s}`"))?;
                Ok(spec)
            })
            .collect::<Result<_>>()?;
        let seed = seed.unwrap_or(replay.metadata.seed);
        // A simulated run names its world: show it and score the maps against it when it is at hand.
        let world_name = replay.metadata.source.strip_prefix("sim:").unwrap_or(&replay.metadata.source).to_string();
        let world = if world_name == EMBEDDED_WORLD_NAME {
            Some(default_world())
        } else {
            Path::new(&world_name).is_file().then(|| World::load(Path::new(&world_name)).ok()).flatten()
        };
        let position_only_truth = replay.steps.iter().filter_map(|s| s.truth).any(|t| !t.yaw_rad.is_finite());
        let plan = Self { replay, specs, seed, world_name, world, position_only_truth };
        if let Some(world) = &plan.world {
            for (step, err) in apply_edits(&mut world.clone(), &plan.replay.world_edits) {
                eprintln!("warning: the world edit after step {step} does not apply to {}: {err}", plan.world_name);
            }
        }
        Ok(plan)
    }

    /// The true world as it was after step `step`: [`world`](Self::world) with the recorded edits
    /// made after steps up to `step` applied, in order (an edit that does not apply, warned about
    /// when the plan was opened, is skipped). `None` when the world is not at hand.
    pub fn world_after(&self, step: usize) -> Option<World> {
        let edits = &self.replay.world_edits;
        Some(world_with_edits(self.world.as_ref()?, &edits[..edits_up_to(edits, step)]))
    }
}

/// How many of `edits` (in the order made) were made after steps up to `step`.
pub fn edits_up_to(edits: &[WorldEditRecord], step: usize) -> usize {
    edits.iter().take_while(|e| e.step <= step as u64).count()
}

/// `base` with `edits` applied in order; an edit that does not apply (its door or obstacle is not
/// in the world) is skipped.
pub fn world_with_edits(base: &World, edits: &[WorldEditRecord]) -> World {
    let mut world = base.clone();
    apply_edits(&mut world, edits);
    world
}

/// Applies `edits` to `world` in order; returns the step and the error of each that does not apply.
fn apply_edits(world: &mut World, edits: &[WorldEditRecord]) -> Vec<(u64, sim::SimError)> {
    let apply = |world: &mut World, edit: &WorldEdit| match edit {
        WorldEdit::Door { id, open } => world.set_door_open(id, *open),
        WorldEdit::Obstacle { id, x_m, y_m } => world.move_obstacle(id, *x_m, *y_m),
    };
    edits.iter().filter_map(|e| apply(world, &e.edit).err().map(|err| (e.step, err))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crawler_io::RunMetadata;
    use sim::default_world;

    fn plan_with(world_edits: Vec<WorldEditRecord>) -> ReplayPlan {
        let replay = Replay {
            metadata: RunMetadata {
                source: format!("sim:{EMBEDDED_WORLD_NAME}"),
                config_toml: String::new(),
                seed: 1,
                geometry: Default::default(),
                start_pose: Default::default(),
            },
            step_period_s: 0.1,
            steps: Vec::new(),
            world_edits,
            truncated: false,
            warnings: Vec::new(),
        };
        ReplayPlan {
            replay,
            specs: Vec::new(),
            seed: 1,
            world_name: EMBEDDED_WORLD_NAME.into(),
            world: Some(default_world()),
            position_only_truth: false,
        }
    }

    fn door_open(world: &World) -> bool {
        world.doors().iter().find(|d| d.id == "west_room").unwrap().open
    }

    #[test]
    fn the_world_after_a_step_has_the_edits_made_up_to_it() {
        let door = |step, open| WorldEditRecord { step, edit: WorldEdit::Door { id: "west_room".into(), open } };
        let crate_to =
            |step, x_m| WorldEditRecord { step, edit: WorldEdit::Obstacle { id: "crate".into(), x_m, y_m: 4.15 } };
        let unknown = WorldEditRecord { step: 6, edit: WorldEdit::Door { id: "no_such_door".into(), open: false } };
        let plan = plan_with(vec![door(3, false), crate_to(3, 10.2), unknown, door(8, true), crate_to(9, 10.1)]);
        let crate_x = |w: &World| {
            let o = w.movable_obstacles().iter().find(|o| o.id == "crate").unwrap();
            crate::gui::scene::shape_view(&o.shape).center_m()[0]
        };
        let start = plan.world_after(0).unwrap();
        assert!(door_open(&start));
        assert!((crate_x(&start) - 10.3).abs() < 1e-9);
        let at_3 = plan.world_after(3).unwrap();
        assert!(!door_open(&at_3), "closed after step 3");
        assert!((crate_x(&at_3) - 10.2).abs() < 1e-9);
        // The edit of an unknown door is skipped; the others still apply.
        let at_8 = plan.world_after(8).unwrap();
        assert!(door_open(&at_8));
        assert!((crate_x(&at_8) - 10.2).abs() < 1e-9);
        assert!((crate_x(&plan.world_after(100).unwrap()) - 10.1).abs() < 1e-9);
        assert_eq!(edits_up_to(&plan.replay.world_edits, 2), 0);
        assert_eq!(edits_up_to(&plan.replay.world_edits, 7), 3);
        // The one that does not apply is reported (the plan warns about it when opened).
        let failed = apply_edits(&mut default_world(), &plan.replay.world_edits);
        assert_eq!(failed.iter().map(|(step, _)| *step).collect::<Vec<_>>(), vec![6]);
        // No world at hand: none after any step.
        let mut blind = plan_with(Vec::new());
        blind.world = None;
        assert!(blind.world_after(5).is_none());
    }
}
