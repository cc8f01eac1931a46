#![allow(missing_docs)] // gungraun's macros generate undocumented items.
//! Instruction counts of `ParticleFilter::step` under valgrind (gungraun on callgrind): unlike
//! wall-clock benches they do not move with the machine's load, so two commits can be compared on
//! a busy machine. Cache misses are not modelled, so the memory-bound part of the map update shows
//! only in the criterion bench (`filter_step`).
//!
//! Each benchmark runs 10 steps of the recorded loop-world run after 100 warm-up steps (done in
//! the setup, not counted), on a one-thread rayon pool made of the main thread.

use crawler_slam_benches::loop_world_data;
use gungraun::{library_benchmark, library_benchmark_group, main};
use slam_core::{FilterConfig, ParticleFilter, SensorModelKind};
use std::hint::black_box;

/// Steps run in the setup, so that maps exist and the tile pool is warm.
const WARM_UP_STEPS: usize = 100;
/// Steps counted per benchmark.
const MEASURED_STEPS: usize = 10;

/// A filter warmed up on the loop world, its one-thread pool and the steps to measure.
struct Prepared {
    filter: ParticleFilter,
    pool: rayon::ThreadPool,
    steps: Vec<crawler_slam_benches::RecordedStep>,
}

fn prepare(model: SensorModelKind, particles: usize) -> Prepared {
    let run = loop_world_data(WARM_UP_STEPS + MEASURED_STEPS, 1);
    let config = FilterConfig { particles, model, ..FilterConfig::default() };
    let mut filter = ParticleFilter::new(config, run.geometry.clone(), run.start, 1).expect("valid config");
    filter.integrate_first_scan(&run.first.0, &run.first.1);
    // The calling thread is the pool's only worker, so callgrind counts the steps on the main thread.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).use_current_thread().build().expect("thread pool");
    pool.install(|| {
        for (cmd, imu, sonar) in &run.steps[..WARM_UP_STEPS] {
            filter.step(cmd, imu, sonar);
        }
    });
    Prepared { filter, pool, steps: run.steps[WARM_UP_STEPS..].to_vec() }
}

#[library_benchmark]
#[bench::likelihood_field_100(setup = prepare, args = (SensorModelKind::LikelihoodField, 100))]
#[bench::beam_100(setup = prepare, args = (SensorModelKind::Beam, 100))]
#[bench::likelihood_field_1000(setup = prepare, args = (SensorModelKind::LikelihoodField, 1000))]
fn filter_steps(mut prepared: Prepared) -> Prepared {
    let Prepared { filter, pool, steps } = &mut prepared;
    pool.install(|| {
        for (cmd, imu, sonar) in steps.iter() {
            black_box(filter.step(cmd, imu, sonar));
        }
    });
    prepared
}

library_benchmark_group!(name = filter_step_instructions; benchmarks = filter_steps);

main!(library_benchmark_groups = filter_step_instructions);
