//! Clicks and keys on the viewer produce the right events, and a fake session applying them
//! changes state as the real one would.

mod common;

use common::{FakeSession, forward};
use egui::{Event, Key, Modifiers, PointerButton, Pos2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use viewer::{ReplayInfo, TrajectoryChoice, UserEvent};

fn harness() -> Harness<'static, FakeSession> {
    Harness::builder()
        .with_size([1400.0, 900.0])
        .build_ui_state(|ui, s: &mut FakeSession| s.frame(ui), FakeSession::new())
}

fn sign(v: f64) -> f64 {
    if v.abs() < 1e-12 { 0.0 } else { v.signum() }
}

fn click_at(h: &mut Harness<'_, FakeSession>, pos: Pos2) {
    h.event(Event::PointerMoved(pos));
    h.event(Event::PointerButton { pos, button: PointerButton::Primary, pressed: true, modifiers: Modifiers::NONE });
    h.step();
    h.event(Event::PointerButton { pos, button: PointerButton::Primary, pressed: false, modifiers: Modifiers::NONE });
    h.run();
}

#[test]
fn pause_run_and_step() {
    let mut h = harness();
    h.run();
    assert!(h.state().snapshot.running);
    h.get_by_label("Pause").click();
    h.run();
    assert!(!h.state().snapshot.running);
    assert_eq!(h.state().log, vec![UserEvent::Pause]);
    // Paused, the button reads Run.
    assert!(h.query_by_label("Pause").is_none());
    h.get_by_label("Run").click();
    h.run();
    assert!(h.state().snapshot.running);
    let before = h.state().snapshot.step;
    for _ in 0..3 {
        h.get_by_label("Step").click();
        h.run();
    }
    assert_eq!(h.state().snapshot.step, before + 3);
    assert_eq!(h.state().log.iter().filter(|e| **e == UserEvent::Step).count(), 3);
}

#[test]
fn teleop_buttons_with_and_without_measurement() {
    let mut h = harness();
    h.run();
    let start = h.state().snapshot.true_pose.unwrap();
    let step0 = h.state().snapshot.step;
    h.get_by_label("Forward").click();
    h.run();
    let cmd = forward(&h.state().viewer);
    assert_eq!(h.state().log.last(), Some(&UserEvent::Teleop { command: cmd, measure: true }));
    let moved = h.state().snapshot.true_pose.unwrap();
    assert!((moved.distance_m(&start) - 0.05).abs() < 1e-9);
    assert_eq!(h.state().snapshot.step, step0 + 1);
    assert!(!h.state().snapshot.running, "teleoperation pauses the run");

    // Untick "measure": the move happens, no step is taken.
    h.get_by_label("measure").click();
    h.run();
    assert!(!h.state().viewer.teleop_measure);
    h.get_by_label("Rotate left").click();
    h.run();
    match h.state().log.last() {
        Some(UserEvent::Teleop { command, measure: false }) => assert!(command.dyaw_rad > 0.0 && command.dx_m == 0.0),
        other => panic!("expected an unmeasured rotation, got {other:?}"),
    }
    assert!(h.state().snapshot.true_pose.unwrap().yaw_rad > moved.yaw_rad);
    assert_eq!(h.state().snapshot.step, step0 + 1);

    for (label, dx, dy) in [("Back", -1.0, 0.0), ("Left", 0.0, 1.0), ("Right", 0.0, -1.0)] {
        h.get_by_label(label).click();
        h.run();
        match h.state().log.last() {
            Some(UserEvent::Teleop { command, .. }) => {
                assert_eq!((sign(command.dx_m), sign(command.dy_m)), (dx, dy), "{label}")
            }
            other => panic!("{label}: {other:?}"),
        }
    }
    h.get_by_label("Rotate right").click();
    h.run();
    assert!(matches!(h.state().log.last(), Some(UserEvent::Teleop { command, .. }) if command.dyaw_rad < 0.0));
}

