//! `plot`: static figures (SVG or PNG) of a handplan.plan/1 file.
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

use std::error::Error;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, Glyph, GlyphId, PxScale, ScaleFont};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters_backend::{BackendColor, BackendCoord, DrawingErrorKind};
use serde_json::Value;

/// The plan format this module reads.
const FORMAT: &str = "handplan.plan/1";
/// The hint given with every plan-file error.
const FIX: &str = "give a handplan.plan/1 file";
/// At most this many points are drawn per series (min/max per bucket beyond it).
pub const MAX_POINTS: usize = 2000;
/// Figure size in pixels (SVG user units).
const SIZE: (u32, u32) = (1200, 900);
/// The font family registered for, and asked for by, every text.
const FONT: &str = "sans-serif";

// Font sizes as plotters counts them (it draws glyphs at about 0.8 of this in pixels). Keep them
// even: plotters' ab_glyph backend places each glyph at `size / 2 + top` truncated to an integer,
// so an odd size puts some letters a pixel off the baseline in PNGs.
const TITLE_SIZE: f64 = 38.0;
const CAPTION_SIZE: f64 = 28.0;
const AXIS_DESC_SIZE: f64 = 22.0;
const TICK_SIZE: f64 = 18.0;
const LEGEND_SIZE: f64 = 22.0;
const PHASE_SIZE: f64 = 18.0;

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
const INK: RGBColor = RGBColor(30, 30, 30);
const PHASE_INK: RGBColor = RGBColor(85, 85, 85);
const PHASE_LINE: RGBColor = RGBColor(150, 150, 150);
const PHASE_SHADE: RGBColor = RGBColor(244, 244, 246);
const GRID_BOLD: RGBColor = RGBColor(215, 215, 215);
const GRID_LIGHT: RGBColor = RGBColor(238, 238, 238);

type DrawResult = Result<(), Box<dyn Error>>;

/// Plots a plan file: joint angles against time (one panel per finger, the four joints, phase
/// boundaries as vertical lines with the phase names), fingertip paths (projections of tip_m in the
/// palm frame: x-y and x-z views, one colour per finger, contact and pre-grasp targets as markers),
/// and, when `checks.physics.force_series` exists, contact forces against time.
///
/// The format follows the extension of `out` (`.svg` or `.png`). Writes `out` (joint angles),
/// `<stem>-tips.<ext>` and, when the plan has forces, `<stem>-forces.<ext>` beside it, each
/// atomically; returns the paths written, in that order. Nothing is written on an error.
pub fn plot_plan(plan: &Value, out: &Path) -> Result<Vec<PathBuf>, String> {
    let format = Format::of(out)?;
    let plan = Plan::parse(plan)?;
    register_font()?;

    let mut figures = vec![(out.to_path_buf(), Figure::Joints)];
    figures.push((sibling(out, "tips"), Figure::Tips));
    if !plan.forces.is_empty() {
        figures.push((sibling(out, "forces"), Figure::Forces));
    }

    // Render everything before writing anything: a drawing error leaves no files at all.
    let mut rendered = Vec::with_capacity(figures.len());
    for (path, figure) in figures {
        let bytes = render(format, figure, &plan)
            .map_err(|e| format!("cannot draw `{}`: {e}", path.display()))?;
        rendered.push((path, bytes));
    }
    let mut written = Vec::with_capacity(rendered.len());
    for (path, bytes) in rendered {
        write_atomic(&path, &bytes)?;
        written.push(path);
    }
    Ok(written)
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

/// [`crate::output::write_atomic`] with the error as a message naming the file.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    crate::output::write_atomic(path, bytes)
        .map_err(|e| format!("cannot write `{}`: {e}", path.display()))
}

fn register_font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FONT, FontStyle::Normal, ttf_noto_sans::REGULAR)
                .map_err(|_| "the embedded font (Noto Sans) failed to load".to_string())
        })
        .clone()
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

fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, Box<dyn Error>> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(bytes)
}

