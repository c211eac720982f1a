//! `reach`: how far the task's grasp can turn (and move) the held ball with its fingers rolling,
//! along every axis of an even set over the sphere, and what stops each.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Args;
use handplan::glam::DVec3;
use handplan::grasp::reach::{
    fibonacci_sphere, rotation_reach, translation_reach, AxisReach, DirectionReach, Grasped,
    ReachOptions,
};
use handplan::plan::Plan;
use plotters::prelude::*;
use rayon::prelude::*;
use serde::Serialize;

use crate::input::load_task;
use crate::output::{CommandResult, Failure, Outputs};

/// Arguments of `handplan reach`.
#[derive(Debug, Args)]
pub struct ReachArgs {
    /// The task file: its hand, ball and grasp (the operation is ignored: the reach is the
    /// grasp's).
    task: PathBuf,
    /// Write the whole reach (every axis and direction, with its angle and what stops it) as
    /// JSON.
    #[arg(short = 'o', long, value_name = "reach.json")]
    output: Option<PathBuf>,
    /// Draw the map of the largest rotation over the sphere of axes (SVG).
    #[arg(long, value_name = "reach.svg")]
    plot: Option<PathBuf>,
    /// How many rotation axes, evenly spread over the sphere (both senses of an axis are two
    /// points of it).
    #[arg(long, default_value_t = 200, value_name = "N")]
    axes: usize,
    /// How many translation directions, likewise.
    #[arg(long, default_value_t = 50, value_name = "N")]
    directions: usize,
    /// Machine-readable summary on stdout.
    #[arg(long)]
    json: bool,
}

/// The format of a reach file.
pub const REACH_FORMAT: &str = "handplan.reach/1";

#[derive(Serialize)]
struct Summary {
    count: usize,
    min: f64,
    median: f64,
    max: f64,
    /// How many were stopped by each kind of reason.
    stopped_by: std::collections::BTreeMap<&'static str, usize>,
}

fn summary(values: &[f64], kinds: impl Iterator<Item = &'static str>) -> Summary {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mut stopped_by = std::collections::BTreeMap::new();
    for kind in kinds {
        *stopped_by.entry(kind).or_insert(0) += 1;
    }
    Summary {
        count: sorted.len(),
        min: sorted.first().copied().unwrap_or(f64::NAN),
        median: sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN),
        max: sorted.last().copied().unwrap_or(f64::NAN),
        stopped_by,
    }
}

#[derive(Serialize)]
struct ReachFile<'a> {
    format: &'static str,
    task: String,
    grasp: &'a handplan::plan::GraspChoice,
    options: ReachOptions,
    rotation_summary_deg: Summary,
    translation_summary_m: Summary,
    rotation: &'a [AxisReach],
    translation: &'a [DirectionReach],
}

/// The largest number of axes or directions asked for at once.
const MAX_AXES: usize = 100_000;

