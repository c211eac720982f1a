//! The drawing: decimation, the figures' layout (title, legend, captions, panels) and the three
//! figures themselves, on any plotters backend.

use std::error::Error;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::data::Plan;
use super::{Figure, FONT, MAX_POINTS, PALETTE};

// Font sizes as plotters counts them (it draws glyphs at about 0.8 of this in pixels). Keep them
// even: plotters' ab_glyph backend places each glyph at `size / 2 + top` truncated to an integer,
// so an odd size puts some letters a pixel off the baseline in PNGs.
const TITLE_SIZE: f64 = 38.0;
const CAPTION_SIZE: f64 = 28.0;
const AXIS_DESC_SIZE: f64 = 22.0;
const TICK_SIZE: f64 = 18.0;
const LEGEND_SIZE: f64 = 22.0;
const PHASE_SIZE: f64 = 18.0;

const INK: RGBColor = RGBColor(30, 30, 30);
const PHASE_INK: RGBColor = RGBColor(85, 85, 85);
const PHASE_LINE: RGBColor = RGBColor(150, 150, 150);
const PHASE_SHADE: RGBColor = RGBColor(244, 244, 246);
const GRID_BOLD: RGBColor = RGBColor(215, 215, 215);
const GRID_LIGHT: RGBColor = RGBColor(238, 238, 238);

type DrawResult = Result<(), Box<dyn Error>>;

// ---------------------------------------------------------------------------------------------
// Decimation

/// Indices (increasing) of the points to draw: all of them up to `budget`, else per bucket of
/// consecutive samples the minimum and maximum of each of `series`, plus the first and last.
/// Returns at most `budget + 2` indices.
pub(super) fn decimate(n: usize, budget: usize, series: &[&[f64]]) -> Vec<usize> {
    if n <= budget {
        return (0..n).collect();
    }
    let per_bucket = 2 * series.len().max(1);
    let buckets = (budget / per_bucket).max(1);
    let size = n.div_ceil(buckets);
    let mut out = Vec::with_capacity(budget + 2);
    out.push(0);
    let mut start = 0;
    while start < n {
        let end = (start + size).min(n);
        let mut picks = Vec::with_capacity(per_bucket);
        for s in series {
            let (mut lo, mut hi) = (start, start);
            for i in start..end {
                if s[i] < s[lo] {
                    lo = i;
                }
                if s[i] > s[hi] {
                    hi = i;
                }
            }
            picks.push(lo);
            picks.push(hi);
        }
        picks.sort_unstable();
        for p in picks {
            if out.last() != Some(&p) {
                out.push(p);
            }
        }
        start = end;
    }
    if out.last() != Some(&(n - 1)) {
        out.push(n - 1);
    }
    out
}

fn decimated<'a>(x: &'a [f64], y: &'a [f64]) -> impl Iterator<Item = (f64, f64)> + Clone + 'a {
    decimate(x.len(), MAX_POINTS, &[y])
        .into_iter()
        .map(move |i| (x[i], y[i]))
}

// ---------------------------------------------------------------------------------------------
// Drawing

fn font(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font()).color(&INK)
}