/// The bitmap backend with its own text rendering. plotters' ab_glyph text drops each glyph's
/// left side bearing and truncates its position to whole pixels, which gives uneven letter
/// spacing; this places glyphs at their exact (subpixel) pen position with kerning, at the same
/// em size as the SVG's `font-size`, so the PNG and SVG figures look alike.
struct PngBackend<'a>(BitMapBackend<'a>);

/// Noto Sans Regular, parsed once.
fn png_font() -> &'static FontRef<'static> {
    static FONT_REF: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT_REF
        .get_or_init(|| FontRef::try_from_slice(ttf_noto_sans::REGULAR).expect("Noto Sans parses"))
}

/// The glyph scale for a plotters font size: an em of `size / 1.24` px, as the SVG backend writes.
fn png_scale(size: f64) -> PxScale {
    let font = png_font();
    let em = size as f32 / 1.24;
    PxScale::from(em * font.height_unscaled() / font.units_per_em().unwrap_or(1000.0))
}

/// Glyphs with their pen positions (baseline at y = ascent), and the (width, height) of the line.
fn png_layout(text: &str, size: f64) -> (Vec<Glyph>, (f32, f32)) {
    let font = png_font().as_scaled(png_scale(size));
    let mut caret = 0.0f32;
    let mut prev: Option<GlyphId> = None;
    let mut glyphs = Vec::with_capacity(text.len());
    for c in text.chars() {
        let id = font.glyph_id(c);
        if let Some(p) = prev {
            caret += font.kern(p, id);
        }
        glyphs
            .push(id.with_scale_and_position(font.scale(), ab_glyph::point(caret, font.ascent())));
        caret += font.h_advance(id);
        prev = Some(id);
    }
    (glyphs, (caret, font.height()))
}

impl DrawingBackend for PngBackend<'_> {
    type ErrorType = <BitMapBackend<'static> as DrawingBackend>::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }
    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.ensure_prepared()
    }
    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.present()
    }
    fn draw_pixel(
        &mut self,
        p: BackendCoord,
        c: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_pixel(p, c)
    }
    fn draw_line<S: plotters_backend::BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        s: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_line(a, b, s)
    }
    fn draw_rect<S: plotters_backend::BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        s: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_rect(a, b, s, fill)
    }
    fn draw_path<S: plotters_backend::BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        s: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_path(path, s)
    }
    fn draw_circle<S: plotters_backend::BackendStyle>(
        &mut self,
        c: BackendCoord,
        r: u32,
        s: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_circle(c, r, s, fill)
    }
    fn fill_polygon<S: plotters_backend::BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        s: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.fill_polygon(vert, s)
    }
    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<T: plotters_backend::BackendTextStyle>(
        &self,
        text: &str,
        style: &T,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        let (_, (w, h)) = png_layout(text, style.size());
        Ok((w.ceil() as u32, h.ceil() as u32))
    }

    fn draw_text<T: plotters_backend::BackendTextStyle>(
        &mut self,
        text: &str,
        style: &T,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let colour = style.color();
        if colour.alpha == 0.0 {
            return Ok(());
        }
        let (glyphs, (w, h)) = png_layout(text, style.size());
        let dx = match style.anchor().h_pos {
            HPos::Left => 0.0,
            HPos::Center => -w / 2.0,
            HPos::Right => -w,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0.0,
            VPos::Center => -h / 2.0,
            VPos::Bottom => -h,
        };
        let (dx, dy) = (dx.round() as i32, dy.round() as i32);
        let transform = style.transform();
        for glyph in glyphs {
            let mut result = Ok(());
            let Some(outline) = png_font().outline_glyph(glyph) else {
                continue;
            };
            let bounds = outline.px_bounds();
            let (bx, by) = (bounds.min.x as i32, bounds.min.y as i32);
            outline.draw(|x, y, coverage| {
                if result.is_err() || coverage <= 0.0 {
                    return;
                }
                let (x, y) = transform.transform(bx + x as i32 + dx, by + y as i32 + dy);
                let c = BackendColor {
                    alpha: colour.alpha * f64::from(coverage.min(1.0)),
                    rgb: colour.rgb,
                };
                result = self.0.draw_pixel((pos.0 + x, pos.1 + y), c);
            });
            result?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// The plan, validated

#[derive(Debug)]
struct Phase {
    name: String,
    start: f64,
    end: f64,
}

#[derive(Debug)]
struct Force {
    finger: String,
    t: Vec<f64>,
    normal: Vec<f64>,
    friction: Option<Vec<f64>>,
}

#[derive(Debug)]
struct Plan {
    hand: String,
    fingers: Vec<String>,
    phases: Vec<Phase>,
    t: Vec<f64>,
    /// `[finger][joint][sample]`, rad.
    joints: Vec<Vec<Vec<f64>>>,
    /// `[finger][axis][sample]`, m, palm frame.
    tips: Vec<[Vec<f64>; 3]>,
    contacts: Option<Vec<[f64; 3]>>,
    pregrasp: Option<Vec<[f64; 3]>>,
    forces: Vec<Force>,
}

fn missing(path: &str) -> String {
    format!("plan file: field `{path}` is missing; {FIX}")
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn wrong(path: &str, want: &str, got: &Value) -> String {
    format!(
        "plan file: field `{path}` must be {want}, not {}; {FIX}",
        kind(got)
    )
}

fn field<'a>(v: &'a Value, key: &str, path: &str) -> Result<&'a Value, String> {
    v.get(key).ok_or_else(|| missing(path))
}

fn array<'a>(v: &'a Value, path: &str) -> Result<&'a [Value], String> {
    v.as_array()
        .map(Vec::as_slice)
        .ok_or_else(|| wrong(path, "an array", v))
}

