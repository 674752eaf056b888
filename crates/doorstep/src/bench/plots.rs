//! The pictures of a run (PNG, with plotters as `perception::plots` draws
//! its curves):
//!
//! * `house-times-TARGET.png`, one per target: the time each method took at
//!   each house, as the paper's Fig. 7 draws it. A bar is a method's mean
//!   time at the house, a dot each flight (filled: delivered; a cross:
//!   failed), the 180 s cap a red line; houses in the suite's order.
//! * `success-rates.png`: the success rate of each method on each target.
//!
//! Each method keeps its colour in every picture.

use super::RunMeta;
use crate::episode::{EpisodeResult, Method};
use anyhow::{Result, anyhow};
use doorstep_core::DeliveryTarget;
use doorstep_sim::scoring::EPISODE_CAP_S;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Height of every picture (px).
const HEIGHT_PX: u32 = 560;
/// The narrowest and the widest picture (px).
const WIDTH_PX: std::ops::RangeInclusive<u32> = 900..=6000;
/// Room per method bar and around each house's group of bars (px).
const BAR_PX: u32 = 14;
/// Room between two houses' groups (px).
const GROUP_GAP_PX: u32 = 12;
/// Room the time axis and the margins take across (px).
const AXES_PX: u32 = 120;
/// Share of a house's (or target's) slot its bars fill together.
const GROUP_FILL: f64 = 0.8;
/// The time axis' top (s): the cap, and room above it for the legend,
/// which at 200 s hid the crosses of the first houses' failures.
const TIME_AXIS_TOP_S: f64 = 250.0;
/// Room a house's name takes under the axis (px), to thin them out when the
/// houses are many.
const LABEL_PX: u32 = 34;

/// The colour of a method in every picture.
fn method_color(method: Method) -> RGBColor {
    match method {
        Method::Doorstep => RGBColor(31, 119, 180),
        Method::Frontier => RGBColor(255, 127, 14),
        Method::Oracle => RGBColor(44, 160, 44),
    }
}

/// A plotters error as ours, naming the picture.
fn plot_err(path: &Path, e: impl std::fmt::Display) -> anyhow::Error {
    anyhow!(
        "could not draw {}: {e} (plotters needs a sans-serif font: install e.g. fonts-dejavu-core)",
        path.display()
    )
}

/// Draws every picture of a run into `dir`; returns their paths.
pub fn draw_all(dir: &Path, run: &RunMeta, results: &[&EpisodeResult]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for target in &run.targets {
        let flown: Vec<&EpisodeResult> = results
            .iter()
            .copied()
            .filter(|r| r.target == *target)
            .collect();
        if flown.is_empty() {
            continue;
        }
        let path = dir.join(format!("house-times-{}.png", target.name()));
        house_times(&path, *target, &run.methods, &flown)?;
        out.push(path);
    }
    if !results.is_empty() {
        let path = dir.join("success-rates.png");
        success_rates(&path, run, results)?;
        out.push(path);
    }
    Ok(out)
}

/// The methods of `methods` that flew in `results`, in `methods`' order.
fn methods_flown(methods: &[Method], results: &[&EpisodeResult]) -> Vec<Method> {
    methods
        .iter()
        .copied()
        .filter(|m| results.iter().any(|r| r.method == m.cli_name()))
        .collect()
}

/// The house's short name under the axis: `seed-7` is house 7.
fn house_label(scene: &str) -> &str {
    scene.strip_prefix("seed-").unwrap_or(scene)
}

/// The left and right x of bar `j` of `of` in slot `i` (a slot is 1 wide).
fn bar_span(i: usize, j: usize, of: usize) -> (f64, f64) {
    let w = GROUP_FILL / of.max(1) as f64;
    let left = i as f64 + (1.0 - GROUP_FILL) / 2.0 + j as f64 * w;
    (left, left + w)
}

/// Writes `names` under the slots of `chart`'s x axis, every `step`-th.
fn slot_labels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    names: &[&str],
    step: usize,
    path: &Path,
) -> Result<()> {
    let font = ("sans-serif", 14).into_font().color(&BLACK);
    let style = font.pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Center,
        plotters::style::text_anchor::VPos::Top,
    ));
    for (i, name) in names.iter().enumerate().step_by(step.max(1)) {
        let (x, y) = chart.backend_coord(&(i as f64 + 0.5, 0.0));
        root.draw(&Text::new(name.to_string(), (x, y + 6), style.clone()))
            .map_err(|e| plot_err(path, e))?;
    }
    Ok(())
}

