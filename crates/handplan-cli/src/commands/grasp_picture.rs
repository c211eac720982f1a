//! `handplan grasp --picture`: the hand and the ball at the middle of `hold`, drawn from the
//! model's own collision shapes in two orthographic views (looking onto the palm, and from the
//! side), each shape its silhouette (the convex hull of its outline's projection), nearer shapes
//! over farther ones. PNG or SVG by the file's extension.

use std::error::Error;
use std::path::Path;

use handplan::glam::DVec3;
use handplan::hand::ShapeModel;
use handplan::plan::chain::ChainPlan;
use handplan::tree::chain_hand::ChainHand;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::plot::{encode_png, PngBackend};

const SIZE: (u32, u32) = (1200, 620);

/// One shape to draw: its outline points (palm frame) and its colour.
struct Shape {
    points: Vec<DVec3>,
    centre: DVec3,
    colour: RGBColor,
}

/// The finger colours, in the hand's order.
const FINGER_COLOURS: [RGBColor; 6] = [
    RGBColor(66, 133, 244),
    RGBColor(52, 168, 83),
    RGBColor(171, 71, 188),
    RGBColor(234, 67, 53),
    RGBColor(0, 172, 193),
    RGBColor(121, 85, 72),
];
const PALM: RGBColor = RGBColor(170, 170, 170);
const BALL: RGBColor = RGBColor(255, 167, 38);

/// The picture's bytes, PNG when `path` ends in `.png`, else SVG.
pub fn picture(plan: &ChainPlan, hand: &ChainHand, path: &Path) -> Result<Vec<u8>, Box<dyn Error>> {
    let hold = plan
        .phases
        .iter()
        .find(|p| p.name == "hold")
        .ok_or("the plan has no hold phase")?;
    let middle = 0.5 * (hold.start_s + hold.end_s);
    let sample = plan
        .samples
        .iter()
        .min_by(|a, b| (a.t - middle).abs().total_cmp(&(b.t - middle).abs()))
        .ok_or("the plan has no samples")?;
    let poses = hand.body_poses_in_palm(&sample.q_rad)?;
    let mut shapes = Vec::new();
    for geom in hand.tree.geoms.iter().filter(|g| g.collides) {
        // A shape's outline points (a hull's are its vertices), drawn as their 2D hull.
        let Some(local) = geom_points(&geom.shape) else {
            continue;
        };
        let pose = poses[geom.body] * geom.body_from_geom;
        let colour = hand.owner[geom.body].map_or(PALM, |f| FINGER_COLOURS[f % 6]);
        let points = local.into_iter().map(|p| pose.transform_point(p)).collect();
        shapes.push(Shape {
            points,
            centre: pose.translation,
            colour,
        });
    }
    let sphere = |centre: DVec3, radius: f64, colour: RGBColor| Shape {
        points: outline(&ShapeModel::Sphere { radius_m: radius })
            .into_iter()
            .map(|p| centre + p)
            .collect(),
        centre,
        colour,
    };
    for (f, finger) in hand.fingers.iter().enumerate() {
        let centre = poses[finger.tip_body].transform_point(finger.tip_point_m);
        shapes.push(sphere(centre, finger.tip_radius_m, FINGER_COLOURS[f % 6]));
    }
    shapes.push(sphere(
        DVec3::from_array(plan.ball.center_m),
        plan.ball.radius_m,
        BALL,
    ));
    let normal = DVec3::from_array(plan.palm_normal);
    // Onto the palm from the ball's side; and from the side, the palm normal to the right.
    let up = {
        let z = DVec3::Z - normal * normal.z;
        if z.length() > 1e-6 {
            z.normalize()
        } else {
            normal.any_orthonormal_vector()
        }
    };
    let views: [View; 2] = [
        ("onto the palm", -normal, normal.cross(up), up),
        ("from the side", normal.cross(up), normal, up),
    ];
    let caption = format!(
        "{}: a {:.0} mm ball held by {} (t = {:.2} s)",
        plan.hand,
        plan.ball.radius_m * 2e3,
        plan.fingers
            .iter()
            .map(|f| f.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        sample.t
    );
    let is_png = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    super::plot::register_font()?;
    if is_png {
        let (w, h) = SIZE;
        let mut rgb = vec![0u8; w as usize * h as usize * 3];
        {
            let root = PngBackend(BitMapBackend::with_buffer(&mut rgb, SIZE)).into_drawing_area();
            draw(&root, &caption, &shapes, &views)?;
            root.present()?;
        }
        encode_png(&rgb, w, h)
    } else {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
            draw(&root, &caption, &shapes, &views)?;
            root.present()?;
        }
        Ok(svg.into_bytes())
    }
}

/// A view: its name, the direction it looks along, and the directions to the right and up.
type View = (&'static str, DVec3, DVec3, DVec3);

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    caption: &str,
    shapes: &[Shape],
    views: &[View],
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (title, body) = root.split_vertically(50);
    title.draw(&Text::new(
        caption.to_string(),
        (20, 14),
        (super::plot::FONT, 22).into_font(),
    ))?;
    let panels = body.split_evenly((1, views.len()));
    for (&(name, look, right, up), panel) in views.iter().zip(panels.iter()) {
        draw_view(panel, shapes, look, right, up, name)?;
    }
    Ok(())
}