/// `handplan reach`.
pub fn run(args: &ReachArgs) -> CommandResult {
    let json = args.json;
    for (flag, n, least) in [
        ("--axes", args.axes, 2),
        ("--directions", args.directions, 1),
    ] {
        if n < least || n > MAX_AXES {
            return Err(Failure::new(
                "usage",
                format!("{flag} {n}: give between {least} and {MAX_AXES}"),
                json,
            ));
        }
    }
    let loaded = load_task(&args.task, json)?;
    if !loaded.task.object.is_sphere() {
        return Err(Failure::new(
            "infeasible",
            format!(
                "{}: object.shape = {}: the reach map is of a rolling ball (a cylinder or a box \
                 is moved by translations with its contacts carried rigidly); give a sphere",
                args.task.display(),
                loaded.task.object.shape_name()
            ),
            json,
        ));
    }
    // The grasp the planner takes for this task, whatever its operation.
    let mut task = loaded.task.clone();
    task.operation.rotation_xyz_rad = [0.0; 3];
    task.operation.translation_m = [0.0; 3];
    let plan = crate::commands::plan::make_plan(&task, &loaded.hand, None, json, true)?;
    let grasped = Grasped::at_start_of(&plan)
        .ok_or_else(|| Failure::new("infeasible", "the plan has no grasped state", json))?;
    let options = ReachOptions::default();
    let hand = &loaded.hand;

    let axes = fibonacci_sphere(args.axes);
    let directions = fibonacci_sphere(args.directions);
    let progress = progress_bar((axes.len() + directions.len()) as u64);
    let rotation: Vec<AxisReach> = axes
        .par_iter()
        .map(|&axis| {
            let r = rotation_reach(hand, &plan.object, &grasped, axis, &options);
            progress.inc(1);
            r
        })
        .collect();
    let translation: Vec<DirectionReach> = directions
        .par_iter()
        .map(|&d| {
            let r = translation_reach(hand, &plan.object, &grasped, d, &options);
            progress.inc(1);
            r
        })
        .collect();
    progress.finish_and_clear();

    let angles: Vec<f64> = rotation.iter().map(|r| r.max_angle_deg).collect();
    let lengths: Vec<f64> = translation.iter().map(|r| r.max_translation_m).collect();
    let file = ReachFile {
        format: REACH_FORMAT,
        task: args.task.display().to_string(),
        grasp: &plan.grasp,
        options,
        rotation_summary_deg: summary(&angles, rotation.iter().map(|r| r.stop.kind())),
        translation_summary_m: summary(&lengths, translation.iter().map(|r| r.stop.kind())),
        rotation: &rotation,
        translation: &translation,
    };

    let mut outputs = Outputs::new(json);
    for input in &loaded.inputs {
        outputs.input(input);
    }
    if let Some(path) = &args.output {
        outputs.stage(path, |w| {
            serde_json::to_writer(w, &file)
                .map_err(|e| Failure::new("io", format!("cannot write the reach: {e}"), json))
        })?;
    }
    if let Some(path) = &args.plot {
        let svg = reach_map(&rotation, &plan)
            .map_err(|e| Failure::new("io", format!("cannot draw the reach map: {e}"), json))?;
        outputs.stage_bytes(path, svg.as_bytes())?;
    }
    let written = outputs.commit()?;
    if json {
        let value = serde_json::json!({
            "format": REACH_FORMAT,
            "grasp": plan.grasp,
            "rotation_summary_deg": file.rotation_summary_deg,
            "translation_summary_m": file.translation_summary_m,
            "files": written,
        });
        println!("{value}");
    } else {
        print!("{}", summary_text(&file, &rotation, &written));
    }
    Ok(())
}

/// A progress bar on a terminal (nothing elsewhere), for work that takes a while.
pub(crate) fn progress_bar(total: u64) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(total),
        indicatif::ProgressDrawTarget::stderr(),
    );
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{msg} [{bar:40}] {pos}/{len} ({elapsed} of ~{duration})",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message("reach");
    bar
}

fn summary_text(file: &ReachFile<'_>, rotation: &[AxisReach], written: &[PathBuf]) -> String {
    let mut out = String::new();
    let g = file.grasp;
    let _ = writeln!(
        out,
        "grasp: Cutkosky #{} {}, fingers {}, contact plane {:.1} deg above the ball's equator",
        g.id,
        g.name,
        g.fingers.join(", "),
        g.plane_elevation_rad.to_degrees()
    );
    let r = &file.rotation_summary_deg;
    let weakest = rotation
        .iter()
        .min_by(|a, b| a.max_angle_deg.total_cmp(&b.max_angle_deg));
    let _ = writeln!(
        out,
        "rotation over {} axes: min {:.2} deg, median {:.2} deg, max {:.2} deg",
        r.count, r.min, r.median, r.max
    );
    if let Some(w) = weakest {
        let _ = writeln!(
            out,
            "  weakest axis [{:.3}, {:.3}, {:.3}]: {:.2} deg, stopped by {}",
            w.axis[0], w.axis[1], w.axis[2], w.max_angle_deg, w.stop
        );
    }
    let kinds: Vec<String> = r
        .stopped_by
        .iter()
        .map(|(k, n)| format!("{k} {n}"))
        .collect();
    let _ = writeln!(out, "  stopped by: {}", kinds.join(", "));
    let t = &file.translation_summary_m;
    let _ = writeln!(
        out,
        "translation over {} directions: min {:.1} mm, median {:.1} mm, max {:.1} mm",
        t.count,
        t.min * 1e3,
        t.median * 1e3,
        t.max * 1e3
    );
    let kinds: Vec<String> = t
        .stopped_by
        .iter()
        .map(|(k, n)| format!("{k} {n}"))
        .collect();
    let _ = writeln!(out, "  stopped by: {}", kinds.join(", "));
    for path in written {
        let _ = writeln!(out, "wrote {}", path.display());
    }
    out
}

