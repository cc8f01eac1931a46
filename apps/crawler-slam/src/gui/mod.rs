//! The desktop viewer's session drivers: a session stepped inside the eframe frame loop and drawn
//! through the `viewer` crate, which hands back the user's events.
//!
//! - [`sim`]: the simulated crawler, driven by a trajectory, the explorer, a goal or teleoperation,
//!   with doors and obstacles to edit (`crawler-slam sim`);
//! - [`replay`]: a recording replayed with its filters rerun, with a timeline to scrub
//!   (`crawler-slam replay`).
//!
//! Both share the window ([`run_window`]), the pacing of steps per frame ([`pacing`]), the
//! `--screenshot`/`--quit-after-steps` ending ([`finish`]) and the parts of the snapshot built from a
//! world or a session ([`scene`]).

pub mod finish;
pub mod pacing;
pub mod replay;
pub mod scene;
pub mod sim;

use anyhow::{Context, Result, anyhow};
use eframe::egui;
use std::cell::RefCell;
use std::rc::Rc;

/// The window's size, points.
pub const WINDOW_SIZE: [f32; 2] = [1400.0, 900.0];

/// Whether a run should open the viewer: not with `--headless`, and only when a display is there
/// (`DISPLAY` or `WAYLAND_DISPLAY` set); without one it says so in one line and runs headless.
pub fn windowed(headless: bool) -> bool {
    let display = ["DISPLAY", "WAYLAND_DISPLAY"].iter().any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()));
    if !headless && !display {
        eprintln!("note: no display found; running headless");
    }
    !headless && display
}

/// One frame of a session driver: step, draw, apply the user's events.
pub trait FrameDriver {
    /// Runs one frame into the window's root `ui`; an error closes the window and is returned by
    /// [`run_window`].
    fn frame(&mut self, ui: &mut egui::Ui) -> Result<()>;

    /// Called once when the window closes (after an error too): finish what must not be lost, such
    /// as a recording. An error here is returned by [`run_window`] unless a frame failed first.
    fn finish(&mut self) -> Result<()> {
        Ok(())
    }
}

/// The eframe app around a driver: the first error closes the window.
struct Window<D> {
    driver: D,
    failure: Rc<RefCell<Option<anyhow::Error>>>,
}

impl<D: FrameDriver> eframe::App for Window<D> {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        if self.failure.borrow().is_some() {
            return;
        }
        if let Err(e) = self.driver.frame(ui) {
            *self.failure.borrow_mut() = Some(e);
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    fn on_exit(&mut self) {
        if let Err(e) = self.driver.finish() {
            self.failure.borrow_mut().get_or_insert(e);
        }
    }
}

/// Opens the window on `driver` and runs until it is closed; returns the driver's error, if any.
pub fn run_window<D: FrameDriver + 'static>(title: &str, driver: D) -> Result<()> {
    // The window's thread (eframe needs the main thread) joins a rayon pool as one of its workers,
    // so the filters' parallel steps start from a worker, as they do inside `ThreadPool::install`
    // in headless runs: no detour through the global pool's injector, which allocates.
    let _pool =
        rayon::ThreadPoolBuilder::new().use_current_thread().build().context("starting the viewer's thread pool")?;
    let failure = Rc::new(RefCell::new(None));
    let window = Window { driver, failure: failure.clone() };
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size(WINDOW_SIZE).with_title(title),
        ..Default::default()
    };
    eframe::run_native("crawler-slam", options, Box::new(move |_cc| Ok(Box::new(window))))
        .map_err(|e| anyhow!("the viewer window failed: {e}"))?;
    match failure.borrow_mut().take() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}