#[test]
fn keyboard_teleop() {
    let mut h = harness();
    h.run();
    let expected = [
        (Key::W, (1.0, 0.0, 0.0)),
        (Key::ArrowUp, (1.0, 0.0, 0.0)),
        (Key::S, (-1.0, 0.0, 0.0)),
        (Key::A, (0.0, 1.0, 0.0)),
        (Key::ArrowRight, (0.0, -1.0, 0.0)),
        (Key::Q, (0.0, 0.0, 1.0)),
        (Key::E, (0.0, 0.0, -1.0)),
    ];
    for (key, (sx, sy, syaw)) in expected {
        let n = h.state().log.len();
        h.key_press(key);
        h.run();
        let log = &h.state().log;
        assert_eq!(log.len(), n + 1, "{key:?}: {log:?}");
        let Some(UserEvent::Teleop { command, measure: true }) = log.last() else { panic!("{key:?}: {log:?}") };
        assert_eq!((sign(command.dx_m), sign(command.dy_m), sign(command.dyaw_rad)), (sx, sy, syaw), "{key:?}");
    }
}

#[test]
fn filter_selector_switches_the_map() {
    let mut h = harness();
    h.run();
    assert_eq!(h.state().viewer.selected_filter, 0);
    h.get_by_role_and_label(egui::accesskit::Role::ComboBox, "Filter").click();
    h.run();
    h.get_by_role_and_label(egui::accesskit::Role::Button, "beam:100").click();
    h.run();
    assert_eq!(h.state().viewer.selected_filter, 1);
    assert_eq!(h.state().log, vec![UserEvent::SelectFilter(1)]);
    assert!(h.query_by_label_contains("Map: beam:100").is_some());
}

#[test]
fn trajectory_exploration_and_doors() {
    let mut h = harness();
    h.run();
    h.get_by_label("Run trajectory").click();
    h.run();
    assert_eq!(h.state().log.last(), Some(&UserEvent::RunTrajectory(TrajectoryChoice::Default)));
    h.get_by_label("Explore").click();
    h.run();
    assert!(h.state().snapshot.exploration.active);
    h.get_by_label("Stop exploring").click();
    h.run();
    assert!(!h.state().snapshot.exploration.active);
    h.get_by_label("Open door d1").click();
    h.run();
    assert!(h.state().snapshot.world.doors[0].open);
    assert!(h.query_by_label("Close door d1").is_some());
}

#[test]
fn exploration_button_disabled_when_unavailable() {
    let mut s = FakeSession::new();
    s.snapshot.exploration.available = false;
    let mut h = Harness::builder().with_size([1400.0, 900.0]).build_ui_state(|ui, s: &mut FakeSession| s.frame(ui), s);
    h.run();
    h.get_by_label("Explore").click();
    h.run();
    assert!(h.state().log.is_empty(), "{:?}", h.state().log);
}

#[test]
fn click_on_the_map_sends_the_crawler_there() {
    let mut h = harness();
    h.run();
    let rect = h.state().viewer.map_rect.expect("map panel drawn");
    let target = h.state().viewer.map_view.to_screen(rect, 1.0, 1.5);
    click_at(&mut h, target);
    match h.state().log.last() {
        Some(UserEvent::GoTo { x_m, y_m }) => {
            assert!((x_m - 1.0).abs() < 0.05 && (y_m - 1.5).abs() < 0.05, "{x_m} {y_m}")
        }
        other => panic!("expected GoTo, got {other:?}"),
    }
}

#[test]
fn drag_an_obstacle_and_click_a_door_in_the_world() {
    let mut h = harness();
    h.run();
    let rect = h.state().viewer.world_rect.expect("world panel drawn");
    let view = h.state().viewer.world_view;
    let from = view.to_screen(rect, 3.2, 2.4);
    let to = view.to_screen(rect, 1.0, 2.0);
    h.event(Event::PointerMoved(from));
    h.event(Event::PointerButton {
        pos: from,
        button: PointerButton::Primary,
        pressed: true,
        modifiers: Modifiers::NONE,
    });
    h.step();
    for k in 1..=10 {
        let t = k as f32 / 10.0;
        h.event(Event::PointerMoved(from + (to - from) * t));
        h.step();
    }
    h.event(Event::PointerButton {
        pos: to,
        button: PointerButton::Primary,
        pressed: false,
        modifiers: Modifiers::NONE,
    });
    h.run();
    match h.state().log.last() {
        Some(UserEvent::MoveObstacle { id, x_m, y_m }) => {
            assert_eq!(id, "box");
            assert!((x_m - 1.0).abs() < 0.05 && (y_m - 2.0).abs() < 0.05, "{x_m} {y_m}");
        }
        other => panic!("expected MoveObstacle, got {other:?}"),
    }
    assert_eq!(h.state().snapshot.world.obstacles[0].shape.center_m().map(|v| (v * 10.0).round()), [10.0, 20.0]);
    // The view did not pan while the obstacle was dragged.
    assert_eq!(h.state().viewer.world_view.center_m, view.center_m);

    let door = view.to_screen(rect, 2.025, 1.5);
    click_at(&mut h, door);
    assert_eq!(h.state().log.last(), Some(&UserEvent::ToggleDoor("d1".into())));
    assert!(h.state().snapshot.world.doors[0].open);
}