/// The paper's Fig. 7 for one target: per house, each method's mean time
/// as a bar and each flight as a dot (a cross when it failed), the cap as a
/// line.
fn house_times(
    path: &Path,
    target: DeliveryTarget,
    methods: &[Method],
    results: &[&EpisodeResult],
) -> Result<()> {
    let methods = methods_flown(methods, results);
    // Houses in the order the run flew them (suite order).
    let mut houses: Vec<&str> = Vec::new();
    for r in results {
        if !houses.contains(&r.scene.as_str()) {
            houses.push(&r.scene);
        }
    }
    let slot_px = methods.len() as u32 * BAR_PX + GROUP_GAP_PX;
    let width = (AXES_PX + houses.len() as u32 * slot_px).clamp(*WIDTH_PX.start(), *WIDTH_PX.end());
    let root = BitMapBackend::new(path, (width, HEIGHT_PX)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("time to delivery per house, {target} (bar: mean; dot: a flight; x: failed)"),
            ("sans-serif", 20),
        )
        .margin(14)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..houses.len().max(1) as f64, 0.0..TIME_AXIS_TOP_S)
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .light_line_style(WHITE)
        .x_labels(0)
        .x_desc("house")
        .y_desc("time (s)")
        .draw()
        .map_err(|e| plot_err(path, e))?;
    for (j, method) in methods.iter().enumerate() {
        let color = method_color(*method);
        let mut bars = Vec::new();
        let mut delivered = Vec::new();
        let mut failed = Vec::new();
        for (i, house) in houses.iter().enumerate() {
            let flights: Vec<&&EpisodeResult> = results
                .iter()
                .filter(|r| r.scene == *house && r.method == method.cli_name())
                .collect();
            if flights.is_empty() {
                continue;
            }
            let mean = flights.iter().map(|r| r.time_s).sum::<f64>() / flights.len() as f64;
            let (x0, x1) = bar_span(i, j, methods.len());
            bars.push(Rectangle::new(
                [(x0, 0.0), (x1, mean)],
                color.mix(0.45).filled(),
            ));
            let mid = (x0 + x1) / 2.0;
            for r in flights {
                if r.success {
                    delivered.push(Circle::new((mid, r.time_s), 3, color.filled()));
                } else {
                    failed.push(Cross::new((mid, r.time_s), 5, BLACK.stroke_width(2)));
                }
            }
        }
        chart
            .draw_series(bars)
            .map_err(|e| plot_err(path, e))?
            .label(method.cli_name())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.filled()));
        chart
            .draw_series(delivered)
            .map_err(|e| plot_err(path, e))?;
        chart.draw_series(failed).map_err(|e| plot_err(path, e))?;
    }
    let cap = RGBColor(214, 39, 40);
    chart
        .draw_series(LineSeries::new(
            [
                (0.0, EPISODE_CAP_S),
                (houses.len().max(1) as f64, EPISODE_CAP_S),
            ],
            cap.stroke_width(2),
        ))
        .map_err(|e| plot_err(path, e))?
        .label(format!("{EPISODE_CAP_S:.0} s cap (no release)"))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], cap.stroke_width(2)));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    let names: Vec<&str> = houses.iter().map(|h| house_label(h)).collect();
    // The slots are narrower than asked for when the width is capped.
    let drawn_slot_px = (width.saturating_sub(AXES_PX) / houses.len().max(1) as u32).max(1);
    let step = LABEL_PX.div_ceil(drawn_slot_px) as usize;
    slot_labels(&root, &chart, &names, step, path)?;
    root.present().map_err(|e| plot_err(path, e))
}

