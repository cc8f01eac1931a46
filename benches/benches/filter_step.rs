//! `ParticleFilter::step` for both sensor models at 100, 1000 and 10,000 particles on the loop
//! world (recorded simulator data), on the machine's rayon pool; and the parts of a step.

use crawler_slam_benches::loop_world_data;
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use slam_core::{FilterConfig, ParticleFilter, SensorModelKind};
use std::hint::black_box;

/// Steps run before measuring, so that maps exist and the tile pool is warm.
const WARM_UP_STEPS: usize = 100;

fn filter_step(c: &mut Criterion) {
    let run = loop_world_data(900, 1);
    let (geometry, start, first, data) = (&run.geometry, run.start, &run.first, &run.steps);
    let pool = rayon::ThreadPoolBuilder::new().build().expect("thread pool");
    let mut group = c.benchmark_group("filter_step");
    group.sample_size(10);
    for model in [SensorModelKind::LikelihoodField, SensorModelKind::Beam] {
        for particles in [100usize, 1000, 10_000] {
            let config = FilterConfig { particles, model, ..FilterConfig::default() };
            let mut filter = ParticleFilter::new(config, geometry.clone(), start, 1).expect("valid config");
            filter.integrate_first_scan(&first.0, &first.1);
            pool.install(|| {
                for (cmd, imu, sonar) in &data[..WARM_UP_STEPS] {
                    filter.step(cmd, imu, sonar);
                }
            });
            let mut k = WARM_UP_STEPS;
            group.bench_with_input(BenchmarkId::new(model.name(), particles), &particles, |b, _| {
                pool.install(|| {
                    b.iter(|| {
                        // Walk on along the recorded run (wrapping after its end).
                        let (cmd, imu, sonar) = &data[k % data.len()];
                        k += 1;
                        black_box(filter.step(cmd, imu, sonar))
                    })
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, filter_step);
criterion_main!(benches);
