//! The whole window: control bar on top, plots at the bottom, world and map side by side.

use crate::event::{TrajectoryChoice, UserEvent};
use crate::scene::{map_panel, world_panel};
use crate::snapshot::Snapshot;
use crate::state::ViewerState;
use egui::{Color32, Key, Ui};
use egui_plot::{Legend, Line, Plot, PlotPoints};
use slam_core::MotionCommand;
use std::path::PathBuf;

/// Colours of the filters in the plots, in order (repeating).
pub const FILTER_COLORS: [Color32; 6] = [
    Color32::from_rgb(30, 90, 230),
    Color32::from_rgb(240, 130, 0),
    Color32::from_rgb(20, 160, 60),
    Color32::from_rgb(160, 40, 200),
    Color32::from_rgb(150, 90, 40),
    Color32::from_rgb(0, 170, 180),
];

/// Default height of the plot panel, points.
const PLOT_PANEL_HEIGHT: f32 = 190.0;

/// Draws the viewer into `ui` (usually the root `Ui` of the frame) and returns what the user asked
/// for during this frame, in order. `state` keeps pan, zoom and selection between frames.
///
/// The layout follows the seed's GUI (report figure 14): the true world on the left, the selected
/// filter's estimated map on the right, a control bar above and live plots below.
pub fn ui(ui: &mut Ui, snapshot: &Snapshot, state: &mut ViewerState) -> Vec<UserEvent> {
    let mut events = Vec::new();
    if !snapshot.filters.is_empty() && state.selected_filter >= snapshot.filters.len() {
        state.selected_filter = snapshot.filters.len() - 1;
    }
    egui::Panel::top("viewer-controls").show(ui, |ui| controls(ui, snapshot, state, &mut events));
    egui::Panel::bottom("viewer-plots")
        .resizable(true)
        .default_size(PLOT_PANEL_HEIGHT)
        .show(ui, |ui| plots(ui, snapshot));
    egui::CentralPanel::default().show(ui, |ui| {
        ui.columns(2, |cols| {
            world_panel(&mut cols[0], snapshot, state, &mut events);
            map_panel(&mut cols[1], snapshot, state, &mut events);
        });
    });
    if !snapshot.is_replay() {
        keyboard(ui, state, &mut events);
    }
    events
}

