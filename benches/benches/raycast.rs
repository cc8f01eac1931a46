//! Ray-casting throughput on one thread, in rays per second.
//!
//! - range_libc's benchmark: its basement_hallways_5cm map (1200 x 1200 cells of 5 cm), its "grid"
//!   query set (every 10th pixel, 40 headings), max range 25 m, on a dense bitmap; skipped with a
//!   message when `../shared/maps` is absent;
//! - the same on slam-core's padded `DenseOccupancy` (the fast path for static maps);
//! - sonar-like rays (4 m) on a tiled per-particle map (the filter's `OccupancyGrid`), built from the
//!   same map.

use crawler_slam_benches::{Bitmap, basement_map_path, grid_queries};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use slam_core::dense_raycast::DenseOccupancy;
use slam_core::raycast::{OccupancyLookup, cast_ray};
use slam_core::tile::TilePool;
use slam_core::{Cell, GridConfig, OccupancyGrid};
use std::hint::black_box;

fn raycast(c: &mut Criterion) {
    let path = basement_map_path();
    let Ok(map) = Bitmap::load(&path, 0.05) else {
        eprintln!("skipped: {} not found (it lives in ../shared/maps beside the checkout)", path.display());
        return;
    };
    let queries = grid_queries(&map);
    let mut group = c.benchmark_group("raycast");
    group.sample_size(10);
    group.throughput(Throughput::Elements(queries.len() as u64));
    // The same map in slam-core's padded dense bitmap (no bounds checks, linear index steps).
    let (w, h) = map.size();
    let dense = DenseOccupancy::new(0.05, w, h, |c| map.blocks_ray(c));
    group.bench_function("basement_grid_25m_dense_padded", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for &(x, y, a) in &queries {
                sum += dense.cast_ray(x, y, a, 25.0);
            }
            black_box(sum)
        })
    });
    group.bench_function("basement_grid_25m_dense", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for &(x, y, a) in &queries {
                sum += cast_ray(&map, x, y, a, 25.0);
            }
            black_box(sum)
        })
    });

    // The same walls in a tiled log-odds grid, as a particle's map is.
    let pool = TilePool::new(16);
    let mut grid = OccupancyGrid::new(&GridConfig::default());
    let (w, h) = map.size();
    grid.reserve_cells(Cell::new(0, 0), Cell::new(w - 1, h - 1));
    for iy in 0..h {
        for ix in 0..w {
            let c = Cell::new(ix, iy);
            grid.add_log_odds(c, if map.blocks_ray(c) { 3.0 } else { -1.0 }, &pool);
        }
    }
    group.bench_function("basement_grid_4m_tiled", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for &(x, y, a) in &queries {
                sum += cast_ray(&grid, x, y, a, 4.0);
            }
            black_box(sum)
        })
    });
    group.bench_function("basement_grid_25m_tiled", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for &(x, y, a) in &queries {
                sum += cast_ray(&grid, x, y, a, 25.0);
            }
            black_box(sum)
        })
    });
    group.finish();
}

criterion_group!(benches, raycast);
criterion_main!(benches);