fn min_max<'a>(values: impl IntoIterator<Item = &'a f64>) -> Option<(f64, f64)> {
    values.into_iter().fold(None, |acc, &v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// Pads a range by `frac` of its span; a (near) empty range becomes `± min_half`.
fn pad((lo, hi): (f64, f64), frac: f64, min_half: f64) -> (f64, f64) {
    let span = hi - lo;
    if span <= 1e-12 {
        return (lo - min_half, hi + min_half);
    }
    (lo - frac * span, hi + frac * span)
}

/// A tick label: the shortest decimal of the value rounded to 1e-9, and no `-0`.
fn tick(v: &f64) -> String {
    let r = (v * 1e9).round() / 1e9;
    if r == 0.0 {
        "0".to_string()
    } else {
        format!("{r}")
    }
}

pub(super) fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: Figure,
    plan: &Plan,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    match figure {
        Figure::Joints => draw_joints(root, plan),
        Figure::Tips => draw_tips(root, plan),
        Figure::Forces => draw_forces(root, plan),
    }
}

/// The title at the top, then a one-line legend; returns the area below them.
fn header<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    legend: &[(Swatch, String)],
) -> Result<DrawingArea<DB, Shift>, Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let (top, body) = root.split_vertically(58);
    let (w, _) = top.dim_in_pixel();
    top.draw(&Text::new(
        title.to_owned(),
        (w as i32 / 2, 32),
        font(TITLE_SIZE).pos(Pos::new(HPos::Center, VPos::Center)),
    ))?;
    let (strip, body) = body.split_vertically(40);
    draw_legend(&strip, legend)?;
    Ok(body)
}

#[derive(Debug, Clone, Copy)]
enum Swatch {
    Line(RGBColor),
    Dashed(RGBColor),
    Dot(RGBColor),
    Ring(RGBColor),
}

const SWATCH_W: i32 = 34;

/// A centred row of legend entries.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(Swatch, String)],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let style = font(LEGEND_SIZE);
    let gap = 28;
    let mut widths = Vec::with_capacity(entries.len());
    for (_, label) in entries {
        widths.push(area.estimate_text_size(label, &style)?.0 as i32);
    }
    let total: i32 = widths.iter().map(|w| SWATCH_W + 8 + w).sum::<i32>()
        + gap * (entries.len() as i32 - 1).max(0);
    let (aw, ah) = area.dim_in_pixel();
    let y = ah as i32 / 2;
    let mut x = (aw as i32 - total) / 2;
    for ((swatch, label), w) in entries.iter().zip(widths) {
        let mid = x + SWATCH_W / 2;
        match *swatch {
            Swatch::Line(c) => area.draw(&PathElement::new(
                vec![(x, y), (x + SWATCH_W, y)],
                c.stroke_width(3),
            ))?,
            Swatch::Dashed(c) => area.draw(&DashedPathElement::new(
                vec![(x, y), (x + SWATCH_W, y)],
                7,
                4,
                c.stroke_width(3),
            ))?,
            Swatch::Dot(c) => area.draw(&Circle::new((mid, y), 6, c.filled()))?,
            Swatch::Ring(c) => area.draw(&Circle::new((mid, y), 6, c.stroke_width(2)))?,
        }
        area.draw(&Text::new(
            label.clone(),
            (x + SWATCH_W + 8, y),
            style.pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
        x += SWATCH_W + 8 + w + gap;
    }
    Ok(())
}

/// A panel's caption above it; returns the area below.
fn captioned<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    caption: &str,
) -> Result<DrawingArea<DB, Shift>, Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let (top, body) = panel.split_vertically(40);
    let (w, h) = top.dim_in_pixel();
    top.draw(&Text::new(
        caption.to_owned(),
        (w as i32 / 2, h as i32 / 2 + 4),
        font(CAPTION_SIZE).pos(Pos::new(HPos::Center, VPos::Center)),
    ))?;
    Ok(body)
}

const MARGIN: u32 = 14;
const X_LABEL_AREA: u32 = 60;
const Y_LABEL_AREA: u32 = 88;

