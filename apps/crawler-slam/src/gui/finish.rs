//! `--quit-after-steps N` and `--screenshot PATH`: once the driver says the run is done, let the
//! layout settle for a few frames, take the window's picture, save it as PNG and close.

use anyhow::{Context, Result, anyhow};
use eframe::egui;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// Frames drawn after the last step before the screenshot is taken (lets the layout settle).
const SETTLE_FRAMES: u32 = 3;

/// How and when a viewer run ends on its own (it never does without either option).
pub struct Finish {
    /// Close after this many steps.
    pub quit_after_steps: Option<usize>,
    /// Save the window here before closing.
    pub screenshot: Option<PathBuf>,
    shot: Arc<Mutex<Option<Arc<egui::ColorImage>>>>,
    shot_requested: bool,
    frames_since_done: u32,
    closing: bool,
}

impl Finish {
    /// Ends after `quit_after_steps` steps, taking `screenshot` first, if given.
    pub fn new(screenshot: Option<PathBuf>, quit_after_steps: Option<usize>) -> Self {
        Self {
            quit_after_steps,
            screenshot,
            shot: Arc::new(Mutex::new(None)),
            shot_requested: false,
            frames_since_done: 0,
            closing: false,
        }
    }

    /// Whether the run is still short of `--quit-after-steps` (the driver then steps as fast as it
    /// can).
    pub fn racing(&self, steps: usize) -> bool {
        self.quit_after_steps.is_some_and(|n| steps < n)
    }

    /// Whether `--quit-after-steps` is reached.
    pub fn steps_reached(&self, steps: usize) -> bool {
        self.quit_after_steps.is_some_and(|n| steps >= n)
    }

    /// Called once a frame with whether the driver is done (`steps` is for the message). Once it
    /// is: settle, request the screenshot, save it when it arrives, close.
    pub fn poll(&mut self, ctx: &egui::Context, done: bool, steps: usize) -> Result<()> {
        if self.closing || !done {
            return Ok(());
        }
        self.frames_since_done += 1;
        ctx.request_repaint();
        let Some(path) = self.screenshot.clone() else {
            self.closing = true;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return Ok(());
        };
        if self.frames_since_done < SETTLE_FRAMES {
            return Ok(());
        }
        if !self.shot_requested {
            self.shot_requested = true;
            let slot = self.shot.clone();
            ctx.request_screenshot(move |image| {
                if let Ok(mut s) = slot.lock() {
                    *s = Some(image);
                }
            });
            return Ok(());
        }
        let image = self.shot.lock().map_err(|_| anyhow!("screenshot slot poisoned"))?.take();
        if let Some(image) = image {
            let [w, h] = image.size;
            image::save_buffer(&path, image.as_raw(), w as u32, h as u32, image::ExtendedColorType::Rgba8)
                .with_context(|| format!("writing the screenshot {}", path.display()))?;
            eprintln!("wrote {} ({w} x {h}) after {steps} steps", path.display());
            self.closing = true;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        Ok(())
    }
}