fn number(v: &Value, path: &str) -> Result<f64, String> {
    v.as_f64().ok_or_else(|| wrong(path, "a number", v))
}

fn string(v: &Value, path: &str) -> Result<String, String> {
    v.as_str()
        .map(str::to_owned)
        .ok_or_else(|| wrong(path, "a string", v))
}

fn numbers(v: &Value, path: &str) -> Result<Vec<f64>, String> {
    array(v, path)?
        .iter()
        .enumerate()
        .map(|(i, x)| number(x, &format!("{path}[{i}]")))
        .collect()
}

fn point(v: &Value, path: &str) -> Result<[f64; 3], String> {
    let xs = numbers(v, path)?;
    <[f64; 3]>::try_from(xs.as_slice()).map_err(|_| {
        format!(
            "plan file: field `{path}` must be [x, y, z] in m, not {} numbers; {FIX}",
            xs.len()
        )
    })
}

/// An optional `[[x, y, z], ...]` with one point per finger.
fn points_per_finger(plan: &Value, key: &str, n: usize) -> Result<Option<Vec<[f64; 3]>>, String> {
    let Some(v) = plan.get(key) else {
        return Ok(None);
    };
    let items = array(v, key)?;
    if items.len() != n {
        return Err(format!(
            "plan file: field `{key}` has {} points but `hand.fingers` has {n} fingers; give one \
             point per finger",
            items.len()
        ));
    }
    items
        .iter()
        .enumerate()
        .map(|(i, p)| point(p, &format!("{key}[{i}]")))
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

impl Plan {
    fn parse(v: &Value) -> Result<Plan, String> {
        if !v.is_object() {
            return Err(format!(
                "plan file: must be a JSON object, not {}; {FIX}",
                kind(v)
            ));
        }
        let format = string(field(v, "format", "format")?, "format")?;
        if format != FORMAT {
            return Err(format!(
                "plan file: field `format` is `{format}`, not `{FORMAT}`; {FIX}"
            ));
        }

        let hand = field(v, "hand", "hand")?;
        let hand_name = hand
            .get("name")
            .and_then(Value::as_str)
            .unwrap_or("hand")
            .to_owned();
        let finger_list = array(field(hand, "fingers", "hand.fingers")?, "hand.fingers")?;
        if finger_list.is_empty() {
            return Err(format!("plan file: field `hand.fingers` is empty; {FIX}"));
        }
        let fingers = finger_list
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let path = format!("hand.fingers[{i}].name");
                string(f.get("name").ok_or_else(|| missing(&path))?, &path)
            })
            .collect::<Result<Vec<_>, _>>()?;
        let n = fingers.len();

        let mut phases = Vec::new();
        if let Some(list) = v.get("phases") {
            for (i, p) in array(list, "phases")?.iter().enumerate() {
                let at = |k: &str| format!("phases[{i}].{k}");
                let name = string(field(p, "name", &at("name"))?, &at("name"))?;
                let start = number(field(p, "start_s", &at("start_s"))?, &at("start_s"))?;
                let end = number(field(p, "end_s", &at("end_s"))?, &at("end_s"))?;
                if end < start {
                    return Err(format!(
                        "plan file: field `phases[{i}]` ends ({end} s) before it starts \
                         ({start} s); give end_s >= start_s"
                    ));
                }
                phases.push(Phase { name, start, end });
            }
        }

        let samples = array(field(v, "samples", "samples")?, "samples")?;
        if samples.is_empty() {
            return Err(
                "plan file: field `samples` is empty: there is no motion to plot; give a \
                 handplan.plan/1 file with at least one sample"
                    .to_string(),
            );
        }
        let mut t = Vec::with_capacity(samples.len());
        let mut joints: Vec<Vec<Vec<f64>>> = vec![Vec::new(); n];
        let mut tips: Vec<[Vec<f64>; 3]> = (0..n).map(|_| Default::default()).collect();
        for (i, s) in samples.iter().enumerate() {
            let at = format!("samples[{i}]");
            let ti = number(field(s, "t", &format!("{at}.t"))?, &format!("{at}.t"))?;
            if let Some(&prev) = t.last() {
                if ti < prev {
                    return Err(format!(
                        "plan file: field `{at}.t` ({ti} s) is before the previous sample's \
                         ({prev} s); give samples in time order"
                    ));
                }
            }
            t.push(ti);
            let fs = array(
                field(s, "fingers", &format!("{at}.fingers"))?,
                &format!("{at}.fingers"),
            )?;
            if fs.len() != n {
                return Err(format!(
                    "plan file: field `{at}.fingers` has {} entries but `hand.fingers` has {n}; \
                     give one entry per finger",
                    fs.len()
                ));
            }
            for (k, f) in fs.iter().enumerate() {
                let jp = format!("{at}.fingers[{k}].joints_rad");
                let q = numbers(field(f, "joints_rad", &jp)?, &jp)?;
                if i == 0 {
                    if q.is_empty() {
                        return Err(format!("plan file: field `{jp}` is empty; {FIX}"));
                    }
                    joints[k] = vec![Vec::with_capacity(samples.len()); q.len()];
                } else if q.len() != joints[k].len() {
                    return Err(format!(
                        "plan file: field `{jp}` has {} angles but `samples[0]` has {} for this \
                         finger; give the same joints in every sample",
                        q.len(),
                        joints[k].len()
                    ));
                }
                for (j, a) in q.into_iter().enumerate() {
                    joints[k][j].push(a);
                }
                let tp = format!("{at}.fingers[{k}].tip_m");
                let p = point(field(f, "tip_m", &tp)?, &tp)?;
                for (axis, c) in p.into_iter().enumerate() {
                    tips[k][axis].push(c);
                }
            }
        }

        let contacts = points_per_finger(v, "contacts_m", n)?;
        let pregrasp = points_per_finger(v, "pregrasp_m", n)?;

        let mut forces = Vec::new();
        if let Some(list) = v
            .get("checks")
            .and_then(|c| c.get("physics"))
            .and_then(|p| p.get("force_series"))
        {
            let base = "checks.physics.force_series";
            for (i, f) in array(list, base)?.iter().enumerate() {
                let at = |k: &str| format!("{base}[{i}].{k}");
                let finger = string(field(f, "finger", &at("finger"))?, &at("finger"))?;
                let ft = numbers(field(f, "t", &at("t"))?, &at("t"))?;
                let normal = numbers(field(f, "normal_n", &at("normal_n"))?, &at("normal_n"))?;
                let friction = match f.get("friction_n") {
                    Some(x) => Some(numbers(x, &at("friction_n"))?),
                    None => None,
                };
                for (name, len) in [
                    ("normal_n", Some(normal.len())),
                    ("friction_n", friction.as_ref().map(Vec::len)),
                ] {
                    if let Some(len) = len.filter(|&l| l != ft.len()) {
                        return Err(format!(
                            "plan file: field `{}` has {len} values but `{}` has {}; give one \
                             force per time",
                            at(name),
                            at("t"),
                            ft.len()
                        ));
                    }
                }
                if ft.windows(2).any(|w| w[1] < w[0]) {
                    return Err(format!(
                        "plan file: field `{}` goes back in time; give times in order",
                        at("t")
                    ));
                }
                if !ft.is_empty() {
                    forces.push(Force {
                        finger,
                        t: ft,
                        normal,
                        friction,
                    });
                }
            }
        }

        Ok(Plan {
            hand: hand_name,
            fingers,
            phases,
            t,
            joints,
            tips,
            contacts,
            pregrasp,
            forces,
        })
    }

    fn time_range(&self) -> (f64, f64) {
        let mut lo = self.t[0];
        let mut hi = self.t[self.t.len() - 1];
        for p in &self.phases {
            lo = lo.min(p.start);
            hi = hi.max(p.end);
        }
        widen((lo, hi), 0.5)
    }

    fn colour_of(&self, finger: &str, fallback: usize) -> RGBColor {
        let k = self
            .fingers
            .iter()
            .position(|f| f == finger)
            .unwrap_or(fallback);
        PALETTE[k % PALETTE.len()]
    }
}