type TimeChart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A time-series chart: phases shaded and named, phase boundaries dashed, the mesh labelled.
fn time_chart<'a, DB: DrawingBackend + 'a>(
    area: &DrawingArea<DB, Shift>,
    plan: &Plan,
    (t0, t1): (f64, f64),
    (y0, y1): (f64, f64),
    y_desc: &str,
) -> Result<TimeChart<'a, DB>, Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(t0..t1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_desc)
        .axis_desc_style(font(AXIS_DESC_SIZE))
        .label_style(font(TICK_SIZE))
        .bold_line_style(GRID_BOLD)
        .light_line_style(GRID_LIGHT)
        .axis_style(INK)
        .max_light_lines(1)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .x_labels(10)
        .y_labels(8)
        .draw()?;

    // Every other phase shaded, so the phases read at a glance.
    for (i, p) in plan.phases.iter().enumerate() {
        if i % 2 == 1 {
            let (a, b) = (p.start.max(t0), p.end.min(t1));
            if b > a {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(a, y0), (b, y1)],
                    PHASE_SHADE.filled(),
                )))?;
            }
        }
    }
    // Boundaries between phases (not the plot's own edges).
    let mut bounds: Vec<f64> = plan.phases.iter().flat_map(|p| [p.start, p.end]).collect();
    bounds.sort_by(f64::total_cmp);
    bounds.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let eps = 1e-9 * (t1 - t0);
    for b in bounds.into_iter().filter(|&b| b > t0 + eps && b < t1 - eps) {
        chart.draw_series(DashedLineSeries::new(
            vec![(b, y0), (b, y1)],
            6,
            4,
            PHASE_LINE.stroke_width(1),
        ))?;
    }
    // Phase names centred at the top of their span, where they fit.
    let style = font(PHASE_SIZE)
        .color(&PHASE_INK)
        .pos(Pos::new(HPos::Center, VPos::Top));
    for p in &plan.phases {
        let (a, b) = (p.start.max(t0), p.end.min(t1));
        if b < a {
            continue;
        }
        let (xa, _) = chart.backend_coord(&(a, y1));
        let (xb, _) = chart.backend_coord(&(b, y1));
        let (tw, _) = area.estimate_text_size(&p.name, &style)?;
        if i64::from(xb - xa) >= i64::from(tw) + 4 {
            chart.draw_series(std::iter::once(
                EmptyElement::at(((a + b) / 2.0, y1))
                    + Text::new(p.name.clone(), (0, 6), style.clone()),
            ))?;
        }
    }
    Ok(chart)
}

fn joint_label(j: usize) -> String {
    format!("θ{}", j + 1)
}

fn draw_joints<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, plan: &Plan) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let n_joints = plan
        .joints
        .iter()
        .map(Vec::len)
        .chain(plan.arm.iter().map(|(_, q)| q.len()))
        .max()
        .unwrap_or(0);
    let legend: Vec<_> = (0..n_joints)
        .map(|j| (Swatch::Line(PALETTE[j % PALETTE.len()]), joint_label(j)))
        .collect();
    let body = header(root, &format!("Joint angles — {}", plan.hand), &legend)?;

    let trange = plan.time_range();
    // One angle scale for every panel, so the fingers compare directly; headroom for phase names.
    let (lo, hi) = min_max(plan.joints.iter().flatten().flatten()).unwrap_or((0.0, 1.0));
    let (y0, y1) = pad((lo, hi), 0.06, 0.1);
    let y1 = y1 + 0.10 * (y1 - y0);

    let panels = plan.fingers.len() + usize::from(plan.arm.is_some());
    let cells = grid(&body, panels);
    for (k, panel) in cells.iter().take(plan.fingers.len()).enumerate() {
        let area = captioned(panel, &plan.fingers[k])?;
        let mut chart = time_chart(&area, plan, trange, (y0, y1), "angle (rad)")?;
        for (j, q) in plan.joints[k].iter().enumerate() {
            let c = PALETTE[j % PALETTE.len()];
            chart.draw_series(LineSeries::new(decimated(&plan.t, q), c.stroke_width(2)))?;
        }
    }
    // The arm's six joints in a panel of their own, on their own scale.
    if let (Some((name, q)), Some(panel)) = (&plan.arm, cells.last()) {
        let (lo, hi) = min_max(q.iter().flatten()).unwrap_or((0.0, 1.0));
        let (y0, y1) = pad((lo, hi), 0.06, 0.1);
        let y1 = y1 + 0.10 * (y1 - y0);
        let area = captioned(
            panel,
            &format!("{name} (arm): q1..q6 in the colours of θ1..θ6"),
        )?;
        let mut chart = time_chart(&area, plan, trange, (y0, y1), "angle (rad)")?;
        for (j, series) in q.iter().enumerate() {
            let c = PALETTE[j % PALETTE.len()];
            chart.draw_series(LineSeries::new(
                decimated(&plan.t, series),
                c.stroke_width(2),
            ))?;
        }
    }
    Ok(())
}