/// The teleoperation moves: (button label, keys, command).
fn teleop_moves(state: &ViewerState) -> [(&'static str, [Key; 2], MotionCommand); 6] {
    let (d, a) = (state.teleop_step_m, state.teleop_turn_rad);
    [
        ("Forward", [Key::W, Key::ArrowUp], MotionCommand::new(d, 0.0, 0.0)),
        ("Back", [Key::S, Key::ArrowDown], MotionCommand::new(-d, 0.0, 0.0)),
        ("Left", [Key::A, Key::ArrowLeft], MotionCommand::new(0.0, d, 0.0)),
        ("Right", [Key::D, Key::ArrowRight], MotionCommand::new(0.0, -d, 0.0)),
        ("Rotate left", [Key::Q, Key::Q], MotionCommand::new(0.0, 0.0, a)),
        ("Rotate right", [Key::E, Key::E], MotionCommand::new(0.0, 0.0, -a)),
    ]
}

fn keyboard(ui: &Ui, state: &ViewerState, events: &mut Vec<UserEvent>) {
    if ui.ctx().egui_wants_keyboard_input() {
        return;
    }
    for (_, keys, command) in teleop_moves(state) {
        let pressed = ui.input(|i| i.key_pressed(keys[0]) || (keys[1] != keys[0] && i.key_pressed(keys[1])));
        if pressed {
            events.push(UserEvent::Teleop { command, measure: state.teleop_measure });
        }
    }
}

fn controls(ui: &mut Ui, snapshot: &Snapshot, state: &mut ViewerState, events: &mut Vec<UserEvent>) {
    ui.add_space(2.0);
    ui.horizontal_wrapped(|ui| {
        if snapshot.running {
            if ui.button("Pause").clicked() {
                events.push(UserEvent::Pause);
            }
        } else if ui.button("Run").clicked() {
            events.push(UserEvent::Run);
        }
        if ui.button("Step").clicked() {
            events.push(UserEvent::Step);
        }
        let speed = egui::Slider::new(&mut state.speed_steps_per_s, 1.0..=1000.0).logarithmic(true).text("steps/s");
        if ui.add(speed).changed() {
            events.push(UserEvent::SetSpeed(state.speed_steps_per_s));
        }
        ui.separator();
        let run_state = if snapshot.running { "running" } else { "paused" };
        ui.label(format!("step {}  ·  {}  ·  {run_state}", snapshot.step, snapshot.mode));
        if !snapshot.status.is_empty() {
            ui.separator();
            ui.label(egui::RichText::new(&snapshot.status).italics());
        }
    });
    if !snapshot.is_replay() {
        drive_controls(ui, snapshot, state, events);
    }
    ui.horizontal_wrapped(|ui| {
        let names: Vec<&str> = snapshot.filters.iter().map(|f| f.name.as_str()).collect();
        let current = names.get(state.selected_filter).copied().unwrap_or("none");
        egui::ComboBox::from_label("Filter").selected_text(current).show_ui(ui, |ui| {
            for (i, name) in names.iter().enumerate() {
                if ui.selectable_label(i == state.selected_filter, *name).clicked() && i != state.selected_filter {
                    state.selected_filter = i;
                    events.push(UserEvent::SelectFilter(i));
                }
            }
        });
        if let Some(f) = snapshot.filters.get(state.selected_filter) {
            let e = f.estimate;
            ui.label(format!(
                "estimate ({:.2}, {:.2}) m, {:.1}°  ·  N_eff {:.0}/{}",
                e.x_m,
                e.y_m,
                e.yaw_rad.to_degrees(),
                f.n_eff.last().copied().unwrap_or(f.particle_count as f64),
                f.particle_count
            ));
        }
        let editable = !snapshot.is_replay();
        if editable && (!snapshot.world.doors.is_empty() || !snapshot.world.obstacles.is_empty()) {
            ui.separator();
            ui.label("World:");
            for door in &snapshot.world.doors {
                let label =
                    if door.open { format!("Close door {}", door.id) } else { format!("Open door {}", door.id) };
                if ui.button(label).clicked() {
                    events.push(UserEvent::ToggleDoor(door.id.clone()));
                }
            }
            if !snapshot.world.obstacles.is_empty() {
                ui.label(egui::RichText::new("drag an obstacle to move it").weak());
            }
        }
        let go_to = if editable { "· click the map to go there " } else { "" };
        ui.label(egui::RichText::new(format!("{go_to}· drag to pan, scroll to zoom, double-click to fit")).weak());
    });
    if let Some(replay) = snapshot.replay {
        ui.horizontal(|ui| {
            ui.label("Timeline:");
            let slider = egui::Slider::new(&mut state.seek_step, 0..=replay.length).text("step");
            let response = ui.add(slider);
            if response.changed() {
                events.push(UserEvent::Seek(state.seek_step));
            } else if !response.dragged() {
                state.seek_step = snapshot.step.min(replay.length);
            }
        });
    }
    ui.add_space(2.0);
}

/// The row that drives the crawler: teleoperation, trajectories, exploration (not in a replay).
fn drive_controls(ui: &mut Ui, snapshot: &Snapshot, state: &mut ViewerState, events: &mut Vec<UserEvent>) {
    ui.horizontal_wrapped(|ui| {
        ui.label("Teleop:");
        for (label, _, command) in teleop_moves(state) {
            if ui.button(label).clicked() {
                events.push(UserEvent::Teleop { command, measure: state.teleop_measure });
            }
        }
        ui.checkbox(&mut state.teleop_measure, "measure");
        ui.label(egui::RichText::new("keys: W A S D or arrows, Q E rotate").weak());
        ui.separator();
        if ui.button("Run trajectory").clicked() {
            events.push(UserEvent::RunTrajectory(TrajectoryChoice::Default));
        }
        ui.add(
            egui::TextEdit::singleline(&mut state.trajectory_path).hint_text("trajectory file").desired_width(140.0),
        );
        let has_path = !state.trajectory_path.trim().is_empty();
        if ui.add_enabled(has_path, egui::Button::new("Run file")).clicked() {
            events.push(UserEvent::RunTrajectory(TrajectoryChoice::File(PathBuf::from(state.trajectory_path.trim()))));
        }
        ui.separator();
        let ex = &snapshot.exploration;
        if ex.active {
            if ui.button("Stop exploring").clicked() {
                events.push(UserEvent::StopExploration);
            }
        } else {
            let button = ui.add_enabled(ex.available, egui::Button::new("Explore"));
            let button = if ex.available { button } else { button.on_disabled_hover_text("not available here") };
            if button.clicked() {
                events.push(UserEvent::StartExploration);
            }
        }
    });
}

fn series(values: &[f64], scale: f64) -> PlotPoints<'static> {
    values.iter().enumerate().map(|(i, v)| [(i + 1) as f64, v * scale]).collect()
}

fn plots(ui: &mut Ui, snapshot: &Snapshot) {
    let same_size = snapshot.filters.windows(2).all(|w| w[0].particle_count == w[1].particle_count);
    let neff_title = if same_size { "N_eff" } else { "N_eff / N" };
    ui.columns(4, |cols| {
        type Pick = fn(&crate::snapshot::FilterView) -> (&[f64], f64);
        let charts: [(&str, &str, Pick); 4] = [
            ("position error", "m", |f| (f.position_error_m.as_slice(), 1.0)),
            ("heading error", "deg", |f| (f.heading_error_rad.as_slice(), 180.0 / std::f64::consts::PI)),
            ("cumulative error", "m", |f| (f.cumulative_error_m.as_slice(), 1.0)),
            (neff_title, "", |f| (f.n_eff.as_slice(), 1.0)),
        ];
        for (col, (title, unit, pick)) in cols.iter_mut().zip(charts) {
            col.label(egui::RichText::new(title).strong());
            let neff = title.starts_with("N_eff");
            let height = col.available_height().max(40.0);
            Plot::new(("viewer-plot", title))
                .legend(Legend::default())
                .height(height)
                .x_axis_label("step")
                .y_axis_label(unit)
                .include_y(0.0)
                .show(col, |p| {
                    for (i, f) in snapshot.filters.iter().enumerate() {
                        let (values, mut scale) = pick(f);
                        if neff && !same_size && f.particle_count > 0 {
                            scale = 1.0 / f.particle_count as f64;
                        }
                        let color = FILTER_COLORS[i % FILTER_COLORS.len()];
                        p.line(Line::new(f.name.clone(), series(values, scale)).color(color));
                    }
                });
        }
    });
}
