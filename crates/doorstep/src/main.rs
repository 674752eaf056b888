//! `doorstep`: marker-free drone delivery to the front door, the front paved
//! area, the front yard or the back yard, and the simulator that proves it.

use clap::{Parser, Subcommand};

mod cmd;

/// Marker-free drone package delivery, after Kannan & Min, with its own
/// neighborhood simulator.
#[derive(Parser, Debug)]
#[command(name = "doorstep", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Commands,
}

#[derive(Subcommand, Debug)]
enum Commands {
    /// Render a neighborhood: aerial RGB, labels, depth, a top-down map, and the scene JSON.
    Scene(cmd::scene::SceneArgs),
    /// Fly one delivery: descend to the front paved area, the front yard or the back yard.
    Deliver(cmd::deliver::DeliverArgs),
    /// Fly the simulator's drone behind a PX4-like MAVLink endpoint (for `deliver --vehicle mavlink:...`).
    SimVehicle(cmd::sim_vehicle::SimVehicleArgs),
    /// Run a benchmark suite of deliveries and report success rates and times.
    Bench(cmd::bench::BenchArgs),
    /// Render a dataset (`dataset aerial`: labelled aerial images for the segmenter).
    Dataset(cmd::dataset::DatasetArgs),
    /// Train a model (`train segmenter`: the aerial U-Net; `train door-detector`).
    Train(cmd::train::TrainArgs),
    /// Evaluate a model (`eval segmenter`: Table I on held-out test scenes; `eval doors`).
    Eval(cmd::eval::EvalArgs),
    /// Find doors in a photo with the learned detector and draw their boxes.
    DetectDoor(cmd::detect_door::DetectDoorArgs),
    /// Segment an aerial photo with the learned segmenter.
    Segment(cmd::segment::SegmentArgs),
    /// Match a rectified stereo pair (SGM): disparity PFM and PNG, scores against a truth, clouds and voxels.
    Stereo(cmd::stereo::StereoArgs),
    /// Look inside a delivery's MCAP log (`mcap FILE`: its channels; `--picture PNG` draws it).
    Mcap(cmd::mcap::McapArgs),
    /// Look inside an OpenStreetMap extract (`osm list FILE`: the usable houses and what was skipped).
    Osm(cmd::osm::OsmArgs),
}

/// `doorstep ... | head` closes the pipe early; `println!` then panics with
/// "failed printing to stdout: Broken pipe" and a backtrace. Exit the way a
/// program killed by SIGPIPE does (status 141, silently) instead. Rust ignores
/// SIGPIPE and resetting it would need `unsafe`, which this workspace forbids.
fn quiet_on_closed_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let msg = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info);
    }));
}

fn main() {
    quiet_on_closed_pipe();
    let cli = Cli::parse();
    let result = match &cli.command {
        Commands::Scene(a) => cmd::scene::run(a),
        Commands::Deliver(a) => cmd::deliver::run(a),
        Commands::SimVehicle(a) => cmd::sim_vehicle::run(a),
        Commands::Bench(a) => cmd::bench::run(a),
        Commands::Dataset(a) => cmd::dataset::run(a),
        Commands::Train(a) => cmd::train::run(a),
        Commands::Eval(a) => cmd::eval::run(a),
        Commands::DetectDoor(a) => cmd::detect_door::run(a),
        Commands::Segment(a) => cmd::segment::run(a),
        Commands::Stereo(a) => cmd::stereo::run(a),
        Commands::Osm(a) => cmd::osm::run(a),
        Commands::Mcap(a) => cmd::mcap::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
