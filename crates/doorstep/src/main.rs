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
    /// Run a benchmark suite of deliveries and report success rates and times.
    Bench(cmd::bench::BenchArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Commands::Scene(a) => cmd::scene::run(a),
        Commands::Deliver(a) => cmd::deliver::run(a),
        Commands::Bench(a) => cmd::bench::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
