//! Times the U-Net forward pass at the sidecar's input size (random weights).
#![allow(clippy::unwrap_used, clippy::expect_used)]
use doorstep_perception::segment::{ModelSpec, Unet, UnetSegmenter, cpu_device};
use std::time::Instant;

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let (size, c, f) = (args[0], args[1], args[2]);
    let spec = ModelSpec::new(size as u32, size as u32, c, f);
    let seg = UnetSegmenter::from_model(Unet::new(spec.shape(), &cpu_device()), spec).unwrap();
    let img = image::RgbImage::from_fn(size as u32, size as u32, |u, v| {
        image::Rgb([(u % 255) as u8, (v % 255) as u8, 100])
    });
    let _ = seg.segment_image(&img).unwrap();
    let n = 10;
    let c0 = cpu_s();
    let t0 = Instant::now();
    for _ in 0..n {
        let _ = seg.segment_image(&img).unwrap();
    }
    println!(
        "size {size} c {c} f {f}: {:.1} ms/frame wall, {:.1} ms/frame cpu",
        t0.elapsed().as_secs_f64() * 1e3 / n as f64,
        (cpu_s() - c0) * 1e3 / n as f64
    );
}

/// User + system CPU time of this process (s), from /proc/self/stat.
fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap();
    let after = &stat[stat.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = after.split_whitespace().collect();
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
}
