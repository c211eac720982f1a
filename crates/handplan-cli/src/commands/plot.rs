//! `plot`: static figures (SVG or PNG) of a plan file (`handplan plan`'s, or a chain hand's from
//! `handplan grasp`).
//!
//! Three figures, all in SI units and the palm frame:
//! - `<out>`: joint angles against time, one panel per finger, the phases shaded and named;
//! - `<stem>-tips.<ext>`: fingertip paths (`tip_m`) projected on the palm's x-y and x-z planes,
//!   drawn to equal scale, with the contact and pre-grasp targets as markers;
//! - `<stem>-forces.<ext>`, only when `checks.physics.force_series` has entries: contact forces against
//!   time, one panel per entry.
//!
//! Long plans are decimated per series to at most [`MAX_POINTS`] points, keeping each bucket's
//! minimum and maximum so that spikes still show. Every figure is rendered in memory first and
//! the files are then written atomically (temp file in the same folder, then rename), so an error
//! leaves no file and no half file behind.
//!
//! Text: SVG text is left to the viewer's sans-serif font (plotters lays it out with the embedded
//! font's metrics). PNG text is rasterised here with `ab_glyph` from Noto Sans Regular, embedded in
//! the binary (crate `ttf-noto-sans`), so no system font or font library is needed.

mod data;
mod figures;
mod png;

use std::error::Error;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use serde_json::Value;

use data::Plan;
use figures::draw_figure;
pub(crate) use png::register_font;
pub(crate) use png::{encode_png, PngBackend};

/// At most this many points are drawn per series (min/max per bucket beyond it).
pub const MAX_POINTS: usize = 2000;
/// Figure size in pixels (SVG user units).
const SIZE: (u32, u32) = (1200, 900);
/// The font family registered for, and asked for by, every text.
pub(crate) const FONT: &str = "sans-serif";

/// Colour-blind-safe series colours (Okabe & Ito), in order of use.
const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(120, 120, 120), // grey
];

/// Plots a plan file: joint angles against time (one panel per finger, the four joints, phase
/// boundaries as vertical lines with the phase names), fingertip paths (projections of tip_m in the
/// palm frame: x-y and x-z views, one colour per finger, contact and pre-grasp targets as markers),
/// and, when `checks.physics.force_series` exists, contact forces against time.
///
/// The format follows the extension of `out` (`.svg` or `.png`). Writes `out` (joint angles),
/// `<stem>-tips.<ext>` and, when the plan has forces, `<stem>-forces.<ext>` beside it, each
/// atomically; returns the paths written, in that order. Nothing is written on an error.
#[cfg(test)]
pub fn plot_plan(plan: &Value, out: &Path) -> Result<Vec<PathBuf>, String> {
    let mut outputs = crate::output::Outputs::new(false);
    for (path, bytes) in render_plan(plan, out)? {
        outputs.stage_bytes(&path, &bytes).map_err(|f| f.message)?;
    }
    outputs.commit().map_err(|f| f.message)
}

/// The figures of [`plot_plan`], rendered but not written: `(path, bytes)` of each.
pub fn render_plan(plan: &Value, out: &Path) -> Result<Vec<(PathBuf, Vec<u8>)>, String> {
    Format::of(out)?;
    render_parsed(&Plan::parse(plan)?, out)
}

/// The figures of a plan read.
fn render_parsed(plan: &Plan, out: &Path) -> Result<Vec<(PathBuf, Vec<u8>)>, String> {
    let format = Format::of(out)?;
    register_font()?;

    let mut figures = vec![(out.to_path_buf(), Figure::Joints)];
    figures.push((sibling(out, "tips"), Figure::Tips));
    if !plan.forces.is_empty() {
        figures.push((sibling(out, "forces"), Figure::Forces));
    }
    let mut rendered = Vec::with_capacity(figures.len());
    for (path, figure) in figures {
        let bytes = render(format, figure, plan)
            .map_err(|e| format!("cannot draw `{}`: {e}", path.display()))?;
        rendered.push((path, bytes));
    }
    Ok(rendered)
}

// ---------------------------------------------------------------------------------------------
// Output

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Svg,
    Png,
}

impl Format {
    fn of(out: &Path) -> Result<Format, String> {
        let ext = out
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("svg") => Ok(Format::Svg),
            Some("png") => Ok(Format::Png),
            _ => Err(format!(
                "--output must end in .svg or .png (got `{}`)",
                out.display()
            )),
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Figure {
    Joints,
    Tips,
    Forces,
}

/// `dir/stem.ext` -> `dir/stem-suffix.ext`, keeping the extension as given.
fn sibling(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = out
        .extension()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    out.with_file_name(format!("{stem}-{suffix}.{ext}"))
}

fn render(format: Format, figure: Figure, plan: &Plan) -> Result<Vec<u8>, Box<dyn Error>> {
    let (w, h) = SIZE;
    match format {
        Format::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
                draw_figure(&root, figure, plan)?;
                root.present()?;
            }
            Ok(svg.into_bytes())
        }
        Format::Png => {
            let mut rgb = vec![0u8; w as usize * h as usize * 3];
            {
                let root =
                    PngBackend(BitMapBackend::with_buffer(&mut rgb, SIZE)).into_drawing_area();
                draw_figure(&root, figure, plan)?;
                root.present()?;
            }
            encode_png(&rgb, w, h)
        }
    }
}

// ---------------------------------------------------------------------------------------------

/// `handplan plot`.
pub fn run(plan_path: &Path, output: &Path, json: bool) -> crate::output::CommandResult {
    let invalid = |reason| crate::output::Failure::new("invalid_plan", reason, json);
    let figures = match crate::input::read_chain_plan(plan_path, json)? {
        Some(chain) => {
            Format::of(output).map_err(invalid)?;
            render_parsed(&Plan::from_chain(&chain).map_err(invalid)?, output)
        }
        None => {
            let (plan, _) = crate::input::read_typed_plan(plan_path, json)?;
            let value = serde_json::to_value(&plan).map_err(|e| {
                crate::output::Failure::new("io", format!("cannot encode the plan: {e}"), json)
            })?;
            render_plan(&value, output)
        }
    }
    .map_err(invalid)?;
    let mut outputs = crate::output::Outputs::new(json);
    outputs.input(plan_path);
    for (path, bytes) in figures {
        outputs.stage_bytes(&path, &bytes)?;
    }
    let written = outputs.commit()?;
    if json {
        println!("{}", serde_json::json!({ "files": written }));
    } else {
        for path in &written {
            println!("wrote {}", path.display());
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