/// A colour on a blue-yellow scale for `x` in `[0, 1]` (the viridis end points and middle).
fn scale(x: f64) -> RGBColor {
    let stops = [
        (68.0, 1.0, 84.0),
        (33.0, 145.0, 140.0),
        (253.0, 231.0, 37.0),
    ];
    let x = x.clamp(0.0, 1.0) * 2.0;
    let (a, b, w) = if x <= 1.0 {
        (stops[0], stops[1], x)
    } else {
        (stops[1], stops[2], x - 1.0)
    };
    let mix = |p: f64, q: f64| (p + (q - p) * w).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The reach map: every axis as a point at its azimuth and elevation (palm frame), coloured by
/// the largest rotation about it; the colour scale beside.
fn reach_map(rotation: &[AxisReach], plan: &Plan) -> Result<String, Box<dyn std::error::Error>> {
    let points: Vec<([f64; 3], f64)> = rotation.iter().map(|r| (r.axis, r.max_angle_deg)).collect();
    axis_map(
        &points,
        &format!(
            "Largest rotation of the held ball about each axis (deg), {} grasp, ball {:.0} mm",
            plan.grasp.name,
            1e3 * plan.object.size_m()
        ),
    )
}

/// A map of the sphere of axes (SVG): each `(axis, angle_deg)` a point at the axis' azimuth
/// about the palm normal and elevation from the palm plane, coloured by the angle, the colour
/// scale beside; `caption` above.
pub(crate) fn axis_map(
    points: &[([f64; 3], f64)],
    caption: &str,
) -> Result<String, Box<dyn std::error::Error>> {
    let (lo, hi) = points
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &(_, angle)| {
            (lo.min(angle), hi.max(angle))
        });
    let lo = if lo.is_finite() { lo } else { 0.0 };
    let span = (hi - lo).max(1e-9);
    crate::commands::plot::register_font()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1200, 700)).into_drawing_area();
        root.fill(&WHITE)?;
        let (map, bar) = root.split_horizontally(1050);
        let mut chart = ChartBuilder::on(&map)
            .caption(caption, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(-180.0f64..180.0, -90.0f64..90.0)?;
        chart
            .configure_mesh()
            .x_desc("axis azimuth about the palm normal (deg)")
            .y_desc("axis elevation from the palm plane (deg)")
            .draw()?;
        chart.draw_series(points.iter().map(|&(axis, angle)| {
            let a = DVec3::from_array(axis);
            let azimuth = a.y.atan2(a.x).to_degrees();
            let elevation = a.z.clamp(-1.0, 1.0).asin().to_degrees();
            let colour = scale((angle - lo) / span);
            Circle::new((azimuth, elevation), 7, colour.filled())
        }))?;
        let mut legend = ChartBuilder::on(&bar)
            .margin_top(60)
            .margin_bottom(56)
            .margin_right(10)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0f64..1.0, lo..(lo + span))?;
        legend
            .configure_mesh()
            .disable_x_mesh()
            .disable_x_axis()
            .y_desc("deg")
            .draw()?;
        legend.draw_series((0..100).map(|k| {
            let y0 = lo + span * k as f64 / 100.0;
            let y1 = lo + span * (k + 1) as f64 / 100.0;
            Rectangle::new([(0.0, y0), (1.0, y1)], scale(k as f64 / 99.0).filled())
        }))?;
        root.present()?;
    }
    Ok(svg)
}