/// Success rate per method (bars) and target (groups), each bar with its
/// count.
fn success_rates(path: &Path, run: &RunMeta, results: &[&EpisodeResult]) -> Result<()> {
    let methods = methods_flown(&run.methods, results);
    let targets: Vec<DeliveryTarget> = run
        .targets
        .iter()
        .copied()
        .filter(|t| results.iter().any(|r| r.target == *t))
        .collect();
    let root = BitMapBackend::new(path, (*WIDTH_PX.start(), HEIGHT_PX)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("success rate per method and target ({})", run.suite),
            ("sans-serif", 20),
        )
        .margin(14)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..targets.len().max(1) as f64, 0.0..110.0)
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .light_line_style(WHITE)
        .x_labels(0)
        .x_desc("target")
        .y_desc("delivered (%)")
        .draw()
        .map_err(|e| plot_err(path, e))?;
    let count_style =
        ("sans-serif", 13)
            .into_font()
            .color(&BLACK)
            .pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Bottom,
            ));
    for (j, method) in methods.iter().enumerate() {
        let color = method_color(*method);
        let mut bars = Vec::new();
        let mut counts = Vec::new();
        for (i, target) in targets.iter().enumerate() {
            let flights: Vec<&&EpisodeResult> = results
                .iter()
                .filter(|r| r.target == *target && r.method == method.cli_name())
                .collect();
            if flights.is_empty() {
                continue;
            }
            let ok = flights.iter().filter(|r| r.success).count();
            let rate = 100.0 * ok as f64 / flights.len() as f64;
            let (x0, x1) = bar_span(i, j, methods.len());
            bars.push(Rectangle::new([(x0, 0.0), (x1, rate)], color.filled()));
            counts.push(Text::new(
                format!("{ok}/{}", flights.len()),
                ((x0 + x1) / 2.0, rate + 1.0),
                count_style.clone(),
            ));
        }
        chart
            .draw_series(bars)
            .map_err(|e| plot_err(path, e))?
            .label(method.cli_name())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.filled()));
        chart.draw_series(counts).map_err(|e| plot_err(path, e))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    let names: Vec<&str> = targets.iter().map(|t| t.name()).collect();
    slot_labels(&root, &chart, &names, 1, path)?;
    root.present().map_err(|e| plot_err(path, e))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // a failed unwrap is a failed test
mod tests {
    use super::*;
    use crate::bench::test_data::{flight, meta};

    #[test]
    fn fig_7_shows_every_method_the_cap_and_the_failures() {
        use DeliveryTarget::FrontDoor;
        let methods = vec![Method::Doorstep, Method::Frontier, Method::Oracle];
        let mut flights = Vec::new();
        for house in 1..=20 {
            let scene = format!("seed-{house}");
            flights.push(flight(
                Method::Doorstep,
                FrontDoor,
                &scene,
                85.0 + house as f64,
                true,
            ));
            let lost = house % 5 == 0;
            let frontier_s = if lost {
                180.0
            } else {
                120.0 + 2.0 * house as f64
            };
            flights.push(flight(
                Method::Frontier,
                FrontDoor,
                &scene,
                frontier_s,
                !lost,
            ));
            flights.push(flight(Method::Oracle, FrontDoor, &scene, 70.0, true));
        }
        let refs: Vec<&EpisodeResult> = flights.iter().collect();
        let dir = std::env::temp_dir().join(format!("doorstep-bench-plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let written = draw_all(&dir, &meta(methods.clone()), &refs).unwrap();
        assert_eq!(
            written,
            [
                dir.join("house-times-front-door.png"),
                dir.join("success-rates.png")
            ]
        );
        let fig7 = image::open(&written[0]).unwrap().to_rgb8();
        let shows = |c: RGBColor| fig7.pixels().any(|p| p.0 == [c.0, c.1, c.2]);
        for m in methods {
            assert!(shows(method_color(m)), "{m:?} has no dots");
        }
        assert!(shows(RGBColor(214, 39, 40)), "no cap line");
        assert!(shows(BLACK), "no failure marks");
        let rates = image::open(&written[1]).unwrap();
        assert_eq!(rates.height(), HEIGHT_PX);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_slots_bars_sit_side_by_side_inside_it() {
        let spans: Vec<(f64, f64)> = (0..3).map(|j| bar_span(4, j, 3)).collect();
        assert!((spans[0].0 - 4.1).abs() < 1e-12 && (spans[2].1 - 4.9).abs() < 1e-12);
        assert!(spans.windows(2).all(|w| (w[0].1 - w[1].0).abs() < 1e-12));
        assert_eq!(house_label("seed-12"), "12");
        assert_eq!(house_label("osm-3"), "osm-3");
    }
}
