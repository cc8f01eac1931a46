//! A PNG snapshot of a fixed synthetic scene, rendered headless with wgpu (Mesa llvmpipe or
//! lavapipe on CI). Update with `UPDATE_SNAPSHOTS=1 cargo test -p viewer --test snapshot`.

mod common;

use common::FakeSession;
use egui_kittest::{Harness, SnapshotOptions};

#[test]
fn synthetic_scene_snapshot() {
    let mut h = Harness::builder()
        .with_size([1200.0, 760.0])
        .with_options(SnapshotOptions::new().threshold(1.0).max_failed_pixels(400))
        .wgpu()
        .build_ui_state(|ui, s: &mut FakeSession| s.frame(ui), FakeSession::new());
    h.run();
    h.snapshot("synthetic_scene");
}