/// `n` panels in a grid of two columns (one when `n` is 1), row by row.
fn grid<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    n: usize,
) -> Vec<DrawingArea<DB, Shift>> {
    let cols = if n <= 1 { 1 } else { 2 };
    let rows = n.div_ceil(cols).max(1);
    let mut cells = area.split_evenly((rows, cols));
    cells.truncate(n);
    cells
}

fn draw_tips<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, plan: &Plan) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let mut legend: Vec<_> = plan
        .fingers
        .iter()
        .enumerate()
        .map(|(k, f)| (Swatch::Line(PALETTE[k % PALETTE.len()]), f.clone()))
        .collect();
    if plan.contacts.is_some() {
        legend.push((Swatch::Dot(INK), "contact target".into()));
    }
    if plan.pregrasp.is_some() {
        legend.push((Swatch::Ring(INK), "pre-grasp target".into()));
    }
    let body = header(
        root,
        &format!("Fingertip paths in the palm frame — {}", plan.hand),
        &legend,
    )?;
    let panels = body.split_evenly((1, 2));
    for (panel, (axis, name, caption)) in panels
        .iter()
        .zip([(1, "y", "top view (x–y)"), (2, "z", "side view (x–z)")])
    {
        let area = captioned(panel, caption)?;
        draw_projection(&area, plan, axis, name)?;
    }
    Ok(())
}

