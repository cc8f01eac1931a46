//! Proves that a steady-state filter step makes no heap allocation, by counting every allocation
//! of the process through a global allocator.
//!
//! "Steady state" means: the maps no longer grow (the robot walks a closed room) and the tile pool
//! holds enough spare tiles for copy-on-write. The pool fills by itself from the tiles resampling
//! frees; to reach that state in a bounded test, the warm-up ends with `reserve_tiles` of one map's
//! worth of tiles per particle (the most that sharing can ever need). The
//! filter is driven from inside a rayon pool, as the session loop does: a parallel call made from
//! outside any pool goes through rayon's global injector, which allocates a block every 63 calls.

mod common;

use slam_core::{CrawlerGeometry, FilterConfig, ImuReading, ParticleFilter, Pose2, SensorModelKind};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct CountingAllocator;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

#[allow(unsafe_code)]
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);

        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn allocations_in_steady_state(model: SensorModelKind) -> (usize, usize) {
    let room = common::Room::new(2.0, 1.5);
    let geometry = CrawlerGeometry::default();
    let config = FilterConfig { particles: 64, model, ..FilterConfig::default() };
    let start = Pose2::new(-0.5, -0.5, 0.0);
    let mut filter = ParticleFilter::new(config, geometry.clone(), start, 3).unwrap();
    let mut truth = start;
    let mut sonar = Vec::with_capacity(8);
    let imu = [ImuReading::AbsoluteYaw { yaw_rad: 0.0 }];
    common::read(&room, &truth, &geometry, &mut sonar);
    filter.integrate_first_scan(&imu, &sonar);
    let mut resampled = 0;
    let mut counted = 0;
    // Warm up: the maps grow to cover the room; at step 300 the pool is topped up. Count from 400.
    for step in 0..600 {
        let cmd = common::command(step);
        truth = cmd.apply(&truth);
        common::read(&room, &truth, &geometry, &mut sonar);
        let imu = [ImuReading::AbsoluteYaw { yaw_rad: truth.yaw_rad }];
        if step == 300 {
            let (_, held) = filter.tile_sharing();
            filter.reserve_tiles(held);
        }
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        let summary = filter.step(&cmd, &imu, &sonar);
        let made = ALLOCATIONS.load(Ordering::SeqCst) - before;
        if step >= 400 {
            counted += made;
            resampled += usize::from(summary.resampled);
        }
    }
    (counted, resampled)
}

#[test]
fn steady_state_step_does_not_allocate() {
    // Run the pool first so that rayon's one-time thread start-up is not counted.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    for model in [SensorModelKind::LikelihoodField, SensorModelKind::Beam] {
        let (allocations, resampled) = pool.install(|| allocations_in_steady_state(model));
        assert!(resampled > 0, "{model:?}: the counted steps must include resampling");
        assert_eq!(allocations, 0, "{model:?}: {allocations} allocations in 200 steady-state steps");
    }
}
