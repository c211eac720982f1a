//! `plot`: static figures (SVG or PNG) of a handplan.plan/1 file.
//!
//! Three figures, all in SI units and the palm frame:
//! - `<out>`: joint angles against time, one panel per finger, the phases shaded and named;
//! - `<stem>-tips.<ext>`: fingertip paths (`tip_m`) projected on the palm's x-y and x-z planes,
//!   drawn to equal scale, with the contact and pre-grasp targets as markers;
//! - `<stem>-forces.<ext>`, only when `checks.physics.forces` has entries: contact forces against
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
/// and, when `checks.physics.forces` exists, contact forces against time.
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
            .and_then(|p| p.get("forces"))
        {
            let base = "checks.physics.forces";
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

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;
    use std::process::Command;

    /// A plan from `tools/viewer-test/make_plan.py` (the workspace's synthetic plan generator).
    fn make_plan(args: &[&str]) -> Value {
        let script =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tools/viewer-test/make_plan.py");
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("plan.json");
        let status = Command::new("python3")
            .arg(&script)
            .arg(&out)
            .args(args)
            .status()
            .unwrap_or_else(|e| panic!("python3 {} did not run: {e}", script.display()));
        assert!(status.success(), "make_plan.py failed");
        serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap()
    }

    /// Adds `checks.physics.forces`: one entry per finger, a ramp with a one-sample spike.
    fn with_forces(mut plan: Value) -> Value {
        let t: Vec<f64> = plan["samples"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["t"].as_f64().unwrap())
            .collect();
        let n = t.len();
        let names: Vec<String> = plan["hand"]["fingers"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["name"].as_str().unwrap().to_owned())
            .collect();
        let forces: Vec<Value> = names
            .iter()
            .enumerate()
            .map(|(k, name)| {
                let normal: Vec<f64> = (0..n)
                    .map(|i| {
                        let s = i as f64 / (n - 1).max(1) as f64;
                        let base = 2.0
                            * (std::f64::consts::PI * s).sin().max(0.0)
                            * (1.0 + 0.1 * k as f64);
                        if i == n / 2 {
                            base + 5.0
                        } else {
                            base
                        }
                    })
                    .collect();
                let friction: Vec<f64> = normal.iter().map(|x| 0.3 * x).collect();
                json!({"finger": name, "t": t, "normal_n": normal, "friction_n": friction})
            })
            .collect();
        plan["checks"]["physics"]["forces"] = Value::Array(forces);
        plan
    }

    fn files_in(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    /// The trimmed contents of every `<text>` element.
    fn svg_texts(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                let body = &t[t.find('>')? + 1..];
                Some(body[..body.find("</text>")?].trim().to_owned())
            })
            .collect()
    }

    fn decode_png(path: &Path) -> (u32, u32, Vec<u8>) {
        let bytes = std::fs::read(path).unwrap();
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    #[test]
    fn svg_figures_carry_the_names_and_labels() {
        let plan = with_forces(make_plan(&["--duration", "4", "--rate", "100"]));
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("plan.svg");
        let written = plot_plan(&plan, &out).unwrap();
        let expect = ["plan.svg", "plan-tips.svg", "plan-forces.svg"].map(|n| dir.path().join(n));
        assert_eq!(written, expect);
        // Nothing else in the folder: no temp file left behind.
        assert_eq!(
            files_in(dir.path()),
            ["plan-forces.svg", "plan-tips.svg", "plan.svg"]
        );

        let read = |p: &Path| {
            let svg = std::fs::read_to_string(p).unwrap();
            assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
            assert!(svg.contains(r#"width="1200""#) && svg.contains(r#"height="900""#));
            svg_texts(&svg)
        };
        let (joints, tips, forces) = (read(&expect[0]), read(&expect[1]), read(&expect[2]));
        for finger in ["thumb", "index", "middle", "ring"] {
            let has = |texts: &[String]| texts.iter().any(|t| t == finger);
            assert!(has(&joints), "joint figure lacks {finger}");
            assert!(has(&tips), "tips figure lacks {finger}");
            assert!(has(&forces), "force figure lacks {finger}");
        }
        for phase in ["approach", "grasp", "operate", "return"] {
            // Once per panel.
            let count = |texts: &[String]| texts.iter().filter(|t| *t == phase).count();
            assert_eq!(count(&joints), 4, "joint figure: phase {phase}");
            assert_eq!(count(&forces), 4, "force figure: phase {phase}");
        }
        for label in ["time (s)", "angle (rad)", "θ1", "θ4", "Joint angles — bh4"] {
            assert!(
                joints.iter().any(|t| t == label),
                "joint figure lacks {label}"
            );
        }
        for label in [
            "x (m)",
            "y (m)",
            "z (m)",
            "top view (x–y)",
            "side view (x–z)",
            "contact target",
            "pre-grasp target",
        ] {
            assert!(tips.iter().any(|t| t == label), "tips figure lacks {label}");
        }
        for label in ["time (s)", "force (N)", "normal", "friction"] {
            assert!(
                forces.iter().any(|t| t == label),
                "force figure lacks {label}"
            );
        }
    }

    #[test]
    fn png_figures_decode_at_full_size_with_text() {
        let plan = make_plan(&["--duration", "4", "--rate", "100"]);
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("p.PNG");
        let written = plot_plan(&plan, &out).unwrap();
        // No forces in this plan: two figures, the extension kept as given.
        assert_eq!(
            written,
            [dir.path().join("p.PNG"), dir.path().join("p-tips.PNG")]
        );
        assert_eq!(files_in(dir.path()), ["p-tips.PNG", "p.PNG"]);
        for path in &written {
            let (w, h, rgb) = decode_png(path);
            assert_eq!((w, h), SIZE);
            let first = &rgb[..3];
            assert!(
                rgb.chunks(3).any(|px| px != first),
                "{} is one colour",
                path.display()
            );
            // The title band (above the legend) holds only the title: dark pixels there are text.
            let band = &rgb[(12 * w * 3) as usize..(44 * w * 3) as usize];
            let dark = band
                .chunks(3)
                .filter(|px| px.iter().all(|&c| c < 100))
                .count();
            assert!(
                dark > 200,
                "{}: no title text drawn ({dark} dark pixels)",
                path.display()
            );
            // Several colours: the finger/joint palette is in use.
            for c in &PALETTE[..4] {
                let hits = rgb.chunks(3).filter(|px| px == &[c.0, c.1, c.2]).count();
                assert!(
                    hits > 50,
                    "{}: colour {c:?} barely used ({hits} px)",
                    path.display()
                );
            }
        }
        std::fs::copy(
            &written[0],
            std::env::temp_dir().join("handplan-plot-sample.png"),
        )
        .ok();
        std::fs::copy(
            &written[1],
            std::env::temp_dir().join("handplan-plot-sample-tips.png"),
        )
        .ok();
    }

    #[test]
    fn png_forces_figure() {
        let plan = with_forces(make_plan(&["--duration", "4", "--rate", "100"]));
        let dir = tempfile::tempdir().unwrap();
        let written = plot_plan(&plan, &dir.path().join("f.png")).unwrap();
        assert_eq!(written.len(), 3);
        let (w, h, rgb) = decode_png(&written[2]);
        assert_eq!((w, h), SIZE);
        assert!(rgb.chunks(3).any(|px| px != [255, 255, 255]));
        std::fs::copy(
            &written[2],
            std::env::temp_dir().join("handplan-plot-sample-forces.png"),
        )
        .ok();
    }

    #[test]
    fn a_long_plan_is_decimated_to_a_bounded_size() {
        let plan = with_forces(make_plan(&["--duration", "20", "--rate", "1000"]));
        assert_eq!(plan["samples"].as_array().unwrap().len(), 20_001);
        let dir = tempfile::tempdir().unwrap();
        let written = plot_plan(&plan, &dir.path().join("big.svg")).unwrap();
        assert_eq!(written.len(), 3);
        for p in &written {
            let len = std::fs::metadata(p).unwrap().len();
            assert!(len < 3_000_000, "{} is {len} bytes", p.display());
            assert!(len > 10_000, "{} is only {len} bytes", p.display());
        }
        // The one-sample force spike at the middle survives decimation: its peak (>= 5 N above
        // the ramp) sets the force axis, so a tick label of at least 6 N is drawn.
        let forces = svg_texts(&std::fs::read_to_string(&written[2]).unwrap());
        let top = forces
            .iter()
            .filter_map(|t| t.parse::<f64>().ok())
            .fold(0.0, f64::max);
        assert!(top >= 6.0, "force axis tops at {top} N: the spike was lost");
        let written = plot_plan(&plan, &dir.path().join("big.png")).unwrap();
        assert_eq!(written.len(), 3);
    }

    #[test]
    fn decimation_keeps_spikes_and_bounds_points() {
        let n = 20_001;
        let mut y = vec![0.0; n];
        y[12_345] = 9.0;
        y[777] = -4.0;
        let keep = decimate(n, MAX_POINTS, &[&y]);
        assert!(keep.len() <= MAX_POINTS + 2, "{} points", keep.len());
        assert!(keep.windows(2).all(|w| w[0] < w[1]));
        assert_eq!((keep[0], *keep.last().unwrap()), (0, n - 1));
        assert!(keep.contains(&12_345) && keep.contains(&777));
        // Two series per bucket: still bounded.
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let keep = decimate(n, MAX_POINTS, &[&x, &y]);
        assert!(keep.len() <= MAX_POINTS + 2 && keep.contains(&12_345));
        // Short series untouched.
        assert_eq!(decimate(5, MAX_POINTS, &[&y[..5]]), vec![0, 1, 2, 3, 4]);
        assert_eq!(decimate(1, MAX_POINTS, &[&y[..1]]), vec![0]);
    }

    /// A small hand-made plan: 2 fingers, 3 samples.
    fn tiny() -> Value {
        let f = |a: f64| json!({"joints_rad": [0.0, a, 0.1, 0.2], "tip_m": [0.05, 0.0, a / 10.0]});
        json!({
            "format": "handplan.plan/1",
            "hand": {"name": "toy", "fingers": [{"name": "alpha"}, {"name": "beta"}]},
            "contacts_m": [[0.0, 0.0, 0.1], [0.01, 0.0, 0.1]],
            "pregrasp_m": [[0.0, 0.01, 0.1], [0.01, 0.01, 0.1]],
            "phases": [{"name": "approach", "start_s": 0.0, "end_s": 0.01}, {"name": "grasp", "start_s": 0.01, "end_s": 0.02}],
            "rate_hz": 100,
            "samples": [
                {"t": 0.0, "fingers": [f(1.0), f(1.1)]},
                {"t": 0.01, "fingers": [f(1.2), f(1.3)]},
                {"t": 0.02, "fingers": [f(1.4), f(1.5)]},
            ]
        })
    }

    /// `plot_plan` fails with a message containing `want`, and writes nothing.
    fn fails(plan: &Value, file: &str, want: &str) {
        let dir = tempfile::tempdir().unwrap();
        let err = plot_plan(plan, &dir.path().join(file)).unwrap_err();
        assert!(err.contains(want), "error {err:?} lacks {want:?}");
        assert!(
            files_in(dir.path()).is_empty(),
            "files left: {:?}",
            files_in(dir.path())
        );
    }

    #[test]
    fn a_tiny_plan_and_a_single_sample_plot() {
        let dir = tempfile::tempdir().unwrap();
        let written = plot_plan(&tiny(), &dir.path().join("t.svg")).unwrap();
        assert_eq!(written.len(), 2);
        let mut one = tiny();
        one["samples"].as_array_mut().unwrap().truncate(1);
        one.as_object_mut().unwrap().remove("phases");
        one.as_object_mut().unwrap().remove("contacts_m");
        let written = plot_plan(&one, &dir.path().join("one.png")).unwrap();
        assert_eq!(written.len(), 2);
        // Output in the current folder: a bare file name has an empty parent.
        assert_eq!(sibling(Path::new("x.svg"), "tips"), Path::new("x-tips.svg"));
    }

    #[test]
    fn an_existing_file_is_replaced_whole() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("o.svg");
        std::fs::write(&out, "old").unwrap();
        plot_plan(&tiny(), &out).unwrap();
        assert!(std::fs::read_to_string(&out).unwrap().starts_with("<svg"));
        // Ordinary permissions, not the temp file's private 0600.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let plain = dir.path().join("plain");
            std::fs::write(&plain, "x").unwrap();
            let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode(&dir.path().join("o-tips.svg")), mode(&plain));
        }
    }

    #[test]
    fn bad_inputs_name_the_field_and_the_fix() {
        fails(&tiny(), "out.pdf", "--output must end in .svg or .png");
        fails(&tiny(), "out", "--output must end in .svg or .png");

        let mut p = tiny();
        p.as_object_mut().unwrap().remove("samples");
        fails(
            &p,
            "o.svg",
            "plan file: field `samples` is missing; give a handplan.plan/1 file",
        );

        let mut p = tiny();
        p["samples"] = json!([]);
        fails(&p, "o.svg", "plan file: field `samples` is empty");

        fails(&json!([1, 2]), "o.svg", "plan file: must be a JSON object");

        let mut p = tiny();
        p["format"] = json!("handplan.plan/9");
        fails(
            &p,
            "o.svg",
            "field `format` is `handplan.plan/9`, not `handplan.plan/1`",
        );

        let mut p = tiny();
        p.as_object_mut().unwrap().remove("format");
        fails(&p, "o.svg", "field `format` is missing");

        let mut p = tiny();
        p["hand"].as_object_mut().unwrap().remove("fingers");
        fails(&p, "o.svg", "field `hand.fingers` is missing");

        let mut p = tiny();
        p["samples"][1]["fingers"][1]["joints_rad"] = json!("fast");
        fails(
            &p,
            "o.svg",
            "field `samples[1].fingers[1].joints_rad` must be an array, not a string",
        );

        let mut p = tiny();
        p["samples"][2]["fingers"][0]["tip_m"] = json!([0.0, 1.0]);
        fails(
            &p,
            "o.svg",
            "field `samples[2].fingers[0].tip_m` must be [x, y, z] in m",
        );

        let mut p = tiny();
        p["samples"][2]["fingers"][0]
            .as_object_mut()
            .unwrap()
            .remove("tip_m");
        fails(
            &p,
            "o.svg",
            "field `samples[2].fingers[0].tip_m` is missing",
        );

        let mut p = tiny();
        p["samples"][2]["fingers"] = json!([p["samples"][2]["fingers"][0]]);
        fails(
            &p,
            "o.svg",
            "field `samples[2].fingers` has 1 entries but `hand.fingers` has 2",
        );

        let mut p = tiny();
        p["samples"][2]["t"] = json!(0.005);
        fails(
            &p,
            "o.svg",
            "field `samples[2].t` (0.005 s) is before the previous sample's",
        );

        let mut p = tiny();
        p["samples"][0]["t"] = json!("zero");
        fails(
            &p,
            "o.svg",
            "field `samples[0].t` must be a number, not a string",
        );

        let mut p = tiny();
        p["contacts_m"] = json!([[0.0, 0.0, 0.0]]);
        fails(
            &p,
            "o.svg",
            "field `contacts_m` has 1 points but `hand.fingers` has 2 fingers",
        );

        let mut p = tiny();
        p["phases"][1]["end_s"] = json!(0.0);
        fails(&p, "o.svg", "field `phases[1]` ends (0 s) before it starts");

        let mut p = tiny();
        p["checks"] = json!({"physics": {"forces": [{"finger": "alpha", "t": [0.0, 0.01], "normal_n": [1.0]}]}});
        fails(&p, "o.png", "field `checks.physics.forces[0].normal_n` has 1 values but `checks.physics.forces[0].t` has 2");

        let mut p = tiny();
        p["checks"] = json!({"physics": {"forces": {"alpha": 1}}});
        fails(
            &p,
            "o.png",
            "field `checks.physics.forces` must be an array, not an object",
        );

        fails(&tiny(), "no/such/dir/o.svg", "cannot write");
    }

    #[test]
    fn forces_without_entries_or_friction() {
        let dir = tempfile::tempdir().unwrap();
        let mut p = tiny();
        p["checks"] = json!({"physics": {"forces": []}});
        assert_eq!(plot_plan(&p, &dir.path().join("a.svg")).unwrap().len(), 2);
        p["checks"] = json!({"physics": {"forces": [{"finger": "beta", "t": [0.0, 0.02], "normal_n": [0.0, 1.5]}]}});
        let written = plot_plan(&p, &dir.path().join("b.svg")).unwrap();
        assert_eq!(written.len(), 3);
        let texts = svg_texts(&std::fs::read_to_string(&written[2]).unwrap());
        let has = |s: &str| texts.iter().any(|t| t == s);
        assert!(
            has("beta") && has("normal") && !has("friction"),
            "{texts:?}"
        );
    }
}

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