/// One projection of the tip paths on the palm's x-`axis` plane, to equal scale on both axes.
fn draw_projection<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    plan: &Plan,
    axis: usize,
    name: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let targets = plan.contacts.iter().chain(plan.pregrasp.iter()).flatten();
    let xs = plan
        .tips
        .iter()
        .flat_map(|t| t[0].iter())
        .chain(targets.clone().map(|p| &p[0]));
    let vs = plan
        .tips
        .iter()
        .flat_map(|t| t[axis].iter())
        .chain(targets.map(|p| &p[axis]));
    let (x0, x1) = pad(min_max(xs).unwrap_or((0.0, 0.0)), 0.08, 0.01);
    let (v0, v1) = pad(min_max(vs).unwrap_or((0.0, 0.0)), 0.08, 0.01);

    // Equal scale: grow the tighter axis to the plot area's aspect ratio.
    let (w, h) = area.dim_in_pixel();
    let pw = (w.saturating_sub(2 * MARGIN + Y_LABEL_AREA)).max(1) as f64;
    let ph = (h.saturating_sub(2 * MARGIN + X_LABEL_AREA)).max(1) as f64;
    let scale = ((x1 - x0) / pw).max((v1 - v0) / ph);
    let (xc, vc) = ((x0 + x1) / 2.0, (v0 + v1) / 2.0);
    let (x0, x1) = (xc - scale * pw / 2.0, xc + scale * pw / 2.0);
    let (v0, v1) = (vc - scale * ph / 2.0, vc + scale * ph / 2.0);

    let mut chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x0..x1, v0..v1)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc(format!("{name} (m)"))
        .axis_desc_style(font(AXIS_DESC_SIZE))
        .label_style(font(TICK_SIZE))
        .bold_line_style(GRID_BOLD)
        .light_line_style(GRID_LIGHT)
        .axis_style(INK)
        .max_light_lines(1)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .x_labels(7)
        .y_labels(9)
        .draw()?;

    for (k, tip) in plan.tips.iter().enumerate() {
        let c = PALETTE[k % PALETTE.len()];
        let (x, v) = (&tip[0], &tip[axis]);
        // Decimate, then drop points less than half a pixel from the last one kept: sub-pixel
        // segments (a tip at rest) rasterise as broken wide lines.
        let mut path: Vec<(f64, f64)> = Vec::new();
        for i in decimate(x.len(), MAX_POINTS, &[x, v]) {
            let p = (x[i], v[i]);
            match path.last() {
                Some(q) if (p.0 - q.0).hypot(p.1 - q.1) < 0.5 * scale && i != x.len() - 1 => {}
                _ => path.push(p),
            }
        }
        // A wide polyline is filled as one polygon, so where a path turns back on itself the
        // overlap cancels out (hollow, broken lines): draw it as runs that never turn by more
        // than 90 degrees, each run starting where the last ended.
        let mut run_start = 0;
        for i in 1..path.len() {
            let turns_back = i + 1 < path.len() && {
                let (p0, p1, p2) = (path[i - 1], path[i], path[i + 1]);
                (p1.0 - p0.0) * (p2.0 - p1.0) + (p1.1 - p0.1) * (p2.1 - p1.1) < 0.0
            };
            if turns_back || i + 1 == path.len() {
                chart.draw_series(LineSeries::new(
                    path[run_start..=i].iter().copied(),
                    c.stroke_width(2),
                ))?;
                run_start = i;
            }
        }
    }
    if let Some(pre) = &plan.pregrasp {
        chart.draw_series(pre.iter().enumerate().map(|(k, p)| {
            let c = PALETTE[k % PALETTE.len()];
            EmptyElement::at((p[0], p[axis])) + Circle::new((0, 0), 7, c.stroke_width(2))
        }))?;
    }
    if let Some(con) = &plan.contacts {
        chart.draw_series(con.iter().enumerate().map(|(k, p)| {
            let c = PALETTE[k % PALETTE.len()];
            EmptyElement::at((p[0], p[axis]))
                + Circle::new((0, 0), 6, c.filled())
                + Circle::new((0, 0), 6, INK.stroke_width(1))
        }))?;
    }
    Ok(())
}

fn draw_forces<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, plan: &Plan) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let mut legend = vec![(Swatch::Line(INK), "normal".to_string())];
    if plan.forces.iter().any(|f| f.friction.is_some()) {
        legend.push((Swatch::Dashed(INK), "friction".to_string()));
    }
    let body = header(root, &format!("Contact forces — {}", plan.hand), &legend)?;

    let (mut t0, mut t1) = plan.time_range();
    for f in &plan.forces {
        t0 = t0.min(f.t[0]);
        t1 = t1.max(f.t[f.t.len() - 1]);
    }
    let all = plan
        .forces
        .iter()
        .flat_map(|f| f.normal.iter().chain(f.friction.iter().flatten()));
    let (lo, hi) = min_max(all).unwrap_or((0.0, 1.0));
    let (y0, y1) = pad((lo.min(0.0), hi.max(0.0)), 0.06, 0.5);
    let y1 = y1 + 0.10 * (y1 - y0);

    for (i, (panel, f)) in grid(&body, plan.forces.len())
        .iter()
        .zip(&plan.forces)
        .enumerate()
    {
        let area = captioned(panel, &f.finger)?;
        let mut chart = time_chart(&area, plan, (t0, t1), (y0, y1), "force (N)")?;
        let c = plan.colour_of(&f.finger, i);
        chart.draw_series(LineSeries::new(
            decimated(&f.t, &f.normal),
            c.stroke_width(2),
        ))?;
        if let Some(fr) = &f.friction {
            chart.draw_series(DashedLineSeries::new(
                decimated(&f.t, fr),
                7,
                4,
                c.stroke_width(2),
            ))?;
        }
    }
    Ok(())
}
