//! `doorstep mcap`: look inside a delivery's MCAP log (what `deliver`
//! writes as `delivery.mcap`): its channels and message counts, and with
//! `--picture` a picture drawn from the file alone.

use anyhow::{Context, Result};
use clap::Args;
use doorstep::mcap_log::read;
use doorstep::pictures::save_png;
use std::path::PathBuf;

/// Arguments of `doorstep mcap`.
#[derive(Args, Debug)]
pub struct McapArgs {
    /// The log (e.g. out/deliver/delivery.mcap).
    pub file: PathBuf,
    /// Also draw the log as a PNG here: the first segmentation, the flown
    /// and planned paths over the voxel map from above, the phases in time.
    #[arg(long, value_name = "PNG")]
    pub picture: Option<PathBuf>,
}

/// Runs `doorstep mcap`.
pub fn run(args: &McapArgs) -> Result<()> {
    let bytes = std::fs::read(&args.file).with_context(|| {
        format!(
            "could not read {} (write one with `doorstep deliver --out DIR`)",
            args.file.display()
        )
    })?;
    let channels =
        read::channels(&bytes).with_context(|| format!("reading {}", args.file.display()))?;
    println!(
        "{}: {} channels, {:.1} MB",
        args.file.display(),
        channels.len(),
        bytes.len() as f64 / 1e6
    );
    for c in &channels {
        println!(
            "  {:<26} {:<28} {:>6} messages  {:>6.1}-{:.1} s",
            c.topic, c.schema, c.messages, c.span_s.0, c.span_s.1
        );
    }
    if let Some(p) = &args.picture {
        let img =
            read::picture(&bytes).with_context(|| format!("drawing {}", args.file.display()))?;
        if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("could not create {}", dir.display()))?;
        }
        save_png(&img, p)?;
        println!("  wrote {}", p.display());
    }
    Ok(())
}