#[test]
fn replay_timeline_seeks() {
    let mut s = FakeSession::new();
    s.snapshot.replay = Some(ReplayInfo { length: 500 });
    let mut h = Harness::builder().with_size([1400.0, 900.0]).build_ui_state(|ui, s: &mut FakeSession| s.frame(ui), s);
    h.run();
    assert!(h.query_by_label("Timeline:").is_some());
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "step").set_value_accesskit(40.0);
    h.run();
    assert_eq!(h.state().log.last(), Some(&UserEvent::Seek(40)));
    assert_eq!(h.state().snapshot.step, 40);
}

#[test]
fn speed_slider_reports_the_speed() {
    let mut h = harness();
    h.run();
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "steps/s").set_value_accesskit(120.0);
    h.run();
    assert!(
        matches!(h.state().log.last(), Some(UserEvent::SetSpeed(v)) if (*v - 120.0).abs() < 1.0),
        "{:?}",
        h.state().log
    );
}

/// A replay offers nothing that drives the crawler or edits the world: no teleoperation buttons
/// or keys, trajectories, exploration or door buttons, and clicks on the map, on a door or drags
/// of an obstacle produce no event. Run, pause, step and the timeline still work.
#[test]
fn a_replay_offers_no_driving_or_world_edits() {
    let mut s = FakeSession::new();
    s.snapshot.replay = Some(ReplayInfo { length: 500 });
    let mut h = Harness::builder().with_size([1400.0, 900.0]).build_ui_state(|ui, s: &mut FakeSession| s.frame(ui), s);
    h.run();
    for label in ["Forward", "Back", "Rotate left", "measure", "Run trajectory", "Run file", "Explore", "Open door d1"]
    {
        assert!(h.query_by_label(label).is_none(), "{label} is offered in a replay");
    }
    for key in [Key::W, Key::ArrowUp, Key::Q, Key::E] {
        h.key_press(key);
        h.run();
    }
    let rect = h.state().viewer.map_rect.expect("map panel drawn");
    let target = h.state().viewer.map_view.to_screen(rect, 1.0, 1.5);
    click_at(&mut h, target);
    let rect = h.state().viewer.world_rect.expect("world panel drawn");
    let view = h.state().viewer.world_view;
    click_at(&mut h, view.to_screen(rect, 2.025, 1.5));
    let (from, to) = (view.to_screen(rect, 3.2, 2.4), view.to_screen(rect, 1.0, 2.0));
    h.event(Event::PointerMoved(from));
    h.event(Event::PointerButton {
        pos: from,
        button: PointerButton::Primary,
        pressed: true,
        modifiers: Modifiers::NONE,
    });
    h.step();
    for k in 1..=5 {
        h.event(Event::PointerMoved(from + (to - from) * (k as f32 / 5.0)));
        h.step();
    }
    h.event(Event::PointerButton {
        pos: to,
        button: PointerButton::Primary,
        pressed: false,
        modifiers: Modifiers::NONE,
    });
    h.run();
    assert!(h.state().log.is_empty(), "{:?}", h.state().log);
    assert!(h.state().viewer.drag.is_none());

    h.get_by_label("Pause").click();
    h.run();
    h.get_by_label("Step").click();
    h.run();
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "step").set_value_accesskit(7.0);
    h.run();
    assert_eq!(h.state().log, vec![UserEvent::Pause, UserEvent::Step, UserEvent::Seek(7)]);
}
