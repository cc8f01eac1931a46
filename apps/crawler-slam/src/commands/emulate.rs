//! `crawler-slam emulate`: behaves like the crawler's firmware over TCP or a pseudo-terminal,
//! backed by the simulator (drift, sonar noise and all), for tests and demos.

use anyhow::{Context, Result, bail};
use crawler_io::{Emulator, serve_pty, serve_tcp};
use sim::{SimCrawler, World, default_world};
use slam_core::Pose2;
use std::io::Write;
use std::net::TcpListener;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::cli::EmulateArgs;
use crate::emulated_sim::EmulatedSim;
use crate::run_config::RunConfig;

/// The firmware name the emulator gives in its handshake.
const FIRMWARE: &str = "crawler-slam-emulator";

/// Runs the subcommand until Ctrl-C (or SIGTERM).
pub fn run(args: EmulateArgs) -> Result<()> {
    let config = match &args.config {
        Some(path) => RunConfig::load(path)?,
        None => RunConfig::default(),
    };
    let world = match &args.world {
        Some(path) => World::load(path).with_context(|| format!("loading world {}", path.display()))?,
        None => default_world(),
    };
    let geometry = world.crawler.clone().unwrap_or_default();
    let start = world.start_pose(args.start.map(|(x, y, yaw)| Pose2::new(x, y, yaw.to_radians())), geometry.radius_m);
    if world.disk_collides(start.x_m, start.y_m, geometry.radius_m) {
        bail!("start pose ({:.3}, {:.3}) is inside an obstacle", start.x_m, start.y_m);
    }
    let crawler = SimCrawler::new(world, geometry, start, config.crawler, args.seed);
    let mut emulator = Emulator::new(EmulatedSim(crawler), FIRMWARE);
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst)).context("installing the Ctrl-C handler")?;
    let mut stdout = std::io::stdout();
    match (&args.listen, args.pty) {
        (Some(addr), false) => {
            let listener = TcpListener::bind(addr).with_context(|| format!("listening on {addr}"))?;
            writeln!(stdout, "listening on {}", listener.local_addr()?)?;
            stdout.flush()?;
            serve_tcp(&listener, &mut emulator, &stop).context("serving the protocol")?;
        }
        (None, true) => {
            let (path, handle) = serve_pty(emulator, stop.clone()).context("opening a pseudo-terminal")?;
            writeln!(stdout, "{}", path.display())?;
            stdout.flush()?;
            handle.join().map_err(|_| anyhow::anyhow!("the pseudo-terminal server panicked"))??;
        }
        _ => bail!("give exactly one of --listen ADDR and --pty"),
    }
    eprintln!("emulator stopped");
    Ok(())
}