/// One view: every shape's silhouette in the plane of `right` and `up`, the farthest along
/// `look` first.
fn draw_view<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    shapes: &[Shape],
    look: DVec3,
    right: DVec3,
    up: DVec3,
    name: &str,
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    let flat = |p: DVec3| (p.dot(right) * 1e3, p.dot(up) * 1e3);
    let (mut lo, mut hi) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for p in shapes.iter().flat_map(|s| &s.points) {
        let (x, y) = flat(*p);
        lo = (lo.0.min(x), lo.1.min(y));
        hi = (hi.0.max(x), hi.1.max(y));
    }
    // The same millimetres per pixel both ways.
    let (w, h) = area.dim_in_pixel();
    let span = ((hi.0 - lo.0) / f64::from(w)).max((hi.1 - lo.1) / f64::from(h)) * 1.15;
    let (cx, cy) = (0.5 * (lo.0 + hi.0), 0.5 * (lo.1 + hi.1));
    let (half_w, half_h) = (span * f64::from(w) / 2.0, span * f64::from(h) / 2.0);
    let mut chart = ChartBuilder::on(area)
        .caption(format!("{name} (mm)"), (super::plot::FONT, 18))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d((cx - half_w)..(cx + half_w), (cy - half_h)..(cy + half_h))?;
    chart.configure_mesh().disable_mesh().draw()?;
    let mut order: Vec<&Shape> = shapes.iter().collect();
    order.sort_by(|a, b| b.centre.dot(look).total_cmp(&a.centre.dot(look)));
    for shape in order {
        let hull = hull_2d(shape.points.iter().map(|p| flat(*p)).collect());
        chart.draw_series(std::iter::once(Polygon::new(
            hull.clone(),
            shape.colour.mix(0.85).filled(),
        )))?;
        let mut closed = hull;
        if let Some(&first) = closed.first() {
            closed.push(first);
        }
        chart.draw_series(std::iter::once(PathElement::new(
            closed,
            BLACK.mix(0.5).stroke_width(1),
        )))?;
    }
    Ok(())
}

/// Points of a shape's outline in its own frame (capsules and cylinders along `z`): enough that
/// the hull of their projection is its silhouette to a pixel.
/// A geom's outline points in its own frame (a hull's vertices): their convex hull, projected,
/// is its silhouette. `None` for the shapes not drawn (ellipsoids, meshes not read).
pub(crate) fn geom_points(shape: &handplan::tree::GeomShape) -> Option<Vec<DVec3>> {
    match (shape, shape.primitive()) {
        (_, Some(primitive)) => Some(outline(&primitive)),
        (handplan::tree::GeomShape::Hull { points_m, .. }, None) => Some(points_m.to_vec()),
        _ => None,
    }
}

fn outline(shape: &ShapeModel) -> Vec<DVec3> {
    let ring = |r: f64, z: f64| {
        (0..24).map(move |k| {
            let a = k as f64 * std::f64::consts::TAU / 24.0;
            DVec3::new(r * a.cos(), r * a.sin(), z)
        })
    };
    let ball = |r: f64, z: f64| {
        // Three great circles and the poles.
        let mut points: Vec<DVec3> = ring(r, 0.0).map(|p| p + DVec3::Z * z).collect();
        points.extend(ring(r, 0.0).map(|p| DVec3::new(p.x, 0.0, p.y + z)));
        points.extend(ring(r, 0.0).map(|p| DVec3::new(0.0, p.x, p.y + z)));
        points
    };
    match *shape {
        ShapeModel::Sphere { radius_m } => ball(radius_m, 0.0),
        ShapeModel::Capsule {
            radius_m,
            half_length_m,
        } => {
            let mut points = ball(radius_m, half_length_m);
            points.extend(ball(radius_m, -half_length_m));
            points
        }
        ShapeModel::Cylinder {
            radius_m,
            half_length_m,
        } => ring(radius_m, half_length_m)
            .chain(ring(radius_m, -half_length_m))
            .collect(),
        ShapeModel::Box { half_extents_m: h } => (0..8)
            .map(|k| {
                DVec3::new(
                    if k & 1 == 0 { -h[0] } else { h[0] },
                    if k & 2 == 0 { -h[1] } else { h[1] },
                    if k & 4 == 0 { -h[2] } else { h[2] },
                )
            })
            .collect(),
    }
}

/// The convex hull of points in the plane, counter-clockwise (Andrew's monotone chain).
fn hull_2d(mut points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(2 * points.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(points.iter())
        } else {
            Box::new(points.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::hull_2d;

    #[test]
    fn the_hull_of_a_square_and_its_centre_is_the_square() {
        let hull = hull_2d(vec![
            (0.0, 0.0),
            (1.0, 0.0),
            (0.5, 0.5),
            (1.0, 1.0),
            (0.0, 1.0),
        ]);
        assert_eq!(hull, vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
    }
}