// ---------------------------------------------------------------------------------------------
// Decimation

/// Indices (increasing) of the points to draw: all of them up to `budget`, else per bucket of
/// consecutive samples the minimum and maximum of each of `series`, plus the first and last.
/// Returns at most `budget + 2` indices.
fn decimate(n: usize, budget: usize, series: &[&[f64]]) -> Vec<usize> {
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

fn widen((lo, hi): (f64, f64), half: f64) -> (f64, f64) {
    if hi - lo <= 1e-12 {
        (lo - half, hi + half)
    } else {
        (lo, hi)
    }
}

fn draw_figure<DB: DrawingBackend>(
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
    let n_joints = plan.joints.iter().map(Vec::len).max().unwrap_or(0);
    let legend: Vec<_> = (0..n_joints)
        .map(|j| (Swatch::Line(PALETTE[j % PALETTE.len()]), joint_label(j)))
        .collect();
    let body = header(root, &format!("Joint angles — {}", plan.hand), &legend)?;

    let trange = plan.time_range();
    // One angle scale for every panel, so the fingers compare directly; headroom for phase names.
    let (lo, hi) = min_max(plan.joints.iter().flatten().flatten()).unwrap_or((0.0, 1.0));
    let (y0, y1) = pad((lo, hi), 0.06, 0.1);
    let y1 = y1 + 0.10 * (y1 - y0);

    for (k, panel) in grid(&body, plan.fingers.len()).iter().enumerate() {
        let area = captioned(panel, &plan.fingers[k])?;
        let mut chart = time_chart(&area, plan, trange, (y0, y1), "angle (rad)")?;
        for (j, q) in plan.joints[k].iter().enumerate() {
            let c = PALETTE[j % PALETTE.len()];
            chart.draw_series(LineSeries::new(decimated(&plan.t, q), c.stroke_width(2)))?;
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

// ---------------------------------------------------------------------------------------------

/// `handplan plot`.
pub fn run(plan_path: &Path, output: &Path, json: bool) -> crate::output::CommandResult {
    let plan = crate::commands::view::read_plan(plan_path, json)?;
    let written = plot_plan(&plan, output)
        .map_err(|reason| crate::output::Failure::new("invalid_plan", reason, json))?;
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
