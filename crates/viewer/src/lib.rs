//! # viewer (placeholder)
//!
//! Will hold the egui desktop app: it draws a snapshot of a session (world, maps, particles, paths,
//! plots) and hands back the user's input; the session loop stays in the app. Nothing is
//! implemented yet, and `crawler-slam sim` says so and runs headless.
#![deny(missing_docs)]
